"""Suspension roll damping from the roll rate's response to the transients.

The calibrated vehicle (its cornering stiffnesses, steering factor and lag, and suspension
stiffness from ``cornering`` and ``roll``) is simulated over each window of ``cornering``
(``physics.simulate.simulate``: the coupled yaw plane, roll plane and dynamic slosh, so the
liquid's own modes are in the response), driven open loop by the measured road-wheel angle and
speed, and every group's suspension damping is scaled by ``c`` so that the sprung roll rate
matches the gyro's (about ``base_link`` x, by the mounting): least squares in ``log c``
(``scipy.optimize.minimize_scalar``, bounded) with a gyro bias per window (profiled out: each
window's residuals less their mean), after ``BURN_IN`` s of each window. A lane change or a
sine with dwell excites the roll mode (about 1 Hz on a tank semitrailer), whose damping sets
the roll rate's peaks and phase. 95 % interval from the Jacobian, the residuals' variance
inflated by their autocorrelation, as in ``cornering``, plus what the yaw plane's fitted
parameters (their covariance, ``CorneringEstimate.covariance``) carry into ``c`` by the delta
method; wider than ±``MAX_RELATIVE_WIDTH``: not identifiable.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np
from scipy import optimize, stats

from tank_slosh_ros.calibrate.cornering import (
    BURN_IN,
    CorneringEstimate,
    YawWindow,
    autocorrelation_factor,
)
from tank_slosh_ros.calibrate.mounting import DriveSignals, Estimate
from tank_slosh_ros.errors import NotIdentifiableError
from tank_slosh_ros.physics.manoeuvres import Manoeuvre
from tank_slosh_ros.physics.simulate import CoupledModel, simulate
from tank_slosh_ros.physics.tank import Tank
from tank_slosh_ros.physics.vehicle import Vehicle

__all__ = ['calibrated_vehicle', 'estimate_roll_damping', 'roll_rate_response']

SAMPLE = 0.01
"""s, the simulation's output interval."""
MIN_ROLL_RATE = 0.01
"""rad/s: a window whose largest gyro roll rate is below this does not excite the roll mode."""
MAX_RELATIVE_WIDTH = 0.20
"""Largest half-width of the 95 % interval, relative to ``c``, to count as identified."""
SCALE_RANGE = (0.1, 10.0)
"""Damping factors searched."""
STEP = 0.02
"""Step in ``log c`` of the Jacobian's central difference."""


def calibrated_vehicle(vehicle: Vehicle, *, cornering: Sequence[float] | None = None,
                       suspension: float = 1.0, damping: float = 1.0) -> Vehicle:
    """``vehicle`` with other cornering stiffnesses, suspension stiffness and damping.

    Args:
        vehicle: The vehicle.
        cornering: Cornering stiffness per group, N/rad (``None``: as configured).
        suspension: Factor on every group's suspension stiffness.
        damping: Factor on every group's suspension damping.
    """
    groups = []
    for i, a in enumerate(vehicle.axle_groups):
        groups.append(dataclasses.replace(
            a, suspension_stiffness=a.suspension_stiffness * suspension,
            suspension_damping=a.suspension_damping * damping,
            cornering_stiffness=a.cornering_stiffness if cornering is None
            else float(cornering[i])))
    return dataclasses.replace(vehicle, axle_groups=tuple(groups))


def roll_rate_response(model: CoupledModel, window: YawWindow) -> tuple[np.ndarray, np.ndarray]:
    """``(t, sprung roll rate)`` of ``model`` over ``window`` (s from its start, rad/s)."""
    t0 = float(window.t[0])
    grid = window.t - t0
    manoeuvre = Manoeuvre(
        'measured', float(grid[-1]), float(window.speed[0]),
        steer=lambda t: float(np.interp(t, grid, window.steer)),
        accel=lambda t: float(np.interp(t, grid, window.accel)))
    result = simulate(model.vehicle, model.tank, manoeuvre, model=model, sample_time=SAMPLE)
    k, n = model.n_yaw, model.roll.n_coordinates
    return result.t, result.states[:, k + n + 2]


def estimate_roll_damping(drives: Sequence[DriveSignals], *, cornering: CorneringEstimate,
                          vehicle: Vehicle, tank: Tank, rotation: np.ndarray,
                          suspension: float = 1.0) -> Estimate:
    """The factor on every group's suspension damping (module docstring).

    Args:
        drives: The drives (the windows' gyro roll rate is read from them).
        cornering: The cornering fit (its windows, stiffnesses, steering factor and lag).
        vehicle: The configured vehicle.
        tank: Its tank.
        rotation: IMU-to-``base_link`` rotation.
        suspension: The suspension-stiffness factor (``roll``), 1 if not identified.

    Raises:
        NotIdentifiableError: No window excites the roll mode, or the interval is too wide.
    """
    by_name = {d.name: d for d in drives}
    configured = [a.cornering_stiffness for a in vehicle.axle_groups]
    measured: list[np.ndarray | None] = []
    for w in cornering.windows:
        d = by_name[w.drive]
        grid = np.arange(0.0, w.t[-1] - w.t[0] + 1e-9, SAMPLE)
        rate = np.interp(w.t[0] + grid, d.t, (d.rate @ rotation.T)[:, 0])
        excited = float(np.abs(rate - np.median(rate)).max()) >= MIN_ROLL_RATE
        measured.append(rate if excited else None)
    windows = [w for w, rate in zip(cornering.windows, measured, strict=True)
               if rate is not None]
    if not windows:
        raise NotIdentifiableError(
            f'roll damping not identifiable: no transient moves the roll rate by '
            f'{MIN_ROLL_RATE:g} rad/s')

    def residuals(log_c: float, fitted: CorneringEstimate = cornering) -> np.ndarray:
        """Per window, less its mean: the gyro's bias profiled out (its least-squares value)."""
        model = CoupledModel(calibrated_vehicle(
            vehicle, cornering=fitted.stiffness(configured), suspension=suspension,
            damping=math.exp(log_c)), tank)
        out = []
        for w, rate in zip(fitted.windows, measured, strict=True):
            if rate is None:
                continue
            t, model_rate = roll_rate_response(
                model, w.steered(fitted.lag, fitted.steering_gain.value))
            n = min(len(t), len(rate))
            e = (model_rate[:n] - rate[:n])[t[:n] >= BURN_IN]
            out.append(e - e.mean())
        return np.concatenate(out)

    lo, hi = (math.log(v) for v in SCALE_RANGE)
    fit = optimize.minimize_scalar(lambda x: float(np.sum(residuals(x) ** 2)), bounds=(lo, hi),
                                   method='bounded', options={'xatol': 1e-4})
    fit_x = float(fit.x)
    res = residuals(fit_x)
    # Jacobians by central differences (2 % in c: far above the integrator's tolerance)
    jac = (residuals(fit_x + STEP) - residuals(fit_x - STEP)) / (2.0 * STEP)
    dof = len(res) - 1 - len(windows)
    var = float(res @ res) / dof * autocorrelation_factor(res) / float(jac @ jac) \
        if jac @ jac > 0.0 else math.inf
    # The yaw plane's fitted parameters carry their own uncertainty into c (delta method,
    # through the normal equation: d log c / dθ = -(J_c · J_θ) / (J_c · J_c)).
    cov = cornering.covariance
    steps = np.r_[np.full(len(cov) - 1, 0.01), 0.001]
    sensitivity = np.zeros(len(cov))
    names = list(cornering.groups)
    for i, h in enumerate(steps):
        if (i < len(names) and names[i] not in cornering.scales) or not np.isfinite(cov[i, i]):
            continue                        # kept at the configured value: no uncertainty
        e = np.zeros(len(cov))
        e[i] = h
        j_theta = (residuals(fit_x, cornering.with_offsets(e))
                   - residuals(fit_x, cornering.with_offsets(-e))) / (2.0 * h)
        sensitivity[i] = -float(jac @ j_theta) / float(jac @ jac)
    finite = np.isfinite(np.diag(cov))
    var += float(sensitivity[finite] @ cov[np.ix_(finite, finite)] @ sensitivity[finite])
    half = float(stats.t.ppf(0.975, dof)) * math.sqrt(var)
    value = math.exp(fit_x)
    used = tuple(sorted({w.drive for w in windows}))
    est = Estimate(value, math.exp(fit_x - half), math.exp(fit_x + half), len(windows), used)
    if not est.half_width <= MAX_RELATIVE_WIDTH * value or not \
            SCALE_RANGE[0] * 1.01 < value < SCALE_RANGE[1] / 1.01:
        raise NotIdentifiableError(
            f'roll damping not identifiable: 95 % interval [{est.low:.3g}, {est.high:.3g}] x '
            f'configured is wider than ±{MAX_RELATIVE_WIDTH:.0%}')
    return est
