"""``tank-slosh record``: the monitor's inputs and outputs recorded into an MCAP rosbag2."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from tank_slosh_ros.commands.play import stop_on_signals

__all__ = ['DESCRIPTION', 'HELP', 'NODE_TOPICS', 'add_arguments', 'run']

HELP = 'record live topics (the node\'s inputs and outputs) into an MCAP bag'
DESCRIPTION = (
    'Subscribe to live ROS 2 topics and write every message, unchanged, into a new MCAP '
    'rosbag2 (version 9) with the message definitions embedded, which replay, validate and '
    'play read back: by default the monitor node\'s inputs and outputs (imu/data, '
    'steering_angle, odom, fill_level, slosh/wrench, rollover/ltr, rollover/ttr, '
    'rollover/state, rollover/status, /diagnostics). A topic is subscribed once a publisher of '
    'it appears, with the QoS its publishers offer; the log time of a message is its receive '
    'time. Runs until --duration, SIGINT or SIGTERM, then completes the bag (written in a '
    'temporary folder and renamed). It stands in for `ros2 bag record`, which the PyPI ROS '
    'wheels do not have. ROS settings come from the environment (ROS_DOMAIN_ID) and '
    '--ros-args (remappings, namespace, use_sim_time).')

NODE_TOPICS = ('imu/data', 'steering_angle', 'odom', 'fill_level', 'slosh/wrench',
               'rollover/ltr', 'rollover/ttr', 'rollover/state', 'rollover/status',
               '/diagnostics')
"""The monitor node's inputs and outputs (its markers left out: large, and drawn from the rest).
Relative names resolve in the recorder's namespace, as the node's do in its own."""

POLL = 0.5
"""Interval at which the graph is searched for publishers of topics not yet subscribed, s."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``tank-slosh record``."""
    parser.add_argument('--out', type=Path, required=True, metavar='BAG',
                        help='the bag folder to create (must not exist)')
    parser.add_argument('--topics', nargs='+', default=list(NODE_TOPICS), metavar='TOPIC',
                        help='topics to record (default: the monitor\'s inputs and outputs)')
    parser.add_argument('--duration', type=float, metavar='S',
                        help='stop after S seconds (default: at SIGINT or SIGTERM)')
    parser.add_argument('--quiet', action='store_true', help='print only errors')
    parser.add_argument('--ros-args', dest='ros_args', nargs=argparse.REMAINDER, default=[],
                        metavar='ARG', help='ROS arguments: -r FROM:=TO, -r __ns:=/NS, ...')


def run(args: argparse.Namespace) -> int:
    """Record until the duration, SIGINT or SIGTERM; exit 0 with a complete bag."""
    if args.duration is not None and not 0.0 < args.duration <= 1e6:
        raise ValueError(f'--duration must be in (0, 1e6] s, got {args.duration!r}')
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.signals import SignalHandlerOptions

    from tank_slosh_ros.ros.recorder import Recorder

    say = (lambda *_a, **_k: None) if args.quiet else print
    with stop_on_signals() as stop:
        context = Context()
        try:
            rclpy.init(args=['tank-slosh-record', '--ros-args', *args.ros_args],
                       context=context, signal_handler_options=SignalHandlerOptions.NO)
        except RuntimeError as exc:  # rclpy's RCLError: malformed --ros-args
            raise ValueError(f'bad ROS arguments {" ".join(args.ros_args)!r}') from exc
        node = executor = recorder = None
        try:
            node = Node('tank_slosh_record', context=context)
            executor = SingleThreadedExecutor(context=context)
            executor.add_node(node)
            recorder = Recorder(node, args.out, args.topics)
            say(f'recording {", ".join(recorder.topics)} into {args.out}'
                f'{f" for {args.duration:g} s" if args.duration else ""} (Ctrl-C stops)')
            sys.stdout.flush()
            start = time.monotonic()
            end = start + args.duration if args.duration else float('inf')
            next_poll = start
            while not stop.is_set() and time.monotonic() < end:
                if time.monotonic() >= next_poll:
                    recorder.poll()
                    next_poll = time.monotonic() + POLL
                executor.spin_once(timeout_sec=min(0.05, max(0.0, end - time.monotonic())))
            elapsed = time.monotonic() - start
            done, recorder = recorder, None
            path = done.close()
        finally:
            if recorder is not None:
                recorder.discard()
            if executor is not None:
                executor.shutdown(timeout_sec=1.0)
            if node is not None:
                node.destroy_node()
            rclpy.try_shutdown(context=context)
    for topic, why in done.skipped.items():
        print(f'tank-slosh record: skipped {topic}: {why}', file=sys.stderr)
    for topic in done.topics:
        say(f'  {topic}  x{done.counts.get(topic, 0)}'
            f'{"" if topic in done.counts else "  (no publisher seen)"}')
    say(f'wrote {path}: {sum(done.counts.values())} messages in {elapsed:.3f} s')
    return 0
