"""``tank-slosh calibrate``: the IMU mounting from recorded drives, into a new parameter file."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

HELP = ('identify the IMU mounting, the steering ratio, the axle cornering stiffnesses and '
        'the suspension roll stiffness and damping from recorded drives, into a calibrated '
        'parameter file')
DESCRIPTION = (
    'Read the drives (ROS 2 or ROS 1 bags, with the topics and types options of replay) and '
    'identify the IMU mounting imu.rotation (roll and pitch from gravity at standstill, yaw '
    'from the direction of straight-line acceleration and braking) and the effective '
    'steering.ratio (steady turns; the understeer gradient too where they are at two '
    'speeds, reported) and the axle cornering stiffnesses axles.cornering_stiffness (the '
    'yaw-plane model fitted to the gyro\'s yaw rate over lane changes and other transients '
    'above 0.1 g at 10 m/s or more: a factor per axle set), each with a 95 %% interval. '
    'NEW.yaml is CONFIG with those values replaced (keys and comments kept, each change '
    'marked with a comment naming the drives), written only if it is a valid configuration. '
    'The suspension roll stiffness axles.suspension_stiffness comes from the roll gain of '
    'steady turns (a factor on every group, the C.G. height taken as configured), the roll '
    'damping axles.suspension_damping from the roll rate over the transients (the coupled '
    'model with its slosh). The C.G. height is not identified by this version: it keeps its '
    'configured value. Drives from which nothing can be identified: one line and exit '
    'status 2.')


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``tank-slosh calibrate``."""
    from tank_slosh_ros.commands.replay import add_topic_arguments

    parser.add_argument('bags', nargs='+', type=Path, metavar='BAG',
                        help='rosbag2 folder, .mcap/.db3/.bag file, or a folder of bags')
    parser.add_argument('--config', type=Path, required=True, metavar='CONFIG.yaml',
                        help='the vehicle configuration the drives are calibrated against')
    parser.add_argument('--out', type=Path, required=True, metavar='NEW.yaml',
                        help='the calibrated parameter file to write (must not exist)')
    parser.add_argument('--report', type=Path, metavar='DIR',
                        help='also write DIR/report.md and DIR/mounting.png')
    add_topic_arguments(parser)


def run(args: argparse.Namespace) -> int:
    """Calibrate; the exit status: 0, or 2 for a bag that could not be read.

    A bag that cannot be read gets one line and the others are used, as in ``replay``;
    drives from which nothing can be identified give the reason, exit 2 and nothing written.
    """
    from tank_slosh_ros.bag.reader import find_bags
    from tank_slosh_ros.bag.typestore import BagError, load_typestore
    from tank_slosh_ros.calibrate import (
        NOT_IDENTIFIED,
        estimate_mounting,
        estimate_steering,
        model_steady_gain,
        read_drive,
        rotation_matrix,
        write_parameter_file,
    )
    from tank_slosh_ros.calibrate.cornering import MAX_STEERING_WIDTH, estimate_cornering
    from tank_slosh_ros.calibrate.damping import estimate_roll_damping
    from tank_slosh_ros.calibrate.lever import estimate_lever
    from tank_slosh_ros.calibrate.mounting import Estimate
    from tank_slosh_ros.calibrate.report import write_report
    from tank_slosh_ros.calibrate.roll import estimate_roll_stiffness
    from tank_slosh_ros.calibrate.steering import MIN_SPEED_SPREAD
    from tank_slosh_ros.commands.replay import input_topics
    from tank_slosh_ros.config import load_config
    from tank_slosh_ros.errors import ConfigError, NotIdentifiableError
    from tank_slosh_ros.estimator import Estimator
    from tank_slosh_ros.estimator.estimator import zero_slip_x

    if args.out.exists():
        raise ConfigError(f'{args.out} exists: calibrate writes a new file')
    config = load_config(args.config)
    typestore = load_typestore(args.typestore, msg_dir=args.msg_dir)
    inputs = input_topics(args, config)
    bags = find_bags(args.bags)
    if len(bags) > 1 and sys.stderr.isatty():
        from tqdm import tqdm

        bags = tqdm(bags, unit='bag', desc='reading', leave=False)
    drives, bad = [], 0
    for path in bags:
        try:
            drives.append(read_drive(path, typestore=typestore, inputs=inputs))
        except BagError as exc:       # as replay: one line, the others still used
            bad += 1
            print(f'{path}: error: {exc}', file=sys.stderr, flush=True)
    if not drives:
        raise BagError('no drive could be read')
    configured = tuple(config.params['imu.rotation'])
    ratio_c = float(config.params['steering.ratio'])
    reasons: list[str] = []
    try:
        mounting = estimate_mounting(drives)
        reasons += [mounting.yaw_reason] if mounting.yaw_reason else []
    except NotIdentifiableError as exc:
        mounting = None
        reasons.append(str(exc))
    rotation = mounting.rotation(configured[2]) if mounting is not None else configured
    mount = rotation_matrix(*rotation)
    observer = Estimator(config).observer
    try:
        steering = estimate_steering(
            drives, rotation=mount, configured_ratio=ratio_c,
            model=model_steady_gain(lambda u: observer.linear(u)[4][0]))
    except NotIdentifiableError as exc:
        steering = None
        reasons.append(str(exc))
    ratio_used = steering.ratio.value if steering is not None else ratio_c
    ratio, ratio_from = (steering.ratio, f'{steering.ratio.windows} steady turns at '
                         f'{min(steering.speeds):.1f}-{max(steering.speeds):.1f} m/s') \
        if steering is not None else (None, '')
    try:
        cornering = estimate_cornering(
            drives, yaw=observer.yaw, rate_index=observer.rate_index,
            rotation=mount, steer_scale=ratio_c / ratio_used)
        reasons += list(cornering.not_identified.values())
    except NotIdentifiableError as exc:
        cornering = None
        reasons.append(str(exc))
    if cornering is not None and cornering.scales:
        # the transients' ratio, where it is sharp and the sharper: it knows the tyres'
        # understeer, which the steady turns' takes from the configuration
        g = cornering.steering_gain
        joint = Estimate(ratio_used / g.value, ratio_used / g.high, ratio_used / g.low,
                         g.windows, g.drives)
        sharp = joint.half_width / joint.value
        if sharp <= MAX_STEERING_WIDTH and (
                steering is None or sharp < steering.ratio.half_width / steering.ratio.value):
            ratio, ratio_from = joint, (f'the transients, {g.windows} windows, beside the '
                                        f'cornering stiffnesses')
    try:
        roll = estimate_roll_stiffness(drives, rotation=mount,
                                       vehicle=config.require_vehicle(), tank=config.tank)
    except NotIdentifiableError as exc:
        roll = None
        reasons.append(str(exc))
    damping = None
    if cornering is not None and cornering.scales:
        try:
            damping = estimate_roll_damping(
                drives, cornering=cornering, vehicle=config.require_vehicle(),
                tank=config.tank, rotation=mount,
                suspension=roll.scale.value if roll is not None else 1.0)
        except NotIdentifiableError as exc:
            reasons.append(str(exc))
    else:
        reasons.append('roll damping not identifiable: it is fitted over the transients that '
                       'give the cornering stiffnesses, and none did')
    try:
        lever = estimate_lever(drives, rotation=mount)
    except NotIdentifiableError as exc:
        lever = None
        reasons.append(str(exc))
    zero_x = zero_slip_x(config.require_vehicle(), observer.on_trailer)
    lever_c = float(config.params['imu.position'][0]) - zero_x
    if args.report is not None:
        report = write_report(args.report, config=args.config, drives=drives,
                              configured=configured, mounting=mounting, steering=steering,
                              configured_ratio=ratio_c, cornering=cornering, roll=roll,
                              damping=damping,
                              yaw=observer.yaw, rate_index=observer.rate_index,
                              lever=lever, configured_lever=lever_c,
                              reasons=reasons, kept=NOT_IDENTIFIED)
        print(f'wrote {report}')
    if mounting is None and steering is None and roll is None and damping is None \
            and not (cornering and cornering.scales):
        print(f'tank-slosh calibrate: {"; ".join(reasons)}; nothing written', file=sys.stderr)
        return 2
    changes = {}
    if mounting is not None:
        found = [e for e in (mounting.roll, mounting.pitch, mounting.yaw) if e is not None]
        names = sorted({n for e in found for n in e.drives})
        width = max(e.half_width for e in found)
        which = 'calibrated' if mounting.yaw is not None else 'roll and pitch calibrated'
        changes['imu.rotation'] = (rotation, f'{which} from {", ".join(names)} (95 %: ±'
                                             f'{math.degrees(width):.2f} deg)')
        for name, est in zip(('roll', 'pitch', 'yaw'), (mounting.roll, mounting.pitch,
                                                         mounting.yaw), strict=True):
            if est is None:
                print(f'imu.rotation {name:5s} kept as configured '
                      f'({math.degrees(configured[2]):+.3f} deg): {mounting.yaw_reason}')
                continue
            print(f'imu.rotation {name:5s} {math.degrees(est.value):+9.3f} deg  95 % '
                  f'[{math.degrees(est.low):+.3f}, {math.degrees(est.high):+.3f}]  '
                  f'({est.windows} window{"s" if est.windows != 1 else ""})')
    if ratio is not None:
        changes['steering.ratio'] = (ratio.value, f'calibrated from {", ".join(ratio.drives)} '
                                                  f'(95 %: [{ratio.low:.4g}, {ratio.high:.4g}])')
        print(f'steering.ratio {ratio.value:.4f}  95 % [{ratio.low:.4f}, {ratio.high:.4f}]  '
              f'({ratio_from}; configured {ratio_c:g})')
    if steering is not None:
        if ratio is not steering.ratio:
            r = steering.ratio
            print(f'steady turns alone: steering.ratio {r.value:.4f} 95 % [{r.low:.4f}, '
                  f'{r.high:.4f}] (with the configured understeer gradient; not used)')
        k = steering.understeer
        print('understeer gradient ' + (
            f'{k.value:+.2e} rad s²/m, 95 % [{k.low:+.2e}, {k.high:+.2e}]' if k is not None
            else f'not identified (it needs 3 steady turns spread over '
                 f'{MIN_SPEED_SPREAD:g} m/s of speed)')
            + f'; the configured model\'s {steering.model_understeer:+.2e} (reported only)')
    if cornering is not None and cornering.scales:
        stiffness = config.params['axles.cornering_stiffness']
        names = config.params['axles.names']
        notes = '; '.join(f'{k} x{e.value:.3f} [{e.low:.3f}, {e.high:.3f}]'
                          for k, e in cornering.scales.items())
        drives_used = sorted({n for e in cornering.scales.values() for n in e.drives})
        changes['axles.cornering_stiffness'] = (
            cornering.stiffness(stiffness),
            f'calibrated from {", ".join(drives_used)} (95 %: {notes})')
        for name, est in cornering.scales.items():
            groups = ', '.join(names[i] for i in cornering.groups[name])
            print(f'cornering stiffness, {name} axles ({groups}): x{est.value:.4f} 95 % '
                  f'[{est.low:.4f}, {est.high:.4f}] of the configured '
                  f'({est.windows} window{"s" if est.windows != 1 else ""})')
        before, after = cornering.rms
        print(f'yaw rate against the model: RMS {1e3 * before:.2f} mrad/s configured, '
              f'{1e3 * after:.2f} mrad/s calibrated (the steering stamps fitted '
              f'{1e3 * cornering.lag:+.1f} ms late)')
    if roll is not None:
        est, gain = roll.scale, roll.gain
        stiffness = config.params['axles.suspension_stiffness']
        changes['axles.suspension_stiffness'] = (
            [k * est.value for k in stiffness],
            f'calibrated from {", ".join(est.drives)} (95 %: x[{est.low:.3f}, {est.high:.3f}] '
            f'of the configured)')
        print(f'suspension roll stiffness x{est.value:.4f} 95 % [{est.low:.4f}, '
              f'{est.high:.4f}] of the configured (roll gain {gain.value:.4g} rad per m/s², '
              f'95 % [{gain.low:.4g}, {gain.high:.4g}], the configured model\'s '
              f'{roll.model_gain:.4g}; {est.windows} steady windows; C.G. height as '
              f'configured)')
    if damping is not None:
        changes['axles.suspension_damping'] = (
            [c * damping.value for c in config.params['axles.suspension_damping']],
            f'calibrated from {", ".join(damping.drives)} (95 %: x[{damping.low:.3f}, '
            f'{damping.high:.3f}] of the configured)')
        print(f'suspension roll damping x{damping.value:.4f} 95 % [{damping.low:.4f}, '
              f'{damping.high:.4f}] of the configured ({damping.windows} windows; the roll '
              f'rate against the coupled model with its slosh)')
    if lever is not None:
        agrees = (lever.low > 0.0) == (lever_c > 0.0) or lever.low <= 0.0 <= lever.high
        print(f'imu lever arm x - x_0 {lever.value:+.2f} m, 95 % [{lever.low:+.2f}, '
              f'{lever.high:+.2f}]; configured {lever_c:+.2f} m (imu.position x '
              f'{lever_c + zero_x:+.2f} m, x_0 {zero_x:+.2f} m): '
              + ('consistent' if agrees else 'THE SIGN DIFFERS: check imu.position (not '
                 'changed)'))
    for reason in reasons:
        print(f'kept as configured: {reason}')
    for _, what in NOT_IDENTIFIED:
        print(f'not identified by this version, kept as configured: {what}')
    write_parameter_file(args.config, args.out, changes)
    print(f'wrote {args.out}' + (f' from {len(drives)} of {len(drives) + bad} bags' if bad
                                 else ''))
    return 2 if bad else 0
