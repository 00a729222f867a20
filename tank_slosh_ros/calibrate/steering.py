"""Effective steering ratio and understeer gradient from steady turns at two or more speeds.

In a steady turn the yaw rate ``r`` of a vehicle in its tyres' linear range answers the
road-wheel angle ``δ`` as ``δ = r (L + K u²) / u`` (Gillespie, *Fundamentals of Vehicle
Dynamics*, 1992, eq. 6-16 with ``R = u / r``), ``L`` the effective wheelbase and ``K`` the
understeer gradient (rad s²/m here: rad per m/s² of lateral acceleration).  A steering topic
read with the configured ``steering.ratio`` gives ``δ_c = δ ratio_true / ratio_c``, so over
steady windows

    y = δ_c u / r = s L + s K u²,      s = ratio_true / ratio_c,

a straight line in ``u²`` (least squares, with its covariance).  ``L`` is the configured
model's: its linear yaw plane's steady-state gain ``G(u) = r / δ`` (``YawObserver.linear``)
fitted the same way over 5-25 m/s gives ``L`` and ``K_c``.  Then ``s = intercept / L``, the
new ``steering.ratio = s ratio_c``, and ``K = slope / s``.  With windows at one speed only
(spread below ``MIN_SPEED_SPREAD``) ``K`` is taken as the model's and only ``s`` is fitted.

Steady windows: speed above ``MIN_SPEED``, yaw rate above ``MIN_YAW_RATE``, the yaw
acceleration (the yaw rate smoothed over ``SMOOTHING`` s, differentiated) below
``MAX_YAW_ACCEL``, speed change below ``MAX_SPEED_CHANGE``, lateral acceleration ``u r`` below
``MAX_LATERAL`` (the linear range), for at least ``MIN_WINDOW`` s; the gyro is rotated into
``base_link`` by the mounting.  95 % intervals from Student's t on the fit's residuals; the
window means are the observations.

The understeer gradient is reported, not written: no single parameter holds it (it comes from
the axles' cornering stiffnesses, loads and the trailer); the cornering stiffnesses are
identified from the transients instead (``calibrate.cornering``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats

from tank_slosh_ros.calibrate.mounting import DriveSignals, Estimate, smoothed, speed_at, windows
from tank_slosh_ros.errors import NotIdentifiableError

__all__ = ['SteeringEstimate', 'estimate_steering', 'model_steady_gain']

MIN_SPEED = 5.0
"""m/s."""
MIN_YAW_RATE = 0.02
"""rad/s."""
MAX_YAW_ACCEL = 0.01
"""rad/s²."""
MAX_SPEED_CHANGE = 0.3
"""m/s², ``|du/dt|``."""
MAX_LATERAL = 2.5
"""m/s², ``|u r|``: a quarter of g, the tyres' linear range."""
MIN_WINDOW = 2.0
"""s."""
SMOOTHING = 1.0
"""s, the moving average of the yaw rate before it is differentiated."""
MIN_SPEED_SPREAD = 3.0
"""m/s between the slowest and the fastest window for ``K`` to be fitted."""
MODEL_SPEEDS = (5.0, 10.0, 15.0, 20.0, 25.0)
"""m/s at which the configured model's steady-state gain is sampled."""


@dataclass(frozen=True)
class SteeringEstimate:
    """What the steady turns give.

    Attributes:
        ratio: The new ``steering.ratio`` (topic angle per road-wheel angle).
        understeer: ``K``, rad s²/m; ``None`` where all windows are at one speed.
        model_wheelbase: ``L`` of the configured model, m.
        model_understeer: ``K`` of the configured model, rad s²/m.
        speeds: Mean speed of each window, m/s.
    """

    ratio: Estimate
    understeer: Estimate | None
    model_wheelbase: float
    model_understeer: float
    speeds: tuple[float, ...]


def model_steady_gain(gain_at: object, speeds: Sequence[float] = MODEL_SPEEDS
                      ) -> tuple[float, float]:
    """``(L, K)`` of a model from its steady-state gain ``gain_at(u)`` (rad/s per rad).

    Least squares of ``u / G(u) = L + K u²`` over ``speeds`` (m/s).
    """
    u = np.asarray(speeds, dtype=float)
    y = np.array([s / gain_at(s) for s in u])
    (lw, k), *_ = np.linalg.lstsq(np.column_stack([np.ones_like(u), u**2]), y, rcond=None)
    return float(lw), float(k)


def _steady_windows(d: DriveSignals, rotation: np.ndarray
                    ) -> list[tuple[float, float, float]]:
    """``(u, δ_c, r)`` means of each steady window of one drive (m/s, rad, rad/s)."""
    if len(d.steer_t) < 2 or len(d.t) < 2:
        return []
    u, du = speed_at(d)
    r = smoothed((d.rate @ rotation.T)[:, 2], d.t, SMOOTHING)
    r_dot = np.gradient(r, d.t)
    delta = np.interp(d.t, d.steer_t, d.steer, left=math.nan, right=math.nan)
    steady = ((u > MIN_SPEED) & (np.abs(r) > MIN_YAW_RATE) & (np.abs(r_dot) < MAX_YAW_ACCEL)
              & (np.abs(du) < MAX_SPEED_CHANGE) & (np.abs(u * r) < MAX_LATERAL)
              & (np.abs(delta) > 1e-4) & np.isfinite(delta))
    return [(float(u[w].mean()), float(delta[w].mean()), float(r[w].mean()))
            for w in windows(steady, d.t, MIN_WINDOW)]


def estimate_steering(drives: Sequence[DriveSignals], *, rotation: np.ndarray,
                      configured_ratio: float, model: tuple[float, float]) -> SteeringEstimate:
    """The steering ratio (and the understeer gradient) from the drives' steady turns.

    Args:
        drives: The drives.
        rotation: IMU-to-``base_link`` rotation (the calibrated mounting).
        configured_ratio: ``steering.ratio`` the steering angles were read with.
        model: ``(L m, K rad s²/m)`` of the configured model (``model_steady_gain``).

    Raises:
        NotIdentifiableError: With the reason, if fewer than two steady windows are found.
    """
    rows, names = [], []
    for d in drives:
        found = _steady_windows(d, rotation)
        rows += found
        names += [d.name] * len(found)
    if len(rows) < 2:
        raise NotIdentifiableError(
            f'steering ratio not identifiable: {len(rows)} steady turn(s) of {MIN_WINDOW:g} s '
            f'in the drives (speed above {MIN_SPEED:g} m/s, yaw rate above '
            f'{MIN_YAW_RATE:g} rad/s and steady, lateral acceleration below '
            f'{MAX_LATERAL:g} m/s²); two are needed')
    u, delta, r = (np.array(c) for c in zip(*rows, strict=True))
    y = delta * u / r
    wheelbase, k_model = model
    drives_used = tuple(dict.fromkeys(names))
    spread = float(u.max() - u.min())
    if spread >= MIN_SPEED_SPREAD and len(rows) >= 3:
        x = np.column_stack([np.ones_like(u), u**2])
        coef, *_ = np.linalg.lstsq(x, y, rcond=None)
        dof = len(y) - 2
        resid = y - x @ coef
        cov = float(resid @ resid) / dof * np.linalg.inv(x.T @ x)
        t = float(stats.t.ppf(0.975, dof))
        s, half_s = coef[0] / wheelbase, t * math.sqrt(cov[0, 0]) / wheelbase
        k, half_k = coef[1] / s, t * math.sqrt(cov[1, 1]) / s
        understeer = Estimate(float(k), float(k - half_k), float(k + half_k), len(y),
                              drives_used)
    else:
        each = y / (wheelbase + k_model * u**2)
        s = float(each.mean())
        half_s = float(stats.t.ppf(0.975, len(each) - 1) * each.std(ddof=1)
                       / math.sqrt(len(each)))
        understeer = None
    ratio = configured_ratio * s
    half = configured_ratio * half_s
    return SteeringEstimate(Estimate(float(ratio), float(ratio - half), float(ratio + half),
                                     len(y), drives_used),
                            understeer, wheelbase, k_model, tuple(float(v) for v in u))
