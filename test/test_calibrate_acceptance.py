"""``tank-slosh calibrate`` on the issue's truck: every perturbation at once, one command.

The truck differs from the configuration it is calibrated against in every parameter the
command identifies: the steered axle's cornering stiffness 0.75 times and the drive axles' 1.3
times the configured, the suspension (roll) stiffness 0.8 times, the steering topic 1.15 times
the road-wheel angle (a steering ratio 15 % off), and the IMU rolled by 90° and yawed by 2°.
Its drives: two straight starts and stops written with rosbags and numpy alone (kinematic, the
same mounting), steady turns at 10 and 18 m/s, a sine with dwell and a double lane change
(synthesised with the coupled model, IMU noise and bias, the steering topic rewritten with
rosbags).  Acceptance (issue 14): every parameter within 5 % (the mounting within 0.5°) and
inside its reported interval; what the drives do not excite (the roll damping, the C.G.
height) reported as such.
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


def test_every_parameter_within_5_percent_and_inside_its_interval(drives, tmp_path, capsys):
    out = tmp_path / 'new.yaml'
    assert main(['calibrate', *map(str, drives), '--config', str(CONFIG), '--out', str(out),
                 '--report', str(tmp_path / 'report')]) == 0
    printed = capsys.readouterr().out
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
    for what in ('roll damping', 'C.G. height'):
        assert f'not identified by this version, kept as configured: {what}' in printed
    new, configured = load_config(out), load_config(CONFIG)
    assert new.params['steering.ratio'] == pytest.approx(STEERING, rel=0.05)
    for key, truth in (('axles.cornering_stiffness', CORNERING),
                       ('axles.suspension_stiffness', (SUSPENSION,) * 3)):
        for got, was, factor in zip(new.params[key], configured.params[key], truth,
                                    strict=True):
            assert got == pytest.approx(was * factor, rel=0.05), key
