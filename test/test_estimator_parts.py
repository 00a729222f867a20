"""Estimator parts on their own: warning levels, attitude filter, IMU mounting, inputs."""

import math

import pytest

from tank_slosh_ros.config import WarningSettings
from tank_slosh_ros.estimator import Level
from tank_slosh_ros.estimator.attitude import AttitudeFilter
from tank_slosh_ros.estimator.frames import Mounting
from tank_slosh_ros.estimator.inputs import FillInput, ScalarInput
from tank_slosh_ros.estimator.warning import WarningState
from tank_slosh_ros.physics.sections import G0

DEFAULTS = WarningSettings(warn_ltr=0.6, error_ltr=0.85, warn_ttr=2.5, error_ttr=1.0,
                           hysteresis=0.05, hold_time=1.0, min_speed=3.0, static_bandwidth=0.2,
                           ltr_bandwidth=3.0, min_duration=0.0)


def test_warning_escalates_at_once_and_holds():
    w = WarningState(DEFAULTS)
    assert w.update(0.0, ltr=0.1, peak_ltr=0.3, ttr=math.inf) == (Level.OK, False)
    # a predicted peak alone is advisory; the LTR now (or a lift within error_ttr) is ERROR
    assert w.update(0.05, ltr=0.1, peak_ltr=0.9, ttr=math.inf) == (Level.WARN, True)
    assert 'predicted peak LTR >= 0.6' in w.reason and 'predicted peak 0.90' in w.reason
    assert w.update(0.1, ltr=0.9, peak_ltr=0.9, ttr=math.inf) == (Level.ERROR, True)
    assert 'LTR >= 0.85' in w.reason
    # everything calm again, but the level is held for 1 s
    assert w.update(0.6, ltr=0.0, peak_ltr=0.1, ttr=math.inf) == (Level.ERROR, False)
    assert w.update(1.1, ltr=0.0, peak_ltr=0.1, ttr=math.inf) == (Level.OK, True)


def test_warning_hysteresis_on_ltr_and_ttr():
    w = WarningState(DEFAULTS)
    assert w.update(0.0, ltr=-0.62, peak_ltr=math.nan, ttr=math.inf)[0] == Level.WARN
    assert w.update(2.0, ltr=-0.57, peak_ltr=math.nan, ttr=math.inf)[0] == Level.WARN
    assert w.update(2.1, ltr=-0.54, peak_ltr=math.nan, ttr=math.inf) == (Level.OK, True)
    assert w.update(2.2, ltr=0.0, peak_ltr=0.2, ttr=2.4) == (Level.WARN, True)
    assert 'TTR <= 2.5 s' in w.reason
    assert w.update(4.0, ltr=0.0, peak_ltr=0.2, ttr=2.6)[0] == Level.WARN  # 2.6 <= 2.625
    assert w.update(4.1, ltr=0.0, peak_ltr=0.2, ttr=2.7)[0] == Level.OK
    # ERROR steps down to WARN while the numbers are in the WARN band
    w.update(5.0, ltr=0.0, peak_ltr=0.5, ttr=0.8)
    assert w.level == Level.ERROR
    assert w.update(6.5, ltr=0.0, peak_ltr=0.7, ttr=1.2) == (Level.WARN, True)


def test_warning_stale_and_back():
    w = WarningState(DEFAULTS)
    assert w.stale(1.0, 'no IMU') and not w.stale(1.1, 'no IMU')
    assert w.level == Level.STALE and w.reason == 'no IMU'
    # leaving STALE takes the current level at once, even within the hold time
    assert w.update(1.2, ltr=0.7, peak_ltr=math.nan, ttr=math.inf) == (Level.WARN, True)


def test_mounting_rotation_lever_arm_and_orientation():
    m = Mounting((0.0, 0.0, math.pi / 2), (1.0, 0.0, 0.0))  # IMU x along base_link y
    assert m.rotate((1.0, 0.0, 0.0)) == pytest.approx((0.0, 1.0, 0.0), abs=1e-15)
    # spinning at r about z: the IMU 1 m ahead feels r² towards the axis
    f = m.specific_force_at_origin((-0.04, 0.0, G0), (0.0, 0.0, 0.2), (0.0, 0.0, 0.0))
    assert f == pytest.approx((0.0, 0.0, G0), abs=1e-12)
    f = m.specific_force_at_origin((0.0, 0.5, G0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.5))
    assert f == pytest.approx((0.0, 0.0, G0), abs=1e-12)
    # IMU mounted rolled by 0.1 rad on a body rolled by 0.05 rad: the IMU's own orientation
    # is rolled by 0.15 rad and base_link's roll comes out 0.05
    m = Mounting((0.1, 0.0, 0.0), (0.0, 0.0, 0.0))
    q = (math.sin(0.075), 0.0, 0.0, math.cos(0.075))
    roll, pitch = m.roll_pitch(q)
    assert roll == pytest.approx(0.05, abs=1e-12) and pitch == pytest.approx(0.0, abs=1e-12)
    # pitch: nose down 0.02 rad with the IMU yawed 90° in base_link
    m = Mounting((0.0, 0.0, math.pi / 2), (0.0, 0.0, 0.0))
    # IMU frame = base_link turned by yaw 90°; world = base pitched by 0.02
    half = 0.01
    qp = (0.0, math.sin(half), 0.0, math.cos(half))  # base_link pitch
    qy = (0.0, 0.0, math.sin(math.pi / 4), math.cos(math.pi / 4))  # mounting
    x1, y1, z1, w1 = qp
    x2, y2, z2, w2 = qy
    q = (w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2, w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
         w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2, w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2)
    roll, pitch = m.roll_pitch(q)
    assert roll == pytest.approx(0.0, abs=1e-12) and pitch == pytest.approx(0.02, abs=1e-12)


def test_attitude_filter_time_constant_and_turn_compensation():
    flt = AttitudeFilter(time_constant=1.0)
    flt.reset((0.0, 0.0, G0))
    phi = 0.05
    f = (0.0, G0 * math.sin(phi), G0 * math.cos(phi))  # parked on a cross slope
    for _ in range(100):  # 1 s at 100 Hz
        flt.update(0.01, f, (0.0, 0.0, 0.0))
    assert flt.roll == pytest.approx(phi * (1.0 - math.exp(-1.0)), rel=0.01)
    # steady left turn at 15 m/s, a_y = 3 m/s², body rolled 0.04 rad: with the speed the
    # filter reads the roll, without it it reads the roll plus atan(a_y/g)
    a_y, phi, u = 3.0, 0.04, 15.0
    r = a_y / u
    s, c = math.sin(phi), math.cos(phi)
    f = (0.0, c * a_y + s * G0, c * G0 - s * a_y)
    w = (0.0, r * s, r * c)
    with_speed, without = AttitudeFilter(time_constant=1.0), AttitudeFilter(time_constant=1.0)
    for _ in range(2000):
        with_speed.update(0.01, f, w, speed=u)
        without.update(0.01, f, w)
    assert with_speed.roll == pytest.approx(phi, abs=2e-3)
    assert without.roll == pytest.approx(phi + math.atan(a_y / G0), abs=0.02)


def test_input_holders():
    h = ScalarInput('speed', 'm/s', -20.0, 70.0, timeout=0.5, jump=0.5)
    assert h.health(0.0)['status'] == 'missing'
    assert h.update(1.0, 10.0) and h.fresh(1.4) and not h.fresh(1.6)
    assert not h.update(0.9, 11.0) and h.rejected == {'backwards': 1}
    assert h.update(1.1, 11.0) and h.rate == pytest.approx(10.0 / 6.0 * 1.0, rel=1e-9)
    assert h.update(0.2, 5.0)  # far back: a new time line
    assert h.rejected['timeline_reset'] == 1 and h.value == 5.0
    assert not h.update(2.0, True) and not h.update(2.0, 'x')
    assert h.health(2.0)['status'] == 'stale'
    fill = FillInput((0.5, 0.5), jump=0.5)
    assert fill.health(0.0)['status'] == 'ok'
    assert not fill.update(1.0, [0.5]) and not fill.update(1.0, ['a', 0.2])
    assert fill.update(1.0, (0.4, 0.3)) and fill.value == (0.4, 0.3)
    assert fill.health(100.0)['status'] == 'ok'
