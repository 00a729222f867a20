"""Coupled vehicle and slosh simulation of a manoeuvre (``tank-slosh simulate``).

The yaw plane (``vehicle.yaw_plane_derivatives``) gives the lateral acceleration
``a_y = v̇ + u r`` that drives the roll plane (``roll_plane.RollPlaneModel``) with its liquid;
the coupling is one way (the roll and slosh motion do not feed back into the tyre side forces,
the usual simplification of roll-plane rollover models).  Both are integrated by the
Dormand-Prince RK45 of ``scipy.integrate.solve_ivp`` (reproduced to round-off by the compiled
pieces of ``_kernels``: same tableau, error norm, step control, initial step and quartic dense
output; only the manoeuvre's inputs are evaluated in Python) with events at every wheel lift and
a terminal event at rollover (sprung roll beyond ``ROLLED_OVER`` rad), so a simulated rollover is
ground truth rather than a failure.

State ``x = [yaw plane..., q..., q̇..., χ..., χ̇...]``: the yaw-plane state of
``yaw_plane.YawPlane`` (ground position, heading, speeds, yaw rates, articulation), the
roll-plane coordinates and rates, then (dynamic liquid with ``longitudinal=True``, the default)
the longitudinal slosh angles and rates of the partly filled compartments (``roll_plane``).
The longitudinal slosh does not act back on the vehicle (its speed is prescribed and the roll
plane has no pitch); the longitudinal specific force it sees is the commanded ``u̇`` (the
second-order ``-v r`` and yaw-centripetal terms along the tank are left out).

``brentq`` (event location) is imported by ``run``: the estimator's ``CoupledModel``
never integrates here, so it leaves scipy.optimize unimported.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from tank_slosh_ros.physics import _kernels as kn
from tank_slosh_ros.physics.manoeuvres import Manoeuvre
from tank_slosh_ros.physics.roll_plane import LiquidMode, RollPlaneModel
from tank_slosh_ros.physics.sections import G0
from tank_slosh_ros.physics.tank import Tank
from tank_slosh_ros.physics.vehicle import Vehicle
from tank_slosh_ros.physics.yaw_plane import YawPlane

__all__ = ['ROLLED_OVER', 'CoupledModel', 'SimulationResult', 'simulate', 'state_tolerances']

ROLLED_OVER = kn.ROLLED_OVER
"""Sprung roll angle (rad, 57°) taken as a completed rollover: the simulation stops there."""

_EPS = float(np.finfo(float).eps)

_SPEED_BIN = 0.5
"""Speed resolution of ``CoupledModel.fastest_rate``'s cache, m/s."""

_MIN_SPEED = 0.5
"""Lowest speed ``fastest_rate`` linearises at, m/s (the yaw plane's own floor, ``u_eff``)."""


@dataclass
class SimulationResult:
    """Time histories of a simulated manoeuvre (SI units, REP 103 signs).

    Attributes:
        t: Sample times, s.
        columns: Named time series, each ``len(t)`` long (see ``CoupledModel.outputs``).
        wheel_lift: ``(time s, axle group, side)`` of every inner-wheel lift-off.
        rolled_over: Whether the sprung roll reached ``ROLLED_OVER``.
        manoeuvre: Its name.
        states: The model states at ``t``, ``(len(t), n_states)`` (``CoupledModel`` layout).
    """

    t: np.ndarray
    columns: dict[str, np.ndarray]
    wheel_lift: list[tuple[float, str, str]] = field(default_factory=list)
    rolled_over: bool = False
    manoeuvre: str = ''
    states: np.ndarray | None = None

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]


class CoupledModel:
    """Yaw plane plus roll plane with liquid, as one ODE right-hand side.

    Args:
        vehicle: The vehicle.
        tank: The tank with its fills.
        liquid: Liquid model, see ``roll_plane``.
        damping_ratio: Slosh damping ratio override (``None``: the slosh model's default).
        g: Gravity, m/s².
        longitudinal: Longitudinal slosh states for the dynamic liquid (module docstring).
    """

    def __init__(self, vehicle: Vehicle, tank: Tank, *, liquid: LiquidMode = 'dynamic',
                 damping_ratio: float | None = None, g: float = G0,
                 longitudinal: bool = True) -> None:
        self.vehicle, self.tank, self.g = vehicle, tank, g
        self.roll = RollPlaneModel(vehicle, tank, liquid=liquid, damping_ratio=damping_ratio,
                                   g=g, longitudinal=longitudinal)
        groups = vehicle.axle_groups
        trailer = vehicle.trailer
        self.yaw = YawPlane(
            axle_x=np.array([a.x for a in groups]),
            cornering=np.array([a.cornering_stiffness for a in groups]),
            steered=np.array([a.steered for a in groups]),
            on_trailer=np.array([a.on_trailer for a in groups]),
            axle_loads=self.roll.axle_loads, friction=vehicle.friction,
            masses=self._yaw_masses(), hitch_x=trailer.hitch_x if trailer else None)
        self.n_yaw = self.yaw.n_states
        self.n_lon = self.roll.n_lon
        self._arrays = (self.yaw.kernel_array, *self.roll.kernel_arrays)
        self._stiffness: dict[int, tuple[float, float]] = {}  # _rates per speed bin

    def _yaw_masses(self) -> list[tuple[float, float, float, bool]]:
        """Rigid parts ``(m, x, own yaw inertia, on the semitrailer)`` for the yaw plane."""
        v, t = self.vehicle, self.tank
        trailer = v.trailer
        parts = [(a.unsprung_mass, a.x, 0.0, a.on_trailer) for a in v.axle_groups]
        if trailer is None:
            parts.append((v.sprung_mass, v.sprung_cg_x, v.yaw_inertia, False))
        else:
            m_tr = v.sprung_mass - trailer.sprung_mass
            x_tr = (v.sprung_mass * v.sprung_cg_x - trailer.sprung_mass * trailer.sprung_cg_x) \
                / m_tr
            parts += [(m_tr, x_tr, v.yaw_inertia, False),
                      (trailer.sprung_mass, trailer.sprung_cg_x, trailer.yaw_inertia, True)]
        for i, c in enumerate(t.compartments):
            m = t.liquid_mass(i)
            if m > 0.0:
                # The liquid turns with its tank in yaw: a frozen block (sloshing in yaw is
                # not modelled).
                parts.append((m, v.tank_x_front + c.x_centre,
                              m * (c.length**2 + t.section.width**2) / 12.0,
                              trailer is not None))
        return parts

    @property
    def kernel_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(yp, rp, lq, cf)``: the parameter arrays of the ``_kernels`` functions."""
        return self._arrays

    @property
    def n_states(self) -> int:
        """State length: yaw-plane states, ``2 n`` roll-plane and ``2 n_lon`` longitudinal."""
        return self.n_yaw + 2 * self.roll.n_coordinates + 2 * self.n_lon

    def initial_state(self, speed: float) -> np.ndarray:
        """At rest in the roll plane, driving straight at ``speed`` m/s."""
        x = np.zeros(self.n_states)
        x[:self.n_yaw] = self.yaw.initial_state(speed)
        return x

    def inputs(self, t: float, x: np.ndarray, manoeuvre: Manoeuvre) -> tuple[float, float]:
        """Road-wheel angle (rad) and longitudinal acceleration (m/s²) at ``t``."""
        if manoeuvre.driver is not None:
            delta = manoeuvre.driver.steer(x[0], x[1], x[2], x[3])
        else:
            delta = manoeuvre.steer(t)
        return float(delta), float(kn.effective_accel(float(x[3]), float(manoeuvre.accel(t))))

    def input_row(self, t: float, x: np.ndarray, manoeuvre: Manoeuvre) -> list[float]:
        """The kernels' inputs ``[δ, a_x, z_L, z_R, ż_L, ż_R]`` at ``t`` (rad, m/s², m, m/s)."""
        delta, a_x = self.inputs(t, x, manoeuvre)
        return [delta, a_x, *manoeuvre.road(t)]

    def fastest_rate(self, speed: float) -> float:
        """Largest eigenvalue modulus ``|λ|max`` (1/s) of the model linearised at ``speed``.

        ``fastest_rate_at`` about straight driving at rest in the roll plane, cached per
        ``_SPEED_BIN`` of speed and evaluated at the bin's lower edge (at least
        ``_MIN_SPEED``), where the yaw modes, whose rates scale like ``1/u``, are the fastest.

        Args:
            speed: Forward speed, m/s.

        Returns:
            ``|λ|max``, 1/s.
        """
        return self._rates(speed)[0]

    def fastest_yaw_rate(self, speed: float) -> float:
        """``|λ|max`` (1/s) of the yaw plane alone, linearised as ``fastest_rate``.

        The block of its dynamic states ``v, r (, γ, r_2)`` of the same Jacobian: the yaw
        plane does not see the roll plane (one-way coupling, ``kn.coupled_rhs``), so these are
        its own modes (``X, Y, ψ, u`` enter nowhere or are held).

        Args:
            speed: Forward speed, m/s.

        Returns:
            ``|λ|max`` of the yaw plane, 1/s.
        """
        return self._rates(speed)[1]

    def _rates(self, speed: float) -> tuple[float, float]:
        key = math.floor(max(float(speed), _MIN_SPEED) / _SPEED_BIN)
        if key not in self._stiffness:
            x0 = self.initial_state(max(key * _SPEED_BIN, _MIN_SPEED))
            jac = self._jacobian(x0, np.zeros(6))
            yaw = jac[4:self.n_yaw, 4:self.n_yaw]
            self._stiffness[key] = (float(np.max(np.abs(np.linalg.eigvals(jac)))),
                                    float(np.max(np.abs(np.linalg.eigvals(yaw)))))
        return self._stiffness[key]

    def fastest_rate_at(self, x: np.ndarray, u: np.ndarray) -> float:
        """``|λ|max`` (1/s) of the right-hand side linearised at state ``x`` and inputs ``u``.

        The Jacobian with the longitudinal slosh frozen (as in the prediction,
        ``_kernels.prediction_rhs``) by forward differences of relative size 1e-6.

        Args:
            x: State (this model's layout).
            u: Kernel inputs ``[δ, a_x, z_L, z_R, ż_L, ż_R]`` (``input_row``).

        Returns:
            ``|λ|max``, 1/s.
        """
        return float(np.max(np.abs(np.linalg.eigvals(self._jacobian(x, u)))))

    def _jacobian(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        x0 = self._state(x)
        u = np.asarray(u, dtype=np.float64)
        m = x0.size
        f0 = np.empty(m)
        kn.prediction_rhs(*self._arrays, x0, u, f0)
        jac = np.empty((m, m))
        f = np.empty(m)
        for j in range(m):
            xj = x0.copy()
            e = 1e-6 * max(1.0, abs(x0[j]))
            xj[j] += e
            kn.prediction_rhs(*self._arrays, xj, u, f)
            jac[:, j] = (f - f0) / e
        return jac

    def split(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(yaw-plane state, q, q̇)`` views of a state vector."""
        n, k = self.roll.n_coordinates, self.n_yaw
        return x[:k], x[k:k + n], x[k + n:k + 2 * n]

    def split_longitudinal(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(χ, χ̇)`` views of a state vector: longitudinal slosh angles (rad) and rates."""
        o, m = self.n_yaw + 2 * self.roll.n_coordinates, self.n_lon
        return x[o:o + m], x[o + m:o + 2 * m]

    def _state(self, x: np.ndarray) -> np.ndarray:
        x = np.ascontiguousarray(x, dtype=np.float64)
        if x.shape != (self.n_states,):
            raise ValueError(f'state must have shape ({self.n_states},), got {x.shape}')
        return x

    def rhs(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """``ẋ`` for the state ``x`` and kernel inputs ``u`` (``input_row``)."""
        dx = np.empty(self.n_states)
        kn.coupled_rhs(*self._arrays, self._state(x), np.asarray(u, dtype=np.float64), dx)
        return dx

    def derivatives(self, t: float, x: np.ndarray, manoeuvre: Manoeuvre) -> np.ndarray:
        """``ẋ`` for ``solve_ivp``."""
        return self.rhs(x, self.input_row(t, x, manoeuvre))

    def outputs(self, t: float, x: np.ndarray, manoeuvre: Manoeuvre) -> dict[str, float]:
        """Derived quantities of one sample.

        Keys: ``X, Y, psi, u, v, r`` (tractor or vehicle C.G.: m, rad, m/s, rad/s), for a
        semitrailer also ``gamma`` (articulation, rad) and ``r_trailer`` (rad/s); ``delta``
        (road-wheel angle, rad), ``a_x``, ``a_y`` (m/s²), ``z_u`` (m), ``phi_u``, ``phi_s``
        (rad), ``theta_<i>`` (slosh angle of compartment i, rad), ``chi_<i>`` (longitudinal
        slosh angle, rad, positive with the liquid moved rearward), ``Fz_<group>_L/R`` (N),
        ``ltr``, ``ltr_<group>``, and the liquid's force and moment on the vehicle about the
        ``base_link`` origin in body axes: ``X_liq, Y_liq, Z_liq`` (N), ``K_liq, M_liq,
        N_liq`` (N·m).
        """
        x = self._state(x)
        cols = self.output_columns(np.array([float(t)]), x[None, :],
                                   np.array([self.input_row(t, x, manoeuvre)]))
        return {k: float(v[0]) for k, v in cols.items()}

    def output_columns(self, t: np.ndarray, xs: np.ndarray, us: np.ndarray
                       ) -> dict[str, np.ndarray]:
        """``outputs`` of many samples at once: states ``xs (m, n_states)``, inputs ``us (m, 6)``.

        Returns:
            Columns named as in ``outputs``, each of shape ``(m,)``.
        """
        xs = np.ascontiguousarray(xs, dtype=np.float64)
        us = np.ascontiguousarray(us, dtype=np.float64)
        groups = self.vehicle.axle_groups
        ng = len(groups)
        derived = np.empty((len(xs), 8 + 2 * ng))
        kn.coupled_outputs(*self._arrays, xs, us, derived)
        k, n = self.n_yaw, self.roll.n_coordinates
        names = ('X', 'Y', 'psi', 'u', 'v', 'r', 'gamma', 'r_trailer')
        out = {name: xs[:, j].copy() for j, name in enumerate(names[:k])}
        out.update(delta=us[:, 0].copy(), a_x=derived[:, 0], a_y=derived[:, 1],
                   z_u=xs[:, k].copy(), phi_u=xs[:, k + 1].copy(), phi_s=xs[:, k + 2].copy())
        for j, (i, _) in enumerate(self.roll.slosh_compartments):
            out[f'theta_{i}'] = xs[:, k + 3 + j].copy()
        for j, (i, _) in enumerate(self.roll.longitudinal_compartments):
            out[f'chi_{i}'] = xs[:, k + 2 * n + j].copy()
        left, right = derived[:, 2:2 + ng], derived[:, 2 + ng:2 + 2 * ng]
        for g, group in enumerate(groups):
            out[f'Fz_{group.name}_L'] = left[:, g]
            out[f'Fz_{group.name}_R'] = right[:, g]
            total = left[:, g] + right[:, g]
            out[f'ltr_{group.name}'] = np.where(
                total > 0, (right[:, g] - left[:, g]) / np.where(total > 0, total, 1.0), 0.0)
        total = left.sum(axis=1) + right.sum(axis=1)
        out['ltr'] = np.where(total > 0, (right.sum(axis=1) - left.sum(axis=1))
                              / np.where(total > 0, total, 1.0), 0.0)
        for j, name in enumerate(('X_liq', 'Y_liq', 'Z_liq', 'K_liq', 'M_liq', 'N_liq')):
            out[name] = derived[:, 2 + 2 * ng + j]
        return out

    def event_labels(self) -> list[tuple[str, str]]:
        """``(group, side)`` of each wheel-lift event, in ``_kernels.event_values`` order."""
        return [(a.name, side) for a in self.vehicle.axle_groups for side in ('left', 'right')]


def _rms(x: np.ndarray) -> float:
    return float(np.linalg.norm(x) / x.size**0.5)


class _Integrator:
    """``solve_ivp(method='RK45', t_eval=..., events=...)`` on the compiled pieces.

    The step control, initial step, event location (``brentq`` on the dense output, tolerance
    ``4 eps``) and sampling follow ``scipy.integrate.solve_ivp`` (scipy 1.17) statement by
    statement; the stages, error norms, event functions and dense output run in ``_kernels``.
    """

    def __init__(self, model: CoupledModel, manoeuvre: Manoeuvre, *, rtol: float,
                 atol: np.ndarray, max_step: float) -> None:
        self.model, self.manoeuvre = model, manoeuvre
        self.arrays = model.kernel_arrays
        self.rtol, self.atol, self.max_step = float(rtol), atol, float(max_step)
        self.ny = model.n_yaw
        self.open_loop = manoeuvre.driver is None
        n = model.n_states
        self.k_stages = np.empty((kn.RK_STAGES + 1, n))
        self.us = np.zeros((kn.RK_STAGES + 1, 6))
        self.stage = np.empty(n)
        self.one = np.empty((1, n))

    def _row(self, t: float, x: np.ndarray) -> list[float]:
        return self.model.input_row(t, x, self.manoeuvre)

    def _rhs(self, t: float, x: np.ndarray, out: np.ndarray) -> None:
        kn.coupled_rhs(*self.arrays, x, np.array(self._row(t, x)), out)

    def _initial_step(self, t0: float, y0: np.ndarray, f0: np.ndarray, t_bound: float) -> float:
        """``scipy.integrate._ivp.common.select_initial_step`` (order 4)."""
        interval = abs(t_bound - t0)
        if interval == 0.0:
            return 0.0
        scale = self.atol + np.abs(y0) * self.rtol
        d0, d1 = _rms(y0 / scale), _rms(f0 / scale)
        h0 = 1e-6 if d0 < 1e-5 or d1 < 1e-5 else 0.01 * d0 / d1
        h0 = min(h0, interval)
        f1 = np.empty_like(y0)
        self._rhs(t0 + h0, y0 + h0 * f0, f1)
        d2 = _rms((f1 - f0) / scale) / h0
        if d1 <= 1e-15 and d2 <= 1e-15:
            h1 = max(1e-6, h0 * 1e-3)
        else:
            h1 = (0.01 / max(d1, d2)) ** (1.0 / 5.0)
        return min(100 * h0, h1, interval, self.max_step)

    def _attempt(self, t: float, y: np.ndarray, h: float, y_new: np.ndarray,
                 g_new: np.ndarray) -> float:
        """One attempted step from ``(t, y)`` (``k_stages[0] = f(t, y)``); its error norm."""
        us, k_stages = self.us, self.k_stages
        times = [t + c * h for c in kn.RK_C[1:]] + [t + h]
        if self.open_loop:
            us[1:] = [self._row(ts, y) for ts in times]  # time-only inputs (speed: the kernel)
            return kn.rk45_attempt(*self.arrays, y, h, k_stages, us, self.atol, self.rtol,
                                   y_new, g_new)
        for s, ts in enumerate(times, start=1):  # the driver steers from each stage's pose
            kn.rk45_stage_state(s, y, h, k_stages, self.stage)
            us[s] = self._row(ts, self.stage)
            kn.rk45_stages(*self.arrays, s, s + 1, y, h, k_stages, us, y_new)
        kn.event_values(self.arrays[1], y_new, us[kn.RK_STAGES, 2:6], self.ny, g_new)
        return kn.rk45_error_norm(y, y_new, h, k_stages, self.atol, self.rtol)

    def _dense(self, t_old: float, h: float, y_old: np.ndarray, ts: np.ndarray) -> np.ndarray:
        out = np.empty((len(ts), len(y_old)))
        kn.rk45_dense(t_old, h, y_old, self.k_stages, np.ascontiguousarray(ts, dtype=float),
                      out)
        return out

    def _event(self, tq: float, e: int, t_old: float, h: float, y_old: np.ndarray) -> float:
        """Event function ``e`` at ``tq`` on the dense output of the last step."""
        x = self._dense(t_old, h, y_old, np.array([tq]))[0]
        g = np.empty(2 * len(self.model.vehicle.axle_groups) + 1)
        kn.event_values(self.arrays[1], x, np.array(self.manoeuvre.road(tq), dtype=float),
                        self.ny, g)
        return float(g[e])

    def run(self, y0: np.ndarray, t_bound: float, t_eval: np.ndarray
            ) -> tuple[np.ndarray, np.ndarray, list[list[float]], str | None]:
        """Integrate from ``t = 0``; returns ``(t, y (m, n), event times per event, failure)``.

        The last event is the terminal rollover event.
        """
        from scipy.optimize import brentq

        n = y0.size
        n_events = 2 * len(self.model.vehicle.axle_groups) + 1
        t, y = 0.0, np.array(y0, dtype=np.float64)
        f = np.empty(n)
        self._rhs(t, y, f)
        h_abs = self._initial_step(t, y, f, t_bound)
        g = np.empty(n_events)
        kn.event_values(self.arrays[1], y, np.array(self.manoeuvre.road(t), dtype=float),
                        self.ny, g)
        g_new = np.empty(n_events)
        y_new = np.empty(n)
        t_events: list[list[float]] = [[] for _ in range(n_events)]
        ts_out: list[np.ndarray] = []
        ys_out: list[np.ndarray] = []
        i_eval = 0
        while t != t_bound:
            min_step = 10.0 * abs(np.nextafter(t, math.inf) - t)
            if h_abs > self.max_step:
                h_abs = self.max_step
            elif h_abs < min_step:
                h_abs = min_step
            rejected = False
            while True:
                if h_abs < min_step:
                    return (np.concatenate(ts_out) if ts_out else np.zeros(0),
                            np.vstack(ys_out) if ys_out else np.zeros((0, n)), t_events,
                            'Required step size is less than spacing between numbers.')
                t_new = min(t + h_abs, t_bound)
                h = t_new - t
                h_abs = abs(h)
                self.k_stages[0] = f
                err = self._attempt(t, y, h, y_new, g_new)
                h_abs *= kn.rk45_factor(err, rejected)
                if err < 1.0:
                    break
                rejected = True
            t_old, y_old = t, y
            t, y = t_new, y_new.copy()
            f = self.k_stages[kn.RK_STAGES].copy()
            terminate = False
            down = np.flatnonzero((g >= 0.0) & (g_new <= 0.0))  # every event: direction -1
            if down.size:
                roots = np.array([brentq(self._event, t_old, t, args=(e, t_old, h, y_old),
                                         xtol=4 * _EPS, rtol=4 * _EPS) for e in down])
                if down[-1] == n_events - 1:  # the terminal rollover event ends the run
                    order = np.argsort(roots)
                    down, roots = down[order], roots[order]
                    last = int(np.flatnonzero(down == n_events - 1)[0])
                    down, roots = down[:last + 1], roots[:last + 1]
                    terminate = True
                for e, te in zip(down, roots, strict=True):
                    t_events[e].append(float(te))
                if terminate:
                    t = float(roots[-1])
                    y = self._dense(t_old, h, y_old, np.array([t]))[0]
            g[:] = g_new
            i_new = int(np.searchsorted(t_eval, t, side='right'))
            if i_new > i_eval:
                ts = t_eval[i_eval:i_new]
                ts_out.append(ts)
                ys_out.append(self._dense(t_old, h, y_old, ts))
                i_eval = i_new
            if terminate:
                break
        return (np.concatenate(ts_out) if ts_out else np.zeros(0),
                np.vstack(ys_out) if ys_out else np.zeros((0, n)), t_events, None)


def state_tolerances(model: CoupledModel) -> np.ndarray:
    """Absolute tolerances per state of ``simulate`` at ``rtol = 1e-6`` (m, rad, m/s, rad/s)."""
    n, k = model.roll.n_coordinates, model.n_yaw
    atol = np.concatenate([[1e-3, 1e-3, 1e-6, 1e-4, 1e-4, 1e-6], [1e-6, 1e-6][:k - 6],
                           np.full(n, 1e-7), np.full(n, 1e-6),
                           np.full(model.n_lon, 1e-7), np.full(model.n_lon, 1e-6)])
    atol[k] = atol[k + n] = 1e-8  # heave is micrometres at rest
    return atol


def simulate(vehicle: Vehicle, tank: Tank, manoeuvre: Manoeuvre, *,
             liquid: LiquidMode = 'dynamic', damping_ratio: float | None = None,
             sample_time: float = 0.01, rtol: float = 1e-6, g: float = G0,
             longitudinal: bool = True, model: CoupledModel | None = None
             ) -> SimulationResult:
    """Simulate a manoeuvre of the coupled model.

    Args:
        vehicle: The vehicle.
        tank: The tank with its fills.
        manoeuvre: What the driver does (``manoeuvres``).
        liquid: ``dynamic`` (slosh), ``quasi_static`` or ``frozen``.
        damping_ratio: Slosh damping ratio override.
        sample_time: Output sample interval, s.
        rtol: Relative tolerance of the integrator (RK45; absolute tolerances per state).
        g: Gravity, m/s².
        longitudinal: Longitudinal slosh states for the dynamic liquid.
        model: A ``CoupledModel`` already built for these arguments (skips the build); the
            other model arguments are then ignored.

    Returns:
        The sampled outputs, wheel-lift events and whether the vehicle rolled over.

    Raises:
        ArithmeticError: If the integrator fails (step size below the time resolution).
    """
    if model is None:
        model = CoupledModel(vehicle, tank, liquid=liquid, damping_ratio=damping_ratio, g=g,
                             longitudinal=longitudinal)
    x0 = model.initial_state(manoeuvre.speed)
    t_eval = np.arange(0.0, manoeuvre.duration + 1e-9, sample_time)
    t_eval = t_eval[t_eval <= manoeuvre.duration]
    integrator = _Integrator(model, manoeuvre, rtol=rtol, atol=state_tolerances(model),
                             max_step=0.05)
    ts, ys, t_events, failure = integrator.run(x0, manoeuvre.duration, t_eval)
    if failure is not None:
        raise ArithmeticError(f'integration failed: {failure}')
    if len(ts):
        us = np.array([model.input_row(t, x, manoeuvre) for t, x in zip(ts, ys, strict=True)])
        columns = model.output_columns(ts, ys, us)
    else:
        columns = {}
    lifts = []
    for label, times in zip(model.event_labels(), t_events[:-1], strict=True):
        lifts.extend((float(t), *label) for t in times)
    lifts.sort()
    return SimulationResult(ts, columns, lifts, bool(len(t_events[-1])), manoeuvre.name, ys)
