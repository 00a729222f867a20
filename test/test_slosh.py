"""Dynamic slosh model (``tank_slosh_ros.physics.slosh``): the issue's acceptance criteria.

(a) steady specific force -> exact quasi-static centroid; (b) small free oscillation -> FEM
first-mode frequency; (c) CFD (two-phase VOF) comparison: test_slosh_cfd.py;
(d) fast excitation moves only the impulsive mass; (e) circle: zero moment about the centre and
no slosh from roll about the centre (an ellipse does slosh).  Plus energy conservation, rest
forces, mirror symmetry, the sum rule, large-amplitude frequency, an independent world-frame
check of the rotating-frame equation of motion, the longitudinal model against a brute-force
3-D quasi-static integral, and the whole-tank wrench against hand computations.

Truths used here come from outside the model: ``sections.liquid_centroid`` (exact quasi-static
liquid), ``modes`` (FEM frequencies), closed-form pendulum periods (complete elliptic integral),
scipy quadrature of the slice areas, and Newton's law in the inertial frame.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp
from scipy.optimize import brentq
from scipy.special import ellipk

from tank_slosh_ros.physics import modes
from tank_slosh_ros.physics.sections import G0, Circle, Ellipse, ModifiedOval, Polygon, Rectangle
from tank_slosh_ros.physics.slosh import (
    LateralSlosh,
    LongitudinalSlosh,
    TankSlosh,
    lateral_acceleration_terms,
    lateral_centroid,
    lateral_derivatives,
    lateral_energy,
    lateral_response,
    lateral_rhs,
    lateral_wrench,
    longitudinal_centroid,
    longitudinal_derivatives,
    longitudinal_wrench,
    tank_derivatives,
    tank_equilibrium,
    tank_wrench,
)
from tank_slosh_ros.physics.tank import Tank

ELLIPSE = Ellipse(2.4, 1.8)
CIRCLE = Circle(1.88)
SECTIONS = {
    'ellipse': ELLIPSE,
    'circle': CIRCLE,
    'rectangle': Rectangle(2.4, 1.3),
    'oval': ModifiedOval(2.4, 1.6, 0.45),
    'polygon': Polygon([[-1.0, -0.7], [0.9, -0.75], [1.25, 0.1], [0.6, 0.8], [-0.8, 0.7],
                        [-1.2, 0.0]]),
}


def _model(name: str, fill: float, **kw) -> LateralSlosh:
    return LateralSlosh.from_section(SECTIONS[name], fill, **kw)


@pytest.fixture(scope='module')
def ellipse_half() -> LateralSlosh:
    return LateralSlosh.from_section(ELLIPSE, 0.5, damping_ratio=0.0, quadratic_damping=0.0)


@pytest.fixture(scope='module')
def circle_half() -> LateralSlosh:
    return LateralSlosh.from_section(CIRCLE, 0.5, damping_ratio=0.0, quadratic_damping=0.0)


def _free(model, theta0, t_end, *, f=(0.0, G0), rtol=1e-11, atol=1e-13, dense=True):
    """Free oscillation of the lateral model from rest at ``theta0`` under a constant ``f``."""
    return solve_ivp(lateral_rhs, (0.0, t_end), [theta0, 0.0], method='DOP853', rtol=rtol,
                     atol=atol, args=((f[0], f[1]), model), dense_output=dense)


def _zero_crossing_frequency(t: np.ndarray, x: np.ndarray) -> float:
    """Angular frequency (rad/s) from the mean spacing of the zero crossings of ``x(t)``."""
    i = np.nonzero(np.sign(x[:-1]) * np.sign(x[1:]) < 0)[0]
    tc = t[i] - x[i] * (t[i + 1] - t[i]) / (x[i + 1] - x[i])
    half_period = (tc[-1] - tc[0]) / (len(tc) - 1)
    return math.pi / half_period


# ---------------------------------------------------------------------------------------------
# (a) steady specific force -> quasi-static centroid
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize('name', list(SECTIONS))
@pytest.mark.parametrize('fill', [0.3, 0.7])
def test_a_steady_force_gives_quasi_static_centroid(name, fill):
    sec = SECTIONS[name]
    t = np.linspace(0.0, 25.0, 2501)
    # ramp to 0.4 g in 1 s, hold; heavy damping so the transient has decayed by t = 25 s
    fy = 0.4 * G0 * np.clip(t, 0.0, 1.0)
    fz = np.full_like(t, G0)
    r = lateral_response(sec, fill, t, fy, fz, damping_ratio=0.4)
    y_ref, z_ref = sec.liquid_centroid(fill, fy[-1], fz[-1])
    err = math.hypot(r['y_cg'][-1] - y_ref, r['z_cg'][-1] - z_ref) / sec.width
    print(f'(a) {name} fill {fill}: |cg - quasi-static| = {err:.1e} x width')
    assert err < 1e-4
    m = 1000.0 * fill * sec.area
    assert r['F_y'][-1] == pytest.approx(-m * fy[-1], rel=1e-4)
    assert r['F_z'][-1] == pytest.approx(-m * fz[-1], rel=1e-4)
    # moment of the weight through the quasi-static C.G.: -m (c x f)
    m_ref = -m * (y_ref * fz[-1] - z_ref * fy[-1])
    assert r['M_x'][-1] == pytest.approx(m_ref, abs=1e-4 * m * G0 * sec.width)


@pytest.mark.parametrize('name', list(SECTIONS))
def test_equilibrium_is_exact_at_any_angle(name):
    """At rest under any specific force (to 120°) the two masses sit at the exact C.G."""
    sec = SECTIONS[name]
    model = _model(name, 0.4)
    worst = 0.0
    for ang in np.radians([-120.0, -75.0, -30.0, 0.0, 10.0, 45.0, 89.0, 120.0]):
        f_y, f_z = 9.0 * math.sin(ang), 9.0 * math.cos(ang)
        state = model.equilibrium_state(f_y, f_z)
        assert lateral_derivatives(model, state, f_y, f_z)[1] == pytest.approx(0.0, abs=1e-6)
        y, z = lateral_centroid(model, state)
        y_ref, z_ref = sec.liquid_centroid(0.4, f_y, f_z)
        worst = max(worst, math.hypot(y - y_ref, z - z_ref) / sec.width)
    print(f'{name}: equilibrium C.G. error {worst:.1e} x width')
    assert worst < 1e-5


# ---------------------------------------------------------------------------------------------
# (b) small free oscillation -> FEM first-mode frequency
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize(('name', 'fill'), [('ellipse', 0.3), ('ellipse', 0.5), ('ellipse', 0.7),
                                            ('circle', 0.5), ('rectangle', 0.5), ('oval', 0.6)])
def test_b_small_oscillation_has_fem_frequency(name, fill):
    model = _model(name, fill)  # default damping
    omega_fem = float(modes.sloshing_frequencies(SECTIONS[name], fill, 1)[0])
    t_end = 12 * 2 * math.pi / omega_fem
    sol = _free(model, math.radians(1.0), t_end, rtol=1e-10, atol=1e-12)
    t = np.linspace(0.0, t_end, 6001)
    omega = _zero_crossing_frequency(t, sol.sol(t)[0])
    err = omega / omega_fem - 1.0
    print(f'(b) {name} fill {fill}: ω = {omega:.5f} rad/s, FEM {omega_fem:.5f}, '
          f'error {100 * err:+.3f} % (ζ = {model.damping_ratio})')
    assert abs(err) < 0.01
    # undamped: the linear frequency is the FEM's to the spline's accuracy
    undamped = _model(name, fill, damping_ratio=0.0, quadratic_damping=0.0)
    sol = _free(undamped, math.radians(0.1), t_end)
    assert _zero_crossing_frequency(t, sol.sol(t)[0]) == pytest.approx(omega_fem, rel=2e-4)


# ---------------------------------------------------------------------------------------------
# (c) two-phase CFD (OpenFOAM interFoam) of the 2.4 m x 1.8 m ellipse: test_slosh_cfd.py
# ---------------------------------------------------------------------------------------------
def lane_change_input(t: np.ndarray, g: float = 9.81) -> tuple[np.ndarray, np.ndarray]:
    """The CFD excitation: ``a_y = 0.3 g sin(2πt/3 s)`` for one period, then 0; ``f = (a_y, g)``."""
    fy = np.where((t >= 0.0) & (t <= 3.0), 0.3 * g * np.sin(2.0 * math.pi * t / 3.0), 0.0)
    return fy, np.full_like(t, g)


# ---------------------------------------------------------------------------------------------
# (d) fast excitation moves only the impulsive mass
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize(('name', 'fill'), [('ellipse', 0.5), ('circle', 0.3), ('rectangle', 0.7)])
def test_d_fast_excitation_moves_only_m0(name, fill):
    model = _model(name, fill)
    w = 30.0 * model.omega1
    n_cycles = 20
    t_end = n_cycles * 2 * math.pi / w
    t = np.linspace(0.0, t_end, 40 * n_cycles + 1)
    a = 1.0
    window = np.sin(math.pi * t / t_end) ** 2  # Hann window: no net velocity change
    fy = a * window * np.sin(w * t)
    r = lateral_response(SECTIONS[name], fill, t, fy, np.full_like(t, G0))
    ratio = np.max(np.abs(r['F_y'])) / (model.m0 * np.max(np.abs(fy)))
    print(f'(d) {name} fill {fill}: |F_y| / (m_0 a) = {ratio:.4f} at ω = 30 ω_1 '
          f'(m_0/m = {model.m0 / model.mass:.4f})')
    assert ratio == pytest.approx(1.0, abs=0.03)


# ---------------------------------------------------------------------------------------------
# (e) circle: zero moment about the centre, no slosh from roll about the centre
# ---------------------------------------------------------------------------------------------
def _wavy_inputs(t):
    """A rough 2-D specific force with roll: several incommensurate sines (m/s², rad/s, rad/s²)."""
    fy = 3.0 * np.sin(2.1 * t) + 1.5 * np.sin(7.3 * t + 0.4) + 0.8 * np.sin(13.0 * t)
    fz = G0 + 1.5 * np.sin(3.7 * t + 1.0)
    p = 0.3 * np.sin(1.3 * t) + 0.1 * np.sin(5.9 * t)
    pd = 0.3 * 1.3 * np.cos(1.3 * t) + 0.1 * 5.9 * np.cos(5.9 * t)
    return fy, fz, p, pd


def _drive(model, t_end, inputs, x0, **kw):
    def rhs(t, x):
        fy, fz, p, pd = inputs(t)
        return lateral_derivatives(model, x, fy, fz, p, pd)

    return solve_ivp(rhs, (0.0, t_end), x0, method='DOP853', rtol=1e-10, atol=1e-12,
                     dense_output=True, **kw)


@pytest.mark.parametrize('fill', [0.2, 0.5, 0.85])
def test_e_circle_moment_about_centre_is_zero(fill):
    model = LateralSlosh.from_section(CIRCLE, fill, quadratic_damping=0.5)  # damped too
    sol = _drive(model, 6.0, _wavy_inputs, model.equilibrium_state(0.0, G0))
    worst = 0.0
    scale = model.mass * G0 * CIRCLE.width / 2
    for tt in np.linspace(0.0, 6.0, 601):
        x = sol.sol(tt)
        fy, fz, p, pd = _wavy_inputs(tt)
        xd = lateral_derivatives(model, x, fy, fz, p, pd)
        mx = lateral_wrench(model, x, xd, fy, fz, p, pd)[2]
        worst = max(worst, abs(mx) / scale)
    amp = np.degrees(np.ptp(sol.sol(np.linspace(0, 6, 601))[0]))
    print(f'(e) circle fill {fill}: max |M_x| / (m g R) = {worst:.1e} (θ swing {amp:.0f}°)')
    assert worst < 1e-9


def _pure_roll(phi0: float, rate: float):
    """Tank rolling about its centre, gravity only: φ = φ0 (1 - cos Ωt)."""

    def inputs(t):
        phi = phi0 * (1.0 - math.cos(rate * t))
        p = phi0 * rate * math.sin(rate * t)
        pd = phi0 * rate**2 * math.cos(rate * t)
        return G0 * math.sin(phi), G0 * math.cos(phi), p, pd

    return inputs, (lambda t: phi0 * (1.0 - np.cos(rate * t)))


def test_e_roll_about_centre_excites_no_slosh_in_a_circle_but_in_an_ellipse():
    inputs, phi = _pure_roll(math.radians(15.0), 2.5)
    t = np.linspace(0.0, 8.0, 801)
    result = {}
    for name, sec in (('circle', CIRCLE), ('ellipse', ELLIPSE)):
        model = LateralSlosh.from_section(sec, 0.5)
        sol = _drive(model, 8.0, inputs, [0.0, 0.0])
        slosh_angle = sol.sol(t)[0] - phi(t)  # free surface relative to level
        result[name] = float(np.max(np.abs(slosh_angle)))
    print(f'(e) roll 15° at 2.5 rad/s about the centre: max |θ - φ| circle '
          f'{result["circle"]:.1e} rad, ellipse {result["ellipse"]:.3f} rad')
    assert result['circle'] < 1e-6  # integrator tolerance; exact zero in the model
    assert result['ellipse'] > 0.02


# ---------------------------------------------------------------------------------------------
# rotating-frame equation of motion against Newton's law in the inertial frame
# ---------------------------------------------------------------------------------------------
def test_equation_of_motion_matches_inertial_frame_newton():
    """Tank translating and rolling; the bob's inertial acceleration by finite differences."""
    model = LateralSlosh.from_section(ELLIPSE, 0.4, damping_ratio=0.0, quadratic_damping=0.0)

    def motion(t):  # world: centre (Y, Z), roll φ and their derivatives
        y = 0.4 * math.sin(1.7 * t)
        z = 0.05 * math.sin(4.1 * t)
        phi = 0.2 * math.sin(2.3 * t) + 0.1 * math.sin(0.7 * t)
        ydd = -0.4 * 1.7**2 * math.sin(1.7 * t)
        zdd = -0.05 * 4.1**2 * math.sin(4.1 * t)
        p = 0.2 * 2.3 * math.cos(2.3 * t) + 0.1 * 0.7 * math.cos(0.7 * t)
        pd = -0.2 * 2.3**2 * math.sin(2.3 * t) - 0.1 * 0.7**2 * math.sin(0.7 * t)
        return y, z, phi, ydd, zdd, p, pd

    def inputs(t):
        _, _, phi, ydd, zdd, p, pd = motion(t)
        c, s = math.cos(phi), math.sin(phi)
        a_y, a_z = ydd, zdd + G0  # a - g_vec in the world
        return c * a_y + s * a_z, -s * a_y + c * a_z, p, pd  # R(φ)ᵀ (a - g)

    sol = _drive(model, 5.0, inputs, model.equilibrium_state(0.0, G0))

    def world(t, local):
        y, z, phi = motion(t)[:3]
        c, s = math.cos(phi), math.sin(phi)
        return np.array([y + c * local[0] - s * local[1], z + s * local[0] + c * local[1]])

    def bob(t):
        return world(t, model.path(sol.sol(t)[0])[0])

    h = 2e-3
    r0 = model.fixed_mass_position
    for tt in np.linspace(0.5, 4.5, 9):
        acc = (bob(tt + h) - 2 * bob(tt) + bob(tt - h)) / h**2
        acc0 = (world(tt + h, r0) - 2 * world(tt, r0) + world(tt - h, r0)) / h**2
        x = sol.sol(tt)
        _, _, phi = motion(tt)[:3]
        c, s = math.cos(phi), math.sin(phi)
        tangent = model.path(x[0])[1]
        t_world = np.array([c * tangent[0] - s * tangent[1], s * tangent[0] + c * tangent[1]])
        spec = acc + np.array([0.0, G0])  # the bob's a - g
        # frictionless path: the tangential force balances only the internal kinetic energy
        # ½ m_1 (J - |P'|²) θ̇² (Lagrange): P'·(a - g) = -(ΔJ θ̈ + ½ ΔJ' θ̇²)
        fy, fz, p, pd = inputs(tt)
        xd = lateral_derivatives(model, x, fy, fz, p, pd)
        ratio, dratio = model.curve.inertia(x[0])
        q, dq = float(tangent @ tangent), 2.0 * float(tangent @ model.path(x[0])[2])
        internal = (ratio - 1.0) * q * xd[1] + 0.5 * (dratio * q + (ratio - 1.0) * dq) * x[1] ** 2
        residual = (t_world @ spec + internal) / (np.linalg.norm(t_world) * G0)
        assert abs(residual) < 1e-4
        # the wrench is the two masses' momentum balance
        force = lateral_wrench(model, x, xd, fy, fz, p, pd)
        f_world = -(model.m1 * spec + model.m0 * (acc0 + np.array([0.0, G0])))
        f_tank = np.array([c * f_world[0] + s * f_world[1], -s * f_world[0] + c * f_world[1]])
        assert np.allclose(force[:2], f_tank, atol=2e-4 * model.mass * G0)
        # moment about the centre (no damping: the moment of both masses' forces)
        rb = bob(tt) - world(tt, (0.0, 0.0))
        r0w = world(tt, r0) - world(tt, (0.0, 0.0))
        spec0 = acc0 + np.array([0.0, G0])
        m_ref = -(model.m1 * (rb[0] * spec[1] - rb[1] * spec[0])
                  + model.m0 * (r0w[0] * spec0[1] - r0w[1] * spec0[0]))
        assert force[2] == pytest.approx(m_ref, abs=2e-4 * model.mass * G0 * ELLIPSE.width)


def test_acceleration_is_affine_in_roll_acceleration(ellipse_half):
    state, f = (0.3, -0.4), (2.0, 9.5)
    alpha, beta = lateral_acceleration_terms(ellipse_half, state, *f, p=0.2)
    for pd in (-3.0, 0.0, 1.7):
        assert lateral_derivatives(ellipse_half, state, *f, 0.2, pd)[1] == pytest.approx(
            alpha + beta * pd, rel=1e-12, abs=1e-12)
    circle = LateralSlosh.from_section(CIRCLE, 0.4)
    assert lateral_acceleration_terms(circle, (0.7, 0.1), 1.0, 9.0)[1] == pytest.approx(1.0)


# ---------------------------------------------------------------------------------------------
# energy, rest forces, symmetry, sum rule, large amplitude
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize('name', ['ellipse', 'circle', 'oval'])
def test_energy_is_conserved_without_damping_at_60_degrees(name):
    model = _model(name, 0.5, damping_ratio=0.0, quadratic_damping=0.0)
    periods = 20
    t_end = periods * 2 * math.pi / model.omega1
    f = (0.0, G0)
    sol = _free(model, math.radians(60.0), t_end, rtol=1e-12, atol=1e-14, dense=False)
    e = np.array([lateral_energy(model, x, *f) for x in sol.y.T])
    e_rest = lateral_energy(model, model.equilibrium_state(*f), *f)
    drift = np.max(np.abs(e - e[0])) / (e[0] - e_rest)
    print(f'{name}: energy drift over {periods} periods at 60°: {drift:.1e}')
    assert drift < 1e-6


@pytest.mark.parametrize('name', list(SECTIONS))
def test_rest_forces(name):
    sec = SECTIONS[name]
    model = LateralSlosh.from_section(sec, 0.45, length=2.0, density=850.0)
    m = 850.0 * 0.45 * sec.area * 2.0
    assert model.mass == pytest.approx(m)
    state = model.equilibrium_state(0.0, G0)
    sd = lateral_derivatives(model, state, 0.0, G0)
    fy, fz, mx = lateral_wrench(model, state, sd, 0.0, G0)
    y_c, _ = sec.liquid_centroid(0.45, 0.0, G0)
    assert fz == pytest.approx(-m * G0, rel=1e-12)
    assert fy == pytest.approx(0.0, abs=1e-9 * m * G0)
    assert mx == pytest.approx(-m * G0 * y_c, abs=1e-6 * m * G0 * sec.width)


def test_mirror_symmetry():
    """Mirroring the excitation ``f_y -> -f_y`` mirrors the liquid.

    Where the code can give it exactly: the right-hand side and the wrench at mirrored states
    agree to the symmetry of the tabulated path spline (its knots mirror, its coefficients to
    ~1e-11 relative; 1e-9 allowed).  The integrated responses are judged in units of the
    integrator's tolerance: DOP853 picks its steps from the error estimate, which one ulp of the
    state can move on another CPU (FMA, other BLAS kernels), so the mirrored run takes other
    steps; each step keeps its local error below ``rtol = 1e-9``, and over the ~600 steps of 6 s
    of a lightly damped oscillation the global difference stays below 1e-5 of the peak force
    (3e-7 seen on two hosts)."""
    model = LateralSlosh.from_section(ELLIPSE, 0.4, quadratic_damping=0.3)
    rng = np.random.default_rng(11)
    for theta, rate, f_y, f_z in rng.uniform([-1.2, -2.0, -6.0, 5.0], [1.2, 2.0, 6.0, 15.0],
                                             (50, 4)):
        d = lateral_derivatives(model, (theta, rate), f_y, f_z)
        dm = lateral_derivatives(model, (-theta, -rate), -f_y, f_z)
        np.testing.assert_allclose(dm, -np.asarray(d), rtol=1e-9, atol=1e-12)
        w = lateral_wrench(model, (theta, rate), d, f_y, f_z)
        wm = lateral_wrench(model, (-theta, -rate), dm, -f_y, f_z)
        scale = model.mass * G0
        np.testing.assert_allclose(wm, (-w[0], w[1], -w[2]), rtol=1e-9,
                                   atol=1e-12 * scale * ELLIPSE.width)
    t = np.linspace(0.0, 6.0, 601)
    fy, fz = lane_change_input(t)
    fz = fz + 0.5 * np.sin(3.0 * t)
    a = lateral_response(ELLIPSE, 0.4, t, fy, fz, quadratic_damping=0.3)
    b = lateral_response(ELLIPSE, 0.4, t, -fy, fz, quadratic_damping=0.3)
    scale = np.max(np.abs(a['F_y']))
    for k, sign in (('F_y', -1), ('F_z', 1), ('M_x', -1)):
        assert np.allclose(b[k], sign * a[k], rtol=0.0,
                           atol=1e-5 * scale * (ELLIPSE.width if k == 'M_x' else 1.0)), k
    assert np.allclose(b['y_cg'], -a['y_cg'], atol=1e-5 * ELLIPSE.width)
    assert np.allclose(b['z_cg'], a['z_cg'], atol=1e-5 * ELLIPSE.width)


@pytest.mark.parametrize('name', list(SECTIONS))
@pytest.mark.parametrize('fill', [0.05, 0.5, 0.95])
def test_sum_rule_at_every_angle(name, fill):
    """``m_0 r_0 + m_1 P(θ) = m c(θ)`` over the full circle of angles (``r_0 = 0`` for a circle)."""
    sec = SECTIONS[name]
    model = _model(name, fill)
    theta = np.random.default_rng(3).uniform(-math.pi, math.pi, 400)
    p = model.path(theta)[0]
    c = sec.cg_locus(fill, theta)
    err = np.max(np.abs(model.m1 * p + model.m0 * np.array(model.fixed_mass_position)
                        - model.mass * c)) / (model.mass * sec.width)
    print(f'{name} fill {fill}: sum-rule error {err:.1e} x width')
    smooth = name in ('ellipse', 'circle', 'oval')
    assert err < (1e-7 if smooth else 5e-6)
    if name == 'circle':
        assert model.fixed_mass_position == (0.0, 0.0)
        radius = np.hypot(*p.T)
        assert np.allclose(radius, G0 / model.omega1**2, rtol=1e-9)  # pendulum g/ω_1²


def test_mass_fractions_match_the_fem_locus_rule():
    for name, fill in (('ellipse', 0.5), ('circle', 0.5), ('rectangle', 0.3)):
        model = _model(name, fill)
        ref = modes.locus_sloshing_mass_fraction(SECTIONS[name], fill)
        assert model.m1 / model.mass == pytest.approx(ref, rel=2e-3)
        assert model.pendulum_length == pytest.approx(G0 / model.omega1**2, rel=1e-7)
    # half-full circle: m_1/m = 0.569 (docs/design_notes.md §3) for mode 1; the locus mass is
    # ~1 % above
    circle = _model('circle', 0.5)
    assert 0.569 < circle.m1 / circle.mass < 0.58


def test_fem_hinge_option():
    fem = _model('ellipse', 0.5)
    analogy = modes.mechanical_analogy(ELLIPSE, 0.5)
    assert fem.hinge_z == pytest.approx(analogy.hinge_z, abs=1e-6)
    centre = _model('ellipse', 0.5, hinge='centre')
    assert centre.fixed_mass_position == (0.0, 0.0)
    rest = ELLIPSE.liquid_region(0.5, 0.0, 1.0)
    rho0 = rest.surface_width**3 / (12 * rest.area)
    assert centre.hinge_z == pytest.approx((rest.z + rho0) * centre.mass / centre.m1, rel=1e-6)
    # both reproduce the quasi-static C.G. and the frequency; they differ in the moment only
    assert centre.omega1 == fem.omega1
    with pytest.raises(ValueError, match='hinge'):
        _model('ellipse', 0.5, hinge='middle')


def _pendulum_ratio(amp: float) -> float:
    """ω(amplitude)/ω_0 of the exact pendulum: π / (2 K(sin²(amp/2)))."""
    return math.pi / (2.0 * ellipk(math.sin(0.5 * amp) ** 2))


def _elliptic_track_ratio(aspect: float, amp: float) -> float:
    """ω/ω_0 for a bob on an elliptical track (semi-axes ``aspect``:1), θ the tangent angle."""
    a, b = aspect, 1.0

    def radius(t):  # curvature radius at the point whose tangent makes the angle t
        return (a * b) ** 2 / (b * b * math.cos(t) ** 2 + a * a * math.sin(t) ** 2) ** 1.5

    def height(t):
        return quad(lambda u: radius(u) * math.sin(u), 0.0, t)[0]

    top = height(amp)
    quarter = quad(lambda t: radius(t) / math.sqrt(2.0 * (top - height(t))), 0.0, amp,
                   limit=200)[0]
    return 0.5 * math.pi * math.sqrt(radius(0.0)) / quarter


def _energy_integral_ratio(model: LateralSlosh, amp: float) -> float:
    """ω/ω_0 of the undamped model from rest at ``amp`` (rad) by the energy integral.

    Quarter period ``∫_0^A sqrt(J(θ) / (2 g (z(A) - z(θ)))) dθ`` with the model's kinetic
    energy ``½ m_1 J θ̇²`` and potential ``m_1 g z(θ)`` (the path height).
    """
    def z(t):
        return float(model.path(t)[0][1])

    def kinetic(t):
        ratio, _ = model.curve.inertia(t)
        return ratio * float(np.sum(model.path(t)[1] ** 2))

    top = z(amp)
    quarter = quad(lambda t: math.sqrt(kinetic(t) / (2.0 * G0 * (top - z(t)))), 0.0, amp,
                   limit=200)[0]
    return 0.5 * math.pi / (quarter * model.omega1)


def test_large_amplitude_frequency():
    """60°: the circle's path is the exact pendulum (softening, ω/ω_0 = 0.932).

    The ellipse softens too (docs/design_notes.md §4: large-amplitude sloshing runs below the linear
    frequency): 4.7 % slower at 60°, half full, by the model's energy integral.  The point mass
    on the locus alone (``J = |P'|²``) was 3.6 % *faster*, as for a bob on the elliptical track.
    """
    amp = math.radians(60.0)
    circle = _model('circle', 0.5, damping_ratio=0.0, quadratic_damping=0.0)
    ellipse = _model('ellipse', 0.5, damping_ratio=0.0, quadratic_damping=0.0)
    assert _energy_integral_ratio(circle, amp) == pytest.approx(_pendulum_ratio(amp), rel=1e-6)
    assert _elliptic_track_ratio(2.4 / 1.8, amp) > 1.0
    for name, model, ref in (('circle', circle, _pendulum_ratio(amp)),
                             ('ellipse', ellipse, _energy_integral_ratio(ellipse, amp))):
        t_end = 10 * 2 * math.pi / model.omega1
        sol = _free(model, amp, t_end)
        t = np.linspace(0.0, t_end, 8001)
        ratio = _zero_crossing_frequency(t, sol.sol(t)[0]) / model.omega1
        print(f'{name}: ω(60°)/ω_linear = {ratio:.4f} (energy integral {ref:.4f})')
        assert ratio == pytest.approx(ref, rel=2e-4)
        assert 0.9 < ratio < 1.0


def _turned_ellipse(section, angle: float, n: int = 720) -> Polygon:
    """``section`` (an ellipse or circle) as a polygon turned by ``angle`` (rad) about its centre.

    The liquid under the steady specific force direction ``(sin θ, cos θ)`` is the liquid at rest
    in the section turned by ``θ``.
    """
    s = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    y, z = 0.5 * section.width * np.cos(s), 0.5 * section.height * np.sin(s)
    c, si = math.cos(angle), math.sin(angle)
    return Polygon(np.column_stack([c * y - si * z, si * y + c * z]))


@pytest.mark.parametrize(('name', 'fill', 'degrees'), [
    ('circle', 0.5, 30.0), ('ellipse', 0.5, 30.0), ('ellipse', 0.3, 45.0), ('ellipse', 0.7, 17.0),
])
def test_small_oscillation_about_a_steady_tilt_has_the_tilted_liquids_fem_frequency(
        name, fill, degrees):
    """Linear sloshing about the liquid at rest under a steady specific force ``f`` at a tilt.

    Linear potential-flow theory about that state is the eigenproblem of the liquid region
    under the tilted surface with gravity ``|f|``: the FEM first mode of the turned section
    (the point mass alone, ``J = |P'|²``, was 6.4 % too fast at 30°, half full).
    """
    section, tilt = SECTIONS[name], math.radians(degrees)
    f = (G0 * math.tan(tilt), G0)
    lam = modes.mechanical_analogy(_turned_ellipse(section, tilt), fill, g=1.0).omega1 ** 2
    omega_fem = math.sqrt(math.hypot(*f) * lam)
    model = _model(name, fill, damping_ratio=0.0, quadratic_damping=0.0)
    t_end = 12 * 2 * math.pi / omega_fem
    sol = _free(model, tilt + math.radians(0.1), t_end, f=f)
    t = np.linspace(0.0, t_end, 6001)
    omega = _zero_crossing_frequency(t, sol.sol(t)[0] - tilt)
    print(f'{name} fill {fill}: ω about {degrees}° = {omega:.5f} rad/s, FEM of the tilted '
          f'liquid {omega_fem:.5f} ({100 * (omega / omega_fem - 1.0):+.2f} %)')
    assert omega == pytest.approx(omega_fem, rel=0.01)


def test_quadratic_damping_grows_with_amplitude():
    model = _model('ellipse', 0.5, damping_ratio=0.0, quadratic_damping=0.2)
    decay = {}
    for amp in (0.05, 0.5):
        t_end = 2 * 2 * math.pi / model.omega1
        sol = _free(model, amp, t_end)
        decay[amp] = abs(sol.y[0, -1]) / amp
    assert decay[0.5] < decay[0.05] < 1.0


# ---------------------------------------------------------------------------------------------
# empty and full compartments, input checks
# ---------------------------------------------------------------------------------------------
def test_empty_and_full():
    empty = LateralSlosh.from_section(ELLIPSE, 0.0)
    assert empty.mass == 0.0 and not empty.sloshes and empty.n_states == 0
    assert lateral_wrench(empty, (), (), 1.0, G0) == (0.0, 0.0, 0.0)
    full = LateralSlosh.from_section(ELLIPSE, 1.0, length=2.0)
    m = 1000.0 * ELLIPSE.area * 2.0
    assert full.m1 == 0.0 and full.m0 == pytest.approx(m) and full.n_states == 0
    assert lateral_derivatives(full, np.zeros(0), 1.0, G0).shape == (0,)
    fy, fz, mx = lateral_wrench(full, (), (), 2.0, G0)
    assert (fy, fz) == pytest.approx((-2.0 * m, -G0 * m))
    assert mx == pytest.approx(0.0, abs=1e-6 * m)
    t = np.linspace(0.0, 1.0, 11)
    r = lateral_response(ELLIPSE, 1.0, t, np.ones_like(t), np.full_like(t, G0))
    assert np.allclose(r['F_y'], -1000.0 * ELLIPSE.area)
    r = lateral_response(ELLIPSE, 0.0, t, np.ones_like(t), np.full_like(t, G0))
    assert np.all(r['F_y'] == 0.0) and np.all(np.isnan(r['y_cg']))
    with pytest.raises(ValueError, match='path'):
        full.path(0.0)


def test_input_checks():
    t = np.linspace(0.0, 1.0, 5)
    with pytest.raises(ValueError, match='fill'):
        LateralSlosh.from_section(ELLIPSE, 1.2)
    with pytest.raises(ValueError, match='damping_ratio'):
        LateralSlosh.from_section(ELLIPSE, 0.5, damping_ratio=-0.1)
    with pytest.raises(ValueError, match='increasing'):
        lateral_response(ELLIPSE, 0.5, t[::-1], t, t + G0)
    with pytest.raises(ValueError, match='one length'):
        lateral_response(ELLIPSE, 0.5, t, t[:3], t + G0)


def test_response_contract():
    t = np.linspace(0.0, 2.0, 201)
    fy, fz = lane_change_input(t)
    r = lateral_response(ELLIPSE, 0.5, t, fy, fz, length=3.0)
    assert {'t', 'F_y', 'F_z', 'M_x', 'y_cg', 'z_cg'} <= set(r)
    assert all(r[k].shape == t.shape for k in r)
    m = 1000.0 * 0.5 * ELLIPSE.area * 3.0
    assert r['F_z'][0] == pytest.approx(-m * 9.81)
    # forces scale with the length
    r1 = lateral_response(ELLIPSE, 0.5, t, fy, fz)
    assert np.allclose(r['F_y'], 3.0 * r1['F_y'])


# ---------------------------------------------------------------------------------------------
# longitudinal model
# ---------------------------------------------------------------------------------------------
def _brute_prism_centroid(sec, fill, length, chi):
    """Quasi-static (x, z) C.G. of a prismatic compartment by adaptive quadrature over x."""
    nx, nz = math.sin(chi), math.cos(chi)
    zb, height = sec.z_bottom, sec.height

    def slice_(x, d):
        h = min(max((d - nx * x) / nz - zb, 0.0), height)
        if h <= 0.0:
            return 0.0, 0.0
        if h >= height:
            return sec.area, 0.0
        r = sec.liquid_region(sec.fill_fraction(h), 0.0, 1.0)
        return r.area, r.area * r.z

    def integral(fn, d):
        return quad(lambda x: fn(x, d), -length / 2, length / 2, limit=200, epsabs=1e-13)[0]

    def vol(d):
        return integral(lambda x, d: slice_(x, d)[0], d)

    ends = [nx * sx * length / 2 + nz * z for sx in (-1, 1) for z in (zb, zb + height)]
    d = brentq(lambda d: vol(d) - fill * sec.area * length, min(ends), max(ends), xtol=1e-14)
    v = vol(d)
    return (integral(lambda x, d: x * slice_(x, d)[0], d) / v,
            integral(lambda x, d: slice_(x, d)[1], d) / v)


@pytest.mark.parametrize(('name', 'fill'), [('ellipse', 0.2), ('ellipse', 0.6), ('circle', 0.85),
                                            ('rectangle', 0.5)])
def test_longitudinal_steady_braking_is_exact(name, fill):
    sec, length = SECTIONS[name], 3.0
    model = LongitudinalSlosh.from_section(sec, fill, length)
    for decel in (0.15, 0.4, 0.8):  # braking: f_x = -decel g
        f_x, f_z = -decel * G0, G0
        state = model.equilibrium_state(f_x, f_z)
        assert longitudinal_derivatives(model, state, f_x, f_z)[1] == pytest.approx(0.0, abs=1e-5)
        x, z = longitudinal_centroid(model, state)
        x_ref, z_ref = _brute_prism_centroid(sec, fill, length, math.atan2(f_x, f_z))
        assert x > 0.0  # braking throws the liquid forward
        assert math.hypot(x - x_ref, z - z_ref) < 1e-6 * length
        fx, fz, my = longitudinal_wrench(model, state, (0.0, 0.0), f_x, f_z)
        m = model.mass
        assert (fx, fz) == pytest.approx((-m * f_x, -m * f_z), rel=1e-9)
        assert my == pytest.approx(-m * (z * f_x - x * f_z), rel=1e-7)  # (c × (-m f))_y


def test_longitudinal_small_oscillation_has_mean_depth_frequency():
    sec, fill, length = ELLIPSE, 0.5, 4.0
    model = LongitudinalSlosh.from_section(sec, fill, length, damping_ratio=0.0)
    omega = modes.longitudinal_frequency(sec, fill, length)
    rest = sec.liquid_region(fill, 0.0, 1.0)
    rho_x = length**2 * rest.surface_width / (12 * rest.area)
    assert model.m1 / model.mass == pytest.approx(rho_x * omega**2 / G0, rel=1e-12)
    # = π⁴/96 times Abramson's rectangular-tank sloshing mass at the mean depth
    h = rest.area / rest.surface_width
    abramson = 8 * math.tanh(math.pi * h / length) / (math.pi**3 * h / length)
    assert model.m1 / model.mass == pytest.approx(math.pi**4 / 96 * abramson, rel=1e-9)

    def rhs(t, x):
        return longitudinal_derivatives(model, x, 0.0, G0)

    t_end = 10 * 2 * math.pi / omega
    sol = solve_ivp(rhs, (0, t_end), [0.01, 0.0], method='DOP853', rtol=1e-11, atol=1e-13,
                    dense_output=True)
    t = np.linspace(0, t_end, 4001)
    assert _zero_crossing_frequency(t, sol.sol(t)[0]) == pytest.approx(omega, rel=1e-4)


def test_longitudinal_pitch_sign_convention():
    """Nose-down pitch ``ϑ`` (about +y) tilts f to -x: the liquid runs forward, ``χ = -ϑ``.

    Pitching at rate ``q`` with the free surface level in the world means ``χ̇ = -q``: the
    damping, which acts on the surface's inertial rate ``χ̇ - Ω`` with ``Ω = -q``, is then zero.
    """
    damped = LongitudinalSlosh.from_section(ELLIPSE, 0.5, 3.0, damping_ratio=0.5,
                                            quadratic_damping=1.0)
    undamped = LongitudinalSlosh.from_section(ELLIPSE, 0.5, 3.0, damping_ratio=0.0,
                                              quadratic_damping=0.0)
    pitch, q = 0.1, 0.2
    f_x, f_z = -G0 * math.sin(pitch), G0 * math.cos(pitch)
    state = damped.equilibrium_state(f_x, f_z)
    assert state[0] == pytest.approx(-pitch)
    assert longitudinal_centroid(damped, state)[0] > 0.0
    moving = (state[0], -q)
    a = longitudinal_derivatives(damped, moving, f_x, f_z, q, 0.3)
    b = longitudinal_derivatives(undamped, moving, f_x, f_z, q, 0.3)
    assert a == pytest.approx(b, abs=1e-12)
    assert longitudinal_derivatives(damped, (state[0], 0.0), f_x, f_z, q)[1] != pytest.approx(
        longitudinal_derivatives(undamped, (state[0], 0.0), f_x, f_z, q)[1])


# ---------------------------------------------------------------------------------------------
# the whole tank
# ---------------------------------------------------------------------------------------------
@pytest.fixture(scope='module')
def two_compartments() -> TankSlosh:
    tank = Tank.from_lengths(ELLIPSE, [3.0, 4.0], [0.5, 0.7], density=900.0)
    return TankSlosh.from_tank(tank)


def test_tank_wrench_at_rest(two_compartments):
    model = two_compartments
    f = (0.0, 0.0, G0)
    states = tank_equilibrium(model, f)
    ref = np.array([-1.0, 0.3, 0.5])
    w = tank_wrench(model, states, None, f, reference=ref)
    masses = [900.0 * fill * ELLIPSE.area * length for fill, length in ((0.5, 3.0), (0.7, 4.0))]
    xs = [-1.5, -5.0]
    m_tot = sum(masses)
    assert model.mass == pytest.approx(m_tot)
    assert w[:3] == pytest.approx([0.0, 0.0, -m_tot * G0], abs=1e-9 * m_tot * G0)
    # weights (0, 0, -m g) at (x_i, 0, z_i) about ref: K = r_y F_z = y_ref m g
    k_ref = sum(m * G0 * ref[1] for m in masses)
    # M = r_z F_x - r_x F_z
    m_ref = sum(m * G0 * (xi - ref[0]) for m, xi in zip(masses, xs, strict=True))
    assert w[3] == pytest.approx(k_ref, rel=1e-9)
    assert w[4] == pytest.approx(m_ref, rel=1e-9)
    assert w[5] == pytest.approx(0.0, abs=1e-6 * m_tot * G0)


def test_tank_wrench_in_a_steady_turn(two_compartments):
    model = two_compartments
    f = np.array([0.0, 0.3 * G0, G0])
    states = tank_equilibrium(model, f)
    dots = tank_derivatives(model, states, f)
    assert all(np.allclose(d, 0.0, atol=1e-6) for d in dots)
    ref = np.array([-2.0, 0.0, -1.0])  # e.g. a point at the rear axle, below the tank centre
    w = tank_wrench(model, states, dots, f, reference=ref)
    fills, lengths, xs = (0.5, 0.7), (3.0, 4.0), (-1.5, -5.0)
    masses = [900.0 * fl * ELLIPSE.area * ln for fl, ln in zip(fills, lengths, strict=True)]
    m_tot = sum(masses)
    assert w[0] == pytest.approx(0.0, abs=1e-9 * m_tot)
    assert w[1] == pytest.approx(-m_tot * f[1], rel=1e-9)
    assert w[2] == pytest.approx(-m_tot * f[2], rel=1e-9)
    k = n = mm = 0.0
    for m, fl, xi in zip(masses, fills, xs, strict=True):
        y, z = ELLIPSE.liquid_centroid(fl, f[1], f[2])  # quasi-static C.G. in the section
        r = np.array([xi, y, z]) - ref
        force = -m * f
        k += r[1] * force[2] - r[2] * force[1]
        mm += r[2] * force[0] - r[0] * force[2]
        n += r[0] * force[1] - r[1] * force[0]
    tol = 1e-6 * m_tot * G0
    assert w[3] == pytest.approx(k, abs=tol)
    assert w[4] == pytest.approx(mm, abs=tol)
    assert w[5] == pytest.approx(n, abs=tol)


def test_tank_specific_force_is_carried_to_each_compartment(two_compartments):
    """Yaw rate: each compartment feels its own centripetal specific force."""
    model = two_compartments
    r = 0.4
    ref = np.zeros(3)
    f = np.array([0.0, 2.0, G0])
    omega = np.array([0.0, 0.0, r])
    local_fx = [-(r**2) * xi for xi in (-1.5, -5.0)]  # ω × (ω × (x, 0, 0)) = (-r² x, 0, 0)
    states = [np.array([math.atan2(2.0, G0), 0.0, math.atan2(fx, G0), 0.0]) for fx in local_fx]
    w = tank_wrench(model, states, None, f, omega, reference=ref)
    x_force = sum(-c.mass * fx for c, fx in zip(model.compartments, local_fx, strict=True))
    assert w[0] == pytest.approx(x_force, rel=1e-6)


@pytest.mark.parametrize('compiled', [True, False], ids=['compiled', 'python'])
def test_path_tables_give_nan_at_a_non_finite_angle(compiled):
    """``_kernels.path_eval`` / ``path_inertia`` on the unit circle's table: the spline's
    values at finite angles (``sin θ``, ``-cos θ`` and their derivatives, to the quintic
    spline's interpolation error on 256 cells, bounded by 1e-9), and all NaN at a NaN or
    infinite angle, compiled and as plain Python (``NUMBA_DISABLE_JIT``; there
    ``math.floor(nan)`` raised before the kernels tested the angle)."""
    from tank_slosh_ros.physics import _kernels
    from tank_slosh_ros.physics.slosh import _PeriodicCurve

    n = 256
    theta = -math.pi + 2.0 * math.pi * np.arange(n) / n
    curve = _PeriodicCurve(np.sin(theta), -np.cos(theta))
    table = curve._table
    path_eval, inertia = _kernels.path_eval, _kernels.path_inertia
    if not compiled:        # the Python source (itself under NUMBA_DISABLE_JIT)
        path_eval, inertia = (getattr(f, 'py_func', f) for f in (path_eval, inertia))
    for t in (-math.pi, -1.0, 0.0, 0.3, 3.0, 7.5):
        got = path_eval(table, 0, t)
        want = (math.sin(t), -math.cos(t), math.cos(t), math.sin(t), -math.sin(t), math.cos(t))
        assert np.allclose(got, want, rtol=0.0, atol=1e-9), (t, got)
        assert np.allclose(inertia(table, 0, t), (1.0, 0.0), rtol=0.0, atol=1e-12)
    for t in (math.nan, math.inf, -math.inf):
        assert all(math.isnan(v) for v in path_eval(table, 0, t)), t
        assert all(math.isnan(v) for v in inertia(table, 0, t)), t
