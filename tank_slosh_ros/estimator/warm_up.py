"""Warm-ups: every kernel of the node's (and the replay's) path compiled or loaded ahead.

numba compiles a kernel at its first call for the argument types of that call and, with
``cache=True``, keeps the machine code in its cache (the package's ``__pycache__``, or a user
cache directory when that is not writable).  A cold cache costs the first IMU sample and the
first prediction tens of seconds; ``tank-slosh compile`` (run by ``make install``) fills it
ahead, and the node runs ``warm_up_estimator`` before it subscribes so that nothing is left to
the first sample; a replay's worker runs ``warm_up_block`` before its first bag.
"""

from __future__ import annotations

from tank_slosh_ros.config import Config
from tank_slosh_ros.estimator.block import ImuBlock
from tank_slosh_ros.estimator.estimator import Estimator
from tank_slosh_ros.estimator.types import ImuSample
from tank_slosh_ros.physics.sections import G0

__all__ = ['WARM_UP_SECONDS', 'warm_up_block', 'warm_up_estimator']

WARM_UP_SECONDS = 1.0
"""Seconds of synthetic samples (100 Hz, 10 Hz prediction) for the warm-up."""


def _turn(config: Config):
    """The warm-up's inputs: ``(stamp s, steering and speed due, sample)`` per 100 Hz sample.

    0.1 g at 15 m/s with steering and speed at 20 Hz, the second half with an orientation.
    """
    frame = config.settings.imu.frame_id
    speed, a_y = 15.0, 1.0
    n = round(WARM_UP_SECONDS * 100.0)
    for k in range(n):
        t = 1.0 + 0.01 * k
        # the second half with an orientation (covariance[0] != -1), the first without
        yield t, k % 5 == 0, ImuSample(
            stamp=t, frame_id=frame, orientation=(0.0, 0.0, 0.0, 1.0),
            orientation_covariance=(0.01 if 2 * k >= n else -1.0, *([0.0] * 8)),
            angular_velocity=(0.0, 0.0, a_y / speed), linear_acceleration=(0.0, a_y, G0))


_STEER, _SPEED = 0.01, 15.0
"""The warm-up turn's road-wheel angle (rad) and speed (m/s)."""


def warm_up_estimator(config: Config) -> None:
    """Drive a throwaway estimator of ``config`` through a 1 s steady turn, then stale it.

    The turn: 0.1 g at 15 m/s with steering and speed, half of it with an orientation; then a
    stale check and a health report.

    Every code path of a sample with prediction runs once, so its numba kernels are compiled
    (or loaded) now.
    """
    estimator = Estimator(config)
    for t, inputs, sample in _turn(config):
        if inputs:
            estimator.update_steering(t, _STEER)
            estimator.update_speed(t, _SPEED)
        estimator.update_imu(sample)
    estimator.check_stale(1.0 + WARM_UP_SECONDS + 10.0)
    estimator.health()


def warm_up_block(config: Config) -> None:
    """The same turn through ``Estimator.update_imu_block`` (the replay's path), in one block."""
    estimator = Estimator(config)
    block = ImuBlock()
    for t, inputs, sample in _turn(config):
        if inputs:
            estimator.update_steering(t, _STEER)
            estimator.update_speed(t, _SPEED)
        block.add(sample, estimator.held_inputs())
    estimator.update_imu_block(block)
