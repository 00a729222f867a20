"""One bag through one ``Estimator``, offline and deterministic (``tank-slosh replay``).

The inputs are applied in header-stamp order (``reader.InputBag.events``; at equal stamps
fill, steering and speed before the IMU sample), exactly as the live node would see them
with no transport delay.  Between inputs ``Estimator.check_stale`` is called on the node's
status clock (``node.status_rate`` in stamp time), so gaps in the IMU produce the node's
STALE changes.  Every accepted IMU sample gives one row of the output table and the node's
outputs ``/slosh/wrench``, ``/rollover/ltr`` and ``/rollover/ttr`` (written from the table
once the bag is read); every level change gives one ``/rollover/status``.  The result bag
holds the input bag's messages (converted to CDR for ROS 1 bags) and these outputs, each
output logged at its IMU message's log time.

Everything is built in a hidden temporary folder beside ``OUT/<bag name>`` and renamed onto
it at the end, so a failed or interrupted replay leaves no half-written output.
"""

from __future__ import annotations

import contextlib
import gc
import math
import os
import shutil
import tempfile
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from tank_slosh_ros.bag import topics
from tank_slosh_ros.bag.reader import FILL, IMU, SPEED, STEERING, Copy, InputBag, bag_name
from tank_slosh_ros.bag.typestore import BagError
from tank_slosh_ros.config import Config
from tank_slosh_ros.errors import TankSloshError

__all__ = [
    'COLUMNS',
    'ReplayOptions',
    'ReplayResult',
    'replay_bag',
    'run_estimator',
    'staged_output',
]

COLUMNS = ('stamp', 't', 'ltr', 'ttr', 'predicted_peak_ltr', 'roll', 'lateral_acceleration',
           'force_x', 'force_y', 'force_z', 'moment_x', 'moment_y', 'moment_z', 'level',
           'imu_only')
"""Table columns (SI): stamps s, LTR 1, TTR s (inf: none), roll rad, a_y m/s², N, N·m,
level 0-3, imu_only 0/1; then ``fill_<i>`` per compartment."""

_INTEGER_COLUMNS = ('level', 'imu_only')

MAX_STALE_TICKS = 100
"""Status-clock ticks evaluated in one gap between inputs (a long gap needs only the first)."""


@dataclass(frozen=True)
class ReplayOptions:
    """How to replay.

    Attributes:
        inputs: Topics and message kinds of the inputs.
        typestore: Type-store name for bags without definitions.
        msg_dir: Folder of extra ``.msg`` definitions, or ``None``.
        table_format: ``csv`` or ``parquet``.
        overwrite: Replace an existing output folder.
        plots: Write the PNG plots.
        progress: Show a progress bar (only on a terminal).
    """

    inputs: topics.InputTopics = field(default_factory=topics.InputTopics)
    typestore: str = 'ros2_jazzy'
    msg_dir: str | None = None
    table_format: str = 'csv'
    overwrite: bool = False
    plots: bool = True
    progress: bool = False


@dataclass
class ReplayResult:
    """The estimator's outputs over one bag.

    Attributes:
        name: Bag name.
        source: Bag path.
        table: Columns ``COLUMNS`` plus ``fill_<i>``, one row per accepted IMU sample.
        changes: Level changes ``(stamp s, level, reason)`` in order, STALE ones included.
        counts: Messages per input role, ``imu_rejected`` and ``<role>_unusable``.
        missing: Input roles without a topic in the bag.
        health: ``Estimator.health()`` after the last input.
        errors: The first error the estimator raised per input role, if any.
        ros1: Whether the source is a ROS 1 bag.
        skipped: Input topics not copied into the result bag, with message counts.
        stamp_ns: Exact header stamp of each row, ns (int64).
        log_ns: Log time of each row's IMU message, ns (int64).
    """

    name: str
    source: str
    table: dict[str, np.ndarray]
    changes: list[tuple[float, int, str]]
    counts: dict[str, int]
    missing: list[str]
    health: dict[str, dict]
    errors: dict[str, str] = field(default_factory=dict)
    ros1: bool = False
    skipped: dict[str, int] = field(default_factory=dict)
    stamp_ns: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    log_ns: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))


def run_estimator(config: Config, bag: InputBag, *,
                  on_status: Callable[[Any, int, int], None] | None = None,
                  copy: Copy | None = None, progress: bool = False,
                  estimator: Any = None,
                  on_estimate: Callable[[], None] | None = None) -> ReplayResult:
    """Feed the bag's inputs to an estimator (a new ``Estimator`` by default) in stamp order.

    Args:
        config: The vehicle configuration.
        bag: The open input bag.
        on_status: Called with each ``EstimatorOutput`` whose level changed, its IMU
            message's log time and exact header stamp (ns) (a STALE change from the status
            clock: log time and stamp are the tick's).
        copy: Given every message of the bag (``reader.InputBag.events``).
        progress: Show a tqdm bar over the inputs.
        estimator: The estimator to feed, with the ``Estimator`` interface and no history;
            default: a new ``Estimator(config)``.
        on_estimate: Called once, as the first block of samples goes to the estimator: its
            compiled loop leaves the interpreter to other threads from then on (the replay
            imports the plot's matplotlib then: ``plotting.import_in_background``).

    Returns:
        The outputs as columns, level changes and counters.

    Raises:
        BagError: The bag cannot be read, or the estimator accepted no IMU sample.
    """
    from tank_slosh_ros.estimator import Estimator

    if estimator is None:
        estimator = Estimator(config)
    with _collection_paused():
        return _run(estimator, config, bag, on_status=on_status,
                    copy=copy, progress=progress, on_estimate=on_estimate)


@contextlib.contextmanager
def _collection_paused() -> Iterator[None]:
    """No cyclic garbage collection inside (restored after, as it was).

    A replay makes some ten small objects per message (events, samples, estimates, rows), all
    freed by reference counting; the collector, triggered every 700 allocations, would walk the
    growing lists of them again and again: a quarter of a replay's time, measured on the 30 s
    drive of ``benchmarks/bench_replay.py``.
    """
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


def _run(estimator: Any, config: Config, bag: InputBag, *,
         on_status: Callable[[Any, int, int], None] | None,
         copy: Copy | None, progress: bool,
         on_estimate: Callable[[], None] | None) -> ReplayResult:
    """``run_estimator``'s loop, with the estimator made.

    The IMU samples between two fill changes go to the estimator as one block
    (``Estimator.update_imu_block``), each with the steering and speed held when it came and
    the status ticks before it; a fill change, and the end, apply the ticks after the last
    sample themselves.
    """
    from tank_slosh_ros.estimator.block import ImuBlock
    from tank_slosh_ros.estimator.types import Level

    events, bad = bag.events(copy)
    period = 1.0 / float(config.params.get('node.status_rate', 10.0))
    tables: list[np.ndarray] = []
    stamps: list[np.ndarray] = []
    logs: list[np.ndarray] = []
    fills: list[tuple[tuple[float, ...], int]] = []
    changes: list[tuple[float, int, str]] = []
    counts = {'imu': 0, 'steering': 0, 'speed': 0, 'fill': 0, 'imu_rejected': 0}
    errors: dict[str, str] = {}
    for role, n in bad.items():
        counts[f'{role}_unusable'] = n
    names = {FILL: 'fill', STEERING: 'steering', SPEED: 'speed', IMU: 'imu'}
    next_tick: float | None = None   # the status clock's next tick, s of stamp time
    ticks: list[float] = []          # ticks due before the next IMU sample, s
    block, block_events = ImuBlock(), []

    def status(out: Any, log_ns: int, stamp_ns: int) -> None:
        changes.append((out.stamp, int(out.level), out.reason))
        if on_status is not None:
            on_status(out, log_ns, stamp_ns)

    def flush() -> None:
        nonlocal block, block_events, on_estimate
        if len(block):
            if on_estimate is not None:
                on_estimate()
                on_estimate = None
            result = estimator.update_imu_block(block)
            for k, out in result.changes:
                if out.level == Level.STALE:
                    tick_ns = round(out.stamp * 1e9)    # a STALE change at a tick
                    status(out, tick_ns, tick_ns)
                else:
                    status(out, block_events[k].log_ns, block_events[k].stamp_ns)
            keep = result.accepted
            tables.append(result.rows[keep])
            stamps.append(np.array([e.stamp_ns for e in block_events], dtype=np.int64)[keep])
            logs.append(np.array([e.log_ns for e in block_events], dtype=np.int64)[keep])
            fills.append((result.fills, int(keep.sum())))
            counts['imu_rejected'] += len(block) - int(keep.sum())
        block, block_events = ImuBlock(), []
        for now in ticks:
            stale = estimator.check_stale(now)
            if stale is not None:
                status(stale, round(now * 1e9), round(now * 1e9))
        ticks.clear()

    iterator: Any = events
    if progress:
        from tqdm import tqdm

        iterator = tqdm(events, desc=bag.path.name, unit='msg', leave=False)
    for event in iterator:
        stamp = event.stamp
        if next_tick is not None and stamp >= next_tick:
            count = min(int((stamp - next_tick) / period) + 1, MAX_STALE_TICKS)
            ticks.extend(next_tick + k * period for k in range(count))
        if next_tick is None or stamp >= next_tick:
            next_tick = (math.floor(stamp / period) + 1) * period
        kind = event.kind
        counts[names[kind]] += 1
        if kind == IMU:
            block.add(event.value, estimator.held_inputs(), ticks)
            block_events.append(event)
            ticks.clear()
            continue
        if kind == FILL:
            flush()
        try:
            if kind == STEERING:
                estimator.update_steering(stamp, event.value)
            elif kind == SPEED:
                estimator.update_speed(stamp, event.value)
            else:
                estimator.update_fill(stamp, event.value)
        except (TankSloshError, ValueError) as exc:
            # The estimator refuses an input it cannot use (the node logs and goes on).
            key = f'{names[kind]}_unusable'
            counts[key] += 1
            errors.setdefault(names[kind], f'at {stamp:.3f} s: {exc}')
    flush()
    health = estimator.health()
    n_rows = sum(len(t) for t in tables)
    if not n_rows:
        why = health.get('imu', {}).get('message', '') or 'no reason given'
        raise NoEstimatesError(f'the estimator accepted none of the {counts["imu"]} IMU samples '
                               f'({why})', counts=counts, health=health)
    if n_rows < max(_MIN_ESTIMATES, _MIN_ACCEPTED * counts['imu']):
        rejected = health.get('imu', {}).get('rejected', {})
        why = ', '.join(f'{k} {v}' for k, v in sorted(rejected.items())) or 'no reason given'
        raise NoEstimatesError(f'the estimator accepted only {n_rows} of the {counts["imu"]} '
                               f'IMU samples (refused: {why}): too little to be a result',
                               counts=counts, health=health)
    restarts = health.get('imu', {}).get('rejected', {}).get('non_finite_state', 0)
    if restarts:
        raise NoEstimatesError(f'the estimator\'s state went non-finite {restarts} times in '
                               f'the drive (restarted each time): not a result to trust',
                               counts=counts, health=health)
    ns = np.concatenate(stamps)
    return ReplayResult(name=bag_name(bag.path), source=str(bag.path),
                        table=_columns(ns, np.concatenate(tables), fills), changes=changes,
                        counts=counts, missing=list(bag.missing), health=health, errors=errors,
                        ros1=bag.ros1, stamp_ns=ns, log_ns=np.concatenate(logs))


def _columns(ns: np.ndarray, data: np.ndarray, fills: list[tuple[tuple[float, ...], int]]
             ) -> dict[str, np.ndarray]:
    """The table: ``data`` ``(rows, COLUMNS[2:])``; ``fills`` as ``(fills, rows)`` runs."""
    # t from the exact stamps in ns, without float loss.
    out = {'stamp': ns * 1e-9, 't': (ns - (ns[0] if len(ns) else 0)) * 1e-9}
    out.update((name, data[:, k]) for k, name in enumerate(COLUMNS[2:]))
    for name in _INTEGER_COLUMNS:            # written as 0, 1, 2 rather than 0.0, 1.0, 2.0
        out[name] = out[name].astype(np.int64)
    width = max((len(f) for f, _ in fills), default=0)
    for i in range(width):
        out[f'fill_{i}'] = np.concatenate([np.full(n, f[i] if i < len(f) else math.nan)
                                           for f, n in fills])
    return out


@contextlib.contextmanager
def staged_output(out_dir: str | Path, name: str, *, overwrite: bool) -> Iterator[Path]:
    """A temporary sibling of ``out_dir/name`` to write into, renamed onto it on success.

    On an exception the temporary folder is removed and ``out_dir/name`` is left as it was;
    an old ``out_dir/name`` is replaced only once the new one is complete.

    Args:
        out_dir: Output folder, created if needed.
        name: The bag's folder name inside it.
        overwrite: Whether an existing ``out_dir/name`` may be replaced.

    Yields:
        The temporary folder.

    Raises:
        BagError: The final folder exists and ``overwrite`` is false, or the output cannot
            be written.
    """
    out_dir = Path(out_dir)
    final = out_dir / name
    if final.exists() and not overwrite:
        raise BagError(f'{final} exists (use --overwrite to replace it)')
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f'.{name}.', suffix='.tmp', dir=out_dir))
        umask = os.umask(0)
        os.umask(umask)
        tmp.chmod(0o777 & ~umask)   # mkdtemp's 0700 would end up on the final folder
    except OSError as exc:
        raise BagError(f'cannot write into {out_dir}: {exc.strerror or exc}') from None
    try:
        yield tmp
        old = None
        if final.exists():
            old = tmp.with_name(f'{tmp.name}.old')
            os.replace(final, old)
        os.replace(tmp, final)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except OSError as exc:
        raise BagError(f'cannot write {final}: {exc.strerror or exc}') from None
    finally:
        with contextlib.suppress(OSError):
            if tmp.exists():
                shutil.rmtree(tmp)


_MIN_ESTIMATES = 10
"""Fewer accepted IMU samples than this are no replay result (issue 12 item 10: a bag whose
stamps were all equal "replayed" as one estimate)."""

_MIN_ACCEPTED = 0.5
"""... nor is one in which the estimator refused more than half of the IMU samples."""


class NoEstimatesError(BagError):
    """A drive that gives no result (``health`` says why).

    The estimator accepted none, or too few, of the bag's IMU samples, or its state went
    non-finite (and restarted) during the drive.

    Args:
        message: The one-line reason.
        counts: Messages read per input.
        health: ``Estimator.health()`` at the end of the bag.
    """

    def __init__(self, message: str, *, counts: dict, health: dict) -> None:
        super().__init__(message)
        self.counts, self.health = counts, health


def replay_bag(path: str | Path, config: Config, out_dir: str | Path,
               options: ReplayOptions | None = None, *, estimator: Any = None
               ) -> tuple[ReplayResult, Path]:
    """Replay one bag and write ``out_dir/<bag name>/`` (result bag, table, summary, plots).

    Args:
        path: Bag folder or file.
        config: Vehicle configuration.
        out_dir: Parent of the bag's output folder.
        options: Topics, formats and flags.
        estimator: As ``run_estimator``'s (default: a new ``Estimator(config)``).

    Returns:
        The outputs and the folder written.

    Raises:
        BagError: Unreadable or unsuitable bag, or an output that cannot be written.  A bag
            whose IMU samples were all refused (``NoEstimatesError``) still gets
            ``out_dir/<bag name>/summary.json`` with the estimator's diagnosis (status
            ``failed``, ``error``, ``counts``, ``health``), and nothing else.
    """
    from tank_slosh_ros.bag import outputs, plotting
    from tank_slosh_ros.bag.typestore import load_typestore, shared_typestore

    options = options or ReplayOptions()
    path = Path(path)
    if options.table_format == 'parquet':
        outputs.require_parquet()
    store = shared_typestore(options.typestore) if options.msg_dir is None \
        else load_typestore(options.typestore, msg_dir=options.msg_dir)
    name = bag_name(path)
    refused: NoEstimatesError | None = None
    with staged_output(out_dir, name, overwrite=options.overwrite) as tmp:
        try:
            with InputBag(path, typestore=store, inputs=options.inputs) as bag:
                with outputs.ResultBag(tmp / f'{name}_result', bag, config) as result:
                    replay = run_estimator(
                        config, bag, on_status=result.write_status, copy=result,
                        progress=options.progress, estimator=estimator,
                        on_estimate=plotting.import_in_background if options.plots else None)
                    result.write_outputs(replay)
                replay.skipped = dict(result.skipped)
        except NoEstimatesError as exc:
            refused = exc
            shutil.rmtree(tmp / f'{name}_result', ignore_errors=True)
            outputs.write_json(tmp / 'summary.json', {
                'bag': name, 'source': str(path), 'config': config.path.name,
                'status': 'failed', 'error': str(exc), 'counts': exc.counts,
                'health': exc.health})
        else:
            outputs.write_products(tmp, replay, config, table_format=options.table_format,
                                   plots=options.plots)
    if refused is not None:
        raise refused
    return replay, Path(out_dir) / name
