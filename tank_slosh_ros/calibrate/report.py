"""The calibration report: Markdown with the estimates, and a plot of before against after."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

from tank_slosh_ros.calibrate.cornering import CorneringEstimate, yaw_rate_response
from tank_slosh_ros.calibrate.mounting import (
    DriveSignals,
    Estimate,
    MountingEstimate,
    rotation_matrix,
    speed_at,
)
from tank_slosh_ros.calibrate.roll import RollEstimate
from tank_slosh_ros.calibrate.steering import SteeringEstimate
from tank_slosh_ros.physics.yaw_plane import YawPlane

__all__ = ['write_report']


def _deg(x: float) -> str:
    return f'{math.degrees(x):+.3f}°'


def write_report(folder: Path, *, config: Path, drives: Sequence[DriveSignals],
                 configured: Sequence[float], mounting: MountingEstimate | None,
                 steering: SteeringEstimate | None, configured_ratio: float,
                 cornering: CorneringEstimate | None, yaw: YawPlane, rate_index: int,
                 roll: RollEstimate | None, damping: Estimate | None,
                 lever: Estimate | None, configured_lever: float,
                 reasons: Sequence[str], kept: Sequence[tuple[str, str]]) -> Path:
    """``folder/report.md`` and its plots; the report's path.

    ``mounting.png``: for the drive with the most samples, the specific force in ``base_link``
    by the configured and by the calibrated mounting against what the odometry says it must be
    (``f_x = du/dt``, ``f_y = 0``, ``f_z = g`` on a straight level road).  ``yaw.png`` (with
    cornering stiffnesses identified): the measured yaw rate of the window with the largest,
    against the yaw plane (``yaw``, IMU unit's rate ``rate_index``) with the configured and
    with the calibrated stiffnesses.  ``roll.png`` (with the roll stiffness identified): the
    steady windows' body roll against ``a_y`` and the model's gain before and after.  SI
    units.
    """
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    folder.mkdir(parents=True, exist_ok=True)
    lines = ['# Calibration report', '', f'Configuration: `{config}`', '',
             'Drives: ' + ', '.join(f'`{d.name}` ({d.t[-1] - d.t[0]:.1f} s)' if len(d.t)
                                    else f'`{d.name}` (no IMU)' for d in drives), '']
    if mounting is not None:
        lines += ['## IMU mounting (`imu.rotation`, R = Rz(yaw) Ry(pitch) Rx(roll))', '',
                  '| angle | configured | calibrated | 95 % interval | windows | drives |',
                  '| --- | --- | --- | --- | --- | --- |']
        for name, before, est in zip(('roll', 'pitch', 'yaw'), configured,
                                     (mounting.roll, mounting.pitch, mounting.yaw),
                                     strict=True):
            if est is None:
                lines.append(f'| {name} | {_deg(before)} | kept | | 0 | |')
                continue
            lines.append(f'| {name} | {_deg(before)} | {_deg(est.value)} | '
                         f'[{_deg(est.low)}, {_deg(est.high)}] | {est.windows} | '
                         f'{", ".join(est.drives)} |')
        single = [n for n, e in zip(('roll', 'pitch', 'yaw'),
                                    (mounting.roll, mounting.pitch, mounting.yaw),
                                    strict=True) if e is not None and e.windows == 1]
        if single:
            lines += ['', f'From one window only: {", ".join(single)} (its interval is the '
                      'sensor noise; a road grade or bank at that place is not averaged out).']
    if steering is not None:
        r, k = steering.ratio, steering.understeer
        lines += ['', '## Steering from steady turns (`steering.ratio`; understeer gradient K, '
                  'reported only)', '',
                  '| quantity | configured model | calibrated | 95 % interval | steady turns |',
                  '| --- | --- | --- | --- | --- |',
                  f'| steering.ratio | {configured_ratio:g} | {r.value:.4f} | '
                  f'[{r.low:.4f}, {r.high:.4f}] | {r.windows} |',
                  f'| K, rad s²/m | {steering.model_understeer:+.3e} | ' + (
                      f'{k.value:+.3e} | [{k.low:+.3e}, {k.high:+.3e}] | {k.windows} |'
                      if k is not None else 'not identified (3 turns over 3 m/s needed) | | |'),
                  '', f'Effective wheelbase of the configured model: '
                  f'{steering.model_wheelbase:.3f} m. Steady turns at '
                  + ', '.join(f'{u:.1f}' for u in steering.speeds) + ' m/s.']
    if cornering is not None and cornering.scales:
        before, after = cornering.rms
        lines += ['', '## Cornering stiffness (`axles.cornering_stiffness`, a factor per axle '
                  'set)', '', '| axle set | groups | factor | 95 % interval | windows | drives |',
                  '| --- | --- | --- | --- | --- | --- |']
        for name, est in cornering.scales.items():
            lines.append(f'| {name} | {", ".join(str(i) for i in cornering.groups[name])} | '
                         f'{est.value:.4f} | [{est.low:.4f}, {est.high:.4f}] | {est.windows} | '
                         f'{", ".join(est.drives)} |')
        g = cornering.steering_gain
        lines.append(f'| steering factor (on the road-wheel angle used) | | {g.value:.4f} | '
                     f'[{g.low:.4f}, {g.high:.4f}] | {g.windows} | {", ".join(g.drives)} |')
        lines += ['', 'Where the steering factor\'s interval is narrower than the steady '
                  'turns\', `steering.ratio` is the ratio used divided by it (the steady turns '
                  'assume the configured understeer gradient).']
        lines += ['', f'Yaw rate of the IMU\'s unit against the yaw plane over the '
                  f'{len(cornering.windows)} window(s): RMS {1e3 * before:.2f} mrad/s with the '
                  f'configured stiffnesses, {1e3 * after:.2f} mrad/s calibrated (the steering '
                  f'stamps fitted {1e3 * cornering.lag:+.1f} ms late beside them).', '',
                  '![yaw rate against the model](yaw.png)']
        _plot_yaw(folder / 'yaw.png', cornering, yaw, rate_index, plt)
    if roll is not None:
        e, g = roll.scale, roll.gain
        lines += ['', '## Suspension roll stiffness (`axles.suspension_stiffness`, one factor)',
                  '', '| quantity | configured model | calibrated | 95 % interval | windows |',
                  '| --- | --- | --- | --- | --- |',
                  f'| roll gain, rad per m/s² | {roll.model_gain:.4g} | {g.value:.4g} | '
                  f'[{g.low:.4g}, {g.high:.4g}] | {g.windows} |',
                  f'| stiffness factor | 1 | {e.value:.4f} | [{e.low:.4f}, {e.high:.4f}] | '
                  f'{e.windows} |', '',
                  'Steady windows (a_y m/s², body roll rad): ' + ', '.join(
                      f'({a:.2f}, {p:.4f})' for a, p in zip(roll.lateral, roll.roll,
                                                             strict=True))
                  + f'; intercept {roll.offset:+.4f} rad. The C.G. height is taken as '
                  'configured: a steady turn cannot tell it from the roll stiffness.', '',
                  '![body roll against lateral acceleration](roll.png)']
        _plot_roll(folder / 'roll.png', roll, plt)
    if damping is not None:
        lines += ['', '## Suspension roll damping (`axles.suspension_damping`, one factor)', '',
                  f'Factor {damping.value:.4f}, 95 % [{damping.low:.4f}, {damping.high:.4f}], '
                  f'from the sprung roll rate over {damping.windows} transient window(s) '
                  f'({", ".join(damping.drives)}) against the coupled model (yaw plane as '
                  'calibrated, roll plane, dynamic slosh); the interval includes what the '
                  'yaw plane\'s own fit carries into it.']
    if lever is not None:
        lines += ['', '## IMU lever arm (a check of `imu.position` x, not changed)', '',
                  f'`x_imu - x_0` (x_0: the IMU unit\'s point without lateral velocity) from '
                  f'the lane changes: {lever.value:+.2f} m, 95 % [{lever.low:+.2f}, '
                  f'{lever.high:+.2f}]; the configuration says {configured_lever:+.2f} m.']
    for reason in reasons:
        lines += ['', f'Not identified: {reason}. The configured value is kept.']
    lines += ['', '## Not identified by this version', '']
    lines += [f'- {what} (`{name}`): kept as configured.' for name, what in kept]
    if mounting is not None and drives:
        d = max(drives, key=lambda x: len(x.t))
        _, accel = speed_at(d)
        fig, axes = plt.subplots(3, 1, sharex=True, figsize=(9.0, 7.0), dpi=100)
        t = d.t - d.t[0]
        for label, rot, style in (('configured', configured, ':'),
                                  ('calibrated', mounting.rotation(configured[2]), '-')):
            f_b = d.force @ rotation_matrix(*rot).T
            for k, ax in enumerate(axes):
                ax.plot(t, f_b[:, k], ls=style, lw=0.8, label=f'f_{"xyz"[k]}, {label}')
        axes[0].plot(t, accel, color='k', lw=1.0, label='du/dt (odometry)')
        axes[1].axhline(0.0, color='k', lw=1.0)
        axes[2].axhline(9.80665, color='k', lw=1.0)
        for ax, unit in zip(axes, ('f_x [m/s²]', 'f_y [m/s²]', 'f_z [m/s²]'), strict=True):
            ax.set_ylabel(unit)
            ax.grid(True, lw=0.3)
            ax.legend(loc='upper right', fontsize=7)
        axes[0].set_title(f'{d.name}: specific force in base_link by each mounting',
                          fontsize=9)
        axes[-1].set_xlabel('t [s]')
        fig.tight_layout()
        fig.savefig(folder / 'mounting.png', format='png', metadata={'Software': None})
        plt.close(fig)
        lines += ['', '![specific force by each mounting](mounting.png)']
    report = folder / 'report.md'
    report.write_text('\n'.join(lines) + '\n')
    return report




def _plot_yaw(path: Path, cornering: CorneringEstimate, yaw: YawPlane, rate_index: int,
              plt: object) -> None:
    """The window with the largest yaw rate: measured, configured and calibrated model."""
    window = max(cornering.windows, key=lambda w: float(abs(w.yaw_rate).max()))
    calibrated = yaw.with_cornering(cornering.stiffness(yaw.cornering))
    fig, ax = plt.subplots(figsize=(9.0, 3.5), dpi=100)
    t = window.t - window.t[0]
    ax.plot(t, window.yaw_rate, color='k', lw=0.8, label='gyro (base_link z)')
    ax.plot(t, yaw_rate_response(yaw, window, rate_index), ls=':', lw=1.0,
            label='model, configured')
    fitted = window.steered(cornering.lag, cornering.steering_gain.value)
    ax.plot(t, yaw_rate_response(calibrated, fitted, rate_index), lw=1.0,
            label='model, calibrated (with the fitted steering factor and lag)')
    ax.set_xlabel('t [s]')
    ax.set_ylabel('yaw rate [rad/s]')
    ax.set_title(f'{window.drive}: yaw rate against the yaw-plane model', fontsize=9)
    ax.grid(True, lw=0.3)
    ax.legend(loc='best', fontsize=7)
    fig.tight_layout()
    fig.savefig(path, format='png', metadata={'Software': None})
    plt.close(fig)


def _plot_roll(path: Path, roll: RollEstimate, plt: object) -> None:
    """The steady windows' body roll against ``a_y``, and the model's gain before and after.

    The calibrated model's gain is the measured one, by construction.
    """
    import numpy as np

    a, phi = np.array(roll.lateral), np.array(roll.roll)
    x = np.linspace(min(0.0, float(a.min())), 1.1 * float(a.max()), 50)
    fig, ax = plt.subplots(figsize=(6.0, 4.0), dpi=100)
    ax.plot(a, phi, 'ko', ms=4, label='steady windows: asin((f_y - u r)/g)')
    ax.plot(x, roll.offset + roll.model_gain * x, ls=':', lw=1.0, label='model, configured')
    ax.plot(x, roll.offset + roll.gain.value * x, lw=1.0,
            label=f'model, calibrated (suspension x{roll.scale.value:.3f})')
    ax.set_xlabel('a_y = u r [m/s²]')
    ax.set_ylabel('body roll [rad]')
    ax.grid(True, lw=0.3)
    ax.legend(loc='upper left', fontsize=7)
    fig.tight_layout()
    fig.savefig(path, format='png', metadata={'Software': None})
    plt.close(fig)
