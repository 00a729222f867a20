"""The sign of the IMU's lever arm along x, from yaw rate and lateral acceleration.

A point at ``x_p`` of a rigid unit whose point ``x_0`` has no lateral velocity (a kinematic
rear axle) accelerates sideways by ``a_y = u r + ṙ (x_p - x_0)`` (rigid-body kinematics,
Greenwood 1988, sec. 2.3), so over samples where the yaw acceleration is large enough
(``MIN_YAW_ACCEL``: lane changes, not steady turns) the slope of ``a_y - u r`` against ``ṙ``
is the lever ``x_p - x_0``: least squares with an intercept, in ``base_link`` by the
mounting, with a 95 % interval from blocks of ``BLOCK`` s.  With tyre slip ``x_0`` moves a
little, so this checks the sign (and rough size) of the configured ``imu.position`` x; it does
not replace it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy import stats

from tank_slosh_ros.calibrate.mounting import DriveSignals, Estimate, smoothed, speed_at
from tank_slosh_ros.errors import NotIdentifiableError

__all__ = ['estimate_lever']

MIN_SPEED = 5.0
"""m/s."""
MIN_YAW_ACCEL = 0.03
"""rad/s², ``|ṙ|`` of the samples used."""
SMOOTHING = 0.3
"""s, the moving average of yaw rate and lateral acceleration."""
BLOCK = 0.5
"""s: samples closer than this are not independent."""
MIN_SAMPLES = 2.0
"""s of samples needed."""


def estimate_lever(drives: Sequence[DriveSignals], *, rotation: np.ndarray) -> Estimate:
    """``x_p - x_0`` in m, with its 95 % interval (module docstring).

    Args:
        drives: The drives.
        rotation: IMU-to-``base_link`` rotation.

    Raises:
        NotIdentifiableError: Without ``MIN_SAMPLES`` s of yaw acceleration above
            ``MIN_YAW_ACCEL`` at speed.
    """
    xs, ys, seconds, names = [], [], 0.0, []
    for d in drives:
        if len(d.t) < 3:
            continue
        u, _ = speed_at(d)
        f_b = d.force @ rotation.T
        r = smoothed((d.rate @ rotation.T)[:, 2], d.t, SMOOTHING)
        r_dot = np.gradient(r, d.t)
        a_y = smoothed(f_b[:, 1], d.t, SMOOTHING)
        use = (u > MIN_SPEED) & (np.abs(r_dot) > MIN_YAW_ACCEL) & np.isfinite(u)
        if use.any():
            xs.append(r_dot[use])
            ys.append((a_y - u * r)[use])
            seconds += use.sum() * float(np.median(np.diff(d.t)))
            names.append(d.name)
    if seconds < MIN_SAMPLES:
        raise NotIdentifiableError(
            f'IMU lever arm not checked: {seconds:.1f} s of yaw acceleration above '
            f'{MIN_YAW_ACCEL:g} rad/s² at more than {MIN_SPEED:g} m/s in the drives (lane '
            f'changes), {MIN_SAMPLES:g} s needed')
    x, y = np.concatenate(xs), np.concatenate(ys)
    design = np.column_stack([np.ones_like(x), x])
    coef, *_ = np.linalg.lstsq(design, y, rcond=None)
    resid = y - design @ coef
    n_eff = max(3, int(seconds / BLOCK))
    sigma2 = float(resid @ resid) / (len(y) - 2) * len(y) / n_eff   # per independent block
    cov = sigma2 * np.linalg.inv(design.T @ design)
    half = float(stats.t.ppf(0.975, n_eff - 2) * math.sqrt(cov[1, 1]))
    lever = float(coef[1])
    return Estimate(lever, lever - half, lever + half, n_eff, tuple(names))
