"""Roll plane and rollover thresholds against closed forms and the issue's stated facts."""

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from tank_slosh_ros.config import load_config
from tank_slosh_ros.physics.roll_plane import RollPlaneModel
from tank_slosh_ros.physics.rollover import (
    load_transfer_ratio,
    static_rollover_threshold,
    threshold_vs_fill,
)
from tank_slosh_ros.physics.sections import G0
from tank_slosh_ros.physics.vehicle import AxleGroup

CONFIG = Path(__file__).resolve().parents[1] / 'config'


@pytest.fixture(scope='module')
def semitrailer():
    return load_config(CONFIG / 'tank_semitrailer.yaml')


def _with_fill(tank, fill):
    return dataclasses.replace(tank, compartments=tuple(
        dataclasses.replace(c, fill=fill) for c in tank.compartments))


def _rigid(vehicle, track=1.9):
    """The same vehicle with (nearly) rigid tyres and suspension and one track everywhere."""
    groups = tuple(dataclasses.replace(a, track=track, spring_spacing=1.0,
                                       tyre_stiffness=1e10, suspension_stiffness=1e10)
                   for a in vehicle.axle_groups)
    return dataclasses.replace(vehicle, axle_groups=groups, auxiliary_roll_stiffness=0.0)


def test_ltr_is_zero_driving_straight(semitrailer):
    model = RollPlaneModel(semitrailer.vehicle, semitrailer.tank, liquid='frozen')
    state = model.rest_state()
    n = model.n_coordinates
    qdd, tyres = model.accelerations(state[:n], state[n:], 0.0)
    assert tyres.ltr == pytest.approx(0.0, abs=1e-12)
    assert np.allclose(qdd, 0.0, atol=1e-9)
    # The tyres carry the whole weight at rest.
    assert tyres.left.sum() + tyres.right.sum() == pytest.approx(model.total_mass * G0, rel=1e-9)


def test_static_axle_loads_balance_weight_and_moment(semitrailer):
    model = RollPlaneModel(semitrailer.vehicle, semitrailer.tank, liquid='frozen')
    x = np.array([a.x for a in semitrailer.vehicle.axle_groups])
    assert model.axle_loads.sum() == pytest.approx(model.total_mass * G0, rel=1e-12)
    assert (model.axle_loads * x).sum() == pytest.approx(
        model.total_mass * G0 * model.cg_x, rel=1e-9)


@pytest.mark.parametrize('fill', [0.0, 0.5, 1.0])
def test_rigid_vehicle_lifts_at_t_over_2h(semitrailer, fill):
    """Rigid vehicle: LTR = 1 at a_y = g T / 2h (Gillespie 1992, eq. 9-1)."""
    track = 1.9
    vehicle = _rigid(semitrailer.vehicle, track)
    tank = _with_fill(semitrailer.tank, fill)
    res = static_rollover_threshold(vehicle, tank, liquid='frozen')
    expected = track / (2 * res.cg_height)
    assert res.srt == pytest.approx(expected, rel=1e-4)
    # LTR reaches 1 when the last group lifts, at the threshold; lighter groups lift earlier.
    assert max(res.lift) == pytest.approx(expected, rel=1e-4)
    assert all(lift <= expected * (1 + 1e-6) for lift in res.lift)


def test_load_transfer_ratio_signs():
    assert load_transfer_ratio(np.array([0.0, 0.0]), np.array([1.0, 2.0])) == 1.0
    assert load_transfer_ratio(np.array([1.0]), np.array([1.0])) == 0.0
    assert load_transfer_ratio(np.array([0.0]), np.array([0.0])) == 0.0


def test_left_turn_loads_the_right_wheels(semitrailer):
    """REP 103: a_y > 0 (left turn) rolls the body left side up and gives LTR > 0."""
    model = RollPlaneModel(semitrailer.vehicle, semitrailer.tank, liquid='quasi_static')
    res = static_rollover_threshold(semitrailer.vehicle, semitrailer.tank)
    assert res.roll_at_srt > 0.0
    q = np.array([0.0, 0.01, 0.05])
    tyres = model.tyre_forces(q, np.zeros(3))
    assert tyres.ltr > 0.0


@pytest.mark.parametrize('fill', [0.2, 0.4, 0.6, 0.8, 0.95])
def test_liquid_lowers_the_threshold_against_frozen_load(semitrailer, fill):
    tank = _with_fill(semitrailer.tank, fill)
    liquid = static_rollover_threshold(semitrailer.vehicle, tank, liquid='quasi_static').srt
    frozen = static_rollover_threshold(semitrailer.vehicle, tank, liquid='frozen').srt
    assert liquid < frozen


def test_semitrailer_rigid_full_load_threshold_is_a_tankers(semitrailer):
    """Regulators want 0.35-0.40 g; loaded tankers sit at 0.35-0.45 g (docs/design_notes.md §6)."""
    tank = _with_fill(semitrailer.tank, 1.0)
    srt = static_rollover_threshold(semitrailer.vehicle, tank, liquid='frozen').srt
    assert 0.35 <= srt <= 0.45


def test_semitrailer_worst_fill_is_partial_and_below_full(semitrailer):
    fills = np.array([0.5, 0.7, 0.8, 0.85, 0.9, 0.93, 0.96, 0.98, 1.0])
    srt = threshold_vs_fill(semitrailer.vehicle, semitrailer.tank, fills)
    worst = int(np.argmin(srt))
    assert 0 < worst < len(fills) - 1
    assert srt[worst] < srt[-1]


def test_axle_group_rejects_bad_values():
    with pytest.raises(ValueError, match='track'):
        AxleGroup('a', 0.0, -1.0, 1.0, 1e5, 1e4, 1e6, 1e3, 1e5, 500.0)
    with pytest.raises(ValueError, match='x must be <= 0'):
        AxleGroup('a', 1.0, 1.8, 1.0, 1e5, 1e4, 1e6, 1e3, 1e5, 500.0)


def test_tipping_continues_past_wheel_lift(semitrailer):
    """Past the threshold the equilibrium path exists on the outer wheels with falling a_y."""
    vehicle = _rigid(semitrailer.vehicle)
    tank = _with_fill(semitrailer.tank, 1.0)
    model = RollPlaneModel(vehicle, tank, liquid='frozen')
    from tank_slosh_ros.physics.rollover import _equilibrium

    h, half = model.cg_height, 0.95
    for phi in (0.05, 0.2, 0.4):
        guess = np.array([half * math.sin(phi), phi, 0.3 * G0])
        a_y = _equilibrium(model, phi, guess)[2]
        # Rigid body tipped by φ about the outer contact: a_y/g = (T/2 cos φ - h sin φ) /
        # (h cos φ + T/2 sin φ).
        expected = (half * math.cos(phi) - h * math.sin(phi)) / \
            (h * math.cos(phi) + half * math.sin(phi))
        assert a_y / G0 == pytest.approx(expected, rel=1e-3)


@pytest.fixture(scope='module')
def j_turn_run(semitrailer):
    from tank_slosh_ros.physics import manoeuvres as man
    from tank_slosh_ros.physics.simulate import CoupledModel, simulate

    model = CoupledModel(semitrailer.vehicle, semitrailer.tank)
    j = man.j_turn()
    return model, j, simulate(semitrailer.vehicle, semitrailer.tank, j, model=model)


def test_fixed_step_ttr_matches_the_adaptive_ground_truth(j_turn_run):
    """RK4 at its default step against RK45 (rtol 1e-8) from states of the shipped J-turn.

    ``rollover.TTR_STEP`` states 2.0 ms of largest TTR error for these states: 3 ms here.
    """
    from tank_slosh_ros.physics.rollover import time_to_rollover

    model, j, res = j_turn_run
    assert res.rolled_over
    lifted = np.flatnonzero(np.abs(res['ltr']) >= 1.0 - 1e-9)[0]
    checked = 0
    for k in range(0, lifted, 20):
        state, steer = res.states[k], j.steer(res.t[k])
        fast = time_to_rollover(model, state, steer=steer)
        truth = time_to_rollover(model, state, steer=steer, method='rk45', rtol=1e-8)
        if math.isinf(truth.ttr):
            assert math.isinf(fast.ttr)
            assert fast.peak_ltr == pytest.approx(truth.peak_ltr, abs=1e-3)
        else:
            checked += 1
            assert fast.ttr == pytest.approx(truth.ttr, abs=3e-3)
            # The prediction agrees with the simulation's own lift (the steer is held).
            if res.t[k] >= 1.2:
                assert res.t[k] + fast.ttr == pytest.approx(res.t[lifted], abs=0.011)
    assert checked >= 3


def test_ttr_is_zero_on_lifted_wheels_and_checks_its_input(j_turn_run):
    from tank_slosh_ros.physics.rollover import time_to_rollover

    model, j, res = j_turn_run
    lifted = np.flatnonzero(np.abs(res['ltr']) >= 1.0 - 1e-9)[0]
    for method in ('rk4', 'rk45'):
        p = time_to_rollover(model, res.states[lifted], steer=j.steer(res.t[lifted]),
                             method=method)
        assert p.ttr == 0.0 and p.peak_ltr == 1.0
    straight = time_to_rollover(model, model.initial_state(20.0), steer=0.0)
    assert math.isinf(straight.ttr) and straight.peak_ltr < 1e-9
    with pytest.raises(ValueError, match='shape'):
        time_to_rollover(model, res.states[0][:-1], steer=0.0)
    with pytest.raises(ValueError, match='method'):
        time_to_rollover(model, res.states[0], steer=0.0, method='euler')


def test_prediction_step_is_stable_along_the_j_turn(j_turn_run):
    """The step from the straight-driving eigenvalues stays inside RK4's stability region."""
    from tank_slosh_ros.physics.rollover import (
        RK4_STABILITY_LIMIT,
        TTR_STEP,
        prediction_step,
    )

    model, _, res = j_turn_run
    step = prediction_step(model, float(res.states[0][3]))
    assert step == TTR_STEP
    rates = [model.fastest_rate_at(res.states[k], [res['delta'][k], 0.0, 0.0, 0.0, 0.0, 0.0])
             for k in range(0, len(res.t), 10)]
    assert max(rates) > 1.2 * model.fastest_rate(float(res.states[0][3]))  # bump stops hit
    assert max(rates) * step < 0.85 * RK4_STABILITY_LIMIT


def test_prediction_step_follows_a_stiff_model():
    """paper_truck.yaml's -429 1/s axle mode: a 10 ms RK4 step diverged while driving straight."""
    from tank_slosh_ros.config import load_config, shipped_config
    from tank_slosh_ros.physics.rollover import (
        RK4_STABILITY_LIMIT,
        prediction_step,
        time_to_rollover,
    )
    from tank_slosh_ros.physics.simulate import CoupledModel

    cfg = load_config(shipped_config('paper_truck.yaml'))
    model = CoupledModel(cfg.vehicle, cfg.tank)
    x = model.initial_state(20.0)
    x[model.n_yaw] += 1e-4  # 0.1 mm of axle heave: excites the fast mode
    step = prediction_step(model, 20.0)
    assert model.fastest_rate(20.0) * step <= 0.5 * RK4_STABILITY_LIMIT + 1e-12
    for steer in (0.0, 0.01):
        fast = time_to_rollover(model, x, steer=steer)
        truth = time_to_rollover(model, x, steer=steer, method='rk45', rtol=1e-8)
        assert math.isinf(fast.ttr) and math.isinf(truth.ttr)
        assert fast.peak_ltr == pytest.approx(truth.peak_ltr, abs=1e-3)
    # The former fixed 10 ms step (h |λ| = 4.3) diverges into a phantom wheel lift.
    assert time_to_rollover(model, x, steer=0.0, step=0.01).ttr < 1.0


def test_cubic_node_interpolation_is_exact_on_cubics():
    """``_cubic_at`` (the yaw plane's a_y between its nodes) reproduces any cubic exactly."""
    from tank_slosh_ros.physics import _kernels as kn

    spacing = 0.09
    nodes_t = np.arange(12) * spacing
    poly = np.polynomial.Polynomial([0.3, -2.0, 5.0, -7.0])
    nodes = poly(nodes_t)
    for t in np.linspace(0.0, 8 * spacing, 97):    # the first interval's stencil is one-sided
        assert kn._cubic_at(nodes, spacing, t) == pytest.approx(poly(t), abs=1e-12)


@pytest.mark.parametrize('name', ['j_turn', 'double_lane_change', 'sine_with_dwell'])
def test_multirate_yaw_plane_changes_the_prediction_by_little(semitrailer, j_turn_run, name):
    """The yaw plane on its 0.09 s grid against the same on the roll plane's 0.03 s grid.

    Along three shipped manoeuvres (every 5th sample, inputs held from there): TTR within
    0.5 ms and peak LTR within 1e-4 (measured: 0.1 ms and 4e-5 on the lane change), nothing
    beside RK4's own 2-5 ms against RK45 (``test_fixed_step_ttr_matches_the_adaptive_...``).
    """
    from tank_slosh_ros.physics import _kernels as kn
    from tank_slosh_ros.physics import manoeuvres as man
    from tank_slosh_ros.physics.rollover import LIFT_MARGIN, prediction_step, prediction_yaw_step
    from tank_slosh_ros.physics.simulate import simulate

    model = j_turn_run[0]
    m = getattr(man, name)()
    res = simulate(semitrailer.vehicle, semitrailer.tank, m, model=model)
    compared = 0
    for k in range(0, len(res.t), 5):
        x, speed = res.states[k], float(res.states[k][3])
        steer = model.inputs(res.t[k], x, m)[0]
        h, yaw = prediction_step(model, speed), prediction_yaw_step(model, speed)
        assert yaw >= 3 * h
        multi = kn.predict_rk4(*model.kernel_arrays, x, steer, 0.0, 3.0, h, yaw, LIFT_MARGIN)
        single = kn.predict_rk4(*model.kernel_arrays, x, steer, 0.0, 3.0, h, h, LIFT_MARGIN)
        assert multi[1] == pytest.approx(single[1], abs=1e-4)
        if math.isfinite(single[0]):
            assert multi[0] == pytest.approx(single[0], abs=5e-4)
            compared += 1
        else:
            assert math.isinf(multi[0]) or multi[0] > 3.0 - 5e-4
    assert compared >= 3


def test_fastest_yaw_rate_is_the_yaw_planes_own(j_turn_run):
    """Against the eigenvalues of ``YawPlane.derivatives`` linearised on its own."""
    model = j_turn_run[0]
    for speed in (1.0, 5.0, 20.0):
        x0 = model.yaw.initial_state(speed)
        dyn = list(range(4, model.n_yaw))
        base = model.yaw.derivatives(x0, 0.0, 0.0)[0][dyn]
        jac = np.empty((len(dyn), len(dyn)))
        for j, i in enumerate(dyn):
            x = x0.copy()
            x[i] += 1e-6
            jac[:, j] = (model.yaw.derivatives(x, 0.0, 0.0)[0][dyn] - base) / 1e-6
        rate = np.max(np.abs(np.linalg.eigvals(jac)))
        assert model.fastest_yaw_rate(speed) == pytest.approx(rate, rel=1e-3)
    assert model.fastest_yaw_rate(20.0) < 0.1 * model.fastest_rate(20.0)


def test_prediction_stops_once_settled(j_turn_run):
    """Driving straight at rest the horizon ends at once; a held steer or a speed change not."""
    from tank_slosh_ros.physics import _kernels as kn
    from tank_slosh_ros.physics.rollover import prediction_step, prediction_yaw_step

    model, _, _ = j_turn_run
    x = model.initial_state(20.0)
    step, yaw = prediction_step(model, 20.0), prediction_yaw_step(model, 20.0)
    ttr, peak, t_end = kn.predict_rk4(*model.kernel_arrays, x, 0.0, 0.0, 3.0, step, yaw, 1e-9)
    assert math.isinf(ttr) and peak < 1e-9 and t_end == 0.0
    for steer, accel in ((0.01, 0.0), (0.0, -1.0)):
        ttr, _, t_end = kn.predict_rk4(*model.kernel_arrays, x, steer, accel, 3.0, step, yaw,
                                       1e-9)
        assert math.isinf(ttr) and t_end == pytest.approx(3.0)
    # 1 mm of axle heave decays: the prediction runs until it has settled
    # (13 s here, with every rate below SETTLED_RATE and acceleration below SETTLED_ACCEL)
    x[model.n_yaw] = 1e-3
    rhs = model.rhs(x, np.zeros(6))
    n = model.roll.n_coordinates
    assert np.max(np.abs(rhs[model.n_yaw:model.n_yaw + 2 * n])) > 1e3 * kn.SETTLED_ACCEL
    ttr, peak, t_end = kn.predict_rk4(*model.kernel_arrays, x, 0.0, 0.0, 30.0, step, yaw, 1e-9)
    assert math.isinf(ttr) and peak < 1e-9 and 1.0 < t_end < 30.0
