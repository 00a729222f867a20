"""Yaw-plane state observer: a Kalman filter closed on the gyro and the accelerometer.

No sensor gives the lateral velocity (or, on a tractor-semitrailer, the articulation) that the
forward prediction starts from, so they are estimated.  The model is the yaw plane
(``physics.yaw_plane``) linearised about straight driving at the measured speed ``u``,
``ẇ = A(u) w + B(u) k δ`` with ``w = (v, r)`` (rigid) or ``(v_1, r_1, γ, r_2)`` (tractor and
semitrailer; m/s, rad/s, rad), ``A, B`` by finite differences of ``YawPlane.derivatives``
(cached per 0.25 m/s of speed) and ``k`` the learned steering gain (below).  It is stepped on
every accepted IMU sample's stamp (``estimator._kernels.kalman_step``: the transition
``Φ = e^{A h}`` and input ``Γ = ∫ e^{A s} ds B`` by their Taylor series to ``h³``, which for
``|λ| h <= 0.05`` is exact to 2e-6; ``Q_d = Q_c h``, the first-order discretisation of white
process noise; Joseph-form update) with two measurements:

- the yaw rate of the unit that carries the IMU (the gyro's z in base_link): ``r_1``, or ``r_2``
  for an IMU behind the fifth wheel;
- the lateral acceleration of the IMU's point, levelled by the estimated roll
  (``f_y cos φ - f_z sin φ``, REP 145 specific force; the IMU's own point, no lever arm moved):
  ``a_p = v̇_p + u r_p`` with the point's lateral velocity ``v_p = c · w``, ``c = (1, x_p - x_1)``
  on the tractor (or rigid vehicle), ``(1, x_h - x_1, u, x_p - x_h)`` on the semitrailer (the
  hitch's velocity ``v_1 + r_1 (x_h - x_1)`` seen in the semitrailer's axes adds ``u sin γ``
  for ``γ = ψ_1 - ψ_2``); so ``a_p = (c A + u e_r) w + c B k δ``.

Noise (``PROCESS_NOISE``, ``MEASUREMENT_NOISE``): the process noise stands for the model's
errors (cornering stiffness, load, road), the measurement noise for the sensors and for what
the linear model leaves out (roll-compensation error, vibration, road bank).  The normalised
innovation squared ``ν^T S^-1 ν`` (chi-square with 2 degrees of freedom when model and sensors
agree: mean 2) is low-passed over ``NIS_TAU``; above ``DISAGREE_NIS`` the model is said to
disagree with the sensors (the estimator then keeps the prediction from raising ERROR).

Online adaptation of the steering gain ``k`` (``SteeringGain``): where the drive is quasi-steady
(speed over ``GAIN_MIN_SPEED``, road-wheel angle over ``GAIN_MIN_STEER``, yaw acceleration
below ``GAIN_MAX_YAW_ACCEL``), the measured yaw rate against the model's steady-state yaw rate
per radian ``G(u) = -(A^-1 B)_r`` gives ``k`` by recursive least squares with exponential
forgetting (time constant ``GAIN_MEMORY`` of qualifying driving; Ljung & Söderström, *Theory and
Practice of Recursive Identification*, 1983, sec. 2.6), started from the configured 1.0 with
the weight of ``GAIN_PRIOR`` s of driving and held within ``GAIN_LIMITS``.  It absorbs a
steering ratio, a cornering stiffness or an understeer gradient that differ from the
configuration: at the steady state, only their product with the steering reaches the yaw rate.
"""

from __future__ import annotations

import math

import numpy as np

from tank_slosh_ros.estimator import _kernels
from tank_slosh_ros.physics.simulate import CoupledModel

__all__ = ['SteeringGain', 'YawObserver']

_SPEED_BIN = 0.25
"""Speed resolution of the linear models, m/s."""

MIN_SPEED = 1.0
"""Below this speed (m/s) the observer holds straight driving (``w = 0``)."""

PROCESS_NOISE = (0.5**2, 0.1**2, 0.01**2, 0.1**2)
"""Spectral densities of the process noise on ``v̇`` ((m/s²)²/Hz), ``ṙ_1`` ((rad/s²)²/Hz),
``γ̇`` ((rad/s)²/Hz) and ``ṙ_2``: the model's acceleration errors, about a fifth of a
manoeuvre's accelerations (2-3 m/s², 0.3-0.5 rad/s²)."""

MEASUREMENT_NOISE = (0.01**2, 0.7**2)
"""Variances of the yaw rate ((rad/s)²) and of the levelled lateral acceleration ((m/s²)²) per
sample: gyro noise and roll coupling; 0.05 rad of roll error (0.5 m/s²) plus vibration."""

NIS_TAU = 2.0
"""Low-pass time constant of the normalised innovation squared, s."""

DISAGREE_NIS = 9.0
"""Low-passed NIS above this: model and sensors disagree (its mean is 2 when they agree; a
two-second mean of a chi-square with 2 degrees of freedom at 200 Hz exceeds 3 with a
probability far below 1e-6)."""

GAIN_LIMITS = (0.5, 2.0)
"""Bounds of the learned steering gain (times the configured steering)."""

GAIN_MIN_SPEED = 5.0
"""m/s: slower driving does not teach the gain (tyre slip too small to matter)."""

GAIN_MIN_STEER = 0.005
"""rad of road-wheel angle below which a sample does not teach the gain."""

GAIN_MAX_YAW_ACCEL = 0.03
"""rad/s²: quasi-steady turning only (a lane change's yaw acceleration is 0.2-0.5 rad/s²)."""

GAIN_MEMORY = 20.0
"""s of qualifying driving over which old samples are forgotten (time constant)."""

GAIN_PRIOR = 0.5
"""s of qualifying driving that the configured gain 1.0 weighs at the start."""


class SteeringGain:
    """The learned steering gain (module docstring), ``value`` in ``GAIN_LIMITS``."""

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        """Back to the configured gain 1.0."""
        self._num = GAIN_PRIOR
        self._den = GAIN_PRIOR
        self.value = 1.0
        self.learned = 0.0
        """s of qualifying driving seen."""

    def update(self, dt: float, modelled: float, measured: float) -> None:
        """One sample.

        Args:
            dt: Its duration, s.
            modelled: Model's steady-state yaw rate for the measured steering at gain 1, rad/s.
            measured: Measured yaw rate, rad/s.
        """
        lam = math.exp(-dt / GAIN_MEMORY)
        # Normalised by the modelled rate, so that each second weighs the same: k ~ r_m / r_0.
        self._num = lam * self._num + dt * measured / modelled
        self._den = lam * self._den + dt
        self.learned += dt
        self.value = min(GAIN_LIMITS[1], max(GAIN_LIMITS[0], self._num / self._den))


class YawObserver:
    """Kalman filter of the yaw plane (module docstring).

    Args:
        model: The coupled model (its yaw plane).
        imu_x: x of the IMU in base_link, m.
        gain: The learned steering gain to keep (after a fill change), else a new one.
    """

    def __init__(self, model: CoupledModel, imu_x: float, *,
                 gain: SteeringGain | None = None) -> None:
        yaw = model.yaw
        self.yaw = yaw
        self.n = model.n_yaw - 4
        self._dyn = list(range(4, model.n_yaw))
        self.articulated = yaw.articulated
        x1 = yaw.unit_cg[0]
        hitch = x1 + yaw._l_hitch if self.articulated else math.inf
        self.on_trailer = self.articulated and imu_x < hitch
        self.rate_index = 3 if self.on_trailer else 1
        """Index in ``w`` of the yaw rate the gyro reads."""
        if self.on_trailer:
            self._lever = (1.0, hitch - x1, 0.0, imu_x - hitch)
        else:
            self._lever = (1.0, imu_x - x1) + (0.0,) * (self.n - 2)
        self._linear: dict[int, tuple[np.ndarray, ...]] = {}
        self.q = np.array(PROCESS_NOISE[:2] if self.n == 2 else PROCESS_NOISE)
        self.r = np.array(MEASUREMENT_NOISE)
        self.w = np.zeros(self.n)
        self.p = np.zeros((self.n, self.n))
        self.innovation = np.zeros(4)
        """Last ``(ν_r, ν_a, S_rr, S_aa)``: innovations (rad/s, m/s²) and their variances."""
        self.gain = gain or SteeringGain()
        self.reset()

    def reset(self) -> None:
        """Straight driving, with the uncertainty of a manoeuvre; NIS at its mean."""
        self.w[:] = 0.0
        self.p[:, :] = np.diag([1.0, 0.1, 0.05, 0.1][:self.n]) ** 2
        self.nis = 2.0
        self.innovation[:] = 0.0

    def linear(self, speed: float) -> tuple[np.ndarray, ...]:
        """``(A, B, H, D, G)`` at ``speed`` (m/s), cached per speed bin.

        ``H`` (2 x n) and ``D`` (2,): the measurements ``z = H w + D δ``; ``G``: steady-state
        yaw rate of the IMU's unit per rad of steering (rad/s per rad).
        """
        key = round(speed / _SPEED_BIN)
        found = self._linear.get(key)
        if found is not None:
            return found
        u = key * _SPEED_BIN
        x0 = self.yaw.initial_state(u)
        n = self.n
        base = self.yaw.derivatives(x0, 0.0, 0.0)[0][self._dyn]
        a = np.zeros((n, n))
        eps = 1e-5
        for j, idx in enumerate(self._dyn):
            x = x0.copy()
            x[idx] += eps
            a[:, j] = (self.yaw.derivatives(x, 0.0, 0.0)[0][self._dyn] - base) / eps
        b = (self.yaw.derivatives(x0, eps, 0.0)[0][self._dyn] - base) / eps
        c = np.array(self._lever)
        if self.on_trailer:
            c[2] = u
        e_r = np.zeros(n)
        e_r[self.rate_index] = 1.0
        h = np.vstack([e_r, c @ a + u * e_r])
        d = np.array([0.0, c @ b])
        try:
            steady = -np.linalg.solve(a, b)[self.rate_index] if u > 0.0 else 0.0
        except np.linalg.LinAlgError:
            steady = 0.0
        found = self._linear[key] = tuple(np.ascontiguousarray(v) for v in (
            a, b, h, d, np.array([steady])))
        return found

    def update(self, dt: float, *, steer: float, speed: float, yaw_rate: float,
               lateral: float, yaw_accel: float) -> None:
        """Step over ``dt`` (s) and correct with one IMU sample.

        Args:
            dt: Time since the last update, s (``<= 0``: correct only).
            steer: Road-wheel angle held over the step, rad (+left), as measured.
            speed: Forward speed, m/s.
            yaw_rate: Measured yaw rate of the IMU's unit, rad/s.
            lateral: Measured lateral acceleration at the IMU, levelled, m/s².
            yaw_accel: Low-passed yaw acceleration, rad/s² (the gain's steadiness test).
        """
        if speed < MIN_SPEED or not math.isfinite(dt) or dt > 1.0:
            self.reset()
            return
        a, b, h, d, steady = self.linear(speed)
        g = steady[0]
        if (speed >= GAIN_MIN_SPEED and abs(steer) >= GAIN_MIN_STEER
                and abs(yaw_accel) <= GAIN_MAX_YAW_ACCEL and g * steer != 0.0
                and yaw_rate * steer * g > 0.0):
            self.gain.update(max(dt, 0.0), g * steer, yaw_rate)
        nis = _kernels.kalman_step(a, b, h, d, self.q, self.r, self.w, self.p,
                                   self.gain.value * steer, yaw_rate, lateral, max(dt, 0.0),
                                   self.innovation)
        k = dt / (NIS_TAU + dt) if dt > 0.0 else 0.0
        self.nis += k * (min(nis, 100.0) - self.nis)

    @property
    def disagrees(self) -> bool:
        """Whether the low-passed NIS says that the model disagrees with the sensors."""
        return self.nis > DISAGREE_NIS
