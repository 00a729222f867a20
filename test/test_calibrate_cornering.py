"""``tank-slosh calibrate``: axle cornering stiffnesses from transients of a truck that differs.

The drives are synthesised (``bag.synth``: the coupled yaw, roll and slosh model, with IMU noise
and bias, steering and odometry at 50 Hz carrying their arrival times) with a truck whose
cornering stiffnesses are not the configuration's: the steered axles 0.75 times and the drive
axles 1.3 times the configured values (the issue's perturbations), the calibration given the
configuration as shipped.  Each scale must come out within 5 % (the issue's acceptance) and
inside its reported 95 % interval.  What the drives do not excite must be reported as such.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from tank_slosh_ros.bag.synth import write_synthetic_bag
from tank_slosh_ros.bag.topics import InputTopics
from tank_slosh_ros.bag.typestore import load_typestore
from tank_slosh_ros.calibrate import read_drive
from tank_slosh_ros.calibrate.cornering import estimate_cornering
from tank_slosh_ros.cli import main
from tank_slosh_ros.config import config_from_parameters, load_config, shipped_config
from tank_slosh_ros.errors import NotIdentifiableError
from tank_slosh_ros.estimator import Estimator

TRANSIENTS = (
    ('sine_with_dwell', 20.0, {'amplitude': 0.02, 'duration': 10.0}),   # ~0.17 g, open loop
    ('double_lane_change', 18.0, {'offset': 1.5}),                      # ~0.15 g, a driver
)
STEADY = ('steady_turn', 10.0, {'radius': 60.0, 'duration': 25.0})     # ~0.17 g, its ramp in
"""With the steering factor fitted beside the stiffnesses, transients at 18-20 m/s alone
cannot tell it from the steered axle's stiffness (both set the yaw rate's gain); a turn at
another speed can."""


def _truck(name: str, scale: list[float]):
    """The shipped configuration ``name`` with its cornering stiffnesses scaled per group."""
    params = dict(load_config(shipped_config(name)).params)
    params['axles.cornering_stiffness'] = [
        c * s for c, s in zip(params['axles.cornering_stiffness'], scale, strict=True)]
    return config_from_parameters(params, f'{name} with cornering x{scale}')


def _synth(folder: Path, truck, drives=(*TRANSIENTS, STEADY)) -> list[Path]:
    paths = []
    for manoeuvre, speed, overrides in drives:
        path = folder / manoeuvre
        write_synthetic_bag(truck, manoeuvre, path, speed=speed, overrides=overrides,
                            imu_rate=100.0, seed=len(paths) + 3)
        paths.append(path)
    return paths


@pytest.fixture(scope='module')
def semitrailer_drives(tmp_path_factory) -> list[Path]:
    """The tank semitrailer: steer 0.75x, drive 1.3x, trailer axles as configured."""
    return _synth(tmp_path_factory.mktemp('semi'), _truck('tank_semitrailer.yaml',
                                                          [0.75, 1.3, 1.0]))


def _interval(printed: str, name: str) -> tuple[float, float, float]:
    line = next(ln for ln in printed.splitlines()
                if ln.startswith(f'cornering stiffness, {name} axles'))
    value, low, high = re.search(r'x([\d.]+) 95 % \[([\d.]+), ([\d.]+)\]', line).groups()
    return float(value), float(low), float(high)


def test_semitrailer_cornering_stiffnesses_recovered_within_5_percent(semitrailer_drives,
                                                                     tmp_path, capsys):
    """Through the command: each set's factor within 5 % of the truth and inside its
    interval, NEW.yaml's stiffnesses the configured ones times the factors, the report with
    its table and plot."""
    config = shipped_config('tank_semitrailer.yaml')
    out, report = tmp_path / 'new.yaml', tmp_path / 'report'
    assert main(['calibrate', *map(str, semitrailer_drives), '--config', str(config),
                 '--out', str(out), '--report', str(report)]) == 0
    printed = capsys.readouterr().out
    configured = load_config(config).params['axles.cornering_stiffness']
    written = load_config(out).params['axles.cornering_stiffness']
    for i, (name, truth) in enumerate((('steered', 0.75), ('unsteered', 1.3),
                                       ('trailer', 1.0))):
        value, low, high = _interval(printed, name)
        assert value == pytest.approx(truth, rel=0.05), printed
        assert low <= truth <= high, printed
        assert written[i] == pytest.approx(configured[i] * value, rel=1e-3)
    changed = [ln for ln in out.read_text().splitlines() if 'cornering_stiffness:' in ln]
    assert len(changed) == 1 and 'calibrated from double_lane_change, sine_with_dwell, ' \
        'steady_turn' in changed[0] and f'was {configured}' in changed[0], changed
    assert 'steering.ratio 1.0' in printed or 'steering.ratio 0.99' in printed, printed
    text = (report / 'report.md').read_text()
    assert '## Cornering stiffness' in text and '| steered | 0 |' in text
    assert (report / 'yaw.png').stat().st_size > 10_000
    before, after = (float(v) for v in re.search(
        r'RMS ([\d.]+) mrad/s configured, ([\d.]+) mrad/s calibrated', printed).groups())
    assert after < 0.25 * before          # the gyro's noise is left (2 mrad/s white)


def test_rigid_truck_front_and_rear_recovered_within_5_percent(tmp_path):
    """The rigid truck (two axles), front 1.3x and rear 0.75x: through the Python API."""
    truck = _truck('paper_truck.yaml', [1.3, 0.75])
    drives = [read_drive(p, typestore=load_typestore(), inputs=InputTopics())
              for p in _synth(tmp_path, truck)]
    observer = Estimator(load_config(shipped_config('paper_truck.yaml'))).observer
    est = estimate_cornering(drives, yaw=observer.yaw, rate_index=observer.rate_index,
                             rotation=np.eye(3))
    assert set(est.scales) == {'steered', 'unsteered'} and not est.not_identified
    for name, truth in (('steered', 1.3), ('unsteered', 0.75)):
        e = est.scales[name]
        assert e.value == pytest.approx(truth, rel=0.05), e
        assert e.low <= truth <= e.high, e
        assert e.windows == 3
    # a nuisance parameter: the steering topic's arrival stamps are late (1-3 ms of transport,
    # and the 50 Hz samples' interpolation), far inside the bound of 0.2 s
    assert 0.0 < est.lag < 0.02, est.lag


def test_transients_at_one_speed_leave_the_steered_axle_unidentified(tmp_path):
    """Without the turn at 10 m/s the steered axle's stiffness and the steering factor are
    confounded: reported as not identifiable (kept), the others still found."""
    truck = _truck('tank_semitrailer.yaml', [0.75, 1.3, 1.0])
    drives = [read_drive(p, typestore=load_typestore(), inputs=InputTopics())
              for p in _synth(tmp_path, truck, TRANSIENTS)]
    observer = Estimator(load_config(shipped_config('tank_semitrailer.yaml'))).observer
    est = estimate_cornering(drives, yaw=observer.yaw, rate_index=observer.rate_index,
                             rotation=np.eye(3))
    assert 'steered' in est.not_identified and 'steered' not in est.scales
    assert 'not identifiable: 95 % interval' in est.not_identified['steered']
    for name, truth in (('unsteered', 1.3), ('trailer', 1.0)):
        e = est.scales[name]
        assert e.value == pytest.approx(truth, rel=0.05) and e.low <= truth <= e.high, e
    assert est.steering_gain.half_width > 0.05 * est.steering_gain.value   # not taken


def test_drives_that_do_not_excite_the_yaw_plane_are_refused_with_the_reason(tmp_path):
    """A gentle lane change (below 0.1 g) at 18 m/s: nothing to fit, said in one sentence."""
    truck = load_config(shipped_config('tank_semitrailer.yaml'))
    path = tmp_path / 'gentle'
    write_synthetic_bag(truck, 'double_lane_change', path, speed=18.0,
                        overrides={'offset': 0.5}, imu_rate=100.0)
    drives = [read_drive(path, typestore=load_typestore(), inputs=InputTopics())]
    observer = Estimator(truck).observer
    with pytest.raises(NotIdentifiableError, match=r'cornering stiffness not identifiable: '
                                                   r'no drive above 0\.1 g at more than 10 m/s'):
        estimate_cornering(drives, yaw=observer.yaw, rate_index=observer.rate_index,
                           rotation=np.eye(3))
