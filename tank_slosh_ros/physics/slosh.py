"""Dynamic slosh: the liquid's force and moment on a moving, rolling and pitching tank.

Frames and units: SI throughout.  Tank frame by REP 103: x forward along the tank axis, y
lateral (+left), z up; a compartment's section centre is its origin for the lateral (roll-plane)
model and its mid-length section centre for the longitudinal (pitch-plane) model.  The input is
the *specific force* ``f = a - g_vec`` at that origin in tank-frame components (what a
tank-mounted accelerometer reads by REP 145: ``(0, 0, +9.81)`` m/s² at rest), the tank's angular
rate ``ω = (p, q, r)`` (rad/s) and angular acceleration ``ω̇`` (rad/s²) in tank-frame components.
Forces are those of the liquid **on the tank** (N; ``F_z = -m g`` at rest); moments are about the
stated point, positive by the right-hand rule (N·m).

The model (docs/design_notes.md §4, one way that meets all its requirements)
-------------------------------------------------------------------------------
Per compartment and per plane, the liquid of mass ``m`` is a fixed mass ``m_0`` at the point
``r_0`` rigidly attached to the tank plus a sloshing mass ``m_1 = m - m_0`` (the "bob") that slides
without friction along a path ``P(θ)`` in the plane, with the kinetic energy
``½ m_1 J(θ) θ̇²`` (below; ``J = |P'|²`` would be a point mass); ``θ`` is the free-surface
angle of the sloshing part (the specific force direction ``(sin θ, cos θ)`` for which the bob
is in equilibrium).  The path is the **quasi-static C.G. locus** ``c(θ)`` of the liquid
(``sections.Section.liquid_region``), scaled by ``m/m_1`` about ``r_0``::

    P(θ) = r_0 + (m/m_1) (c(θ) - r_0),        so   m_0 r_0 + m_1 P(θ) = m c(θ)   for every θ.

Properties that follow (naval architecture's curve of centres of buoyancy: Bouguer's metacentric
radius; e.g. Rawson & Tupper, *Basic Ship Theory*, 5th ed., 2001, ch. 4):

- ``c'(θ)`` is parallel to the free surface, hence ``f · P'(θ) = 0`` exactly at ``θ = atan2(f_y,
  f_z)``: a steady specific force holds the bob at rest exactly where the two masses reproduce
  the exact quasi-static C.G., at any angle (0-180°).
- ``|c'(θ)| = w³/(12 A)`` (free-surface width ``w``, liquid area ``A``), so the path's radius of
  curvature at rest is ``ℓ = (m/m_1) w³/(12A)`` and the small free oscillation has
  ``ω² = g/ℓ``.  Choosing ``m_1/m = (w³/12A) ω_1²/g`` with the FEM first-mode frequency ``ω_1``
  (``modes.sloshing_frequencies``; the same as ``modes.locus_sloshing_mass_fraction``) gives the
  exact linear frequency.  By the modal sum rule this ``m_1`` is ``Σ m_n l_n / l_1``: 1.5 % above
  Abramson's ``m_1`` for a rectangle (``π⁴/96``), 1 % above for a half-full circle.
- The small-amplitude motion is a pendulum of length ``ℓ = g/ω_1²`` hinged at the path's centre of
  curvature ``r_0 + (m/m_1)(M - r_0)`` (``M`` the metacentre, ``c(0) + (0, w³/12A)``).  Where the
  fixed mass sits is a free choice that keeps all of the above; we place it (option
  ``hinge='fem'``, the default) so that this hinge is the FEM's mode-1 hinge height
  ``z_h = -W_1/(λ_1 Y_1)`` (``modes.mechanical_analogy``)::

      r_0 = (y_G,  (M_z - μ z_h) / (1 - μ)),      μ = m_1/m,

  which makes the linear model *identical* to the FEM's mechanical analogy: same ``m_0``, ``m_1``,
  pendulum length and hinge, hence the same lateral force **and roll moment** of mode 1 and the
  same roll excitation (reciprocity).  ``hinge='centre'`` puts ``m_0`` at the section centre
  instead (``r_0 = 0``: the model of docs/design_notes.md §4); its effective hinge is then
  ``(m/m_1) M_z``, 0.16 m above the FEM hinge for the half-full 2.4 m x 1.8 m ellipse.  Both are
  the same for a circle, where the hinge is the centre exactly (wall pressure acts through it): for
  circles ``z_h = 0`` is used exactly and the path is the circle ``|P| = g/ω_1²`` about the centre,
  the linear pendulum of docs/design_notes.md §4.  ``r_0`` is kept inside the section's height.
- Kinetic energy ``½ m_1 J(θ) θ̇²`` with ``J(θ) = |P'(θ)| / λ_1(θ)`` (lateral model): about
  the liquid at rest under a steady specific force ``f`` at the angle ``θ`` (a steady turn),
  linear potential-flow theory is the sloshing eigenproblem of the liquid under the *tilted*
  surface with gravity ``|f|``, ``ω² = |f| λ_1(θ)``, ``λ_1(θ)`` the FEM first-mode eigenvalue of
  the section turned by ``θ`` (``modes.mechanical_analogy``; Abramson 1966 ch. 2, Ibrahim 2005
  ch. 2).  Linearising the model there gives ``ω² = |f| |P'(θ)|/J``, hence this ``J``.  A point
  mass (``J = |P'|²``) would give ``ω² = |f|/|P'(θ)| ∝ w(θ)⁻³`` while the FEM gives about
  ``w⁻¹·⁶`` for the 2.4 m x 1.8 m ellipse: 6.4 % too fast at 30° (half full), 22 % at 90°, and
  the 0-3 s miss of the CFD comparison (``tools/cfd/README.md``).  ``J(0) = |P'(0)|² = ℓ²``
  (``λ_1(0) = 1/ℓ``): the linear frequency and the equilibria are unchanged; for a circle
  ``λ_1`` does not depend on the tilt and ``|P'| = ℓ``, so ``J = ℓ²`` exactly (the point-mass
  pendulum).  ``J - |P'|²`` is kinetic energy of the liquid's motion about its C.G.: it carries
  no momentum.  ``λ_1(θ)`` is tabulated every 10° (FEM, ``_inertia_ratio``; ``λ(-θ) = λ(θ)``
  for mirror-symmetric sections) and stored as ``I = J/|P'|²`` on the path's spline.  The
  longitudinal model keeps ``J = |P'|²``.
- Large amplitude stays physical because the locus exists at every angle, including free
  surfaces beyond 90° and surfaces that cut the tank top; for a circle the path is the exact
  nonlinear pendulum (softening: 6.8 % lower frequency at 60°).  For the 2.4 m x 1.8 m ellipse,
  half full, the free oscillation at 60° is 4.7 % slower than the linear one (it was 3.6 %
  faster with a point mass: the elliptical track's curvature radius shrinks with angle).  The
  nonlinearity is that of the quasi-static geometry and the tilted liquid's linear modes; wave
  steepening and breaking are not in it.

Equation of motion (derivation)
-------------------------------
Plane coordinates ``(u, z)`` (``u = y`` laterally, ``u = x`` longitudinally) and the in-plane
rotation ``Ω`` of the tank (``Ω = p`` about +x laterally; ``Ω = -q`` longitudinally, because
``e_y x (x, 0, z) = (z, 0, -x)`` is ``-J`` below).  With ``J(u, z) = (-z, u)`` (``ω x r`` per
unit rate), the bob's inertial acceleration for a tank origin acceleration ``a_O`` is (rotating
frame kinematics; e.g. Greenwood, *Principles of Dynamics*, 2nd ed., 1988, sec. 2.3)::

    a_1 = a_O + Ω̇ J P  - Ω² P  + 2 Ω θ̇ J P'  + P' θ̈ + P'' θ̇²
              (Euler)  (centripetal) (Coriolis)   (relative)

Lagrange's equation for ``θ`` (Greenwood 1988, ch. 6) with the bob's kinetic energy in the
inertial frame, the internal part ``½ m_1 ΔJ θ̇²`` (``ΔJ = J - |P'|²``, tank-relative rate) and
the potential of ``m_1 g_vec``: the path's normal reaction does no work, and the Coriolis term
is normal to the path (``P'·J P' = 0``).  With ``f = a_O - g_vec`` and the damping per unit of
``J``::

    θ̈ = [ -P'·f  - Ω̇ (P × P')  + Ω² (P'·P)  - ½ J' θ̇² ] / J
         - (2 ζ ω_1 + κ |θ̇ - Ω|) (θ̇ - Ω),

``A × B = A_u B_z - A_z B_u`` (for ``J = |P'|²``, ``½ J' = P'·P''``).  ``θ̈`` is **affine in
Ω̇**: ``θ̈ = α + β Ω̇`` with ``β = -(P × P')/J`` (``lateral_acceleration_terms``), so a vehicle
model can solve the coupled roll and slosh accelerations in closed form.  Undamped and with
constant ``f`` and ``Ω = 0`` the energy ``½ m_1 J θ̇² + m_1 f·P`` is conserved exactly.  For a circle
(``P × P' = -ℓ²``, ``P·P' = 0``) pure roll about the centre with gravity only gives
``θ̈ = Ω̇``: the bob keeps its inertial orientation, no slosh is excited.

Damping
-------
The damping acts on ``θ̇ - Ω``, the free surface's angular rate relative to inertial space, so a
tank turning at constant rate with its free surface level is not damped (the circle stays
exactly unexcited).  Two parameters:

- ``damping_ratio`` ``ζ`` (linear viscous): default ``DEFAULT_DAMPING_RATIO``.
- ``quadratic_damping`` ``κ`` (1/rad, drag-like, ``κ|ψ̇|ψ̇``): an amplitude-dependent loss for
  wave run-up and breaking at large amplitude; the equivalent linear ratio at angular amplitude
  ``Θ`` is ``ζ + 4κΘ/(3π)``.  Default ``DEFAULT_QUADRATIC_DAMPING``.

See those constants for their values and sources.  The damping force is dissipation inside the
liquid (breaking, internal shear): its force reaches the tank (momentum balance), but its moment
about the origin is not transmitted — it goes into the liquid's internal swirl, which the two
masses do not carry.  The moment on the tank is therefore that of the path's normal reaction
(pressure), which keeps the exact zero moment of the circle at any damping.

Wrench
------
Momentum balance of the two masses: ``F = -m_0 (f + Ω̇ J r_0 - Ω² r_0) - m_1 (a_1 - g_vec)``
(at rest ``F = -m f``, ``F_z = -m g``), and, about the origin,
``M = -m_0 (r_0 × f + Ω̇ |r_0|²) - (P × n̂) N - (P × t̂) T`` with ``N = m_1 n̂·(a_1 - g_vec)``
and the path's tangential force ``T = -m_1 (ΔJ θ̈ + ½ ΔJ' θ̇²)/|P'|`` that balances the
internal kinetic energy (``t̂ = P'/|P'|``; zero for a point mass and for a circle).  The point
masses carry no rotational inertia of their own: the liquid's own roll/pitch inertia beyond them
(the Stokes-Joukowski potential; zero for a circle) is not modelled.

Longitudinal model (braking and accelerating)
---------------------------------------------
The same model in the x-z plane of one compartment of length ``L_c`` with flat end walls:

- The locus is the **exact** quasi-static C.G. of the prismatic compartment under a plane free
  surface perpendicular to ``(f_x, f_z)``, including the surface reaching the end walls, bottom
  or top: the liquid volume ``∫∫ w(z) ℓ(z) dz`` (``w(z)`` the section's chord at height ``z``,
  ``ℓ`` the wetted length) is evaluated exactly from the section's cumulative area and first and
  second moments below a horizontal line (tabulated by Hermite splines), and the surface offset
  is found by bisection.  Hence a steady braking force gives the exact quasi-static load shift.
- Its radius of curvature at rest is the exact longitudinal metacentric radius
  ``ρ_x = L_c² w/(12 A)``; ``m_1/m = ρ_x ω_x²/g`` with ``ω_x`` from the mean-depth rule
  (``modes.longitudinal_frequency``: rectangle of length ``L_c`` at the mean depth ``h = A/w``,
  within 0.4 % of the exact prism modes for a circle up to half depth).  This ``m_1`` is
  ``π⁴/96 = 1.0147`` times Abramson's rectangular-tank sloshing mass at the mean depth
  (``8 tanh(πh/L)/(π³ h/L)``; Abramson 1966, sec. 6.2).
- Hinge (``hinge='fem'``): the rectangular tank's with base pressure at the mean depth,
  ``z_h = z_b + h [1 - (cosh kh - 2)/(kh sinh kh)]``, ``k = π/L_c`` (Housner 1963; Abramson 1966
  ch. 6), with the equivalent rectangle's bottom ``z_b = z_G - h/2`` so that the C.G. at rest
  is the true one.  This part is an approximation: the true section is not a rectangle.

Lateral and longitudinal slosh are superposed independently (``tank_wrench``): the cross terms of
second order (a surface tilted both ways at once) are dropped.

References: Abramson, H. N. (ed.), *The Dynamic Behavior of Liquids in Moving Containers*,
NASA SP-106, 1966.  Dodge, F. T., *The New "Dynamic Behavior of Liquids in Moving Containers"*,
SwRI, 2000.  Ibrahim, R. A., *Liquid Sloshing Dynamics*, Cambridge UP, 2005.  Housner, G. W.,
"The dynamic behavior of water tanks", Bull. Seismol. Soc. Am. 53(2), 1963.  Faltinsen, O. M. &
Timokha, A. N., *Sloshing*, Cambridge UP, 2009.

scipy and ``modes`` (the FEM: scikit-fem, triangle) are imported by the functions that
build a model, not here: a process whose models come from ``model_cache`` (the node, a
replay) never imports them (issue 15).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from tank_slosh_ros.physics import _kernels
from tank_slosh_ros.physics._checks import check_positive
from tank_slosh_ros.physics.sections import G0, Polygon, Section
from tank_slosh_ros.physics.tank import Tank

__all__ = [
    'DEFAULT_DAMPING_RATIO',
    'DEFAULT_QUADRATIC_DAMPING',
    'CompartmentSlosh',
    'LateralSlosh',
    'LongitudinalSlosh',
    'TankSlosh',
    'lateral_acceleration_terms',
    'lateral_centroid',
    'lateral_derivatives',
    'lateral_energy',
    'lateral_response',
    'lateral_rhs',
    'lateral_wrench',
    'longitudinal_centroid',
    'longitudinal_derivatives',
    'longitudinal_wrench',
    'specific_force_at',
    'tank_derivatives',
    'tank_equilibrium',
    'tank_wrench',
]

DEFAULT_DAMPING_RATIO = 0.02
"""Default linear damping ratio ``ζ`` of the first sloshing mode (dimensionless): 0.02.

Baffle-free tank.  Laminar boundary-layer theory gives far less for water in a metre-size
smooth tank (``ζ = O(Ga^{-1/2}) ≈ 5e-4``, ``Ga = √g R^{3/2}/ν``, R = 1.2 m; Case & Parkinson
1957, Miles 1967; Abramson 1966 ch. 4; Ibrahim 2005 ch. 4); that is the small-amplitude floor.
The lane-change CFD (``test/test_slosh_cfd.py``, ``tools/cfd/README.md``: interFoam, 2.4 m x
1.8 m ellipse, fills 0.3/0.5/0.7, 0.3 g) is large-amplitude and cannot separate ``ζ`` from
``κ``: with the point-mass kinetic energy every ``ζ`` from 0.005 to 0.02 with ``κ`` = 0.5-0.55
fitted it equally well (worst-fill 0-3 s RMS-error ratio 0.202-0.204); with the tilted
liquid's (module docstring) and ``κ`` = 0.5, ``ζ`` = 0.005 and 0.02 pass all three limits,
0.05 just misses (0.200 at fill 0.3) and 0.1 fails (``tools/cfd/README.md``).
0.02, the value before the fit, is kept, so the vehicle models' small-amplitude behaviour is
unchanged; it stands for the wall, contact-line and surface losses that the laminar estimate
leaves out."""

DEFAULT_QUADRATIC_DAMPING = 0.5
"""Default quadratic (amplitude-dependent) damping ``κ``, 1/rad (module docstring): 0.5.

Fitted to the interFoam lane-change runs (``tools/cfd/README.md``) together with
``DEFAULT_DAMPING_RATIO``.  It is the energy lost to wave run-up, breaking and impacts on the
tank roof, which grows with amplitude and is absent from laminar theory (Abramson 1966 ch. 4
and Ibrahim 2005 ch. 4 treat small-amplitude, viscous damping only).  The equivalent linear
ratio ``ζ + 4κΘ/(3π)`` is 0.04 at an amplitude ``Θ`` of 6° and 0.13 at 30°.  The CFD's own
free decay after the pulse (log decrement of ``F_y``) gives 0.04 at fill 0.3 and 0.14 at
fill 0.5, where the surface swings through 30-45° and hits the roof.  With ``κ`` = 0 no
``ζ`` in 0-0.2 does as well: at ``ζ`` = 0.02 the peak force is 8-19 % too high and the 0-8 s
RMS error is 0.95-1.04 times the quasi-static model's.  The value was chosen with the
point-mass kinetic energy (``J = |P'|²``), where the best pair still left fills 0.3 and 0.5
at 0-3 s RMS-error ratios of 0.204 and 0.202 (limit 0.20); it is kept unchanged with the
tilted liquid's ``J``, which alone brings them to 0.181, 0.189 and 0.168 (fill 0.7), and any
``κ`` of 0.3, 0.4, 0.5 or 0.6 passes all three limits at every fill (the README there)."""

HingeOption = Literal['fem', 'centre']

_PATH_NODES = 1024
"""Nodes of the periodic quintic spline of a path over the full circle of angles (smooth walls).

Ellipses, circles and modified ovals: sum-rule error below 1e-8 of the width."""

_PATH_NODES_CORNERS = 4096
"""Nodes for sections with corners (``Rectangle``, ``Polygon``): where a free-surface end passes
a corner the locus curvature has a kink, and the spline error there falls only as ``h³``
(about 1e-7 of the width at mid fills, 5e-6 at 5 % fill)."""

_SLICE_NODES = 256
"""Nodes (in the height angle φ) of the section's cumulative area tables for the longitudinal
locus."""

_SOLVER_RTOL = 1e-9
_SOLVER_ATOL = 1e-11


# ---------------------------------------------------------------------------------------------
# The path: a periodic curve tabulated once, evaluated in ~1 µs
# ---------------------------------------------------------------------------------------------
class _PeriodicCurve:
    """A closed curve ``(u(θ), z(θ))``, θ in rad, as a periodic quintic interpolating spline.

    Built from samples at ``θ_i = -π + 2π i / n``, with a third periodic function of θ, the
    kinetic-energy ratio ``I(θ)`` (module docstring; 1 when not given).  Each interval stores
    the Taylor coefficients of the three about its midpoint, so that a scalar evaluation of the
    point and its first two derivatives is a dozen plain-float Horner steps (no numpy call).
    The spline is C⁴; its derivatives are the exact derivatives of the interpolant, so a model
    built on it conserves energy exactly in continuous time.
    """

    __slots__ = ('_coef', '_h', '_inv_h', '_n', '_table')

    def __init__(self, u: np.ndarray, z: np.ndarray, inertia: np.ndarray | None = None) -> None:
        n = len(u)
        self._n = n
        self._h = 2.0 * math.pi / n
        self._inv_h = 1.0 / self._h
        nodes = -math.pi + self._h * np.arange(n + 1)
        mids = nodes[:-1] + 0.5 * self._h
        coef = np.zeros((n, 3, 6))
        coef[:, 2, 0] = 1.0  # inertia ratio I(θ) = 1: the point mass
        comps = (u, z) if inertia is None else (u, z, inertia)
        import scipy.interpolate

        for k, comp in enumerate(comps):
            spl = scipy.interpolate.make_interp_spline(
                nodes, np.append(comp, comp[0]), k=5, bc_type='periodic'
            )
            for j in range(6):
                coef[:, k, j] = spl(mids, nu=j) / math.factorial(j)
        self._coef = coef
        self._table = np.ascontiguousarray(coef[None])  # (1, n, 3, 6) for _kernels

    def eval(self, theta: float) -> tuple[float, float, float, float, float, float]:
        """``(u, z, u', z', u'', z'')`` at ``theta`` (rad); m, m/rad, m/rad².

        The Horner evaluation is ``_kernels.path_eval`` (one implementation for Python and the
        compiled model).
        """
        return _kernels.path_eval(self._table, 0, float(theta))

    def inertia(self, theta: float) -> tuple[float, float]:
        """Kinetic-energy ratio ``I(θ) = J/|P'|²`` and ``dI/dθ`` (1/rad) at ``theta`` (rad)."""
        return _kernels.path_inertia(self._table, 0, float(theta))

    def eval_array(self, theta: np.ndarray) -> np.ndarray:
        """Vectorised ``eval``: shape ``theta.shape + (3, 2)`` (derivative order, component)."""
        th = np.asarray(theta, dtype=float)
        s = (th + math.pi) * self._inv_h
        fi = np.floor(s)
        x = ((s - fi - 0.5) * self._h)[..., None]
        c = self._coef[fi.astype(np.int64) % self._n, :2]  # (..., 2, 6)
        out = np.empty((*th.shape, 3, 2))
        out[..., 0, :] = _horner(c, x)
        d1 = c[..., 1:] * np.arange(1, 6)
        out[..., 1, :] = _horner(d1, x)
        d2 = c[..., 2:] * (np.arange(2, 6) * np.arange(1, 5))
        out[..., 2, :] = _horner(d2, x)
        return out


def _horner(c: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``Σ_j c[..., j] x^j`` over the last axis of ``c``; ``x`` broadcasts against ``c[..., 0]``."""
    acc = c[..., -1].copy()
    for j in range(c.shape[-1] - 2, -1, -1):
        acc = acc * x + c[..., j]
    return acc


def _grid(n: int = _PATH_NODES) -> np.ndarray:
    """Path nodes ``θ_i = -π + 2π i/n`` (rad)."""
    return -math.pi + 2.0 * math.pi * np.arange(n) / n


# ---------------------------------------------------------------------------------------------
# Parameters
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class _PlanarSlosh:
    """Fixed mass plus sloshing mass on a scaled C.G.-locus path, in one plane ``(u, z)``.

    Attributes:
        fill: Volume fraction in [0, 1].
        length: Compartment length the masses are for, m.
        density: Liquid density, kg/m³.
        mass: Liquid mass ``m``, kg.
        m0: Fixed (impulsive) mass, kg.
        m1: Sloshing mass, kg (0 for an empty or full compartment: no slosh state).
        omega1: Small-amplitude natural frequency of the sloshing mass, rad/s (0 if none).
        damping_ratio: Linear damping ratio ``ζ``.
        quadratic_damping: Quadratic damping ``κ``, 1/rad.
        fixed_mass_position: ``r_0 = (u, z)`` of the fixed mass in the plane, m.
        rest_centroid: The liquid's C.G. ``(u, z)`` at rest (free surface level), m.
        hinge_z: z of the small-amplitude pendulum hinge (the path's centre of curvature at
            rest), m; NaN without slosh.
        curve: The bob path table (``None`` without slosh); use ``path``.

    """

    fill: float
    length: float
    density: float
    mass: float
    m0: float
    m1: float
    omega1: float
    damping_ratio: float
    quadratic_damping: float
    fixed_mass_position: tuple[float, float]
    rest_centroid: tuple[float, float]
    hinge_z: float
    curve: _PeriodicCurve | None = field(repr=False)

    @property
    def sloshes(self) -> bool:
        """Whether the compartment has a slosh state (``m_1 > 0``)."""
        return self.curve is not None

    @property
    def n_states(self) -> int:
        """Slosh state size: 2 (``θ``, ``θ̇``) or 0 for an empty or full compartment."""
        return 2 if self.sloshes else 0

    @property
    def pendulum_length(self) -> float:
        """Path radius of curvature at rest ``ℓ = |P'(0)|``, m (NaN without slosh)."""
        if self.curve is None:
            return math.nan
        _, _, du, dz, _, _ = self.curve.eval(0.0)
        return math.hypot(du, dz)

    def path(self, theta: float | np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The bob path ``P(θ)`` and its derivatives, in the plane's ``(u, z)``.

        Args:
            theta: Free-surface angle(s) ``θ`` of the sloshing part, rad (any real value: the
                path is periodic).

        Returns:
            ``(P, dP/dθ, d²P/dθ²)``, each of shape ``np.shape(theta) + (2,)``: m, m/rad, m/rad².

        Raises:
            ValueError: Without a slosh state (empty or full compartment).

        """
        if self.curve is None:
            raise ValueError('this compartment has no sloshing mass (fill 0 or 1): no path')
        out = self.curve.eval_array(np.asarray(theta, dtype=float))
        return out[..., 0, :], out[..., 1, :], out[..., 2, :]

    def equilibrium_angle(self, f_u: float, f_z: float) -> float:
        """Free-surface angle ``atan2(f_u, f_z)`` (rad) at rest under a steady specific force."""
        return math.atan2(f_u, f_z)

    def equilibrium_state(self, f_u: float, f_z: float) -> np.ndarray:
        """Slosh state at rest under the steady specific force ``(f_u, f_z)`` (m/s²).

        Returns:
            ``[θ, 0]`` (rad, rad/s), or an empty array without a slosh state.

        """
        if not self.sloshes:
            return np.zeros(0)
        return np.array([self.equilibrium_angle(f_u, f_z), 0.0])


def _check_damping(name: str, value: float | None, default: float) -> float:
    v = default if value is None else float(value)
    if not (math.isfinite(v) and v >= 0.0):
        raise ValueError(f'{name} must be a finite number >= 0, got {value!r}')
    return v


def _check_hinge(hinge: str) -> str:
    if hinge not in ('fem', 'centre'):
        raise ValueError(f"hinge must be 'fem' or 'centre', got {hinge!r}")
    return hinge


def _check_nodes(section: Section, nodes: int | None) -> int:
    if nodes is None:
        smooth = getattr(section, 'kind', '') in ('ellipse', 'circle', 'modified_oval')
        return _PATH_NODES if smooth else _PATH_NODES_CORNERS
    if isinstance(nodes, bool) or not isinstance(nodes, (int, np.integer)) or nodes < 64:
        raise ValueError(f'nodes must be an integer >= 64, got {nodes!r}')
    return int(nodes)


def _check_fill_closed(fill: float) -> float:
    v = float(fill)
    if not (math.isfinite(v) and 0.0 <= v <= 1.0):
        raise ValueError(f'fill must be a volume fraction in [0, 1], got {fill!r}')
    return v


def _check_arguments(section: Section, fill: float, length: float, density: float,
                     damping_ratio: float | None, quadratic_damping: float | None, hinge: str,
                     nodes: int | None) -> tuple[float, float, float, str, float, float, int]:
    """The checked arguments of ``LateralSlosh``/``LongitudinalSlosh.from_section``."""
    return (_check_fill_closed(fill), check_positive('length', length),
            check_positive('density', density, 'kg/m³'), _check_hinge(hinge),
            _check_damping('damping_ratio', damping_ratio, DEFAULT_DAMPING_RATIO),
            _check_damping('quadratic_damping', quadratic_damping, DEFAULT_QUADRATIC_DAMPING),
            _check_nodes(section, nodes))


def _section_centroid(section: Section) -> tuple[float, float]:
    """Centroid ``(y, z)`` of the whole section (m), as the limit of a nearly full liquid."""
    r = section.liquid_region(1.0 - 1e-12, 0.0, 1.0)
    return r.y, r.z


def _is_circle(section: Section) -> bool:
    return getattr(section, 'kind', '') == 'circle' or (
        getattr(section, 'kind', '') == 'ellipse' and section.width == section.height
    )


def _rigid(
    cls: type, fill: float, length: float, density: float, mass: float, centroid: tuple
) -> Any:
    """Parameters of an empty (``mass = 0``) or full (rigid) compartment."""
    return cls(
        fill=fill, length=length, density=density, mass=mass, m0=mass, m1=0.0, omega1=0.0,
        damping_ratio=0.0, quadratic_damping=0.0, fixed_mass_position=centroid,
        rest_centroid=centroid, hinge_z=math.nan, curve=None,
    )


def _fixed_mass_z(
    hinge: str, mu: float, metacentre_z: float, hinge_z: float, z_lo: float, z_hi: float
) -> float:
    """Height of the fixed mass: ``(M_z - μ z_h)/(1 - μ)`` for the FEM hinge, kept in the tank."""
    if hinge == 'centre':
        return 0.0
    if mu >= 1.0 - 1e-9:
        return 0.0
    return min(max((metacentre_z - mu * hinge_z) / (1.0 - mu), z_lo), z_hi)


def _scaled_curve(
    centroids: np.ndarray, mu: float, r0: tuple[float, float],
    inertia: np.ndarray | None = None,
) -> _PeriodicCurve:
    """The bob path ``r_0 + (c - r_0)/μ`` from locus samples ``c`` (n, 2)."""
    p = np.asarray(r0) + (centroids - np.asarray(r0)) / mu
    return _PeriodicCurve(p[:, 0], p[:, 1], inertia)


_TILT_STEP = math.radians(10.0)
"""Spacing of the tilted-liquid eigenvalue table ``λ_1(θ)``, rad."""

_TILT_RESOLUTION = 12
"""FEM resolution of that table (relative error ~4e-4; only the ratio to θ = 0 is used)."""


def _turned(section: Section, angle: float) -> Polygon:
    """``section`` turned by ``angle`` (rad, counter-clockwise) about its centre, as a polygon."""
    wall = np.asarray(section.wall_polygon(max_edge=0.005 * section.width))
    c, s = math.cos(angle), math.sin(angle)
    return Polygon(np.column_stack([c * wall[:, 0] - s * wall[:, 1],
                                    s * wall[:, 0] + c * wall[:, 1]]))


def _inertia_ratio(
    section: Section, fill: float, curve: _PeriodicCurve, theta: np.ndarray
) -> np.ndarray:
    """Kinetic-energy ratio ``I(θ) = J/|P'|² = ℓ/(r(θ) |P'(θ)|)`` at the path nodes ``theta``.

    ``J = |P'|/λ_1(θ)`` with ``λ_1(θ) = r(θ)/ℓ``: ``r`` is the FEM first-mode eigenvalue of
    the liquid under a free surface tilted by ``θ`` (the section turned by ``θ``) over the
    same FEM's at ``θ = 0``, so that ``I(0) = 1`` exactly.  Mirror-symmetric sections use
    ``r(-θ) = r(θ)``.
    """
    symmetric = getattr(section, 'kind', '') in ('ellipse', 'circle', 'rectangle',
                                                 'modified_oval')
    n_half = round(math.pi / _TILT_STEP)
    tilts = _TILT_STEP * np.arange(0 if symmetric else -n_half, n_half + 1)
    from tank_slosh_ros.physics import modes

    lam = np.array([modes.mechanical_analogy(_turned(section, a), fill, g=1.0,
                                             resolution=_TILT_RESOLUTION).omega1 ** 2
                    for a in tilts])
    if symmetric:
        tilts = np.concatenate([-tilts[:0:-1], tilts])
        lam = np.concatenate([lam[:0:-1], lam])
    lam[-1] = lam[0]  # the turns by -π and π are the same section
    i0 = int(np.argmin(np.abs(tilts)))
    import scipy.interpolate

    spline = scipy.interpolate.CubicSpline(tilts, lam / lam[i0], bc_type='periodic')
    speed = np.hypot(*curve.eval_array(theta)[..., 1, :].T)
    ell = float(speed[int(np.argmin(np.abs(theta)))])
    ratio = ell / (spline(theta) * speed)
    if symmetric:  # exact mirror symmetry of the table (θ_i and -θ_i are both nodes)
        ratio = 0.5 * (ratio + ratio[(len(ratio) - np.arange(len(ratio))) % len(ratio)])
    return ratio


@dataclass(frozen=True, eq=False)
class LateralSlosh(_PlanarSlosh):
    """Roll-plane slosh parameters of one compartment; plane coordinates ``(u, z) = (y, z)``.

    Build with ``from_section``.  Masses are for the compartment's ``length``; positions are in
    the tank frame with the origin at the section centre.  See the module docstring for the
    model and ``_PlanarSlosh`` for the attributes.
    """

    @classmethod
    def from_section(
        cls,
        section: Section,
        fill: float,
        *,
        length: float = 1.0,
        density: float = 1000.0,
        damping_ratio: float | None = None,
        quadratic_damping: float | None = None,
        omega1: float | None = None,
        hinge: HingeOption = 'fem',
        nodes: int | None = None,
    ) -> LateralSlosh:
        """Lateral slosh model of a compartment of ``section`` at volume fraction ``fill``.

        Args:
            section: Tank cross-section (``tank_slosh_ros.physics.sections``).
            fill: Volume fraction in [0, 1]; 0 gives no mass, 1 a rigid liquid (``m_1 = 0``).
            length: Compartment length, m.
            density: Liquid density, kg/m³.
            damping_ratio: Linear damping ratio ``ζ``; ``None`` for ``DEFAULT_DAMPING_RATIO``.
            quadratic_damping: ``κ`` in 1/rad; ``None`` for ``DEFAULT_QUADRATIC_DAMPING``.
            omega1: First lateral sloshing frequency in rad/s if already known (e.g. from a
                ``modes.ModeTable``); ``None`` to compute it by FEM (10-400 ms, cached).
            hinge: ``'fem'`` (fixed mass placed so that the pendulum hinge is the FEM's) or
                ``'centre'`` (fixed mass at the section centre); see the module docstring.
            nodes: Path spline nodes over the full circle of angles (>= 64); ``None`` for
                ``_PATH_NODES`` (smooth walls) or ``_PATH_NODES_CORNERS`` (walls with corners).

        Returns:
            The parameters.

        Raises:
            ValueError: If an argument is out of range.

        """
        fill, length, density, hinge, zeta, kappa, nodes = _check_arguments(
            section, fill, length, density, damping_ratio, quadratic_damping, hinge, nodes)
        mass = density * fill * section.area * length
        if fill == 0.0:
            return _rigid(cls, fill, length, density, 0.0, (math.nan, math.nan))
        if fill == 1.0:
            return _rigid(cls, fill, length, density, mass, _section_centroid(section))
        rest = section.liquid_region(fill, 0.0, 1.0)
        rho0 = rest.surface_width**3 / (12.0 * rest.area)  # metacentric radius, m
        from tank_slosh_ros.physics import modes

        if omega1 is None:
            analogy = modes.mechanical_analogy(section, fill, g=G0)
            omega1, z_h = analogy.omega1, analogy.hinge_z
        else:
            omega1 = check_positive('omega1', omega1, 'rad/s')
            z_h = modes.mechanical_analogy(section, fill, g=G0).hinge_z if hinge == 'fem' else 0.0
        if _is_circle(section):
            z_h = 0.0  # wall pressure acts through the centre: exact
        mu = min(rho0 * omega1**2 / G0, 1.0)
        z0 = _fixed_mass_z(hinge, mu, rest.z + rho0, z_h, section.z_bottom,
                           section.z_bottom + section.height)
        r0 = (rest.y if hinge == 'fem' else 0.0, z0)
        if _is_circle(section):
            r0 = (0.0, 0.0)
        theta = _grid(int(nodes))
        c = section.cg_locus(fill, theta)
        curve = _scaled_curve(c, mu, r0)
        if not _is_circle(section):
            curve = _scaled_curve(c, mu, r0, _inertia_ratio(section, fill, curve, theta))
        model = cls(
            fill=fill, length=length, density=density, mass=mass, m0=(1.0 - mu) * mass,
            m1=mu * mass, omega1=float(omega1), damping_ratio=zeta, quadratic_damping=kappa,
            fixed_mass_position=r0, rest_centroid=(rest.y, rest.z), hinge_z=math.nan,
            curve=curve,
        )
        # centre of curvature of the path at rest: P(0) + ℓ e_z (the tangent is horizontal)
        _, z, du, dz, _, _ = curve.eval(0.0)
        object.__setattr__(model, 'hinge_z', z + math.hypot(du, dz))
        return model


# ---------------------------------------------------------------------------------------------
# Longitudinal locus of a prismatic compartment
# ---------------------------------------------------------------------------------------------
class _SliceTables:
    """Cumulative ``A_k(z) = ∫_{z_b}^{z} ζ^k w(ζ) dζ`` (k = 0, 1, 2) of a section, m^(2+k).

    ``w`` is the section's chord at height ``ζ``.  ``A_0`` is the area below a horizontal line,
    ``A_1`` its first and ``A_2`` its second moment about ``z = 0``; all exact from
    ``liquid_region`` at the nodes.  Interpolated by cubic Hermite splines in the height angle
    ``φ`` (``z = z_b + H (1 - cos φ)/2``), with the exact derivatives
    ``dA_k/dφ = z^k w (H/2) sin φ``, which are smooth in ``φ`` where ``w ∝ √(z - z_b)``.
    """

    def __init__(self, section: Section, n: int = _SLICE_NODES) -> None:
        self.z_b = float(section.z_bottom)
        self.height = float(section.height)
        phi = np.linspace(0.0, math.pi, n + 1)
        z = self.z_b + 0.5 * self.height * (1.0 - np.cos(phi))
        vals = np.zeros((3, n + 1))
        width = np.zeros(n + 1)
        for i in range(1, n):
            fill = section.fill_fraction(z[i] - self.z_b)
            r = section.liquid_region(fill, 0.0, 1.0)
            vals[:, i] = r.area, r.area * r.z, r.j_zz + r.area * r.z**2
            width[i] = r.surface_width
        full = section.liquid_region(1.0 - 1e-12, 0.0, 1.0)
        area = float(section.area)
        vals[:, n] = area, area * full.z, full.j_zz + area * full.z**2
        dz_dphi = 0.5 * self.height * np.sin(phi)
        slopes = np.array([width * z**k * dz_dphi for k in range(3)])
        self.totals = vals[:, n].copy()
        import scipy.interpolate

        self._splines = [
            scipy.interpolate.CubicHermiteSpline(phi, vals[k], slopes[k]) for k in range(3)
        ]

    def __call__(self, z: np.ndarray, order: int = 3) -> np.ndarray:
        """``A_0 .. A_{order-1}`` at heights ``z`` (clamped), shape ``(order,) + z.shape``."""
        c = np.clip(1.0 - 2.0 * (np.asarray(z) - self.z_b) / self.height, -1.0, 1.0)
        phi = np.arccos(c)
        return np.array([s(phi) for s in self._splines[:order]])


_GAUSS_U, _GAUSS_W = np.polynomial.legendre.leggauss(24)


def _prism_region_z(
    tables: _SliceTables, length: float, n_x: np.ndarray, n_z: np.ndarray, d: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Volume (m³), ``∫x dV`` and ``∫z dV`` (m⁴) of ``{n_x x + n_z z <= d}`` for ``|n_x| >= |n_z|``.

    Integrated over height: at height ``z`` the wetted length is ``ℓ = clip(α - β z, 0, L)``
    with ``α = d/|n_x| + L/2``, ``β = n_z/|n_x|`` (``|β| <= 1``), so on each piece (full, ramp,
    dry) the integrals are exact combinations of the cumulative moments ``A_k``.
    """
    z_b, z_t = tables.z_b, tables.z_b + tables.height
    ax = np.abs(n_x)
    alpha = d / ax + 0.5 * length
    beta = n_z / ax
    sgn = np.sign(n_x)
    flat = np.abs(beta) < 1e-14  # horizontal specific force: ℓ constant over the height
    b = np.where(flat, 1.0, beta)
    z_zero, z_full = alpha / b, (alpha - length) / b
    lo = np.where(flat, z_b, np.clip(np.minimum(z_zero, z_full), z_b, z_t))
    hi = np.where(flat, z_t, np.clip(np.maximum(z_zero, z_full), z_b, z_t))
    a_lo, a_hi = tables(lo), tables(hi)
    tot = tables.totals[:, None]
    below = np.where(~flat & (beta > 0.0), 1.0, 0.0)  # β > 0: ℓ falls with z, full below `lo`
    above = np.where(~flat & (beta < 0.0), 1.0, 0.0)  # β < 0: full above `hi`
    beta = np.where(flat, 0.0, beta)
    alpha = np.where(flat, np.clip(alpha, 0.0, length), alpha)
    d0, d1, d2 = a_hi - a_lo
    vol = length * (below * a_lo[0] + above * (tot[0] - a_hi[0])) + alpha * d0 - beta * d1
    mz = length * (below * a_lo[1] + above * (tot[1] - a_hi[1])) + alpha * d1 - beta * d2
    mx = 0.5 * sgn * ((alpha**2 - length * alpha) * d0 - (2.0 * alpha - length) * beta * d1
                      + beta**2 * d2)
    return vol, mx, mz


def _prism_region_x(
    tables: _SliceTables, length: float, n_x: np.ndarray, n_z: np.ndarray, d: np.ndarray,
    *, volume_only: bool = False,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """As ``_prism_region_z`` for ``|n_z| > |n_x|``, integrated along the compartment.

    At station ``x`` the liquid lies below (``n_z > 0``) or above the height
    ``z_s = (d - n_x x)/n_z``; the slice integrals are ``A_k(z_s)``.  The x range is split where
    ``z_s`` reaches the bottom or the top, and each piece is integrated by 24-point
    Gauss-Legendre after ``x = x_l + (x_r - x_l)(1 - cos u)/2``, which smooths the
    ``(z - z_b)^{3/2}`` growth of the slice area at the piece ends.
    """
    half = 0.5 * length
    z_b, z_t = tables.z_b, tables.z_b + tables.height
    tilt = np.abs(n_x) > 1e-14
    nx = np.where(tilt, n_x, 1.0)
    x1 = np.where(tilt, np.clip((d - n_z * z_b) / nx, -half, half), half)
    x2 = np.where(tilt, np.clip((d - n_z * z_t) / nx, -half, half), half)
    edges = np.sort(np.stack([np.full_like(d, -half), x1, x2, np.full_like(d, half)]), axis=0)
    u = 0.5 * math.pi * (_GAUSS_U + 1.0)
    shape = 0.5 * (1.0 - np.cos(u))  # (n,)
    jac = 0.25 * math.pi * np.sin(u) * _GAUSS_W  # dx/du du / (x_r - x_l)
    up = n_z > 0.0
    vol = np.zeros_like(d)
    mx = np.zeros_like(d)
    mz = np.zeros_like(d)
    for k in range(3):
        xl, xr = edges[k], edges[k + 1]
        x = xl[:, None] + (xr - xl)[:, None] * shape  # (m, n)
        wts = (xr - xl)[:, None] * jac
        zs = (d[:, None] - n_x[:, None] * x) / n_z[:, None]
        a = tables(zs) if not volume_only else tables(zs, order=1)
        a = np.where(up[None, :, None], a, tables.totals[: len(a), None, None] - a)
        vol += np.sum(wts * a[0], axis=1)
        if not volume_only:
            mx += np.sum(wts * x * a[0], axis=1)
            mz += np.sum(wts * a[1], axis=1)
    return vol, mx, mz


def _prism_locus(
    tables: _SliceTables, length: float, fill: float, theta: np.ndarray
) -> np.ndarray:
    """Quasi-static C.G. ``(x, z)`` (m) of the compartment's liquid for free-surface angles.

    Specific force direction ``(sin θ, cos θ)`` in the x-z plane; the liquid is
    ``{n·r <= d}`` with ``d`` found by bisection on the exact volume (60 halvings).
    """
    n_x, n_z = np.sin(theta), np.cos(theta)
    n_x = np.where(np.abs(n_x) < 1e-14, 0.0, n_x)
    n_z = np.where(np.abs(n_z) < 1e-14, 0.0, n_z)
    half = 0.5 * length
    corners_z = (tables.z_b, tables.z_b + tables.height)
    target = fill * tables.totals[0] * length
    out = np.empty((theta.size, 2))
    steep = np.abs(n_x) >= np.abs(n_z)
    for group, region in ((steep, _prism_region_z), (~steep, _prism_region_x)):
        if not np.any(group):
            continue
        gx, gz = n_x[group], n_z[group]
        s = np.stack([gx * sx * half + gz * cz for sx in (-1, 1) for cz in corners_z])
        lo, hi = s.min(axis=0), s.max(axis=0)
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if region is _prism_region_x:
                vol = region(tables, length, gx, gz, mid, volume_only=True)[0]
            else:
                vol = region(tables, length, gx, gz, mid)[0]
            low = vol < target
            lo = np.where(low, mid, lo)
            hi = np.where(low, hi, mid)
        vol, mx, mz = region(tables, length, gx, gz, 0.5 * (lo + hi))
        out[group] = np.column_stack([mx / vol, mz / vol])
    return out


@dataclass(frozen=True, eq=False)
class LongitudinalSlosh(_PlanarSlosh):
    """Pitch-plane slosh parameters of one compartment; plane coordinates ``(u, z) = (x, z)``.

    Origin at the compartment's mid-length section centre.  Build with ``from_section``; see
    the module docstring ("Longitudinal model") and ``_PlanarSlosh`` for the attributes.
    ``omega1`` is the longitudinal frequency ``ω_x`` of the mean-depth rule.
    """

    @classmethod
    def from_section(
        cls,
        section: Section,
        fill: float,
        length: float,
        *,
        density: float = 1000.0,
        damping_ratio: float | None = None,
        quadratic_damping: float | None = None,
        hinge: HingeOption = 'fem',
        nodes: int | None = None,
    ) -> LongitudinalSlosh:
        """Longitudinal slosh model of a compartment of ``length`` m at volume fraction ``fill``.

        Args:
            section: Tank cross-section.
            fill: Volume fraction in [0, 1].
            length: Compartment length between its end walls (bulkheads), m.
            density: Liquid density, kg/m³.
            damping_ratio: ``ζ``; ``None`` for ``DEFAULT_DAMPING_RATIO``.
            quadratic_damping: ``κ``, 1/rad; ``None`` for ``DEFAULT_QUADRATIC_DAMPING``.
            hinge: ``'fem'`` (mean-depth rectangle's hinge) or ``'centre'``.
            nodes: Path spline nodes over the full circle (>= 64); ``None`` as in
                ``LateralSlosh.from_section``.

        Returns:
            The parameters.

        Raises:
            ValueError: If an argument is out of range.

        """
        fill, length, density, hinge, zeta, kappa, nodes = _check_arguments(
            section, fill, length, density, damping_ratio, quadratic_damping, hinge, nodes)
        mass = density * fill * section.area * length
        if fill == 0.0:
            return _rigid(cls, fill, length, density, 0.0, (math.nan, math.nan))
        if fill == 1.0:
            return _rigid(cls, fill, length, density, mass, (0.0, _section_centroid(section)[1]))
        rest = section.liquid_region(fill, 0.0, 1.0)
        w, area = rest.surface_width, rest.area
        rho_x = length**2 * w / (12.0 * area)  # longitudinal metacentric radius, m
        from tank_slosh_ros.physics import modes

        omega_x = modes.longitudinal_frequency(section, fill, length, g=G0)
        mu = min(rho_x * omega_x**2 / G0, 1.0)
        h = area / w  # mean depth
        kh = math.pi * h / length
        z_h = rest.z - 0.5 * h + h * (1.0 - (math.cosh(kh) - 2.0) / (kh * math.sinh(kh)))
        z0 = _fixed_mass_z(hinge, mu, rest.z + rho_x, z_h, section.z_bottom,
                           section.z_bottom + section.height)
        r0 = (0.0, z0)
        tables = _SliceTables(section)
        c = _prism_locus(tables, length, fill, _grid(int(nodes)))
        curve = _scaled_curve(c, mu, r0)
        _, z, du, dz, _, _ = curve.eval(0.0)
        return cls(
            fill=fill, length=length, density=density, mass=mass, m0=(1.0 - mu) * mass,
            m1=mu * mass, omega1=omega_x, damping_ratio=zeta, quadratic_damping=kappa,
            fixed_mass_position=r0, rest_centroid=(0.0, rest.z), hinge_z=z + math.hypot(du, dz),
            curve=curve,
        )


# ---------------------------------------------------------------------------------------------
# Dynamics (shared planar core)
# ---------------------------------------------------------------------------------------------
def _accel_terms(
    s: _PlanarSlosh, theta: float, dtheta: float, f_u: float, f_z: float, w: float
) -> tuple[float, float]:
    """``(α, β)`` with ``θ̈ = α + β Ω̇`` (rad/s², rad/rad)."""
    return _kernels.slosh_accel_terms(s.curve._table, 0, s.damping_ratio, s.omega1,
                                      s.quadratic_damping, theta, dtheta, f_u, f_z, w)


def _wrench(
    s: _PlanarSlosh, theta: float, dtheta: float, ddtheta: float, f_u: float, f_z: float,
    w: float, w_dot: float,
) -> tuple[float, float, float]:
    """``(F_u, F_z, M)`` of the liquid on the tank in the plane, N, N, N·m.

    Module docstring, "Wrench"; computed by ``_kernels.slosh_wrench``, its one implementation.
    Without a sloshing mass the whole liquid is the fixed mass and no path is read; an empty
    compartment gives zeros.
    """
    if s.mass == 0.0:
        return 0.0, 0.0, 0.0
    y0, z0 = s.fixed_mass_position
    table, m0, m1 = ((_NO_PATH, s.mass, 0.0) if s.curve is None
                     else (s.curve._table, s.m0, s.m1))
    return _kernels.slosh_wrench(table, 0, float(m0), float(m1), float(y0), float(z0),
                                 float(theta), float(dtheta), float(ddtheta), float(f_u),
                                 float(f_z), float(w), float(w_dot))


_NO_PATH = np.zeros((1, 1, 3, 6))
"""A path table for ``_kernels.slosh_wrench`` of a plane without a sloshing mass (not read)."""


def _centroid(s: _PlanarSlosh, theta: float) -> tuple[float, float]:
    if s.mass == 0.0:
        return math.nan, math.nan
    y0, z0 = s.fixed_mass_position
    if s.curve is None:
        return y0, z0
    u, z = s.curve.eval(theta)[:2]
    return (s.m0 * y0 + s.m1 * u) / s.mass, (s.m0 * z0 + s.m1 * z) / s.mass


def _state2(state: Any) -> tuple[float, float]:
    return float(state[0]), float(state[1])


# ---------------------------------------------------------------------------------------------
# Lateral public API
# ---------------------------------------------------------------------------------------------
def lateral_acceleration_terms(
    params: LateralSlosh, state: Sequence[float], f_y: float, f_z: float, p: float = 0.0
) -> tuple[float, float]:
    """The affine dependence of the slosh acceleration on the roll acceleration.

    ``θ̈ = α + β ṗ``: ``α`` holds the specific force, centripetal, path-curvature and damping
    terms, ``β = -(P × P')/|P'|²`` the Euler term (module docstring).  ``β = 1`` for a circle.

    Args:
        params: The model.
        state: ``(θ, θ̇)``, rad and rad/s.
        f_y: Specific force at the section centre, lateral (+left), m/s².
        f_z: Specific force, vertical (+up), m/s².
        p: Roll rate about the tank x axis, rad/s.

    Returns:
        ``(α, β)`` in rad/s² and rad/rad; ``(0, 0)`` without a slosh state.

    """
    if params.curve is None:
        return 0.0, 0.0
    theta, dtheta = _state2(state)
    return _accel_terms(params, theta, dtheta, f_y, f_z, p)


def lateral_derivatives(
    params: LateralSlosh,
    state: Sequence[float],
    f_y: float,
    f_z: float,
    p: float = 0.0,
    p_dot: float = 0.0,
) -> np.ndarray:
    """Time derivative of the lateral slosh state ``(θ, θ̇)``.

    The equation of motion of the module docstring with ``Ω = p``; ``θ̈`` is affine in
    ``p_dot`` (``lateral_acceleration_terms``).  Cost: a few µs.

    Args:
        params: The model.
        state: ``(θ, θ̇)``: free-surface angle of the sloshing part (rad, positive when the
            specific force tilts to +y, i.e. the liquid moves to -y) and its rate (rad/s).
        f_y: Tank-frame specific force at the section centre, lateral (+left), m/s².
        f_z: Tank-frame specific force, vertical (+up), m/s² (``+g`` at rest).
        p: Roll rate of the tank about its x axis, rad/s.
        p_dot: Roll acceleration, rad/s².

    Returns:
        ``[θ̇, θ̈]`` (rad/s, rad/s²); an all-zero array of the state's size without a slosh state.

    """
    if params.curve is None:
        return np.zeros(np.shape(state))
    theta, dtheta = _state2(state)
    alpha, beta = _accel_terms(params, theta, dtheta, f_y, f_z, p)
    return np.array([dtheta, alpha + beta * p_dot])


def lateral_rhs(t: float, x: Sequence[float], u: Sequence[float], params: Any) -> np.ndarray:
    """``lateral_derivatives`` as a python-control style update function ``f(t, x, u, params)``.

    Args:
        t: Time, s (unused: the model is autonomous).
        x: State ``(θ, θ̇)``.
        u: Input ``(f_y, f_z)`` or ``(f_y, f_z, p, ṗ)``, m/s², rad/s, rad/s².
        params: The ``LateralSlosh``, or a dict holding it under ``'slosh'``.

    Returns:
        ``[θ̇, θ̈]``.

    """
    model = params['slosh'] if isinstance(params, dict) else params
    p, p_dot = (u[2], u[3]) if len(u) > 2 else (0.0, 0.0)
    return lateral_derivatives(model, x, u[0], u[1], p, p_dot)


def lateral_wrench(
    params: LateralSlosh,
    state: Sequence[float],
    state_dot: Sequence[float],
    f_y: float,
    f_z: float,
    p: float = 0.0,
    p_dot: float = 0.0,
) -> tuple[float, float, float]:
    """Force and moment of the compartment's liquid on the tank, roll plane.

    Args:
        params: The model.
        state: ``(θ, θ̇)`` (ignored without a slosh state).
        state_dot: ``(θ̇, θ̈)`` as from ``lateral_derivatives`` at the same inputs.
        f_y: Specific force at the section centre, lateral, m/s².
        f_z: Specific force, vertical, m/s².
        p: Roll rate, rad/s.
        p_dot: Roll acceleration, rad/s².

    Returns:
        ``(F_y, F_z, M_x)``: N for the compartment's length (``F_z = -m g`` at rest) and N·m
        about the section centre, positive about +x.

    """
    if params.curve is None:
        return _wrench(params, 0.0, 0.0, 0.0, f_y, f_z, p, p_dot)
    theta, dtheta = _state2(state)
    return _wrench(params, theta, dtheta, float(state_dot[1]), f_y, f_z, p, p_dot)


def lateral_centroid(params: LateralSlosh, state: Sequence[float]) -> tuple[float, float]:
    """The liquid's C.G. ``(y, z)`` (m) from the fixed mass and the bob; NaN when empty."""
    theta = float(state[0]) if params.curve is not None else 0.0
    return _centroid(params, theta)


def lateral_energy(
    params: LateralSlosh, state: Sequence[float], f_y: float, f_z: float
) -> float:
    """Mechanical energy of the sloshing mass under a constant specific force, J.

    ``½ m_1 |P'|² θ̇² + m_1 f·P``: conserved without damping, roll and input changes.
    """
    if params.curve is None:
        return 0.0
    theta, dtheta = _state2(state)
    u, z, du, dz, _, _ = params.curve.eval(theta)
    ratio, _ = params.curve.inertia(theta)
    return params.m1 * (0.5 * ratio * (du * du + dz * dz) * dtheta**2 + f_y * u + f_z * z)


# ---------------------------------------------------------------------------------------------
# Longitudinal public API
# ---------------------------------------------------------------------------------------------
def longitudinal_derivatives(
    params: LongitudinalSlosh,
    state: Sequence[float],
    f_x: float,
    f_z: float,
    q: float = 0.0,
    q_dot: float = 0.0,
) -> np.ndarray:
    """Time derivative of the longitudinal slosh state ``(χ, χ̇)``.

    ``χ`` is the free-surface angle of the sloshing part in the x-z plane (positive when the
    specific force tilts to +x, i.e. the liquid moves rearward).  Same equation as the lateral
    one with ``Ω = -q`` (module docstring).

    Args:
        params: The model.
        state: ``(χ, χ̇)``, rad and rad/s.
        f_x: Specific force at the compartment centre, longitudinal (+forward), m/s²
            (negative when braking).
        f_z: Specific force, vertical (+up), m/s².
        q: Pitch rate about the tank y axis, rad/s.
        q_dot: Pitch acceleration, rad/s².

    Returns:
        ``[χ̇, χ̈]``; zeros without a slosh state.

    """
    if params.curve is None:
        return np.zeros(np.shape(state))
    theta, dtheta = _state2(state)
    alpha, beta = _accel_terms(params, theta, dtheta, f_x, f_z, -q)
    return np.array([dtheta, alpha - beta * q_dot])


def longitudinal_wrench(
    params: LongitudinalSlosh,
    state: Sequence[float],
    state_dot: Sequence[float],
    f_x: float,
    f_z: float,
    q: float = 0.0,
    q_dot: float = 0.0,
) -> tuple[float, float, float]:
    """Force and pitch moment of the compartment's liquid on the tank.

    Args:
        params: The model.
        state: ``(χ, χ̇)``.
        state_dot: ``(χ̇, χ̈)`` from ``longitudinal_derivatives`` at the same inputs.
        f_x: Specific force at the compartment centre, longitudinal, m/s².
        f_z: Specific force, vertical, m/s².
        q: Pitch rate, rad/s.
        q_dot: Pitch acceleration, rad/s².

    Returns:
        ``(F_x, F_z, M_y)``: N, and N·m about the compartment's mid-length section centre,
        positive about +y (nose down).

    """
    if params.curve is None:
        fx, fz, m = _wrench(params, 0.0, 0.0, 0.0, f_x, f_z, -q, -q_dot)
    else:
        theta, dtheta = _state2(state)
        fx, fz, m = _wrench(params, theta, dtheta, float(state_dot[1]), f_x, f_z, -q, -q_dot)
    return fx, fz, -m


def longitudinal_centroid(
    params: LongitudinalSlosh, state: Sequence[float]
) -> tuple[float, float]:
    """The liquid's C.G. ``(x, z)`` (m) relative to the compartment centre; NaN when empty."""
    theta = float(state[0]) if params.curve is not None else 0.0
    return _centroid(params, theta)


# ---------------------------------------------------------------------------------------------
# Product API: response to a specific-force time series
# ---------------------------------------------------------------------------------------------
def lateral_response(
    section: Section,
    fill: float,
    t: Any,
    f_y: Any,
    f_z: Any,
    *,
    length: float = 1.0,
    damping_ratio: float | None = None,
    density: float = 1000.0,
    quadratic_damping: float | None = None,
) -> dict[str, np.ndarray]:
    """The dynamic slosh model driven by a time series of tank-frame specific force.

    The tank translates without rotating; it starts at rest with the liquid in equilibrium under
    the first sample's specific force.  The input is interpolated linearly between samples; the
    state is integrated by ``solve_ivp`` (DOP853, ``rtol = 1e-9``, ``atol = 1e-11``, steps no
    longer than the sample spacing so that every input kink is resolved).

    Args:
        section: Tank cross-section.
        fill: Volume fraction in [0, 1].
        t: Sample times, s, strictly increasing, shape ``(n,)``.
        f_y: Specific force at the section centre, lateral (+left), m/s², shape ``(n,)``.
        f_z: Specific force, vertical (+up), m/s² (``+g`` at rest), shape ``(n,)``.
        length: Tank length the forces are for, m.
        damping_ratio: Linear damping ratio; ``None`` for ``DEFAULT_DAMPING_RATIO``.
        density: Liquid density, kg/m³.
        quadratic_damping: ``κ`` (1/rad); ``None`` for ``DEFAULT_QUADRATIC_DAMPING``.

    Returns:
        Arrays of shape ``(n,)``: ``t`` (s), ``F_y``, ``F_z`` (N, liquid on tank; ``F_z = -m g``
        at rest), ``M_x`` (N·m about the section centre, +x right-hand), ``y_cg``, ``z_cg``
        (m, the liquid's C.G. from the fixed mass and the bob; NaN when empty), plus ``theta``
        (rad, the sloshing part's free-surface angle; 0 without slosh).

    Raises:
        ValueError: If the arrays are not 1-D of one length with increasing finite times.

    """
    t = np.asarray(t, dtype=float)
    fy = np.asarray(f_y, dtype=float)
    fz = np.asarray(f_z, dtype=float)
    if t.ndim != 1 or fy.shape != t.shape or fz.shape != t.shape or t.size < 1:
        raise ValueError(f't, f_y and f_z must be 1-D arrays of one length, got shapes '
                         f'{t.shape}, {fy.shape}, {fz.shape}')
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(fy)) and np.all(np.isfinite(fz))):
        raise ValueError('t, f_y and f_z must be finite (s, m/s²)')
    if t.size > 1 and not np.all(np.diff(t) > 0.0):
        raise ValueError('t must be strictly increasing (s)')
    model = LateralSlosh.from_section(
        section, fill, length=length, density=density, damping_ratio=damping_ratio,
        quadratic_damping=quadratic_damping,
    )
    n = t.size
    theta = np.zeros(n)
    dtheta = np.zeros(n)
    if model.sloshes and n > 1:
        def rhs(tt: float, x: np.ndarray) -> list[float]:
            i = min(max(int(np.searchsorted(t, tt, side='right')) - 1, 0), n - 2)
            s = (tt - t[i]) / (t[i + 1] - t[i])
            a, _ = _accel_terms(model, x[0], x[1], fy[i] + s * (fy[i + 1] - fy[i]),
                                fz[i] + s * (fz[i + 1] - fz[i]), 0.0)
            return [x[1], a]

        from scipy.integrate import solve_ivp

        sol = solve_ivp(
            rhs, (t[0], t[-1]), model.equilibrium_state(fy[0], fz[0]), method='DOP853',
            t_eval=t, rtol=_SOLVER_RTOL, atol=_SOLVER_ATOL, max_step=float(np.min(np.diff(t))),
        )
        if not sol.success:  # pragma: no cover - DOP853 on a smooth bounded ODE
            raise RuntimeError(f'slosh integration failed: {sol.message}')
        theta, dtheta = sol.y
    elif model.sloshes:
        theta[:] = model.equilibrium_angle(fy[0], fz[0])
    out = {k: np.zeros(n) for k in ('F_y', 'F_z', 'M_x', 'y_cg', 'z_cg')}
    for i in range(n):
        state = (theta[i], dtheta[i])
        sd = lateral_derivatives(model, state, fy[i], fz[i]) if model.sloshes else (0.0, 0.0)
        out['F_y'][i], out['F_z'][i], out['M_x'][i] = lateral_wrench(
            model, state, sd, fy[i], fz[i]
        )
        out['y_cg'][i], out['z_cg'][i] = lateral_centroid(model, state)
    return {'t': t, **out, 'theta': theta}


# ---------------------------------------------------------------------------------------------
# The whole tank
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class CompartmentSlosh:
    """One compartment's lateral and longitudinal models and where it sits.

    Attributes:
        lateral: Roll-plane model.
        longitudinal: Pitch-plane model.
        x_centre: x of the compartment's mid-length in the tank frame, m.

    """

    lateral: LateralSlosh
    longitudinal: LongitudinalSlosh
    x_centre: float

    @property
    def mass(self) -> float:
        """Liquid mass, kg."""
        return self.lateral.mass


@dataclass(frozen=True, eq=False)
class TankSlosh:
    """Slosh models of every compartment of a tank, front to rear.

    The state of compartment ``i`` is ``(θ, θ̇, χ, χ̇)`` (lateral then longitudinal; rad,
    rad/s); compartments without slosh ignore theirs.

    Attributes:
        tank: The tank.
        compartments: One ``CompartmentSlosh`` per ``tank.compartments`` entry.

    """

    tank: Tank
    compartments: tuple[CompartmentSlosh, ...]

    @classmethod
    def from_tank(
        cls,
        tank: Tank,
        *,
        damping_ratio: float | None = None,
        quadratic_damping: float | None = None,
        hinge: HingeOption = 'fem',
    ) -> TankSlosh:
        """Build the compartments' models (FEM and tables: ~0.1-0.5 s per distinct fill).

        Args:
            tank: Tank with section, compartments (length, fill, x_centre) and density.
            damping_ratio: ``ζ`` for every compartment and plane; ``None`` for the default.
            quadratic_damping: ``κ`` (1/rad); ``None`` for the default.
            hinge: As in ``LateralSlosh.from_section``.

        Returns:
            The models.

        """
        comps = []
        for c in tank.compartments:
            lat = LateralSlosh.from_section(
                tank.section, c.fill, length=c.length, density=tank.density,
                damping_ratio=damping_ratio, quadratic_damping=quadratic_damping, hinge=hinge,
            )
            lon = LongitudinalSlosh.from_section(
                tank.section, c.fill, c.length, density=tank.density,
                damping_ratio=damping_ratio, quadratic_damping=quadratic_damping, hinge=hinge,
            )
            comps.append(CompartmentSlosh(lat, lon, float(c.x_centre)))
        return cls(tank, tuple(comps))

    @property
    def mass(self) -> float:
        """Total liquid mass, kg."""
        return sum(c.mass for c in self.compartments)


def _vec3(name: str, v: Any) -> tuple[float, float, float]:
    """Three finite floats from a 3-vector, else ``ValueError`` naming it."""
    try:
        x, y, z = (float(c) for c in v)
    except (TypeError, ValueError):
        raise ValueError(f'{name} must be 3 finite numbers, got {v!r}') from None
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
        raise ValueError(f'{name} must be 3 finite numbers, got {v!r}')
    return x, y, z


def _cross(a: Sequence[float], b: Sequence[float]) -> tuple[float, float, float]:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _transport(f, w, wd, r) -> tuple[float, float, float]:
    """``f + ω̇ × r + ω × (ω × r)`` in plain floats."""
    e = _cross(wd, r)
    c = _cross(w, _cross(w, r))
    return f[0] + e[0] + c[0], f[1] + e[1] + c[1], f[2] + e[2] + c[2]


def specific_force_at(f: Any, omega: Any, omega_dot: Any, offset: Any) -> np.ndarray:
    """Specific force at a point of the rigid tank, from that at a reference point.

    ``f_P = f_R + ω̇ × r + ω × (ω × r)`` with ``r = P - R`` (tank-frame components; rigid-body
    kinematics, gravity is the same at both points).

    Args:
        f: Specific force at the reference point, m/s² (3,).
        omega: Angular rate ``(p, q, r)``, rad/s.
        omega_dot: Angular acceleration, rad/s².
        offset: ``P - R``, m.

    Returns:
        ``f_P``, m/s², shape (3,).

    """
    return np.array(_transport(_vec3('f', f), _vec3('omega', omega),
                               _vec3('omega_dot', omega_dot), _vec3('offset', offset)))


def tank_equilibrium(model: TankSlosh, f: Any) -> list[np.ndarray]:
    """Compartment states at rest under a steady specific force ``f`` (m/s², tank frame).

    Returns:
        One ``[θ, 0, χ, 0]`` per compartment (rad, rad/s).

    """
    fx, fy, fz = _vec3('f', f)
    return [np.array([math.atan2(fy, fz), 0.0, math.atan2(fx, fz), 0.0])
            for _ in model.compartments]


def _local_inputs(model: TankSlosh, f: Any, omega: Any, omega_dot: Any, reference: Any):
    f = _vec3('f', f)
    w = _vec3('omega', omega)
    wd = _vec3('omega_dot', omega_dot)
    ref = _vec3('reference', reference)
    local = [_transport(f, w, wd, (c.x_centre - ref[0], -ref[1], -ref[2]))
             for c in model.compartments]
    return local, w, wd, ref


def _compartment_derivatives(c: CompartmentSlosh, s: Any, fl, w, wd) -> np.ndarray:
    d = np.zeros(4)
    lat, lon = c.lateral, c.longitudinal
    if lat.curve is not None:
        th, dth = float(s[0]), float(s[1])
        alpha, beta = _accel_terms(lat, th, dth, fl[1], fl[2], w[0])
        d[0], d[1] = dth, alpha + beta * wd[0]
    if lon.curve is not None:
        th, dth = float(s[2]), float(s[3])
        alpha, beta = _accel_terms(lon, th, dth, fl[0], fl[2], -w[1])
        d[2], d[3] = dth, alpha - beta * wd[1]
    return d


def tank_derivatives(
    model: TankSlosh,
    states: Sequence[Any],
    f: Any,
    omega: Any = (0.0, 0.0, 0.0),
    omega_dot: Any = (0.0, 0.0, 0.0),
    *,
    reference: Any = (0.0, 0.0, 0.0),
) -> list[np.ndarray]:
    """Time derivatives of every compartment's state ``(θ, θ̇, χ, χ̇)``.

    Args:
        model: The tank's models.
        states: One state per compartment.
        f: Specific force at the ``reference`` point, tank frame, m/s² (3,).
        omega: Tank angular rate ``(p, q, r)``, rad/s.
        omega_dot: Angular acceleration, rad/s².
        reference: Point (tank frame, m) where ``f`` is given.

    Returns:
        One ``[θ̇, θ̈, χ̇, χ̈]`` per compartment (zeros for compartments without slosh).

    """
    local, w, wd, _ = _local_inputs(model, f, omega, omega_dot, reference)
    return [_compartment_derivatives(c, s, fl, w, wd)
            for c, s, fl in zip(model.compartments, states, local, strict=True)]


def tank_wrench(
    model: TankSlosh,
    states: Sequence[Any],
    state_dots: Sequence[Any] | None,
    f: Any,
    omega: Any = (0.0, 0.0, 0.0),
    omega_dot: Any = (0.0, 0.0, 0.0),
    *,
    reference: Any = (0.0, 0.0, 0.0),
) -> np.ndarray:
    """Force and moment ``(X, Y, Z, K, M, N)`` of all the liquid on the tank about ``reference``.

    Per compartment: the lateral model gives ``(F_y, F_z, M_x)`` and the longitudinal one
    ``(F_x, F_z, M_y)`` about the compartment centre; they are superposed with the common
    ``-m f_z`` counted once, and the yaw moment about the centre is ``x_g F_y - y_g F_x`` from
    the two models' C.G. offsets.  Each compartment sees the specific force at its own centre
    (``specific_force_at``), and its wrench is moved to ``reference`` with the lever arm.

    Args:
        model: The tank's models.
        states: One ``(θ, θ̇, χ, χ̇)`` per compartment.
        state_dots: Their derivatives at the same inputs, or ``None`` to compute them.
        f: Specific force at ``reference``, tank frame, m/s² (3,).
        omega: Tank angular rate ``(p, q, r)``, rad/s.
        omega_dot: Angular acceleration, rad/s².
        reference: The moment reference point, tank frame, m (3,).

    Returns:
        ``[X, Y, Z, K, M, N]``: N and N·m, tank-frame axes.

    """
    local, w, wd, ref = _local_inputs(model, f, omega, omega_dot, reference)
    if state_dots is None:
        state_dots = [_compartment_derivatives(c, s, fl, w, wd)
                      for c, s, fl in zip(model.compartments, states, local, strict=True)]
    big_x = big_y = big_z = big_k = big_m = big_n = 0.0
    for c, s, sd, fl in zip(model.compartments, states, state_dots, local, strict=True):
        if c.mass == 0.0:
            continue
        lat, lon = c.lateral, c.longitudinal
        th, dth, ch, dch = (0.0, 0.0, 0.0, 0.0) if len(s) < 4 else (float(v) for v in s[:4])
        dd_lat = float(sd[1]) if lat.curve is not None else 0.0
        dd_lon = float(sd[3]) if lon.curve is not None else 0.0
        fy, fz_lat, mx = _wrench(lat, th, dth, dd_lat, fl[1], fl[2], w[0], wd[0])
        fx, fz_lon, my = _wrench(lon, ch, dch, dd_lon, fl[0], fl[2], -w[1], -wd[1])
        my = -my
        fz = fz_lat + fz_lon + c.mass * fl[2]
        y_g = _centroid(lat, th)[0]
        x_g = _centroid(lon, ch)[0]
        mz = x_g * fy - y_g * fx
        ax, ay, az = c.x_centre - ref[0], -ref[1], -ref[2]
        big_x += fx
        big_y += fy
        big_z += fz
        big_k += mx + ay * fz - az * fy
        big_m += my + az * fx - ax * fz
        big_n += mz + ax * fy - ay * fx
    return np.array([big_x, big_y, big_z, big_k, big_m, big_n])
