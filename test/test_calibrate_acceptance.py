"""``tank-slosh calibrate`` on the issue's truck: every perturbation at once, one command.

The truck differs from the configuration it is calibrated against in every parameter the
command identifies: the steered axle's cornering stiffness 0.75 times and the drive axles' 1.3
times the configured, the suspension (roll) stiffness 0.8 times, the steering topic 1.15 times
the road-wheel angle (a steering ratio 15 % off), and the IMU rolled by 90° and yawed by 2°.
Its drives: two straight starts and stops written with rosbags and numpy alone (kinematic, the
same mounting), steady turns at 10 and 18 m/s, a sine with dwell and a double lane change
(synthesised with the coupled model, IMU noise and bias, the steering topic rewritten with
rosbags).  Acceptance (issue 14): every parameter within 5 % (the mounting within 0.5°) and
inside its reported interval; the roll damping, not perturbed, found as configured; the C.G.
height, which these drives cannot tell from the roll stiffness, reported as not identified.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest
from independent_drives import write_start_stop
from test_calibrate import _scaled_steering

from tank_slosh_ros.bag.imu_model import ImuMounting
from tank_slosh_ros.bag.synth import write_synthetic_bag
from tank_slosh_ros.cli import main
from tank_slosh_ros.config import config_from_parameters, load_config, shipped_config

CONFIG = shipped_config('tank_semitrailer.yaml')
MOUNTING = (math.radians(90.0), 0.0, math.radians(2.0))
CORNERING = (0.75, 1.3, 1.0)
SUSPENSION = 0.8
STEERING = 1.15
DRIVES = (
    ('steady_turn', 10.0, {'radius': 60.0, 'duration': 25.0}),
    ('steady_turn', 18.0, {'radius': 150.0, 'duration': 25.0}),
    ('sine_with_dwell', 20.0, {'amplitude': 0.02, 'duration': 10.0}),
    ('double_lane_change', 18.0, {'offset': 1.5}),
)


def _truck():
    configured = load_config(CONFIG)
    params = dict(configured.params)
    params['axles.cornering_stiffness'] = [
        c * s for c, s in zip(params['axles.cornering_stiffness'], CORNERING, strict=True)]
    params['axles.suspension_stiffness'] = [
        k * SUSPENSION for k in params['axles.suspension_stiffness']]
    return config_from_parameters(params, 'the truck'), configured


@pytest.fixture(scope='module')
def drives(tmp_path_factory) -> list[Path]:
    folder = tmp_path_factory.mktemp('truck')
    truck, configured = _truck()
    mounting = ImuMounting(rotation=MOUNTING,
                           position=tuple(configured.params['imu.position']))
    paths = []
    for k, (manoeuvre, speed, overrides) in enumerate(DRIVES):
        raw = folder / f'raw_{k}'
        write_synthetic_bag(truck, manoeuvre, raw, speed=speed, overrides=overrides,
                            imu_rate=100.0, mounting=mounting, seed=k + 11)
        paths.append(folder / f'{manoeuvre}_{speed:g}')
        _scaled_steering(raw, paths[-1], STEERING)
    for seed in (1, 2):
        paths.append(folder / f'start_stop_{seed}')
        write_start_stop(paths[-1], rotation=MOUNTING, seed=seed)
    return paths


def _numbers(line: str) -> tuple[float, float, float]:
    value = float(re.search(r'[x ]([+-]?[\d.]+)\s+(?:deg\s+)?95 %', line).group(1))
    low, high = (float(v) for v in re.search(r'95 % \[([^,]+), ([^\]]+)\]', line).groups())
    return value, low, high


@pytest.fixture(scope='module')
def calibrated(drives, tmp_path_factory) -> tuple[str, Path]:
    """What ``calibrate`` printed, and NEW.yaml."""
    import contextlib
    import io

    out = tmp_path_factory.mktemp('calibrated') / 'new.yaml'
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        assert main(['calibrate', *map(str, drives), '--config', str(CONFIG), '--out',
                     str(out), '--report', str(out.parent / 'report')]) == 0
    return printed.getvalue(), out


def test_every_parameter_within_5_percent_and_inside_its_interval(calibrated):
    printed, out = calibrated
    lines = printed.splitlines()

    def line(prefix: str) -> str:
        return next(ln for ln in lines if ln.startswith(prefix))

    for name, truth in zip(('roll', 'pitch', 'yaw'), MOUNTING, strict=True):
        value, low, high = _numbers(line(f'imu.rotation {name}'))
        assert abs(value - math.degrees(truth)) < 0.5, printed
        assert low <= math.degrees(truth) <= high, printed
    value, low, high = _numbers(line('steering.ratio'))
    assert value == pytest.approx(STEERING, rel=0.05) and low <= STEERING <= high, printed
    for axles, truth in zip(('steered', 'unsteered', 'trailer'), CORNERING, strict=True):
        value, low, high = _numbers(line(f'cornering stiffness, {axles} axles'))
        assert value == pytest.approx(truth, rel=0.05) and low <= truth <= high, printed
    value, low, high = _numbers(line('suspension roll stiffness'))
    assert value == pytest.approx(SUSPENSION, rel=0.05) and low <= SUSPENSION <= high, printed
    # the damping is the configured one (not perturbed): found so, inside its interval
    value, low, high = _numbers(line('suspension roll damping'))
    assert value == pytest.approx(1.0, rel=0.05) and low <= 1.0 <= high, printed
    assert 'not identified by this version, kept as configured: C.G. height' in printed
    report = out.parent / 'report'
    for png in ('mounting.png', 'yaw.png', 'roll.png'):
        assert (report / png).stat().st_size > 10_000, png
        assert f']({png})' in (report / 'report.md').read_text()
    new, configured = load_config(out), load_config(CONFIG)
    assert new.params['steering.ratio'] == pytest.approx(STEERING, rel=0.05)
    for key, truth in (('axles.cornering_stiffness', CORNERING),
                       ('axles.suspension_stiffness', (SUSPENSION,) * 3)):
        for got, was, factor in zip(new.params[key], configured.params[key], truth,
                                    strict=True):
            assert got == pytest.approx(was * factor, rel=0.05), key


def _ltr_rms(bags: list[Path], config: Path, out: Path) -> tuple[int, list[float | None]]:
    import json

    status = main(['validate', *map(str, bags), '--config', str(config), '--out', str(out),
                   '--no-plots'])
    reports = [out / b.name / 'report.json' for b in bags]
    return status, [json.loads(r.read_text())['metrics']['ltr_rms'] if r.exists() else None
                    for r in reports]


def test_replay_with_the_new_file_is_as_good_as_the_true_configuration(drives, calibrated,
                                                                      tmp_path):
    """``validate`` of the synthesised drives (they carry the truth): with the shipped file the
    estimator refuses every IMU sample (gravity on the IMU's +y axis: the 90° roll), with
    NEW.yaml its LTR error is within 5 % of what the true configuration gives (the issue asks
    for at least halfway from the shipped file's)."""
    from tank_slosh_ros.calibrate import write_parameter_file

    truck, _ = _truck()
    true_file = tmp_path / 'true.yaml'
    write_parameter_file(CONFIG, true_file, {
        'axles.cornering_stiffness': (truck.params['axles.cornering_stiffness'], 'truth'),
        'axles.suspension_stiffness': (truck.params['axles.suspension_stiffness'], 'truth'),
        'imu.rotation': (list(MOUNTING), 'truth'), 'steering.ratio': (STEERING, 'truth')})
    bags = [p for p in drives if not p.name.startswith('start_stop')]     # no truth in those
    status, shipped = _ltr_rms(bags, CONFIG, tmp_path / 'shipped')
    assert status != 0 and shipped == [None] * len(bags)
    assert 'accepted none of the' in (tmp_path / 'shipped' / 'fleet.md').read_text()
    status, new = _ltr_rms(bags, calibrated[1], tmp_path / 'new')
    assert status == 0
    status, true = _ltr_rms(bags, true_file, tmp_path / 'true')
    assert status == 0
    for got, best in zip(new, true, strict=True):
        assert got <= 1.05 * best, (new, true)          # 0.4-1.1 % above seen
