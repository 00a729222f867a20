"""Forward prediction: the coupled yaw, roll and slosh model run ahead from the estimated state.

Every ``1/estimator.prediction_rate`` s of stamp time (default 10 Hz) the coupled model
(``physics.simulate.CoupledModel``: yaw plane, roll plane through wheel lift, dynamic slosh) is
run over ``estimator.horizon`` s (default 3 s) by ``physics.rollover.time_to_rollover`` with the
road-wheel angle and the longitudinal acceleration held, from:

- the yaw plane's lateral velocity, yaw rates and articulation from the yaw-plane Kalman filter
  (``estimator.observer``, closed on the gyro and the accelerometer), the measured speed,
  position and heading zero (they do not enter the roll plane); the steering held is the
  measured one times the observer's learned steering gain;
- the roll plane in a state the model can be in: the axles' roll from the estimated LTR,
  ``sin φ_u = LTR W / Σ_g k_tg T_g`` (the tyre forces of the roll plane give
  ``F_R - F_L = k_t T sin φ_u`` per group), so that the prediction starts from the load
  transfer estimated now; the suspension roll ``φ_s - φ_u`` and the axle heave of the roll
  plane's static equilibrium under the measured lateral acceleration
  (``physics.rollover.equilibrium_path``, tabulated per fill), so that the springs and bump
  stops start where the turn puts them rather than where the attitude filter's roll (which an
  accelerometer's lever arm or a road bank can bias) would, and the sprung mass does not
  start with a spring moment the turn does not hold (which a suspension roll from the LTR of a
  liquid mid-slosh would give: 0.1-0.15 of predicted LTR too much in a steady turn); once every
  inner wheel is off (``|LTR| = 1``) the measured sprung roll instead.  Rates: the sprung roll
  rate from the gyro, the axles' the share
  ``K_s/(K_s + K_t)`` of it (suspension and tyre roll stiffness in series); and each sloshing
  compartment's ``(θ, θ̇)`` (and ``(χ, χ̇)`` where the model has longitudinal slosh) from the
  estimator's own slosh state (the same ``slosh`` models, so the angles mean the same).

It gives the peak ``|LTR|`` over the horizon and the time until every inner wheel is off
(``|LTR| = 1``), ``inf`` if that does not happen.

Offset-free prediction: a truck whose load transfer in a steady turn differs from the model's
(stiffer or softer in roll, another C.G. height) would otherwise see the prediction drift from
the estimated LTR to the model's own steady value.  The difference ``d = LTR - LTR_model(a_y)``
between the estimate and the model's steady-turn LTR at the measured lateral acceleration
(``steady_ltr``, from the same equilibrium table), low-passed by the estimator, is treated as a
constant output disturbance (Muske & Badgwell, *J. Process Control* 12(5), 2002; Pannocchia &
Rawlings, *AIChE J.* 49(2), 2003): the model starts from ``LTR - d``, its predicted LTR is
shifted back by ``d`` towards the side of the turn, and its wheels are counted off when the
shifted LTR reaches 1 (never later than the model's own lift).  ``|d|`` is held within
``OFFSET_LIMIT`` and reduced by ``OFFSET_DEADBAND``.

Cost: what does not change between predictions (the model's arrays, where each slosh angle
sits in the state, the constants of the axle roll, the equilibrium table; the RK4 steps are
cached per speed bin by ``CoupledModel.fastest_rate`` and ``fastest_yaw_rate``) is kept, and
each prediction is one call of the compiled ``estimator._kernels.predict`` (start state, then
``physics._kernels.predict_rk4``: the same integration as ``physics.rollover.time_to_rollover``
with ``method='rk4'``).  No numpy linear algebra runs per sample in the observer or the
prediction (compiled loops): a BLAS or LAPACK call wakes OpenBLAS's worker threads, which then
spin for up to ~0.1 s on the other core.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence

import numpy as np

from tank_slosh_ros.estimator import _kernels
from tank_slosh_ros.model_cache import load_or_build
from tank_slosh_ros.physics import rollover
from tank_slosh_ros.physics.simulate import CoupledModel
from tank_slosh_ros.physics.tank import Tank
from tank_slosh_ros.physics.vehicle import Vehicle

__all__ = ['Predictor']

_EQUILIBRIUM_STEP = 0.001
"""Axle-roll step of the equilibrium table, rad (``_equilibria``)."""

OFFSET_LIMIT = 0.15
"""Largest ``|offset|`` (LTR units) that ``Predictor.predict`` applies: a truck whose steady
load transfer is further from the model's than this is a configuration to fix (``calibrate``),
not one to correct in flight."""

OFFSET_DEADBAND = 0.02
"""``|offset|`` (LTR units) that ``Predictor.predict`` ignores, and takes off a larger one: on
drives of the model itself the estimate's steady LTR sits 0.005-0.02 below the model's (its
moment balance against the roll plane's), which is no reason to move the prediction (it cost
the ramp steer 0.1 s of lead)."""

_MIN_SPEED = 1.0
"""Below this speed (m/s) nothing is predicted: a vehicle this slow does not roll over."""


@functools.lru_cache(maxsize=16)
def _coupled(vehicle: Vehicle, tank: Tank) -> CoupledModel:
    """``CoupledModel(vehicle, tank)``, cached per vehicle and fills.

    It keeps no state between calls of its right-hand side, so estimators may share it.
    """
    return CoupledModel(vehicle, tank)


@functools.lru_cache(maxsize=16)
def _equilibria(vehicle: Vehicle, tank: Tank) -> dict[str, np.ndarray]:
    """``rollover.equilibrium_path`` in 1 mrad of axle roll, as the kernel's table.

    1 mrad is ~1/20 of the axle roll at the first wheel lift of ``tank_semitrailer.yaml``;
    suspension roll and heave are smooth in the lateral acceleration up to the lift, so linear
    interpolation is within ~1e-5 rad there.

    The path is kept in the model cache (``model_cache``): its continuation is root finding in
    scipy.optimize, whose import alone took 0.11-0.15 s of every replay and of the node's start.
    """
    path = load_or_build('equilibrium_path', (vehicle, tank, _EQUILIBRIUM_STEP),
                         lambda: rollover.equilibrium_path(vehicle, tank, step=_EQUILIBRIUM_STEP))
    return {'a_y': np.ascontiguousarray(path['a_y']),
            'susp': np.ascontiguousarray(path['phi_s'] - path['phi_u']),
            'ltr': np.ascontiguousarray(path['ltr']),
            'z_u': np.ascontiguousarray(path['z_u'])}


_GRID_SLACK = 1e-6
"""Slack of the prediction grid, s: ties at its instants go to the later period (a stamp of
1.7e9 s has an ulp of 2.4e-7 s)."""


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
        self._models: dict[tuple[float, ...], tuple[CoupledModel, dict]] = {}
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
            self._models[key] = (_coupled(self.vehicle, tank), _equilibria(self.vehicle, tank))
        m, eq = self._models[key]
        self.model = m
        self._equilibrium = eq
        # Packed once per model: the kernel arrays, which compartment each slosh angle is, and
        # W / Σ k_t T for the axle roll from the LTR.
        self._arrays = m.kernel_arrays
        self._lat = np.array([i for i, _ in m.roll.slosh_compartments], dtype=np.int64)
        self._lon = np.array([i for i, _ in m.roll.longitudinal_compartments],
                             dtype=np.int64)
        self._ltr_gain = float(np.sum(m.roll.axle_loads)) / self._kt_track
        self._n_compartments = len(tank.compartments)

    def reset(self) -> None:
        """Forget the last prediction time."""
        self.last = -math.inf
        self._slot: float | None = None

    def due(self, stamp: float) -> bool:
        """Whether a prediction is due at ``stamp`` (s): the first sample of a grid period.

        The periods are fixed in stamp time (``_grid``), not counted from the last
        prediction, so that which samples predict does not depend on the sample at which
        steering and speed first became fresh: the live node (inputs in arrival order) and a
        replay of its recording (in stamp order) predict at the same samples.
        """
        return self._grid(stamp) != self._slot

    def _grid(self, stamp: float) -> float:
        """The grid period that ``stamp`` (s) falls in.

        A sample at one of the grid's instants (IMU samples at round times) goes to the
        period it starts whatever the float rounding of its stamp (``_GRID_SLACK``).
        """
        return (stamp + _GRID_SLACK) // self.period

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
                roll: float, roll_rate: float, slosh: Sequence[Sequence[float]] | np.ndarray,
                yaw_state: np.ndarray | None = None, lateral: float = 0.0,
                offset: float = 0.0) -> tuple[float, float]:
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
            yaw_state: The yaw plane's ``(v, r)`` or ``(v_1, r_1, γ, r_2)`` (m/s, rad/s, rad),
                from ``observer.YawObserver``; ``None``: driving straight.
            lateral: Measured lateral acceleration, m/s² (the suspension's start state).
            offset: The truck's steady LTR less the model's (``steady_ltr``), signed as the
                LTR, low-passed by the caller: added to the predicted LTR (module docstring).

        Returns:
            ``(peak |LTR|, TTR s)``; ``(nan, inf)`` below 1 m/s.

        Raises:
            ValueError: If ``slosh`` has not four values for every compartment.
        """
        self.last = stamp
        self._slot = self._grid(stamp)
        if speed < _MIN_SPEED:
            return math.nan, math.inf
        if isinstance(slosh, np.ndarray):
            states = np.ascontiguousarray(slosh, dtype=np.float64)
        else:
            states = np.array([(*s, 0.0, 0.0)[:4] for s in slosh], dtype=np.float64)
        if states.ndim != 2 or states.shape[1] != 4 or states.shape[0] < self._n_compartments:
            raise ValueError(f'slosh must be (θ, θ̇, χ, χ̇) of {self._n_compartments} '
                             f'compartments, got shape {states.shape}')
        w = np.zeros(self.model.n_yaw - 4) if yaw_state is None else yaw_state
        eq = self._equilibrium
        # the offset towards the side of the load transfer: > 0, the truck transfers more than
        # the model, so its wheels lift when the model's LTR reaches 1 - towards
        d = math.copysign(max(0.0, min(OFFSET_LIMIT, abs(float(offset))) - OFFSET_DEADBAND),
                          float(offset))
        towards = d if ltr >= 0.0 else -d
        ttr, peak = _kernels.predict(
            *self._arrays, w, self._lat, self._lon, states, float(steer), float(accel),
            float(speed), self._ltr_gain, float(ltr) - d,
            float(roll), float(roll_rate), self._axle_share, self.horizon,
            self._step(float(speed)), rollover.prediction_yaw_step(self.model, float(speed)),
            max(rollover.LIFT_MARGIN, towards), float(lateral), eq['a_y'], eq['susp'],
            eq['z_u'])
        peak = 1.0 if peak >= 1.0 else min(1.0, max(abs(float(ltr)), float(peak) + towards))
        return peak, float(ttr)

    def steady_ltr(self, lateral: float) -> float:
        """The model's LTR in a steady turn at ``lateral`` (m/s², signed), from the table."""
        eq = self._equilibrium
        return math.copysign(float(np.interp(abs(lateral), eq['a_y'], eq['ltr'])), lateral)
