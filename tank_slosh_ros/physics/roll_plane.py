"""Roll-plane dynamics of a tank vehicle with moving liquid, valid through wheel lift.

Generalised coordinates ``q = [z_u, φ_u, φ_s, θ_1 ... θ_n]``:

- ``z_u``: heave of the axles (all groups form one rigid unsprung body), m, 0 at rest;
- ``φ_u``: absolute roll of the axles (tyre deflection), rad;
- ``φ_s``: absolute roll of the sprung body, pinned to the axles at the roll axis, rad;
- ``θ_i``: free-surface angle of the sloshing mass of compartment ``i`` in the tank frame, rad.

Roll angles are positive about +x (REP 103): the left side up, as in a left turn (``a_y > 0``).
The frame moves with the vehicle's ground-plane motion, so every mass feels the uniform field
``G = (-a_y, -g)`` (gravity plus the d'Alembert force of the lateral acceleration).

Lagrange's equations for point masses on rigid bodies, ``M(q) q̈ = Σ_k J_kᵀ (m_k G - m_k c_k) +
Q``, with the Jacobian ``J_k = ∂r_k/∂q`` and the convective acceleration ``c_k = J̇_k q̇`` of each
mass point, are written with exact trigonometry, so large angles stay right.  The tyres are
unilateral point springs and dampers at ``±T/2`` under each group's axle: a tyre whose
deflection goes negative carries no load, so the vehicle lifts its inner wheels and then tips
about its outer wheels without any change of model (Gillespie 1992, ch. 9).  The lateral tyre
forces act at road level (a rolling constraint, see ``_points``), so a rigid vehicle tipped by
``φ`` on its outer wheels balances ``a_y/g = (T/2 cos φ - h sin φ)/(h cos φ + T/2 sin φ)``.

Liquid cargo, per compartment (see ``slosh``): ``dynamic`` (a fixed mass at the section centre
and a sloshing mass on the scaled C.G. locus, with its own coordinate θ_i), ``quasi_static`` (the
whole liquid at the quasi-static centroid for the current lateral acceleration and roll, without
inertia of its own shift: the kineto-static model of Ranganathan et al.) or ``frozen`` (the
liquid as a rigid mass at its rest C.G. with the roll inertia of the liquid region).  The
quasi-static centroid is read from the C.G. locus ``Section.cg_locus`` tabulated once per fill
as the same periodic quintic spline as the slosh paths (``slosh._PeriodicCurve``; error below
1e-8 of the width for smooth sections).

Optionally (``longitudinal=True``, dynamic liquid only) each partly filled compartment also has
a longitudinal sloshing mass (``slosh.LongitudinalSlosh``) with the state ``(χ, χ̇)``, driven by
the longitudinal and body-vertical specific force at the tank centre; it is superposed on the
roll plane as in ``slosh.tank_wrench`` (it changes ``X``, ``Z`` and the pitch and yaw moments of
the liquid, not the roll-plane motion) and integrated by ``simulate.CoupledModel``.

The equations are evaluated by the compiled kernels of ``_kernels`` (their one implementation);
this class packs the parameters into the kernels' arrays and wraps them.
"""


from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np

from tank_slosh_ros.physics import _kernels as kn
from tank_slosh_ros.physics.sections import G0, Section
from tank_slosh_ros.physics.tank import Tank
from tank_slosh_ros.physics.vehicle import Vehicle, static_axle_loads

if TYPE_CHECKING:
    from tank_slosh_ros.physics.slosh import LateralSlosh, LongitudinalSlosh

__all__ = ['LiquidMode', 'MassPoints', 'RollPlaneModel', 'TyreForces']

LiquidMode = Literal['dynamic', 'quasi_static', 'frozen']

Road = tuple[float, float, float, float]
_FLAT: Road = (0.0, 0.0, 0.0, 0.0)

_ROLL_STOP_FACTOR = 10.0
"""Bump-stop stiffness beyond ``roll_stop`` as a multiple of the suspension roll stiffness."""

_CACHE_SIZE = 64
_cache: dict[tuple, object] = {}


def _cached(key: tuple, build):
    """``build()`` memoised on ``key`` in memory and on disk (``model_cache``).

    Slosh models and loci cost 0.1-0.5 s to build.
    """
    from tank_slosh_ros.model_cache import load_or_build

    try:
        hit = _cache.get(key)
    except TypeError:  # an unhashable section: no caching
        return build()
    if hit is None:
        if len(_cache) >= _CACHE_SIZE:
            _cache.clear()
        hit = _cache[key] = load_or_build(f'roll_plane_{key[0]}', key, build)
    return hit


def _defaults() -> tuple[float, float]:
    from tank_slosh_ros.physics import slosh

    return slosh.DEFAULT_DAMPING_RATIO, slosh.DEFAULT_QUADRATIC_DAMPING


def _lateral_slosh(section: Section, fill: float, length: float, density: float,
                   damping_ratio: float | None) -> LateralSlosh:
    """``LateralSlosh.from_section`` memoised; the masses scale with the compartment length."""
    from tank_slosh_ros.physics.slosh import LateralSlosh

    base = _cached(('lateral', section, fill, density, damping_ratio, _defaults()),
                   lambda: LateralSlosh.from_section(section, fill, length=length,
                                                     density=density,
                                                     damping_ratio=damping_ratio))
    if base.length == length:
        return base
    scale = length / base.length  # a prismatic compartment: masses per unit length
    return dataclasses.replace(base, length=length, mass=base.mass * scale,
                               m0=base.m0 * scale, m1=base.m1 * scale)


def _longitudinal_slosh(section: Section, fill: float, length: float, density: float,
                        damping_ratio: float | None) -> LongitudinalSlosh:
    """``LongitudinalSlosh.from_section`` memoised."""
    from tank_slosh_ros.physics.slosh import LongitudinalSlosh

    return _cached(('longitudinal', section, fill, length, density, damping_ratio, _defaults()),
                   lambda: LongitudinalSlosh.from_section(section, fill, length,
                                                          density=density,
                                                          damping_ratio=damping_ratio))


def _locus_coefficients(section: Section, fill: float) -> np.ndarray:
    """Spline table ``(n, 3, 6)`` of the quasi-static C.G. locus ``(y, z)(θ)`` (tank frame)."""
    from tank_slosh_ros.physics import slosh

    def build() -> np.ndarray:
        theta = slosh._grid(slosh._check_nodes(section, None))
        c = section.cg_locus(fill, theta)
        return slosh._PeriodicCurve(c[:, 0], c[:, 1])._coef

    return _cached(('locus', section, fill), build)


@dataclass(frozen=True)
class TyreForces:
    """Vertical tyre forces, N, per axle group: ``left[i]``, ``right[i]`` (>= 0)."""

    left: np.ndarray
    right: np.ndarray

    @property
    def ltr(self) -> float:
        """Overall load transfer ratio ``(ΣF_R - ΣF_L)/(ΣF_R + ΣF_L)``, in [-1, 1]."""
        total = self.left.sum() + self.right.sum()
        return float((self.right.sum() - self.left.sum()) / total) if total > 0 else 0.0

    @property
    def ltr_groups(self) -> np.ndarray:
        """Load transfer ratio per axle group."""
        total = self.left + self.right
        return np.where(total > 0, (self.right - self.left) / np.where(total > 0, total, 1), 0)


@dataclass(frozen=True)
class MassPoints:
    """The roll plane's point masses at one ``(q, q̇)``, ``k`` of them.

    Attributes:
        mass: ``(k,)`` kg.
        position: ``(k, 2)`` ``(y, z)`` in the roll-plane frame (road at ``z = 0``), m.
        jacobian: ``(k, 2, n)`` ``∂r/∂q`` (m, m/rad).
        convective: ``(k, 2)`` ``J̇ q̇``, m/s² (``r̈ = J q̈ + c``).
        dynamic: ``(k,)`` False for liquid masses fixed on the sprung body (already in its
            aggregate): the dynamics use the points where this is True.
        compartment: ``(k,)`` compartment index of a liquid mass, -1 for axles and sprung body.
    """

    mass: np.ndarray
    position: np.ndarray
    jacobian: np.ndarray
    convective: np.ndarray
    dynamic: np.ndarray
    compartment: np.ndarray


@dataclass(frozen=True)
class _Liquid:
    """Per-compartment liquid representation in the roll plane."""

    fixed_mass: float  # kg, rigidly on the sprung body at the section centre (or rest C.G.)
    fixed_point: tuple[float, float]  # (y, z) in the tank frame, m
    fixed_inertia: float  # kg·m² about fixed_point (frozen liquid only)
    slosh: LateralSlosh | None  # dynamic: the sloshing mass on its path
    total_mass: float


def _vec(x, n: int | None = None, name: str = 'array') -> np.ndarray:
    a = np.ascontiguousarray(x, dtype=np.float64)
    if n is not None and a.shape != (n,):
        raise ValueError(f'{name} must have shape ({n},), got {a.shape}')
    return a


class RollPlaneModel:
    """The roll-plane equations of one vehicle with one tank and its fills.

    Build with ``RollPlaneModel(vehicle, tank, liquid=...)``; then ``accelerations`` is the
    right-hand side and ``rest_state`` the equilibrium at rest.

    Args:
        vehicle: The vehicle.
        tank: The tank with its fills.
        liquid: ``dynamic``, ``quasi_static`` or ``frozen`` (module docstring).
        damping_ratio: Slosh damping ratio override (``None``: the slosh model's default).
        g: Gravity, m/s².
        longitudinal: Also build the longitudinal sloshing masses (dynamic liquid only; see the
            module docstring); their states are integrated by ``simulate.CoupledModel``.

    Attributes:
        n_slosh: Number of sloshing coordinates θ_i (dynamic compartments partly filled).
        n_lon: Number of longitudinal slosh coordinates χ_i (0 unless ``longitudinal``).
        axle_loads: Static vertical load per axle group at rest, N.
        total_mass: Whole vehicle with liquid, kg.
        cg_x: x of the whole vehicle's C.G., m.
        cg_height: Height of the whole vehicle's C.G. at rest, m.

    """

    def __init__(self, vehicle: Vehicle, tank: Tank, *, liquid: LiquidMode = 'dynamic',
                 damping_ratio: float | None = None, g: float = G0,
                 longitudinal: bool = False) -> None:
        if liquid not in ('dynamic', 'quasi_static', 'frozen'):
            raise ValueError(f"liquid must be 'dynamic', 'quasi_static' or 'frozen', got "
                             f'{liquid!r}')
        self.vehicle, self.tank, self.liquid_mode, self.g = vehicle, tank, liquid, g
        self._liquids = [self._compartment_liquid(i, liquid, damping_ratio)
                         for i in range(len(tank.compartments))]
        self._slosh = [(i, lq.slosh) for i, lq in enumerate(self._liquids) if lq.slosh]
        self.n_slosh = len(self._slosh)
        self._lon: list[tuple[int, LongitudinalSlosh]] = []
        if longitudinal and liquid == 'dynamic':
            for i, c in enumerate(tank.compartments):
                if 0.0 < c.fill < 1.0:
                    lon = _longitudinal_slosh(tank.section, c.fill, c.length, tank.density,
                                              damping_ratio)
                    if lon.curve is not None:
                        self._lon.append((i, lon))
        self.n_lon = len(self._lon)
        v = vehicle
        h_r = v.roll_axis_height
        t = np.array([0.0, v.tank_centre_height - h_r])  # tank centre relative to pin
        # The rigid sprung aggregate: sprung mass plus every fixed liquid mass.
        parts = [(v.sprung_mass, np.array([0.0, v.sprung_cg_height - h_r]),
                  v.sprung_roll_inertia)]
        parts += [(lq.fixed_mass, t + np.array(lq.fixed_point), lq.fixed_inertia)
                  for lq in self._liquids if lq.fixed_mass > 0.0]
        m_s = sum(m for m, _, _ in parts)
        w_s = sum(m * w for m, w, _ in parts) / m_s
        i_s = sum(i + m * float((w - w_s) @ (w - w_s)) for m, w, i in parts)
        groups = v.axle_groups
        xs = [(v.sprung_mass, v.sprung_cg_x)] + [
            (lq.total_mass, tank.compartments[i].x_centre + v.tank_x_front)
            for i, lq in enumerate(self._liquids)]
        self.axle_loads = static_axle_loads(v, xs, g=g)
        kt = np.array([a.tyre_stiffness for a in groups])
        self._deflection0 = 0.5 * self.axle_loads / kt
        self.total_mass = v.sprung_mass + v.unsprung_mass + \
            sum(lq.total_mass for lq in self._liquids)
        self.cg_x = (sum(m * x for m, x in xs) + sum(a.unsprung_mass * a.x for a in groups)) \
            / self.total_mass
        header = np.zeros(kn.RP_HEADER)
        header[kn.RP_G] = g
        header[kn.RP_M_U] = v.unsprung_mass
        header[kn.RP_I_U] = v.unsprung_roll_inertia
        header[kn.RP_M_S], header[kn.RP_W_SY], header[kn.RP_W_SZ] = m_s, w_s[0], w_s[1]
        header[kn.RP_I_S] = i_s
        header[kn.RP_H_ROLL] = h_r
        header[kn.RP_H_UNSPRUNG] = v.unsprung_cg_height
        header[kn.RP_TANK_Z] = t[1]
        header[kn.RP_K_ROLL] = v.suspension_roll_stiffness
        header[kn.RP_C_ROLL] = v.suspension_roll_damping
        header[kn.RP_STOP] = v.roll_stop
        header[kn.RP_STOP_FACTOR] = _ROLL_STOP_FACTOR
        header[kn.RP_N_GROUPS] = len(groups)
        header[kn.RP_N_Q] = self.n_coordinates
        header[kn.RP_N_LON] = self.n_lon
        self._rp = np.concatenate([header, [a.track for a in groups], kt,
                                   [a.tyre_damping for a in groups], self._deflection0])
        self._lq, self._cf = self._liquid_table(damping_ratio)
        self.cg_height = self._cg_height(self.rest_state())

    # -- construction -------------------------------------------------------------------------
    def _compartment_liquid(self, i: int, mode: LiquidMode, damping_ratio: float | None
                            ) -> _Liquid:
        comp, sec = self.tank.compartments[i], self.tank.section
        mass = self.tank.liquid_mass(i)
        if comp.fill in (0.0, 1.0) or mode == 'frozen':
            if comp.fill in (0.0, 1.0):
                point = (0.0, 0.0)
                j = self.tank.density * comp.length * sec.polar_moment * comp.fill
            else:
                r = sec.liquid_region(comp.fill, 0.0, G0)
                point, j = (r.y, r.z), self.tank.density * comp.length * r.j_polar
            return _Liquid(mass, point, j, None, mass)
        if mode == 'quasi_static':
            return _Liquid(0.0, (0.0, 0.0), 0.0, None, mass)
        slosh = _lateral_slosh(sec, comp.fill, comp.length, self.tank.density, damping_ratio)
        return _Liquid(slosh.m0, tuple(slosh.fixed_mass_position), 0.0, slosh, mass)

    def _liquid_table(self, damping_ratio: float | None) -> tuple[np.ndarray, np.ndarray]:
        """The kernels' liquid table ``lq`` and path coefficients ``cf`` (``_kernels``)."""
        tank = self.tank
        lq = np.zeros((len(tank.compartments), kn.LQ_COLS))
        curves: list[np.ndarray] = []
        coord = {i: 3 + k for k, (i, _) in enumerate(self._slosh)}
        for i, liquid in enumerate(self._liquids):
            row = lq[i]
            row[kn.LQ_X] = self.vehicle.tank_x_front + tank.compartments[i].x_centre
            row[kn.LQ_MASS] = liquid.total_mass
            row[kn.LQ_FIXED_M] = liquid.fixed_mass
            row[kn.LQ_FIXED_Y], row[kn.LQ_FIXED_Z] = liquid.fixed_point
            if liquid.slosh is not None:
                s = liquid.slosh
                row[kn.LQ_KIND], row[kn.LQ_MOVE_M] = kn.KIND_SLOSH, s.m1
                row[kn.LQ_CURVE], row[kn.LQ_COORD] = len(curves), coord[i]
                row[kn.LQ_ZETA], row[kn.LQ_OMEGA] = s.damping_ratio, s.omega1
                row[kn.LQ_KAPPA] = s.quadratic_damping
                curves.append(s.curve._coef)
            elif liquid.fixed_mass == 0.0 and liquid.total_mass > 0.0:
                row[kn.LQ_KIND], row[kn.LQ_MOVE_M] = kn.KIND_QUASI_STATIC, liquid.total_mass
                row[kn.LQ_CURVE] = len(curves)
                curves.append(_locus_coefficients(tank.section,
                                                  tank.compartments[i].fill))
        for k, (i, lon) in enumerate(self._lon):
            row = lq[i]
            row[kn.LQ_LON], row[kn.LQ_LON_STATE] = 1.0, k
            row[kn.LQ_LON_M0], row[kn.LQ_LON_M1] = lon.m0, lon.m1
            row[kn.LQ_LON_X0], row[kn.LQ_LON_Z0] = lon.fixed_mass_position
            row[kn.LQ_LON_ZETA], row[kn.LQ_LON_OMEGA] = lon.damping_ratio, lon.omega1
            row[kn.LQ_LON_KAPPA] = lon.quadratic_damping
            row[kn.LQ_LON_CURVE] = len(curves)
            curves.append(lon.curve._coef)
        if not curves:
            return lq, np.zeros((1, 1, 3, 6))
        sizes = {c.shape for c in curves}
        if len(sizes) != 1:
            raise ValueError(f'path tables of one tank must share their node count, got {sizes}')
        return lq, np.ascontiguousarray(np.stack(curves), dtype=np.float64)

    @property
    def kernel_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(rp, lq, cf)``: the parameter arrays of the ``_kernels`` functions."""
        return self._rp, self._lq, self._cf

    @property
    def static_deflection(self) -> float:
        """Largest static tyre deflection at rest, m (the natural scale of the heave)."""
        return float(self._deflection0.max())

    @property
    def n_coordinates(self) -> int:
        """Length of ``q``: 3 vehicle coordinates plus ``n_slosh``."""
        return 3 + self.n_slosh

    def rest_state(self) -> np.ndarray:
        """``[q, q̇]`` at rest on level ground (all zero: θ = 0 is the level surface)."""
        return np.zeros(2 * self.n_coordinates)

    @property
    def slosh_compartments(self) -> list[tuple[int, LateralSlosh]]:
        """``(compartment index, slosh model)`` of each sloshing coordinate θ_k, in order."""
        return list(self._slosh)

    @property
    def longitudinal_compartments(self) -> list[tuple[int, LongitudinalSlosh]]:
        """``(compartment index, longitudinal model)`` of each coordinate χ_k, in order."""
        return list(self._lon)

    # -- kinematics ---------------------------------------------------------------------------
    def mass_points(self, q: np.ndarray, qd: np.ndarray, a_y: float = 0.0) -> MassPoints:
        """Every point mass with its position, Jacobian and convective acceleration.

        Args:
            q: Coordinates ``[z_u, φ_u, φ_s, θ...]`` (m, rad).
            qd: Their rates (m/s, rad/s).
            a_y: Lateral acceleration, m/s² (places the quasi-static liquid).
        """
        n = self.n_coordinates
        q, qd = _vec(q, n, 'q'), _vec(qd, n, 'qd')
        k_max = kn.n_points(self._lq)
        pm, pr = np.empty(k_max), np.empty((k_max, 2))
        pj, pc = np.empty((k_max, 2, n)), np.empty((k_max, 2))
        flag, comp = np.empty(k_max, dtype=np.int64), np.empty(k_max, dtype=np.int64)
        k = kn.mass_points(self._rp, self._lq, self._cf, q, qd, float(a_y), pm, pr, pj, pc,
                           flag, comp)
        return MassPoints(pm[:k], pr[:k], pj[:k], pc[:k], flag[:k] != kn.POINT_FIXED_LIQUID,
                          comp[:k])

    def _cg_height(self, state: np.ndarray) -> float:
        n = self.n_coordinates
        pts = self.mass_points(state[:n], state[n:], 0.0)
        m = pts.mass[pts.dynamic]
        return float(m @ pts.position[pts.dynamic, 1] / m.sum())

    def liquid_positions(self, state: np.ndarray, a_y: float = 0.0) -> list[np.ndarray]:
        """Positions (y, z) in the roll-plane frame of every point mass (axle, sprung, liquid)."""
        n = self.n_coordinates
        pts = self.mass_points(state[:n], state[n:], a_y)
        return list(pts.position[pts.dynamic])

    # -- tyres --------------------------------------------------------------------------------
    def raw_tyre_forces(self, q: np.ndarray, qd: np.ndarray, road: Road = _FLAT
                        ) -> dict[str, np.ndarray]:
        """Spring-damper forces of the tyres before the unilateral clip, N (negative: lifted).

        Their zero crossings are the wheel-lift events.
        """
        ng = len(self.vehicle.axle_groups)
        raw, lever = np.empty((2, ng)), np.empty((2, ng))
        kn.tyre_springs(self._rp, _vec(q), _vec(qd), _vec(road, 4, 'road'), raw, lever)
        return {'left': raw[0], 'right': raw[1]}

    def tyre_forces(self, q: np.ndarray, qd: np.ndarray, road: Road = _FLAT) -> TyreForces:
        """Vertical tyre forces from the axle pose and the road under each side.

        Args:
            q: Coordinates.
            qd: Their rates.
            road: ``(z_left, z_right, ż_left, ż_right)`` road heights and rates, m, m/s.

        """
        raw = self.raw_tyre_forces(q, qd, road)
        return TyreForces(np.maximum(raw['left'], 0.0), np.maximum(raw['right'], 0.0))

    # -- dynamics -----------------------------------------------------------------------------
    def generalised_forces(self, q: np.ndarray, qd: np.ndarray, a_y: float, road: Road = _FLAT
                           ) -> tuple[np.ndarray, np.ndarray, TyreForces]:
        """Mass matrix and right-hand side of Lagrange's equations ``M q̈ = Q``.

        Args:
            q: Coordinates ``[z_u, φ_u, φ_s, θ...]`` (m, rad).
            qd: Their rates (m/s, rad/s).
            a_y: Lateral acceleration of the vehicle frame, m/s² (+left).
            road: Road heights and rates under the left and right wheels (m, m/s).

        Returns:
            ``(M, Q, tyre forces)``; at a static equilibrium ``Q = 0`` with ``q̇ = 0``.
        """
        n = self.n_coordinates
        mass, rhs = np.empty((n, n)), np.empty(n)
        tyres = np.empty((2, len(self.vehicle.axle_groups)))
        kn.roll_system(self._rp, self._lq, self._cf, _vec(q, n, 'q'), _vec(qd, n, 'qd'),
                       float(a_y), _vec(road, 4, 'road'), mass, rhs, tyres)
        return mass, rhs, TyreForces(tyres[0], tyres[1])

    def accelerations(self, q: np.ndarray, qd: np.ndarray, a_y: float, road: Road = _FLAT
                      ) -> tuple[np.ndarray, TyreForces]:
        """Solve Lagrange's equations for ``q̈`` (arguments as ``generalised_forces``).

        Returns:
            ``(q̈, tyre forces)``.
        """
        n = self.n_coordinates
        tyres = np.empty((2, len(self.vehicle.axle_groups)))
        qdd = kn.roll_accelerations(self._rp, self._lq, self._cf, _vec(q, n, 'q'),
                                    _vec(qd, n, 'qd'), float(a_y), _vec(road, 4, 'road'),
                                    tyres)
        return qdd, TyreForces(tyres[0], tyres[1])

    def derivatives(self, state: np.ndarray, a_y: float, road: Road = _FLAT) -> np.ndarray:
        """``d/dt [q, q̇]`` for the state ``[q, q̇]`` (for ``solve_ivp``)."""
        n = self.n_coordinates
        qdd, _ = self.accelerations(state[:n], state[n:], a_y, road)
        return np.concatenate([state[n:], qdd])

    def liquid_wrench(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, a_y: float,
                      a_x: float = 0.0, *, longitudinal: tuple | None = None
                      ) -> dict[str, float]:
        """Force and moment of the liquid on the vehicle, body axes, about ``base_link``.

        Each liquid mass pushes on the tank with ``m (G - r̈)``, ``G = (-a_y, -g)``,
        ``r̈ = J q̈ + c``; forces are turned into the rolled body axes.  Longitudinally the
        liquid moves with the tank (``X = -m a_x``, a rigid-cargo approximation) unless
        ``longitudinal`` gives the longitudinal slosh states; its pitch and yaw moments use
        each compartment's x position.

        Args:
            q: Coordinates.
            qd: Rates.
            qdd: Accelerations (from ``accelerations``).
            a_y: Lateral acceleration of the vehicle frame, m/s².
            a_x: Longitudinal acceleration, m/s².
            longitudinal: ``(χ, χ̇, χ̈)`` arrays of ``n_lon`` (rad, rad/s, rad/s²), or ``None``
                (required when ``n_lon > 0``).

        Returns:
            ``X_liq, Y_liq, Z_liq`` (N) and ``K_liq, M_liq, N_liq`` (N·m).
        """
        n = self.n_coordinates
        if self.n_lon and longitudinal is None:
            raise ValueError('this model has longitudinal slosh states: pass longitudinal=')
        chi, dchi, ddchi = (np.zeros(0),) * 3 if longitudinal is None else (
            _vec(v, self.n_lon, 'longitudinal state') for v in longitudinal)
        out = np.empty(6)
        kn.liquid_wrench(self._rp, self._lq, self._cf, _vec(q, n, 'q'), _vec(qd, n, 'qd'),
                         _vec(qdd, n, 'qdd'), float(a_y), float(a_x), chi, dchi, ddchi, out)
        return dict(zip(('X_liq', 'Y_liq', 'Z_liq', 'K_liq', 'M_liq', 'N_liq'),
                        map(float, out), strict=True))
