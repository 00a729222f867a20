"""Forward prediction: the coupled yaw, roll and slosh model run ahead from the estimated state.

Every ``1/estimator.prediction_rate`` s of stamp time (default 10 Hz) the coupled model
(``physics.simulate.CoupledModel``: yaw plane, roll plane through wheel lift, dynamic slosh) is
run over ``estimator.horizon`` s (default 3 s) by ``physics.rollover.time_to_rollover`` with the
road-wheel angle and the longitudinal acceleration held, from:

- the yaw plane's lateral velocity, yaw rates and articulation from a yaw-plane observer (below),
  the measured speed, position and heading zero (they do not enter the roll plane);
- the roll plane from the estimate: sprung roll ``φ_s`` and its rate from the attitude and the
  gyro; the axles' roll from the estimated LTR, ``sin φ_u = LTR W / Σ_g k_tg T_g`` (the tyre
  forces of the roll plane give ``F_R - F_L = k_t T sin φ_u`` per group), so that the
  prediction starts from the load transfer measured now rather than a transient, and its rate
  the share ``K_s/(K_s + K_t)`` of the sprung roll rate (suspension and tyre roll stiffness in
  series); heave 0; and each sloshing compartment's ``(θ, θ̇)`` (and ``(χ, χ̇)`` where the
  model has longitudinal slosh) from the estimator's own slosh state (the same ``slosh``
  models, so the angles mean the same).

It gives the peak ``|LTR|`` over the horizon and the time until every inner wheel is off
(``|LTR| = 1``), ``inf`` if that does not happen.

Yaw-plane observer: no sensor gives the lateral velocity (or, on a tractor-semitrailer, the
articulation), so they come from the yaw plane linearised about straight driving at the current
speed, ``ẇ = A(u) w + B(u) δ`` with ``w = (v, r)`` or ``(v_1, r_1, γ, r_2)`` (finite differences
of ``YawPlane.derivatives``, cached per 0.25 m/s of speed) and stepped exactly over each
prediction interval with the steering held (zero-order hold: ``exp([[A, B], [0, 0]] dt)``;
Franklin, Powell & Workman, *Digital Control of Dynamic Systems*, 3rd ed., 1998, sec. 4.3.3;
the exponential by ``estimator._kernels.expm``).
It runs open loop on the measured steering and speed: model errors in the cornering stiffness
show up as a wrong yaw rate, which the roll-plane start state partly absorbs because that one
is measured.

Cost: what does not change between predictions (the model's arrays, where each slosh angle
sits in the state, the constants of the axle roll, the observer's matrices per speed bin and
interval; the RK4 steps are cached per speed bin by ``CoupledModel.fastest_rate`` and
``fastest_yaw_rate``) is kept, and
each prediction is one call of the compiled ``estimator._kernels.predict`` (start state, then
``physics._kernels.predict_rk4``: the same integration as ``physics.rollover.time_to_rollover``
with ``method='rk4'``).  No numpy linear algebra runs in the observer or the prediction (the
exponential and the observer step are compiled loops): a BLAS or LAPACK call wakes OpenBLAS's
worker threads, which then spin for up to ~0.1 s on the other core (~30 % more CPU time in the
100 Hz benchmark, for one ``expm`` per new interval).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence

import numpy as np

from tank_slosh_ros.estimator import _kernels
from tank_slosh_ros.physics import rollover
from tank_slosh_ros.physics.simulate import CoupledModel
from tank_slosh_ros.physics.tank import Tank
from tank_slosh_ros.physics.vehicle import Vehicle

__all__ = ['Predictor']

_SPEED_BIN = 0.25
"""Speed resolution of the cached linear yaw-plane models, m/s."""

_MIN_SPEED = 1.0
"""Below this speed (m/s) nothing is predicted: a vehicle this slow does not roll over."""


@functools.lru_cache(maxsize=16)
def _coupled(vehicle: Vehicle, tank: Tank) -> CoupledModel:
    """``CoupledModel(vehicle, tank)``, cached per vehicle and fills.

    It keeps no state between calls of its right-hand side, so estimators may share it.
    """
    return CoupledModel(vehicle, tank)


class Predictor:
    """Time-to-rollover and peak LTR by forward prediction.

    Args:
        vehicle: The vehicle.
        tank: The tank with its current fills.
        horizon: Prediction horizon, s.
        rate: Predictions per second of stamp time, Hz.
    """

    def __init__(self, vehicle: Vehicle, tank: Tank, *, horizon: float, rate: float) -> None:
        self.vehicle = vehicle
        self.horizon = float(horizon)
        self.period = 1.0 / float(rate)
        self.step: float | None = None
        """RK4 step of the prediction, s; ``None``: ``physics.rollover.prediction_step``."""
        self._models: dict[tuple[float, ...], CoupledModel] = {}
        self._linear: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]] = {}
        k_t = sum(0.5 * a.tyre_stiffness * a.track**2 for a in vehicle.axle_groups)
        k_s = vehicle.suspension_roll_stiffness
        self._axle_share = k_s / (k_s + k_t)
        self._kt_track = sum(a.tyre_stiffness * a.track for a in vehicle.axle_groups)
        self.set_tank(tank)
        self.reset()

    def set_tank(self, tank: Tank) -> None:
        """Use the coupled model of ``tank``'s fills (built once per set of fills)."""
        key = tuple(c.fill for c in tank.compartments)
        if key not in self._models:
            self._models[key] = _coupled(self.vehicle, tank)
        self.model = m = self._models[key]
        self._dyn = list(range(4, m.n_yaw))  # v, r (, γ, r_2) in the yaw state
        self._linear.clear()
        # Packed once per model: the kernel arrays, which compartment each slosh angle is, and
        # W / Σ k_t T for the axle roll from the LTR.
        self._arrays = m.kernel_arrays
        self._lat = np.array([i for i, _ in m.roll.slosh_compartments], dtype=np.int64)
        self._lon = np.array([i for i, _ in m.roll.longitudinal_compartments],
                             dtype=np.int64)
        self._ltr_gain = float(np.sum(m.roll.axle_loads)) / self._kt_track
        self._n_compartments = len(tank.compartments)

    def reset(self) -> None:
        """Forget the observer (driving straight) and the last prediction time."""
        self.w = np.zeros(self.model.n_yaw - 4)
        self.last = -math.inf
        self._observed = -math.inf

    def due(self, stamp: float) -> bool:
        """Whether a prediction is due at ``stamp`` (s)."""
        return stamp - self.last >= self.period - 1e-9

    def _discrete(self, speed: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """``(Φ, Γ)`` of the observer at ``speed`` (m/s) over ``dt`` (s), cached per bin."""
        key = (round(speed / _SPEED_BIN), round(dt * 1000.0))
        found = self._linear.get(key)
        if found is not None:
            return found
        u = key[0] * _SPEED_BIN
        yaw = self.model.yaw
        x0 = yaw.initial_state(u)
        n = len(self._dyn)
        base = yaw.derivatives(x0, 0.0, 0.0)[0][self._dyn]
        a = np.zeros((n, n))
        eps = 1e-5
        for j, idx in enumerate(self._dyn):
            x = x0.copy()
            x[idx] += eps
            a[:, j] = (yaw.derivatives(x, 0.0, 0.0)[0][self._dyn] - base) / eps
        b = (yaw.derivatives(x0, eps, 0.0)[0][self._dyn] - base) / eps
        big = np.zeros((n + 1, n + 1))
        big[:n, :n], big[:n, n] = a, b
        e = _kernels.expm(big * (key[1] / 1000.0))  # no BLAS: module docstring
        found = self._linear[key] = (np.ascontiguousarray(e[:n, :n]),
                                     np.ascontiguousarray(e[:n, n]))
        return found

    def observe(self, stamp: float, steer: float, speed: float) -> None:
        """Advance the yaw-plane observer to ``stamp`` (s).

        Args:
            stamp: Now, s.
            steer: Road-wheel angle held since the last call, rad (+left).
            speed: Forward speed, m/s.
        """
        dt = stamp - self._observed
        self._observed = stamp
        if not math.isfinite(dt) or dt <= 0.0:
            return
        if speed < _MIN_SPEED or dt > 1.0:
            self.w[:] = 0.0
            return
        phi, gamma = self._discrete(speed, dt)
        _kernels.observer_step(phi, gamma, self.w, float(steer))  # Φ w + Γ δ, no BLAS

    def _step(self, speed: float) -> float:
        """RK4 step at ``speed`` (m/s), s: ``self.step``, else ``rollover.prediction_step``.

        (That one costs a dictionary look-up: ``CoupledModel.fastest_rate`` is cached per
        speed bin.)
        """
        step = rollover.prediction_step(self.model, speed) if self.step is None \
            else float(self.step)
        if not (math.isfinite(step) and step > 0.0):
            raise ValueError(f'step must be > 0 s, got {step!r}')
        return step

    def predict(self, stamp: float, *, steer: float, speed: float, accel: float, ltr: float,
                roll: float, roll_rate: float, slosh: Sequence[Sequence[float]] | np.ndarray
                ) -> tuple[float, float]:
        """Run the coupled model ahead from the estimated state.

        Args:
            stamp: Now, s.
            steer: Road-wheel angle, rad (+left).
            speed: Forward speed, m/s.
            accel: Forward acceleration, m/s².
            ltr: Load transfer ratio now.
            roll: Sprung roll, rad.
            roll_rate: Its rate, rad/s.
            slosh: ``(θ, θ̇, χ, χ̇)`` (rad, rad/s) of every compartment, front to rear, lateral
                and longitudinal (those that do not slosh, or planes the model has not, are
                ignored; a missing ``χ, χ̇`` is 0), a sequence or an ``(n, 4)`` array.

        Returns:
            ``(peak |LTR|, TTR s)``; ``(nan, inf)`` below 1 m/s.

        Raises:
            ValueError: If ``slosh`` has not four values for every compartment.
        """
        self.last = stamp
        if speed < _MIN_SPEED:
            return math.nan, math.inf
        if isinstance(slosh, np.ndarray):
            states = np.ascontiguousarray(slosh, dtype=np.float64)
        else:
            states = np.array([(*s, 0.0, 0.0)[:4] for s in slosh], dtype=np.float64)
        if states.ndim != 2 or states.shape[1] != 4 or states.shape[0] < self._n_compartments:
            raise ValueError(f'slosh must be (θ, θ̇, χ, χ̇) of {self._n_compartments} '
                             f'compartments, got shape {states.shape}')
        ttr, peak = _kernels.predict(
            *self._arrays, self.w, self._lat, self._lon, states, float(steer), float(accel),
            float(speed), self._ltr_gain, float(ltr), float(roll), float(roll_rate),
            self._axle_share, self.horizon, self._step(float(speed)),
            rollover.prediction_yaw_step(self.model, float(speed)), rollover.LIFT_MARGIN)
        return float(peak), float(ttr)
