"""IMU samples taken a block at a time (``Estimator.update_imu_block``), for the bag replay.

A replay knows its inputs ahead: ``ImuBlock`` collects the IMU samples in stamp order, each with
the steering and speed the estimator held when the sample came (``Estimator.held_inputs``) and
the status-clock ticks checked before it.  ``Estimator.update_imu_block`` then gives exactly
what ``check_stale`` at each tick and ``update_imu`` at each sample would have given (a test
holds the two together), with the per-sample Python of an ordinary sample in one compiled
loop (``estimator._block``).  The live node keeps ``update_imu``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from tank_slosh_ros.estimator.types import EstimatorOutput, ImuSample

__all__ = ['BlockResult', 'ImuBlock']

Held = tuple[float, float, float, float, float, float]
"""``(speed stamp s, speed m/s, its rate m/s², steering stamp s, road-wheel angle rad, its rate
rad/s)`` as ``Estimator.held_inputs`` gives them."""


class ImuBlock:
    """IMU samples in stamp order for ``Estimator.update_imu_block``."""

    __slots__ = ('held', 'samples', 'tick_start', 'tick_times')

    def __init__(self) -> None:
        self.samples: list[ImuSample] = []
        self.held: list[Held] = []
        self.tick_times: list[float] = []
        """The status ticks, s: sample ``k``'s are ``tick_times[tick_start[k]:tick_start[k+1]]``."""
        self.tick_start: list[int] = [0]

    def add(self, sample: ImuSample, held: Held, ticks: Sequence[float] = ()) -> None:
        """Append a sample.

        Args:
            sample: The IMU sample.
            held: ``Estimator.held_inputs()`` when it came.
            ticks: Stamps (s) at which ``Estimator.check_stale`` is due before it, in order.
        """
        self.samples.append(sample)
        self.held.append(held)
        if ticks:
            self.tick_times.extend(ticks)
        self.tick_start.append(len(self.tick_times))

    def __len__(self) -> int:
        return len(self.samples)

    def ticks(self, k: int) -> list[float]:
        """The ticks before sample ``k``, s."""
        return self.tick_times[self.tick_start[k]:self.tick_start[k + 1]]


class BlockResult(NamedTuple):
    """What ``Estimator.update_imu_block`` gave for a block of ``n`` samples.

    Attributes:
        rows: ``(n, 13)`` per sample ``bag.replay.COLUMNS`` from ``ltr`` on: LTR, TTR (s),
            predicted peak LTR, roll (rad), lateral acceleration (m/s²), force (3, N), moment
            (3, N·m), level, 1 if IMU-only; NaN where the sample was rejected.
        accepted: ``(n,)`` True where the sample gave an estimate.
        fills: Volume fraction per compartment over the block.
        changes: Level changes in order, each ``(k, output)``: with sample ``k``'s estimate,
            or a STALE change at one of its ticks (``output.level`` STALE, stamped at the
            tick).
        last: The last estimate of the block, or ``None``.
    """

    rows: np.ndarray
    accepted: np.ndarray
    fills: tuple[float, ...]
    changes: list[tuple[int, EstimatorOutput]]
    last: EstimatorOutput | None
