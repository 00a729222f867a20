"""One drive's IMU and odometry for the calibration, read as ``replay`` reads a bag."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from tank_slosh_ros.bag.reader import IMU, SPEED, STEERING, InputBag, bag_name
from tank_slosh_ros.calibrate.mounting import DriveSignals

__all__ = ['read_drive']


def read_drive(path: Path, *, typestore: Any, inputs: Any) -> DriveSignals:
    """The IMU samples, odometry speeds and steering angles of one bag, in stamp order.

    Args:
        path: Bag folder or file (ROS 2 sqlite3 or MCAP, or ROS 1).
        typestore: Types for bags without definitions (``bag.typestore.load_typestore``).
        inputs: ``bag.topics.InputTopics``: which topics, of which types.

    Raises:
        BagError: If the bag cannot be read (as ``replay``).
    """
    with InputBag(path, typestore=typestore, inputs=inputs) as bag:
        events, _ = bag.events()
    imu = [e.value for e in events if e.kind == IMU]
    speed = [(e.stamp, e.value) for e in events if e.kind == SPEED]
    steer = [(e.stamp, e.value) for e in events if e.kind == STEERING]
    return DriveSignals(
        name=bag_name(Path(path)),
        t=np.array([s.stamp for s in imu], dtype=float),
        force=np.array([s.linear_acceleration for s in imu], dtype=float).reshape(-1, 3),
        rate=np.array([s.angular_velocity for s in imu], dtype=float).reshape(-1, 3),
        speed_t=np.array([t for t, _ in speed], dtype=float),
        speed=np.array([v for _, v in speed], dtype=float),
        steer_t=np.array([t for t, _ in steer], dtype=float),
        steer=np.array([v for _, v in steer], dtype=float))
