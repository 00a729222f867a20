"""The estimator on drives its model did not generate, and the closed-loop pieces behind it.

The drives of ``independent_drives`` are written with rosbags alone by a kinematic truck without
body roll (no tyre model, no suspension): the shipped ``tank_semitrailer.yaml`` is not that
truck, and its steering gain is off by -30 % to +30 %.  They are judged for false alarms as
hard as the synthesised drives are for missed ones: no ERROR and no TTR below 3 s, and no
false roll wherever the IMU sits.
"""

import math

import numpy as np
import pytest
import scipy.linalg
from independent_drives import write_drive
from test_bag_helpers import CONFIG, ROS1_BAG, config

from tank_slosh_ros.bag.replay import ReplayOptions, replay_bag
from tank_slosh_ros.config import config_from_parameters, read_parameter_file
from tank_slosh_ros.estimator import Estimator, ImuSample, Level
from tank_slosh_ros.estimator import _kernels as ek
from tank_slosh_ros.estimator.frames import Mounting
from tank_slosh_ros.estimator.observer import YawObserver
from tank_slosh_ros.physics.rollover import equilibrium_path, static_rollover_threshold
from tank_slosh_ros.physics.simulate import CoupledModel

NO_ORIENTATION = (-1.0,) + (0.0,) * 8


def _config_with(tmp_path, **imu):
    params = read_parameter_file(CONFIG)
    for key, value in imu.items():
        params[f'imu.{key}'] = value
    return config_from_parameters(params, str(tmp_path / 'c.yaml'))


def _replay(bag, cfg, out):
    return replay_bag(bag, cfg, out, ReplayOptions(plots=False))[0]


@pytest.mark.parametrize('gain', [0.0, 0.7, 1.0, 1.3])
def test_kinematic_drive_raises_no_error_and_no_short_ttr(tmp_path, gain):
    """The issue's drive: IMU at the config's position, r = a_y/u there, 15 m/s, a 2 m/s² steady
    turn and three 2.5 m/s² sine lane changes; steering ``gain`` times the kinematic angle."""
    bag = tmp_path / 'drive'
    write_drive(bag, steer_gain=gain, duration=45.0, rate=100.0)
    replay = _replay(bag, config(), tmp_path / 'out')
    levels = replay.table['level']
    ttr = replay.table['ttr']
    assert not np.any(levels == Level.ERROR)
    assert np.all(ttr >= 3.0)
    # The steering gain is learned from the steady turn: r/δ of this truck is u/L (L = 5 m)
    # against the model's understeering articulated truck, so the gain falls below 1 for the
    # true steering and does not move without steering.
    learned = replay.health['model']['steering_gain']
    if gain == 0.0:
        assert learned == 1.0
    else:
        assert 0.5 <= learned <= 2.0 and learned != 1.0


@pytest.mark.parametrize('x_imu', [-2.0, -7.85, -11.6, -14.0])
def test_no_false_roll_wherever_the_imu_sits(tmp_path, x_imu):
    """No body roll in the drive: the estimated roll stays below 0.005 rad.

    The drive's point without lateral velocity is its unit's rear axle group (the drive tandem
    at -3.9 m for an IMU on the tractor, the semitrailer's tandem at -11.6 m behind the fifth
    wheel at -3.5 m), the estimator's kinematic reference (``attitude``)."""
    bag = tmp_path / 'drive'
    write_drive(bag, x_imu=x_imu, x_zero=-3.9 if x_imu > -3.5 else -11.6, duration=45.0)
    cfg = _config_with(tmp_path, position=[x_imu, 0.0, 1.3])
    replay = _replay(bag, cfg, tmp_path / 'out')
    assert np.max(np.abs(replay.table['roll'])) < 0.005


def test_real_robot_recording_raises_nothing(tmp_path):
    """The Jackal's IMU at 0-1 m/s: below ``warning.min_speed`` only the static load transfer
    counts, so vibration raises no level."""
    if not ROS1_BAG.exists():
        pytest.skip(f'{ROS1_BAG} not available')
    params = read_parameter_file(CONFIG)
    params['imu.frame_id'] = ''
    cfg = config_from_parameters(params, str(tmp_path / 'c.yaml'))
    from tank_slosh_ros.bag.topics import InputTopics
    replay = replay_bag(ROS1_BAG, cfg, tmp_path / 'out', ReplayOptions(
        plots=False, inputs=InputTopics(speed='/jackal_velocity_controller/odom')))[0]
    assert int(np.max(replay.table['level'])) == Level.OK


# -- pieces ---------------------------------------------------------------------------------
def _kalman_reference(a, b, h, d, q, r, w, p, steer, z, dt):
    """The textbook filter with ``scipy.linalg.expm`` (Van Loan's block form for Γ)."""
    n = len(w)
    big = np.zeros((n + 1, n + 1))
    big[:n, :n], big[:n, n] = a, b
    e = scipy.linalg.expm(big * dt)
    phi, gam = e[:n, :n], e[:n, n]
    w = phi @ w + gam * steer
    p = phi @ p @ phi.T + np.diag(q) * dt
    s = h @ p @ h.T + np.diag(r)
    k = p @ h.T @ np.linalg.inv(s)
    nu = z - h @ w - d * steer
    w = w + k @ nu
    p = (np.eye(n) - k @ h) @ p
    return w, p, float(nu @ np.linalg.solve(s, nu))


def test_kalman_step_matches_the_textbook_filter():
    """``kalman_step`` against the filter with the exact exponential.

    The ``h³`` Taylor series of ``Φ`` leaves ``(|A| h)⁴/24`` a step: ~1e-8 at the axle-free
    yaw plane's ``|A| h <= 0.02``, which over 20 steps and the cancellations of ``P``'s
    off-diagonal terms reaches ~2e-6 of ``max |P|``; the Joseph form equals ``(I - K H) P`` in
    exact arithmetic.  Tolerance 1e-5 of each quantity's scale."""
    cfg = config()
    model = CoupledModel(cfg.vehicle, cfg.tank)
    obs = YawObserver(model, cfg.settings.imu.position[0])
    a, b, h, d, *_ = obs.linear(15.0)
    rng = np.random.default_rng(3)
    w = rng.normal(0.0, 0.1, obs.n)
    p = np.diag(rng.uniform(0.01, 0.1, obs.n))
    w_ref, p_ref = w.copy(), p.copy()
    for _ in range(20):
        steer, z = 0.03, rng.normal(0.0, [0.05, 1.0])
        innov = np.zeros(4)
        nis = ek.kalman_step(a, b, h, d, obs.q, obs.r, w, p, steer, z[0], z[1], 0.005, innov,
                             math.inf)
        w_ref, p_ref, nis_ref = _kalman_reference(a, b, h, d, obs.q, obs.r, w_ref, p_ref,
                                                  steer, z, 0.005)
        np.testing.assert_allclose(w, w_ref, rtol=0.0, atol=1e-5 * np.max(np.abs(w_ref)))
        np.testing.assert_allclose(p, p_ref, rtol=0.0, atol=1e-5 * np.max(np.abs(p_ref)))
        assert nis == pytest.approx(nis_ref, rel=1e-5)


def test_observer_lateral_acceleration_is_the_yaw_planes_own():
    """The measurement row ``c A + u e_r`` at each unit's C.G., mass-weighted, equals the yaw
    plane's own mass-weighted lateral acceleration (``YawPlane.derivatives``): an independent
    check of the lever arms and of the sign of ``u γ`` on the semitrailer."""
    cfg = config()
    model = CoupledModel(cfg.vehicle, cfg.tank)
    yaw = model.yaw
    u = 15.0
    rng = np.random.default_rng(5)
    w = rng.normal(0.0, [0.05, 0.02, 0.01, 0.02])
    x = yaw.initial_state(u)
    x[4:] = w * 1e-3   # linear range
    _, a_y, _ = yaw.derivatives(x, 0.0, 0.0)
    total = 0.0
    for unit, x_cg in enumerate(yaw.unit_cg):
        obs = YawObserver(model, x_cg - (1e-9 if unit else 0.0))
        assert obs.on_trailer == bool(unit)
        h = obs.linear(u)[2]
        total += yaw.unit_mass[unit] * float(h[1] @ x[4:])
    assert total / yaw.mass == pytest.approx(a_y, rel=1e-4)


def test_equilibrium_path_ends_at_the_static_threshold():
    cfg = config()
    path = equilibrium_path(cfg.vehicle, cfg.tank, step=0.001)
    srt = static_rollover_threshold(cfg.vehicle, cfg.tank)
    # the continuation's 1 mrad grid misses the peak by O(step²) of a_y
    assert path['a_y'].max() / 9.80665 == pytest.approx(srt.srt, rel=2e-3)
    assert np.all(np.diff(path['a_y']) > 0.0) and np.all(np.diff(path['ltr']) > 0.0)
    assert path['ltr'][0] == 0.0 and path['ltr'][-1] > 0.9


def _steady_samples(cfg, *, speed, a_y, duration, rate=100.0, steer=0.0, spike=None):
    """A rigid steady turn (no roll, IMU at the config's point) as estimator inputs."""
    est = Estimator(cfg)
    outs = []
    r = a_y / speed
    for k in range(int(duration * rate)):
        t = 1.0 + k / rate
        est.update_steering(t, steer)
        est.update_speed(t, speed)
        f = (0.0, a_y, 9.80665)
        if spike is not None and abs(t - spike[0]) < 0.5 / rate:
            f = spike[1]
        outs.append(est.update_imu(ImuSample(
            stamp=t, frame_id=cfg.settings.imu.frame_id, orientation=(0, 0, 0, 1),
            orientation_covariance=NO_ORIENTATION, angular_velocity=(0.0, 0.0, r),
            linear_acceleration=f)))
    return est, outs


def test_one_sample_spike_raises_no_level():
    """A 10 ms accelerometer spike in straight driving: 3 g sideways is refused as implausible
    (a jump of the horizontal specific force); 0.8 g sideways passes the plausibility check,
    but the LTR that warns is low-passed to 3 Hz and a level needs 50 ms: OK throughout."""
    cfg = config()
    est, outs = _steady_samples(cfg, speed=15.0, a_y=0.0, duration=4.0,
                                spike=(2.0, (0.0, 30.0, 9.80665)))
    assert est.health()['imu']['rejected'] == {'implausible': 1}
    assert all(o.level == Level.OK for o in outs if o is not None)
    est, outs = _steady_samples(cfg, speed=15.0, a_y=0.0, duration=4.0,
                                spike=(2.0, (0.0, 8.0, 9.80665)))
    assert all(o is not None and o.level == Level.OK for o in outs)
    assert max(abs(o.ltr) for o in outs) > 0.2      # the raw estimate did see the spike


def test_walking_pace_vibration_raises_no_level():
    """At 1 m/s, ±6 m/s² of lateral vibration at 10 Hz (a raw LTR above 0.6): below
    ``warning.min_speed`` only the 0.2 Hz static load transfer counts: OK throughout."""
    cfg = config()
    est = Estimator(cfg)
    raw = []
    for k in range(800):
        t = 1.0 + k / 200.0
        est.update_steering(t, 0.0)
        est.update_speed(t, 1.0)
        out = est.update_imu(ImuSample(
            stamp=t, frame_id=cfg.settings.imu.frame_id, orientation=(0, 0, 0, 1),
            orientation_covariance=NO_ORIENTATION, angular_velocity=(0.0, 0.0, 0.0),
            linear_acceleration=(0.0, 6.0 * math.sin(2.0 * math.pi * 10.0 * t), 9.80665)))
        assert out.level == Level.OK
        raw.append(abs(out.ltr))
    assert max(raw) > 0.6      # the raw estimate would have warned


@pytest.mark.parametrize('truth', [0.8, 1.25])
def test_steering_gain_converges(truth):
    """A rigid steady turn whose yaw rate is ``truth`` times what the model gives for the
    measured steering: the learned gain reaches it within 5 % in 60 s."""
    cfg = config()
    model = CoupledModel(cfg.vehicle, cfg.tank)
    obs = YawObserver(model, cfg.settings.imu.position[0])
    speed, a_y = 15.0, 1.5
    steer = (a_y / speed) / (truth * obs.linear(speed)[4][0])
    est, _ = _steady_samples(cfg, speed=speed, a_y=a_y, duration=60.0, steer=steer)
    gain = est.health()['model']['steering_gain']
    assert gain == pytest.approx(truth, rel=0.05)


@pytest.mark.parametrize('axis, value', [(0, 9.8), (0, -9.8), (1, 9.8), (1, -9.8),
                                         (2, -9.8)])
def test_mounting_diagnosis_names_the_axis_and_a_rotation_that_fixes_it(axis, value):
    f = [0.0, 0.0, 0.0]
    f[axis] = value
    text = Mounting((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)).diagnose(f)
    assert f"IMU's {'+' if value > 0 else '-'}{'xyz'[axis]} axis" in text
    rotation = [float(v) for v in text.split('imu.rotation [')[1].split(']')[0].split(',')]
    fixed = Mounting(rotation, (0.0, 0.0, 0.0)).rotate(f)
    np.testing.assert_allclose(fixed, (0.0, 0.0, 9.8), atol=1e-4)


# -- a truck that differs from its configuration (slow: five simulated drives) ---------------
LIFTING = ('j_turn', 'double_lane_change', 'paper_lane_change', 'sine_with_dwell', 'ramp_steer')
"""The shipped lifting drives of the README's lead-time table."""


@pytest.mark.slow
def test_a_truck_that_differs_from_its_config_is_warned_in_time(tmp_path):
    """Synthesised with tyres 25 % stiffer in cornering, the sprung C.G. 8 cm higher and a 5 %
    denser liquid; validated with the shipped configuration: every lifting drive warned at
    least 0.9 s before its first wheel lift, none missed, and a gentle lane change (10 m/s)
    raises no ERROR.  (The J-turn's lead is the shortest: 0.96 s, 1.01 s before predictions
    moved to a grid fixed in stamp time; a lead is resolved to one 0.1 s prediction period,
    hence the bound one period below the shortest seen.)"""
    from tank_slosh_ros.bag.synth import write_synthetic_bag
    from tank_slosh_ros.bag.validate import ValidateOptions, validate_bag

    params = read_parameter_file(CONFIG)
    params['axles.cornering_stiffness'] = [1.25 * c for c in
                                           params['axles.cornering_stiffness']]
    params['vehicle.sprung_cg_height'] += 0.08
    params['tank.liquid_density'] *= 1.05
    truck = config_from_parameters(params, 'differing truck')
    for name in LIFTING:
        bag = tmp_path / name
        write_synthetic_bag(truck, name, bag)
        report, _ = validate_bag(bag, config(), tmp_path / 'out', ValidateOptions(plots=False))
        m = report['metrics']
        assert m['lifts'] > 0 and m['missed'] == 0, name
        assert m['lead_min'] >= 0.9, (name, m['lead_min'])
    bag = tmp_path / 'gentle'
    write_synthetic_bag(truck, 'paper_lane_change', bag, speed=10.0)
    report, _ = validate_bag(bag, config(), tmp_path / 'out', ValidateOptions(plots=False))
    assert report['metrics']['lifts'] == 0
    assert report['model']['status'] in ('ok', 'warn')
    assert not any(w['level'] == 'ERROR' for w in report['intervals']), report['intervals']


def test_a_sideways_imu_is_diagnosed_with_its_fix(tmp_path, capsys):
    """An IMU on its side (gravity on its +y) with ``imu.rotation`` left at zero: every sample
    is refused, the one error line and the bag's ``summary.json`` name the axis and the
    rotation that fixes it, and with that rotation the same bag replays."""
    from tank_slosh_ros.cli import main

    bag = tmp_path / 'side'
    write_drive(bag, gravity_axis=1, duration=10.0, rate=100.0)
    assert main(['replay', str(bag), '--config', str(CONFIG), '--out', str(tmp_path / 'a'),
                 '--no-plots']) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "gravity lies on the IMU's +y axis" in err[0]
    assert 'imu.rotation [1.5708, 0.0000, 0.0]' in err[0]
    import json
    summary = json.loads((tmp_path / 'a' / 'side' / 'summary.json').read_text())
    assert summary['status'] == 'failed' and 'imu.rotation [1.5708' in summary['error']
    assert summary['health']['model']['status'] == 'error'
    fixed = tmp_path / 'fixed.yaml'
    fixed.write_text(CONFIG.read_text().replace('rotation: [0.0, 0.0, 0.0]',
                                                'rotation: [1.5707963267948966, 0.0, 0.0]'))
    assert main(['replay', str(bag), '--config', str(fixed), '--out', str(tmp_path / 'b'),
                 '--no-plots']) == 0


def test_issue12_a_bag_with_frozen_imu_stamps_is_no_result(tmp_path, capsys):
    """Item 10: every IMU stamp equal (one estimate, the rest duplicates) fails with one line
    and a non-zero status instead of replaying "ok"."""
    from tank_slosh_ros.cli import main

    bag = tmp_path / 'frozen'
    write_drive(bag, frozen_stamps=True, duration=5.0, rate=100.0)
    assert main(['replay', str(bag), '--config', str(CONFIG), '--out', str(tmp_path / 'o'),
                 '--no-plots']) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and 'accepted only 1 of the 500 IMU samples' in err[0]
    assert 'duplicate 499' in err[0]


def test_issue12_a_drive_whose_state_went_non_finite_fails(tmp_path, capsys, monkeypatch):
    """Self-check at the replay: a drive in which the estimator's state went non-finite (here
    made so after its first sample, the one ``update_imu`` takes itself: the replay's compiled
    block loop takes the next, as a defect in a kernel would) fails with one line and a
    non-zero status, and its summary.json says why, instead of a result that looks fine."""
    import json

    from tank_slosh_ros.cli import main

    bag = tmp_path / 'drive'
    write_drive(bag, duration=5.0, rate=100.0)
    update = Estimator._update_imu      # update_imu's body, which the block's first sample takes

    def poisoned(self, sample, held, present):
        out = update(self, sample, held, present)
        if self._accepted == 1 and not getattr(self, '_poisoned', False):
            self._poisoned = True       # (each estimator once: the warm-up's too)
            self._st[:] = math.nan
        return out

    monkeypatch.setattr(Estimator, '_update_imu', poisoned)
    out = tmp_path / 'o'
    assert main(['replay', str(bag), '--config', str(CONFIG), '--out', str(out),
                 '--no-plots']) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "state went non-finite 1 times" in err[0]
    summary = json.loads((out / 'drive' / 'summary.json').read_text())
    assert 'non-finite' in json.dumps(summary)
