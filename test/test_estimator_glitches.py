"""Property: one glitched IMU sample among valid ones never makes the estimator wrong for long.

Issue 12's acceptance: random glitches (any field of a sample, any value including NaN, inf,
0, ±1e308 and -0.0) among the valid samples of a steady turn.  For every accepted sample the
outputs are finite; 1 s after the glitch the LTR is back within 0.05 of the undisturbed run;
and the glitch raises no ERROR that the undisturbed run does not have.
"""

import math

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_bag_helpers import config

from tank_slosh_ros.estimator import Estimator, ImuSample, Level
from tank_slosh_ros.physics.sections import G0

RATE = 100.0
N = 400
GLITCH = 200
U, A_Y = 15.0, 0.15 * G0
COV = (-1.0,) + (0.0,) * 8

VALUES = st.sampled_from([math.nan, math.inf, -math.inf, 0.0, -0.0, 1e308, -1e308, 1e3, -1e3,
                          1e-300]) | st.floats(allow_nan=True, allow_infinity=True)
FIELDS = st.sampled_from(['ax', 'ay', 'az', 'gx', 'gy', 'gz', 'qx', 'qw', 'cov0', 'stamp'])


def _sample(k, glitch=None):
    t = 1.0 + k / RATE
    f = [0.0, A_Y, G0]
    w = [0.0, 0.0, A_Y / U]
    q = [0.0, 0.0, 0.0, 1.0]
    cov = list(COV)
    if glitch is not None:
        field, value = glitch
        if field == 'stamp':
            t = value
        elif field[0] == 'a':
            f['xyz'.index(field[1])] = value
        elif field[0] == 'g':
            w['xyz'.index(field[1])] = value
        elif field == 'qx':
            q[0], cov[0] = value, 0.0
        elif field == 'qw':
            q[3], cov[0] = value, 0.0
        else:
            cov[0] = value
    return ImuSample(stamp=t, frame_id='imu_link', orientation=tuple(q),
                     orientation_covariance=tuple(cov), angular_velocity=tuple(w),
                     linear_acceleration=tuple(f))


def _run(glitch=None):
    est = Estimator(config())
    outs = {}
    for k in range(N):
        t = 1.0 + k / RATE
        est.update_steering(t, math.atan(A_Y * 5.0 / U**2))
        est.update_speed(t, U)
        out = est.update_imu(_sample(k, glitch if k == GLITCH else None))
        if out is not None:
            outs[k] = out
    return outs


_UNDISTURBED: dict = {}


def _undisturbed():
    if not _UNDISTURBED:
        _UNDISTURBED.update(_run())
    return _UNDISTURBED


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(field=FIELDS, value=VALUES)
def test_one_glitch_never_makes_the_estimate_wrong_for_long(field, value):
    undisturbed = _undisturbed()
    outs = _run((field, value))
    for out in outs.values():
        assert math.isfinite(out.ltr) and all(map(math.isfinite, out.force + out.moment))
    back = GLITCH + int(RATE)           # 1 s after the glitch
    for k in range(back, N):
        assert abs(outs[k].ltr - undisturbed[k].ltr) <= 0.05, (k, field, value)
    errors = {k for k, o in outs.items() if o.level == Level.ERROR}
    assert errors <= {k for k, o in undisturbed.items() if o.level == Level.ERROR}
