"""The estimator: wrench, LTR, bad inputs, determinism, degradation, staleness, mounting."""

import math
from pathlib import Path

import pytest

from tank_slosh_ros.config import config_from_parameters, read_parameter_file
from tank_slosh_ros.errors import ConfigError
from tank_slosh_ros.estimator import Estimator, EstimatorOutput, ImuSample, Level
from tank_slosh_ros.physics.sections import G0

CONFIG = Path(__file__).resolve().parents[1] / 'config'
NO_ORIENTATION = (-1.0,) + (0.0,) * 8
WITH_ORIENTATION = (1e-4, 0.0, 0.0, 0.0, 1e-4, 0.0, 0.0, 0.0, 1e-4)


def make_config(name='tank_semitrailer.yaml', **overrides):
    params = read_parameter_file(CONFIG / name)
    params.update(overrides)
    return config_from_parameters(params, name)


@pytest.fixture(scope='module')
def semitrailer():
    # IMU at the base_link origin: the stream below is the specific force there.
    return make_config(**{'imu.position': [0.0, 0.0, 0.0]})


def roll_quaternion(phi):
    return (math.sin(0.5 * phi), 0.0, 0.0, math.cos(0.5 * phi))


def sample(t, f, w=(0.0, 0.0, 0.0), *, roll=None, frame='imu_link', q=None, cov=None):
    if roll is not None:
        q, cov = roll_quaternion(roll), WITH_ORIENTATION
    return ImuSample(t, frame, q or (0.0, 0.0, 0.0, 1.0), cov or NO_ORIENTATION, tuple(w),
                     tuple(f))


def turn_force(a_y, phi):
    """Specific force at base_link of a body rolled by phi in a steady turn at a_y."""
    s, c = math.sin(phi), math.cos(phi)
    return (0.0, c * a_y + s * G0, c * G0 - s * a_y)


def smooth(t, t0, t1):
    """0 before t0, 1 after t1, a half cosine between."""
    x = min(max((t - t0) / (t1 - t0), 0.0), 1.0)
    return 0.5 * (1.0 - math.cos(math.pi * x))


def feed_steady_turn(est, *, a_y, phi, speed, duration, rate=100.0, orientation=True):
    out = None
    n = int(duration * rate)
    for k in range(1, n + 1):
        t = k / rate
        s = smooth(t, 1.0, 4.0)
        yaw = s * a_y / speed
        ph = s * phi
        w = (0.0, yaw * math.sin(ph), yaw * math.cos(ph))
        out = est.update_imu(sample(t, turn_force(s * a_y, ph), w,
                                    roll=ph if orientation else None))
        assert out is not None
    return out


def closed_form_wrench(cfg, f_o, w):
    """Quasi-static liquid wrench about base_link from sections.liquid_centroid (exact C.G.)."""
    v, tank = cfg.vehicle, cfg.tank
    force = [0.0, 0.0, 0.0]
    moment = [0.0, 0.0, 0.0]
    for i, c in enumerate(tank.compartments):
        m = tank.liquid_mass(i)
        r = (v.tank_x_front + c.x_centre, 0.0, v.tank_centre_height)
        wr = (w[1] * r[2] - w[2] * r[1], w[2] * r[0] - w[0] * r[2], w[0] * r[1] - w[1] * r[0])
        cen = (w[1] * wr[2] - w[2] * wr[1], w[2] * wr[0] - w[0] * wr[2],
               w[0] * wr[1] - w[1] * wr[0])
        f = [f_o[j] + cen[j] for j in range(3)]
        y, z = tank.section.liquid_centroid(c.fill, f[1], f[2])
        pos = (r[0], y, r[2] + z)
        fl = [-m * fj for fj in f]
        for j in range(3):
            force[j] += fl[j]
        moment[0] += pos[1] * fl[2] - pos[2] * fl[1]
    return force, moment


def test_at_rest_no_load_transfer(semitrailer):
    est = Estimator(semitrailer)
    for k in range(1, 301):
        out = est.update_imu(sample(k * 0.01, (0.0, 0.0, G0), roll=0.0))
    m = semitrailer.tank.total_liquid_mass
    assert isinstance(out, EstimatorOutput)
    assert out.force[2] == pytest.approx(-m * G0, rel=1e-12)
    assert abs(out.force[0]) < 1e-6 and abs(out.force[1]) < 1e-6
    assert abs(out.ltr) < 1e-12 and all(abs(g) < 1e-12 for g in out.ltr_groups)
    assert out.level == Level.OK and out.roll == 0.0
    assert out.imu_only and math.isnan(out.predicted_peak_ltr) and out.ttr == math.inf
    assert out.fills == (0.6, 0.6, 0.6)
    assert all(abs(a) < 1e-12 for a in out.free_surface_angle)


def test_steady_turn_wrench_settles_to_quasi_static(semitrailer):
    est = Estimator(semitrailer)
    a_y, phi, speed = 2.0, 0.03, 15.0
    out = feed_steady_turn(est, a_y=a_y, phi=phi, speed=speed, duration=60.0)
    m = semitrailer.tank.total_liquid_mass
    # the liquid pushes on the vehicle towards the outside of the (left) turn
    assert out.force[1] < 0.0
    f_o = turn_force(a_y, phi)
    r = a_y / speed
    w = (0.0, r * math.sin(phi), r * math.cos(phi))
    force, moment = closed_form_wrench(semitrailer, f_o, w)
    # slosh damping 2 % with the half-cosine ramp: what is left of the transient after 56 s
    # is below 0.3 % of the force
    assert out.force[1] == pytest.approx(force[1], rel=3e-3)
    assert out.force[2] == pytest.approx(force[2], rel=1e-4)
    assert out.moment[0] == pytest.approx(moment[0], rel=1e-2, abs=0.003 * m * G0)
    # without roll F_y is -m a_y
    est = Estimator(semitrailer)
    out = feed_steady_turn(est, a_y=a_y, phi=0.0, speed=speed, duration=60.0)
    centripetal = closed_form_wrench(semitrailer, turn_force(a_y, 0.0),
                                     (0.0, 0.0, a_y / speed))[0][1] + m * a_y
    assert out.force[1] == pytest.approx(-m * a_y + centripetal, rel=3e-3)
    assert out.force[1] == pytest.approx(-m * a_y, rel=0.02)
    assert out.lateral_acceleration == pytest.approx(a_y, rel=1e-9)


def test_rigid_vehicle_ltr_closed_form():
    # paper truck: both tracks 4 m; a full tank is rigid cargo at the section centre
    cfg = make_config('paper_truck.yaml', **{'tank.fill': [1.0], 'imu.position': [0.0] * 3})
    v, m_l = cfg.vehicle, cfg.tank.total_liquid_mass
    masses = [(v.sprung_mass, v.sprung_cg_height), (m_l, v.tank_centre_height)]
    m_u, h_u, h_r, track = v.unsprung_mass, v.unsprung_cg_height, v.roll_axis_height, 4.0
    total = sum(m for m, _ in masses) + m_u
    for a_y, phi in ((1.0, 0.0), (2.5, 0.0), (2.0, 0.04), (-3.0, -0.06)):
        est = Estimator(cfg)
        out = None
        for k in range(1, 6):
            out = est.update_imu(sample(k * 0.01, turn_force(a_y, phi), roll=phi))
        # world frame: sprung points rolled by phi about the roll axis, axles upright
        moment = m_u * h_u * a_y
        for m, h in masses:
            y = -(h - h_r) * math.sin(phi)
            z = h_r + (h - h_r) * math.cos(phi)
            moment += m * (z * a_y - y * G0)
        expected = 2.0 * moment / (track * total * G0)
        assert out.ltr == pytest.approx(expected, rel=1e-9), (a_y, phi)
        # per group: the moment shared by tyre roll stiffness, over the group's load
        loads = est.load.static
        shares = [a.tyre_stiffness for a in v.axle_groups]
        delta = [expected * total * G0 * k / sum(shares) for k in shares]  # ΔF = s M/(T/2)
        expected_groups = [d / w for d, w in zip(delta, loads, strict=True)]
        assert out.ltr_groups == pytest.approx(expected_groups, rel=1e-9)
        assert sum(g * w for g, w in zip(out.ltr_groups, loads, strict=True)) / sum(loads) == \
            pytest.approx(out.ltr, rel=1e-12)
    # at zero roll that is 2 h a_y / (T g)
    h_cg = (sum(m * h for m, h in masses) + m_u * h_u) / total
    est = Estimator(cfg)
    out = est.update_imu(sample(0.01, turn_force(2.0, 0.0), roll=0.0))
    assert out.ltr == pytest.approx(2.0 * h_cg * 2.0 / (track * G0), rel=1e-9)


def _after_gap(est, t, f, *, roll):
    """The output at ``t`` after a stamp gap: the sample at ``t - 0.01`` s is held back
    (``ahead``), the one at ``t`` confirms the new time line."""
    assert est.update_imu(sample(t - 0.01, f, roll=roll)) is None
    return est.update_imu(sample(t, f, roll=roll))


def test_ltr_saturates_group_by_group(semitrailer):
    est = Estimator(semitrailer)
    out = est.update_imu(sample(0.01, turn_force(9.0, 0.1), roll=0.1))
    assert out.ltr == 1.0 and out.ltr_groups == (1.0, 1.0, 1.0)
    # the other side after a gap (a jump from +9 to -9 m/s² within 10 ms is refused as
    # implausible: test_issue12_*)
    out = _after_gap(est, 0.7, turn_force(-9.0, -0.1), roll=-0.1)
    assert out.ltr == -1.0 and out.ltr_groups == (-1.0, -1.0, -1.0)
    out = _after_gap(est, 1.5, turn_force(4.0, 0.05), roll=0.05)
    assert 0.0 < out.ltr < 1.0 and all(-1.0 <= g <= 1.0 for g in out.ltr_groups)


def counts(est, key='rejected'):
    return est.health()['imu'][key]


def test_bad_imu_samples_are_rejected_and_counted(semitrailer):
    est = Estimator(semitrailer)
    good = sample(1.0, (0.0, 0.0, G0))
    assert est.update_imu(good) is not None
    cases = [
        (sample(1.01, (math.nan, 0.0, G0)), 'non_finite'),
        (sample(1.01, (0.0, 0.0, G0), (math.inf, 0.0, 0.0)), 'non_finite'),
        (sample(0.0, (0.0, 0.0, G0)), 'bad_stamp'),
        (sample(math.nan, (0.0, 0.0, G0)), 'bad_stamp'),
        (sample(-3.0, (0.0, 0.0, G0)), 'bad_stamp'),
        (sample(1.0, (0.0, 0.0, G0)), 'duplicate'),
        (sample(0.99, (0.0, 0.0, G0)), 'backwards'),
        (good._replace(stamp=1.01, linear_acceleration=(0.0, 9.8)), 'malformed'),
        (sample(1.01, (0.0, 0.0, G0), frame='base_link'), 'wrong_frame'),
    ]
    for bad, reason in cases:
        before = counts(est).get(reason, 0)
        assert est.update_imu(bad) is None, reason
        assert counts(est)[reason] == before + 1, reason
    assert "frame_id 'base_link' is not imu.frame_id 'imu_link'" in \
        est.health()['imu']['last_error']
    # a stream in the wrong frame: health 'error' after ten in a row, STALE says why
    for k in range(10):
        est.update_imu(sample(1.02 + k * 0.01, (0.0, 0.0, G0), frame='imu'))
    assert est.health()['imu']['status'] == 'error'
    assert "frame_id 'imu'" in est.health()['imu']['message']
    stale = est.check_stale(1.6)
    assert stale.level == Level.STALE and "frame_id 'imu' is not" in stale.reason
    # good data after all that is taken from its second sample (0.61 s after the last
    # accepted one: the first is held back until the next confirms the new time line)
    assert est.update_imu(sample(1.61, (0.0, 0.0, G0))) is None
    out = est.update_imu(sample(1.62, (0.0, 0.0, G0)))
    assert out is not None and out.stamp == 1.62 and out.level_changed
    assert est.health()['imu']['status'] == 'ok'


def test_orientation_cases(semitrailer):
    est = Estimator(semitrailer)
    f = turn_force(0.0, 0.05)  # parked on a 0.05 rad cross slope
    out = est.update_imu(sample(0.01, f, roll=0.05))
    assert out.roll == pytest.approx(0.05, abs=1e-12)
    # all-zero quaternion with a valid covariance: the filter takes over from the last roll
    out = est.update_imu(sample(0.02, f, q=(0.0, 0.0, 0.0, 0.0), cov=WITH_ORIENTATION))
    assert out is not None and counts(est, 'events')['bad_orientation'] == 1
    assert out.roll == pytest.approx(0.05, abs=1e-3)
    # no orientation (covariance -1): the filter, converging on the accelerometer's roll
    for k in range(3, 1003):
        out = est.update_imu(sample(k * 0.01, f))
    assert counts(est, 'events')['no_orientation'] == 1000
    assert out.roll == pytest.approx(0.05, abs=1e-6)
    # a non-finite quaternion is ignored too
    out = est.update_imu(sample(10.04, f, q=(math.nan, 0.0, 0.0, 1.0), cov=WITH_ORIENTATION))
    assert out is not None and counts(est, 'events')['bad_orientation'] == 2


def test_gap_and_bag_loop_reset_the_state(semitrailer):
    est = Estimator(semitrailer)
    for k in range(1, 201):
        t = k * 0.01
        est.update_steering(t, 0.0)
        est.update_speed(t, 10.0)
        out = est.update_imu(sample(t, turn_force(3.0 * smooth(t, 0.5, 1.0), 0.0), roll=0.0))
    assert abs(out.free_surface_angle[0]) > 0.05
    # forward jump of 5 s: the first such sample is held back, the second confirms the new
    # time line and the state restarts from equilibrium under it
    f = turn_force(1.0, 0.0)
    assert est.update_imu(sample(6.99, f, roll=0.0)) is None
    assert counts(est)['ahead'] == 1 and 'gap_reset' not in counts(est, 'events')
    out = est.update_imu(sample(7.0, f, roll=0.0))
    assert out is not None and counts(est, 'events')['gap_reset'] == 1
    assert out.free_surface_angle[0] == pytest.approx(math.atan2(f[1], f[2]), abs=1e-12)
    assert out.imu_only  # steering and speed are 5 s old
    # the bag loops: stamps go back to the start; the first such sample is held back, the
    # second confirms the new time line
    assert est.update_imu(sample(0.01, (0.0, 0.0, G0), roll=0.0)) is None
    assert counts(est)['backwards'] == 1
    est.update_steering(0.015, 0.0)
    est.update_speed(0.015, 10.0)
    out = est.update_imu(sample(0.02, (0.0, 0.0, G0), roll=0.0))
    assert out is not None and counts(est, 'events')['timeline_reset'] == 1
    assert est.health()['steering']['rejected'].get('timeline_reset') == 1
    assert not out.imu_only and out.has_prediction
    # a single stray stamp far in the past is rejected without resetting anything
    for k in range(3, 100):
        out = est.update_imu(sample(k * 0.01, (0.0, 0.0, G0), roll=0.0))
    assert est.update_imu(sample(0.2, (0.0, 0.0, G0), roll=0.0)) is None  # 0.79 s back
    assert est.update_imu(sample(1.0, (0.0, 0.0, G0), roll=0.0)) is not None
    assert counts(est)['backwards'] == 2 and counts(est, 'events')['timeline_reset'] == 1
    # and so is a single stray stamp far ahead (before, it restarted the state, and the valid
    # samples after it were refused as going backwards)
    assert est.update_imu(sample(1000.0, (0.0, 0.0, G0), roll=0.0)) is None
    for k in range(101, 110):
        assert est.update_imu(sample(k * 0.01, (0.0, 0.0, G0), roll=0.0)) is not None
    assert counts(est)['ahead'] == 2 and counts(est, 'events')['gap_reset'] == 1


def test_prediction_failure_is_reported(semitrailer, monkeypatch):
    est = Estimator(semitrailer)

    def fail(*args, **kwargs):
        raise ArithmeticError('integration failed: step size too small')

    monkeypatch.setattr(est.predictor, 'predict', fail)
    est.update_steering(0.01, 0.01)
    est.update_speed(0.01, 20.0)
    out = est.update_imu(sample(0.01, (0.0, 0.0, G0)))
    assert out is not None and not out.has_prediction and out.level == Level.OK
    model = est.health()['model']
    assert model['status'] == 'error' and 'step size too small' in model['message']
    assert model['prediction_errors'] == 1


def test_gravity_on_the_wrong_axis(semitrailer):
    est = Estimator(semitrailer)
    # an NED-style IMU (gravity reported as -z), then one mounted on its side
    for t, f in ((0.01, (0.0, 0.0, -G0)), (0.02, (0.0, 0.0, -G0)), (0.03, (G0, 0.0, 0.0))):
        assert est.update_imu(sample(t, f)) is None
    health = est.health()['imu']
    assert health['status'] == 'error' and 'REP 145' in health['message']
    assert health['rejected']['gravity'] == 3
    stale = est.check_stale(0.04)
    assert stale.level == Level.STALE and 'REP 145' in stale.reason
    # gravity-compensated acceleration (no gravity in it)
    est2 = Estimator(semitrailer)
    assert est2.update_imu(sample(0.01, (0.1, 0.2, 0.0))) is None
    assert est2.health()['imu']['status'] == 'error'
    # recovery: right data again, after the low-pass has turned
    outs = [est.update_imu(sample(0.03 + k * 0.01, (0.0, 0.0, G0))) for k in range(1, 200)]
    first = next(i for i, o in enumerate(outs) if o is not None)
    assert 0 < first < 100 and all(o is not None for o in outs[first:])
    assert est.health()['imu']['status'] == 'ok'
    assert outs[-1].force[2] == pytest.approx(-semitrailer.tank.total_liquid_mass * G0)
    assert outs[first].level_changed and outs[first].level == Level.OK


def test_bad_steering_speed_fill_are_counted(semitrailer):
    est = Estimator(semitrailer)
    est.update_steering(1.0, math.nan)
    est.update_steering(1.0, 3.0)
    est.update_speed(1.0, math.inf)
    est.update_speed(0.0, 10.0)
    est.update_fill(1.0, [0.5, 0.5])
    est.update_fill(1.0, [0.5, 1.5, 0.5])
    h = est.health()
    assert h['steering']['rejected'] == {'non_finite': 1, 'out_of_range': 1}
    assert h['steering']['status'] == 'error'
    assert h['speed']['rejected'] == {'non_finite': 1, 'bad_stamp': 1}
    assert h['fill']['rejected'] == {'wrong_length': 1, 'out_of_range': 1}
    assert h['fill']['status'] == 'error' and h['fill']['fills'] == [0.6, 0.6, 0.6]


def test_fill_update_changes_the_liquid(semitrailer):
    est = Estimator(semitrailer)
    est.update_imu(sample(0.01, (0.0, 0.0, G0)))
    m0 = -est.update_imu(sample(0.02, (0.0, 0.0, G0))).force[2] / G0
    est.update_fill(0.025, [0.6, 0.6, 0.605])  # inside the dead band: no rebuild
    assert est.update_imu(sample(0.03, (0.0, 0.0, G0))).fills == (0.6, 0.6, 0.6)
    est.update_fill(0.035, [0.6, 0.6, 0.3])
    out = est.update_imu(sample(0.04, (0.0, 0.0, G0)))
    assert out.fills == (0.6, 0.6, 0.3)
    tank = semitrailer.tank
    assert -out.force[2] / G0 == pytest.approx(m0 - 0.3 * tank.liquid_mass(2) / 0.6, rel=1e-9)
    assert est.health()['fill']['message'].startswith('fill from the topic')


def run_mixed(est):
    """A stream with everything: steering, speed, a fill change, bad samples, a gap."""
    outs = []
    for k in range(1, 400):
        t = k * 0.005
        if k % 4 == 0:
            est.update_steering(t, 0.03 * smooth(t, 0.3, 0.8))
            est.update_speed(t, 18.0)
        if k == 200:
            est.update_fill(t, [0.5, 0.6, 0.6])
        if k == 300:
            outs.append(est.update_imu(sample(t, (math.nan, 0.0, G0))))
        a_y = 2.5 * smooth(t, 0.5, 1.2)
        phi = 0.04 * smooth(t, 0.6, 1.3)
        w = (0.02 * math.sin(3.0 * t), 0.0, a_y / 18.0)
        outs.append(est.update_imu(sample(t, turn_force(a_y, phi), w)))
        if k % 50 == 0:
            outs.append(est.check_stale(t + 0.001))
    outs.append(est.check_stale(5.0))
    return outs


def test_determinism(semitrailer):
    a, b = Estimator(semitrailer), Estimator(semitrailer)
    ra, rb = run_mixed(a), run_mixed(b)
    assert [repr(o) for o in ra] == [repr(o) for o in rb]
    assert any(o is not None and o.has_prediction for o in ra)
    assert repr(a.health()) == repr(b.health())


def test_present_hook_gives_the_outputs_wrench_and_ltr_before_the_prediction(semitrailer):
    """``update_imu(present=...)``: called once per accepted sample with exactly the output's
    wrench and LTR, before the sample's prediction runs (the prediction count seen from inside
    the hook is the one before the call); never for a rejected sample; the outputs are those
    without the hook."""
    plain, hooked = Estimator(semitrailer), Estimator(semitrailer)
    seen, counts = [], []

    def present(wrench, ltr):
        seen.append((tuple(wrench), ltr, _predictions(hooked)))

    update = hooked.update_imu

    imu_outs = []

    def with_hook(sample):
        counts.append(_predictions(hooked))
        imu_outs.append(update(sample, present=present))
        counts.append(_predictions(hooked))
        return imu_outs[-1]

    hooked.update_imu = with_hook
    outs = run_mixed(hooked)
    assert [repr(o) for o in outs] == [repr(o) for o in run_mixed(plain)]
    accepted = [o for o in imu_outs if o is not None]
    assert len(seen) == len(accepted) < len(imu_outs)             # rejected ones: no call
    assert [(w, ltr) for w, ltr, _ in seen] == [(o.force + o.moment, o.ltr) for o in accepted]
    before, after = counts[0::2], counts[1::2]
    predicting = [k for k in range(len(before)) if after[k] > before[k]]
    assert len(predicting) > 5
    hook_counts = iter(n for _, _, n in seen)
    for k in range(len(before)):
        if imu_outs[k] is not None:
            assert next(hook_counts) == before[k], k


def _predictions(est):
    return est.health()['model']['predictions']


def test_imu_only_degradation_and_recovery(semitrailer):
    est = Estimator(semitrailer)
    out = est.update_imu(sample(0.01, (0.0, 0.0, G0)))
    assert out.imu_only and 'IMU only: no steering and no speed' in out.reason
    assert est.health()['model']['imu_only']
    est.update_steering(0.015, 0.0)
    out = est.update_imu(sample(0.02, (0.0, 0.0, G0)))
    assert out.imu_only and 'no speed' in out.reason and 'no steering' not in out.reason
    est.update_speed(0.025, 15.0)
    out = est.update_imu(sample(0.03, (0.0, 0.0, G0)))
    assert not out.imu_only and out.has_prediction
    assert out.predicted_peak_ltr < 0.05 and out.ttr == math.inf
    assert est.health()['steering']['status'] == 'ok'
    # steering stops: after input_timeout (0.5 s) the estimate is IMU-only again
    for k in range(4, 60):
        est.update_speed(k * 0.01, 15.0)
        out = est.update_imu(sample(k * 0.01, (0.0, 0.0, G0)))
    assert out.imu_only and math.isnan(out.predicted_peak_ltr) and out.ttr == math.inf
    assert est.health()['steering']['status'] == 'stale'
    assert 'no prediction' in est.health()['model']['message']


def test_stale_and_recovery(semitrailer):
    est = Estimator(semitrailer)
    first = est.check_stale(0.5)
    assert first.level == Level.STALE and first.reason == 'no IMU data received'
    assert est.check_stale(0.6) is None  # no change, no output
    out = est.update_imu(sample(1.0, (0.0, 0.0, G0)))
    assert out.level == Level.OK and out.level_changed
    assert est.check_stale(1.3) is None
    stale = est.check_stale(1.6)
    assert stale.level == Level.STALE and stale.level_changed and stale.stamp == 1.6
    assert 'no IMU data for 0.60 s' in stale.reason
    assert est.health()['imu']['status'] == 'stale'
    # 0.7 s after the last sample: held back until the next one confirms the time line
    assert est.update_imu(sample(1.7, (0.0, 0.0, G0))) is None
    out = est.update_imu(sample(1.71, (0.0, 0.0, G0)))
    assert out.level == Level.OK and out.level_changed


def test_mounting_rotation_and_lever_arm():
    # Both IMUs on the semitrailer (behind the fifth wheel at -3.5 m): the attitude filter's
    # kinematic reference is the unit's own (the point without lateral velocity), so the two
    # see the same rigid body only on the same unit.
    base = make_config(**{'imu.position': [-5.0, 0.0, 0.0]})
    # IMU turned upside down and backwards (yaw pi, roll pi) 8 m behind and 1.3 m up
    turned = make_config(**{'imu.rotation': [math.pi, 0.0, math.pi],
                            'imu.position': [-8.0, 0.5, 1.3]})
    a, b = Estimator(base), Estimator(turned)
    r = (-3.0, 0.5, 1.3)   # from the base IMU
    outs_a, outs_b = [], []
    for k in range(1, 300):
        t = k * 0.01
        w = (0.05, 0.01, 0.15)  # constant: ω̇ = 0, so the lever arm is exact
        f_o = turn_force(2.0 * smooth(t, 0.2, 1.0), 0.02)
        wr = (w[1] * r[2] - w[2] * r[1], w[2] * r[0] - w[0] * r[2], w[0] * r[1] - w[1] * r[0])
        cen = (w[1] * wr[2] - w[2] * wr[1], w[2] * wr[0] - w[0] * wr[2],
               w[0] * wr[1] - w[1] * wr[0])
        f_imu = [f_o[j] + cen[j] for j in range(3)]
        # IMU axes: x back, y left... R = Rz(pi) Rx(pi) maps (x, y, z) -> (-x, y, -z)
        outs_a.append(a.update_imu(sample(t, f_o, w)))
        outs_b.append(b.update_imu(sample(t, (-f_imu[0], f_imu[1], -f_imu[2]),
                                          (-w[0], w[1], -w[2]))))
    for oa, ob in zip(outs_a, outs_b, strict=True):
        assert ob.force == pytest.approx(oa.force, rel=1e-9, abs=1e-6)
        assert ob.moment == pytest.approx(oa.moment, rel=1e-9, abs=1e-5)
        assert ob.ltr == pytest.approx(oa.ltr, rel=1e-9, abs=1e-12)


def test_needs_a_vehicle():
    with pytest.raises(ConfigError, match='describes a tank only'):
        Estimator(make_config('paper_tank_ellipse_2400x1800.yaml'))


def test_rigid_truck_predicts_too():
    # a single unit: two yaw-plane states in the observer instead of four
    est = Estimator(make_config('paper_truck.yaml'))
    out = None
    for k in range(1, 120):
        t = k * 0.01
        est.update_steering(t, 0.05 * smooth(t, 0.1, 0.5))
        est.update_speed(t, 8.3)
        out = est.update_imu(sample(t, (0.0, 0.0, G0), roll=0.0))
    assert not out.imu_only and out.has_prediction
    assert 0.0 < out.predicted_peak_ltr <= 1.0
    assert est.health()['model']['status'] == 'ok'
    assert est.health()['model']['predictions'] == 12


# -- issue 12: one bad sample must not disable the monitor -----------------------------------
def _drive(est, stamps, *, f=(0.0, 1.5, G0), w=(0.0, 0.0, 0.1)):
    outs = []
    for t in stamps:
        est.update_steering(t, 0.01)
        est.update_speed(t, 15.0)
        outs.append(est.update_imu(sample(t, f, w)))
    return outs


@pytest.mark.parametrize('bad', [
    {'w': (1.0e3, 0.0, 0.0)},            # item 1: a huge roll rate
    {'w': (0.0, 0.0, 100.0)},            # item 1: a huge yaw rate
    {'f': (0.0, 0.0, 1.0e4)},            # item 2: a huge specific force
    {'f': (0.0, 0.0, 0.0)},              # item 3: an all-zero dropout
    {'f': (0.0, 0.0, -0.0)},             # item 3: z = -0.0
])
def test_issue12_one_implausible_sample_is_refused_and_changes_nothing(semitrailer, bad):
    """Items 1-3: the sample is refused before any state sees it, so the outputs after it are
    those of the same drive without it, bit for bit."""
    stamps = [1.0 + k * 0.01 for k in range(200)]
    ref, est = Estimator(semitrailer), Estimator(semitrailer)
    a = _drive(ref, stamps)
    b = _drive(est, stamps[:100])
    t = stamps[99] + 0.005
    est.update_steering(t, 0.01)
    est.update_speed(t, 15.0)
    assert est.update_imu(sample(t, bad.get('f', (0.0, 1.5, G0)),
                                 bad.get('w', (0.0, 0.0, 0.1)))) is None
    assert est.health()['imu']['rejected'] == {'implausible': 1}
    b += _drive(est, stamps[100:])
    for oa, ob in zip(a, b, strict=True):
        assert (ob.ltr, ob.force, ob.level, ob.ttr) == (oa.ltr, oa.force, oa.level, oa.ttr)
    assert all(math.isfinite(o.ltr) for o in b)
    assert est.health()['imu']['status'] == 'ok'


@pytest.mark.parametrize('angle', [math.pi / 2, math.pi])
def test_issue12_a_quaternion_that_contradicts_the_accelerometer_is_not_used(semitrailer,
                                                                            angle):
    """Item 4: three samples whose orientation says 90° or 180° of roll while the accelerometer
    says upright: the orientation is refused (``bad_orientation``), the roll stays that of the
    filter, no level is raised."""
    est = Estimator(semitrailer)
    outs = []
    for k in range(300):
        t = 1.0 + k * 0.01
        est.update_steering(t, 0.0)
        est.update_speed(t, 15.0)
        q = roll_quaternion(angle) if 100 <= k < 103 else roll_quaternion(0.0)
        outs.append(est.update_imu(sample(t, (0.0, 0.0, G0), q=q, cov=WITH_ORIENTATION)))
    assert est.health()['imu']['events'].get('bad_orientation') == 3
    assert max(abs(o.roll) for o in outs) < 1e-6
    assert max(abs(o.ltr) for o in outs) < 0.01
    assert all(o.level == Level.OK for o in outs)


def test_issue12_imu_before_steering_and_speed_raises_no_level(semitrailer):
    """Item 5: a gentle 0.1 g turn whose IMU arrives 0.5 s before steering and speed (start-up,
    or after a gap): the observer starts from straight driving and converges, the prediction
    from it stays advisory; no level above OK (it was ~1 s of ERROR)."""
    est = Estimator(semitrailer)
    u, a_y = 15.0, 0.1 * G0
    levels = []
    for k in range(600):
        t = 1.0 + k * 0.005
        if t >= 1.5:
            est.update_steering(t, math.atan(a_y * 5.0 / u**2))
            est.update_speed(t, u)
        levels.append(est.update_imu(sample(t, (0.0, a_y, G0), (0.0, 0.0, a_y / u))).level)
    assert all(lv == Level.OK for lv in levels)


def test_issue12_a_state_gone_non_finite_restarts_and_is_an_error(semitrailer):
    """Self-check: should the dynamic state ever hold a NaN (no input can put one there: the
    checks above), the sample's outputs are refused, the state restarts from the next sample,
    and the model's health is 'error' for ``_SELF_CHECK_HOLD`` s of stamp time, then 'ok'."""
    est = Estimator(semitrailer)
    f = turn_force(1.0, 0.0)
    for k in range(1, 101):
        assert est.update_imu(sample(k * 0.01, f, roll=0.0)) is not None
    assert est.health()['model']['status'] == 'ok'
    est._st[:] = math.nan      # what a defect in a kernel would leave behind
    assert est.update_imu(sample(1.01, f, roll=0.0)) is None
    assert counts(est)['non_finite_state'] == 1
    for k in range(102, 110):
        out = est.update_imu(sample(k * 0.01, f, roll=0.0))
        assert out is not None and math.isfinite(out.ltr) and all(map(math.isfinite, out.wrench))
    model = est.health()['model']
    assert model['status'] == 'error' and 'non-finite at 1.010 s' in model['message']
    for k in range(110, 700):
        est.update_imu(sample(k * 0.01, f, roll=0.0))
    assert est.health()['model']['status'] == 'ok'
