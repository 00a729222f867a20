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

Online adaptation of the steering gain ``k`` (``SteeringGain``): the measured yaw rate against
the yaw rate of the same linear yaw plane run open loop on the measured steering at gain 1
(``_kernels.zoh_step``).  The model is linear in the steering, so the response to ``k δ`` is
``k`` times the response to ``δ`` in transients as much as in steady turns, and ``k`` is the
least-squares ratio ``Σ r_m r_0 / Σ r_0²`` (output error; Ljung, *System Identification*, 2nd
ed., 1999, sec. 7.3) with exponential forgetting (time constant ``GAIN_MEMORY`` of driving that
turns, so that straight roads keep what was learned), started from the configured 1.0 with the
weight of ``GAIN_PRIOR`` s of turning at ``GAIN_REFERENCE_RATE``, and held within
``GAIN_LIMITS``.  Samples teach above ``GAIN_MIN_SPEED`` and in the tyres' linear range
(``GAIN_MAX_LATERAL``), where both the measured and the modelled yaw acceleration are below
``GAIN_MAX_YAW_ACCEL``.  It absorbs a steering ratio, a cornering stiffness or an understeer
gradient that differ from the configuration: in the linear range only their combined effect
reaches the yaw rate.  (A ratio of steady-state yaw rates instead, taken where the measured yaw
acceleration was small, learned 0.6-0.7 on drives of the model itself: the articulated truck's
yaw rate lags its steering by ~0.7 s, and a slow ramp of steering is "steady" in ``ṙ``.)

The same estimate with one second of memory, the *response gain*, says how the truck answers
its steering now.  While it is off the learned gain by more than ``DISAGREE_RESPONSE`` (before
a truck has been learned, or after its load or the road changed) the model is said to disagree
with the sensors and the prediction holds the steering at the response gain.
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

INNOVATION_GATE = 25.0
"""A sample whose normalised innovation squared exceeds this does not update the filter (a
chi-square with 2 degrees of freedom exceeds 25 with probability 4e-6: a glitch, not a turn);
it is counted (``outliers``) and enters the low-passed NIS clipped at ``NIS_CLIP``."""

NIS_CLIP = 100.0
"""Largest per-sample NIS taken into the low-passed NIS."""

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

GAIN_MAX_LATERAL = 2.5
"""m/s² (0.25 g) of measured ``u r`` above which a sample does not teach the gain:
the linear model holds in the tyres' linear range only; nearer the limit the saturating tyres of
the prediction's nonlinear model give the lower gain themselves."""

GAIN_MAX_YAW_ACCEL = 0.05
"""rad/s² of yaw acceleration, measured (smoothed) and of the open-loop model, above which a
sample does not teach the gain: in transients a truck whose yaw dynamics differ from the
model's (its lag) would bias the ratio; in steady turns and slow ramps (where truck and model
lag alike) it holds."""

GAIN_MEMORY = 20.0
"""s of turning driving over which old samples are forgotten (time constant)."""

GAIN_REFERENCE_RATE = 0.05
"""rad/s: a sample whose modelled yaw rate is this or more counts as turning in full."""

GAIN_PRIOR = 1.0
"""s of turning at ``GAIN_REFERENCE_RATE`` that the configured gain 1.0 weighs at the start."""

RESPONSE_MEMORY = 1.0
"""s: the memory of the *response* gain, the same estimate over the last second of turning:
how this truck answers its steering now."""

DISAGREE_RESPONSE = 0.25
"""Response gain off the learned one by more than this fraction: model and sensors disagree
(a truck that has not been learned yet, a load or road that changed); the prediction then
holds the steering at the response gain, and may raise WARN but not ERROR."""


class SteeringGain:
    """The learned steering gain (module docstring), ``value`` in ``GAIN_LIMITS``.

    Its state is the row ``[Σ λ r_m r_0, Σ λ r_0², s learned, value, memory]`` that
    ``_kernels.observer_step`` updates (``GAIN_ROW``).

    Args:
        memory: Forgetting time constant, s of turning driving.
        prior: s of turning at ``GAIN_REFERENCE_RATE`` that the configured 1.0 weighs.
    """

    def __init__(self, memory: float = GAIN_MEMORY, prior: float = GAIN_PRIOR) -> None:
        self.prior = float(prior)
        self.row = np.zeros(5)
        self.row[4] = float(memory)
        self.reset()

    def reset(self) -> None:
        """Back to the configured gain 1.0."""
        self.row[0] = self.row[1] = self.prior * GAIN_REFERENCE_RATE**2
        self.row[2] = 0.0
        self.row[3] = 1.0

    @property
    def value(self) -> float:
        """The gain, times the configured steering."""
        return float(self.row[3])

    @property
    def learned(self) -> float:
        """S of turning driving seen (weighted as the forgetting is)."""
        return float(self.row[2])

    def update(self, dt: float, modelled: float, measured: float) -> None:
        """One sample (``_kernels.gain_update``).

        Args:
            dt: Its duration, s.
            modelled: Open-loop model's yaw rate at gain 1, rad/s.
            measured: Measured yaw rate, rad/s.
        """
        _kernels.gain_update(self.row, dt, modelled, measured, _LEARNING)


_LEARNING = np.array([GAIN_MIN_SPEED, GAIN_MAX_LATERAL, GAIN_MAX_YAW_ACCEL, GAIN_REFERENCE_RATE,
                      *GAIN_LIMITS, NIS_TAU, NIS_CLIP, INNOVATION_GATE])
"""The constants of ``_kernels.observer_step``, in its ``cfg`` layout."""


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
        n = self.n
        self.q = np.array(PROCESS_NOISE[:2] if n == 2 else PROCESS_NOISE)
        self.r = np.array(MEASUREMENT_NOISE)
        self._cfg = np.concatenate([_LEARNING, self.q, self.r, [float(self.rate_index)]])
        """``_kernels.observer_step``'s constants."""
        # One state array for the compiled step (``_kernels.observer_step``'s layout); the
        # attributes below are views of it.
        self.state = np.zeros(_kernels.observer_state_size(n))
        w, p, w_open, innov, g, resp, stats = _kernels.observer_views(self.state, n)
        self.w = w
        self.p = p
        self.w_open = w_open
        """The open-loop linear yaw plane at gain 1 (the gain's reference)."""
        self.innovation = innov
        """Last ``(ν_r, ν_a, S_rr, S_aa)``: innovations (rad/s, m/s²) and their variances."""
        self.gain = gain or SteeringGain()
        g[:] = self.gain.row
        self.gain.row = g
        self.response = SteeringGain(RESPONSE_MEMORY, RESPONSE_MEMORY * GAIN_PRIOR / GAIN_MEMORY)
        """The response gain (``RESPONSE_MEMORY``)."""
        resp[:] = self.response.row
        self.response.row = resp
        self.stats = stats
        """``[low-passed NIS, outliers]``."""
        self.reset()

    def reset(self) -> None:
        """Straight driving, with the uncertainty of a manoeuvre; NIS at its mean."""
        self.idle = True
        """Reset and not updated since (``reset`` again is a no-op: the IMU-only path calls it
        per sample)."""
        self.w[:] = 0.0
        self.w_open[:] = 0.0
        self.p[:, :] = np.diag([1.0, 0.1, 0.05, 0.1][:self.n]) ** 2
        self.stats[0] = 2.0
        self.innovation[:] = 0.0

    def linear(self, speed: float) -> tuple[np.ndarray, ...]:
        """``(A, B, H, D, G, packed)`` at ``speed`` (m/s), cached per speed bin.

        ``H`` (2 x n) and ``D`` (2,): the measurements ``z = H w + D δ``; ``G``: steady-state
        yaw rate of the IMU's unit per rad of steering (rad/s per rad; 0 if ``A`` is
        singular); ``packed``: ``A, B, H, D`` flat, ``_kernels.observer_step``'s ``model``.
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
        found = self._linear[key] = (*(np.ascontiguousarray(v) for v in (
            a, b, h, d, np.array([steady]))), np.concatenate([a.ravel(), b, h.ravel(), d]))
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
            yaw_accel: Measured yaw acceleration, smoothed, rad/s² (the gain's steadiness).
        """
        if speed < MIN_SPEED or not math.isfinite(dt) or dt > 1.0:
            if not self.idle:
                self.reset()
            return
        self.idle = False
        packed = self.linear(speed)[5]
        # the open-loop model, the gains, the filter and the NIS in one compiled call
        _kernels.observer_step(packed, self.state, self._cfg, steer, speed, yaw_rate, lateral,
                               yaw_accel, max(dt, 0.0))

    @property
    def nis(self) -> float:
        """The normalised innovation squared, low-passed over ``NIS_TAU``."""
        return float(self.stats[0])

    @property
    def outliers(self) -> int:
        """Samples the innovation gate kept out of the filter."""
        return int(self.stats[1])

    @property
    def disagrees(self) -> bool:
        """Whether model and sensors disagree.

        The low-passed NIS over ``DISAGREE_NIS``, or the response gain off the learned one by
        more than ``DISAGREE_RESPONSE``.
        """
        return self.nis > DISAGREE_NIS or \
            abs(self.response.value / self.gain.value - 1.0) > DISAGREE_RESPONSE

    @property
    def steering_gain(self) -> float:
        """The gain the prediction holds the steering at.

        The learned one, or the response gain while the two disagree.
        """
        g = self.gain.value
        r = self.response.value
        return r if abs(r / g - 1.0) > DISAGREE_RESPONSE else g
