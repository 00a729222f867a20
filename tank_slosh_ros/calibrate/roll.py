"""Suspension roll stiffness from the roll gain of steady turns.

In a steady turn every point of a rigid unit accelerates sideways by ``a_y = u r`` in its own
axes (the centripetal acceleration; ``lever`` module for the transients), and an IMU on the
sprung body rolled by ``φ`` reads the lateral specific force ``f_y = a_y cos φ + g sin φ``.
So the body's roll needs no orientation output: ``sin φ = (f_y - u r cos φ) / g``, solved as
``φ = asin((f_y - u r) / g)`` to first order (``φ`` of 0.1 rad leaves 0.5 % of ``u r``), with
``f_y`` and ``r`` in ``base_link`` by the mounting and ``u`` from the odometry.

Over steady windows (speed above ``MIN_SPEED``, yaw acceleration below ``MAX_YAW_ACCEL``,
speed change below ``MAX_SPEED_CHANGE``, ``|u r|`` below ``MAX_LATERAL``, at least
``MIN_WINDOW`` s; turns with ``|r|`` above ``MIN_YAW_RATE`` and straight stretches with ``|r|``
below ``STRAIGHT_YAW_RATE``) the window means give the measured roll gain ``k`` as the slope
of ``φ`` against ``a_y`` (least squares with an intercept, which takes the accelerometer's
bias, the mounting's residual roll and a road's crossfall; it needs windows at two lateral
accelerations at least ``MIN_LATERAL_SPREAD`` apart, three in all).  The configured vehicle's
steady roll (``physics.rollover.equilibrium_path``: the roll plane with its quasi-static
liquid, the sprung roll ``φ_s`` over the ground at each ``a_y``) with every group's suspension
stiffness scaled by ``s`` gives its gain ``k(s)`` (the slope through the origin at the same
``a_y``), and ``s`` solves ``k(s) = k`` (``scipy.optimize.brentq``; ``k`` falls with ``s``, so
the ends of ``k``'s 95 % interval, Student's t, give ``s``'s interval).

The roll gain is ``m_s h / (K_φ - m_s g h)`` to first order: the same data cannot tell the
suspension's stiffness from the C.G. height, so the height is taken as configured, and the
roll damping (which a steady turn does not see) keeps its value.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import optimize, stats

from tank_slosh_ros.calibrate.mounting import (
    DriveSignals,
    Estimate,
    smoothed,
    speed_at,
    windows,
)
from tank_slosh_ros.errors import NotIdentifiableError
from tank_slosh_ros.physics.rollover import equilibrium_path
from tank_slosh_ros.physics.tank import Tank
from tank_slosh_ros.physics.vehicle import Vehicle

__all__ = ['RollEstimate', 'estimate_roll_stiffness', 'model_roll_gain', 'roll_windows']

G = 9.80665
MIN_SPEED = 5.0
"""m/s."""
MIN_YAW_RATE = 0.02
"""rad/s, a turn."""
STRAIGHT_YAW_RATE = 0.003
"""rad/s, a straight stretch."""
MAX_YAW_ACCEL = 0.01
"""rad/s²."""
MAX_SPEED_CHANGE = 0.3
"""m/s²."""
MAX_LATERAL = 0.25 * G
"""m/s², ``|u r|``: short of bump stops and wheel lift."""
MIN_WINDOW = 2.0
"""s."""
SMOOTHING = 1.0
"""s, the moving average of the yaw rate before it is differentiated."""
MIN_LATERAL_SPREAD = 0.5
"""m/s² between the windows' smallest and largest ``a_y`` for the slope."""
SCALE_RANGE = (0.2, 5.0)
"""Suspension-stiffness factors searched."""


@dataclass(frozen=True)
class RollEstimate:
    """What the steady turns give.

    Attributes:
        scale: The factor on every group's ``axles.suspension_stiffness``.
        gain: The measured roll gain ``dφ/da_y``, rad per m/s².
        model_gain: The configured vehicle's, rad per m/s².
        lateral: ``a_y`` of each window, m/s².
        roll: Body roll of each window, rad.
        offset: The fit's intercept (bias, residual mounting roll, crossfall), rad.
    """

    scale: Estimate
    gain: Estimate
    model_gain: float
    lateral: tuple[float, ...]
    roll: tuple[float, ...]
    offset: float


def roll_windows(d: DriveSignals, rotation: np.ndarray) -> list[tuple[float, float]]:
    """``(a_y m/s², φ rad)`` means of each steady window of one drive (module docstring)."""
    if len(d.t) < 3 or len(d.speed_t) < 2:
        return []
    u, du = speed_at(d)
    r = smoothed((d.rate @ rotation.T)[:, 2], d.t, SMOOTHING)
    r_dot = np.gradient(r, d.t)
    f_y = (d.force @ rotation.T)[:, 1]
    a_y = np.nan_to_num(u) * r
    steady = ((u > MIN_SPEED) & (np.abs(r_dot) < MAX_YAW_ACCEL)
              & (np.abs(du) < MAX_SPEED_CHANGE) & (np.abs(a_y) < MAX_LATERAL))
    phi = np.arcsin(np.clip((f_y - a_y) / G, -1.0, 1.0))
    out = []
    for mask in (steady & (np.abs(r) > MIN_YAW_RATE), steady & (np.abs(r) < STRAIGHT_YAW_RATE)):
        out += [(float(a_y[w].mean()), float(phi[w].mean()))
                for w in windows(mask, d.t, MIN_WINDOW)]
    return out


def _scaled(vehicle: Vehicle, scale: float) -> Vehicle:
    return dataclasses.replace(vehicle, axle_groups=tuple(
        dataclasses.replace(a, suspension_stiffness=a.suspension_stiffness * scale)
        for a in vehicle.axle_groups))


def model_roll_gain(vehicle: Vehicle, tank: Tank, lateral: np.ndarray, scale: float = 1.0
                    ) -> float:
    """The steady roll gain (rad per m/s²) at the lateral accelerations ``lateral`` (m/s²).

    The slope through the origin of the sprung roll of ``equilibrium_path`` (every group's
    suspension stiffness times ``scale``) at ``|lateral|``, the turn's side folded in.
    """
    path = equilibrium_path(_scaled(vehicle, scale), tank)
    a = np.abs(np.asarray(lateral, dtype=float))
    if a.max() > path['a_y'][-1]:
        raise NotIdentifiableError(
            f'roll stiffness not identifiable: the model tips over below {a.max():.2f} m/s²')
    phi = np.interp(a, path['a_y'], path['phi_s'])
    return float(phi @ a / (a @ a))


def estimate_roll_stiffness(drives: Sequence[DriveSignals], *, rotation: np.ndarray,
                            vehicle: Vehicle, tank: Tank) -> RollEstimate:
    """The suspension-stiffness factor that gives the drives' roll gain (module docstring).

    Args:
        drives: The drives.
        rotation: IMU-to-``base_link`` rotation (the calibrated mounting).
        vehicle: The configured vehicle.
        tank: Its tank, with the fills of the drives.

    Raises:
        NotIdentifiableError: With the reason: too few steady windows or too little spread of
            lateral acceleration, or a gain that no factor in ``SCALE_RANGE`` gives.
    """
    rows, names = [], []
    for d in drives:
        found = roll_windows(d, rotation)
        rows += found
        names += [d.name] * len(found)
    a = np.array([row[0] for row in rows])
    phi = np.array([row[1] for row in rows])
    turns = int(np.sum(np.abs(a) > MIN_LATERAL_SPREAD))
    if len(rows) < 3 or not turns or float(a.max() - a.min()) < MIN_LATERAL_SPREAD:
        raise NotIdentifiableError(
            f'roll stiffness not identifiable: {len(rows)} steady window(s) of {MIN_WINDOW:g} s, '
            f'{turns} of them turns above {MIN_LATERAL_SPREAD:g} m/s² (three windows spread '
            f'over {MIN_LATERAL_SPREAD:g} m/s² of lateral acceleration are needed, e.g. a '
            f'steady turn and a straight stretch)')
    x = np.column_stack([a, np.ones_like(a)])
    coef, *_ = np.linalg.lstsq(x, phi, rcond=None)
    dof = len(phi) - 2
    resid = phi - x @ coef
    cov = float(resid @ resid) / max(dof, 1) * np.linalg.inv(x.T @ x) if dof > 0 else \
        np.full((2, 2), math.inf)
    half = float(stats.t.ppf(0.975, dof) * math.sqrt(cov[0, 0])) if dof > 0 else math.inf
    gain = float(coef[0])
    drives_used = tuple(dict.fromkeys(names))
    turning = a[np.abs(a) > MIN_LATERAL_SPREAD]

    def scale_for(k: float) -> float:
        lo, hi = SCALE_RANGE
        f_lo = model_roll_gain(vehicle, tank, turning, lo) - k
        f_hi = model_roll_gain(vehicle, tank, turning, hi) - k
        if f_lo * f_hi > 0.0:
            return math.inf if f_hi > 0.0 else 0.0
        return float(optimize.brentq(
            lambda s: model_roll_gain(vehicle, tank, turning, s) - k, lo, hi, xtol=1e-5))

    value = scale_for(gain)
    if not SCALE_RANGE[0] < value < SCALE_RANGE[1]:
        raise NotIdentifiableError(
            f'roll stiffness not identifiable: the roll gain {gain:.4g} rad per m/s² needs a '
            f'suspension stiffness outside {SCALE_RANGE[0]:g}-{SCALE_RANGE[1]:g} times the '
            f'configured (check the C.G. height and the mounting)')
    low, high = scale_for(gain + half), scale_for(gain - half)
    return RollEstimate(
        scale=Estimate(value, low, high, len(rows), drives_used),
        gain=Estimate(gain, gain - half, gain + half, len(rows), drives_used),
        model_gain=model_roll_gain(vehicle, tank, turning), lateral=tuple(a.tolist()),
        roll=tuple(phi.tolist()), offset=float(coef[1]))
