"""Axle cornering stiffnesses from the yaw response: the yaw-plane model fitted to the gyro.

The configured vehicle's yaw plane (``physics.yaw_plane.YawPlane``: single track, tanh tyres, a
semitrailer articulated at the fifth wheel) is driven by the measured road-wheel angle and
speed over each window of the drives (classical RK4 at ``STEP`` s, the inputs interpolated
linearly and held over each step's first three stages), and the cornering stiffness of each
axle set is scaled so that the model's yaw rate of the IMU's unit matches the gyro's (about
``base_link`` z, by the mounting): least squares (``scipy.optimize.least_squares``) in the
logarithms of the scales, with a constant gyro bias per window (a bias of 0.03 °/s is 1 % of a
lane change's yaw rate), one lag of the steering stamps (a ``Float64`` steering topic has no
stamp: its samples carry their arrival times, some ms late, which makes the fitted tyres
stiffer) and a factor on the steering (the steady turns' ratio assumes the configured
understeer gradient, which the tyres being calibrated set) fitted beside them, the residuals
counted after ``BURN_IN`` s of each window (the model starts straight at the window's speed).
Axle sets: the steered groups of the tractor (or rigid vehicle), its other groups, and the
semitrailer's groups; a set the vehicle lacks is left out. The identification of tyre cornering
stiffness from yaw-rate and steering records by output-error least squares is the classical one
(e.g. Sierra, Tseng, Jain & Peng, *Vehicle System Dynamics* 44 suppl. 1, 2006; Bevly, Ryu &
Gerdes, *IEEE Trans. ITS* 7(4), 2006).

The lateral acceleration is not fitted: the IMU's lateral specific force holds ``g sin φ`` of
the body's roll, on a tank semitrailer about a third of ``a_y`` (``roll_plane``), so it
would carry the roll stiffness's error into the cornering stiffnesses.

Windows: speed above ``MIN_SPEED`` throughout, steering known, at least ``MIN_WINDOW`` s; a
window is used if its kinematic lateral acceleration ``|u r|`` (smoothed over ``SMOOTHING``
s) exceeds ``MIN_LATERAL`` somewhere and never ``MAX_LATERAL`` (beyond it the tyres leave
the range the model's friction caps were set for, and wheels may lift).

95 % intervals from the Jacobian: ``cov = s² (JᵀJ)⁻¹`` with ``s²`` the residuals' variance,
inflated by their autocorrelation (Bartlett's ``1 + 2 Σ ρ_k``, summed to the first ``ρ_k <=
0``, per window and weighted by its samples), Student's t on the residual degrees of freedom;
an interval is the scale's ``exp(log s ± t σ)``.  A set whose relative half-width exceeds
``MAX_RELATIVE_WIDTH`` is reported as not identifiable and keeps its configured value.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import optimize, stats

from tank_slosh_ros.calibrate.mounting import DriveSignals, Estimate, smoothed, speed_at
from tank_slosh_ros.errors import NotIdentifiableError
from tank_slosh_ros.physics.yaw_plane import YawPlane

__all__ = [
    'AXLE_SETS',
    'MAX_STEERING_WIDTH',
    'CorneringEstimate',
    'YawWindow',
    'autocorrelation_factor',
    'estimate_cornering',
    'yaw_rate_response',
    'yaw_windows',
]

G = 9.80665
MIN_SPEED = 10.0
"""m/s."""
MIN_WINDOW = 6.0
"""s."""
MIN_LATERAL = 0.1 * G
"""m/s², the largest ``|u r|`` of a window must exceed this."""
MAX_LATERAL = 0.3 * G
"""m/s², and no ``|u r|`` of it may exceed this."""
SMOOTHING = 0.5
"""s, the moving average of ``u r`` for the two tests."""
STEP = 0.005
"""s, the RK4 step (at 0.02 s the scales came out 1-3 % off on the model's own truck)."""
BURN_IN = 2.0
"""s at each window's start left out of the residuals."""
SCALE_RANGE = (0.2, 5.0)
"""Factors searched, on the stiffnesses and on the steering."""
MAX_LAG = 0.2
"""s, the largest lag of the steering stamps fitted (either way)."""
MAX_STEERING_WIDTH = 0.05
"""Largest relative half-width of the steering factor's interval for ``calibrate`` to take
the steering ratio from it."""
MAX_RELATIVE_WIDTH = 0.10
"""Largest half-width of a 95 % interval, relative to its scale, to count as identified."""
AXLE_SETS = ('steered', 'unsteered', 'trailer')
"""Names of the axle sets, in the order of ``CorneringEstimate.scales``."""


@dataclass(frozen=True)
class YawWindow:
    """A stretch of one drive on a common time grid of ``STEP`` s.

    Attributes:
        drive: Name of the drive.
        t: Times, s.
        steer: Road-wheel angle, rad (+left).
        speed: Forward speed, m/s.
        accel: Its derivative, m/s².
        yaw_rate: Measured yaw rate of the IMU's unit about base_link z, rad/s.
        steer_t: The steering samples' stamps, s, for ``steered``.
        steer_samples: Their road-wheel angles, rad.
    """

    drive: str
    t: np.ndarray
    steer: np.ndarray
    speed: np.ndarray
    accel: np.ndarray
    yaw_rate: np.ndarray
    steer_t: np.ndarray
    steer_samples: np.ndarray

    def steered(self, lag: float, gain: float) -> YawWindow:
        """The window with the road-wheel angle ``gain`` times the one stamped ``t + lag``.

        For steering stamps ``lag`` s late, and a steering ratio off by the factor ``1/gain``.
        """
        return dataclasses.replace(self, steer=gain * np.interp(self.t + lag, self.steer_t,
                                                                self.steer_samples))


@dataclass(frozen=True)
class CorneringEstimate:
    """The cornering-stiffness scale of each axle set, with what came of each.

    Attributes:
        scales: ``{set: Estimate}`` of the sets identified (a factor on the configured
            stiffnesses of the set's groups).
        not_identified: ``{set: reason}`` of the sets the vehicle has but the drives do not
            determine.
        groups: ``{set: indices of the vehicle's axle groups}``.
        windows: The windows fitted.
        rms: ``(configured, calibrated)`` RMS yaw-rate residual over them, rad/s.
        lag: How late the steering samples' stamps are, fitted beside the scales, s.
        steering_gain: The factor on the road-wheel angle given (``steer_scale`` times the
            steering read with the configured ratio) fitted beside the scales: the true
            ratio is the one used divided by it.
        covariance: Covariance of the fitted ``log`` scales (of every set in ``groups``, in
            its order), ``log`` steering gain and lag (s), for propagating their
            uncertainty into what is fitted on top of them (``damping``).
    """

    scales: dict[str, Estimate]
    not_identified: dict[str, str]
    groups: dict[str, list[int]]
    windows: list[YawWindow]
    rms: tuple[float, float]
    lag: float
    steering_gain: Estimate
    covariance: np.ndarray

    def with_offsets(self, offsets: np.ndarray) -> CorneringEstimate:
        """The fit moved by ``offsets`` in the ``covariance``'s parameters.

        Only the identified sets' scales move; the others stay at the configured value, as in
        ``stiffness``.
        """
        names = list(self.groups)
        scales = {k: dataclasses.replace(e, value=e.value * math.exp(offsets[names.index(k)]))
                  for k, e in self.scales.items()}
        gain = dataclasses.replace(self.steering_gain,
                                   value=self.steering_gain.value * math.exp(offsets[-2]))
        return dataclasses.replace(self, scales=scales, steering_gain=gain,
                                   lag=self.lag + offsets[-1])

    def stiffness(self, configured: Sequence[float]) -> list[float]:
        """Cornering stiffness per group (N/rad): ``configured`` times its set's scale."""
        out = [float(c) for c in configured]
        for name, est in self.scales.items():
            for i in self.groups[name]:
                out[i] *= est.value
        return out


def axle_sets(yaw: YawPlane) -> dict[str, list[int]]:
    """The vehicle's axle groups by set (``AXLE_SETS``); empty sets left out."""
    steered, trailer = yaw.steered, yaw.trailer_axles
    sets = {'steered': np.flatnonzero(steered & ~trailer),
            'unsteered': np.flatnonzero(~steered & ~trailer),
            'trailer': np.flatnonzero(trailer)}
    return {k: [int(i) for i in v] for k, v in sets.items() if len(v)}


def yaw_windows(drives: Sequence[DriveSignals], *, rotation: np.ndarray, steer_scale: float
                ) -> tuple[list[YawWindow], list[str]]:
    """The windows of the drives that excite the yaw plane, and why others do not count.

    Args:
        drives: The drives (with steering).
        rotation: IMU-to-``base_link`` rotation.
        steer_scale: Factor from ``DriveSignals.steer`` (by the configured ratio) to the
            road-wheel angle (``configured ratio / calibrated ratio``).

    Returns:
        ``(windows, notes)``: the windows; a note per window left out for exceeding
        ``MAX_LATERAL``.
    """
    found, notes = [], []
    for d in drives:
        if len(d.t) < 3 or len(d.steer_t) < 2 or len(d.speed_t) < 2:
            continue
        u, _ = speed_at(d)
        r = (d.rate @ rotation.T)[:, 2]
        lateral = np.abs(smoothed(np.nan_to_num(u) * r, d.t, SMOOTHING))
        ok = np.isfinite(u) & (u >= MIN_SPEED) & (d.t >= d.steer_t[0]) & (d.t <= d.steer_t[-1])
        edges = np.flatnonzero(np.diff(np.concatenate(([0], ok.astype(np.int8), [0]))))
        for a, b in zip(edges[::2], edges[1::2], strict=True):
            t0, t1 = d.t[a], d.t[b - 1]
            if t1 - t0 < MIN_WINDOW:
                continue
            peak = float(lateral[a:b].max())
            if peak < MIN_LATERAL:
                continue
            if peak > MAX_LATERAL:
                notes.append(f'{d.name} {t0:.1f}-{t1:.1f} s left out: |u r| reaches '
                             f'{peak / G:.2f} g (above {MAX_LATERAL / G:.2f} g)')
                continue
            found.append(_window(d, t0, t1, steer_scale, rotation))
    return found, notes


def _window(d: DriveSignals, t0: float, t1: float, steer_scale: float, rotation: np.ndarray
            ) -> YawWindow:
    t = np.arange(t0, t1, STEP)
    u, a = speed_at(d)
    steer = steer_scale * d.steer
    return YawWindow(drive=d.name, t=t, steer=np.interp(t, d.steer_t, steer),
                     speed=np.interp(t, d.t, u), accel=np.interp(t, d.t, np.nan_to_num(a)),
                     yaw_rate=np.interp(t, d.t, (d.rate @ rotation.T)[:, 2]),
                     steer_t=d.steer_t, steer_samples=steer)


def yaw_rate_response(yaw: YawPlane, window: YawWindow, rate_index: int) -> np.ndarray:
    """The model's yaw rate of the IMU's unit over ``window`` (rad/s), from straight ahead.

    Args:
        yaw: The yaw plane.
        window: Inputs (road-wheel angle, speed and its derivative) on its grid.
        rate_index: Index of that yaw rate in the state's generalised speeds
            (``YawObserver.rate_index``: 1 the tractor's, 3 the semitrailer's).
    """
    t, steer, speed, accel = window.t, window.steer, window.speed, window.accel
    x = yaw.initial_state(float(speed[0]))
    at = 4 + rate_index
    out = np.empty(len(t))
    for k in range(len(t)):
        x[3] = speed[k]
        out[k] = x[at]
        if k + 1 == len(t):
            break
        h, d, ax = t[k + 1] - t[k], float(steer[k]), float(accel[k])
        k1 = yaw.derivatives(x, d, ax)[0]
        k2 = yaw.derivatives(x + 0.5 * h * k1, d, ax)[0]
        k3 = yaw.derivatives(x + 0.5 * h * k2, d, ax)[0]
        k4 = yaw.derivatives(x + h * k3, float(steer[k + 1]), float(accel[k + 1]))[0]
        x = x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return out


def autocorrelation_factor(residual: np.ndarray) -> float:
    """Bartlett's ``1 + 2 Σ ρ_k`` up to the first non-positive ``ρ_k``."""
    r = residual - residual.mean()
    var = float(r @ r)
    total = 1.0
    if var <= 0.0:
        return total
    for k in range(1, len(r) // 4):
        rho = float(r[:-k] @ r[k:]) / var
        if rho <= 0.0:
            break
        total += 2.0 * rho
    return total


def estimate_cornering(drives: Sequence[DriveSignals], *, yaw: YawPlane, rate_index: int,
                       rotation: np.ndarray, steer_scale: float = 1.0) -> CorneringEstimate:
    """The cornering-stiffness scales of the axle sets (module docstring).

    Args:
        drives: The drives.
        yaw: The configured vehicle's yaw plane.
        rate_index: ``YawObserver.rate_index`` of the IMU's unit.
        rotation: IMU-to-``base_link`` rotation.
        steer_scale: Factor from ``DriveSignals.steer`` to the road-wheel angle.

    Raises:
        NotIdentifiableError: No window excites the yaw plane.
    """
    windows, notes = yaw_windows(drives, rotation=rotation, steer_scale=steer_scale)
    if not windows:
        extra = f' ({"; ".join(notes)})' if notes else ''
        raise NotIdentifiableError(
            f'cornering stiffness not identifiable: no drive above {MIN_LATERAL / G:.1f} g at '
            f'more than {MIN_SPEED:g} m/s for {MIN_WINDOW:g} s{extra}')
    sets = axle_sets(yaw)
    names = list(sets)
    base = yaw.cornering
    keep = [w.t >= w.t[0] + BURN_IN for w in windows]

    def model(log_scale: np.ndarray) -> YawPlane:
        c = base.copy()
        for name, ls in zip(names, log_scale, strict=True):
            c[sets[name]] *= math.exp(ls)
        return yaw.with_cornering(c)

    n = len(names)
    nw = len(windows)
    m = n + 2 + nw       # the scales' logarithms, the steering gain's, the stamps' lag, biases

    def residuals(p: np.ndarray) -> np.ndarray:
        plane = model(p[:n])
        gain = math.exp(p[n])
        return np.concatenate([
            (yaw_rate_response(plane, w.steered(p[n + 1], gain), rate_index) + bias
             - w.yaw_rate)[k] for w, k, bias in zip(windows, keep, p[n + 2:], strict=True)])

    start = residuals(np.zeros(m))
    log_range = math.log(SCALE_RANGE[0]), math.log(SCALE_RANGE[1])
    fit = optimize.least_squares(
        residuals, np.zeros(m), diff_step=1e-3,
        x_scale=np.r_[np.full(n + 1, 0.1), 0.01, np.full(nw, 1e-3)],
        bounds=(np.r_[np.full(n + 1, log_range[0]), -MAX_LAG, np.full(nw, -np.inf)],
                np.r_[np.full(n + 1, log_range[1]), MAX_LAG, np.full(nw, np.inf)]))
    res, jac = fit.fun, fit.jac
    dof = len(res) - len(fit.x)
    pieces = np.cumsum([int(k.sum()) for k in keep])[:-1]
    factor = float(np.average([autocorrelation_factor(p) for p in np.split(res, pieces)],
                              weights=[int(k.sum()) for k in keep]))
    try:
        cov = float(res @ res) / dof * factor * np.linalg.inv(jac.T @ jac)
    except np.linalg.LinAlgError:
        cov = np.full((len(fit.x), len(fit.x)), math.inf)
    t = float(stats.t.ppf(0.975, dof))
    used = tuple(sorted({w.drive for w in windows}))

    def estimate(i: int) -> Estimate:
        sigma = math.sqrt(cov[i, i]) if cov[i, i] >= 0.0 else math.inf
        return Estimate(math.exp(fit.x[i]), math.exp(fit.x[i] - t * sigma),
                        math.exp(fit.x[i] + t * sigma), len(windows), used)

    scales, lost = {}, {}
    for i, name in enumerate(names):
        est = estimate(i)
        if not SCALE_RANGE[0] * 1.01 < est.value < SCALE_RANGE[1] / 1.01:
            lost[name] = (f'cornering stiffness of the {name} axles not identifiable: the fit '
                          f'ran to the end of its range ({est.value:.3g} x configured)')
        elif not est.half_width <= MAX_RELATIVE_WIDTH * est.value:
            lost[name] = (f'cornering stiffness of the {name} axles not identifiable: 95 % '
                          f'interval [{est.low:.3g}, {est.high:.3g}] x configured is wider '
                          f'than ±{MAX_RELATIVE_WIDTH:.0%}')
        else:
            scales[name] = est
    rms_after = math.sqrt(float(res @ res) / len(res))
    return CorneringEstimate(scales=scales, not_identified=lost, groups=sets, windows=windows,
                             rms=(math.sqrt(float(start @ start) / len(start)), rms_after),
                             lag=float(fit.x[n + 1]), steering_gain=estimate(n),
                             covariance=cov[:n + 2, :n + 2].copy())
