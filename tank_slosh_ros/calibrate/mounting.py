"""IMU mounting from ordinary drives: gravity at standstill, then the direction of acceleration.

The mounting rotation ``R = Rz(yaw) Ry(pitch) Rx(roll)`` maps IMU axes to ``base_link``
(README, ``imu.rotation``), and the IMU reads the specific force ``f = R^T f_b`` (REP 145).

1. **Roll and pitch from gravity.** At standstill on a level road ``f_b = (0, 0, g)``, so the
   unit specific force in the IMU is ``R^T e_z = Rx(roll)^T Ry(pitch)^T e_z
   = (-sin pitch, cos pitch sin roll, cos pitch cos roll)``: ``pitch = -asin(f̂_x)``,
   ``roll = atan2(f̂_y, f̂_z)`` (yaw does not enter).  Standstill: odometry speed below
   ``STANDSTILL_SPEED``, rotation rate below ``STANDSTILL_RATE`` and ``|f|`` within
   ``STANDSTILL_FORCE`` of g (both smoothed over ``SMOOTHING`` s: a loose test of the rate,
   as a gyro's bias may be a few hundredths of rad/s), for at least ``MIN_WINDOW`` s.  The
   mean of each window's unit vector is used; a road grade or bank at the stop enters as a
   mounting error of the same angle, which stops at several places average out.
2. **Yaw from straight-line acceleration.** Levelled by that roll and pitch,
   ``f_l = Ry(pitch) Rx(roll) f = Rz(yaw)^T f_b``, and on a straight road (rotation rate, less
   the gyro's bias at standstill and smoothed, below ``STRAIGHT_RATE``) ``f_b = (a_x, 0, g)``
   with ``a_x`` the derivative of the odometry speed, so ``f_l,xy = a_x (cos yaw, -sin yaw)``:
   ``yaw = atan2(-Σ a_x f_l,y, Σ a_x f_l,x)`` (least squares over samples with
   ``|a_x| >= MIN_ACCELERATION``, in windows of ``MIN_WINDOW`` s; pulling away and braking
   both count, with their signs).  Without such a window the yaw stays as configured.

Uncertainty: each angle is estimated per window; with two or more windows the 95 % interval
is Student's t over the window estimates (their scatter holds the road's grade and the
vibration, not only the sensor noise); with one window it is the sensor-noise bound of that
window (samples grouped in blocks of ``BLOCK`` s, as neighbouring samples are correlated), and
the estimate is flagged as from a single window.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats

from tank_slosh_ros.errors import NotIdentifiableError

__all__ = [
    'DriveSignals',
    'Estimate',
    'MountingEstimate',
    'estimate_mounting',
    'mean_interval',
    'rotation_matrix',
    'smoothed',
    'speed_at',
    'windows',
]

G = 9.80665
STANDSTILL_SPEED = 0.05
"""m/s."""
STANDSTILL_RATE = 0.1
"""rad/s, the norm of the gyro's rate at standstill (smoothed; loose: gyro bias is allowed)."""
STANDSTILL_FORCE = 0.3
"""m/s², the largest ``| |f| - g |`` at standstill (smoothed)."""
STRAIGHT_RATE = 0.02
"""rad/s: the norm of the rate while accelerating straight (smoothed, less the gyro's bias
at standstill): at 10 m/s a yaw rate ``r`` adds ``u r`` across the acceleration."""
SMOOTHING = 0.5
"""s, the moving average of the rate and ``|f|`` in the window tests (vibration and noise)."""
MIN_ACCELERATION = 0.4
"""m/s², ``|du/dt|`` of the samples that give the yaw."""
MIN_WINDOW = 1.0
"""s, the shortest window of either kind."""
BLOCK = 0.5
"""s, the length of a block of correlated samples in the single-window uncertainty."""
SPEED_SMOOTHING = 0.5
"""s, the span of the central difference that gives ``du/dt`` from the odometry."""


@dataclass(frozen=True)
class DriveSignals:
    """What one drive gives the mounting estimate.

    Attributes:
        name: The drive's name (the bag's).
        t: IMU stamps, s (increasing).
        force: ``(n, 3)`` specific force in the IMU frame, m/s².
        rate: ``(n, 3)`` angular velocity in the IMU frame, rad/s.
        speed_t: Odometry stamps, s (increasing).
        speed: Odometry forward speed, m/s.
        steer_t: Steering stamps, s (increasing).
        steer: Road-wheel angle by the configured ``steering.ratio``, rad (+left).
    """

    name: str
    t: np.ndarray
    force: np.ndarray
    rate: np.ndarray
    speed_t: np.ndarray
    speed: np.ndarray
    steer_t: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
    steer: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))


@dataclass(frozen=True)
class Estimate:
    """One identified value with its 95 % interval.

    Attributes:
        value: The value (an angle in rad, a ratio: as its parameter).
        low, high: The interval, in the value's unit.
        windows: Windows it was estimated from.
        drives: Names of the drives they lie in.
    """

    value: float
    low: float
    high: float
    windows: int
    drives: tuple[str, ...]

    @property
    def half_width(self) -> float:
        """Half the interval, in the value's unit."""
        return 0.5 * (self.high - self.low)


@dataclass(frozen=True)
class MountingEstimate:
    """The IMU's mounting ``[roll, pitch, yaw]`` (``imu.rotation``), each with its interval.

    Attributes:
        roll, pitch: From gravity at standstill.
        yaw: From straight acceleration, or ``None`` where the drives hold none.
        yaw_reason: Why the yaw is ``None`` ('' otherwise).
    """

    roll: Estimate
    pitch: Estimate
    yaw: Estimate | None
    yaw_reason: str = ''

    def rotation(self, configured_yaw: float) -> tuple[float, float, float]:
        """``(roll, pitch, yaw)``, rad; ``configured_yaw`` (rad) where the yaw is not known.

        Roll and pitch do not depend on the yaw.
        """
        yaw = configured_yaw if self.yaw is None else self.yaw.value
        return self.roll.value, self.pitch.value, yaw


def rotation_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """``R = Rz(yaw) Ry(pitch) Rx(roll)`` (IMU axes to ``base_link``), angles in rad."""
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    return rz @ ry @ rx


def windows(mask: np.ndarray, t: np.ndarray, min_length: float) -> list[np.ndarray]:
    """Index arrays of the runs of ``mask`` that last at least ``min_length`` s."""
    edges = np.flatnonzero(np.diff(np.concatenate(([0], mask.astype(np.int8), [0]))))
    runs = [np.arange(a, b) for a, b in zip(edges[::2], edges[1::2], strict=True)]
    return [r for r in runs if t[r[-1]] - t[r[0]] >= min_length]


def speed_at(drive: DriveSignals) -> tuple[np.ndarray, np.ndarray]:
    """Odometry speed and its derivative at the IMU stamps (m/s, m/s²; NaN outside)."""
    st, su = drive.speed_t, drive.speed
    if len(st) < 2:
        nan = np.full(len(drive.t), math.nan)
        return nan, nan
    u = np.interp(drive.t, st, su, left=math.nan, right=math.nan)
    half = 0.5 * SPEED_SMOOTHING
    ahead = np.interp(drive.t + half, st, su, left=math.nan, right=math.nan)
    behind = np.interp(drive.t - half, st, su, left=math.nan, right=math.nan)
    return u, (ahead - behind) / SPEED_SMOOTHING


def smoothed(values: np.ndarray, t: np.ndarray, span: float = SMOOTHING) -> np.ndarray:
    """Moving average of ``values`` (``(n,)`` or ``(n, k)``) over ``span`` s."""
    if len(t) < 2:
        return values
    width = max(1, round(span / float(np.median(np.diff(t)))))
    kernel = np.ones(width) / width
    if values.ndim == 1:
        return np.convolve(values, kernel, mode='same')
    return np.column_stack([np.convolve(c, kernel, mode='same') for c in values.T])


def _blocks(t: np.ndarray) -> int:
    return max(1, int((t[-1] - t[0]) / BLOCK))


def mean_interval(values: Sequence[float], single_sigma: float, names: Sequence[str]
              ) -> Estimate:
    """The mean of per-window estimates with Student's t 95 % interval.

    With one window, its own noise bound ``single_sigma`` (rad) gives the interval.
    """
    v = np.asarray(values, dtype=float)
    v = v[0] + (v - v[0] + math.pi) % (2.0 * math.pi) - math.pi   # unwrapped about the first
    mean = float(v.mean())
    if len(v) >= 2:
        half = float(stats.t.ppf(0.975, len(v) - 1) * v.std(ddof=1) / math.sqrt(len(v)))
    else:
        half = 1.96 * single_sigma
    return Estimate(mean, mean - half, mean + half, len(v), tuple(dict.fromkeys(names)))


def estimate_mounting(drives: Sequence[DriveSignals]) -> MountingEstimate:
    """Roll and pitch from standstill gravity, then yaw from straight acceleration.

    Over every drive, as the module docstring says.

    Raises:
        NotIdentifiableError: With the reason, if no drive holds a standstill (without one,
            no angle can be found; without a straight acceleration only the yaw is missing).
    """
    rolls, pitches, names, roll_sigma, pitch_sigma = [], [], [], 0.0, 0.0
    biases = []
    for d in drives:
        u, _ = speed_at(d)
        norm = np.linalg.norm(d.force, axis=1)
        still = ((np.abs(u) < STANDSTILL_SPEED)
                 & (np.linalg.norm(smoothed(d.rate, d.t), axis=1) < STANDSTILL_RATE)
                 & (np.abs(smoothed(norm, d.t) - G) < STANDSTILL_FORCE))
        for w in windows(still, d.t, MIN_WINDOW):
            biases.append(d.rate[w].mean(axis=0))
            unit = d.force[w] / norm[w, None]
            g = unit.mean(axis=0)
            g /= np.linalg.norm(g)
            rolls.append(math.atan2(g[1], g[2]))
            pitches.append(-math.asin(max(-1.0, min(1.0, g[0]))))
            spread = unit.std(axis=0) / math.sqrt(_blocks(d.t[w]))
            roll_sigma, pitch_sigma = float(np.hypot(spread[1], spread[2])), float(spread[0])
            names.append(d.name)
    if not rolls:
        raise NotIdentifiableError(
            f'IMU mounting not identifiable: no standstill of {MIN_WINDOW:g} s in the drives '
            f'(odometry speed below {STANDSTILL_SPEED:g} m/s, rotation below '
            f'{STANDSTILL_RATE:g} rad/s)')
    roll = mean_interval(rolls, roll_sigma, names)
    pitch = mean_interval(pitches, pitch_sigma, names)
    level = rotation_matrix(roll.value, pitch.value, 0.0)   # Ry(pitch) Rx(roll)
    bias = np.mean(biases, axis=0)                          # the gyro's, rad/s

    yaws, yaw_names, yaw_sigma = [], [], 0.0
    for d in drives:
        _, a = speed_at(d)
        turning = np.linalg.norm(smoothed(d.rate - bias, d.t), axis=1)
        moving = (np.abs(a) >= MIN_ACCELERATION) & (turning < STRAIGHT_RATE)
        f_l = d.force @ level.T
        for w in windows(moving, d.t, MIN_WINDOW):
            sx, sy = float(np.sum(a[w] * f_l[w, 0])), float(np.sum(a[w] * f_l[w, 1]))
            yaws.append(math.atan2(-sy, sx))
            # residual across the direction of acceleration, per block of samples
            across = f_l[w, 0] * math.sin(yaws[-1]) + f_l[w, 1] * math.cos(yaws[-1])
            yaw_sigma = float(np.std(across) / (np.sqrt(np.mean(a[w] ** 2))
                                                * math.sqrt(_blocks(d.t[w]))))
            yaw_names.append(d.name)
    if not yaws:
        return MountingEstimate(roll, pitch, None, (
            f'IMU yaw not identifiable: no straight acceleration or braking of '
            f'{MIN_WINDOW:g} s at {MIN_ACCELERATION:g} m/s² or more in the drives (rotation '
            f'below {STRAIGHT_RATE:g} rad/s, from the odometry speed)'))
    return MountingEstimate(roll, pitch, mean_interval(yaws, yaw_sigma, yaw_names))
