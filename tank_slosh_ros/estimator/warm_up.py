"""The node's warm-up: every kernel of its path compiled or loaded before live samples arrive.

numba compiles a kernel at its first call for the argument types of that call and, with
``cache=True``, keeps the machine code in its cache (the package's ``__pycache__``, or a user
cache directory when that is not writable).  A cold cache costs the first IMU sample and the
first prediction tens of seconds; ``tank-slosh compile`` (run by ``make install``) fills it
ahead, and the node runs this warm-up before it subscribes so that nothing is left to the
first sample.
"""

from __future__ import annotations

from tank_slosh_ros.config import Config
from tank_slosh_ros.estimator.estimator import Estimator
from tank_slosh_ros.estimator.types import ImuSample
from tank_slosh_ros.physics.sections import G0

__all__ = ['WARM_UP_SECONDS', 'warm_up_estimator']

WARM_UP_SECONDS = 1.0
"""Seconds of synthetic samples (100 Hz, 10 Hz prediction) for the warm-up."""


def warm_up_estimator(config: Config) -> None:
    """Drive a throwaway estimator of ``config`` through a 1 s steady turn, then stale it.

    The turn: 0.1 g at 15 m/s with steering and speed, half of it with an orientation; then a
    stale check and a health report.

    Every code path of a sample with prediction runs once, so its numba kernels are compiled
    (or loaded) now.
    """
    estimator = Estimator(config)
    frame = config.settings.imu.frame_id
    speed, a_y = 15.0, 1.0
    n = round(WARM_UP_SECONDS * 100.0)
    for k in range(n):
        t = 1.0 + 0.01 * k
        if k % 5 == 0:
            estimator.update_steering(t, 0.01)
            estimator.update_speed(t, speed)
        # the second half with an orientation (covariance[0] != -1), the first without
        estimator.update_imu(ImuSample(
            stamp=t, frame_id=frame, orientation=(0.0, 0.0, 0.0, 1.0),
            orientation_covariance=(0.01 if 2 * k >= n else -1.0, *([0.0] * 8)),
            angular_velocity=(0.0, 0.0, a_y / speed), linear_acceleration=(0.0, a_y, G0)))
    estimator.check_stale(1.0 + WARM_UP_SECONDS + 10.0)
    estimator.health()
