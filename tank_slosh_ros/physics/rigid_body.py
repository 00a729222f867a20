"""6-DOF rigid-body kinematics and kinetics in Fossen's vector form.

Seed paper section 2.2 (eqs. 9-33), which follows Fossen 1994, *Guidance and Control of Ocean
Vehicles*, ch. 2; equation numbers "Fossen 2011" refer to Fossen 2011, *Handbook of Marine Craft
Hydrodynamics and Motion Control*.

Notation (paper eq. 9, SI units):

- ``η = [x, y, z, φ, θ, ψ]``: position of the body origin ``O`` in the world frame (m) and
  the z-y-x Euler angles roll, pitch, yaw (rad).
- ``ν = [u, v, w, p, q, r]``: linear velocity of ``O`` (m/s) and angular velocity (rad/s),
  both in body-frame coordinates.
- ``τ = [X, Y, Z, K, M, N]``: external force (N) and moment about ``O`` (N·m), body frame.
- ``q = (η, ε1, ε2, ε3)``: unit quaternion (Euler parameters), scalar part first.
- ``r_g = [x_G, y_G, z_G]``: the centre of gravity (CG) relative to ``O``, body frame (m);
  ``inertia_cg``: the 3x3 inertia tensor about the CG in body axes (kg·m²),
  ``[[I_x, -I_xy, -I_xz], [-I_xy, I_y, -I_yz], [-I_xz, -I_yz, I_z]]`` (paper eq. 26).

Frames.  Every function here works in *any* right-handed body frame and any right-handed world
frame, as long as each quantity is expressed in the one pair of frames: nothing assumes that
z points down or up, and no gravity enters.  The paper (and Fossen) use the marine convention
(body x forward, y starboard, z down; world north-east-down); the callers in this package use
REP 103 (body x forward, y left, z up).  The two body frames differ by the proper rotation
``T = diag(1, -1, -1)`` (π about x); a vector maps as ``v_REP = T v_Fossen`` (linear and
angular velocity, force and moment alike, since ``T`` is a rotation), the inertia tensor as
``T I T``.  Doing the same to the world frame (NED -> north-west-up) maps the Euler angles as
``(φ, θ, ψ)_REP = (φ, -θ, -ψ)_Fossen``; an east-north-up world then has ``ψ_ENU = ψ_NWU + π/2``.
So the paper's z-down results carry over by that rotation: e.g. a turn to port is ``r < 0`` in
Fossen's frame and ``r > 0`` in REP 103, and its centripetal force ``Y = m u r`` points to port
in both.

Errata of the seed paper used here (as listed in the project's physics notes):

- eq. (19) prints ``2 εᵀε``; the term is the outer product ``2 ε εᵀ``.
- eq. (21), element (1, 3) prints ``2(ε1 ε2 + ε2 η)``; correct is ``2(ε1 ε3 + ε2 η)``.
- eq. (24) has index typos; the correct relation is ``Ċ = -S(ω) C`` for the world-to-body
  matrix ``C = J1ᵀ``, i.e. ``J1ᵀ J̇1 = S(ω)``.
- eq. (32), roll, pitch and yaw lines: see ``rigid_body_forces_components``.

Dynamics functions have the signature ``f(t, x, u, params) -> dx`` of python-control's
``nlsys`` update functions, so any integrator can drive them, e.g.
``solve_ivp(lambda t, x: rigid_body_dynamics(t, x, tau, params), ...)``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    'RigidBodyParams',
    'coriolis_matrix',
    'euler_from_quaternion',
    'euler_from_rotation',
    'euler_rate_matrix',
    'mass_matrix',
    'normalize_quaternion',
    'quaternion_from_euler',
    'quaternion_rate_matrix',
    'quaternion_rotation',
    'rigid_body_dynamics',
    'rigid_body_dynamics_quat',
    'rigid_body_forces',
    'rigid_body_forces_components',
    'rotation_axis_angle',
    'rotation_zyx',
    'skew',
]

Array = NDArray[np.float64]

_SYM_RTOL = 1e-9
"""Relative tolerance on the asymmetry of inertia tensors and mass matrices."""


# -- argument checks --------------------------------------------------------------------------
def _scalar(name: str, value: Any, unit: str) -> float:
    """Return ``value`` as a finite float, else raise ``ValueError`` naming it."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f'{name} must be a finite number ({unit}), got {value!r}') from None
    if not math.isfinite(v):
        raise ValueError(f'{name} must be a finite number ({unit}), got {value!r}')
    return v


def _array(name: str, value: Any, shape: tuple[int, ...], unit: str) -> Array:
    """Return ``value`` as a finite float array of ``shape``, else raise ``ValueError``."""
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f'{name} must be a numeric array of shape {shape} ({unit})') from None
    if a.shape != shape:
        raise ValueError(f'{name} must have shape {shape} ({unit}), got shape {a.shape}')
    if not np.all(np.isfinite(a)):
        raise ValueError(f'{name} must be finite ({unit}), got {a.tolist()!r}')
    return a


def _mass(m: Any) -> float:
    v = _scalar('m', m, 'kg')
    if v <= 0.0:
        raise ValueError(f'm must be > 0 kg, got {m!r}')
    return v


def _spd(name: str, value: Any, n: int, unit: str) -> Array:
    """Return a symmetric positive definite ``n x n`` matrix (symmetrised), else raise."""
    a = _array(name, value, (n, n), unit)
    scale = float(np.max(np.abs(a)))
    if float(np.max(np.abs(a - a.T))) > _SYM_RTOL * scale:
        raise ValueError(f'{name} must be symmetric ({unit}), got {a.tolist()!r}')
    a = 0.5 * (a + a.T)
    eig = np.linalg.eigvalsh(a)
    if not eig[0] > 1e-12 * max(scale, 1e-300):
        raise ValueError(
            f'{name} must be positive definite ({unit}), smallest eigenvalue {eig[0]!r}'
        )
    return a


def _quat(q: Any, name: str = 'q') -> Array:
    a = _array(name, q, (4,), 'dimensionless')
    if float(a @ a) < 1e-24:
        raise ValueError(f'{name} must be a non-zero quaternion (eta, eps1, eps2, eps3)')
    return a


def _cross(a: Array, b: Array) -> Array:
    """Cross product of two 3-vectors (faster than ``np.cross`` for single vectors)."""
    return np.array([a[1] * b[2] - a[2] * b[1],
                     a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


# -- kinematics ---------------------------------------------------------------------------------
def skew(v: ArrayLike) -> Array:
    """Skew-symmetric cross-product matrix ``S(λ)`` (paper eq. 13; Fossen 2011 §2.2.1).

    ``S(λ) = [[0, -λ3, λ2], [λ3, 0, -λ1], [-λ2, λ1, 0]]``, so that ``S(a) b = a × b`` and
    ``S(a)ᵀ = -S(a)``.

    Args:
        v: 3-vector ``λ`` (any unit; the result has the same unit).

    Returns:
        The 3x3 matrix ``S(v)``.

    Raises:
        ValueError: If ``v`` is not a finite 3-vector.

    """
    a = _array('v', v, (3,), 'any unit')
    return np.array([[0.0, -a[2], a[1]],
                     [a[2], 0.0, -a[0]],
                     [-a[1], a[0], 0.0]])


def rotation_axis_angle(axis: ArrayLike, angle: float, *, passive: bool = False) -> Array:
    """Rotation by ``angle`` about ``axis`` (Euler's theorem; paper eqs. 11-13).

    Active rotation (default), Rodrigues' formula (Fossen 2011 §2.2.1)::

        R(λ, β) = cos β I + (1 - cos β) λ λᵀ + sin β S(λ)

    takes a vector and rotates it by ``β`` about ``λ`` by the right-hand rule; it maps
    body-frame coordinates to world-frame coordinates of a frame rotated by ``β`` about ``λ``.

    The paper's eq. (13), ``C = cos β I + (1 - cos β) λ λᵀ - sin β S(λ)``, is the *passive*
    (coordinate) form ``C = Rᵀ``: its principal cases are the paper's eq. (14) matrices
    ``C_x,φ``, ``C_y,θ``, ``C_z,ψ``, which express world coordinates in the rotated frame.
    Pass ``passive=True`` to get it.

    Args:
        axis: Rotation axis ``λ`` (3-vector, any non-zero length; normalised here).
        angle: Rotation angle ``β``, rad.
        passive: Return the coordinate transformation ``C = Rᵀ`` of eq. (13) instead.

    Returns:
        The 3x3 proper orthogonal matrix.

    Raises:
        ValueError: If ``axis`` is not a finite non-zero 3-vector or ``angle`` not finite.

    """
    lam = _array('axis', axis, (3,), 'dimensionless')
    norm = float(np.linalg.norm(lam))
    if norm < 1e-12:
        raise ValueError(f'axis must be a non-zero 3-vector, got {lam.tolist()!r}')
    lam = lam / norm
    beta = _scalar('angle', angle, 'rad')
    c, s = math.cos(beta), math.sin(beta)
    sign = -1.0 if passive else 1.0
    return c * np.eye(3) + (1.0 - c) * np.outer(lam, lam) + sign * s * skew(lam)


def rotation_zyx(phi: float, theta: float, psi: float) -> Array:
    """Body-to-world rotation ``J1(η2)`` for z-y-x Euler angles (paper eqs. 10, 14-15).

    ``J1 = C_z,ψᵀ C_y,θᵀ C_x,φᵀ = R_z(ψ) R_y(θ) R_x(φ)`` (paper eq. 15; Fossen 2011 eq. 2.18),
    with ``η̇1 = J1(η2) ν1`` (eq. 10); written out with ``c = cos``, ``s = sin``::

        [[cψ cθ, -sψ cφ + cψ sθ sφ,  sψ sφ + cψ cφ sθ],
         [sψ cθ,  cψ cφ + sφ sθ sψ, -cψ sφ + sθ sψ cφ],
         [-sθ,    cθ sφ,             cθ cφ           ]]

    Args:
        phi: Roll angle ``φ``, rad.
        theta: Pitch angle ``θ``, rad.
        psi: Yaw angle ``ψ``, rad.

    Returns:
        The 3x3 proper orthogonal matrix taking body-frame to world-frame coordinates.

    Raises:
        ValueError: If an angle is not finite.

    """
    f = _scalar('phi', phi, 'rad')
    t = _scalar('theta', theta, 'rad')
    p = _scalar('psi', psi, 'rad')
    cf, sf, ct, st, cp, sp = (math.cos(f), math.sin(f), math.cos(t), math.sin(t),
                              math.cos(p), math.sin(p))
    return np.array([
        [cp * ct, -sp * cf + cp * st * sf, sp * sf + cp * cf * st],
        [sp * ct, cp * cf + sf * st * sp, -cp * sf + st * sp * cf],
        [-st, ct * sf, ct * cf],
    ])


def euler_rate_matrix(phi: float, theta: float, *, min_cos_theta: float = 1e-6) -> Array:
    """Euler-angle rate matrix ``J2(η2)`` with ``η̇2 = J2 ν2`` (paper eq. 18; Fossen 2011 eq. 2.29).

    Maps body angular velocity ``[p, q, r]`` (rad/s) to Euler angle rates ``[φ̇, θ̇, ψ̇]``
    (rad/s)::

        J2 = [[1, sφ tθ, cφ tθ],
              [0, cφ,    -sφ   ],
              [0, sφ/cθ, cφ/cθ ]]

    It is the inverse of ``ν2 = [[1, 0, -sθ], [0, cφ, cθ sφ], [0, -sφ, cθ cφ]] η̇2`` and is
    singular at pitch ``θ = ±π/2`` (gimbal lock); use the quaternion form there.

    Args:
        phi: Roll angle ``φ``, rad.
        theta: Pitch angle ``θ``, rad.
        min_cos_theta: Smallest accepted ``|cos θ|`` (dimensionless); the default ``1e-6``
            rejects pitch angles within about 1e-6 rad of ±π/2.

    Returns:
        The 3x3 matrix ``J2``.

    Raises:
        ValueError: If an angle is not finite, or ``|cos θ| < min_cos_theta`` (the pitch
            singularity).

    """
    f = _scalar('phi', phi, 'rad')
    t = _scalar('theta', theta, 'rad')
    ct = math.cos(t)
    if abs(ct) < min_cos_theta:
        raise ValueError(
            f'theta = {theta!r} rad is at the Euler-angle pitch singularity '
            f'(|cos theta| = {abs(ct):.3g} < {min_cos_theta:g}); use the quaternion form'
        )
    cf, sf, tt = math.cos(f), math.sin(f), math.tan(t)
    return np.array([
        [1.0, sf * tt, cf * tt],
        [0.0, cf, -sf],
        [0.0, sf / ct, cf / ct],
    ])


def normalize_quaternion(q: ArrayLike, *, positive_scalar: bool = False) -> Array:
    """Unit quaternion ``q / |q|`` (Fossen 2011 §2.2.2: ``ηᵀη + εᵀε = 1``).

    Args:
        q: Quaternion ``(η, ε1, ε2, ε3)``, any non-zero norm (dimensionless).
        positive_scalar: Flip the sign so that ``η >= 0`` (``q`` and ``-q`` are the same
            rotation).

    Returns:
        The unit quaternion, shape (4,).

    Raises:
        ValueError: If ``q`` is not a finite non-zero 4-vector.

    """
    a = _quat(q)
    a = a / math.sqrt(float(a @ a))
    if positive_scalar and a[0] < 0.0:
        a = -a
    return a


def quaternion_rotation(q: ArrayLike) -> Array:
    """Body-to-world rotation ``E1(e)`` of a unit quaternion (paper eqs. 19-21).

    ``E1 = Cᵀ = I + 2η S(ε) + 2 S(ε)²`` (Fossen 2011 §2.2.2), with ``η̇1 = E1 ν1`` (eq. 20);
    equivalently ``(η² - εᵀε) I + 2 ε εᵀ + 2η S(ε)`` (eq. 19 transposed, with the paper's
    ``2 εᵀε`` read as the outer product ``2 ε εᵀ``)::

        [[1 - 2(ε2² + ε3²), 2(ε1 ε2 - ε3 η),  2(ε1 ε3 + ε2 η)],
         [2(ε1 ε2 + ε3 η),  1 - 2(ε1² + ε3²), 2(ε2 ε3 - ε1 η)],
         [2(ε1 ε3 - ε2 η),  2(ε2 ε3 + ε1 η),  1 - 2(ε1² + ε2²)]]

    The paper's eq. (21) prints element (1, 3) as ``2(ε1 ε2 + ε2 η)``; the correct entry,
    used here, is ``2(ε1 ε3 + ε2 η)``.

    Args:
        q: Quaternion ``(η, ε1, ε2, ε3)`` (dimensionless); it is normalised first, so the
            result is always a rotation.

    Returns:
        The 3x3 proper orthogonal matrix.

    Raises:
        ValueError: If ``q`` is not a finite non-zero 4-vector.

    """
    eta, e1, e2, e3 = normalize_quaternion(q)
    return np.array([
        [1.0 - 2.0 * (e2 * e2 + e3 * e3), 2.0 * (e1 * e2 - e3 * eta), 2.0 * (e1 * e3 + e2 * eta)],
        [2.0 * (e1 * e2 + e3 * eta), 1.0 - 2.0 * (e1 * e1 + e3 * e3), 2.0 * (e2 * e3 - e1 * eta)],
        [2.0 * (e1 * e3 - e2 * eta), 2.0 * (e2 * e3 + e1 * eta), 1.0 - 2.0 * (e1 * e1 + e2 * e2)],
    ])


def quaternion_rate_matrix(q: ArrayLike) -> Array:
    """Quaternion rate matrix ``T_q`` with ``q̇ = T_q(q) ν2`` (Fossen 2011 §2.2.2).

    ``q̇ = ½ q ⊗ (0, ω)``, i.e. ``η̇ = -½ εᵀω``, ``ε̇ = ½ (η I + S(ε)) ω``::

        T_q = ½ [[-ε1, -ε2, -ε3],
                 [ η,  -ε3,  ε2],
                 [ ε3,  η,  -ε1],
                 [-ε2,  ε1,  η ]]

    ``qᵀ T_q = 0``: the exact flow keeps ``|q|`` constant.  ``q`` is used as given (not
    normalised), as the dynamics' norm correction needs.

    Args:
        q: Quaternion ``(η, ε1, ε2, ε3)`` (dimensionless).

    Returns:
        The 4x3 matrix ``T_q`` (maps rad/s to 1/s).

    Raises:
        ValueError: If ``q`` is not a finite non-zero 4-vector.

    """
    eta, e1, e2, e3 = _quat(q)
    return 0.5 * np.array([
        [-e1, -e2, -e3],
        [eta, -e3, e2],
        [e3, eta, -e1],
        [-e2, e1, eta],
    ])


def quaternion_from_euler(phi: float, theta: float, psi: float) -> Array:
    """Unit quaternion of the z-y-x Euler angles (Fossen 2011 §2.2).

    ``q = q_z(ψ) ⊗ q_y(θ) ⊗ q_x(φ)`` with ``q_axis(β) = (cos β/2, sin β/2 · axis)``, so that
    ``quaternion_rotation(q) == rotation_zyx(φ, θ, ψ)``; with ``c = cos(·/2)``, ``s = sin(·/2)``::

        η  = cφ cθ cψ + sφ sθ sψ,    ε1 = sφ cθ cψ - cφ sθ sψ,
        ε2 = cφ sθ cψ + sφ cθ sψ,    ε3 = cφ cθ sψ - sφ sθ cψ.

    Args:
        phi: Roll angle ``φ``, rad.
        theta: Pitch angle ``θ``, rad.
        psi: Yaw angle ``ψ``, rad.

    Returns:
        The unit quaternion ``(η, ε1, ε2, ε3)``, shape (4,).

    Raises:
        ValueError: If an angle is not finite.

    """
    f = 0.5 * _scalar('phi', phi, 'rad')
    t = 0.5 * _scalar('theta', theta, 'rad')
    p = 0.5 * _scalar('psi', psi, 'rad')
    cf, sf, ct, st, cp, sp = (math.cos(f), math.sin(f), math.cos(t), math.sin(t),
                              math.cos(p), math.sin(p))
    return np.array([
        cf * ct * cp + sf * st * sp,
        sf * ct * cp - cf * st * sp,
        cf * st * cp + sf * ct * sp,
        cf * ct * sp - sf * st * cp,
    ])


def euler_from_rotation(rotation: ArrayLike) -> tuple[float, float, float]:
    """z-y-x Euler angles of a body-to-world rotation matrix (inverse of ``rotation_zyx``).

    ``θ = atan2(-R31, √(R11² + R21²))``, ``ψ = atan2(R21, R11)`` and, from the second row of
    ``R_z(ψ)ᵀ R = R_y(θ) R_x(φ)``, ``φ = atan2(sψ R13 - cψ R23, cψ R22 - sψ R12)``
    (Fossen 2011 §2.2 gives ``φ = atan2(R32, R33)``, ``θ = -asin(R31)``; the form used here is
    the same away from ``θ = ±π/2`` and stays accurate near it, where ``R32, R33`` carry no
    information).  Ranges: ``θ ∈ [-π/2, π/2]``, ``φ, ψ ∈ (-π, π]``.  At the pitch
    singularity itself (``√(R11² + R21²) < 1e-15``) only ``φ ∓ ψ`` is defined; there
    ``φ = 0`` and ``ψ = atan2(-R12, R22)``.

    Args:
        rotation: 3x3 proper orthogonal matrix (orthonormal to 1e-6).

    Returns:
        ``(phi, theta, psi)``, rad.

    Raises:
        ValueError: If ``rotation`` is not a finite 3x3 rotation matrix.

    """
    r = _array('rotation', rotation, (3, 3), 'dimensionless')
    if (float(np.max(np.abs(r.T @ r - np.eye(3)))) > 1e-6
            or abs(float(np.linalg.det(r)) - 1.0) > 1e-6):
        raise ValueError('rotation must be a proper orthogonal 3x3 matrix (RᵀR = I, det R = 1)')
    c_theta = math.hypot(r[0, 0], r[1, 0])
    theta = math.atan2(-r[2, 0], c_theta)
    if c_theta < 1e-15:
        return 0.0, math.copysign(math.pi / 2, -r[2, 0]), math.atan2(-r[0, 1], r[1, 1])
    psi = math.atan2(r[1, 0], r[0, 0])
    cp, sp = math.cos(psi), math.sin(psi)
    phi = math.atan2(sp * r[0, 2] - cp * r[1, 2], cp * r[1, 1] - sp * r[0, 1])
    return phi, theta, psi


def euler_from_quaternion(q: ArrayLike) -> tuple[float, float, float]:
    """z-y-x Euler angles of a quaternion: ``euler_from_rotation(quaternion_rotation(q))``.

    In closed form (Fossen 2011 §2.2), with the entries ``R_ij`` of ``quaternion_rotation``:
    ``φ = atan2(2(ε2 ε3 + ε1 η), 1 - 2(ε1² + ε2²))``, ``θ = -asin(2(ε1 ε3 - ε2 η))``,
    ``ψ = atan2(2(ε1 ε2 + ε3 η), 1 - 2(ε2² + ε3²))``; same ranges and singular case as
    ``euler_from_rotation``.

    Args:
        q: Quaternion ``(η, ε1, ε2, ε3)`` (dimensionless, normalised first).

    Returns:
        ``(phi, theta, psi)``, rad.

    Raises:
        ValueError: If ``q`` is not a finite non-zero 4-vector.

    """
    return euler_from_rotation(quaternion_rotation(q))


# -- kinetics -----------------------------------------------------------------------------------
def _mass_matrix(m: float, r_g: Array, inertia_cg: Array) -> Array:
    s = skew(r_g)
    out = np.empty((6, 6))
    out[:3, :3] = m * np.eye(3)
    out[:3, 3:] = -m * s
    out[3:, :3] = m * s
    out[3:, 3:] = inertia_cg - m * (s @ s)
    return out


def mass_matrix(m: float, r_g: ArrayLike, inertia_cg: ArrayLike) -> Array:
    """Rigid-body mass matrix ``M_RB`` about the body origin ``O`` (paper eqs. 29, 33).

    Fossen 2011 §3.3::

        M_RB = [[m I,       -m S(r_g)],
                [m S(r_g),   I_o     ]],     I_o = I_cg - m S(r_g)²    (eq. 29)

    (``-S(r_g)² = r_gᵀ r_g I - r_g r_gᵀ``: the parallel-axis theorem.)  ``M_RB`` is symmetric
    positive definite and ``½ νᵀ M_RB ν`` is the kinetic energy (J).

    Args:
        m: Mass, kg (> 0).
        r_g: CG relative to ``O`` in body axes, ``[x_G, y_G, z_G]``, m.
        inertia_cg: 3x3 inertia tensor about the CG in body axes, kg·m² (symmetric positive
            definite; symmetrised to 1e-9 relative).

    Returns:
        The 6x6 matrix, units kg (upper left), kg·m (off-diagonal blocks), kg·m² (lower right).

    Raises:
        ValueError: On a non-positive or non-finite ``m``, a ``r_g`` that is not a finite
            3-vector, or an ``inertia_cg`` that is not symmetric positive definite.

    """
    mm = _mass(m)
    rg = _array('r_g', r_g, (3,), 'm')
    ic = _spd('inertia_cg', inertia_cg, 3, 'kg·m²')
    return _mass_matrix(mm, rg, ic)


def _coriolis(mass: Array, nu: Array) -> Array:
    a = mass[:3, :3] @ nu[:3] + mass[:3, 3:] @ nu[3:]
    b = mass[3:, :3] @ nu[:3] + mass[3:, 3:] @ nu[3:]
    sa = skew(a)
    out = np.zeros((6, 6))
    out[:3, 3:] = -sa
    out[3:, :3] = -sa
    out[3:, 3:] = -skew(b)
    return out


def _coriolis_times_nu(mass: Array, nu: Array) -> Array:
    """``C(ν) ν`` of ``coriolis_matrix`` by cross products: ``[ω × a, v × a + ω × b]``."""
    v, w = nu[:3], nu[3:]
    a = mass[:3, :3] @ v + mass[:3, 3:] @ w
    b = mass[3:, :3] @ v + mass[3:, 3:] @ w
    out = np.empty(6)
    out[:3] = _cross(w, a)
    out[3:] = _cross(v, a) + _cross(w, b)
    return out


def coriolis_matrix(M: ArrayLike, nu: ArrayLike) -> Array:  # noqa: N803 (Fossen's name)
    """Coriolis-centripetal matrix ``C(ν)`` from a mass matrix (Fossen 2011 Thm. 3.2, eq. 3.46).

    With ``M = [[M11, M12], [M21, M22]]`` (3x3 blocks) and ``ν = [ν1, ν2]``::

        C(ν) = [[0,                    -S(M11 ν1 + M12 ν2)],
                [-S(M11 ν1 + M12 ν2),  -S(M21 ν1 + M22 ν2)]]

    the skew-symmetric parametrisation ``C = -Cᵀ``, hence ``νᵀ C(ν) ν = 0`` (the Coriolis
    and centripetal forces do no work).  For ``M = M_RB`` it is ``C_RB(ν)`` of paper eq. (33):
    with ``v = ν1``, ``ω = ν2``, ``C_RB ν = [ω × a, v × a + ω × b]`` where
    ``a = m(v + ω × r_g)``, ``b = m r_g × v + I_o ω``, which by the Jacobi identity equals the
    Newton-Euler terms ``[m(ω × v + ω × (ω × r_g)), ω × (I_o ω) + m r_g × (ω × v)]``.

    Args:
        M: 6x6 symmetric positive definite mass matrix (``M_RB``, possibly plus added
            mass), SI units as ``mass_matrix``.
        nu: ``[u, v, w, p, q, r]``, m/s and rad/s, body frame.

    Returns:
        The 6x6 matrix ``C(ν)`` (``C(ν) ν`` in N and N·m).

    Raises:
        ValueError: If ``M`` is not a finite symmetric positive definite 6x6 matrix or
            ``nu`` not a finite 6-vector.

    """
    mm = _spd('M', M, 6, 'SI')
    n = _array('nu', nu, (6,), 'm/s, rad/s')
    return _coriolis(mm, n)


def rigid_body_forces(m: float, r_g: ArrayLike, inertia_cg: ArrayLike, nu: ArrayLike,
                      nu_dot: ArrayLike) -> Array:
    """Generalised force ``τ = M_RB ν̇ + C_RB(ν) ν`` that the motion requires (eqs. 32-33).

    Paper eq. (33); Fossen 2011 §3.3: the external force and moment about ``O``, in body
    axes, needed for the body to have velocity ``ν`` and acceleration ``ν̇``.

    Args:
        m: Mass, kg (> 0).
        r_g: CG relative to ``O`` in body axes, m.
        inertia_cg: 3x3 inertia tensor about the CG in body axes, kg·m².
        nu: ``[u, v, w, p, q, r]``, m/s and rad/s, body frame.
        nu_dot: ``d ν/dt`` (body-frame components), m/s² and rad/s².

    Returns:
        ``τ = [X, Y, Z, K, M, N]``, N and N·m.

    Raises:
        ValueError: On invalid arguments (see ``mass_matrix``) or ``nu``/``nu_dot`` not
            finite 6-vectors.

    """
    mrb = mass_matrix(m, r_g, inertia_cg)
    n = _array('nu', nu, (6,), 'm/s, rad/s')
    nd = _array('nu_dot', nu_dot, (6,), 'm/s², rad/s²')
    return mrb @ nd + _coriolis_times_nu(mrb, n)


def rigid_body_forces_components(m: float, r_g: ArrayLike, inertia_cg: ArrayLike,
                                 nu: ArrayLike, nu_dot: ArrayLike) -> Array:
    """The component form of paper eq. (32), corrected and with products of inertia.

    Same quantity as ``rigid_body_forces``, written out term by term (Fossen 1994 ch. 2; Fossen
    2011 §3.3).  With ``I_x, I_y, I_z, I_xy, I_xz, I_yz`` the moments and products of inertia
    about ``O`` (``I_o`` of eq. 29 in components: ``I_x = I_x,CG + m(y_G² + z_G²)``,
    ``I_xy = I_xy,CG + m x_G y_G``, ..., tensor entries ``-I_xy``, ... as in eq. 26)::

        X = m[u̇ - v r + w q - x_G(q² + r²) + y_G(p q - ṙ) + z_G(p r + q̇)]
        Y = m[v̇ - w p + u r - y_G(r² + p²) + z_G(q r - ṗ) + x_G(q p + ṙ)]
        Z = m[ẇ - u q + v p - z_G(p² + q²) + x_G(r p - q̇) + y_G(r q + ṗ)]
        K = I_x ṗ + (I_z - I_y) q r - (ṙ + p q) I_xz + (r² - q²) I_yz + (p r - q̇) I_xy
            + m[y_G(ẇ - u q + v p) - z_G(v̇ - w p + u r)]
        M = I_y q̇ + (I_x - I_z) r p - (ṗ + q r) I_xy + (p² - r²) I_xz + (q p - ṙ) I_yz
            + m[z_G(u̇ - v r + w q) - x_G(ẇ - u q + v p)]
        N = I_z ṙ + (I_y - I_x) p q - (q̇ + r p) I_yz + (q² - p²) I_xy + (r q - ṗ) I_xz
            + m[x_G(v̇ - w p + u r) - y_G(u̇ - v r + w q)]

    The paper's eq. (32) prints ``(I_x - I_y) q r`` and ``y_G(v̇ - u q + v p)`` in ``K``, and
    ``x_G(ẇ - u q + u r)`` in ``M``; the lines above (docs/design_notes.md §5) are the correct ones.

    Args:
        m: Mass, kg (> 0).
        r_g: CG relative to ``O`` in body axes, m.
        inertia_cg: 3x3 inertia tensor about the CG in body axes, kg·m².
        nu: ``[u, v, w, p, q, r]``, m/s and rad/s, body frame.
        nu_dot: ``d ν/dt`` (body-frame components), m/s² and rad/s².

    Returns:
        ``τ = [X, Y, Z, K, M, N]``, N and N·m.

    Raises:
        ValueError: On invalid arguments, as ``rigid_body_forces``.

    """
    mm = _mass(m)
    xg, yg, zg = _array('r_g', r_g, (3,), 'm')
    ic = _spd('inertia_cg', inertia_cg, 3, 'kg·m²')
    u, v, w, p, q, r = _array('nu', nu, (6,), 'm/s, rad/s')
    ud, vd, wd, pd, qd, rd = _array('nu_dot', nu_dot, (6,), 'm/s², rad/s²')
    # moments and products of inertia about O (parallel-axis theorem in components)
    ix = ic[0, 0] + mm * (yg * yg + zg * zg)
    iy = ic[1, 1] + mm * (zg * zg + xg * xg)
    iz = ic[2, 2] + mm * (xg * xg + yg * yg)
    ixy = -ic[0, 1] + mm * xg * yg
    ixz = -ic[0, 2] + mm * xg * zg
    iyz = -ic[1, 2] + mm * yg * zg
    fx = mm * (ud - v * r + w * q - xg * (q * q + r * r) + yg * (p * q - rd) + zg * (p * r + qd))
    fy = mm * (vd - w * p + u * r - yg * (r * r + p * p) + zg * (q * r - pd) + xg * (q * p + rd))
    fz = mm * (wd - u * q + v * p - zg * (p * p + q * q) + xg * (r * p - qd) + yg * (r * q + pd))
    k = (ix * pd + (iz - iy) * q * r - (rd + p * q) * ixz + (r * r - q * q) * iyz
         + (p * r - qd) * ixy + mm * (yg * (wd - u * q + v * p) - zg * (vd - w * p + u * r)))
    mp = (iy * qd + (ix - iz) * r * p - (pd + q * r) * ixy + (p * p - r * r) * ixz
          + (q * p - rd) * iyz + mm * (zg * (ud - v * r + w * q) - xg * (wd - u * q + v * p)))
    n = (iz * rd + (iy - ix) * p * q - (qd + r * p) * iyz + (q * q - p * p) * ixy
         + (r * q - pd) * ixz + mm * (xg * (vd - w * p + u * r) - yg * (ud - v * r + w * q)))
    return np.array([fx, fy, fz, k, mp, n])


# -- dynamics -----------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class RigidBodyParams:
    """Validated rigid-body parameters with the mass matrix and its inverse precomputed.

    Attributes:
        m: Mass, kg (> 0).
        r_g: CG relative to the body origin in body axes, m, shape (3,).
        inertia_cg: Inertia tensor about the CG in body axes, kg·m², shape (3, 3), symmetric
            positive definite.
        quaternion_gain: Gain ``λ`` of the quaternion norm correction of
            ``rigid_body_dynamics_quat``, 1/s (>= 0; default 1).
        mass: ``M_RB`` (6x6, read-only; computed).
        mass_inv: ``M_RB⁻¹`` (6x6, read-only; computed).

    Passing one of these to the dynamics functions avoids re-validating a dict on every call.

    """

    m: float
    r_g: Any
    inertia_cg: Any
    quaternion_gain: float = 1.0
    mass: Array = field(init=False, repr=False)
    mass_inv: Array = field(init=False, repr=False)

    def __post_init__(self) -> None:
        m = _mass(self.m)
        rg = _array('r_g', self.r_g, (3,), 'm')
        ic = _spd('inertia_cg', self.inertia_cg, 3, 'kg·m²')
        gain = _scalar('quaternion_gain', self.quaternion_gain, '1/s')
        if gain < 0.0:
            raise ValueError(f'quaternion_gain must be >= 0 1/s, got {self.quaternion_gain!r}')
        mass = _mass_matrix(m, rg, ic)
        mass_inv = np.linalg.inv(mass)
        mass_inv = 0.5 * (mass_inv + mass_inv.T)
        for name, value in (('m', m), ('r_g', rg), ('inertia_cg', ic), ('quaternion_gain', gain),
                            ('mass', mass), ('mass_inv', mass_inv)):
            if isinstance(value, np.ndarray):
                value.setflags(write=False)
            object.__setattr__(self, name, value)


def _params(params: Any) -> RigidBodyParams:
    if isinstance(params, RigidBodyParams):
        return params
    if isinstance(params, Mapping):
        missing = [k for k in ('m', 'r_g', 'inertia_cg') if k not in params]
        if missing:
            raise ValueError(f'params is missing {missing} (needs m, r_g, inertia_cg)')
        return RigidBodyParams(params['m'], params['r_g'], params['inertia_cg'],
                               params.get('quaternion_gain', 1.0))
    raise ValueError(
        f'params must be a RigidBodyParams or a mapping with m, r_g, inertia_cg, got '
        f'{type(params).__name__}'
    )


def _nu_dot(p: RigidBodyParams, nu: Array, tau: Array) -> Array:
    """``ν̇ = M⁻¹ (τ - C(ν) ν)`` (paper eq. 33 solved for the acceleration)."""
    return p.mass_inv @ (tau - _coriolis_times_nu(p.mass, nu))


def _input(u: Any) -> Array:
    if u is None:
        return np.zeros(6)
    return _array('u', u, (6,), 'N, N·m')


def rigid_body_dynamics(t: float, x: ArrayLike, u: ArrayLike | None, params: Any) -> Array:
    """State derivative of the 6-DOF rigid body with Euler angles (paper eqs. 18, 33).

    ``η̇ = J(η) ν`` (eq. 18: ``η̇1 = J1(η2) ν1``, ``η̇2 = J2(η2) ν2``) and
    ``ν̇ = M_RB⁻¹ (τ - C_RB(ν) ν)`` (eq. 33; Fossen 2011 §3.3).

    Args:
        t: Time, s (unused: the body is autonomous; kept for the ``f(t, x, u, params)`` form).
        x: State ``[x, y, z, φ, θ, ψ, u, v, w, p, q, r]`` (12): world position (m), Euler
            angles (rad), body velocity (m/s, rad/s).
        u: Input ``τ = [X, Y, Z, K, M, N]`` (6) in body axes about the body origin, N and N·m;
            ``None`` means torque-free.
        params: ``RigidBodyParams`` or a mapping with ``m`` (kg), ``r_g`` (m), ``inertia_cg``
            (kg·m²).

    Returns:
        ``dx/dt`` (12): m/s, rad/s, m/s², rad/s².

    Raises:
        ValueError: On a state or input of the wrong shape or not finite, invalid ``params``,
            or a pitch angle at the singularity ``|cos θ| < 1e-6`` (use
            ``rigid_body_dynamics_quat`` for such attitudes).

    """
    del t
    p = _params(params)
    s = _array('x', x, (12,), 'm, rad, m/s, rad/s')
    tau = _input(u)
    nu = s[6:]
    out = np.empty(12)
    out[:3] = rotation_zyx(s[3], s[4], s[5]) @ nu[:3]
    out[3:6] = euler_rate_matrix(s[3], s[4]) @ nu[3:]
    out[6:] = _nu_dot(p, nu, tau)
    return out


def rigid_body_dynamics_quat(t: float, x: ArrayLike, u: ArrayLike | None, params: Any) -> Array:
    """State derivative of the 6-DOF rigid body with a unit quaternion (paper eqs. 19-21, 33).

    ``ṗ = E1(q) ν1`` (eq. 20), ``q̇ = T_q(q) ν2 + (λ/2)(1 - qᵀq) q`` and
    ``ν̇ = M_RB⁻¹ (τ - C_RB(ν) ν)`` (eq. 33).  The second term of ``q̇`` is the standard norm
    correction (Fossen 2011 §2.2.2): since ``qᵀ T_q = 0`` it gives
    ``d(qᵀq)/dt = λ (1 - qᵀq) qᵀq``, which pulls the norm back to 1 at the rate ``λ``
    (``params.quaternion_gain``, 1/s; default 1) without changing the rotation, so an
    integrator's truncation error does not accumulate in the norm.  Keep ``λ h`` well below
    the integrator's stability limit (``h`` the step).  Callers may in addition re-normalise
    ``q`` between steps with ``normalize_quaternion``; ``E1`` is evaluated from the
    normalised ``q`` either way.  No attitude singularity.

    Args:
        t: Time, s (unused; kept for the ``f(t, x, u, params)`` form).
        x: State ``[x, y, z, η, ε1, ε2, ε3, u, v, w, p, q, r]`` (13): world position (m),
            quaternion body-to-world (dimensionless), body velocity (m/s, rad/s).
        u: Input ``τ = [X, Y, Z, K, M, N]`` (6), N and N·m; ``None`` means torque-free.
        params: ``RigidBodyParams`` or a mapping with ``m``, ``r_g``, ``inertia_cg`` and
            optionally ``quaternion_gain``.

    Returns:
        ``dx/dt`` (13): m/s, 1/s, m/s², rad/s².

    Raises:
        ValueError: On a state or input of the wrong shape or not finite, a zero quaternion,
            or invalid ``params``.

    """
    del t
    p = _params(params)
    s = _array('x', x, (13,), 'm, 1, m/s, rad/s')
    tau = _input(u)
    q = s[3:7]
    nu = s[7:]
    nq = float(q @ q)
    if nq < 1e-24:
        raise ValueError('x[3:7] must be a non-zero quaternion (eta, eps1, eps2, eps3)')
    out = np.empty(13)
    out[:3] = quaternion_rotation(q) @ nu[:3]
    out[3:7] = quaternion_rate_matrix(q) @ nu[3:] + 0.5 * p.quaternion_gain * (1.0 - nq) * q
    out[7:] = _nu_dot(p, nu, tau)
    return out
