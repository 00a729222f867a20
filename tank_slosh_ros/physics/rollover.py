"""Rollover metrics: load transfer ratio and the static rollover threshold against fill.

Load transfer ratio ``LTR = (F_zR - F_zL)/(F_zR + F_zL)`` (Larish, Piyabongkarn, Tsourapas &
Rajamani, IEEE T-CST 2013): 0 when driving straight, +1 when all left (inner, in a left turn)
wheels have lifted.  With REP 103 signs it has the sign of the lateral acceleration.

The static rollover threshold (SRT) is the largest steady lateral acceleration, in g, for which
the roll plane has a static equilibrium (Winkler & Ervin, UMTRI-99-19, 1999, ch. 4): the
equilibrium path is followed in the axle roll angle ``φ_u`` (monotone through wheel lift and
tipping, unlike ``a_y``), solving the three static equations of ``roll_plane`` for
``(z_u, φ_s, a_y)``; the threshold is the peak of ``a_y`` along the path.  For the liquid the
static equilibrium of the dynamic model is the quasi-static C.G., so the ``quasi_static``
liquid gives the liquid-cargo threshold and ``frozen`` the same load as rigid cargo at its rest
C.G.

scipy's root finders and ``solve_ivp`` are imported by the functions that use them: the
estimator takes its equilibrium path from ``model_cache`` and never imports them.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from tank_slosh_ros.physics import _kernels as kn
from tank_slosh_ros.physics.manoeuvres import Manoeuvre, ramp_steer
from tank_slosh_ros.physics.roll_plane import LiquidMode, RollPlaneModel
from tank_slosh_ros.physics.sections import G0
from tank_slosh_ros.physics.simulate import CoupledModel, simulate, state_tolerances
from tank_slosh_ros.physics.tank import Tank
from tank_slosh_ros.physics.vehicle import Vehicle

__all__ = [
    'LIFT_MARGIN',
    'RK4_STABILITY_LIMIT',
    'TTR_STABILITY',
    'TTR_STEP',
    'YAW_STEP',
    'Prediction',
    'StaticThreshold',
    'dynamic_rollover_threshold',
    'equilibrium_path',
    'load_transfer_ratio',
    'prediction_step',
    'prediction_yaw_step',
    'static_rollover_threshold',
    'threshold_vs_fill',
    'time_to_rollover',
]


def load_transfer_ratio(left: np.ndarray, right: np.ndarray) -> float:
    """``(ΣF_R - ΣF_L)/(ΣF_R + ΣF_L)`` of vertical tyre forces (N); 0 if both are zero."""
    total = float(np.sum(left) + np.sum(right))
    return float((np.sum(right) - np.sum(left)) / total) if total > 0.0 else 0.0


@dataclass(frozen=True)
class StaticThreshold:
    """The static rollover threshold of one vehicle, load and liquid model.

    Attributes:
        srt: Peak steady lateral acceleration, in g.
        roll_at_srt: Sprung roll angle at the peak, rad.
        lift: Lateral acceleration (g) at which each axle group's inner wheels lift, front to
            rear (``nan`` if a group never lifts before the peak).
        cg_height: Height of the whole vehicle's C.G. at rest, m.
    """

    srt: float
    roll_at_srt: float
    lift: tuple[float, ...]
    cg_height: float


def _equilibrium(model: RollPlaneModel, phi_u: float, guess: np.ndarray) -> np.ndarray:
    """``(z_u, φ_s, a_y)`` in static equilibrium at axle roll ``φ_u``."""
    from scipy.optimize import root

    zeros = np.zeros(3)

    def residual(x: np.ndarray) -> np.ndarray:
        q = np.array([x[0], phi_u, x[1]])
        _, rhs, _ = model.generalised_forces(q, zeros, x[2])
        # Scale heave by the weight and the roll equations by weight x track.
        w = model.total_mass * model.g
        return rhs / np.array([w, w, w])

    # Unknowns scaled to O(1): heave by the static tyre deflection, roll in rad, a_y in g.
    scale = np.array([model.static_deflection, 1.0, model.g])
    for method in ('hybr', 'lm'):
        sol = root(lambda x: residual(x * scale), guess / scale, method=method, tol=1e-13)
        if np.max(np.abs(sol.fun)) < 1e-10:
            return sol.x * scale
    raise ArithmeticError(f'no static equilibrium found at axle roll {phi_u:.4f} rad')


def _continuation(model: RollPlaneModel, step: float, max_roll: float
                  ) -> list[tuple[float, np.ndarray]]:
    """``(φ_u, (z_u, φ_s, a_y))`` along the equilibrium path from rest (rad, m, rad, m/s²).

    Secant continuation in ``φ_u`` until ``a_y`` has fallen 0.02 g below its peak or ``φ_u``
    passes ``max_roll``.
    """
    guess = np.array([0.0, 0.0, 0.0])
    path: list[tuple[float, np.ndarray]] = [(0.0, guess)]
    best = 0.0
    phi = 0.0
    while phi < max_roll:
        phi += step
        sol = _equilibrium(model, phi, guess)
        guess = 2.0 * sol - path[-1][1]  # secant prediction
        path.append((phi, sol))
        if sol[2] > best:
            best = sol[2]
        elif sol[2] < best - 0.02 * model.g:
            break
    return path


def equilibrium_path(vehicle: Vehicle, tank: Tank, *, step: float = 0.005,
                     max_roll: float = 0.6, g: float = G0) -> dict[str, np.ndarray]:
    """The roll plane's steady-turn equilibria from rest up to the static rollover threshold.

    The same continuation as ``static_rollover_threshold`` (liquid quasi-static: the static
    equilibrium of the dynamic slosh model too), cut at the peak of ``a_y``; each point is a
    state the roll-plane model can rest in, which ``estimator.prediction`` starts from.

    Args:
        vehicle: The vehicle.
        tank: The tank with its fills.
        step: Continuation step in axle roll, rad.
        max_roll: Give up beyond this axle roll, rad.
        g: Gravity, m/s².

    Returns:
        Arrays along the path, ascending in ``phi_u``: ``phi_u`` (axle roll, rad), ``z_u``
        (axle heave, m), ``phi_s`` (sprung roll, rad), ``a_y`` (steady lateral acceleration,
        m/s²) and ``ltr`` (overall load transfer ratio of the tyre forces).
    """
    model = RollPlaneModel(vehicle, tank, liquid='quasi_static', g=g)
    path = _continuation(model, step, max_roll)
    k = int(np.argmax([s[2] for _, s in path]))
    phis = np.array([p for p, _ in path[:k + 1]])
    sols = np.array([s for _, s in path[:k + 1]])
    zeros = np.zeros(3)
    ltr = np.array([model.tyre_forces(np.array([s[0], p, s[1]]), zeros).ltr
                    for p, s in zip(phis, sols, strict=True)])
    return {'phi_u': phis, 'z_u': sols[:, 0], 'phi_s': sols[:, 1], 'a_y': sols[:, 2],
            'ltr': ltr}


def static_rollover_threshold(vehicle: Vehicle, tank: Tank, *,
                              liquid: LiquidMode = 'quasi_static', g: float = G0,
                              step: float = 0.002, max_roll: float = 0.6) -> StaticThreshold:
    """Static rollover threshold by continuation of the roll-plane equilibrium.

    Args:
        vehicle: The vehicle.
        tank: The tank with its fills.
        liquid: ``quasi_static`` (liquid cargo) or ``frozen`` (the same load rigid at its rest
            C.G.); ``dynamic`` has the quasi-static equilibrium and is treated the same.
        g: Gravity, m/s².
        step: Continuation step in axle roll, rad.
        max_roll: Give up beyond this axle roll, rad.

    Returns:
        The threshold (in g) and the lift-off accelerations of the axle groups.
    """
    mode: LiquidMode = 'frozen' if liquid == 'frozen' else 'quasi_static'
    model = RollPlaneModel(vehicle, tank, liquid=mode, g=g)
    path = _continuation(model, step, max_roll)
    k = int(np.argmax([s[2] for _, s in path]))
    lo = path[max(k - 1, 0)][0]
    hi = path[min(k + 1, len(path) - 1)][0]
    phis = np.array([p for p, _ in path])
    sols = np.array([s for _, s in path])

    def along(p: float) -> np.ndarray:
        guess = np.array([np.interp(p, phis, sols[:, j]) for j in range(3)])
        return _equilibrium(model, p, guess)

    from scipy.optimize import minimize_scalar

    res = minimize_scalar(lambda p: -along(p)[2], bounds=(lo, hi), method='bounded',
                          options={'xatol': 1e-8})
    peak = along(res.x)
    lift = tuple(_lift_acceleration(model, along, phis, i)
                 for i in range(len(vehicle.axle_groups)))
    return StaticThreshold(float(peak[2] / g), float(peak[1]), lift, model.cg_height)


def _lift_acceleration(model: RollPlaneModel, along, phis: np.ndarray, group: int) -> float:
    """Lateral acceleration (g) on the equilibrium path where ``group``'s inner load is 0."""
    zeros = np.zeros(3)

    def inner_load(p: float) -> float:
        sol = along(p)
        return float(model.tyre_forces(np.array([sol[0], p, sol[1]]), zeros).left[group]) \
            - 1e-9 * float(model.axle_loads[group])

    from scipy.optimize import brentq

    loads = [inner_load(p) for p in phis]
    for k in range(1, len(phis)):
        if loads[k] <= 0.0:
            p = brentq(inner_load, phis[k - 1], phis[k], xtol=1e-12)
            return float(along(p)[2] / model.g)
    return math.nan


def threshold_vs_fill(vehicle: Vehicle, tank: Tank, fills: np.ndarray, *,
                      liquid: LiquidMode = 'quasi_static', g: float = G0) -> np.ndarray:
    """Static rollover threshold (g) against a uniform fill of every compartment.

    Args:
        vehicle: The vehicle.
        tank: Template tank (section, compartments, density); its fills are replaced.
        fills: Volume fractions in [0, 1].
        liquid: As ``static_rollover_threshold``.
        g: Gravity, m/s².

    Returns:
        SRT in g for each fill.
    """
    out = []
    for fill in np.asarray(fills, dtype=float):
        comps = tuple(dataclasses.replace(c, fill=float(fill)) for c in tank.compartments)
        out.append(static_rollover_threshold(
            vehicle, dataclasses.replace(tank, compartments=comps), liquid=liquid, g=g).srt)
    return np.array(out)


@dataclass(frozen=True)
class Prediction:
    """Forward prediction of the coupled model with the inputs held.

    Attributes:
        ttr: Time until the overall LTR first reaches ±1 (all inner wheels off), s; ``inf`` if
            it does not within the horizon.
        peak_ltr: Largest ``|LTR|`` over the horizon (1.0 if the wheels lift).
        horizon: The prediction horizon, s.
    """

    ttr: float
    peak_ltr: float
    horizon: float


TTR_STEP = 0.03
"""Longest fixed RK4 step of ``time_to_rollover``, s (``prediction_step`` may take less).

Against the adaptive RK45 ground truth (``method='rk45'``, ``rtol = 1e-8``) from every fifth
state of a simulation before the wheels lift (``tank_semitrailer.yaml``), the largest TTR error
of ``predict_rk4`` at this step (the yaw plane on its 0.09 s grid, ``prediction_yaw_step``) is
2.5 ms on the shipped 20 m/s J-turn and 4.8 ms on the double lane change (16.7 m/s, its
driver); the peak-LTR error without a lift is below 5e-4.  The yaw plane's own grid changes
these by 0.02 ms and 2e-5 (RK4 of the whole state at 30 ms: 2.5 and 4.8 ms as well).  A few
ms of TTR are nothing for a warning whose thresholds are 1 and 2.5 s.  40 ms would not be
stable: with the bump stops engaged ``|λ|`` reaches 77 1/s (``TTR_STABILITY``),
``h |λ| = 3.1 > 2.785``.  ``benchmarks/bench_simulate.py`` prints the comparison and the cost."""

TTR_STABILITY = 0.5
"""Fraction of RK4's stability limit that ``prediction_step`` allows, ``h |λ|max <= 0.5·2.785``.

``|λ|max`` is taken about straight driving; in a manoeuvre the engaged bump stops (ten times
the roll stiffness beyond 0.1 rad, ``roll_plane``) raise it: along the shipped J-turn and lane
changes of ``tank_semitrailer.yaml`` (and the demo's) to 73-77 1/s, 1.8 times the
straight-driving value, so ``h |λ| <= 2.32`` there (``test/test_rollover.py`` checks it on the
J-turn)."""

RK4_STABILITY_LIMIT = 2.785
"""``|hλ|`` at which classical RK4 becomes unstable on the negative real axis (2.83 on the
imaginary axis; Hairer & Wanner, *Solving ODEs II*, 2nd ed., 1996, sec. IV.2, Fig. 2.1)."""


def prediction_step(model: CoupledModel, speed: float) -> float:
    """Fixed RK4 step of ``time_to_rollover`` at ``speed``: stable and accurate, s.

    ``min(TTR_STEP, TTR_STABILITY · RK4_STABILITY_LIMIT / |λ|max)`` with ``|λ|max`` of
    ``CoupledModel.fastest_rate``.  For ``tank_semitrailer.yaml`` ``|λ|max = 43 1/s`` (an axle
    roll mode, -4.2 ± 43i) above 2 m/s, so the step is ``TTR_STEP``; at 1 m/s the yaw modes
    reach 78 1/s (18 ms).  ``paper_truck.yaml`` has a heavily damped axle mode at -429 1/s
    (3.2 ms): a fixed 10 ms step made RK4 diverge there (driving straight with 0.1 mm of
    axle heave, a wheel lift predicted within 0.2 s).

    Args:
        model: The coupled model.
        speed: Forward speed, m/s.

    Returns:
        The step, s.
    """
    return min(TTR_STEP, TTR_STABILITY * RK4_STABILITY_LIMIT / model.fastest_rate(speed))


YAW_STEP = 0.1
"""Longest RK4 step of the yaw plane in ``time_to_rollover``, s (``prediction_yaw_step``)."""


def prediction_yaw_step(model: CoupledModel, speed: float) -> float:
    """Longest RK4 step of the yaw plane in ``time_to_rollover`` at ``speed``, s.

    ``min(YAW_STEP, TTR_STABILITY · RK4_STABILITY_LIMIT / |λ_yaw|max)`` with ``|λ_yaw|max`` of
    ``CoupledModel.fastest_yaw_rate``: 3.4 1/s for ``tank_semitrailer.yaml`` at 20 m/s (so
    ``YAW_STEP``; the prediction takes 0.09 s, three roll-plane steps), 78 1/s at 1 m/s (18
    ms, the roll plane's step there too).

    Args:
        model: The coupled model.
        speed: Forward speed, m/s.

    Returns:
        The step, s.
    """
    return min(YAW_STEP, TTR_STABILITY * RK4_STABILITY_LIMIT / model.fastest_yaw_rate(speed))


LIFT_MARGIN = 1e-9
"""``|LTR| >= 1 - LIFT_MARGIN`` counts as every inner wheel off the road (also the estimator's)."""


def time_to_rollover(model: CoupledModel, state: np.ndarray, *, steer: float, accel: float = 0.0,
                     horizon: float = 3.0, rtol: float = 1e-4, method: str = 'rk4',
                     step: float | None = None) -> Prediction:
    """Time-to-rollover by forward prediction of the coupled model from ``state``.

    The road-wheel angle ``steer`` (rad) and longitudinal acceleration ``accel`` (m/s²) are
    held over ``horizon`` (s) on a flat road; the prediction stops at the first instant where
    every inner wheel is off the road (``|LTR| = 1``): 0 if they are off already.

    Args:
        model: The coupled vehicle and liquid model.
        state: Its state now (``CoupledModel`` layout).
        steer: Road-wheel angle, rad (+left).
        accel: Longitudinal acceleration, m/s².
        horizon: Prediction horizon, s.
        rtol: Relative tolerance of ``method='rk45'`` (its absolute tolerances are
            ``simulate``'s, scaled by ``rtol / 1e-6`` when that is below 1).
        method: ``'rk4'`` (compiled fixed-step RK4 at ``step``, ~0.25 ms of CPU for 3 s with
            ``tank_semitrailer.yaml``, less when the wheels lift or the state settles first;
            the lift instant is found on the cubic Hermite interpolant of its step) or
            ``'rk45'`` (adaptive ``solve_ivp`` RK45 with a lift event: the ground truth).
        step: RK4 step, s; ``None``: ``prediction_step(model, speed)``.

    Returns:
        TTR (s, ``inf`` if none), the peak ``|LTR|`` (at the integrator's steps) and the
        horizon.

    Raises:
        ValueError: If the state has the wrong length or an option is out of range.
    """
    x = np.ascontiguousarray(state, dtype=np.float64)
    if x.shape != (model.n_states,):
        raise ValueError(f'state must have shape ({model.n_states},), got {x.shape}')
    if not (math.isfinite(horizon) and horizon > 0.0):
        raise ValueError(f'horizon must be > 0 s, got {horizon!r}')
    if method == 'rk4':
        if step is None:
            step = prediction_step(model, float(x[3]))
        if not (math.isfinite(step) and step > 0.0):
            raise ValueError(f'step must be > 0 s, got {step!r}')
        ttr, peak, _ = kn.predict_rk4(*model.kernel_arrays, x, float(steer), float(accel),
                                      float(horizon), float(step),
                                      prediction_yaw_step(model, float(x[3])), LIFT_MARGIN)
        return Prediction(float(ttr), float(peak), horizon)
    if method != 'rk45':
        raise ValueError(f"method must be 'rk4' or 'rk45', got {method!r}")
    held = Manoeuvre('hold', horizon, max(float(x[3]), 0.6), steer=lambda _: steer,
                     accel=lambda _: accel)

    def ltr(x: np.ndarray) -> float:
        _, q, qd = model.split(x)
        return model.roll.tyre_forces(q, qd).ltr

    def lifted(t: float, x: np.ndarray, _args) -> float:
        return 1.0 - LIFT_MARGIN - abs(ltr(x))

    lifted.terminal = True
    lifted.direction = -1.0
    if lifted(0.0, x, None) <= 0.0:
        return Prediction(0.0, 1.0, horizon)  # every inner wheel is off already
    from scipy.integrate import solve_ivp

    atol = state_tolerances(model) * min(1.0, rtol / 1e-6)
    sol = solve_ivp(model.derivatives, (0.0, horizon), x, method='RK45', rtol=rtol,
                    atol=atol, events=[lifted], args=(held,), max_step=0.05,
                    dense_output=False)
    peak = max(abs(ltr(x)) for x in sol.y.T)
    if sol.t_events[0].size:
        return Prediction(float(sol.t_events[0][0]), 1.0, horizon)
    return Prediction(math.inf, float(peak), horizon)


def dynamic_rollover_threshold(vehicle: Vehicle, tank: Tank, *, speed: float = 20.0,
                               steer_rate: float = 0.02, liquid: LiquidMode = 'dynamic',
                               g: float = G0) -> float:
    """Dynamic rollover threshold: lateral acceleration (g) at full wheel lift in a ramp steer.

    A steering ramp at ``steer_rate`` (rad/s of road-wheel angle) at constant ``speed`` (m/s)
    raises the lateral acceleration at a finite rate, so the liquid's dynamic overshoot and
    the roll inertia count (Winkler & Ervin 1999 ch. 5; Gertsch & Eichelhard, SAE
    2003-01-3385).

    Returns:
        ``a_y / g`` when ``|LTR|`` first reaches 1; ``nan`` if the tyres saturate first (the
        vehicle slides instead of rolling over within 30 s).
    """
    manoeuvre = ramp_steer(speed=speed, rate=steer_rate, start=0.5, duration=30.0)
    result = simulate(vehicle, tank, manoeuvre, liquid=liquid, g=g, sample_time=0.005)
    reached = np.flatnonzero(np.abs(result['ltr']) >= 1.0 - 1e-9)
    if reached.size == 0:
        return math.nan
    return float(abs(result['a_y'][reached[0]]) / g)
