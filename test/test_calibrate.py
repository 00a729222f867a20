"""``tank-slosh calibrate``: the IMU mounting from drives that our model did not generate.

The drives are straight starts and stops written with rosbags and numpy alone
(``independent_drives.write_start_stop``: a kinematic body on a level road, the IMU mounted
at a known rotation, white noise of a good automotive IMU); the real recording is the ROS 1
bag in ``../shared/data`` (a small robot, no truck).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from independent_drives import write_drive, write_start_stop

from tank_slosh_ros.bag.topics import InputTopics
from tank_slosh_ros.bag.typestore import load_typestore
from tank_slosh_ros.calibrate import estimate_mounting, read_drive, rotation_matrix
from tank_slosh_ros.cli import main
from tank_slosh_ros.config import load_config
from tank_slosh_ros.errors import NotIdentifiableError

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / 'config' / 'tank_semitrailer.yaml'
REAL = ROOT.parent / 'shared' / 'data' / 'robot_localization_test2.bag'
TRUTH = (math.radians(90.0), math.radians(1.5), math.radians(2.0))
"""The issue's mounting: rolled by 90° (on its side), yawed by 2°, and pitched a little."""


def _drives(folder: Path, rotation, seeds=(1, 2), **profile):
    paths = []
    for seed in seeds:
        path = folder / f'start_stop_{seed}'
        write_start_stop(path, rotation=rotation, seed=seed, **profile)
        paths.append(path)
    return paths


def _read(paths):
    store = load_typestore()
    return [read_drive(p, typestore=store, inputs=InputTopics()) for p in paths]


def test_rotation_matrix_is_rz_ry_rx():
    r, p, y = 0.3, -0.2, 1.1
    rot = rotation_matrix(r, p, y)
    assert np.allclose(rot @ rot.T, np.eye(3), atol=1e-15)
    assert np.linalg.det(rot) == pytest.approx(1.0)
    # gravity in the IMU frame, R^T e_z, is (-sin p, cos p sin r, cos p cos r)
    assert np.allclose(rot.T @ [0, 0, 1], [-math.sin(p), math.cos(p) * math.sin(r),
                                         math.cos(p) * math.cos(r)], atol=1e-15)


@pytest.mark.parametrize('truth', [TRUTH, (0.0, math.radians(-3.0), math.radians(179.0))],
                         ids=['rolled_90_yawed_2', 'pitched_yawed_179'])
def test_mounting_recovered_within_half_a_degree_inside_its_interval(tmp_path, truth):
    """Two drives (four standstills, two pull-aways, two brakings): each angle within 0.5°
    (the issue's bound) and the truth inside the reported 95 % interval.  Yaw 179° checks
    the wrap at ±180° (windows on both sides of it)."""
    est = estimate_mounting(_read(_drives(tmp_path, truth)))
    for e, true in zip((est.roll, est.pitch, est.yaw), truth, strict=True):
        error = (e.value - true + math.pi) % (2 * math.pi) - math.pi
        assert abs(math.degrees(error)) < 0.5, (math.degrees(e.value), math.degrees(true))
        assert e.windows == 4 and len(e.drives) == 2
        # the truth inside the interval (symmetric about the estimate)
        assert abs(error) <= e.half_width, (math.degrees(error), math.degrees(e.half_width))


def test_no_standstill_is_refused_with_its_reason(tmp_path):
    write_drive(tmp_path / 'cruise', speed=15.0, duration=10.0)     # never stops
    with pytest.raises(NotIdentifiableError, match='no standstill of 1 s'):
        estimate_mounting(_read([tmp_path / 'cruise']))


def test_no_straight_acceleration_keeps_the_configured_yaw(tmp_path):
    est = estimate_mounting(_read(_drives(tmp_path, TRUTH, seeds=(3,), accel=0.0)))
    assert est.yaw is None and 'yaw not identifiable' in est.yaw_reason
    assert abs(math.degrees(est.roll.value - TRUTH[0])) < 0.5
    assert est.rotation(0.25)[2] == 0.25


def test_cli_writes_a_valid_file_with_the_inputs_keys_and_comments(tmp_path, capsys):
    paths = _drives(tmp_path, TRUTH)
    out, report = tmp_path / 'new.yaml', tmp_path / 'report'
    assert main(['calibrate', *map(str, paths), '--config', str(CONFIG), '--out', str(out),
                 '--report', str(report)]) == 0
    printed = capsys.readouterr().out
    assert 'not identified by this version, kept as configured: C.G. height' in printed
    assert 'kept as configured: roll damping not identifiable: it is fitted over the ' \
           'transients' in printed
    assert 'kept as configured: roll stiffness not identifiable: ' in printed   # no turns
    assert 'kept as configured: cornering stiffness not identifiable: no drive above 0.1 g at ' \
           'more than 10 m/s' in printed                         # starts and stops only
    new = load_config(out)
    assert np.allclose(new.params['imu.rotation'], TRUTH, atol=math.radians(0.5))
    old = load_config(CONFIG)
    assert {k: v for k, v in new.params.items() if k != 'imu.rotation'} == \
        {k: v for k, v in old.params.items() if k != 'imu.rotation'}
    before, after = CONFIG.read_text().splitlines(), out.read_text().splitlines()
    changed = [(a, b) for a, b in zip(before, after, strict=True) if a != b]
    assert len(changed) == 1 and 'rotation:' in changed[0][1]         # every comment kept
    assert 'calibrated from start_stop_1, start_stop_2' in changed[0][1]
    assert 'was [0.0, 0.0, 0.0]' in changed[0][1]
    text = (report / 'report.md').read_text()
    assert '| yaw |' in text and (report / 'mounting.png').stat().st_size > 10_000
    # an existing target is never overwritten
    assert main(['calibrate', *map(str, paths), '--config', str(CONFIG), '--out',
                 str(out)]) == 2
    assert 'exists' in capsys.readouterr().err


def test_cli_without_a_standstill_is_one_line_and_exit_2(tmp_path, capsys):
    write_drive(tmp_path / 'cruise', speed=15.0, duration=10.0)
    out = tmp_path / 'new.yaml'
    assert main(['calibrate', str(tmp_path / 'cruise'), '--config', str(CONFIG), '--out',
                 str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and 'no standstill' in err[0] and not out.exists()


def test_a_bag_that_cannot_be_read_is_one_line_and_the_others_are_used(tmp_path, capsys):
    """As in replay: the truncated bag gets one error line, the good drives are calibrated,
    NEW.yaml is written, and the exit status is 2."""
    paths = _drives(tmp_path, TRUTH)
    broken = tmp_path / 'broken.mcap'
    broken.write_bytes(next(paths[0].glob('*.mcap')).read_bytes()[:5000])
    out = tmp_path / 'new.yaml'
    assert main(['calibrate', *map(str, paths), str(broken), '--config', str(CONFIG),
                 '--out', str(out)]) == 2
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f'{broken}: error: '), err
    assert f'wrote {out} from 2 of 3 bags' in captured.out
    assert np.allclose(load_config(out).params['imu.rotation'], TRUTH, atol=math.radians(0.5))


@pytest.mark.skipif(not REAL.is_file(), reason='the shared recordings are not beside the repo')
def test_the_real_recording_gives_roll_and_pitch_and_says_why_not_yaw(tmp_path, capsys):
    """The ROS 1 bag of a small robot: it stands still at the start and the end, but never
    accelerates straight for 1 s, so roll and pitch are identified (from one window, a wide
    interval) and the yaw is kept, with the reason."""
    out = tmp_path / 'robot.yaml'
    assert main(['calibrate', str(REAL), '--config', str(CONFIG), '--out', str(out),
                 '--topic-imu', '/imu/data', '--topic-speed',
                 '/jackal_velocity_controller/odom', '--report', str(tmp_path / 'r')]) == 0
    printed = capsys.readouterr().out
    assert 'yaw   kept as configured' in printed and 'no straight acceleration' in printed
    roll, pitch, yaw = load_config(out).params['imu.rotation']
    assert yaw == 0.0 and abs(roll) < math.radians(10) and abs(pitch) < math.radians(10)
    assert 'From one window only: roll, pitch' in (tmp_path / 'r' / 'report.md').read_text()


# -- steering ----------------------------------------------------------------------------
def _scaled_steering(src: Path, dst: Path, factor: float) -> None:
    """A copy of ``src`` whose ``/steering_angle`` (``Float64``) reads ``factor`` times the
    road-wheel angle: the topic of a truck whose steering ratio is ``factor`` (rosbags only)."""
    from rosbags.rosbag2 import Reader, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    with Reader(src) as reader, Writer(dst, version=9) as writer:
        out = {c.id: writer.add_connection(c.topic, c.msgtype, typestore=store)
               for c in reader.connections}
        for conn, ns, raw in reader.messages():
            if conn.topic == '/steering_angle':
                msg = store.deserialize_cdr(raw, conn.msgtype)
                msg.data *= factor
                raw = store.serialize_cdr(msg, conn.msgtype)
            writer.write(out[conn.id], ns, raw)


@pytest.fixture(scope='module')
def steady_turns(tmp_path_factory) -> list[Path]:
    """Our model's truck in steady turns at 10 and 18 m/s (radius 60 and 150 m), its steering
    topic 15 % more than the road-wheel angle (the issue's "steering ratio +15 %")."""
    from tank_slosh_ros.bag.synth import write_synthetic_bag

    folder = tmp_path_factory.mktemp('steady')
    paths = []
    for speed, radius in ((10.0, 60.0), (18.0, 150.0)):
        raw = folder / f'raw_{speed:g}'
        write_synthetic_bag(load_config(CONFIG), 'steady_turn', raw, speed=speed,
                            overrides={'radius': radius, 'duration': 25.0}, imu_rate=100.0)
        paths.append(folder / f'turn_{speed:g}')
        _scaled_steering(raw, paths[-1], 1.15)
    return paths


def test_steering_ratio_recovered_within_5_percent(steady_turns, tmp_path, capsys):
    """Ratio 1.15 (configured 1.0) within 5 % and inside its interval; the understeer gradient
    from the two speeds near the model's own (the synthesised truck is the model)."""
    out = tmp_path / 'new.yaml'
    # no standstill in these drives: the mounting is kept, the steering still calibrated
    assert main(['calibrate', *map(str, steady_turns), '--config', str(CONFIG), '--out',
                 str(out), '--report', str(tmp_path / 'r')]) == 0
    printed = capsys.readouterr().out
    assert 'kept as configured: IMU mounting not identifiable' in printed
    # the ramps into the turns excite the drive axles, not the steered and trailer axles
    for axles in ('steered', 'trailer'):
        assert f'kept as configured: cornering stiffness of the {axles} axles not ' \
               'identifiable' in printed, printed
    ratio = load_config(out).params['steering.ratio']
    assert ratio == pytest.approx(1.15, rel=0.05), printed   # 1.174 seen
    assert load_config(out).params['imu.rotation'] == [0.0, 0.0, 0.0]
    text = (tmp_path / 'r' / 'report.md').read_text()
    assert '| steering.ratio | 1 |' in text
    line = next(ln for ln in printed.splitlines() if ln.startswith('steering.ratio'))
    low, high = (float(v) for v in line.split('[')[1].split(']')[0].split(','))
    assert low <= 1.15 <= high, line


def _kinematic_turns(folder: Path) -> list[Path]:
    """Steady turns of a kinematic truck (no tyre slip, wheelbase 5 m, steering 1.3 times the
    kinematic angle, 1.5 m/s²) at 10 and 18 m/s, written with rosbags alone."""
    from independent_drives import steady_turn

    paths = []
    for speed in (10.0, 18.0):
        paths.append(folder / f'kin_{speed:g}')
        write_drive(paths[-1], speed=speed, steer_gain=1.3, duration=30.0, rate=100.0,
                    x_imu=0.0, profile=lambda t: steady_turn(t, start=3.0, hold=15.0,
                                                             level=1.5))
    return paths


def test_steering_of_a_truck_the_model_is_not(tmp_path):
    """A kinematic truck (no tyre slip, wheelbase 5 m, its steering 1.3 times the kinematic
    angle) in steady turns at 10 and 18 m/s, written with rosbags alone: with the calibrated
    ratio, the configured model's steady yaw rate per topic angle is the measured one within
    5 % at both speeds (it was 1.3 x 5 m / 3.9 m = 1.67 times too high before)."""
    from tank_slosh_ros.calibrate import estimate_steering, model_steady_gain
    from tank_slosh_ros.estimator import Estimator

    paths = _kinematic_turns(tmp_path)
    drives = _read(paths)
    observer = Estimator(load_config(CONFIG)).observer
    gain = lambda u: observer.linear(u)[4][0]    # noqa: E731  (rad/s per rad)
    est = estimate_steering(drives, rotation=np.eye(3), configured_ratio=1.0,
                            model=model_steady_gain(gain))
    for speed in (10.0, 18.0):
        # the kinematic truck: r = a / u for the topic angle 1.3 atan(a L / u²)
        a = 1.5
        measured = (a / speed) / (1.3 * math.atan(a * 5.0 / speed**2))
        modelled = gain(speed) / est.ratio.value
        assert modelled == pytest.approx(measured, rel=0.05), (speed, est.ratio)
    assert est.ratio.windows == 2 and est.speeds == pytest.approx((10.0, 18.0), abs=0.1)


def test_a_kinematic_truck_gets_its_steering_and_no_invented_tyres_or_roll(tmp_path, capsys):
    """The kinematic truck above (no tyre slip, no body roll: rosbags alone) through the
    command: the steering ratio is written; the cornering stiffnesses, the roll stiffness and
    the damping, which such a truck does not have, are each reported as not identifiable and
    left as configured."""
    paths = _kinematic_turns(tmp_path)
    out = tmp_path / 'new.yaml'
    assert main(['calibrate', *map(str, paths), '--config', str(CONFIG), '--out',
                 str(out)]) == 0
    printed = capsys.readouterr().out
    for axles in ('steered', 'unsteered', 'trailer'):
        assert f'cornering stiffness of the {axles} axles not identifiable' in printed
    assert 'kept as configured: roll stiffness not identifiable' in printed
    assert 'kept as configured: roll damping not identifiable' in printed
    new, old = load_config(out).params, load_config(CONFIG).params
    assert new['steering.ratio'] != old['steering.ratio']
    for key in ('axles.cornering_stiffness', 'axles.suspension_stiffness',
                'axles.suspension_damping'):
        assert new[key] == old[key], key


# -- lever arm ---------------------------------------------------------------------------
@pytest.mark.parametrize('x_imu, x_zero', [(-7.85, -10.5), (0.0, -4.0), (-12.0, -10.5)])
def test_the_lever_arm_of_a_kinematic_truck(tmp_path, x_imu, x_zero):
    """The issue's drive (a steady turn and three lane changes, 15 m/s) of a kinematic truck,
    written with rosbags alone: ``x_imu - x_zero`` within 0.1 m and inside its interval."""
    from tank_slosh_ros.calibrate.lever import estimate_lever

    write_drive(tmp_path / 'drive', speed=15.0, duration=45.0, rate=100.0, x_imu=x_imu,
                x_zero=x_zero)
    est = estimate_lever(_read([tmp_path / 'drive']), rotation=np.eye(3))
    assert est.value == pytest.approx(x_imu - x_zero, abs=0.1)
    assert est.low <= x_imu - x_zero <= est.high, est


def test_cli_says_when_the_lever_arm_sign_differs(tmp_path, capsys):
    """The shipped configuration puts the IMU 3.75 m ahead of the semitrailer's axles; a truck
    whose IMU is 1.5 m behind them is told so (and imu.position is not changed)."""
    paths = [tmp_path / f'behind_{speed:g}' for speed in (12.0, 18.0)]
    for path, speed in zip(paths, (12.0, 18.0), strict=True):
        write_drive(path, speed=speed, duration=45.0, rate=100.0, x_imu=-13.1, x_zero=-11.6)
    out = tmp_path / 'new.yaml'
    assert main(['calibrate', *map(str, paths), '--config', str(CONFIG), '--out',
                 str(out)]) == 0     # the steering ratio is found, the lever arm is checked
    printed = capsys.readouterr().out
    line = next(ln for ln in printed.splitlines() if ln.startswith('imu lever arm'))
    assert 'THE SIGN DIFFERS' in line and 'configured +3.75 m' in line, line
    assert load_config(out).params['imu.position'] == [-7.85, 0.0, 1.3]
