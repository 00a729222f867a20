"""Estimator throughput: IMU samples per second of one core, with and without prediction.

Target: at least 20,000 IMU samples/s with the prediction at its default rate (10 Hz of stamp
time, 3 s horizon).  How many samples share one prediction depends on the IMU rate, so the
figure is given at 100, 200 and 1000 Hz IMU streams, each beside the same stream IMU-only (no
steering or speed: no prediction; the floor of the per-sample cost).  Baselines measured in the
same run: a bare loop that builds each ``ImuSample`` and does one 3x3 numpy product with it
(the least any consumer of the samples pays), the raw liquid integration alone (the compiled
RK4 step and wrench of three compartments), and the same estimator with its prediction at the
former fixed 10 ms RK4 step.  Every figure is CPU time of this process
(``time.process_time``: one core, whatever else the shared machine runs), the best of
``REPEAT`` runs.  The drive (steering swinging at 0.3 Hz) never settles, so every prediction
runs its whole 3 s horizon: the worst case (driving straight, a prediction ends after one
step, ``physics._kernels.SETTLED_RATE``).

Each run first takes 2 s of the stream (compiling, and filling the observer's and the step's
caches) and then pauses ``_SETTLE`` s before its clock starts (so does the raw liquid
baseline): building the model calls LAPACK through scipy, after which OpenBLAS's worker threads
spin for up to ~0.1 s, CPU time of this process that no sample causes (the estimator itself
calls no BLAS per sample, ``estimator.prediction``).
"""

import math
import time

import numpy as np

from benchmarks._table import Row
from tank_slosh_ros.config import load_config, shipped_config
from tank_slosh_ros.estimator import Estimator, ImuSample, _kernels
from tank_slosh_ros.estimator.block import ImuBlock
from tank_slosh_ros.estimator.liquid import LiquidModel
from tank_slosh_ros.physics.sections import G0

COV = (-1.0,) + (0.0,) * 8

RATES = (100.0, 200.0, 1000.0)
"""IMU rates of the streams, Hz."""

DURATION = 30.0
"""Stamp time of each measured stream, s (300 predictions at 10 Hz)."""

REPEAT = 5
"""Runs of each stream; the least CPU time counts."""

_SETTLE = 0.2
"""Pause (s) before the clock starts: OpenBLAS's idle threads stop spinning (docstring)."""


def _inputs(n, rate):
    """A lane-change-like drive: lateral acceleration and roll rate swinging at 0.3 Hz."""
    for k in range(1, n + 1):
        t = k / rate
        a_y = 2.0 * math.sin(2.0 * math.pi * 0.3 * t)
        yield t, (0.1, a_y, G0), (0.02 * math.cos(2.0 * math.pi * 0.3 * t), 0.0, a_y / 18.0)


def _baseline(n, rate):
    m = np.eye(3)
    start = time.process_time()
    for t, f, w in _inputs(n, rate):
        s = ImuSample(t, 'imu_link', (0.0, 0.0, 0.0, 1.0), COV, w, f)
        m @ np.asarray(s.linear_acceleration)
    return n / (time.process_time() - start)


def _raw_liquid(cfg, n, rate):
    lm = LiquidModel(cfg.tank, cfg.vehicle)
    args = lm.kernel_args
    out = np.zeros(6)
    zero = np.zeros(3)
    time.sleep(_SETTLE)
    start = time.process_time()
    for _, f, w in _inputs(n, rate):
        fa, wa = np.array(f), np.array(w)
        _kernels.rk4_step(*args, fa, fa, wa, wa, zero, 1.0 / rate, 1)
        _kernels.wrench(*args, fa, wa, zero, out)
    return n / (time.process_time() - start)


def _feed(est, stream, rate, steering):
    every = max(1, int(rate / 50.0))  # 50 Hz steering and speed
    for i, (t, s) in enumerate(stream):
        if steering and i % every == 0:
            est.update_steering(t, 0.02 * math.sin(2.0 * math.pi * 0.3 * t))
            est.update_speed(t, 18.0)
        est.update_imu(s)


def _feed_block(est, stream, rate, steering):
    """The same inputs as ``_feed`` as one ``ImuBlock`` (its making counted, as in replay)."""
    every = max(1, int(rate / 50.0))
    block = ImuBlock()
    for i, (t, s) in enumerate(stream):
        if steering and i % every == 0:
            est.update_steering(t, 0.02 * math.sin(2.0 * math.pi * 0.3 * t))
            est.update_speed(t, 18.0)
        block.add(s, est.held_inputs())
    est.update_imu_block(block)


def _estimator(cfg, rate, *, steering, step=None, block=False):
    """``(samples/s, predictions, CPU s)`` of one estimator on a ``DURATION`` s stream.

    The best of ``REPEAT`` runs (the estimator reset in between): on a shared machine the
    least CPU time is the one least disturbed by the others.  ``block``: the stream through
    ``Estimator.update_imu_block`` (the replay's path) rather than ``update_imu``.
    """
    feed = _feed_block if block else _feed
    est = Estimator(cfg)
    if step is not None:  # the baseline: the prediction at a fixed RK4 step
        est.predictor.step = step
    n = round(DURATION * rate)
    warm = round(2.0 * rate)
    samples = [(t, ImuSample(t, 'imu_link', (0.0, 0.0, 0.0, 1.0), COV, w, f))
               for t, f, w in _inputs(n + warm, rate)]
    feed(est, samples[:warm], rate, steering)
    time.sleep(_SETTLE)
    best, count = math.inf, 0
    for _ in range(REPEAT):
        est.reset()  # a fresh state; the measured stream continues the time line
        before = est.health()['model']['predictions']
        start = time.process_time()
        feed(est, samples[warm:], rate, steering)
        cpu = time.process_time() - start
        if cpu < best:
            best, count = cpu, est.health()['model']['predictions'] - before
        samples = [(t + DURATION, s._replace(stamp=t + DURATION))
                   for t, s in samples]
    return n / best, count, best


def main():
    cfg = load_config(shipped_config('tank_semitrailer.yaml'))
    rows = []
    base = _baseline(20000, 100.0)
    raw = _raw_liquid(cfg, 20000, 100.0)
    print(f'baseline (ImuSample + 3x3 numpy product): {base:,.0f} samples/s')
    print(f'raw liquid integration (RK4 + wrench, 3 compartments): {raw:,.0f} samples/s')
    for rate in RATES:
        only, _, cpu_only = _estimator(cfg, rate, steering=False)
        sps, count, cpu = _estimator(cfg, rate, steering=True)
        old, _, _ = _estimator(cfg, rate, steering=True, step=0.01)
        n = round(DURATION * rate)
        per_prediction = (cpu - cpu_only) / max(count, 1)
        print(f'{rate:.0f} Hz IMU: IMU only {only:,.0f} samples/s ({1e6 / only:.1f} µs each); '
              f'with prediction at 10 Hz {sps:,.0f} samples/s ({count} predictions, '
              f'{per_prediction * 1e3:.3f} ms each beyond the IMU-only cost); baseline with '
              f'the former 10 ms RK4 step {old:,.0f} samples/s')
        rows.append(Row('estimator', f'IMU samples/s, {rate:.0f} Hz IMU, IMU only',
                        f'{only:,.0f}', f'baseline loop {base:,.0f}; raw liquid {raw:,.0f}'))
        rows.append(Row('estimator', f'IMU samples/s, {rate:.0f} Hz IMU, prediction 10 Hz',
                        f'{sps:,.0f}', f'target 20,000; 10 ms RK4 step {old:,.0f}'))
        budget = (n / 20000.0 - cpu_only) / max(count, 1)  # s per prediction at the target
        rows.append(Row('estimator', f'one prediction (3 s horizon), {rate:.0f} Hz IMU',
                        f'{per_prediction * 1e3:.3f} ms',
                        f'budget {budget * 1e3:.3f} ms for 20,000 samples/s'))
        if rate != 200.0:
            continue
        # the replay's block path against the per-sample one above (issue 15)
        b_only, _, b_cpu_only = _estimator(cfg, rate, steering=False, block=True)
        b_sps, b_count, b_cpu = _estimator(cfg, rate, steering=True, block=True)
        # what the predictions alone cost: the ceiling of any path that makes them
        ceiling = n / max(b_cpu - b_cpu_only, 1e-9) if b_count else math.inf
        print(f'{rate:.0f} Hz IMU, block: IMU only {b_only:,.0f} samples/s '
              f'({b_only / only:.2f}x per-sample); with prediction {b_sps:,.0f} samples/s '
              f'({b_sps / sps:.2f}x; {b_count} predictions, which alone allow '
              f'{ceiling:,.0f} samples/s)')
        rows.append(Row('estimator', f'block, IMU samples/s, {rate:.0f} Hz IMU, IMU only',
                        f'{b_only:,.0f}', f'per-sample {only:,.0f} ({b_only / only:.2f}x)'))
        rows.append(Row('estimator', f'block, IMU samples/s, {rate:.0f} Hz IMU, prediction '
                        f'10 Hz', f'{b_sps:,.0f}',
                        f'per-sample {sps:,.0f} ({b_sps / sps:.2f}x); target 200,000; the '
                        f'predictions alone allow {ceiling:,.0f}'))
    return rows


if __name__ == '__main__':
    main()
