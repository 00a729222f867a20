"""Coupled simulation: closed-form yaw response, steady turns, rollover as ground truth."""

from pathlib import Path

import numpy as np
import pytest

from tank_slosh_ros.cli import main
from tank_slosh_ros.config import load_config
from tank_slosh_ros.physics import manoeuvres as man
from tank_slosh_ros.physics.roll_plane import RollPlaneModel
from tank_slosh_ros.physics.rollover import _equilibrium
from tank_slosh_ros.physics.sections import G0
from tank_slosh_ros.physics.simulate import CoupledModel, simulate

CONFIG = Path(__file__).resolve().parents[1] / 'config'


@pytest.fixture(scope='module')
def semitrailer():
    return load_config(CONFIG / 'tank_semitrailer.yaml')


@pytest.fixture(scope='module')
def truck():
    return load_config(CONFIG / 'paper_truck.yaml')


def test_driving_straight_transfers_no_load(semitrailer):
    res = simulate(semitrailer.vehicle, semitrailer.tank,
                   man.j_turn(speed=20.0, angle=0.0, duration=3.0))
    assert np.max(np.abs(res['ltr'])) < 1e-9
    assert not res.wheel_lift and not res.rolled_over


def test_rigid_truck_yaw_rate_matches_the_linear_single_track(truck):
    """Steady state of the 2-axle truck: r = u δ / (L + K_us u²) (Gillespie 1992, eq. 6-15),
    K_us = m (l_r/C_f - l_f/C_r) / L; small steer keeps the tanh tyres linear (1e-4)."""
    u, delta = 8.0, 0.01
    model = CoupledModel(truck.vehicle, truck.tank, liquid='frozen')
    res = simulate(truck.vehicle, truck.tank,
                   man.Manoeuvre('step', 12.0, u, steer=lambda t: delta), liquid='frozen')
    groups = truck.vehicle.axle_groups
    wheelbase = -groups[1].x
    l_f = -model.yaw.unit_cg[0]
    l_r = wheelbase - l_f
    c_f, c_r = groups[0].cornering_stiffness, groups[1].cornering_stiffness
    k_us = model.yaw.mass * (l_r / c_f - l_f / c_r) / wheelbase
    assert res['r'][-1] == pytest.approx(u * delta / (wheelbase + k_us * u * u), rel=2e-3)


def test_steady_turn_settles_on_the_static_equilibrium(semitrailer):
    radius, speed = 100.0, 14.0
    res = simulate(semitrailer.vehicle, semitrailer.tank,
                   man.steady_turn(radius=radius, speed=speed, duration=35.0,
                                   wheelbase=3.9), liquid='dynamic', damping_ratio=0.5)
    a_y = res['a_y'][-1]
    assert a_y == pytest.approx(speed**2 / radius, rel=0.02)
    # The semitrailer follows the tractor: equal yaw rates once settled.
    assert res['r_trailer'][-1] == pytest.approx(res['r'][-1], rel=1e-3)
    # The path follower still hunts by ±0.2 % of a_y after 35 s: compare the last 5 s' means.
    last = res.t >= res.t[-1] - 5.0
    mean = {k: float(np.mean(res[k][last])) for k in ('a_y', 'phi_u', 'z_u', 'phi_s')}
    static = RollPlaneModel(semitrailer.vehicle, semitrailer.tank, liquid='quasi_static')
    _, phi_s, a_static = _equilibrium(static, mean['phi_u'],
                                      np.array([mean['z_u'], mean['phi_s'], mean['a_y']]))
    assert a_static == pytest.approx(mean['a_y'], rel=2e-3)
    assert phi_s == pytest.approx(mean['phi_s'], rel=2e-3)


def test_a_severe_j_turn_rolls_over_as_ground_truth(semitrailer):
    res = simulate(semitrailer.vehicle, semitrailer.tank, man.j_turn(speed=20.0, angle=0.07))
    assert res.rolled_over
    lifts = [(group, side) for _, group, side in res.wheel_lift]
    # Left turn: every inner (left) wheel lifts before the vehicle goes over.
    for group in semitrailer.vehicle.axle_groups:
        assert (group.name, 'left') in lifts
    assert np.max(res['ltr']) == 1.0
    assert res.t[-1] < 8.0


def test_liquid_rolls_over_where_frozen_cargo_does_not(semitrailer):
    j = man.j_turn(speed=20.0, angle=0.06)
    frozen = simulate(semitrailer.vehicle, semitrailer.tank, j, liquid='frozen')
    liquid = simulate(semitrailer.vehicle, semitrailer.tank, j, liquid='dynamic')
    assert not frozen.rolled_over and liquid.rolled_over


def test_every_manoeuvre_runs(semitrailer):
    for name, builder in man.MANOEUVRES.items():
        kwargs = {'wheelbase': 3.9} if 'wheelbase' in builder.__code__.co_varnames else {}
        m = builder(**kwargs)
        m = man.Manoeuvre(m.name, min(m.duration, 2.0), m.speed, m.steer, m.driver, m.accel,
                          m.road)
        res = simulate(semitrailer.vehicle, semitrailer.tank, m, liquid='quasi_static')
        assert res.t[-1] == pytest.approx(m.duration), name
        assert np.all(np.isfinite(res['ltr'])), name


def test_wheel_excitation_rolls_only_when_the_sides_differ(truck):
    """Left sine, right cosine rolls the truck; the same road under both sides only heaves."""
    paper = man.wheel_excitation(duration=4.0)
    res = simulate(truck.vehicle, truck.tank, paper, liquid='frozen')
    assert np.ptp(res['Fz_rear_L']) > 1000.0
    assert np.max(np.abs(res['ltr'])) > 0.01

    def same(t):
        z_l, _, dz_l, _ = paper.road(t)
        return (z_l, z_l, dz_l, dz_l)

    heave = man.Manoeuvre('heave', 4.0, paper.speed, steer=paper.steer, road=same)
    res = simulate(truck.vehicle, truck.tank, heave, liquid='frozen')
    assert np.ptp(res['z_u']) > 1e-3
    assert np.max(np.abs(res['ltr'])) < 1e-9


def test_cli_simulate_writes_csv_and_plot(tmp_path, capsys):
    code = main(['simulate', '--config', str(CONFIG / 'paper_truck.yaml'), '--manoeuvre',
                 'steady_turn', '--set', 'radius=25', '--speed', '8.3', '--set',
                 'duration=6', '--out', str(tmp_path), '--liquid', 'quasi_static'])
    assert code == 0
    out = capsys.readouterr().out
    assert 'no rollover' in out
    header = (tmp_path / 'steady_turn_R25.csv').read_text().splitlines()[0].split(',')
    for col in ('t', 'a_y', 'ltr', 'Y_liq', 'K_liq', 'N_liq', 'Fz_front_L'):
        assert col in header
    assert (tmp_path / 'steady_turn_R25.png').stat().st_size > 10_000


@pytest.mark.parametrize('args, match', [
    (['--manoeuvre', 'j_turn', '--set', 'angel=0.1'], 'has no parameter angel'),
    (['--fill', '1.5'], 'volume fraction'),
    (['--set', 'angle'], 'KEY=NUMBER'),
])
def test_cli_simulate_bad_input(tmp_path, capsys, args, match):
    code = main(['simulate', '--config', str(CONFIG / 'paper_truck.yaml'), '--out',
                 str(tmp_path), *args])
    assert code == 2
    assert match in capsys.readouterr().err


def test_g_is_standard():
    assert G0 == 9.80665


def _braking(decel, duration, start=0.5):
    return man.Manoeuvre('brake_step', duration, 20.0, steer=lambda t: 0.0,
                         accel=lambda t: -decel if t >= start else 0.0)


def test_braking_step_settles_on_the_quasi_static_longitudinal_load(semitrailer):
    """A braking step: X → -m a_x, the liquid's C.G. moves forward and the pitch moment
    about base_link grows nose-down (+y, REP 103) by the quasi-static load shift."""
    from tank_slosh_ros.physics import slosh

    decel = 1.0
    model = CoupledModel(semitrailer.vehicle, semitrailer.tank, damping_ratio=0.5)
    assert model.n_lon == len(semitrailer.tank.compartments)
    res = simulate(semitrailer.vehicle, semitrailer.tank, _braking(decel, 10.0), model=model)
    m_liq = semitrailer.tank.total_liquid_mass
    assert res['X_liq'][0] == pytest.approx(0.0, abs=1e-6)
    assert res['X_liq'][-1] == pytest.approx(m_liq * decel, rel=1e-4)
    chi_eq = np.arctan2(-decel, G0)  # surface tilted, liquid moved forward
    tz = semitrailer.vehicle.tank_centre_height
    shift = 0.0
    for i, lon in model.roll.longitudinal_compartments:
        assert res[f'chi_{i}'][-1] == pytest.approx(chi_eq, abs=1e-4)
        (x0, _), (x1, z1) = (slosh.longitudinal_centroid(lon, (c, 0.0)) for c in (0.0, chi_eq))
        assert x1 > x0
        # M_y = z F_x - x F_z of -m (a_x, g) at the C.G. (tank centre + (x, z)) vs at rest.
        shift += lon.mass * (G0 * (x1 - x0) + decel * (tz + z1))
    d_m = res['M_liq'][-1] - res['M_liq'][0]
    assert d_m > 0.0
    assert d_m == pytest.approx(shift, rel=1e-3)
    assert res['Z_liq'][-1] == pytest.approx(res['Z_liq'][0], rel=1e-4)


def test_braking_step_sloshes_at_the_longitudinal_frequency(semitrailer):
    from tank_slosh_ros.physics import modes

    decel = 1.0
    model = CoupledModel(semitrailer.vehicle, semitrailer.tank)
    res = simulate(semitrailer.vehicle, semitrailer.tank, _braking(decel, 8.0), model=model,
                   sample_time=0.002)
    chi_eq = np.arctan2(-decel, G0)
    after = res.t > 0.55
    t = res.t[after]
    for i, _ in model.roll.longitudinal_compartments:
        comp = semitrailer.tank.compartments[i]
        omega = modes.longitudinal_frequency(semitrailer.tank.section, comp.fill, comp.length)
        d = res[f'chi_{i}'][after] - chi_eq
        k = np.flatnonzero(np.diff(np.sign(d)) != 0)
        crossings = t[k] - d[k] * (t[k + 1] - t[k]) / (d[k + 1] - d[k])
        assert len(crossings) >= 5
        period = 2.0 * np.mean(np.diff(crossings[:5]))
        assert 2.0 * np.pi / period == pytest.approx(omega, rel=0.01)
    # The liquid's force swings about -m a_x: it overshoots while sloshing.
    m_liq = semitrailer.tank.total_liquid_mass
    assert np.max(res['X_liq']) > 1.2 * m_liq * decel


def test_rk45_tableau_is_scipys():
    """The kernels' Dormand-Prince tableau, written out, is scipy's RK45's, bit for bit.

    Both are the same rationals, each one correctly rounded division, so equality is exact;
    a failure means scipy changed its tableau (or a digit here was mistyped).
    """
    from scipy.integrate import RK45

    from tank_slosh_ros.physics import _kernels

    for name in 'ABCEP':
        ours, scipys = getattr(_kernels, f'RK_{name}'), np.asarray(getattr(RK45, name), float)
        assert ours.shape == scipys.shape and np.array_equal(ours, scipys), name
    assert _kernels.RK_STAGES == RK45.n_stages
    assert _kernels.RK_ERROR_ORDER == RK45.error_estimator_order


def test_integrator_reproduces_scipy_rk45(semitrailer):
    """The compiled RK45 is scipy's: same samples and events as solve_ivp on the same RHS."""
    from scipy.integrate import solve_ivp

    from tank_slosh_ros.physics.simulate import state_tolerances

    j = man.j_turn(speed=20.0, angle=0.07, duration=4.0)
    model = CoupledModel(semitrailer.vehicle, semitrailer.tank, liquid='frozen')
    res = simulate(semitrailer.vehicle, semitrailer.tank, j, model=model)
    assert res.wheel_lift  # through wheel lift
    t_eval = np.arange(0.0, j.duration + 1e-9, 0.01)

    def lift(t, x, _m):
        return model.roll.raw_tyre_forces(*model.split(x)[1:])['left'][0]

    lift.direction = -1.0
    sol = solve_ivp(model.derivatives, (0.0, j.duration), model.initial_state(j.speed),
                    method='RK45', t_eval=t_eval, rtol=1e-6, atol=state_tolerances(model),
                    max_step=0.05, args=(j,), events=[lift])
    assert np.allclose(sol.t, res.t, rtol=0, atol=1e-12)
    assert np.allclose(sol.y.T, res.states, rtol=1e-7, atol=1e-10)
    steer_lifts = [t for t, group, side in res.wheel_lift if (group, side) == ('steer', 'left')]
    assert np.allclose(sol.t_events[0], steer_lifts, rtol=0, atol=1e-9)


@pytest.mark.parametrize('config', ['tank_semitrailer.yaml', 'paper_truck.yaml'])
def test_roll_accelerations_solve_the_mass_matrix(config):
    # the arrow-matrix elimination of _kernels._solve_arrow against a dense solve
    cfg = load_config(CONFIG / config)
    model = RollPlaneModel(cfg.vehicle, cfg.tank)
    n = model.n_coordinates
    rng = np.random.default_rng(5)
    for _ in range(5):
        q = rng.normal(scale=0.05, size=n)
        qd = rng.normal(scale=0.3, size=n)
        mass, rhs, _ = model.generalised_forces(q, qd, 2.0)
        qdd, _ = model.accelerations(q, qd, 2.0)
        np.testing.assert_allclose(qdd, np.linalg.solve(mass, rhs), rtol=1e-10,
                                   atol=1e-12 * np.max(np.abs(qdd)))


@pytest.mark.parametrize(('args', 'needle'), [
    (['--speed', '1e308'], 'speed = 1e+308 m/s is out of range'),
    (['--speed', '0'], 'speed = 0 m/s is out of range'),
    (['--set', 'duration=1e9'], 'duration = 1e+09 s is out of range'),
    (['--set', 'angle=nan'], 'angle = nan is not a finite number'),
    (['--set', 'angle=inf'], 'angle = inf is not a finite number'),
])
def test_issue12_simulate_refuses_unbounded_inputs(tmp_path, capsys, args, needle):
    """Item 14: ZeroDivisionError, a 745 GiB allocation and a hang before; one line now."""
    assert main(['simulate', '--config', str(CONFIG / 'tank_semitrailer.yaml'),
                 '--manoeuvre', 'j_turn',
                 '--out', str(tmp_path / 'o'), *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0], err
    assert not (tmp_path / 'o').exists()
