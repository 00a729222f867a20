"""The estimator's forward prediction: its compiled start state.

``Predictor.predict`` builds the coupled model's start state inside one compiled call
(``estimator._kernels.predict``); these tests rebuild it in Python from the layout documented in
``estimator.prediction`` (the equilibrium by ``physics.rollover.equilibrium_path`` and
``numpy.interp``) and check that ``physics.rollover.time_to_rollover`` gives the same numbers.
The observer is ``test_estimator_closed_loop``'s.
"""

import math
from pathlib import Path

import numpy as np
import pytest

from tank_slosh_ros.config import load_config
from tank_slosh_ros.estimator.prediction import Predictor
from tank_slosh_ros.physics.rollover import equilibrium_path, time_to_rollover

CONFIG = Path(__file__).resolve().parents[1] / 'config'


@pytest.fixture(scope='module')
def semitrailer():
    return load_config(CONFIG / 'tank_semitrailer.yaml')


def _state_in_python(p, *, speed, ltr, roll, roll_rate, slosh, w, lateral):
    """The start state of the ``prediction`` module docstring, built from the model's layout."""
    m = p.model
    x = np.zeros(m.n_states)
    x[3] = speed
    x[4:m.n_yaw] = w
    n, k = m.roll.n_coordinates, m.n_yaw
    weight = float(np.sum(m.roll.axle_loads))
    kt_track = sum(a.tyre_stiffness * a.track for a in p.vehicle.axle_groups)
    x[k + 1] = math.asin(max(-1.0, min(1.0, ltr * weight / kt_track)))
    if abs(ltr) >= 1.0 - 1e-9:
        x[k + 2] = roll
    else:
        eq = equilibrium_path(p.vehicle, p.model.tank, step=0.001)
        x[k] = np.interp(abs(lateral), eq['a_y'], eq['z_u'])
        x[k + 2] = x[k + 1] + math.copysign(
            np.interp(abs(lateral), eq['a_y'], eq['phi_s'] - eq['phi_u']), lateral)
    k_t = sum(0.5 * a.tyre_stiffness * a.track**2 for a in p.vehicle.axle_groups)
    k_s = p.vehicle.suspension_roll_stiffness
    x[k + n + 1], x[k + n + 2] = k_s / (k_s + k_t) * roll_rate, roll_rate
    for j, (i, _) in enumerate(m.roll.slosh_compartments):
        x[k + 3 + j], x[k + n + 3 + j] = slosh[i][0], slosh[i][1]
    chi, chi_rate = m.split_longitudinal(x)
    for j, (i, _) in enumerate(m.roll.longitudinal_compartments):
        chi[j], chi_rate[j] = slosh[i][2], slosh[i][3]
    return x


@pytest.mark.parametrize(('steer', 'ltr', 'lateral'), [(0.01, 0.2, 1.0), (-0.05, -0.7, -3.5),
                                                        (0.06, 0.95, 9.0), (0.06, 1.0, 4.0)])
def test_prediction_matches_time_to_rollover_from_the_documented_state(semitrailer, steer,
                                                                        ltr, lateral):
    p = Predictor(semitrailer.vehicle, semitrailer.tank, horizon=3.0, rate=10.0)
    w = np.array([0.1, 0.05, 0.01, 0.04]) * np.sign(steer)
    nc = len(semitrailer.tank.compartments)
    slosh = [(0.02 * (i + 1), -0.1, 0.01, 0.05) for i in range(nc)]
    args = dict(steer=steer, speed=18.0, accel=0.3, ltr=ltr, roll=0.03, roll_rate=0.1,
                yaw_state=w, lateral=lateral)
    peak, ttr = p.predict(1.0, slosh=slosh, **args)
    x = _state_in_python(p, speed=18.0, ltr=ltr, roll=0.03, roll_rate=0.1, slosh=slosh, w=w,
                         lateral=lateral)
    ref = time_to_rollover(p.model, x, steer=steer, accel=0.3, horizon=3.0)
    assert (peak, ttr) == (ref.peak_ltr, ref.ttr)
    # the liquid's state array gives the same as the sequence
    assert p.predict(1.0, slosh=np.array(slosh), **args) == (peak, ttr)


def test_prediction_from_a_steady_turn_stays_at_its_load_transfer(semitrailer):
    """A steady-turn state the model rests in (the equilibrium table's own point) predicts its
    own LTR: no transient from the start state (``peak`` within 0.02 of the start: the
    interpolation of the 1 mrad table and the slosh model's dynamic C.G. at rest)."""
    p = Predictor(semitrailer.vehicle, semitrailer.tank, horizon=3.0, rate=10.0)
    eq = equilibrium_path(semitrailer.vehicle, semitrailer.tank, step=0.001)
    k = len(eq['a_y']) // 2
    a_y, ltr = float(eq['a_y'][k]), float(eq['ltr'][k])
    m = p.model
    yaw = m.yaw
    # the yaw plane in its steady state for a_y at 18 m/s: r = a_y/u on both units
    from tank_slosh_ros.estimator.observer import YawObserver
    a, b, *_ = YawObserver(m, -7.85).linear(18.0)
    steer = (a_y / 18.0) / float(-np.linalg.solve(a, b)[1])
    w = -np.linalg.solve(a, b) * steer
    assert yaw.articulated
    # the free surface level in the turn's field, in the rolled tank's frame
    angle = math.atan2(a_y, 9.80665) + float(eq['phi_s'][k])
    slosh = [(angle, 0.0, 0.0, 0.0)] * len(semitrailer.tank.compartments)
    peak, ttr = p.predict(1.0, steer=steer, speed=18.0, accel=0.0, ltr=ltr, roll=0.0,
                          roll_rate=0.0, slosh=slosh, yaw_state=w, lateral=a_y)
    assert math.isinf(ttr)
    assert peak == pytest.approx(ltr, abs=0.02)


def test_prediction_rejects_a_short_slosh_state(semitrailer):
    p = Predictor(semitrailer.vehicle, semitrailer.tank, horizon=3.0, rate=10.0)
    with pytest.raises(ValueError, match='slosh must be'):
        p.predict(1.0, steer=0.0, speed=18.0, accel=0.0, ltr=0.0, roll=0.0, roll_rate=0.0,
                  slosh=[(0.0, 0.0, 0.0, 0.0)])


def test_prediction_is_offset_free(semitrailer):
    """A truck that transfers 0.12 more load than the model in the same steady turn (its
    estimated LTR is the model's plus 0.12): with that offset the prediction stays at the
    truck's LTR (within the 0.02 of the equilibrium test) instead of falling to the model's,
    and the model's lift counts ``offset - OFFSET_DEADBAND`` early."""
    from tank_slosh_ros.estimator.observer import YawObserver
    from tank_slosh_ros.estimator.prediction import OFFSET_DEADBAND

    p = Predictor(semitrailer.vehicle, semitrailer.tank, horizon=3.0, rate=10.0)
    eq = equilibrium_path(semitrailer.vehicle, semitrailer.tank, step=0.001)
    k = len(eq['a_y']) // 2
    a_y, ltr_model = float(eq['a_y'][k]), float(eq['ltr'][k])
    assert p.steady_ltr(a_y) == pytest.approx(ltr_model, abs=1e-9)
    assert p.steady_ltr(-a_y) == pytest.approx(-ltr_model, abs=1e-9)
    a, b, *_ = YawObserver(p.model, -7.85).linear(18.0)
    steer = (a_y / 18.0) / float(-np.linalg.solve(a, b)[1])
    w = -np.linalg.solve(a, b) * steer
    angle = math.atan2(a_y, 9.80665) + float(eq['phi_s'][k])
    slosh = [(angle, 0.0, 0.0, 0.0)] * len(semitrailer.tank.compartments)
    offset = 0.12
    peak, ttr = p.predict(1.0, steer=steer, speed=18.0, accel=0.0, ltr=ltr_model + offset,
                          roll=0.0, roll_rate=0.0, slosh=slosh, yaw_state=w, lateral=a_y,
                          offset=offset)
    assert math.isinf(ttr)
    assert peak == pytest.approx(ltr_model + offset, abs=0.02)
    assert peak >= ltr_model + offset - OFFSET_DEADBAND - 0.02
