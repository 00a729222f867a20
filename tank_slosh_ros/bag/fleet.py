"""Many bags at once: parallel jobs (processes or a Dask cluster) and the fleet table.

A job is one bag through ``replay.replay_bag`` or ``validate.validate_bag``; it never raises:
a bag that fails gives a row with its one-line error, and the others go on.  With ``--jobs N``
they run in this process and ``N - 1`` workers of a ``concurrent.futures.ProcessPoolExecutor``,
each taking the next bag when it is free, or, with ``--scheduler ADDRESS``, on a Dask
distributed cluster (``dask.distributed.Client(address)``).  The rows are sorted by
risk (highest level reached, then peak ``|LTR|``, then shortest TTR; failed bags last) and
written as ``fleet.csv`` and ``fleet.md``.

Building the first ``Estimator`` of a configuration in a process costs seconds (the slosh
models' FEM mode tables and CG loci, the numba kernels); the physics keeps them in per-process
caches, so every later ``Estimator`` of the same configuration builds in about a millisecond.
``warm`` does that first build (and a few updates, which load the compiled kernels) once per
process and distinct configuration file content.  ``run_jobs`` warms this process before it
starts the pool, so that forked workers inherit the tables; workers of another start method
(and Dask's) warm themselves once, in the pool's initializer or their first job.  Every bag
still gets a new ``Estimator``: ``Estimator.reset`` keeps the counters and the last fill,
steering and speed by contract, so a reset estimator would not report what a fresh one does.
Bags are handed out largest first, so that the last bag to start is a small one.

With ``--jobs N >= 2`` every process runs the BLAS libraries (numpy's and scipy's OpenBLAS) on
one thread, through ``threadpoolctl``: the estimator's matrices are small, and each BLAS
library's second thread mostly spins, so that two workers on two cores would fight for them
(measured: about 10 % more CPU time per batch).  ``--jobs 1`` keeps the threads.
"""

from __future__ import annotations

import csv
import ctypes
import gc
import hashlib
import io
import itertools
import math
import os
import sys
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tank_slosh_ros._io import atomic_write
from tank_slosh_ros.bag.reader import bag_name, check_bag_path
from tank_slosh_ros.bag.typestore import BagError
from tank_slosh_ros.errors import TankSloshError

__all__ = ['Job', 'check_output_dir', 'check_unique_names', 'risk_key', 'run_job',
           'run_jobs', 'warm', 'write_fleet_table']

_LEVEL_RANK = {'ERROR': 2, 'WARN': 1, 'OK': 0, 'STALE': 0}

_WARM: set[str] = set()
"""Configuration contents (sha256) this process has built an ``Estimator`` of."""



@dataclass(frozen=True)
class Job:
    """One bag to process (picklable: paths as strings, options as a frozen dataclass).

    Attributes:
        kind: ``replay`` or ``validate``.
        bag: Bag path.
        config: Configuration file path.
        out_dir: Parent of the bag's output folder.
        options: ``replay.ReplayOptions`` or ``validate.ValidateOptions``.
    """

    kind: str
    bag: str
    config: str
    out_dir: str
    options: Any


def _content_key(path: str) -> str | None:
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:
        return None


def warm(config_paths: Sequence[str]) -> None:
    """Build one ``Estimator`` per distinct configuration in this process (module docstring).

    The bag tools are readied too: their modules imported and the shared ROS 2 Jazzy type
    store built (every replay writes its outputs with it), which otherwise costs a process's
    first bag ~0.3 s (rosbags imports the type stores of every ROS 2 release to build one).

    Warming only saves time: a configuration that cannot be read or built, or any failure
    here, is skipped, and the jobs of that configuration then report the error themselves.

    Args:
        config_paths: Configuration files (repeats and already warm ones cost a file read).
    """
    import rosbags.highlevel  # noqa: F401  (imported here for its cost)

    from tank_slosh_ros.bag import mcap_chunks, outputs, validate  # noqa: F401  (likewise)
    from tank_slosh_ros.bag.typestore import shared_typestore
    from tank_slosh_ros.config import load_config
    from tank_slosh_ros.estimator.warm_up import warm_up_block

    shared_typestore()

    for path in dict.fromkeys(config_paths):
        key = _content_key(path)
        if key is None or key in _WARM:
            continue
        try:
            warm_up_block(load_config(path))
        except Exception:  # the job meets the same failure and reports it
            continue
        _WARM.add(key)


def _init_worker(config_paths: Sequence[str]) -> None:
    """A pool worker: BLAS on one thread for good, then ``warm``."""
    from threadpoolctl import threadpool_limits

    threadpool_limits(limits=1, user_api='blas')
    warm(config_paths)


def run_job(job: Job) -> dict:
    """Process one bag; return its fleet row (``status`` ``ok`` or ``failed`` + ``error``)."""
    from tank_slosh_ros.config import load_config

    row: dict[str, Any] = {'bag': bag_name(Path(job.bag)), 'source': job.bag}
    try:
        check_bag_path(Path(job.bag))   # before the model is built (issue 12 item 15)
        warm([job.config])
        config = load_config(job.config)
        if job.kind == 'replay':
            from tank_slosh_ros.bag.outputs import summarise
            from tank_slosh_ros.bag.replay import replay_bag

            replay, folder = replay_bag(job.bag, config, job.out_dir, job.options)
            row.update(replay_row(summarise(replay, config)), output=str(folder))
        elif job.kind == 'validate':
            from tank_slosh_ros.bag.validate import validate_bag

            report, folder = validate_bag(job.bag, config, job.out_dir, job.options)
            row.update(report['metrics'], output=str(folder),
                       failed_conditions=' '.join(report['failed_conditions']))
        else:
            raise ValueError(f'unknown job kind {job.kind!r}')
    except (TankSloshError, ValueError, OSError) as exc:
        return {**row, 'status': 'failed', 'error': _one_line(str(exc))}
    except Exception as exc:  # one bad bag must not stop the fleet
        return {**row, 'status': 'failed',
                'error': _one_line(f'internal error: {type(exc).__name__}: {exc}')}
    row['status'] = 'ok'
    return row


def _one_line(text: str) -> str:
    return ' '.join(text.split())


def replay_row(summary: dict) -> dict:
    """The fleet-table fields of one replay summary."""
    t = summary['time_at_level']
    return {'estimates': summary['estimates'], 'duration': summary['duration'],
            'max_level': summary['max_level'],
            'peak_ltr': abs(summary['peak_ltr']['value'] or 0.0),
            'min_ttr': summary['min_ttr']['value'],
            'warn_s': t['WARN'], 'error_s': t['ERROR'], 'stale_s': t['STALE'],
            'peak_force_y': abs(summary['peak_force']['y']['value'] or 0.0),
            'missing_inputs': ','.join(summary['missing_inputs'])}


def risk_key(row: dict) -> tuple:
    """Sort key: failed last; then highest level, largest ``|LTR|``, shortest TTR first."""
    if row.get('status') != 'ok':
        return (1, 0, 0.0, 0.0, row['bag'])
    level = _LEVEL_RANK.get(str(row.get('max_level', 'OK')), 0)
    peak = row.get('peak_ltr') or row.get('ltr_peak_estimate') or 0.0
    ttr = row.get('min_ttr')
    return (0, -level, -float(peak), math.inf if ttr is None else float(ttr), row['bag'])


def run_jobs(jobs: Sequence[Job], *, workers: int = 1, scheduler: str | None = None,
             on_done: Callable[[dict], None] | None = None,
             connect_timeout: float = 10.0) -> list[dict]:
    """Run ``jobs`` (in-process, in a process pool, or on Dask); rows sorted by risk.

    Args:
        jobs: The bags.
        workers: Processes working on the jobs, this one included (1: only this one).
        scheduler: Dask scheduler address (``tcp://host:8786``); overrides ``workers``.
        on_done: Called with each row as it finishes (printing, progress).
        connect_timeout: How long to try to reach the Dask scheduler, s.

    Raises:
        BagError: The Dask scheduler cannot be reached.
    """
    rows: list[dict] = []

    def done(row: dict) -> None:
        rows.append(row)
        if on_done is not None:
            on_done(row)

    if scheduler is not None:
        try:
            from dask.distributed import Client
            from distributed.comm import parse_address, parse_host_port
        except ImportError:
            raise BagError('--scheduler needs dask.distributed (pip install '
                           '"dask[distributed]>=2024.1")') from None
        # A malformed address is refused before a Client starts its event loop (which, left
        # half-built, timed out at exit with a traceback: issue 12 item 14).
        try:
            protocol, location = parse_address(scheduler)
            if protocol in ('tcp', 'tls'):
                parse_host_port(location)
        except ValueError as exc:
            raise BagError(f'--scheduler {scheduler!r}: {exc} (expected tcp://HOST:PORT)'
                           ) from None
        try:
            client = Client(scheduler, timeout=f'{connect_timeout}s', set_as_default=False)
        except (OSError, TimeoutError) as exc:
            raise BagError(f'cannot reach the Dask scheduler {scheduler}: {exc}') from None
        with client:
            futures = client.map(run_job, list(jobs), pure=False)
            for future in futures:      # in submission order; the rows are sorted anyway
                done(future.result())
    elif workers <= 1 or len(jobs) <= 1:
        for job in jobs:
            done(run_job(job))
    else:
        configs = sorted({job.config for job in jobs})
        warm(configs)                     # inherited by forked workers
        # The warm heap goes to the collector's permanent generation before the workers fork
        # from it, so that their collections do not touch (and copy) its pages
        # (https://docs.python.org/3/library/gc.html#gc.freeze).  No collection first: it
        # would take 50-70 ms of a warm process (150,000 objects), and the garbage it would
        # find is only held back until ``unfreeze`` returns it to the collector.
        gc.freeze()
        _release_free_memory()
        try:
            _run_here_and_in_pool(sorted(jobs, key=lambda j: -_size(j.bag)),
                                  min(workers, len(jobs)) - 1, configs, done)
        finally:
            gc.unfreeze()
    return sorted(rows, key=risk_key)


def _release_free_memory() -> None:
    """Give the C heap's free pages back to the system before the workers fork.

    Pages that earlier replays freed but the heap kept would be shared with the workers and
    copied on the first write of either process (copy-on-write); glibc's ``malloc_trim(0)``
    returns them (``malloc_trim(3)``): ~4 % off a ``--jobs 2`` batch of eight 30 s drives.
    Without glibc nothing happens.
    """
    try:
        ctypes.CDLL(None).malloc_trim(0)
    except (OSError, AttributeError):
        pass


def _run_here_and_in_pool(ordered: Sequence[Job], extra: int, configs: Sequence[str],
                          done: Callable[[dict], None]) -> None:
    """Run ``ordered`` in this process and ``extra`` forked workers, each taking the next job.

    This process is one of the ``--jobs N`` workers, warm already (``warm``), as the forked
    workers are from it.  A feeder
    thread, asleep on the workers' futures, hands a worker its next job as soon as it returns
    one: no worker waits for this process to come back between its own jobs, and none holds a
    second job at the end that this process could have run.  The workers are forked by the
    first submissions, made here before the feeder starts (a fork beside a running thread
    could copy a lock that thread holds).  BLAS runs on one thread here as in the workers
    (module docstring).
    """
    from threadpoolctl import threadpool_limits

    queue = iter(ordered)
    lock = threading.Lock()

    def take() -> Job | None:
        with lock:
            return next(queue, None)

    def report(row: dict) -> None:
        with lock:
            done(row)

    failures: list[BaseException] = []
    with threadpool_limits(limits=1, user_api='blas'), ProcessPoolExecutor(
            max_workers=extra, initializer=_init_worker, initargs=(configs,)) as pool:
        running = {pool.submit(run_job, job) for job in itertools.islice(queue, extra)}

        def feed() -> None:
            nonlocal running
            try:
                while running:
                    finished, running = wait(running, return_when=FIRST_COMPLETED)
                    for future in finished:
                        report(future.result())
                        job = take()
                        if job is not None:
                            running.add(pool.submit(run_job, job))
            except BaseException as exc:       # a worker died: raised in this thread below
                failures.append(exc)

        feeder = threading.Thread(target=feed, name='fleet-feeder', daemon=True)
        feeder.start()
        try:
            while (job := take()) is not None:
                report(run_job(job))
        finally:
            feeder.join()
    if failures:
        raise failures[0]


def _size(path: str) -> int:
    """Bytes of a bag (a folder's files), 0 if unreadable: the longest jobs start first."""
    try:
        p = Path(path)
        return sum(f.stat().st_size for f in p.iterdir()) if p.is_dir() else p.stat().st_size
    except OSError:
        return 0


def check_unique_names(bags: Sequence[Path]) -> None:
    """Raise ``BagError`` if two bags would write the same output folder."""
    seen: dict[str, Path] = {}
    for bag in bags:
        name = bag_name(bag)
        if name in seen:
            raise BagError(f'two bags named {name!r} ({seen[name]} and {bag}): their outputs '
                           f'would collide; replay them into different folders')
        seen[name] = bag


def check_output_dir(out_dir: Path) -> None:
    """Raise ``BagError`` unless ``out_dir`` exists or can be created, and is writable."""
    import tempfile

    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=out_dir):
            pass
    except OSError as exc:
        raise BagError(f'cannot write into {out_dir}: {exc.strerror or exc}') from None


def _cell(value: Any) -> str:
    if value is None:
        return ''
    if isinstance(value, float):
        return 'inf' if value == math.inf else f'{value:.4g}'
    return str(value)


def write_fleet_table(out_dir: Path, rows: Sequence[dict], columns: Sequence[str]
                      ) -> tuple[Path, Path, str]:
    """Write ``fleet.csv`` (full precision) and ``fleet.md``; return both and the Markdown."""
    names = ['bag', 'status', *columns, 'error']
    with atomic_write(out_dir / 'fleet.csv', 'w', newline='') as fh:
        writer = csv.writer(fh)
        writer.writerow(names)
        for row in rows:
            writer.writerow(['' if row.get(n) is None else row.get(n) for n in names])
    md = io.StringIO()
    md.write('| ' + ' | '.join(names) + ' |\n')
    md.write('|' + '|'.join('---' for _ in names) + '|\n')
    for row in rows:
        md.write('| ' + ' | '.join(_cell(row.get(n)).replace('|', '/') for n in names)
                 + ' |\n')
    text = md.getvalue()
    with atomic_write(out_dir / 'fleet.md', 'w') as fh:
        fh.write(text)
    umask = os.umask(0)
    os.umask(umask)
    for name in ('fleet.csv', 'fleet.md'):     # atomic_write's temporary files are 0600
        (out_dir / name).chmod(0o666 & ~umask)
    return out_dir / 'fleet.csv', out_dir / 'fleet.md', text


def print_failure(row: dict) -> None:
    """One line on stderr for a failed bag."""
    if row.get('status') != 'ok':
        print(f'{row["source"]}: error: {row["error"]}', file=sys.stderr, flush=True)
