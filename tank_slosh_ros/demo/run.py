"""The demo, end to end: synthesise the drive, start the node, play it live, summarise.

1. The effective parameter file is written to ``<out>/config.yaml`` and the drive is
   synthesised from it into the bag ``<out>/drive`` (``bag.synth.write_synthetic_bag``:
   deterministic, with the truth under ``/truth/``).
2. ``tank-slosh monitor --params-file <out>/config.yaml`` starts as a child process on a
   private ROS domain (``processes.private_ros_environment``); the demo's own node
   (``listener.OutputListener``) subscribes to its outputs and waits until the monitor
   subscribes to ``/imu/data`` and every output is matched.
3. ``tank-slosh play <out>/drive`` starts as a second child, publishing only the sensor topics
   with their recorded timing once it sees the node's subscriptions.  Level changes on
   ``rollover/status`` are printed as they arrive, at the stamp of the sample they were
   raised at (``results``).
4. When the player has finished (and one more second for the last outputs), both children are
   ended, the outputs go to the bag ``<out>/result``, the figure to ``<out>/demo.png``, and the
   summary (peaks, each warning's lead time before the truth's wheel lift) is printed and saved
   as ``<out>/summary.txt``.
"""

from __future__ import annotations

import contextlib
import math
import os
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

from tank_slosh_ros._io import atomic_write
from tank_slosh_ros.demo.listener import OutputListener, StatusChange
from tank_slosh_ros.demo.processes import (
    Child,
    DemoError,
    private_ros_environment,
    tank_slosh_command,
)
from tank_slosh_ros.demo.results import (
    Alert,
    Estimated,
    Truth,
    alerts,
    estimated_outputs,
    read_truth,
    write_result_bag,
)
from tank_slosh_ros.demo.scenario import Scenario, effective_parameters, write_parameter_file

__all__ = ['DemoResult', 'run_demo']

SENSOR_TOPICS = ('/imu/data', '/steering_angle', '/odom', '/fill_level')
"""What the player publishes from the drive (the truth stays in the bag)."""

READY_TIMEOUT = 60.0
"""Longest wait for the monitor's subscriptions, s (it builds its model tables first)."""

DRAIN = 1.0
"""Time given to the last outputs after the player ended, s."""


@dataclass(frozen=True)
class DemoResult:
    """What the demo produced.

    Attributes:
        out: Output folder.
        truth: The drive's ground truth.
        estimated: The monitor's outputs.
        alerts: Every WARN/ERROR with its lead time.
        summary: The printed summary.
        seconds: Wall time of each phase (``synth``, ``ready``, ``play``, ``total``), s.
    """

    out: Path
    truth: Truth
    estimated: Estimated
    alerts: list[Alert]
    summary: str
    seconds: dict[str, float]


@contextlib.contextmanager
def _environment(env: dict[str, str], names: tuple[str, ...]) -> Iterator[None]:
    """Set ``names`` from ``env`` in ``os.environ`` for the block (rclpy reads them at init)."""
    old = {n: os.environ.get(n) for n in names}
    try:
        for n in names:
            if n in env:
                os.environ[n] = env[n]
            else:
                os.environ.pop(n, None)
        yield
    finally:
        for n, v in old.items():
            if v is None:
                os.environ.pop(n, None)
            else:
                os.environ[n] = v


def _format_change(t: float, change: StatusChange) -> str:
    ttr = '   none' if not math.isfinite(change.ttr) else f'{change.ttr:5.2f} s'
    ltr = '  n/a' if math.isnan(change.ltr) else f'{change.ltr:+5.2f}'
    return (f'  t = {t:6.3f} s  {change.level_name:<5}  LTR {ltr}  TTR {ttr}  '
            f'{change.message}')


def _wait_ready(listener: OutputListener, monitor: Child, timeout: float) -> None:
    end = time.monotonic() + timeout
    while not (listener.subscribers('/imu/data') > 0 and listener.matched()):
        if not monitor.running:
            raise DemoError(f'the monitor exited with status {monitor.proc.returncode}: '
                            f'{monitor.tail()}')
        if time.monotonic() > end:
            raise DemoError(f'the monitor was not ready after {timeout:g} s: {monitor.tail()}')
        listener.spin_for(0.05)


def _summary(scenario: Scenario, truth: Truth, est: Estimated, found: list[Alert],
             out: Path, files: list[Path], *, rolled_over: bool) -> str:
    lines = ['', f'Summary ({scenario.describe()}):']
    peak = int(abs(truth.ltr).argmax())
    first_lift = truth.lifts[0] if truth.lifts else None
    lift_text = (f'first wheel lift at {first_lift[0]:.3f} s ({first_lift[1]}), '
                 f'{len(truth.lifts)} lift-offs in all' if first_lift else 'no wheel lift')
    lines.append(f'  truth:     peak |LTR| {abs(truth.ltr[peak]):.3f} at {truth.t[peak]:.3f} s; '
                 f'{lift_text}; {"ROLLED OVER" if rolled_over else "no rollover"}')
    if est.ltr.size:
        i = int(abs(est.ltr).argmax())
        lines.append(f'  estimate:  peak |LTR| {abs(est.ltr[i]):.3f} at {est.ltr_t[i]:.3f} s '
                     f'({est.ltr.size} outputs)')
    finite = [k for k, v in enumerate(est.ttr) if math.isfinite(v)]
    if finite:
        k = min(finite, key=lambda j: est.ttr[j])
        lines.append(f'             minimum TTR {est.ttr[k]:.3f} s at {est.ttr_t[k]:.3f} s')
    else:
        lines.append('             TTR never finite (no rollover predicted within the horizon)')
    if not found:
        lines.append('  warnings:  none')
    for a in found:
        until = f'{a.end:.3f} s' if math.isfinite(a.end) else 'the end'
        lead = (f'{a.lead:.3f} s before the wheel lift at {a.start + a.lead:.3f} s ({a.lift})'
                if math.isfinite(a.lead) else 'no wheel lift follows')
        lines.append(f'  {a.level:<5} from {a.start:.3f} s to {until}: {lead}')
    delays = [round(1e3 * a.delay, 1) + 0.0 for a in found if math.isfinite(a.delay)]  # ms
    if delays:   # (+ 0.0: a -0.04 ms prints as +0.0, not -0.0)
        lines.append(f'  delivery:  the warnings\' statuses came {min(delays):+.1f} to '
                     f'{max(delays):+.1f} ms off the outputs\' median latency (the times '
                     f'above are the samples they were raised at)')
    if first_lift is not None:
        before = [a for a in found if a.start <= first_lift[0]]
        if before:
            lines.append(f'  first warning {first_lift[0] - before[0].start:.3f} s before the '
                         f'first wheel lift')
        else:
            lines.append('  NO warning before the first wheel lift')
    lines.append('  wrote ' + ', '.join(str(p.relative_to(out.parent) if p.is_relative_to(
        out.parent) else p) for p in files))
    return '\n'.join(lines)


def run_demo(scenario: Scenario, *, out: Path, rate: float = 1.0, domain_id: int | None = None,
             echo: Callable[[str], None] = print) -> DemoResult:
    """Run the demo (module docstring) and return what it found.

    Args:
        scenario: The drive.
        out: Output folder (created; files in it are replaced).
        rate: Playback speed factor (1.0: real time).
        domain_id: ROS_DOMAIN_ID (default: drawn at random in 100-199).
        echo: Where the live lines go.

    Raises:
        ConfigError: For a bad configuration, fill or manoeuvre.
        DemoError: If the monitor or the player failed.
    """
    from tank_slosh_ros.bag.synth import write_synthetic_bag
    from tank_slosh_ros.config import load_config

    seconds: dict[str, float] = {}
    start = time.monotonic()
    out.mkdir(parents=True, exist_ok=True)
    params = effective_parameters(scenario)
    cfg_path = write_parameter_file(out / 'config.yaml', params,
                                    comment=f'tank-slosh demo: {scenario.describe()}')
    config = load_config(cfg_path)
    echo(f'tank-slosh demo: {scenario.describe()}')
    synth = write_synthetic_bag(config, scenario.manoeuvre, out / 'drive',
                                overrides=dict(scenario.overrides), speed=scenario.speed,
                                seed=scenario.seed, overwrite=True)
    truth = read_truth(synth.path)
    seconds['synth'] = time.monotonic() - start
    echo(f'  drive synthesised: {synth.path} ({synth.duration:.2f} s, '
         f'{synth.counts["/imu/data"]} IMU samples) in {seconds["synth"]:.1f} s')

    env = private_ros_environment(domain_id)
    domain = int(env['ROS_DOMAIN_ID'])
    changes: list[StatusChange] = []
    listener_ref: list[OutputListener] = []

    def on_change(change: StatusChange) -> None:
        changes.append(change)
        t = math.nan
        if change.stamp_ns is not None:
            t = (change.stamp_ns - truth.origin_ns) * 1e-9
        elif listener_ref and listener_ref[0].offset_ns is not None:
            t = (change.received_ns - listener_ref[0].offset_ns - truth.origin_ns) * 1e-9
        echo(_format_change(t, change) if math.isfinite(t)
             else f'  (before the drive)  {change.level_name:<5}  {change.message}')

    with _environment(env, ('ROS_AUTOMATIC_DISCOVERY_RANGE', 'ROS_LOCALHOST_ONLY')):
        listener = OutputListener(domain_id=domain, on_change=on_change)
    listener_ref.append(listener)
    monitor = player = None
    try:
        monitor = Child('monitor', tank_slosh_command('monitor', '--params-file', str(cfg_path)),
                        env=env, log=out / 'monitor.log')
        _wait_ready(listener, monitor, READY_TIMEOUT)
        seconds['ready'] = time.monotonic() - start - seconds['synth']
        echo(f'  monitor ready (ROS_DOMAIN_ID {domain}) after {seconds["ready"]:.1f} s; '
             f'playing the drive at rate {rate:g}; warnings as they arrive:')
        play_start = time.monotonic()
        player = Child('player', tank_slosh_command(
            'play', str(synth.path), '--rate', f'{rate:g}', '--topics', *SENSOR_TOPICS,
            '--wait-for', *SENSOR_TOPICS[:3]), env=env, log=out / 'player.log')
        limit = play_start + synth.duration / rate + 30.0
        while player.running:
            if time.monotonic() > limit:
                raise DemoError(f'the player did not finish in time: {player.tail()}')
            if not monitor.running:
                raise DemoError(f'the monitor exited during the drive: {monitor.tail()}')
            listener.spin_for(0.1)
        if player.proc.returncode != 0:
            raise DemoError(f'the player failed (status {player.proc.returncode}): '
                            f'{player.tail()}')
        listener.spin_for(DRAIN)
        seconds['play'] = time.monotonic() - play_start
    finally:
        for child in (player, monitor):
            if child is not None:
                child.stop()
        listener.close()
    est = estimated_outputs(listener.received, changes, origin_ns=truth.origin_ns)
    found = alerts(est, truth)
    result_bag = write_result_bag(out / 'result', listener.received, offset_ns=est.offset_ns)
    from tank_slosh_ros.demo.plot import plot_demo

    p = config.params
    png = plot_demo(out / 'demo.png', truth, est, found,
                    title=f'tank-slosh demo: {scenario.describe()}',
                    thresholds={k: p[f'warning.{k}'] for k in
                                ('warn_ltr', 'error_ltr', 'warn_ttr', 'error_ttr')},
                    horizon=p['estimator.horizon'])
    seconds['total'] = time.monotonic() - start
    text = _summary(scenario, truth, est, found, out,
                    [cfg_path, synth.path, result_bag, png, out / 'summary.txt'],
                    rolled_over=synth.rolled_over)
    text += (f'\n  time: synth {seconds["synth"]:.1f} s, node start {seconds["ready"]:.1f} s, '
             f'drive {seconds["play"]:.1f} s, total {seconds["total"]:.1f} s')
    with atomic_write(out / 'summary.txt') as fh:
        fh.write(text.lstrip('\n') + '\n')
    echo(text)
    return DemoResult(out, truth, est, found, text, seconds)
