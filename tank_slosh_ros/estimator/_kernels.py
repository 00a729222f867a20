"""Compiled (numba) per-sample core of the liquid model, over flat arrays.

The slosh equations themselves (the path spline, ``θ̈ = α + β Ω̇`` and the plane's wrench) are
the one compiled implementation in ``physics._kernels`` (``path_eval``, ``slosh_accel_terms``,
``slosh_wrench``: ``physics.slosh``'s ``_PeriodicCurve.eval``, ``_accel_terms`` and
``_wrench``); this module adds what the estimator does around them: the specific force moved
to each compartment, ``slosh.tank_wrench``'s superposition of the two planes, the RK4 step
over a first-order hold, the centroids and the load transfer.  The Python versions cost
~10 µs per compartment and call while the estimator has ~50 µs for a whole sample.
``test/test_estimator_liquid.py`` checks them against ``slosh.tank_derivatives`` and
``slosh.tank_wrench`` to round-off, so a change of the physics shows up there.

The forward prediction's pieces are here too (``prediction.Predictor``): ``predict`` (the
coupled start state from the estimate, then ``physics._kernels.predict_rk4``) and the yaw-plane
observer's ``kalman_step`` (``observer.YawObserver``), without numpy linear algebra
(``test/test_estimator_prediction.py`` and ``test/test_estimator_observer.py`` check them).

Array layouts (``nc`` compartments):

- ``coef_lat``, ``coef_lon``: ``(nc, n, 3, 6)`` Taylor coefficients of each path spline and
  its kinetic-energy ratio about the interval midpoints (``_PeriodicCurve._coef``), zeros
  without slosh.
- ``par_lat``, ``par_lon``: ``(nc, 9)`` = ``mass, m0, m1, omega1, zeta, kappa, r0_u, r0_z,
  sloshes`` (kg, kg, kg, rad/s, -, 1/rad, m, m, 0/1).
- ``offsets``: ``(nc, 3)`` compartment centres from the reference point (base_link origin),
  base_link axes, m.
- ``states``: ``(nc, 4)`` = ``θ, θ̇, χ, χ̇`` (rad, rad/s).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from tank_slosh_ros import numba_cache
from tank_slosh_ros.physics._kernels import (
    RP_N_LON,
    RP_N_Q,
    YP_ARTICULATED,
    path_eval,
    predict_rk4,
    slosh_accel_terms,
    slosh_wrench,
)

__all__ = [
    'at_origin',
    'attitude_step',
    'centroids',
    'derivatives',
    'gain_update',
    'gravity_angles',
    'gravity_check',
    'imu_step',
    'kalman_step',
    'load_transfer',
    'observer_state_size',
    'observer_step',
    'observer_views',
    'predict',
    'rest_states',
    'rk4_step',
    'roll_pitch',
    'rotate',
    'sample',
    'world_up',
    'wrench',
    'zoh_step',
]

# A read-only install: its compiled kernels into the user's cache first (numba_cache).
numba_cache.seed(__file__)
_jit = numba.njit(cache=True, fastmath=False, nogil=True)
_jit_leaf = numba.njit(cache=True, fastmath=False, nogil=True, _nrt=False)
"""For the functions that allocate nothing and return no array: compiled without numba's
reference counting (``physics._kernels._jit_leaf``)."""


@_jit_leaf
def _accel(coef, par, c, theta, dtheta, f_u, f_z, w):
    """``(α, β)`` with ``θ̈ = α + β Ω̇`` of compartment ``c``: ``slosh._accel_terms``."""
    return slosh_accel_terms(coef, c, par[c, 4], par[c, 3], par[c, 5], theta, dtheta, f_u, f_z,
                             w)


@_jit_leaf
def _plane_wrench(coef, par, c, theta, dtheta, ddtheta, f_u, f_z, w, w_dot):
    """``(F_u, F_z, M)`` of compartment ``c``'s liquid in one plane: ``slosh._wrench``."""
    if par[c, 8] != 0.0:
        return slosh_wrench(coef, c, par[c, 1], par[c, 2], par[c, 6], par[c, 7], theta, dtheta,
                            ddtheta, f_u, f_z, w, w_dot)
    # No sloshing mass: the liquid (if any) moves with the tank, a rigid body at (y0, z0).
    return slosh_wrench(coef, c, par[c, 0], 0.0, par[c, 6], par[c, 7], theta, dtheta, ddtheta,
                        f_u, f_z, w, w_dot)


@_jit_leaf
def _centroid(coef, par, c, theta):
    """Compartment ``c``'s liquid C.G. ``(u, z)`` in one plane, m: ``slosh._centroid``."""
    mass = par[c, 0]
    if mass == 0.0:
        return math.nan, math.nan
    if par[c, 8] == 0.0:
        return par[c, 6], par[c, 7]
    u, z, _, _, _, _ = path_eval(coef, c, theta)
    return (par[c, 1] * par[c, 6] + par[c, 2] * u) / mass, \
        (par[c, 1] * par[c, 7] + par[c, 2] * z) / mass


@_jit_leaf
def _local(f, w, wd, off):
    """Specific force at a compartment centre: ``f + ω̇ × r + ω × (ω × r)``."""
    ex = wd[1] * off[2] - wd[2] * off[1]
    ey = wd[2] * off[0] - wd[0] * off[2]
    ez = wd[0] * off[1] - wd[1] * off[0]
    cx = w[1] * off[2] - w[2] * off[1]
    cy = w[2] * off[0] - w[0] * off[2]
    cz = w[0] * off[1] - w[1] * off[0]
    gx = w[1] * cz - w[2] * cy
    gy = w[2] * cx - w[0] * cz
    gz = w[0] * cy - w[1] * cx
    return f[0] + ex + gx, f[1] + ey + gy, f[2] + ez + gz


@_jit_leaf
def derivatives(coef_lat, par_lat, coef_lon, par_lon, offsets, states, f, w, wd, out):
    """``out[c] = [θ̇, θ̈, χ̇, χ̈]`` of every compartment (``slosh.tank_derivatives``)."""
    for c in range(states.shape[0]):
        fx, fy, fz = _local(f, w, wd, offsets[c])
        out[c, 0] = 0.0
        out[c, 1] = 0.0
        out[c, 2] = 0.0
        out[c, 3] = 0.0
        if par_lat[c, 8] != 0.0:
            a, b = _accel(coef_lat, par_lat, c, states[c, 0], states[c, 1], fy, fz, w[0])
            out[c, 0] = states[c, 1]
            out[c, 1] = a + b * wd[0]
        if par_lon[c, 8] != 0.0:
            a, b = _accel(coef_lon, par_lon, c, states[c, 2], states[c, 3], fx, fz, -w[1])
            out[c, 2] = states[c, 3]
            out[c, 3] = a - b * wd[1]


@_jit
def rk4_step(coef_lat, par_lat, coef_lon, par_lon, offsets, states, f0, f1, w0, w1, wd,
             dt, n_sub):
    """Advance ``states`` in place over ``dt`` s by ``n_sub`` classical RK4 steps.

    The specific force ``f`` (m/s², at the reference point) and the rate ``ω`` (rad/s) vary
    linearly from ``f0, w0`` to ``f1, w1`` over the interval (first-order hold between two
    samples); ``ω̇ = wd`` (rad/s²) is held.
    """
    nc = states.shape[0]
    k1 = np.empty((nc, 4))
    k2 = np.empty((nc, 4))
    k3 = np.empty((nc, 4))
    k4 = np.empty((nc, 4))
    tmp = np.empty((nc, 4))
    fa = np.empty(3)
    wa = np.empty(3)
    h = dt / n_sub
    for step in range(n_sub):
        for stage in range(3):
            s = (step + 0.5 * stage) / n_sub
            for j in range(3):
                fa[j] = f0[j] + s * (f1[j] - f0[j])
                wa[j] = w0[j] + s * (w1[j] - w0[j])
            if stage == 0:
                derivatives(coef_lat, par_lat, coef_lon, par_lon, offsets, states, fa, wa,
                            wd, k1)
                for c in range(nc):
                    for j in range(4):
                        tmp[c, j] = states[c, j] + 0.5 * h * k1[c, j]
            elif stage == 1:
                derivatives(coef_lat, par_lat, coef_lon, par_lon, offsets, tmp, fa, wa, wd,
                            k2)
                for c in range(nc):
                    for j in range(4):
                        tmp[c, j] = states[c, j] + 0.5 * h * k2[c, j]
                derivatives(coef_lat, par_lat, coef_lon, par_lon, offsets, tmp, fa, wa, wd,
                            k3)
                for c in range(nc):
                    for j in range(4):
                        tmp[c, j] = states[c, j] + h * k3[c, j]
            else:
                derivatives(coef_lat, par_lat, coef_lon, par_lon, offsets, tmp, fa, wa, wd,
                            k4)
        for c in range(nc):
            for j in range(4):
                states[c, j] += h / 6.0 * (k1[c, j] + 2.0 * k2[c, j] + 2.0 * k3[c, j]
                                           + k4[c, j])


@_jit
def wrench(coef_lat, par_lat, coef_lon, par_lon, offsets, states, f, w, wd, out):
    """``out = [X, Y, Z, K, M, N]`` of all the liquid on the tank about the reference point.

    ``slosh.tank_wrench``: per compartment the lateral ``(F_y, F_z, M_x)`` and longitudinal
    ``(F_x, F_z, M_y)`` models superposed with the common ``-m f_z`` counted once, the yaw
    moment ``x_g F_y - y_g F_x`` from the two C.G. offsets, moved to the reference point.
    """
    nc = states.shape[0]
    dots = np.empty((nc, 4))
    derivatives(coef_lat, par_lat, coef_lon, par_lon, offsets, states, f, w, wd, dots)
    for j in range(6):
        out[j] = 0.0
    for c in range(nc):
        mass = par_lat[c, 0]
        if mass == 0.0:
            continue
        fx_l, fy_l, fz_l = _local(f, w, wd, offsets[c])
        fy, fz_lat, mx = _plane_wrench(coef_lat, par_lat, c, states[c, 0], states[c, 1],
                                       dots[c, 1], fy_l, fz_l, w[0], wd[0])
        fx, fz_lon, my = _plane_wrench(coef_lon, par_lon, c, states[c, 2], states[c, 3],
                                       dots[c, 3], fx_l, fz_l, -w[1], -wd[1])
        my = -my
        fz = fz_lat + fz_lon + mass * fz_l
        y_g = _centroid(coef_lat, par_lat, c, states[c, 0])[0]
        x_g = _centroid(coef_lon, par_lon, c, states[c, 2])[0]
        mz = x_g * fy - y_g * fx
        ax, ay, az = offsets[c, 0], offsets[c, 1], offsets[c, 2]
        out[0] += fx
        out[1] += fy
        out[2] += fz
        out[3] += mx + ay * fz - az * fy
        out[4] += my + az * fx - ax * fz
        out[5] += mz + ax * fy - ay * fx


@_jit_leaf
def centroids(coef_lat, par_lat, states, out):
    """``out[c] = (y, z)`` of each compartment's liquid, tank frame, m (NaN when empty)."""
    for c in range(states.shape[0]):
        y, z = _centroid(coef_lat, par_lat, c, states[c, 0])
        out[c, 0] = y
        out[c, 1] = z


@_jit
def load_transfer(lp, share, half, static, f, w, wd, roll, liq, groups_out):
    """LTR overall (returned) and per group (``groups_out``): the balance of ``ltr``.

    ``lp = [m_s, x_s, h_s, I_s, m_u, h_u, h_r, W_static]`` (kg, m, m, kg·m², kg, m, m, N);
    ``share``, ``half``, ``static``: per group tyre roll-stiffness share, half track (m) and
    static load (N); ``f, w, wd``: specific force at the base_link origin, rate and angular
    acceleration; ``liq``: the liquid's ``(X, Y, Z, K, M, N)`` about the base_link origin.
    """
    m_s, x_s, h_s, i_s, m_u, h_u, h_r, w_static = lp[0], lp[1], lp[2], lp[3], lp[4], lp[5], \
        lp[6], lp[7]
    s, c = math.sin(roll), math.cos(roll)
    o_y, o_z = -h_r * s, h_r * (1.0 - c)
    # specific force at the sprung C.G. r = (x_s, 0, h_s): f + ω̇ × r + ω × (ω × r)
    cx = w[1] * h_s
    cy = w[2] * x_s - w[0] * h_s
    cz = -w[1] * x_s
    fs_y = -m_s * (f[1] + wd[2] * x_s - wd[0] * h_s + w[2] * cx - w[0] * cz)
    fs_z = -m_s * (f[2] - wd[1] * x_s + w[0] * cy - w[1] * cx)
    a_y = c * f[1] - s * f[2]
    moment = (-o_y * fs_z - (h_s - o_z) * fs_y - i_s * wd[0]
              + liq[3] - o_y * liq[2] + o_z * liq[1] + m_u * h_u * a_y)
    weight = -(s * fs_y + c * fs_z) - (s * liq[1] + c * liq[2]) + m_u * (s * f[1] + c * f[2])
    n = share.shape[0]
    if not weight > 0.0:
        for i in range(n):
            groups_out[i] = 0.0
        return 0.0
    scale = weight / w_static
    delta = np.zeros(n)
    free = np.ones(n)
    left = moment
    for _ in range(n):
        total = 0.0
        for i in range(n):
            total += share[i] * free[i]
        if total == 0.0 or left == 0.0:
            break
        n_sat = 0
        for i in range(n):
            if free[i] != 0.0:
                delta[i] += left * (share[i] / total) / half[i]
                if abs(delta[i]) >= static[i] * scale:
                    n_sat += 1
        if n_sat == 0:
            break
        left = 0.0
        for i in range(n):
            if free[i] != 0.0 and abs(delta[i]) >= static[i] * scale:
                cap = math.copysign(static[i] * scale, delta[i])
                left += (delta[i] - cap) * half[i]
                delta[i] = cap
                free[i] = 0.0
    total_delta = 0.0
    n_free = 0
    for i in range(n):
        groups_out[i] = max(-1.0, min(1.0, delta[i] / (static[i] * scale)))
        if free[i] != 0.0:
            n_free += 1
        else:
            groups_out[i] = math.copysign(1.0, delta[i])   # capped: exactly ±1
        total_delta += delta[i]
    if n_free == 0:
        return math.copysign(1.0, total_delta)   # every group lifted: exactly ±1
    return max(-1.0, min(1.0, total_delta / weight))


@_jit
def sample(coef_lat, par_lat, coef_lon, par_lon, offsets, states, lp, share, half, static,
           inp, dt, n_sub, out):
    """One estimator sample: step the liquid (if ``dt > 0``), then wrench, C.G.s and LTR.

    ``inp = [f0(3), f1(3), w0(3), w1(3), wd(3), roll]`` (m/s², rad/s, rad/s², rad);
    ``out = [wrench(6), ltr, ltr per group (ng), (y, z) per compartment (2 nc)]``.
    """
    f0, f1, w0, w1, wd = inp[0:3], inp[3:6], inp[6:9], inp[9:12], inp[12:15]
    if dt > 0.0:
        rk4_step(coef_lat, par_lat, coef_lon, par_lon, offsets, states, f0, f1, w0, w1, wd,
                 dt, n_sub)
    wr = out[0:6]
    wrench(coef_lat, par_lat, coef_lon, par_lon, offsets, states, f1, w1, wd, wr)
    ng = share.shape[0]
    out[6] = load_transfer(lp, share, half, static, f1, w1, wd, inp[15], wr, out[7:7 + ng])
    nc = states.shape[0]
    cg = np.empty((nc, 2))
    centroids(coef_lat, par_lat, states, cg)
    for c in range(nc):
        out[7 + ng + 2 * c] = cg[c, 0]
        out[8 + ng + 2 * c] = cg[c, 1]


# -- the IMU front end (frames, attitude) and one whole sample ----------------------------------
@_jit_leaf
def rotate(r, x, y, z):
    """``R v``: IMU-frame components into base_link (``frames`` module docstring).

    ``r`` holds ``R`` row-major in its first nine entries (``cp`` does, ``CP_ROT = 0``).
    """
    return (r[0] * x + r[1] * y + r[2] * z, r[3] * x + r[4] * y + r[5] * z,
            r[6] * x + r[7] * y + r[8] * z)


@_jit_leaf
def at_origin(fx, fy, fz, wx, wy, wz, ax, ay, az, px, py, pz):
    """Specific force at the base_link origin from the IMU's at ``p``, m/s².

    ``f_O = f - ω̇ × p - ω × (ω × p)`` (rigid-body kinematics, ``frames`` module docstring;
    ``ω̇ = (ax, ay, az)``).
    """
    ex, ey, ez = ay * pz - az * py, az * px - ax * pz, ax * py - ay * px
    cx, cy, cz = wy * pz - wz * py, wz * px - wx * pz, wx * py - wy * px
    gx, gy, gz = wy * cz - wz * cy, wz * cx - wx * cz, wx * cy - wy * cx
    return fx - ex - gx, fy - ey - gy, fz - ez - gz


@_jit_leaf
def roll_pitch(r, x, y, z, w):
    """Roll and pitch of base_link (rad) from the IMU's unit quaternion ``(x, y, z, w)``.

    ``r``: ``R`` row-major (``rotate``).

    Third row of ``R_wi`` (Fossen 2011 eq. 2.63), turned into base_link by ``R`` (the row of
    ``R_wb = R_wi Rᵀ``), then ``φ = atan2(R_wb[2,1], R_wb[2,2])``, ``θ = -asin(R_wb[2,0])``
    (Fossen 2011 eq. 2.32).
    """
    b20, b21, b22 = world_up(r, x, y, z, w)
    return math.atan2(b21, b22), -math.asin(max(-1.0, min(1.0, b20)))


@_jit_leaf
def world_up(r, x, y, z, w):
    """The world's up in base_link axes from the IMU's unit quaternion ``(x, y, z, w)``.

    Third row of ``R_wi`` (Fossen 2011 eq. 2.63) turned into base_link by ``R`` (``rotate``):
    the direction a level accelerometer at rest would read (REP 145).
    """
    return rotate(r, 2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y))


@_jit_leaf
def gravity_angles(fx, fy, fz, speed, yaw_rate, accel):
    """Roll and pitch (rad) of the specific force with ``u r`` and ``u̇`` taken out.

    ``f`` is the specific force at the IMU's unit's point without lateral velocity (``attitude``
    module docstring), where the kinematic acceleration is ``(u̇, u r)``:
    ``φ_acc = atan2(f_y - u r, f_z)``, ``θ_acc = atan2(-(f_x - u̇), √((f_y - u r)² + f_z²))``.
    """
    g_y = fy - speed * yaw_rate
    g_x = fx - accel
    return math.atan2(g_y, fz), math.atan2(-g_x, math.hypot(g_y, fz))


@_jit_leaf
def attitude_step(phi, theta, dt, tau, fx, fy, fz, p, q, r, speed, accel, gate, gate_accel):
    """One step of the complementary filter (``attitude`` module docstring), rad.

    ``φ̇ = p + (q sin φ + r cos φ) tan θ``, ``θ̇ = q cos φ - r sin φ`` (Fossen 2011 eq. 2.41)
    integrated over ``dt`` (s) and pulled to the accelerometer's angles (``gravity_angles``)
    with the first-order gain ``dt/(τ + dt)`` (Mahony, Hamel & Pflimlin 2008), stable for any
    ``dt``, times ``1/(1 + (ṙ_s/gate)²)`` with the smoothed yaw acceleration ``ṙ_s =
    gate_accel`` (rad/s²; ``gate`` 0: no gate): in a yaw transient the point's kinematics
    (tyre slip moving the point without lateral velocity) are least known, and the gyro
    carries the roll alone.
    """
    sp, cp = math.sin(phi), math.cos(phi)
    ct = math.cos(theta)
    tt = math.tan(theta) if abs(ct) > 1e-6 else 0.0
    phi_dot = p + (q * sp + r * cp) * tt
    theta_dot = q * cp - r * sp
    yaw_rate = (q * sp + r * cp) / ct if abs(ct) > 1e-6 else r
    phi_acc, theta_acc = gravity_angles(fx, fy, fz, speed, yaw_rate, accel)
    k = dt / (tau + dt)
    if gate > 0.0:
        k /= 1.0 + (gate_accel / gate) ** 2
    return (phi + phi_dot * dt + k * (phi_acc - phi),
            theta + theta_dot * dt + k * (theta_acc - theta))


@_jit_leaf
def rest_states(par_lat, par_lon, states, fx, fy, fz):
    """Every compartment's liquid at rest under the steady specific force ``f`` (m/s²).

    Each sloshing plane at its equilibrium angle ``atan2(f_y, f_z)`` (lateral) or
    ``atan2(f_x, f_z)`` (longitudinal), rates zero; planes that do not slosh at 0.
    """
    lat, lon = math.atan2(fy, fz), math.atan2(fx, fz)
    for c in range(states.shape[0]):
        states[c, 0] = lat if par_lat[c, 8] != 0.0 else 0.0
        states[c, 2] = lon if par_lon[c, 8] != 0.0 else 0.0
        states[c, 1] = 0.0
        states[c, 3] = 0.0


# ``imu_step``'s arrays.  ``inp`` (one IMU sample and what the estimator knows with it):
IN_ACC, IN_GYRO, IN_QUAT, IN_USE_QUAT, IN_STAMP, IN_DT, IN_FIRST, IN_SPEED, IN_ACCEL = \
    0, 3, 6, 10, 11, 12, 13, 14, 15
IN_SIZE = 16
"""``inp``: specific force (3, m/s²) and rate (3, rad/s) in the IMU frame, quaternion
``(x, y, z, w)``, 1 to use it, stamp (s), time since the last accepted sample (s; 0 on the
first), 1 on the first sample of a time line, speed (m/s) and its rate (m/s²; 0 unknown)."""
CP_ROT, CP_POS, CP_AXIS, CP_TAU_ATT, CP_TAU_WD, CP_TAU_G, CP_TIMEOUT, CP_G_BAD, CP_G_GOOD, \
    CP_G_MIN, CP_G_MAX, CP_H_MAX, CP_ZERO, CP_GATE, CP_TAU_LTR, CP_TAU_STATIC, CP_Q_AGREE = \
    0, 9, 12, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27
CP_SIZE = 28
"""``cp``: ``R`` row-major (9), IMU position (3, m), roll-axis point ``(x_G, h_r)`` (m), time
constants of attitude, ``ω̇`` and gravity filters (s), IMU timeout (s), gravity angles bad /
good again (rad), specific-force magnitude range (m/s²), longest liquid sub-step (s), x of the
IMU's unit's point without lateral velocity (m, base_link; y = z = 0 there), the attitude
filter's yaw acceleration gate (rad/s²; 0: none), the time constants of each stage of the
warning's LTR (and lateral acceleration) low-pass and of the static LTR's (s), the cosine of
the largest angle between an orientation's up and the low-passed specific force."""
ST_GRAV, ST_GRAV_T, ST_GRAV_OK, ST_F, ST_W, ST_WD, ST_ROLL, ST_PITCH, ST_RD, ST_LP = \
    0, 3, 4, 5, 8, 11, 14, 15, 16, 18
ST_SIZE = 24
"""``st``: low-passed specific force (3) and its stamp (NaN: none), 1 while it points up; the
last accepted sample's specific force at the origin (3), rate (3), ``ω̇`` (3); roll, pitch;
the yaw acceleration ``ṙ`` smoothed by two more stages of ``YAW_ACCEL_TAU`` (2); the two
stages of the low-passed LTR, lateral acceleration and static LTR (6)."""

YAW_ACCEL_TAU = 0.1
"""s, each of the two stages that smooth ``ṙ`` for the attitude gate and the steering gain's
steadiness test: with white gyro noise of density ``S`` (rad²/s) the smoothed ``ṙ`` has the
standard deviation ``√(S/(8τ³))`` — 0.002 rad/s² for 0.002 rad/s of noise at 200 Hz, against
~0.1 rad/s² from ``CP_TAU_WD``'s single stage alone."""
AUX_ROLL, AUX_LATERAL, AUX_G_NORM, AUX_G_ANGLE, AUX_IMU_LATERAL, AUX_LTR_LP, AUX_LATERAL_LP, \
    AUX_LTR_STATIC, AUX_THETA = 0, 1, 2, 3, 4, 5, 6, 7, 8
"""``aux``: roll (rad), lateral acceleration (m/s²), the filtered specific force's magnitude
(m/s²) and angle from +z (rad), the lateral specific force at the IMU levelled by the roll
(m/s², the observer's measurement), the LTR and the lateral acceleration low-passed to the
warning's bandwidth, the static LTR, then each compartment's free-surface angle ``θ``
(rad)."""
ACCEPTED, BAD_ORIENTATION, GRAVITY_RECOVERED = 1, 2, 4
"""``imu_step``'s flags."""


@_jit_leaf
def gravity_check(cp, inp, st):
    """Whether ``imu_step``'s step 1 would pass the sample, without writing anything.

    Returns:
        ``(f_b (3), filtered f_b (3), its magnitude, its angle from +z, passes, passed the
        last time)``: m/s², rad, booleans.
    """
    stamp = inp[IN_STAMP]
    fbx, fby, fbz = rotate(cp, inp[IN_ACC], inp[IN_ACC + 1], inp[IN_ACC + 2])
    gt = st[ST_GRAV_T]
    age = stamp - gt
    if math.isnan(gt) or not (0.0 < age <= cp[CP_TIMEOUT]):
        gx, gy, gz = fbx, fby, fbz
    else:
        k = age / (cp[CP_TAU_G] + age)
        gx = st[ST_GRAV] + k * (fbx - st[ST_GRAV])
        gy = st[ST_GRAV + 1] + k * (fby - st[ST_GRAV + 1])
        gz = st[ST_GRAV + 2] + k * (fbz - st[ST_GRAV + 2])
    norm = math.sqrt(gx * gx + gy * gy + gz * gz)
    angle = math.acos(max(-1.0, min(1.0, gz / norm))) if norm > 0.0 else math.pi
    was_ok = st[ST_GRAV_OK] != 0.0
    limit = cp[CP_G_BAD] if was_ok else cp[CP_G_GOOD]
    ok = angle < limit and cp[CP_G_MIN] <= norm <= cp[CP_G_MAX]
    return fbx, fby, fbz, gx, gy, gz, norm, angle, ok, was_ok


@_jit
def imu_step(coef_lat, par_lat, coef_lon, par_lon, offsets, states, lp, share, half, static,
             cp, inp, st, out, aux):
    """One accepted-or-not IMU sample: front end, liquid, wrench, LTR (``estimator`` steps 1-4).

    1. ``f_b = R f_imu``; the gravity check on ``f_b`` low-passed (``CP_TAU_G``, restarted after
       a gap over ``CP_TIMEOUT``): not within ``CP_G_BAD`` of +z (``CP_G_GOOD`` to come back)
       or outside the magnitude range: return 0, nothing else changed.
    2. ``ω = R ω_imu``; roll and pitch from the quaternion if asked and its norm is 0.5-1.5
       (``BAD_ORIENTATION`` otherwise), else the complementary filter on the specific force
       moved to the IMU's unit's point without lateral velocity (``CP_ZERO``, gated by
       ``CP_GATE``; reset from the accelerometer on a first sample).
    3. ``ω̇`` by differences low-passed (``CP_TAU_WD``), then ``f`` at the base_link origin.
    4. The liquid: reset to rest under ``f`` on a first sample, else one ``sample`` step over
       the first-order hold from the last sample (sub-steps of at most ``CP_H_MAX``), with its
       wrench, the C.G.s and the LTR into ``out`` (``sample``'s layout).
    5. ``aux``: roll, the lateral acceleration on the roll axis at ``x_G`` (``f + ω̇ × r + ω ×
       (ω × r)`` at ``r = (x_G, 0, h_r)``, turned level by the roll), the gravity check's
       numbers and the free-surface angles.
    6. The LTR and that lateral acceleration low-passed (``CP_TAU_LTR``, two stages) and the
       static LTR (``CP_TAU_STATIC``) into ``aux``.

    Returns:
        ``ACCEPTED`` (0: refused by the gravity check), ``| BAD_ORIENTATION``,
        ``| GRAVITY_RECOVERED`` (accepted again after a refusal).
    """
    r = cp   # R row-major at CP_ROT = 0
    stamp, dt, first = inp[IN_STAMP], inp[IN_DT], inp[IN_FIRST] != 0.0
    # 1. gravity check
    fbx, fby, fbz, gx, gy, gz, norm, angle, ok, was_ok = gravity_check(cp, inp, st)
    st[ST_GRAV], st[ST_GRAV + 1], st[ST_GRAV + 2], st[ST_GRAV_T] = gx, gy, gz, stamp
    aux[AUX_G_NORM], aux[AUX_G_ANGLE] = norm, angle
    if not ok:
        st[ST_GRAV_OK] = 0.0
        return 0
    st[ST_GRAV_OK] = 1.0
    flags = ACCEPTED if was_ok else ACCEPTED | GRAVITY_RECOVERED
    # 2. rate and orientation
    wx, wy, wz = rotate(r, inp[IN_GYRO], inp[IN_GYRO + 1], inp[IN_GYRO + 2])
    have_q = False
    roll = 0.0
    if inp[IN_USE_QUAT] != 0.0:
        qx, qy, qz, qw = inp[IN_QUAT], inp[IN_QUAT + 1], inp[IN_QUAT + 2], inp[IN_QUAT + 3]
        n = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
        if math.isfinite(n) and 0.5 < n < 1.5:
            # the orientation must agree with the low-passed specific force (gravity plus at
            # most a turn's ~25°): a quaternion 90° off the accelerometer is a glitch
            ux, uy, uz = world_up(r, qx / n, qy / n, qz / n, qw / n)
            if ux * gx + uy * gy + uz * gz >= cp[CP_Q_AGREE] * norm:
                roll = math.atan2(uy, uz)
                have_q = True
            else:
                flags |= BAD_ORIENTATION
        else:
            flags |= BAD_ORIENTATION
    # 3. angular acceleration, specific force at the origin
    if first:
        ax, ay, az = 0.0, 0.0, 0.0
    else:
        k = dt / (cp[CP_TAU_WD] + dt)
        ax = st[ST_WD] + k * ((wx - st[ST_W]) / dt - st[ST_WD])
        ay = st[ST_WD + 1] + k * ((wy - st[ST_W + 1]) / dt - st[ST_WD + 1])
        az = st[ST_WD + 2] + k * ((wz - st[ST_W + 2]) / dt - st[ST_WD + 2])
    fx, fy, fz = at_origin(fbx, fby, fbz, wx, wy, wz, ax, ay, az, cp[CP_POS], cp[CP_POS + 1],
                           cp[CP_POS + 2])
    if first:
        st[ST_RD], st[ST_RD + 1] = 0.0, 0.0
    else:
        k = dt / (YAW_ACCEL_TAU + dt)
        st[ST_RD] += k * (az - st[ST_RD])
        st[ST_RD + 1] += k * (st[ST_RD] - st[ST_RD + 1])
    rd = st[ST_RD + 1]
    speed, accel = inp[IN_SPEED], inp[IN_ACCEL]
    # The complementary filter runs on every sample, beside an orientation too (it is never
    # set from one): when the orientation goes away it takes over from its own state, so that
    # a glitched orientation of one sample leaves nothing behind (issue 12 item 4).
    # The specific force at the unit's point without lateral velocity, by rigid-body
    # kinematics; the yaw acceleration is the gyro's raw difference (unlagged: at the lever
    # arms of a truck its lag shows, and its noise telescopes in the filter), roll and pitch
    # accelerations low-passed (their raw noise times the IMU's height would not).
    if first:
        rx, ry, rz = 0.0, 0.0, 0.0
    else:
        rx, ry, rz = ax, ay, (wz - st[ST_W + 2]) / dt
    px, py, pz = at_origin(fbx, fby, fbz, wx, wy, wz, rx, ry, rz,
                           cp[CP_POS] - cp[CP_ZERO], cp[CP_POS + 1], cp[CP_POS + 2])
    if first:
        f_roll, f_pitch = gravity_angles(px, py, pz, speed, wz, accel)
    else:
        f_roll, f_pitch = attitude_step(st[ST_ROLL], st[ST_PITCH], dt, cp[CP_TAU_ATT], px, py,
                                        pz, wx, wy, wz, speed, accel, cp[CP_GATE], rd)
    st[ST_ROLL], st[ST_PITCH] = f_roll, f_pitch
    if not have_q:
        roll = f_roll
    # 4. the liquid, its wrench and the LTR
    x = np.empty(16)
    if first:
        rest_states(par_lat, par_lon, states, fx, fy, fz)
        x[0], x[1], x[2], x[6], x[7], x[8] = fx, fy, fz, wx, wy, wz
        dt = 0.0
    else:
        for i in range(3):
            x[i] = st[ST_F + i]
            x[6 + i] = st[ST_W + i]
    x[3], x[4], x[5], x[9], x[10], x[11] = fx, fy, fz, wx, wy, wz
    x[12], x[13], x[14], x[15] = ax, ay, az, roll
    st[ST_F], st[ST_F + 1], st[ST_F + 2] = fx, fy, fz
    st[ST_W], st[ST_W + 1], st[ST_W + 2] = wx, wy, wz
    st[ST_WD], st[ST_WD + 1], st[ST_WD + 2] = ax, ay, az
    n_sub = max(1, math.ceil(dt / cp[CP_H_MAX] - 1e-9))
    sample(coef_lat, par_lat, coef_lon, par_lon, offsets, states, lp, share, half, static, x,
           dt, n_sub, out)
    # 5. lateral acceleration on the roll axis at x_G, and the free-surface angles
    x_g, h = cp[CP_AXIS], cp[CP_AXIS + 1]
    f_gy = fy + az * x_g - ax * h + wy * (wz * h + wx * x_g)
    f_gz = fz - ay * x_g + wx * (wz * x_g - wx * h) - wy * wy * h
    aux[AUX_ROLL] = roll
    aux[AUX_LATERAL] = math.cos(roll) * f_gy - math.sin(roll) * f_gz
    aux[AUX_IMU_LATERAL] = math.cos(roll) * fby - math.sin(roll) * fbz
    for c in range(states.shape[0]):
        aux[AUX_THETA + c] = states[c, 0]
    # 6. the LTR and the lateral acceleration low-passed, two first-order stages each
    #    (``warning`` module docstring), restarted at a first sample
    ltr = out[6]
    if first:
        for i in (0, 1, 4, 5):
            st[ST_LP + i] = ltr
        st[ST_LP + 2] = st[ST_LP + 3] = aux[AUX_LATERAL]
    else:
        k = dt / (cp[CP_TAU_LTR] + dt)
        ks = dt / (cp[CP_TAU_STATIC] + dt)
        st[ST_LP] += k * (ltr - st[ST_LP])
        st[ST_LP + 1] += k * (st[ST_LP] - st[ST_LP + 1])
        st[ST_LP + 2] += k * (aux[AUX_LATERAL] - st[ST_LP + 2])
        st[ST_LP + 3] += k * (st[ST_LP + 2] - st[ST_LP + 3])
        st[ST_LP + 4] += ks * (ltr - st[ST_LP + 4])
        st[ST_LP + 5] += ks * (st[ST_LP + 4] - st[ST_LP + 5])
    aux[AUX_LTR_LP] = st[ST_LP + 1]
    aux[AUX_LATERAL_LP] = st[ST_LP + 3]
    aux[AUX_LTR_STATIC] = st[ST_LP + 5]
    return flags


# -- forward prediction (prediction.Predictor) -------------------------------------------------
@_jit_leaf
def _matmul(a, b, out):
    """``out = a b`` of square matrices by loops (numba's ``@`` would call BLAS)."""
    n = a.shape[0]
    for i in range(n):
        for j in range(n):
            acc = 0.0
            for k in range(n):
                acc += a[i, k] * b[k, j]
            out[i, j] = acc


_KF_MAX_STEP = 0.02
"""Longest sub-step of ``kalman_step``'s prediction, s: ``|λ| h <= 0.07`` at the yaw plane's
fastest mode above 2 m/s (3.4 1/s), where the ``h³`` Taylor series of ``e^{A h}`` is exact to
1e-5 (2e-6 at ``|λ| h = 0.05``)."""


@_jit
def _transition(a, b, h, phi, gam):
    """``Φ = I + A h + A²h²/2 + A³h³/6``, ``Γ = (I h + A h²/2 + A²h³/6) B`` into ``phi, gam``.

    The zero-order-hold discretisation of ``ẇ = A w + B δ`` over ``h`` (s) by the
    exponential's Taylor series (Franklin, Powell & Workman, *Digital Control of Dynamic
    Systems*, 3rd ed., 1998, sec. 4.3.3), exact to ``(|A| h)⁴/24``.
    """
    n = a.shape[0]
    a2 = np.empty((n, n))
    a3 = np.empty((n, n))
    _matmul(a, a, a2)
    _matmul(a2, a, a3)
    for i in range(n):
        acc = 0.0
        for j in range(n):
            eye = 1.0 if i == j else 0.0
            phi[i, j] = eye + a[i, j] * h + a2[i, j] * h * h / 2.0 + a3[i, j] * h * h * h / 6.0
            acc += (eye * h + a[i, j] * h * h / 2.0 + a2[i, j] * h * h * h / 6.0) * b[j]
        gam[i] = acc


@_jit_leaf
def _sandwich(x, p, tmp):
    """``P ← X P Xᵀ`` in place (``tmp``: scratch of ``P``'s shape)."""
    n = p.shape[0]
    _matmul(x, p, tmp)
    for i in range(n):
        for j in range(n):
            acc = 0.0
            for k in range(n):
                acc += tmp[i, k] * x[j, k]
            p[i, j] = acc


@_jit_leaf
def _propagate(phi, gam, w, steer, new):
    """``w ← Φ w + Γ δ`` in place (``new``: scratch of ``w``'s length)."""
    n = w.shape[0]
    for i in range(n):
        acc = gam[i] * steer
        for j in range(n):
            acc += phi[i, j] * w[j]
        new[i] = acc
    for i in range(n):
        w[i] = new[i]


@_jit
def zoh_step(a, b, w, steer, dt):
    """``w ← Φ w + Γ δ`` in place over ``dt`` (s, sub-steps of at most ``_KF_MAX_STEP``).

    The open-loop linear yaw plane (``_transition``) that the steering gain is learned against.
    """
    n = w.shape[0]
    if not dt > 0.0:
        return
    n_sub = max(1, math.ceil(dt / _KF_MAX_STEP - 1e-9))
    phi = np.empty((n, n))
    gam = np.empty(n)
    _transition(a, b, dt / n_sub, phi, gam)
    new = np.empty(n)
    for _ in range(n_sub):
        _propagate(phi, gam, w, steer, new)


@_jit
def kalman_step(a, b, h, d, q, r, w, p, steer, z_r, z_a, dt, innov, gate):
    """One Kalman filter step of the yaw-plane observer (``observer`` module docstring).

    Prediction over ``dt`` (sub-steps of at most ``_KF_MAX_STEP``) with ``Φ, Γ`` of
    ``_transition`` and ``Q_d = diag(q) h``;
    then the update with ``z = (z_r, z_a)``, ``H``, ``D δ`` and ``R = diag(r)`` in Joseph form
    ``P = (I - K H) P (I - K H)ᵀ + K R Kᵀ`` (Bucy & Joseph 1968; Simon, *Optimal State
    Estimation*, 2006, eq. 5.19), stable to round-off; skipped for a sample whose normalised
    innovation squared exceeds ``gate`` (validation gating: Bar-Shalom, Li & Kirubarajan,
    *Estimation with Applications to Tracking and Navigation*, 2001, sec. 5.4.2), so that one
    glitch does not move the state.

    Args:
        a: ``A`` (n x n, 1/s) of the yaw plane.
        b: ``B`` (n,), per rad.
        h: Measurement matrix (2 x n).
        d: Steering column of the measurements (2,).
        q: Process noise densities (n,).
        r: Measurement variances (2,).
        w: State (n,), updated in place.
        p: Covariance (n x n), updated in place.
        steer: Effective road-wheel angle over the step, rad.
        z_r: Measured yaw rate, rad/s.
        z_a: Measured lateral acceleration, m/s².
        dt: Step, s (0: update only).
        innov: ``(ν_r, ν_a, S_rr, S_aa)`` out.
        gate: Largest normalised innovation squared that updates.

    Returns:
        The normalised innovation squared ``νᵀ S⁻¹ ν`` (the update was skipped if above
        ``gate``).
    """
    n = w.shape[0]
    phi = np.empty((n, n))
    gam = np.empty(n)
    tmp = np.empty((n, n))
    n_sub = max(1, math.ceil(dt / _KF_MAX_STEP - 1e-9)) if dt > 0.0 else 0
    hs = dt / n_sub if n_sub else 0.0
    if n_sub:
        _transition(a, b, hs, phi, gam)
    new = np.empty(n)
    for _ in range(n_sub):
        _propagate(phi, gam, w, steer, new)
        _sandwich(phi, p, tmp)
        for i in range(n):
            p[i, i] += q[i] * hs
    # update
    ph = np.empty((n, 2))      # P Hᵀ
    for i in range(n):
        for m in range(2):
            acc = 0.0
            for k in range(n):
                acc += p[i, k] * h[m, k]
            ph[i, m] = acc
    s00 = r[0]
    s01 = 0.0
    s11 = r[1]
    for k in range(n):
        s00 += h[0, k] * ph[k, 0]
        s01 += h[0, k] * ph[k, 1]
        s11 += h[1, k] * ph[k, 1]
    det = s00 * s11 - s01 * s01
    nu0 = z_r - d[0] * steer
    nu1 = z_a - d[1] * steer
    for k in range(n):
        nu0 -= h[0, k] * w[k]
        nu1 -= h[1, k] * w[k]
    innov[0], innov[1], innov[2], innov[3] = nu0, nu1, s00, s11
    if not det > 0.0:
        return 0.0
    i00, i01, i11 = s11 / det, -s01 / det, s00 / det
    nis = nu0 * (i00 * nu0 + i01 * nu1) + nu1 * (i01 * nu0 + i11 * nu1)
    if not nis <= gate:
        return nis
    gk = np.empty((n, 2))
    for i in range(n):
        gk[i, 0] = ph[i, 0] * i00 + ph[i, 1] * i01
        gk[i, 1] = ph[i, 0] * i01 + ph[i, 1] * i11
        w[i] += gk[i, 0] * nu0 + gk[i, 1] * nu1
    ikh = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            ikh[i, j] = (1.0 if i == j else 0.0) - gk[i, 0] * h[0, j] - gk[i, 1] * h[1, j]
    _sandwich(ikh, p, tmp)
    for i in range(n):
        for j in range(n):
            p[i, j] += gk[i, 0] * r[0] * gk[j, 0] + gk[i, 1] * r[1] * gk[j, 1]
    # symmetric to round-off
    for i in range(n):
        for j in range(i + 1, n):
            m = 0.5 * (p[i, j] + p[j, i])
            p[i, j] = m
            p[j, i] = m
    return nis


@_jit_leaf
def gain_update(row, dt, modelled, measured, cfg):
    """One least-squares sample of a steering gain (``observer.SteeringGain``).

    ``row = [Σ λ r_m r_0, Σ λ r_0², s learned, gain, memory s]``; forgetting
    ``λ = exp(-dt w/memory)`` with the turning weight ``w = min(1, (r_0/r_ref)²)``, the gain
    ``Σ λ r_m r_0 / Σ λ r_0²`` clipped to ``cfg[4:6]`` (``observer._LEARNING``).
    """
    turning = min(1.0, (modelled / cfg[3]) ** 2)
    lam = math.exp(-dt * turning / row[4])
    row[0] = lam * row[0] + dt * measured * modelled
    row[1] = lam * row[1] + dt * modelled * modelled
    row[2] += dt * turning
    row[3] = min(cfg[5], max(cfg[4], row[0] / row[1]))


def observer_state_size(n):
    """Length of ``observer_step``'s ``state`` for ``n`` yaw-plane states."""
    return 2 * n + n * n + 4 + 5 + 5 + 2


@_jit
def observer_views(state, n):
    """``(w, P, w_open, innov, gain, response, stats)``: views of ``observer_step``'s ``state``.

    ``w`` (n), ``P`` (n x n), ``w_open`` (n), ``innov`` (4: ``ν_r, ν_a, S_rr, S_aa``), the two
    gain rows (5 each, ``gain_update``), ``stats`` (2: low-passed NIS, outliers).
    """
    o = n + n * n
    return (state[:n], state[n:o].reshape((n, n)), state[o:o + n], state[o + n:o + n + 4],
            state[o + n + 4:o + n + 9], state[o + n + 9:o + n + 14],
            state[o + n + 14:o + n + 16])


@_jit
def observer_step(model, state, cfg, steer, speed, z_r, z_a, yaw_accel, dt):
    """One sample of ``observer.YawObserver`` (its module docstring), in place.

    ``model = [A (n x n), B (n), H (2 x n), D (2)]`` flat; ``state`` as ``observer_views``;
    ``cfg = [min speed, max lateral, max yaw accel, reference rate, gain low, gain high,
    NIS τ, NIS clip, innovation gate, q (n), r (2), rate index]``.

    1. ``w_open``, the linear yaw plane at gain 1 on the measured steering, stepped over ``dt``
       (``zoh_step``); its yaw rate ``r_0`` and that rate's derivative.
    2. Where the sample teaches (``dt > 0``, speed over ``cfg[0]``, ``|u z_r| <= cfg[1]``, the
       measured ``yaw_accel`` and the model's ``ṙ_0`` within ``cfg[2]``): ``gain_update`` of the
       learned gain and of the response gain.
    3. ``kalman_step`` with the steering times the learned gain, gated at ``cfg[8]``.
    4. ``stats = [NIS low-passed over cfg[6] s (each sample clipped at cfg[7]), outliers]``.
    """
    n = cfg.shape[0] - 12
    a = model[:n * n].reshape((n, n))
    b = model[n * n:n * n + n]
    h = model[n * n + n:n * n + 3 * n].reshape((2, n))
    d = model[n * n + 3 * n:n * n + 3 * n + 2]
    q = cfg[9:9 + n]
    r = cfg[9 + n:11 + n]
    ri = int(cfg[11 + n])
    w, p, w_open, innov, gain, response, stats = observer_views(state, n)
    zoh_step(a, b, w_open, steer, dt)
    acc = b[ri] * steer
    for j in range(n):
        acc += a[ri, j] * w_open[j]
    modelled = w_open[ri]
    if (dt > 0.0 and speed >= cfg[0] and abs(speed * z_r) <= cfg[1]
            and abs(yaw_accel) <= cfg[2] and abs(acc) <= cfg[2]):
        gain_update(gain, dt, modelled, z_r, cfg)
        gain_update(response, dt, modelled, z_r, cfg)
    nis = kalman_step(a, b, h, d, q, r, w, p, gain[3] * steer, z_r, z_a, dt, innov, cfg[8])
    if not nis <= cfg[8]:
        stats[1] += 1.0
    if dt > 0.0:
        k = dt / (cfg[6] + dt)
        stats[0] += k * (min(nis, cfg[7]) - stats[0])


@_jit
def predict(yp, rp, lq, cf, w, lat_coord, lon_coord, states, steer, accel, speed, ltr_gain,
            ltr, roll, roll_rate, axle_share, horizon, step, yaw_step, lift_margin, lateral,
            eq_ay, eq_susp, eq_heave):
    """The coupled state from the estimate, then ``physics._kernels.predict_rk4`` from it.

    The start state of ``prediction``'s module docstring: speed ``u``, the observer's yaw-plane
    state ``w``, axle roll ``φ_u = asin(LTR W / Σ k_t T)`` (clipped to ±90°) at
    ``axle_share`` of the sprung roll rate; the suspension roll ``φ_s - φ_u`` and the heave of
    the roll plane's equilibrium under the measured lateral acceleration (``eq_*``, odd and
    even in ``a_y``), or the measured sprung roll once every inner wheel is off; the measured
    sprung roll rate; each slosh angle and rate from the liquid's ``states``.

    Args:
        yp: Yaw-plane parameters.
        rp: Roll-plane parameters.
        lq: Liquid table.
        cf: Path tables.
        w: Yaw-plane observer state ``(v, r)`` or ``(v_1, r_1, γ, r_2)`` (m/s, rad/s, rad).
        lat_coord: ``(n_slosh,)`` int, the compartment of each lateral slosh angle ``θ_k``.
        lon_coord: ``(n_lon,)`` int, the compartment of each longitudinal angle ``χ_k``.
        states: ``(n_compartments, 4)`` liquid states ``θ, θ̇, χ, χ̇`` (rad, rad/s).
        steer: Road-wheel angle held, rad.
        accel: Longitudinal acceleration held, m/s².
        speed: Forward speed, m/s.
        ltr_gain: ``W / Σ_g k_tg T_g``, rad of ``sin φ_u`` per unit LTR.
        ltr: Load transfer ratio now.
        roll: Sprung roll, rad.
        roll_rate: Its rate, rad/s.
        axle_share: Axle roll rate per sprung roll rate, ``K_s/(K_s + K_t)``.
        horizon: Prediction horizon, s.
        step: RK4 step of the roll plane, s.
        yaw_step: Longest RK4 step of the yaw plane, s.
        lift_margin: ``|LTR| >= 1 - lift_margin`` counts as every inner wheel off.
        lateral: Measured lateral acceleration, m/s² (+left).
        eq_ay: ``(m,)`` ascending steady lateral acceleration ``a_y >= 0`` of the equilibrium
            path, m/s² (``physics.rollover.equilibrium_path``).
        eq_susp: ``(m,)`` its suspension roll ``φ_s - φ_u``, rad.
        eq_heave: ``(m,)`` its axle heave, m.

    Returns:
        ``(ttr, peak)``: s (``inf`` if none) and the largest ``|LTR|``.
    """
    ny = 8 if yp[YP_ARTICULATED] != 0.0 else 6
    n = int(rp[RP_N_Q])
    nl = int(rp[RP_N_LON])
    x = np.zeros(ny + 2 * n + 2 * nl)
    x[3] = speed
    for i in range(ny - 4):
        x[4 + i] = w[i]
    phi_u = math.asin(max(-1.0, min(1.0, ltr * ltr_gain)))
    x[ny + 1] = phi_u
    if abs(ltr) >= 1.0 - lift_margin:
        x[ny + 2] = roll
    else:
        x[ny] = np.interp(abs(lateral), eq_ay, eq_heave)
        x[ny + 2] = phi_u + math.copysign(np.interp(abs(lateral), eq_ay, eq_susp), lateral)
    x[ny + n + 1] = axle_share * roll_rate
    x[ny + n + 2] = roll_rate
    for j in range(lat_coord.shape[0]):
        c = lat_coord[j]
        x[ny + 3 + j] = states[c, 0]
        x[ny + n + 3 + j] = states[c, 1]
    o = ny + 2 * n
    for j in range(lon_coord.shape[0]):
        c = lon_coord[j]
        x[o + j] = states[c, 2]
        x[o + nl + j] = states[c, 3]
    ttr, peak, _ = predict_rk4(yp, rp, lq, cf, x, steer, accel, horizon, step, yaw_step,
                               lift_margin)
    return ttr, peak
