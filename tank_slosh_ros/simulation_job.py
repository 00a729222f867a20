"""The ``tank-slosh simulate`` job: build a manoeuvre, simulate it, write CSV, plot, summary."""

from __future__ import annotations

import dataclasses
import inspect
import math
from pathlib import Path

import numpy as np

from tank_slosh_ros.config import Config
from tank_slosh_ros.errors import ConfigError
from tank_slosh_ros.physics.manoeuvres import MANOEUVRES, Manoeuvre
from tank_slosh_ros.physics.roll_plane import LiquidMode
from tank_slosh_ros.physics.sections import G0
from tank_slosh_ros.physics.simulate import SimulationResult, simulate
from tank_slosh_ros.physics.vehicle import Vehicle
from tank_slosh_ros.plots import plot_simulation, write_csv

__all__ = ['build_manoeuvre', 'run_simulation', 'summarise']


def _driver_wheelbase(vehicle: Vehicle) -> float:
    """Wheelbase of the steered unit (the tractor of a semitrailer), m."""
    tractor = [a.x for a in vehicle.axle_groups if not a.on_trailer]
    return -min(tractor)


MAX_SPEED = 70.0
"""Largest initial speed of a manoeuvre, m/s (the estimator's plausible speed range)."""

MAX_DURATION = 3600.0
"""Longest manoeuvre, s: an hour of drive (issue 12 item 14: 1e9 s asked for 745 GiB)."""


def build_manoeuvre(name: str, vehicle: Vehicle, *, speed: float | None = None,
                    overrides: dict[str, float] | None = None) -> Manoeuvre:
    """A named manoeuvre for ``vehicle`` with keyword overrides (SI units).

    Raises:
        ConfigError: For an unknown manoeuvre or parameter, a value that is not finite, a speed
            outside ``(0, MAX_SPEED]`` or a duration outside ``(0, MAX_DURATION]``.
    """
    if name not in MANOEUVRES:
        raise ConfigError(f'unknown manoeuvre {name!r} (known: {", ".join(sorted(MANOEUVRES))})')
    builder = MANOEUVRES[name]
    accepted = inspect.signature(builder).parameters
    kwargs = dict(overrides or {})
    unknown = sorted(set(kwargs) - set(accepted))
    if unknown:
        raise ConfigError(f'manoeuvre {name} has no parameter {unknown[0]} (it takes: '
                          f'{", ".join(accepted)})')
    if speed is not None:
        kwargs['speed'] = speed
    for key, value in kwargs.items():
        value = float(value)
        if not math.isfinite(value):
            raise ConfigError(f'manoeuvre {name}: {key} = {value!r} is not a finite number')
        if key == 'speed' and not 0.0 < value <= MAX_SPEED:
            raise ConfigError(f'manoeuvre {name}: speed = {value:g} m/s is out of range '
                              f'(0, {MAX_SPEED:g}] m/s')
        if key == 'duration' and not 0.0 < value <= MAX_DURATION:
            raise ConfigError(f'manoeuvre {name}: duration = {value:g} s is out of range '
                              f'(0, {MAX_DURATION:g}] s')
    if 'wheelbase' in accepted:
        kwargs.setdefault('wheelbase', _driver_wheelbase(vehicle))
    try:
        return builder(**kwargs)
    except ValueError as exc:
        raise ConfigError(f'manoeuvre {name}: {exc}') from None


def summarise(result: SimulationResult) -> str:
    """A few lines: peaks, wheel lifts and the verdict."""
    c = result.columns
    lines = [f'{result.manoeuvre}: {result.t[-1]:.2f} s simulated',
             f'  peak |a_y| {np.max(np.abs(c["a_y"])) / G0:.3f} g, peak |LTR| '
             f'{np.max(np.abs(c["ltr"])):.3f}, peak |roll| '
             f'{np.degrees(np.max(np.abs(c["phi_s"]))):.2f} deg',
             f'  liquid on vehicle: peak |Y| {np.max(np.abs(c["Y_liq"])) / 1e3:.1f} kN, '
             f'|K| {np.max(np.abs(c["K_liq"])) / 1e3:.1f} kN·m, '
             f'|N| {np.max(np.abs(c["N_liq"])) / 1e3:.1f} kN·m']
    for when, group, side in result.wheel_lift:
        lines.append(f'  wheel lift: {group} {side} at {when:.3f} s')
    lines.append('  ROLLED OVER' if result.rolled_over else '  no rollover')
    return '\n'.join(lines)


def run_simulation(config: Config, manoeuvre: str, *, out: str | Path,
                   speed: float | None = None, fill: float | None = None,
                   liquid: LiquidMode = 'dynamic',
                   overrides: dict[str, float] | None = None) -> str:
    """Simulate, write ``<out>/<manoeuvre>.csv`` and ``.png``, return the summary text."""
    vehicle = config.require_vehicle()
    tank = config.tank
    if fill is not None:
        if not 0.0 <= fill <= 1.0:
            raise ConfigError(f'--fill must be a volume fraction in [0, 1], got {fill!r}')
        tank = dataclasses.replace(tank, compartments=tuple(
            dataclasses.replace(c, fill=fill) for c in tank.compartments))
    m = build_manoeuvre(manoeuvre, vehicle, speed=speed, overrides=overrides)
    result = simulate(vehicle, tank, m, liquid=liquid)
    out = Path(out)
    csv_path = write_csv(out / f'{m.name}.csv', result)
    png_path = plot_simulation(out / f'{m.name}.png', result, title=m.description)
    return f'{summarise(result)}\n  wrote {csv_path} and {png_path}'
