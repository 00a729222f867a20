"""``tank-slosh replay``: bags offline through the estimator, many in parallel."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

HELP = 'replay bags offline through the estimator'
DESCRIPTION = (
    'Replay ROS 2 (sqlite3 or MCAP) and ROS 1 bags through the estimator in header-stamp '
    'order, deterministically. For each bag, OUT/<bag name>/ gets a result bag (MCAP: the '
    'inputs plus /slosh/wrench, /rollover/ltr, /rollover/ttr, /rollover/state, '
    '/rollover/status), table.csv (or .parquet), summary.json and replay.png; OUT/fleet.csv '
    'and fleet.md list every bag by risk. BAG may be a folder of bags. A bad bag gets a '
    'one-line error and a non-zero exit; the others are still processed.')

FLEET_COLUMNS = ('max_level', 'peak_ltr', 'min_ttr', 'warn_s', 'error_s', 'stale_s',
                 'peak_force_y', 'estimates', 'duration', 'missing_inputs')


def add_input_arguments(parser: argparse.ArgumentParser) -> None:
    """Bags, configuration, topics and types (shared with ``validate``)."""
    parser.add_argument('bags', nargs='+', type=Path, metavar='BAG',
                        help='rosbag2 folder, .mcap/.db3/.bag file, or a folder of bags')
    parser.add_argument('--config', type=Path, required=True, metavar='CONFIG.yaml',
                        help='vehicle configuration (a ROS 2 parameter file)')
    parser.add_argument('--out', type=Path, required=True, metavar='DIR',
                        help='output folder; each bag writes DIR/<bag name>/')
    parser.add_argument('--overwrite', action='store_true',
                        help='replace existing DIR/<bag name>/ folders')
    add_topic_arguments(parser)


def add_topic_arguments(parser: argparse.ArgumentParser) -> None:
    """Topics and types of the inputs (shared with ``validate`` and ``calibrate``)."""
    from tank_slosh_ros.bag.typestore import DEFAULT_TYPESTORE, TYPESTORES

    t = parser.add_argument_group('topics (a leading / is optional)')
    t.add_argument('--topic-imu', default='/imu/data', metavar='TOPIC',
                   help='sensor_msgs/Imu topic (default /imu/data)')
    t.add_argument('--topic-steering', default='/steering_angle', metavar='TOPIC',
                   help='steering topic (default /steering_angle)')
    t.add_argument('--topic-speed', default='/odom', metavar='TOPIC',
                   help='speed topic (default /odom)')
    t.add_argument('--topic-fill', default='/fill_level', metavar='TOPIC',
                   help='std_msgs/Float64MultiArray fill topic (default /fill_level)')
    t.add_argument('--steering-message', choices=('float64', 'joint_state'),
                   help='steering type (default: steering.message of the config)')
    t.add_argument('--steering-joint', metavar='NAME',
                   help='JointState joint (default: steering.joint_name of the config)')
    t.add_argument('--steering-ratio', type=float, metavar='RATIO',
                   help='topic angle per road-wheel angle (default: steering.ratio)')
    t.add_argument('--speed-message', choices=('odometry', 'twist_stamped'),
                   help='speed type (default: speed.message of the config)')
    t.add_argument('--typestore', choices=TYPESTORES, default=DEFAULT_TYPESTORE,
                   help='message types for bags without definitions (default ros2_jazzy)')
    t.add_argument('--msg-dir', type=Path, metavar='DIR',
                   help='extra message definitions, DIR/<package>/msg/<Name>.msg')
    p = parser.add_argument_group('parallel runs')
    p.add_argument('--jobs', type=int, default=1, metavar='N',
                   help='bags processed in parallel: this process and N - 1 forked workers '
                        '(default 1)')
    p.add_argument('--scheduler', metavar='ADDRESS',
                   help='run on this Dask distributed scheduler instead (tcp://host:8786)')


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``tank-slosh replay``."""
    add_input_arguments(parser)
    parser.add_argument('--format', choices=('csv', 'parquet'), default='csv',
                        dest='table_format', help='table format (parquet needs pyarrow)')
    parser.add_argument('--no-plots', action='store_true', help='skip replay.png')


def input_topics(args: argparse.Namespace, config):
    """``topics.InputTopics`` from the options, defaulting to the configuration."""
    from tank_slosh_ros.bag.topics import InputTopics

    p = config.params
    ratio = args.steering_ratio if args.steering_ratio is not None \
        else float(p.get('steering.ratio', 1.0))
    if not ratio > 0.0:
        raise ValueError(f'--steering-ratio must be > 0, got {ratio!r}')
    return InputTopics(
        imu=args.topic_imu, steering=args.topic_steering, speed=args.topic_speed,
        fill=args.topic_fill,
        steering_message=args.steering_message or p.get('steering.message', 'float64'),
        steering_joint=args.steering_joint or p.get('steering.joint_name', 'steering'),
        steering_ratio=ratio,
        speed_message=args.speed_message or p.get('speed.message', 'odometry'))


def prepare(args: argparse.Namespace):
    """``(config, bags)`` after the checks every bag shares (config, names, output folder)."""
    from tank_slosh_ros.bag.fleet import check_output_dir, check_unique_names
    from tank_slosh_ros.bag.reader import find_bags
    from tank_slosh_ros.config import load_config

    if args.jobs < 1:
        raise ValueError(f'--jobs must be >= 1, got {args.jobs}')
    config = load_config(args.config)
    bags = find_bags(args.bags)
    check_unique_names(bags)
    check_output_dir(args.out)
    return config, bags


def run_fleet(kind: str, args: argparse.Namespace, bags, options, columns) -> list[dict]:
    """Run the jobs, print one line per failure and the fleet table; return the rows."""
    from tank_slosh_ros.bag.fleet import Job, print_failure, run_jobs, write_fleet_table

    jobs = [Job(kind, str(b), str(args.config), str(args.out), options) for b in bags]
    bar = None
    if len(jobs) > 1 and sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=len(jobs), unit='bag', desc=kind)

    def on_done(row: dict) -> None:
        if bar is not None:
            bar.update(1)
        print_failure(row)

    try:
        rows = run_jobs(jobs, workers=args.jobs, scheduler=args.scheduler, on_done=on_done)
    finally:
        if bar is not None:
            bar.close()
    csv_path, md_path, text = write_fleet_table(args.out, rows, columns)
    print(text, end='')
    print(f'wrote {csv_path} and {md_path}')
    return rows


def run(args: argparse.Namespace) -> int:
    """Replay every bag; exit 0 if all succeeded, 2 if any failed."""
    import dataclasses

    from tank_slosh_ros.bag.replay import ReplayOptions

    config, bags = prepare(args)
    options = ReplayOptions(
        inputs=input_topics(args, config), typestore=args.typestore,
        msg_dir=str(args.msg_dir) if args.msg_dir else None, table_format=args.table_format,
        overwrite=args.overwrite, plots=not args.no_plots)
    if args.table_format == 'parquet':
        from tank_slosh_ros.bag.outputs import require_parquet

        require_parquet()
    if len(bags) == 1 and sys.stderr.isatty():
        options = dataclasses.replace(options, progress=True)
    rows = run_fleet('replay', args, bags, options, FLEET_COLUMNS)
    return 0 if all(r['status'] == 'ok' for r in rows) else 2
