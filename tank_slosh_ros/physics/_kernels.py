"""Compiled (numba) equations of the coupled vehicle and liquid model: their one implementation.

``roll_plane.RollPlaneModel``, ``yaw_plane.YawPlane`` and ``simulate.CoupledModel`` pack their
parameters into the flat arrays described below and call these functions; the physics (and its
derivation and sources) is documented in those modules, each kernel names the equations it
evaluates.  Every function is ``numba.njit(cache=True)``: the first call in a fresh checkout
compiles (reported separately by ``benchmarks/bench_simulate.py``), later processes load the
machine code from ``__pycache__``.  With ``NUMBA_DISABLE_JIT=1`` the same source runs in the
interpreter (the pure-Python baseline of the benchmark).

Array layouts (float64, C order; indices are the module constants):

- ``yp``: yaw plane, ``YP_*`` header then ``YP_PER_GROUP`` values per axle group (lever arm
  m, on the semitrailer 0/1, steered 0/1, cornering stiffness N/rad, friction cap N).
- ``rp``: roll plane, ``RP_*`` header then four blocks of ``n_groups`` values: track (m),
  tyre stiffness per side (N/m), tyre damping per side (N·s/m), static tyre deflection (m).
- ``lq``: ``(n_compartments, LQ_COLS)`` liquid of each compartment (``LQ_*`` columns).
- ``cf``: ``(n_curves, n, 3, 6)`` Taylor coefficients of periodic quintic splines about the
  midpoints of their ``n`` intervals over ``θ ∈ [-π, π)`` (the layout of
  ``slosh._PeriodicCurve``): rows 0-1 the path ``(u, z)``, row 2 the kinetic-energy ratio
  ``I(θ)`` (1 but for the lateral slosh models; ``slosh`` module docstring): the bob paths of
  the lateral and longitudinal slosh models and the quasi-static C.G. loci.
- Coupled state ``x = [yaw plane (n_yaw), q (n), q̇ (n), χ (n_lon), χ̇ (n_lon)]``; inputs
  ``u = [δ, a_x, z_L, z_R, ż_L, ż_R]`` (rad, m/s², m, m, m/s, m/s).

The integrator pieces reproduce ``scipy.integrate.RK45`` (Dormand & Prince 1980, J. Comput.
Appl. Math. 6(1); its tableau, error estimate, step-size control and quartic dense output,
Shampine 1986, Math. Comp. 46(173)) so that a simulation gives scipy's solution to round-off.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from tank_slosh_ros import numba_cache

# A read-only install: its compiled kernels into the user's cache first (numba_cache).
numba_cache.seed(__file__)
_jit = numba.njit(cache=True, fastmath=False, nogil=True)
_jit_inline = numba.njit(cache=True, fastmath=False, nogil=True, inline='always')
"""For ``_mass_point``, called per mass point: inlined into its callers in numba's IR (eight
points 0.60 µs called, 0.47 µs inlined)."""
_jit_leaf = numba.njit(cache=True, fastmath=False, nogil=True, _nrt=False)
"""For the functions that allocate nothing and return no array (the right-hand side's pieces):
compiled without numba's reference counting (the runtime's ``NRT``; numba's own flag ``_nrt``).
Every array argument of an ordinary compiled function costs an atomic increment and decrement
of its reference count per call, which the refcount pruning cannot remove across these
branches: they were 36 % of ``predict_rk4``'s CPU time (``perf``), and without them it takes
0.26 ms instead of 0.58 ms.  Such a function cannot allocate (numba refuses to compile it) and
must not return an array (the caller would own a reference it was never given)."""

# -- yaw plane parameters ---------------------------------------------------------------------
YP_ARTICULATED, YP_N_GROUPS, YP_M1, YP_I1, YP_M2, YP_I2, YP_L_HITCH, YP_D2 = range(8)
YP_HEADER = 8
YP_PER_GROUP = 5  # lever, on trailer, steered, cornering stiffness, friction cap

# -- roll plane parameters --------------------------------------------------------------------
(RP_G, RP_M_U, RP_I_U, RP_M_S, RP_W_SY, RP_W_SZ, RP_I_S, RP_H_ROLL, RP_H_UNSPRUNG, RP_TANK_Z,
 RP_K_ROLL, RP_C_ROLL, RP_STOP, RP_STOP_FACTOR, RP_N_GROUPS, RP_N_Q, RP_N_LON) = range(17)
RP_HEADER = 17

# -- liquid table columns ---------------------------------------------------------------------
(LQ_X, LQ_FIXED_M, LQ_FIXED_Y, LQ_FIXED_Z, LQ_KIND, LQ_MOVE_M, LQ_CURVE, LQ_COORD, LQ_ZETA,
 LQ_OMEGA, LQ_KAPPA, LQ_MASS, LQ_LON, LQ_LON_M0, LQ_LON_M1, LQ_LON_X0, LQ_LON_Z0, LQ_LON_CURVE,
 LQ_LON_STATE, LQ_LON_ZETA, LQ_LON_OMEGA, LQ_LON_KAPPA) = range(22)
LQ_COLS = 22
KIND_NONE, KIND_QUASI_STATIC, KIND_SLOSH = 0, 1, 2

# -- point flags ------------------------------------------------------------------------------
POINT_BODY, POINT_FIXED_LIQUID, POINT_MOVING_LIQUID = 0, 1, 2

ROLLED_OVER = 1.0
"""Sprung roll angle (rad, 57°) taken as a completed rollover (``simulate.ROLLED_OVER``)."""

# -- RK45 (Dormand-Prince) tableau, exactly scipy's -------------------------------------------
# Dormand & Prince (1980), RK5(4)7M: nodes c, coefficients a, fifth-order weights b and the
# error weights e = b - b* (b* the fourth-order weights, its seventh stage the FSAL one); the
# quartic dense output of Shampine (1986) for the optimum c_6 (``RK_P``).  Written as
# scipy.integrate.RK45 writes them: the same rationals, so the same doubles
# (``test_simulate.py::test_rk45_tableau_is_scipys`` holds them equal).
# Written out rather than read from scipy: importing scipy.integrate took 0.25 s of every
# command that loads the kernels (the node's start and each replay).
RK_C = np.array([0, 1/5, 3/10, 4/5, 8/9, 1], dtype=np.float64)
RK_A = np.array([
    [0, 0, 0, 0, 0],
    [1/5, 0, 0, 0, 0],
    [3/40, 9/40, 0, 0, 0],
    [44/45, -56/15, 32/9, 0, 0],
    [19372/6561, -25360/2187, 64448/6561, -212/729, 0],
    [9017/3168, -355/33, 46732/5247, 49/176, -5103/18656]], dtype=np.float64)
RK_B = np.array([35/384, 0, 500/1113, 125/192, -2187/6784, 11/84], dtype=np.float64)
RK_E = np.array([-71/57600, 0, 71/16695, -71/1920, 17253/339200, -22/525, 1/40],
                dtype=np.float64)
RK_P = np.array([
    [1, -8048581381/2820520608, 8663915743/2820520608, -12715105075/11282082432],
    [0, 0, 0, 0],
    [0, 131558114200/32700410799, -68118460800/10900136933, 87487479700/32700410799],
    [0, -1754552775/470086768, 14199869525/1410260304, -10690763975/1880347072],
    [0, 127303824393/49829197408, -318862633887/49829197408, 701980252875/199316789632],
    [0, -282668133/205662961, 2019193451/616988883, -1453857185/822651844],
    [0, 40617522/29380423, -110615467/29380423, 69997945/29380423]], dtype=np.float64)
RK_STAGES = 6
RK_ERROR_ORDER = 4
"""Order of the embedded (error-estimating) formula."""
RK_ERROR_EXPONENT = -1.0 / (RK_ERROR_ORDER + 1)
RK_SAFETY, RK_MIN_FACTOR, RK_MAX_FACTOR = 0.9, 0.2, 10.0  # scipy.integrate._ivp.rk


# =============================================================================================
# Paths
# =============================================================================================
@_jit_leaf
def _cell(n, theta):
    """Cell ``i`` of ``theta`` (rad) in a periodic table of ``n`` cells, offset ``x`` (rad).

    The cells cover ``[-π, π)``; ``x`` is ``theta``'s distance from its cell's middle.  A
    non-finite ``theta`` gives cell 0 and ``x = NaN``, so every value of the cell's
    polynomial is NaN (the estimator's non-finite check then restarts it).  Without the test,
    compiled code turns the NaN into an arbitrary integer and Python raises ``ValueError``.
    """
    h = 2.0 * math.pi / n
    s = (theta + math.pi) * (1.0 / h)
    if not math.isfinite(s):
        return 0, math.nan
    fi = math.floor(s)
    return int(fi) % n, (s - fi - 0.5) * h


@_jit_leaf
def path_eval(cf, k, theta):
    """``(u, z, u', z', u'', z'')`` of curve ``k`` at ``theta`` (rad): m, m/rad, m/rad².

    The Horner evaluation of ``slosh._PeriodicCurve.eval`` on its coefficient table.
    """
    i, x = _cell(cf.shape[1], theta)
    c = cf[k, i]
    a0, a1, a2, a3, a4, a5 = c[0, 0], c[0, 1], c[0, 2], c[0, 3], c[0, 4], c[0, 5]
    b0, b1, b2, b3, b4, b5 = c[1, 0], c[1, 1], c[1, 2], c[1, 3], c[1, 4], c[1, 5]
    u = a0 + x * (a1 + x * (a2 + x * (a3 + x * (a4 + x * a5))))
    z = b0 + x * (b1 + x * (b2 + x * (b3 + x * (b4 + x * b5))))
    du = a1 + x * (2.0 * a2 + x * (3.0 * a3 + x * (4.0 * a4 + x * 5.0 * a5)))
    dz = b1 + x * (2.0 * b2 + x * (3.0 * b3 + x * (4.0 * b4 + x * 5.0 * b5)))
    ddu = 2.0 * a2 + x * (6.0 * a3 + x * (12.0 * a4 + x * 20.0 * a5))
    ddz = 2.0 * b2 + x * (6.0 * b3 + x * (12.0 * b4 + x * 20.0 * b5))
    return u, z, du, dz, ddu, ddz


@_jit_leaf
def path_inertia(cf, k, theta):
    """Kinetic-energy ratio ``I(θ)`` of curve ``k`` (third row of its table) and ``dI/dθ``."""
    i, x = _cell(cf.shape[1], theta)
    c = cf[k, i]
    a0, a1, a2, a3, a4, a5 = c[2, 0], c[2, 1], c[2, 2], c[2, 3], c[2, 4], c[2, 5]
    return (a0 + x * (a1 + x * (a2 + x * (a3 + x * (a4 + x * a5)))),
            a1 + x * (2.0 * a2 + x * (3.0 * a3 + x * (4.0 * a4 + x * 5.0 * a5))))


# =============================================================================================
# Small linear algebra
# =============================================================================================
@_jit_leaf
def _solve_spd(a, b, n):
    """``a⁻¹ b`` of the leading ``n x n`` block of a symmetric positive definite ``a``, in place.

    Gaussian elimination without pivoting, stable for such matrices (Golub & Van Loan, *Matrix
    Computations*, 4th ed., 2013, sec. 4.2): for the mass matrices of Kane's and Lagrange's
    equations, which are.  ``a`` is overwritten, the solution is left in ``b[:n]``.
    """
    for col in range(n):
        inv = 1.0 / a[col, col]
        for r in range(col + 1, n):
            fac = a[r, col] * inv
            for c in range(col + 1, n):
                a[r, c] -= fac * a[col, c]
            b[r] -= fac * b[col]
    for r in range(n - 1, -1, -1):
        acc = b[r]
        for c in range(r + 1, n):
            acc -= a[r, c] * b[c]
        b[r] = acc / a[r, r]


# =============================================================================================
# Yaw plane (yaw_plane.YawPlane: single-track by Kane's method)
# =============================================================================================
@_jit
def yaw_derivatives(yp, x, delta, a_x, head, forces):
    """Yaw-plane state derivative and lateral acceleration (``yaw_plane`` module docstring).

    ``_yaw_derivatives`` with its scratch arrays allocated here (see there).
    """
    return _yaw_derivatives(yp, x, delta, a_x, head, forces, np.empty((6, 3)),
                            np.empty((3, 3)), np.empty(3))


@_jit_leaf
def _yaw_derivatives(yp, x, delta, a_x, head, forces, wk, mass3, rhs3):
    """Yaw-plane state derivative and lateral acceleration (``yaw_plane`` module docstring).

    Kane's equations ``M ẇ = Σ Pᵀ F - Σ m_b Pᵀ a_b0`` with tanh-saturated tyre forces.

    Args:
        yp: Yaw-plane parameters (module docstring).
        x: State ``[X, Y, ψ, u, v, r (, γ, r_2)]`` (m, rad, m/s, rad/s); a longer array (the
            coupled state) is read only there.
        delta: Road-wheel angle, rad (+left).
        a_x: Longitudinal acceleration ``u̇``, m/s².
        head: Output, ``ẋ`` in its first ``n_yaw`` entries.
        forces: Output, lateral tyre force per axle group, N.
        wk: Scratch ``(6, 3)``: rows ``w``, generalised tyre forces, ``P`` (2), ``P_2`` (2).
        mass3: Scratch ``(3, 3)`` for the mass matrix (its leading ``n_w x n_w`` block).
        rhs3: Scratch ``(3,)`` for the right-hand side (its first ``n_w`` entries).

    Returns:
        Mass-weighted lateral acceleration of the units in their own axes, m/s² (+left).
    """
    art = yp[YP_ARTICULATED] != 0.0
    ng = int(yp[YP_N_GROUPS])
    nw = 3 if art else 2
    psi1, u, v1, r1 = x[2], x[3], x[4], x[5]
    e1x, e1y = math.cos(psi1), math.sin(psi1)
    n1x, n1y = -e1y, e1x
    wk[:, :] = 0.0
    w = wk[0]
    w[0], w[1] = v1, r1
    e2x = e2y = n2x = n2y = 0.0
    r2 = 0.0
    if art:
        r2 = x[7]
        psi2 = psi1 - x[6]
        e2x, e2y = math.cos(psi2), math.sin(psi2)
        n2x, n2y = -e2y, e2x
        w[2] = r2
    l_hitch, d2 = yp[YP_L_HITCH], yp[YP_D2]
    q_active = wk[1]
    p = wk[2:4]
    u_eff = max(u, 0.5)
    for i in range(ng):
        base = YP_HEADER + YP_PER_GROUP * i
        lever, on_trailer, steered = yp[base], yp[base + 1], yp[base + 2]
        cornering, cap = yp[base + 3], yp[base + 4]
        p[:, :] = 0.0
        p[0, 0], p[1, 0] = n1x, n1y
        if on_trailer != 0.0:
            p[0, 1], p[1, 1] = l_hitch * n1x, l_hitch * n1y
            p[0, 2], p[1, 2] = -lever * n2x, -lever * n2y
            hx, hy = e2x, e2y
        else:
            p[0, 1], p[1, 1] = lever * n1x, lever * n1y
            hx, hy = e1x, e1y
        vx = u_eff * e1x
        vy = u_eff * e1y
        for j in range(nw):
            vx += p[0, j] * w[j]
            vy += p[1, j] * w[j]
        if steered != 0.0:
            c, s = math.cos(delta), math.sin(delta)
            hx, hy = c * hx - s * hy, s * hx + c * hy
        nx, ny = -hy, hx
        alpha = math.atan2(vx * nx + vy * ny, vx * hx + vy * hy)
        f = -cap * math.tanh(cornering * alpha / cap)
        forces[i] = f
        for j in range(nw):
            q_active[j] += (p[0, j] * nx + p[1, j] * ny) * f
    m1, i1 = yp[YP_M1], yp[YP_I1]
    a10x = a_x * e1x + u * r1 * n1x - v1 * r1 * e1x
    a10y = a_x * e1y + u * r1 * n1y - v1 * r1 * e1y
    mass, rhs = mass3, rhs3  # the leading n_w x n_w block and n_w entries
    for a in range(3):
        rhs[a] = 0.0
        for b in range(3):
            mass[a, b] = 0.0
    # Tractor C.G.: partial velocity n1 for v1 only.
    mass[0, 0] = m1 * (n1x * n1x + n1y * n1y)
    mass[1, 1] += i1
    for j in range(nw):
        rhs[j] = q_active[j]
    rhs[0] -= m1 * (n1x * a10x + n1y * a10y)
    p2 = wk[4:6]
    a20x = a20y = 0.0
    m2 = 0.0
    if art:
        m2, i2 = yp[YP_M2], yp[YP_I2]
        p2[0, 0], p2[1, 0] = n1x, n1y
        p2[0, 1], p2[1, 1] = l_hitch * n1x, l_hitch * n1y
        p2[0, 2], p2[1, 2] = -d2 * n2x, -d2 * n2y
        a20x = a10x - l_hitch * r1 * r1 * e1x + d2 * r2 * r2 * e2x
        a20y = a10y - l_hitch * r1 * r1 * e1y + d2 * r2 * r2 * e2y
        for a in range(3):
            for b in range(3):
                mass[a, b] += m2 * (p2[0, a] * p2[0, b] + p2[1, a] * p2[1, b])
            rhs[a] -= m2 * (p2[0, a] * a20x + p2[1, a] * a20y)
        mass[2, 2] += i2
    _solve_spd(mass, rhs, nw)  # Kane's mass matrix is symmetric positive definite
    wd = rhs
    a1 = (n1x * wd[0] + a10x) * n1x + (n1y * wd[0] + a10y) * n1y
    head[0] = u * e1x + v1 * n1x
    head[1] = u * e1y + v1 * n1y
    head[2] = r1
    head[3] = a_x
    head[4] = wd[0]
    head[5] = wd[1]
    if art:
        ax2, ay2 = a20x, a20y
        for j in range(3):
            ax2 += p2[0, j] * wd[j]
            ay2 += p2[1, j] * wd[j]
        a2 = ax2 * n2x + ay2 * n2y
        head[6] = r1 - r2
        head[7] = wd[2]
        return (m1 * a1 + m2 * a2) / (m1 + m2)
    return a1


# =============================================================================================
# Roll plane (roll_plane.RollPlaneModel: Lagrange's equations of point masses)
# =============================================================================================
@_jit_leaf
def n_points(lq):
    """Number of mass points: axles, sprung aggregate, fixed and moving liquid masses."""
    k = 2
    for i in range(lq.shape[0]):
        if lq[i, LQ_FIXED_M] > 0.0:
            k += 1
        if lq[i, LQ_KIND] != KIND_NONE and lq[i, LQ_MOVE_M] > 0.0:
            k += 1
    return k


@_jit_inline
def _mass_point(rp, lq, cf, q, qd, a_y, idx, trig):
    """One mass point of ``mass_points``: mass, position, Jacobian and convective acceleration.

    ``idx`` -2 is the axle point, -1 the sprung aggregate, ``2 i`` and ``2 i + 1`` the fixed
    and the moving liquid of compartment ``i``; ``trig = (cos φ_u, sin φ_u, cos φ_s, sin φ_s)``.
    The Jacobian has nonzero columns among ``z_u, φ_u, φ_s`` and at most one slosh angle
    ``col``; its ``z_u`` column is ``(0, 1)`` for every point.

    Returns:
        ``(m, flag, comp, y, z, J_φu (y, z), J_φs (y, z), col, J_col (y, z), c (y, z),
        P'·P'')``: kg, ``POINT_*``, compartment (-1 for the body), m, m/rad, column (-1:
        none), m/rad, m/s², m²/rad³ (0 without a slosh column).  ``m = 0``: no such point.
    """
    cu, su, cs, ss = trig
    z_u = q[0]
    dz_u, dphi_u, dphi_s = qd[0], qd[1], qd[2]
    if idx == -2:
        # Axle point at b = (0, h_u) from O in axle axes: rb = R(φ_u) b.
        h_u = rp[RP_H_UNSPRUNG]
        rby, rbz = -su * h_u, cu * h_u
        return (rp[RP_M_U], POINT_BODY, -1, rby, z_u + rbz, -z_u - rbz, rby, 0.0, 0.0, -1,
                0.0, 0.0, -dz_u * dphi_u - dphi_u * dphi_u * rby, -dphi_u * dphi_u * rbz, 0.0)
    h_r = rp[RP_H_ROLL]
    tz = rp[RP_TANK_Z]
    wy = wz = dpy = dpz = ddpy = ddpz = 0.0
    col = -1
    if idx == -1:
        m, wy, wz, f, c_i = rp[RP_M_S], rp[RP_W_SY], rp[RP_W_SZ], POINT_BODY, -1
    else:
        c_i = idx // 2
        if idx % 2 == 0:
            m = lq[c_i, LQ_FIXED_M]
            wy, wz = lq[c_i, LQ_FIXED_Y], tz + lq[c_i, LQ_FIXED_Z]
            f = POINT_FIXED_LIQUID
        else:
            kind = lq[c_i, LQ_KIND]
            m = lq[c_i, LQ_MOVE_M] if kind != KIND_NONE else 0.0
            f = POINT_MOVING_LIQUID
            if m > 0.0:
                if kind == KIND_QUASI_STATIC:
                    # Quasi-static centroid at θ = atan(a_y/g) + φ_s (paper eqs. 7-8).
                    theta = math.atan2(a_y, rp[RP_G]) + q[2]
                    py, pz, _, _, _, _ = path_eval(cf, int(lq[c_i, LQ_CURVE]), theta)
                else:
                    col = int(lq[c_i, LQ_COORD])
                    py, pz, dpy, dpz, ddpy, ddpz = path_eval(cf, int(lq[c_i, LQ_CURVE]),
                                                             q[col])
                wy, wz = py, tz + pz
    if m <= 0.0:
        return (0.0, f, c_i, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1, 0.0, 0.0, 0.0, 0.0, 0.0)
    # Roll-axis pin at (0, h_r) on the axles; the point at w from it on the sprung body.
    rwy, rwz = cs * wy - ss * wz, ss * wy + cs * wz
    cy = -dz_u * dphi_u + dphi_u * dphi_u * su * h_r - dphi_s * dphi_s * rwy
    cz = -dphi_u * dphi_u * cu * h_r - dphi_s * dphi_s * rwz
    sy = sz = 0.0
    if col >= 0:
        # Sloshing mass on its path P(θ): J[:, θ] = R_s P', c += 2 φ̇_s θ̇ S R_s P' + θ̇² R_s P''
        dth = qd[col]
        sy, sz = cs * dpy - ss * dpz, ss * dpy + cs * dpz
        cy += 2.0 * dphi_s * dth * (-sz) + dth * dth * (cs * ddpy - ss * ddpz)
        cz += 2.0 * dphi_s * dth * sy + dth * dth * (ss * ddpy + cs * ddpz)
    return (m, f, c_i, -su * h_r + rwy, z_u + cu * h_r + rwz, -z_u - cu * h_r, -su * h_r,
            -rwz, rwy, col, sy, sz, cy, cz, dpy * ddpy + dpz * ddpz)


@_jit_leaf
def mass_points(rp, lq, cf, q, qd, a_y, pm, pr, pj, pc, flag, comp):
    """Every mass point's mass, position, Jacobian and convective acceleration.

    Axle point O at ``(y_O, z_u)`` turned by ``φ_u`` with the rolling constraint
    ``ẏ_O = -z_u φ̇_u`` (the tyres' lateral reaction acts at road level); the sprung body turns
    by ``φ_s`` about the roll-axis pin; each sloshing mass runs on its path ``P(θ)`` in the
    body (``roll_plane`` module docstring).  ``r̈ = J q̈ + c``.  Each point is
    ``_mass_point``'s.

    Args:
        rp: Roll-plane parameters.
        lq: Liquid table.
        cf: Path tables.
        q: Coordinates ``[z_u, φ_u, φ_s, θ...]`` (m, rad).
        qd: Their rates (m/s, rad/s).
        a_y: Lateral acceleration, m/s² (places the quasi-static liquid).
        pm: Output ``(k_max,)``, masses, kg.
        pr: Output ``(k_max, 2)``, positions ``(y, z)`` (road at ``z = 0``), m.
        pj: Output ``(k_max, 2, n)``, Jacobians ``∂r/∂q`` (m, m/rad).
        pc: Output ``(k_max, 2)``, convective accelerations ``J̇ q̇``, m/s².
        flag: Output ``(k_max,)`` int, ``POINT_*``.
        comp: Output ``(k_max,)`` int, compartment of a liquid point, -1 otherwise.

    Returns:
        The number ``k <= n_points(lq)`` of points filled.
    """
    trig = (math.cos(q[1]), math.sin(q[1]), math.cos(q[2]), math.sin(q[2]))
    pj[:, :, :] = 0.0
    k = 0
    for idx in range(-2, 2 * lq.shape[0]):
        m, f, c_i, y, z, j1y, j1z, j2y, j2z, col, jty, jtz, cy, cz, _ = _mass_point(
            rp, lq, cf, q, qd, a_y, idx, trig)
        if m <= 0.0 and idx != -2:  # the axle point is always the first (n_points)
            continue
        pm[k] = m
        pr[k, 0], pr[k, 1] = y, z
        pj[k, 1, 0] = 1.0
        pj[k, 0, 1], pj[k, 1, 1] = j1y, j1z
        pj[k, 0, 2], pj[k, 1, 2] = j2y, j2z
        if col >= 0:
            pj[k, 0, col], pj[k, 1, col] = jty, jtz
        pc[k, 0], pc[k, 1] = cy, cz
        flag[k], comp[k] = f, c_i
        k += 1
    return k


@_jit_leaf
def tyre_springs(rp, q, qd, road, raw, lever):
    """Tyre spring-damper forces before the unilateral clip (negative: lifted).

    The contact of side ``s`` (+1 left, -1 right) is at height ``z_u + s T/2 sin φ_u``; a tyre
    off the road carries nothing, whatever its damper says (Gillespie 1992, ch. 9).

    Args:
        rp: Roll-plane parameters.
        q: Coordinates (m, rad); only ``z_u, φ_u`` are read.
        qd: Rates (m/s, rad/s).
        road: ``(z_L, z_R, ż_L, ż_R)`` road heights and rates, m and m/s.
        raw: Output ``(2, n_groups)``, left then right, N.
        lever: Output ``(2, n_groups)``, ``∂z_c/∂φ_u``, m/rad.
    """
    _tyre_springs(rp, q, qd, road, raw, lever, math.sin(q[1]), math.cos(q[1]))


@_jit_leaf
def _tyre_springs(rp, q, qd, road, raw, lever, s, c):
    """``tyre_springs`` with ``s, c = sin φ_u, cos φ_u`` known (``_roll_system`` has them)."""
    ng = int(rp[RP_N_GROUPS])
    z_u, dz_u, dphi_u = q[0], qd[0], qd[1]
    b = RP_HEADER
    for side in range(2):
        sign = 1.0 if side == 0 else -1.0
        z_road, dz_road = road[side], road[2 + side]
        for g in range(ng):
            half = 0.5 * rp[b + g]
            kt, ct, defl0 = rp[b + ng + g], rp[b + 2 * ng + g], rp[b + 3 * ng + g]
            z_c = z_u + sign * half * s
            lev = sign * half * c
            dz_c = dz_u + dphi_u * lev
            defl = defl0 + z_road - z_c
            force = kt * defl + ct * (dz_road - dz_c)
            if not defl > 0.0:
                force = min(force, kt * defl)
            raw[side, g] = force
            lever[side, g] = lev


@_jit
def roll_system(rp, lq, cf, q, qd, a_y, road, mass, rhs, tyres):
    """Mass matrix and right-hand side of Lagrange's equations ``M q̈ = Q``.

    ``_roll_system`` with its scratch array allocated here (see there).
    """
    _roll_system(rp, lq, cf, q, qd, a_y, road, mass, rhs, tyres,
                 np.empty((2, int(rp[RP_N_GROUPS]))))


@_jit_leaf
def _roll_system(rp, lq, cf, q, qd, a_y, road, mass, rhs, tyres, lever):
    """Mass matrix and right-hand side of Lagrange's equations ``M q̈ = Q``.

    ``M = Σ m Jᵀ J + diag(I_u, I_s)``, ``Q = Σ Jᵀ m (G - c)`` with ``G = (-a_y, -g)``, plus the
    sloshing masses' internal kinetic energy ``½ m_1 ΔJ θ̇²`` (``slosh`` module docstring), the
    tyres, the suspension (with bump stop) and the slosh damping as an internal pair between
    liquid and tank (``roll_plane`` module docstring).

    Args:
        rp: Roll-plane parameters.
        lq: Liquid table.
        cf: Path tables.
        q: Coordinates (m, rad).
        qd: Rates (m/s, rad/s).
        a_y: Lateral acceleration of the vehicle frame, m/s² (+left).
        road: ``(z_L, z_R, ż_L, ż_R)``, m and m/s.
        mass: Output ``(n, n)``, kg, kg·m, kg·m².
        rhs: Output ``(n,)``, N and N·m.
        tyres: Output ``(2, n_groups)``, clipped vertical tyre forces, N.
        lever: Scratch ``(2, n_groups)``: the contacts' ``∂z_c/∂φ_u``, m/rad.

    ``M`` is an arrow matrix: a dense block in ``(z_u, φ_u, φ_s)`` and, per slosh angle,
    only its diagonal entry and its couplings with those three (each moving point has at most
    one slosh column, ``_mass_point``); ``_solve_arrow`` relies on it.
    """
    ng = int(rp[RP_N_GROUPS])
    trig = (math.cos(q[1]), math.sin(q[1]), math.cos(q[2]), math.sin(q[2]))
    gy, gz = -a_y, -rp[RP_G]
    n = rhs.shape[0]
    for r in range(n):
        rhs[r] = 0.0
        for c in range(n):
            mass[r, c] = 0.0
    slosh_on_body = 0.0  # Σ slosh damping torques, on the tank (φ_s)
    for k in range(lq.shape[0] + 2):
        # The axle point, the sprung aggregate, the moving liquids (the fixed liquid masses are
        # in the sprung aggregate: rp[RP_M_S]).
        idx = k - 2 if k < 2 else 2 * (k - 2) + 1
        m, f, c_i, _, _, j1y, j1z, j2y, j2z, col, jty, jtz, cy, cz, pdd = _mass_point(
            rp, lq, cf, q, qd, a_y, idx, trig)
        if m <= 0.0:
            continue
        fy, fz = m * (gy - cy), m * (gz - cz)
        # Columns z_u, φ_u, φ_s (and θ): M += m Jᵀ J, Q += Jᵀ m (G - c), ascending order.
        rhs[0] += fz
        rhs[1] += j1y * fy + j1z * fz
        rhs[2] += j2y * fy + j2z * fz
        mass[0, 0] += m
        mass[0, 1] += m * j1z
        mass[0, 2] += m * j2z
        mass[1, 0] += m * j1z
        mass[1, 1] += m * (j1y * j1y + j1z * j1z)
        mass[1, 2] += m * (j1y * j2y + j1z * j2z)
        mass[2, 0] += m * j2z
        mass[2, 1] += m * (j2y * j1y + j2z * j1z)
        mass[2, 2] += m * (j2y * j2y + j2z * j2z)
        if col >= 0:
            rhs[col] += jty * fy + jtz * fz
            mass[0, col] += m * jtz
            mass[1, col] += m * (j1y * jty + j1z * jtz)
            mass[2, col] += m * (j2y * jty + j2z * jtz)
            mass[col, 0] += m * jtz
            mass[col, 1] += m * (jty * j1y + jtz * j1z)
            mass[col, 2] += m * (jty * j2y + jtz * j2z)
            q2 = jty * jty + jtz * jtz
            mass[col, col] += m * q2
            # Internal kinetic energy ½ m_1 (I - 1)|P'|² θ̇² (slosh module docstring)
            crv = int(lq[c_i, LQ_CURVE])
            ratio, dratio = path_inertia(cf, crv, q[col])
            mass[col, col] += m * (ratio - 1.0) * q2
            rhs[col] -= m * (0.5 * dratio * q2 + (ratio - 1.0) * pdd) * qd[col] * qd[col]
            # Slosh damping m_1 J (2ζω_1 + κ|θ̇_rel|) θ̇_rel, J = I |P'|², an internal pair
            # between the liquid and the tank (|R_s P'| = |P'|).
            rel = qd[col] - qd[2]
            torque = m * ratio * q2 * (
                2.0 * lq[c_i, LQ_ZETA] * lq[c_i, LQ_OMEGA] + lq[c_i, LQ_KAPPA] * abs(rel)) * rel
            rhs[col] -= torque
            slosh_on_body += torque
    mass[1, 1] += rp[RP_I_U]
    mass[2, 2] += rp[RP_I_S]
    _tyre_springs(rp, q, qd, road, tyres, lever, trig[1], trig[0])
    q_z = q_phi = 0.0
    for side in range(2):
        # Sum each side first: with equal loads the two sides cancel exactly (no round-off roll).
        s_z = s_phi = 0.0
        for g in range(ng):
            f = max(tyres[side, g], 0.0)
            tyres[side, g] = f
            s_z += f
            s_phi += f * lever[side, g]
        q_z += s_z
        q_phi += s_phi
    rhs[0] += q_z
    rhs[1] += q_phi
    rel, drel = q[2] - q[1], qd[2] - qd[1]
    k_roll = rp[RP_K_ROLL]
    moment = -k_roll * rel - rp[RP_C_ROLL] * drel
    stop = rp[RP_STOP]
    if abs(rel) > stop:
        moment -= rp[RP_STOP_FACTOR] * k_roll * (rel - math.copysign(stop, rel))
    rhs[2] += moment
    rhs[1] -= moment
    rhs[2] += slosh_on_body


@_jit_leaf
def _solve_arrow(a, b):
    """``a⁻¹ b`` for the arrow-shaped mass matrix of ``_roll_system``, in place into ``b``.

    With ``a = [[A, B], [Bᵀ, D]]``, ``A`` the dense ``3 x 3`` block of ``(z_u, φ_u, φ_s)`` and
    ``D`` diagonal (the slosh angles), block elimination of the slosh angles first leaves the
    Schur complement ``S = A - B D⁻¹ Bᵀ`` (symmetric positive definite like ``a``): ``S x =
    b_1 - B D⁻¹ b_2``, then ``y = D⁻¹ (b_2 - Bᵀ x)`` (Golub & Van Loan, *Matrix Computations*,
    4th ed., 2013, sec. 3.2.11).  ``a`` is overwritten.  ``3 x 3 + n_slosh`` work instead of
    dense elimination's ``(3 + n_slosh)³/3`` with pivoting.
    """
    n = b.shape[0]
    for j in range(3, n):
        inv = 1.0 / a[j, j]
        bj = b[j] * inv
        c0, c1, c2 = a[0, j], a[1, j], a[2, j]
        d0, d1, d2 = c0 * inv, c1 * inv, c2 * inv
        b[0] -= c0 * bj
        b[1] -= c1 * bj
        b[2] -= c2 * bj
        a[0, 0] -= c0 * d0
        a[0, 1] -= c0 * d1
        a[0, 2] -= c0 * d2
        a[1, 0] -= c1 * d0
        a[1, 1] -= c1 * d1
        a[1, 2] -= c1 * d2
        a[2, 0] -= c2 * d0
        a[2, 1] -= c2 * d1
        a[2, 2] -= c2 * d2
    _solve_spd(a, b, 3)
    x0, x1, x2 = b[0], b[1], b[2]
    for j in range(3, n):
        b[j] = (b[j] - a[0, j] * x0 - a[1, j] * x1 - a[2, j] * x2) / a[j, j]


@_jit
def roll_accelerations(rp, lq, cf, q, qd, a_y, road, tyres):
    """``q̈`` of the roll plane (``roll_system`` solved); clipped tyre forces into ``tyres``."""
    n = q.shape[0]
    rhs = np.empty(n)
    _roll_accelerations(rp, lq, cf, q, qd, a_y, road, tyres, np.empty((n, n)), rhs,
                        np.empty((2, int(rp[RP_N_GROUPS]))))
    return rhs


@_jit_leaf
def _roll_accelerations(rp, lq, cf, q, qd, a_y, road, tyres, mass, rhs, lever):
    """``roll_accelerations`` with the scratch arrays of ``_roll_system`` given, into ``rhs``."""
    _roll_system(rp, lq, cf, q, qd, a_y, road, mass, rhs, tyres, lever)
    _solve_arrow(mass, rhs)


# =============================================================================================
# A sprung-body point; planar slosh (slosh._accel_terms, slosh._wrench: also the estimator's);
# the longitudinal slosh (slosh.LongitudinalSlosh with Ω = -q = 0)
# =============================================================================================
@_jit_leaf
def body_point_specific_force(rp, q, qd, qdd, a_y, wy, wz):
    """Specific force ``(f_y, f_z)`` at a point of the sprung body, body axes, m/s² (REP 145).

    ``f = r̈ - G`` with ``G = (-a_y, -g)`` the roll plane's field (the same at every mass) and
    ``r̈ = J q̈ + c`` of the point ``w = (wy, wz)`` from the roll-axis pin in body axes (the
    kinematic chain of ``mass_points``), turned into body axes.  ``base_link``'s origin is
    ``w = (0, -h_r)``.

    Args:
        rp: Roll-plane parameters.
        q: Coordinates ``[z_u, φ_u, φ_s, ...]`` (m, rad).
        qd: Their rates.
        qdd: Their accelerations (``roll_accelerations``).
        a_y: Lateral acceleration of the roll plane, m/s².
        wy: Lateral position of the point from the pin, body axes, m.
        wz: Its height above the pin, body axes, m.
    """
    z_u, phi_u, phi_s = q[0], q[1], q[2]
    dz_u, dphi_u, dphi_s = qd[0], qd[1], qd[2]
    cu, su = math.cos(phi_u), math.sin(phi_u)
    cs, ss = math.cos(phi_s), math.sin(phi_s)
    h_r = rp[RP_H_ROLL]
    rwy, rwz = cs * wy - ss * wz, ss * wy + cs * wz
    ay = (-z_u - cu * h_r) * qdd[1] - rwz * qdd[2] - dz_u * dphi_u \
        + dphi_u * dphi_u * su * h_r - dphi_s * dphi_s * rwy
    az = qdd[0] - su * h_r * qdd[1] + rwy * qdd[2] - dphi_u * dphi_u * cu * h_r \
        - dphi_s * dphi_s * rwz
    fy, fz = ay + a_y, az + rp[RP_G]
    return cs * fy + ss * fz, -ss * fy + cs * fz


@_jit_leaf
def tank_specific_force(rp, q, qd, qdd, a_y):
    """Specific force at the tank centre in body axes ``(f_y, f_z)``, m/s² (REP 145 sense).

    ``body_point_specific_force`` at the section centre ``(0, tz)`` from the pin.
    """
    return body_point_specific_force(rp, q, qd, qdd, a_y, 0.0, rp[RP_TANK_Z])


@_jit_leaf
def slosh_accel_terms(cf, k, zeta, omega1, kappa, theta, dtheta, f_u, f_z, w):
    """``(α, β)`` with ``θ̈ = α + β Ω̇`` of a planar sloshing mass on path ``k`` of ``cf``.

    ``slosh._accel_terms`` (module docstring of ``slosh``, equation of motion): with the path
    ``P(θ)``, the kinetic-energy ratio ``I(θ)`` (``J = I |P'|²``), the specific force
    ``f = (f_u, f_z)`` at the compartment centre and the tank's rate ``Ω`` about the plane's
    normal (``w``, rad/s)::

        α = [-P'·f + Ω² (P'·P) - ½ J' θ̇²]/J - (2ζω_1 + κ|θ̇ - Ω|)(θ̇ - Ω),
        β = -(P × P')/J.

    Args:
        cf: Path tables ``(n_curves, n, 3, 6)``.
        k: The path's index in ``cf``.
        zeta: Linear damping ratio ``ζ``.
        omega1: Sloshing frequency ``ω_1``, rad/s.
        kappa: Quadratic damping ``κ``, 1/rad.
        theta: Angle ``θ``, rad.
        dtheta: Rate ``θ̇``, rad/s.
        f_u: In-plane horizontal specific force, m/s².
        f_z: Vertical specific force, m/s².
        w: ``Ω``, rad/s.

    Returns:
        ``α`` (rad/s²) and ``β`` (rad/rad).
    """
    u, z, du, dz, ddu, ddz = path_eval(cf, k, theta)
    ratio, dratio = path_inertia(cf, k, theta)
    q = du * du + dz * dz
    j = ratio * q
    half_dj = 0.5 * dratio * q + ratio * (du * ddu + dz * ddz)
    rel = dtheta - w
    alpha = (-(du * f_u + dz * f_z) + w * w * (du * u + dz * z)
             - dtheta * dtheta * half_dj) / j \
        - (2.0 * zeta * omega1 + kappa * abs(rel)) * rel
    beta = -(u * dz - z * du) / j
    return alpha, beta


@_jit_leaf
def slosh_wrench(cf, k, m0, m1, y0, z0, theta, dtheta, ddtheta, f_u, f_z, w, w_dot):
    """``(F_u, F_z, M)`` of a sloshing plane's liquid on the tank: ``slosh._wrench``.

    The fixed mass ``m0`` at ``(y0, z0)`` and the sloshing mass ``m1`` on path ``k``, each
    pushing with ``-m a``; the moment is that of the path's normal reaction and of the
    tangential force of the internal kinetic energy (``slosh`` module docstring, "Wrench"); N, N
    and N·m about the
    compartment centre, positive about the plane's normal.  With ``m1 = 0`` the liquid is a
    rigid body at ``(y0, z0)`` and the path is not read.

    Args:
        cf: Path tables.
        k: The path's index in ``cf``.
        m0: Fixed mass, kg.
        m1: Sloshing mass, kg.
        y0: In-plane horizontal position of the fixed mass, m.
        z0: Its height from the compartment centre, m.
        theta: Angle, rad.
        dtheta: Rate, rad/s.
        ddtheta: Acceleration, rad/s².
        f_u: In-plane horizontal specific force, m/s².
        f_z: Vertical specific force, m/s².
        w: Tank rate ``Ω`` about the plane's normal, rad/s.
        w_dot: ``Ω̇``, rad/s².

    Returns:
        ``F_u`` (N), ``F_z`` (N), ``M`` (N·m).
    """
    f0_u = f_u - w_dot * z0 - w * w * y0
    f0_z = f_z + w_dot * y0 - w * w * z0
    moment0 = -m0 * (y0 * f_z - z0 * f_u + w_dot * (y0 * y0 + z0 * z0))
    if m1 == 0.0:
        return -m0 * f0_u, -m0 * f0_z, moment0
    u, z, du, dz, ddu, ddz = path_eval(cf, k, theta)
    t2 = dtheta * dtheta
    x_u = f_u - w_dot * z - w * w * u - 2.0 * w * dtheta * dz + du * ddtheta + ddu * t2
    x_z = f_z + w_dot * u - w * w * z + 2.0 * w * dtheta * du + dz * ddtheta + ddz * t2
    force_u = -m0 * f0_u - m1 * x_u
    force_z = -m0 * f0_z - m1 * x_z
    q = du * du + dz * dz
    normal = -dz * x_u + du * x_z
    # tangential path force of the internal kinetic energy ½ m_1 (I - 1)|P'|² θ̇² (transmitted;
    # the damping's is not): P'·X = -((I - 1) q θ̈ + ½ (I' q + 2 (I - 1) P'·P'') θ̇²)
    ratio, dratio = path_inertia(cf, k, theta)
    internal = (ratio - 1.0) * q * ddtheta + (0.5 * dratio * q + (ratio - 1.0) * (
        du * ddu + dz * ddz)) * t2
    moment = moment0 - m1 * ((u * du + z * dz) * normal - (u * dz - z * du) * internal) / q
    return force_u, force_z, moment


@_jit_leaf
def lon_acceleration(lq, cf, i, chi, dchi, f_x, f_z):
    """``χ̈`` of compartment ``i``'s longitudinal sloshing mass, rad/s² (no pitch: Ω = 0).

    ``slosh_accel_terms`` with ``Ω = 0``: ``χ̈ = [-P'·f - χ̇² (P'·P'')]/|P'|² - (2ζω + κ|χ̇|) χ̇``.
    """
    alpha, _ = slosh_accel_terms(cf, int(lq[i, LQ_LON_CURVE]), lq[i, LQ_LON_ZETA],
                                 lq[i, LQ_LON_OMEGA], lq[i, LQ_LON_KAPPA], chi, dchi, f_x, f_z,
                                 0.0)
    return alpha


@_jit_leaf
def lon_wrench(lq, cf, i, chi, dchi, ddchi, f_x, f_z):
    """``(F_x, F_z, M_y)`` of compartment ``i``'s longitudinal model on the tank.

    ``slosh_wrench`` with ``Ω = 0``: N, N, and N·m about the compartment centre, positive
    about +y (nose down; the plane's normal is -y); ``F_z = -m f_z`` at rest.
    """
    fx, fz, moment = slosh_wrench(cf, int(lq[i, LQ_LON_CURVE]), lq[i, LQ_LON_M0],
                                  lq[i, LQ_LON_M1], lq[i, LQ_LON_X0], lq[i, LQ_LON_Z0], chi,
                                  dchi, ddchi, f_x, f_z, 0.0, 0.0)
    return fx, fz, -moment


# =============================================================================================
# Coupled model (simulate.CoupledModel)
# =============================================================================================
@_jit
def effective_accel(speed, a_x):
    """The commanded ``a_x`` (m/s²), or 0 when braking at ``speed <= 0.5`` m/s (no reversing)."""
    if speed <= 0.5 and a_x < 0.0:
        return 0.0
    return a_x


@_jit
def coupled_rhs(yp, rp, lq, cf, x, u, dx):
    """Right-hand side of the coupled model.

    The yaw plane's lateral acceleration drives the roll plane (one-way coupling, ``simulate``
    docstring); the longitudinal sloshing masses see ``(a_x, f_z)`` at the tank centre.

    Args:
        yp: Yaw-plane parameters.
        rp: Roll-plane parameters.
        lq: Liquid table.
        cf: Path tables.
        x: Coupled state (module docstring).
        u: Inputs ``[δ, a_x, z_L, z_R, ż_L, ż_R]`` (rad, m/s², m, m, m/s, m/s).
        dx: Output, ``ẋ``.

    Returns:
        The lateral acceleration ``a_y`` that drove the roll plane, m/s².
    """
    return _coupled_rhs(yp, rp, lq, cf, x, u, dx, True)


@_jit
def prediction_rhs(yp, rp, lq, cf, x, u, dx):
    """``coupled_rhs`` with the longitudinal slosh frozen (``ẋ = 0`` there), as predicted."""
    return _coupled_rhs(yp, rp, lq, cf, x, u, dx, False)


@_jit
def rhs_workspace(yp, rp):
    """Scratch arrays of ``_coupled_rhs``, allocated once per integration.

    Returns:
        ``(wk, mass3, rhs3, forces, tyres, lever, mass, rhs)``: the yaw plane's (``wk``,
        ``mass3``, ``rhs3`` of ``_yaw_derivatives``, ``forces`` per axle group), the roll
        plane's (``tyres``, ``lever`` ``(2, n_groups)``, ``mass`` ``(n, n)``, ``rhs``).
    """
    n = int(rp[RP_N_Q])
    ng = int(rp[RP_N_GROUPS])
    return (np.empty((6, 3)), np.empty((3, 3)), np.empty(3), np.empty(int(yp[YP_N_GROUPS])),
            np.empty((2, ng)), np.empty((2, ng)), np.empty((n, n)), np.empty(n))


@_jit
def _coupled_rhs(yp, rp, lq, cf, x, u, dx, longitudinal):
    """``coupled_rhs``; without ``longitudinal`` the χ states are frozen (``ẋ = 0`` there)."""
    return _coupled_rhs_ws(yp, rp, lq, cf, x, u, dx, longitudinal, rhs_workspace(yp, rp))


@_jit_leaf
def _coupled_rhs_ws(yp, rp, lq, cf, x, u, dx, longitudinal, ws):
    """``_coupled_rhs`` with its scratch arrays ``ws`` (``rhs_workspace``): no allocation."""
    wk, mass3, rhs3, forces, tyres, lever, mass, rhs = ws
    ny = 8 if yp[YP_ARTICULATED] != 0.0 else 6
    n = int(rp[RP_N_Q])
    nl = int(rp[RP_N_LON])
    a_x = effective_accel(x[3], u[1])
    a_y = _yaw_derivatives(yp, x, u[0], a_x, dx, forces, wk, mass3, rhs3)
    q = x[ny:ny + n]
    qd = x[ny + n:ny + 2 * n]
    _roll_accelerations(rp, lq, cf, q, qd, a_y, u[2:6], tyres, mass, rhs, lever)
    qdd = rhs
    for j in range(n):
        dx[ny + j] = qd[j]
        dx[ny + n + j] = qdd[j]
    o = ny + 2 * n
    if nl > 0 and not longitudinal:
        dx[o:o + 2 * nl] = 0.0
    elif nl > 0:
        _, f_z = tank_specific_force(rp, q, qd, qdd, a_y)
        for i in range(lq.shape[0]):
            if lq[i, LQ_LON] != 0.0:
                s = int(lq[i, LQ_LON_STATE])
                dx[o + s] = x[o + nl + s]
                dx[o + nl + s] = lon_acceleration(lq, cf, i, x[o + s], x[o + nl + s], a_x, f_z)
    return a_y


@_jit
def liquid_wrench(rp, lq, cf, q, qd, qdd, a_y, a_x, chi, dchi, ddchi, out):
    """Force and moment of the liquid on the vehicle, body axes, about ``base_link``.

    Roll plane: each liquid mass pushes with ``m (G - r̈)`` (turned into body axes) at its arm
    from ``base_link``.  Longitudinally, compartments with a longitudinal slosh state add
    ``slosh``'s ``(F_x, F_z, M_y)`` about their centre (superposed as in ``slosh.tank_wrench``:
    the common ``-m f_z`` counted once; ``F_x`` acts at the compartment's mean lateral arm);
    the others move rigidly with the tank (``X = -m a_x``).

    Args:
        rp: Roll-plane parameters.
        lq: Liquid table.
        cf: Path tables.
        q: Coordinates (m, rad).
        qd: Rates (m/s, rad/s).
        qdd: Accelerations (m/s², rad/s²) from ``roll_accelerations``.
        a_y: Lateral acceleration, m/s².
        a_x: Longitudinal acceleration, m/s².
        chi: Longitudinal slosh angles ``(n_lon,)``, rad (empty without).
        dchi: Their rates, rad/s.
        ddchi: Their accelerations, rad/s².
        out: Output ``(6,)``: ``X, Y, Z`` (N), ``K, M, N`` (N·m), REP 103 body axes.
    """
    n = q.shape[0]
    k_max = n_points(lq)
    pm = np.empty(k_max)
    pr = np.empty((k_max, 2))
    pj = np.empty((k_max, 2, n))
    pc = np.empty((k_max, 2))
    flag = np.empty(k_max, dtype=np.int64)
    comp = np.empty(k_max, dtype=np.int64)
    k = mass_points(rp, lq, cf, q, qd, a_y, pm, pr, pj, pc, flag, comp)
    phi_s = q[2]
    cs, ss = math.cos(phi_s), math.sin(phi_s)
    h_r = rp[RP_H_ROLL]
    # base_link: the body point h_r below the pin (on the road at rest).
    z_u, phi_u = q[0], q[1]
    base_y = -math.sin(phi_u) * h_r + ss * h_r
    base_z = z_u + math.cos(phi_u) * h_r - cs * h_r
    gy, gz = -a_y, -rp[RP_G]
    n_comp = lq.shape[0]
    my_y = np.zeros(n_comp)  # Σ m (lateral arm) per compartment, kg·m
    for j in range(6):
        out[j] = 0.0
    for p in range(k):
        if flag[p] == POINT_BODY:
            continue
        i = comp[p]
        m = pm[p]
        ay_ = 0.0
        az_ = 0.0
        for c in range(n):
            ay_ += pj[p, 0, c] * qdd[c]
            az_ += pj[p, 1, c] * qdd[c]
        wy = m * (gy - (ay_ + pc[p, 0]))
        wz = m * (gz - (az_ + pc[p, 1]))
        f0, f1 = cs * wy + ss * wz, -ss * wy + cs * wz
        dy, dz = pr[p, 0] - base_y, pr[p, 1] - base_z
        arm0, arm1 = cs * dy + ss * dz, -ss * dy + cs * dz
        x_i = lq[i, LQ_X]
        out[1] += f0
        out[2] += f1
        out[3] += arm0 * f1 - arm1 * f0
        my_y[i] += m * arm0
        if lq[i, LQ_LON] == 0.0:
            f_x = -m * a_x
            out[0] += f_x
            out[4] += arm1 * f_x - x_i * f1
            out[5] += x_i * f0 - arm0 * f_x
        else:
            out[4] -= x_i * f1
            out[5] += x_i * f0
    nl = chi.shape[0]
    if nl > 0:
        _, f_z = tank_specific_force(rp, q, qd, qdd, a_y)
        tz = rp[RP_TANK_Z] + h_r  # tank centre above base_link, body axes
        for i in range(n_comp):
            if lq[i, LQ_LON] == 0.0:
                continue
            s = int(lq[i, LQ_LON_STATE])
            fx, fz_lon, m_y = lon_wrench(lq, cf, i, chi[s], dchi[s], ddchi[s], a_x, f_z)
            dz_extra = fz_lon + lq[i, LQ_MASS] * f_z  # vertical force beyond the lateral model's
            x_i = lq[i, LQ_X]
            y_g = my_y[i] / lq[i, LQ_MASS]
            out[0] += fx
            out[2] += dz_extra
            out[4] += m_y + tz * fx - x_i * dz_extra
            out[5] += -y_g * fx


@_jit
def coupled_outputs(yp, rp, lq, cf, xs, us, out):
    """Derived quantities of many samples.

    Args:
        yp: Yaw-plane parameters.
        rp: Roll-plane parameters.
        lq: Liquid table.
        cf: Path tables.
        xs: ``(m, n_states)`` coupled states.
        us: ``(m, 6)`` their inputs.
        out: Output ``(m, 8 + 2 n_groups)``: effective ``a_x`` and ``a_y`` (m/s²), the
            clipped tyre forces left then right per group (N), then the liquid wrench
            ``X, Y, Z`` (N), ``K, M, N`` (N·m) of ``liquid_wrench``.
    """
    ny = 8 if yp[YP_ARTICULATED] != 0.0 else 6
    n = int(rp[RP_N_Q])
    nl = int(rp[RP_N_LON])
    ng = int(rp[RP_N_GROUPS])
    dx = np.empty(xs.shape[1])
    tyres = np.empty((2, ng))
    wrench = np.empty(6)
    for r in range(xs.shape[0]):
        x = xs[r]
        u = us[r]
        a_y = coupled_rhs(yp, rp, lq, cf, x, u, dx)
        q = x[ny:ny + n]
        qd = x[ny + n:ny + 2 * n]
        tyre_springs(rp, q, qd, u[2:6], tyres, np.empty((2, ng)))
        o = ny + 2 * n
        liquid_wrench(rp, lq, cf, q, qd, dx[ny + n:ny + 2 * n], a_y,
                      effective_accel(x[3], u[1]), x[o:o + nl], x[o + nl:o + 2 * nl],
                      dx[o + nl:o + 2 * nl], wrench)
        out[r, 0] = effective_accel(x[3], u[1])
        out[r, 1] = a_y
        for side in range(2):
            for g in range(ng):
                out[r, 2 + side * ng + g] = max(tyres[side, g], 0.0)
        for j in range(6):
            out[r, 2 + 2 * ng + j] = wrench[j]


@_jit
def event_values(rp, x, road, ny, g):
    """Event functions of ``simulate`` into ``g``.

    Raw tyre forces per group, left then right (N; a wheel lifts where one falls through 0),
    then ``ROLLED_OVER - |φ_s|`` (rad).  ``ny`` is the yaw-plane state length.
    """
    n = int(rp[RP_N_Q])
    ng = int(rp[RP_N_GROUPS])
    raw = np.empty((2, ng))
    lever = np.empty((2, ng))
    tyre_springs(rp, x[ny:ny + n], x[ny + n:ny + 2 * n], road, raw, lever)
    for gi in range(ng):
        g[2 * gi] = raw[0, gi]
        g[2 * gi + 1] = raw[1, gi]
    g[2 * ng] = ROLLED_OVER - abs(x[ny + 2])


# =============================================================================================
# RK45 pieces (scipy.integrate.RK45 to round-off)
# =============================================================================================
@_jit_leaf
def rk45_stage_state(s, y, h, k_stages, out):
    """State of stage ``s`` (1-5: ``y + h Σ a_sj k_j``; 6: the step's solution) into ``out``."""
    n = y.shape[0]
    for i in range(n):
        acc = 0.0
        if s < RK_STAGES:
            for j in range(s):
                acc += k_stages[j, i] * RK_A[s, j]
        else:
            for j in range(RK_STAGES):
                acc += k_stages[j, i] * RK_B[j]
        out[i] = y[i] + acc * h


@_jit
def rk45_stages(yp, rp, lq, cf, s0, s1, y, h, k_stages, us, y_new):
    """Evaluate stages ``s0 .. s1-1`` of a step (``k_stages[0]`` holds ``f(t, y)``).

    ``us[s]`` are the inputs at stage ``s``'s time; stage 6 is ``f`` at the solution, which is
    left in ``y_new``.
    """
    ys = np.empty(y.shape[0])
    for s in range(s0, s1):
        rk45_stage_state(s, y, h, k_stages, ys)
        coupled_rhs(yp, rp, lq, cf, ys, us[s], k_stages[s])
        if s == RK_STAGES:
            y_new[:] = ys


@_jit_leaf
def rk45_error_norm(y, y_new, h, k_stages, atol, rtol):
    """RMS norm of the embedded error estimate scaled by ``atol + rtol max(|y|, |y_new|)``."""
    n = y.shape[0]
    acc = 0.0
    for i in range(n):
        e = 0.0
        for j in range(RK_STAGES + 1):
            e += k_stages[j, i] * RK_E[j]
        scale = atol[i] + max(abs(y[i]), abs(y_new[i])) * rtol
        r = e * h / scale
        acc += r * r
    return math.sqrt(acc) / math.sqrt(n)


@_jit
def rk45_attempt(yp, rp, lq, cf, y, h, k_stages, us, atol, rtol, y_new, g_new):
    """One attempted RK45 step with the stage inputs known (time-only inputs).

    Args:
        yp: Yaw-plane parameters.
        rp: Roll-plane parameters.
        lq: Liquid table.
        cf: Path tables.
        y: State at the step start.
        h: Step, s.
        k_stages: ``(7, n)`` stage derivatives; row 0 holds ``f(t, y)``, rows 1-6 are filled.
        us: ``(7, 6)`` inputs at the stage times (row 6: the step end).
        atol: Absolute tolerances per state.
        rtol: Relative tolerance.
        y_new: Output, the state at the step end.
        g_new: Output, ``event_values`` at the step end.

    Returns:
        The scaled RMS error norm (the step is accepted below 1).
    """
    rk45_stages(yp, rp, lq, cf, 1, RK_STAGES + 1, y, h, k_stages, us, y_new)
    ny = 8 if yp[YP_ARTICULATED] != 0.0 else 6
    event_values(rp, y_new, us[RK_STAGES, 2:6], ny, g_new)
    return rk45_error_norm(y, y_new, h, k_stages, atol, rtol)


@_jit
def rk45_factor(error_norm, rejected):
    """Step-size factor after an attempt (scipy's controller); accepted iff ``error_norm < 1``."""
    if error_norm < 1.0:
        if error_norm == 0.0:
            factor = RK_MAX_FACTOR
        else:
            factor = min(RK_MAX_FACTOR, RK_SAFETY * error_norm ** RK_ERROR_EXPONENT)
        if rejected:
            factor = min(1.0, factor)
        return factor
    return max(RK_MIN_FACTOR, RK_SAFETY * error_norm ** RK_ERROR_EXPONENT)


@_jit
def rk45_dense(t_old, h, y_old, k_stages, ts, out):
    """Quartic dense output of the last step (scipy's ``RkDenseOutput``).

    Args:
        t_old: Step start, s.
        h: Step, s.
        y_old: State at the step start.
        k_stages: ``(7, n)`` stage derivatives of the step.
        ts: Times in ``[t_old, t_old + h]``, s.
        out: Output ``(len(ts), n)``, the states there.
    """
    n = y_old.shape[0]
    q = np.zeros((n, 4))
    for i in range(n):
        for c in range(4):
            acc = 0.0
            for j in range(RK_STAGES + 1):
                acc += k_stages[j, i] * RK_P[j, c]
            q[i, c] = acc
    for r in range(ts.shape[0]):
        x = (ts[r] - t_old) / h
        p1 = x
        p2 = p1 * x
        p3 = p2 * x
        p4 = p3 * x
        for i in range(n):
            out[r, i] = (q[i, 0] * p1 + q[i, 1] * p2 + q[i, 2] * p3 + q[i, 3] * p4) * h + y_old[i]


# =============================================================================================
# Fixed-step prediction (rollover.time_to_rollover)
# =============================================================================================
@_jit_leaf
def _ltr(rp, x, ny, n, tyres, lever, road):
    """Overall LTR of state ``x`` (``tyres``, ``lever``: scratch ``(2, n_groups)``)."""
    tyre_springs(rp, x[ny:ny + n], x[ny + n:ny + 2 * n], road, tyres, lever)
    return _clipped_ltr(tyres)


@_jit_leaf
def _clipped_ltr(tyres):
    """``(ΣF_R - ΣF_L)/(ΣF_R + ΣF_L)`` of tyre forces ``(2, n_groups)`` clipped at 0 (N)."""
    left = right = 0.0
    for g in range(tyres.shape[1]):
        left += max(tyres[0, g], 0.0)
        right += max(tyres[1, g], 0.0)
    total = left + right
    return (right - left) / total if total > 0.0 else 0.0


SETTLED_RATE = 1e-5
"""Rates (m/s, rad/s) below which ``predict_rk4`` takes the state as settled (with ...)."""

SETTLED_ACCEL = 1e-4
"""... every acceleration below this (m/s², rad/s²): the rest of the horizon is the steady state.

At rest in this sense a mode of angular frequency ``ω`` has an amplitude below
``min(SETTLED_RATE/ω, SETTLED_ACCEL/ω²)``: for the axle roll (``dLTR/dφ_u = Σk_t T / W`` ≈ 50
per rad for the shipped semitrailer, ω ≈ 20-40 rad/s) an LTR excursion below 3e-5, for a slosh
mode (ω ≈ 3 rad/s, ``∂LTR/∂θ`` below 1 per rad) below 1e-5."""


@_jit_leaf
def _yaw_at_rest(dy, ny):
    """Whether the yaw-plane accelerations ``v̇, ṙ (, γ̇, ṙ_2)`` of ``dy`` are nil."""
    for i in range(4, ny):
        if abs(dy[i]) > SETTLED_ACCEL:
            return False
    return True


@_jit_leaf
def _roll_at_rest(dz, n):
    """Whether the roll-plane rates and accelerations ``dz = (q̇, q̈)`` are nil."""
    for j in range(n):
        if abs(dz[j]) > SETTLED_RATE or abs(dz[n + j]) > SETTLED_ACCEL:
            return False
    return True


@_jit_leaf
def _yaw_rhs(yp, y, delta, a_x, dy, ws):
    """The yaw plane's ``ẏ`` into ``dy`` and its lateral acceleration (m/s²) returned."""
    return _yaw_derivatives(yp, y, delta, effective_accel(y[3], a_x), dy, ws[3], ws[0],
                            ws[1], ws[2])


@_jit_leaf
def _roll_rhs(rp, lq, cf, z, a_y, road, dz, ws):
    """The roll plane's ``(q̇, q̈)`` into ``dz`` for ``z = (q, q̇)`` under ``a_y`` (m/s²).

    Its clipped tyre forces are left in ``ws[4]``.
    """
    n = z.shape[0] // 2
    rhs = ws[7]
    _roll_accelerations(rp, lq, cf, z[:n], z[n:], a_y, road, ws[4], ws[6], rhs, ws[5])
    for j in range(n):
        dz[j] = z[n + j]
        dz[n + j] = rhs[j]


@_jit_leaf
def _rk4_combine(y, h, k1, k2, k3, k4, out):
    """``out = y + h/6 (k1 + 2 k2 + 2 k3 + k4)``."""
    for i in range(y.shape[0]):
        out[i] = y[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@_jit_leaf
def _euler(y, h, k, out):
    """``out = y + h k``."""
    for i in range(y.shape[0]):
        out[i] = y[i] + h * k[i]


@_jit_leaf
def _cubic_at(nodes, spacing, t):
    """The cubic through ``nodes[j0:j0 + 4]`` at ``t`` (s), ``j0 = max(⌊t/spacing⌋ - 1, 0)``.

    Lagrange's form on equally spaced nodes ``j spacing``; the stencil depends on ``t`` alone.
    """
    s = t / spacing
    j0 = max(math.floor(s) - 1, 0)
    x = s - j0
    return (-(x - 1.0) * (x - 2.0) * (x - 3.0) / 6.0 * nodes[j0]
            + x * (x - 2.0) * (x - 3.0) / 2.0 * nodes[j0 + 1]
            - x * (x - 1.0) * (x - 3.0) / 2.0 * nodes[j0 + 2]
            + x * (x - 1.0) * (x - 2.0) / 6.0 * nodes[j0 + 3])


@_jit_leaf
def _yaw_nodes(yp, delta, a_x, big, y, scratch, ay, have, need, rest, ws):
    """RK4 steps of ``big`` s of the yaw plane from node ``have`` to ``need``.

    ``y`` and ``scratch[0]`` hold node ``have``'s state and ``ẏ``; each new node's lateral
    acceleration goes into ``ay``.  ``rest`` is the first node whose yaw accelerations are nil
    (``-1``: none yet).

    Returns:
        ``(need, rest)``.
    """
    ny = y.shape[0]
    k1, k2, k3, k4, tmp = scratch
    for j in range(have + 1, need + 1):
        _euler(y, 0.5 * big, k1, tmp)
        _yaw_rhs(yp, tmp, delta, a_x, k2, ws)
        _euler(y, 0.5 * big, k2, tmp)
        _yaw_rhs(yp, tmp, delta, a_x, k3, ws)
        _euler(y, big, k3, tmp)
        _yaw_rhs(yp, tmp, delta, a_x, k4, ws)
        _rk4_combine(y, big, k1, k2, k3, k4, tmp)
        for i in range(ny):
            y[i] = tmp[i]
        ay[j] = _yaw_rhs(yp, y, delta, a_x, k1, ws)
        if rest < 0 and _yaw_at_rest(k1, ny):
            rest = j
    return need, rest


@_jit
def predict_rk4(yp, rp, lq, cf, x0, delta, a_x, horizon, step, yaw_step, lift_margin):
    """Forward prediction by classical RK4 with the inputs held, on a flat road: multirate.

    The yaw plane does not see the roll plane (one-way coupling, ``coupled_rhs``), and its
    modes are slow beside the axle roll modes that hold ``step`` (2-3.4 1/s against 22 and
    43 1/s at 20 m/s for the shipped semitrailer), so it runs by RK4 on a coarser grid of
    ``H = p · step`` with ``p = max(1, ⌊yaw_step/step⌋)``, its lateral acceleration kept at
    every node ``j H``; the roll plane runs by RK4 at ``step`` under the cubic through the four
    nearest nodes (``_cubic_at``; error ``O(H⁴ a_y⁗)``).  Multirate RK4 of this kind is the
    classical treatment of a slow subsystem driving a fast one (Gear & Wells, BIT 24(4), 1984,
    484-502).  The yaw plane's tyres (atan2, tanh) are 44 % of a coupled right-hand side:
    at ``p = 3`` the prediction takes ~30 % less time than RK4 of the whole state at ``step``.

    The longitudinal slosh states are held: they do not act on the load transfer (``simulate``
    module docstring: no pitch, the speed prescribed; ``liquid_wrench`` adds their force only
    to ``X, Z, M, N``, none of which enter the roll plane).  The prediction stops early at the
    first wheel lift (``|LTR| >= 1 - lift_margin``) and, with no longitudinal acceleration,
    once both planes have settled (``SETTLED_RATE``, ``SETTLED_ACCEL``): with the inputs held
    the rest of the horizon repeats the steady LTR (a fixed point of the ODE is one of RK4).

    Args:
        yp: Yaw-plane parameters.
        rp: Roll-plane parameters.
        lq: Liquid table.
        cf: Path tables.
        x0: Coupled state now.
        delta: Road-wheel angle held, rad.
        a_x: Longitudinal acceleration held, m/s².
        horizon: Prediction horizon, s.
        step: RK4 step of the roll plane, s.
        yaw_step: Longest RK4 step of the yaw plane, s (``rollover.prediction_yaw_step``).
        lift_margin: ``|LTR| >= 1 - lift_margin`` counts as every inner wheel off.

    Returns:
        ``(ttr, peak, t_end)``: the first lift time, s, located in its step by bisection on the
        cubic Hermite interpolant of the step ends (0 if lifted already, ``inf`` if none); the
        largest ``|LTR|`` at the step ends (1 at a lift); the time at which the integration
        stopped, s (the lift, the settling time or the horizon).
    """
    ny = 8 if yp[YP_ARTICULATED] != 0.0 else 6
    n = int(rp[RP_N_Q])
    road = np.zeros(4)
    ng = int(rp[RP_N_GROUPS])
    tyres = np.empty((2, ng))
    lever = np.empty((2, ng))
    ws = rhs_workspace(yp, rp)
    steady_input = effective_accel(x0[3], a_x) == 0.0
    peak = abs(_ltr(rp, x0, ny, n, tyres, lever, road))
    threshold = 1.0 - lift_margin
    if peak >= threshold:
        return 0.0, 1.0, 0.0
    # The yaw plane: nodes j H, made as the roll plane needs them (two ahead of its step).
    p = max(1, int(yaw_step / step + 1e-9))
    big = p * step
    n_nodes = math.floor(horizon / big + 1e-9) + 5
    ay = np.empty(n_nodes)
    y = x0[:ny].copy()
    yk1, yk2, yk3, yk4, ytmp = (np.empty(ny), np.empty(ny), np.empty(ny), np.empty(ny),
                               np.empty(ny))
    ay[0] = _yaw_rhs(yp, y, delta, a_x, yk1, ws)
    rest = 0 if _yaw_at_rest(yk1, ny) else -1   # the first node from which it is at rest
    have, rest = _yaw_nodes(yp, delta, a_x, big, y, (yk1, yk2, yk3, yk4, ytmp), ay, 0, 3,
                            rest, ws)
    # The roll plane: z = (q, q̇) at step.
    z = x0[ny:ny + 2 * n].copy()
    m = z.shape[0]
    k1, k2, k3, k4 = np.empty(m), np.empty(m), np.empty(m), np.empty(m)
    tmp, zi = np.empty(m), np.empty(m)
    _roll_rhs(rp, lq, cf, z, ay[0], road, k1, ws)
    if steady_input and rest == 0 and _roll_at_rest(k1, n):
        return math.inf, peak, 0.0
    n_steps = max(1, math.ceil(horizon / step - 1e-9))
    t = 0.0
    for _ in range(n_steps):
        h = min(step, horizon - t)
        need = min(math.floor((t + h) / big) + 2, n_nodes - 1)
        if have < need:
            have, rest = _yaw_nodes(yp, delta, a_x, big, y, (yk1, yk2, yk3, yk4, ytmp), ay,
                                    have, need, rest, ws)
        a_half = _cubic_at(ay, big, t + 0.5 * h)
        a_end = _cubic_at(ay, big, t + h)
        _euler(z, 0.5 * h, k1, tmp)
        _roll_rhs(rp, lq, cf, tmp, a_half, road, k2, ws)
        _euler(z, 0.5 * h, k2, tmp)
        _roll_rhs(rp, lq, cf, tmp, a_half, road, k3, ws)
        _euler(z, h, k3, tmp)
        _roll_rhs(rp, lq, cf, tmp, a_end, road, k4, ws)
        _rk4_combine(z, h, k1, k2, k3, k4, tmp)
        _roll_rhs(rp, lq, cf, tmp, a_end, road, k4, ws)  # f at the new point (next k1)
        ltr_new = abs(_clipped_ltr(ws[4]))  # its clipped tyre forces: the LTR there
        if ltr_new >= threshold:
            lo, hi = 0.0, 1.0
            for _ in range(50):
                mid = 0.5 * (lo + hi)
                s2, s3 = mid * mid, mid * mid * mid
                h00, h10 = 2.0 * s3 - 3.0 * s2 + 1.0, s3 - 2.0 * s2 + mid
                h01, h11 = -2.0 * s3 + 3.0 * s2, s3 - s2
                for j in range(m):
                    zi[j] = h00 * z[j] + h10 * h * k1[j] + h01 * tmp[j] + h11 * h * k4[j]
                if abs(_ltr(rp, zi, 0, n, tyres, lever, road)) >= threshold:
                    hi = mid
                else:
                    lo = mid
            return t + hi * h, 1.0, t + hi * h
        peak = max(peak, ltr_new)
        z[:] = tmp
        k1[:] = k4
        t += h
        if steady_input and 0 <= rest and rest * big <= t and _roll_at_rest(k1, n):
            return math.inf, peak, t
    return math.inf, peak, t
