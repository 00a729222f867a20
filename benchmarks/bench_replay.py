"""Bag replay speed against merely reading the bag, and parallel bags against one at a time.

1. One synthetic drive (``bag.synth``, MCAP, 200 Hz IMU, 30 s) is replayed end to end
   (``replay.replay_bag`` without plots: read, decode, sort, estimator, result bag, table,
   summary).  Baseline, measured in the same run: reading and deserialising every message of
   the same bag with rosbags' ``AnyReader`` and nothing else.  Targets: replay at >= 0.5x the
   baseline's IMU messages per second, and >= 20,000 IMU messages/s on one core (by wall time,
   and by the process's CPU time, which other users of a shared machine do not inflate; every
   figure the best of three runs).  The breakdown shows
   where the time goes: the same replay with a trivial estimator stand-in (``_Constant``, only
   here: the bag tooling's own cost; also with the MCAP chunk path off, rosbags' public
   reader message by message, which the chunk path must beat by more than 2x to be worth
   keeping), and the estimator's ``update_*`` calls alone on the decoded inputs.  Then the
   same drive with a 100 Hz IMU (half the IMU messages for the same 10 Hz prediction).
2. A batch of bags through ``fleet.run_jobs`` with ``--jobs 2`` (this process and one worker)
   against 1, both from this already warm process, for drives of two lengths
   (``BATCH_DURATIONS``).  Target: >= 1.6x.  The machine is shared,
   so every figure is the best of a few runs, and the load average is printed beside the speed-up,
   with the CPU time of the batch (this process and its joined workers, ``os.times``): half
   the ``--jobs 2`` CPU time is the wall time two otherwise idle cores would give.
"""

import math
import os
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

from benchmarks._table import Row
from tank_slosh_ros.bag.fleet import Job, run_jobs
from tank_slosh_ros.bag.reader import IMU, SPEED, STEERING, InputBag
from tank_slosh_ros.bag.replay import ReplayOptions, replay_bag
from tank_slosh_ros.bag.synth import write_synthetic_bag
from tank_slosh_ros.bag.topics import InputTopics
from tank_slosh_ros.bag.typestore import load_typestore
from tank_slosh_ros.config import load_config, shipped_config
from tank_slosh_ros.estimator.block import BlockResult

DRIVE = {'manoeuvre': 'steady_turn', 'overrides': {'duration': 30.0, 'radius': 100.0}}
BATCH = {'manoeuvre': 'j_turn', 'overrides': {'duration': 30.0, 'angle': 0.02}}
BATCH_SIZE = 8
BATCH_DURATIONS = (30.0, 120.0)
"""Eight drives of 30 s and eight of 2 min: the process pool's fixed cost (forking, its pipes,
the first task's hand-over, and each process's first bag after the fork, ~0.1 s together) is
spread over a batch; a 30 s drive replays in ~0.22 s, so there it is a tenth of the --jobs 2
time, and over drives of minutes, as recorded on a test track, much less."""


class _Constant:
    """A stand-in with the ``Estimator`` interface that answers every sample at once.

    The output is the same fixed estimate (restamped), level OK: the replay around it then
    does all of its own work (decode, copy, outputs, table) and nothing else.
    """

    def __init__(self, n_fills: int) -> None:
        self._fills = (0.5,) * n_fills

    def held_inputs(self):
        return ()

    def update_imu_block(self, block):
        n = len(block)
        rows = np.tile([0.1, math.inf, 0.2, 0.01, 1.0, 0.0, 1.0, -2.0, 3.0, 0.0, 0.0, 0.0, 0.0],
                       (n, 1))
        return BlockResult(rows=rows, accepted=np.ones(n, dtype=bool), fills=self._fills,
                           changes=[], last=None)

    def update_steering(self, stamp, road_wheel_angle):
        pass

    def update_speed(self, stamp, speed):
        pass

    def update_fill(self, stamp, fills):
        pass

    def check_stale(self, now):
        return None

    def health(self):
        return {'imu': {'status': 'ok', 'message': ''}}


def _best(fn, repeat=3):
    """Shortest time of ``repeat`` calls, and that call's value."""
    best, value = float('inf'), None
    for _ in range(repeat):
        start = time.perf_counter()
        out = fn()
        took = time.perf_counter() - start
        if took < best:
            best, value = took, out
    return best, value


def _best_cpu(fn, repeat=3):
    """Least CPU time (this process, every thread) of ``repeat`` calls, s."""
    best = float('inf')
    for _ in range(repeat):
        start = time.process_time()
        fn()
        best = min(best, time.process_time() - start)
    return best


def _message_path(fn) -> float:
    """Best wall time of ``fn`` with MCAP chunks read message by message through rosbags."""
    from tank_slosh_ros.bag import mcap_chunks

    chunks = mcap_chunks.indexed_mcap
    mcap_chunks.indexed_mcap = lambda reader: None
    try:
        return _best(fn)[0]
    finally:
        mcap_chunks.indexed_mcap = chunks


def _read_all(path: Path) -> int:
    from rosbags.highlevel import AnyReader

    n = 0
    with AnyReader([path]) as reader:
        for conn, _, raw in reader.messages():
            reader.deserialize(raw, conn.msgtype)
            n += conn.topic == '/imu/data'
    return n


def _estimator_only(config, path: Path, *, block: bool) -> float:
    """Seconds of the estimator alone over the decoded inputs.

    ``block``: as the replay feeds it (``Estimator.update_imu_block``, the block made here
    counted); else one ``update_imu`` per sample.
    """
    from tank_slosh_ros.estimator import Estimator
    from tank_slosh_ros.estimator.block import ImuBlock

    with InputBag(path, typestore=load_typestore(), inputs=InputTopics()) as bag:
        events, _ = bag.events()
    est = Estimator(config)
    samples = ImuBlock()
    start = time.perf_counter()
    for e in events:
        if e.kind == IMU:
            if block:
                samples.add(e.value, est.held_inputs())
            else:
                est.update_imu(e.value)
        elif e.kind == STEERING:
            est.update_steering(e.stamp, e.value)
        elif e.kind == SPEED:
            est.update_speed(e.stamp, e.value)
        else:
            est.update_fill(e.stamp, e.value)
    if block:
        est.update_imu_block(samples)
    return time.perf_counter() - start


def _batch(config, config_path: Path, options: ReplayOptions, folder: Path, duration: float
           ) -> tuple[float, float, float, float]:
    """``--jobs 1`` and ``--jobs 2`` on ``BATCH_SIZE`` drives of ``duration`` s, printed.

    Returns:
        ``(wall --jobs 1, wall --jobs 2, CPU time of --jobs 2, highest load average)``, s.
    """
    bags = []
    for k in range(BATCH_SIZE):
        path = folder / f'drive_{k}'
        write_synthetic_bag(config, BATCH['manoeuvre'], path,
                            overrides={**BATCH['overrides'], 'duration': duration},
                            imu_rate=200.0, seed=k)
        bags.append(path)

    def batch(workers: int) -> float:
        """CPU seconds of the batch, this process and its (joined) workers."""
        jobs = [Job('replay', str(b), str(config_path), str(folder / f'jobs{workers}'),
                    options) for b in bags]
        before = os.times()
        rows = run_jobs(jobs, workers=workers)
        after = os.times()
        assert all(r['status'] == 'ok' for r in rows), rows
        return sum(after[:4]) - sum(before[:4])

    repeat = 3 if duration <= 30.0 else 2
    load_before = os.getloadavg()[0]
    t1, cpu1 = _best(lambda: batch(1), repeat)
    t2, cpu2 = _best(lambda: batch(2), repeat)
    load = max(load_before, os.getloadavg()[0])
    print(f'batch of {BATCH_SIZE} bags ({duration:g} s each): --jobs 1 {t1:.2f} s, --jobs 2 '
          f'{t2:.2f} s, speed-up {t1 / t2:.2f}x (target >= 1.6x; {os.cpu_count()} CPUs, 1-min '
          f'load average up to {load:.1f}, this benchmark included)')
    print(f'  CPU time of the batch (this process and its workers): --jobs 1 {cpu1:.2f} s '
          f'(BLAS may use both cores), --jobs 2 {cpu2:.2f} s, i.e. {cpu2 / 2:.2f} s of wall '
          f'time on two idle cores split evenly ({t1 / (cpu2 / 2):.2f}x the --jobs 1 wall time)')
    return t1, t2, cpu2, load


def main() -> list[Row]:
    from tank_slosh_ros.estimator import Estimator

    config_path = shipped_config('tank_semitrailer.yaml')
    config = load_config(config_path)
    Estimator(config)                       # this process's physics tables and kernels
    work = Path(tempfile.mkdtemp(prefix='bench_replay_'))
    try:
        drive = work / 'drive'
        write_synthetic_bag(config, DRIVE['manoeuvre'], drive, overrides=DRIVE['overrides'],
                            imu_rate=200.0)
        size = sum(p.stat().st_size for p in drive.iterdir())
        options = ReplayOptions(plots=False, overwrite=True)
        n_fills = len(config.tank.compartments)
        t_read, n_imu = _best(lambda: _read_all(drive))
        t_replay, _ = _best(lambda: replay_bag(drive, config, work / 'out', options))
        c_replay = _best_cpu(lambda: replay_bag(drive, config, work / 'out', options))
        t_tool, _ = _best(lambda: replay_bag(drive, config, work / 'out', options,
                                             estimator=_Constant(n_fills)))
        t_tool_messages = _message_path(lambda: replay_bag(drive, config, work / 'out', options,
                                                           estimator=_Constant(n_fills)))
        t_est = min(_estimator_only(config, drive, block=True) for _ in range(2))
        t_each = min(_estimator_only(config, drive, block=False) for _ in range(2))
        read_rate, replay_rate, tool_rate = n_imu / t_read, n_imu / t_replay, n_imu / t_tool
        print(f'drive: {n_imu} IMU messages, {size / 1e6:.1f} MB MCAP')
        print(f'{"":44s} {"time s":>8s} {"IMU msg/s":>10s}')
        print(f'{"baseline: AnyReader read+decode everything":44s} {t_read:8.3f} '
              f'{read_rate:10.0f}')
        print(f'{"replay end to end (Estimator)":44s} {t_replay:8.3f} {replay_rate:10.0f}')
        print(f'{"replay with a constant stand-in (tooling)":44s} {t_tool:8.3f} '
              f'{tool_rate:10.0f}')
        print(f'{"the same, read message by message (rosbags)":44s} {t_tool_messages:8.3f} '
              f'{n_imu / t_tool_messages:10.0f}')
        print(f'{"estimator alone, blocks (decoded inputs)":44s} {t_est:8.3f} '
              f'{n_imu / t_est:10.0f}')
        print(f'{"estimator alone, update_imu per sample":44s} {t_each:8.3f} '
              f'{n_imu / t_each:10.0f}')
        print(f'{"replay end to end, CPU time of the process":44s} {c_replay:8.3f} '
              f'{n_imu / c_replay:10.0f}')
        print(f'replay / baseline {replay_rate / read_rate:.2f}x (target >= 0.5x), '
              f'{replay_rate:.0f} IMU msg/s wall, {n_imu / c_replay:.0f} by CPU time '
              f'(target >= 20000 on one core); tooling alone {tool_rate / read_rate:.2f}x the '
              f'baseline')

        # The same drive with a 100 Hz IMU: the 10 Hz prediction's cost per second of drive
        # is the same, spread over half the IMU messages.
        slow = work / 'drive_100hz'
        write_synthetic_bag(config, DRIVE['manoeuvre'], slow, overrides=DRIVE['overrides'],
                            imu_rate=100.0)
        t_slow, (replayed, _) = _best(lambda: replay_bag(slow, config, work / 'out', options))
        n_slow = replayed.counts['imu']
        c_slow = _best_cpu(lambda: replay_bag(slow, config, work / 'out', options))
        print(f'the same drive with a 100 Hz IMU: {n_slow / t_slow:.0f} IMU msg/s wall, '
              f'{n_slow / c_slow:.0f} by CPU time')

        speedups = {duration: _batch(config, config_path, options, work / f'batch{duration:g}',
                                     duration)
                    for duration in BATCH_DURATIONS}
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return [
        Row('replay', 'replay end to end, IMU msg/s', f'{replay_rate:.0f}',
            f'read+decode {read_rate:.0f} (>= 0.5x: {0.5 * read_rate:.0f}); >= 20000'),
        Row('replay', 'replay end to end by CPU time, IMU msg/s', f'{n_imu / c_replay:.0f}',
            '>= 20000 on one core (the replay runs on one thread)'),
        Row('replay', 'the same with a 100 Hz IMU, IMU msg/s (CPU time)',
            f'{n_slow / t_slow:.0f} ({n_slow / c_slow:.0f})', '>= 20000'),
        Row('replay', 'bag tooling alone (constant estimator), IMU msg/s', f'{tool_rate:.0f}',
            f'read+decode {read_rate:.0f} ({tool_rate / read_rate:.2f}x)'),
        Row('replay', 'tooling: MCAP chunks vs message by message (rosbags)',
            f'{t_tool_messages / t_tool:.2f}x', 'the chunk path is kept while > 2x'),
        Row('replay', 'estimator alone as the replay feeds it (blocks), IMU msg/s',
            f'{n_imu / t_est:.0f}', f'update_imu per sample {n_imu / t_each:.0f} '
                                    f'({t_each / t_est:.2f}x slower)'),
        *(Row('replay', f'--jobs 2 vs --jobs 1, {BATCH_SIZE} bags of {duration:g} s',
              f'{t1 / t2:.2f}x', f'>= 1.6x (load average {load:.1f} on {os.cpu_count()} CPUs; '
              f'from CPU time {t1 / (cpu2 / 2):.2f}x)')
          for duration, (t1, t2, cpu2, load) in speedups.items()),
    ]


if __name__ == '__main__':
    main()
