"""Drives that the estimator's model did not generate, written with rosbags and numpy alone.

No ``tank_slosh_ros`` code runs here: these bags are what a third party's test track would
record from a truck that is not our model.  The truck is *kinematic* (no tyre slip model, no
suspension): a point ``x_zero`` of the body that carries the IMU has no lateral velocity (for a
semitrailer its axle group, for the issue's drive the IMU itself), the yaw rate is
``r = a_ref / u`` with ``a_ref`` the prescribed lateral acceleration at that point, and the
body does not roll.  The IMU at ``x_imu`` (m, base_link, the body's own axes) then reads by
rigid-body kinematics (Greenwood 1988, sec. 2.3; REP 145: specific force, +g up at rest)::

    f = (-r² (x_imu - x_zero), a_ref + ṙ (x_imu - x_zero), g),   ω = (0, 0, r)

and the road-wheel angle is the kinematic (Ackermann) ``δ = gain · atan(a_ref L / u²)`` with
``L = 5 m`` (the issue's drive), in phase with ``a_ref``; ``gain`` != 1 is a truck whose
steering differs from the configured model's.  Seeded white noise of a good automotive IMU is
added (0.05 m/s², 0.002 rad/s); steering and odometry at 50 Hz.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

G = 9.80665
EPOCH_NS = 1_800_000_000_000_000_000
STEER_LENGTH = 5.0
"""m: the kinematic steering ``δ = atan(a L / u²)``."""


def steady_turn(t: np.ndarray, *, start: float, hold: float, level: float, ramp: float = 2.0
                ) -> np.ndarray:
    """A steady turn: ramp to ``level`` m/s² (cosine), hold ``hold`` s, ramp back."""
    a = np.zeros_like(t)
    up = (t >= start) & (t < start + ramp)
    a[up] = 0.5 * level * (1.0 - np.cos(math.pi * (t[up] - start) / ramp))
    on = (t >= start + ramp) & (t < start + ramp + hold)
    a[on] = level
    end = start + ramp + hold
    down = (t >= end) & (t < end + ramp)
    a[down] = 0.5 * level * (1.0 + np.cos(math.pi * (t[down] - end) / ramp))
    return a


def lane_change(t: np.ndarray, *, start: float, level: float, period: float = 3.0
                ) -> np.ndarray:
    """One full sine of lateral acceleration (a single lane change), ``level`` m/s²."""
    a = np.zeros_like(t)
    on = (t >= start) & (t < start + period)
    a[on] = level * np.sin(2.0 * math.pi * (t[on] - start) / period)
    return a


def issue_track(t: np.ndarray, *, turn: float = 2.0, change: float = 2.5) -> np.ndarray:
    """The issue's drive: a steady left turn, then three sine lane changes, straights between."""
    return (steady_turn(t, start=3.0, hold=10.0, level=turn)
            + lane_change(t, start=22.0, level=change)
            + lane_change(t, start=30.0, level=change)
            + lane_change(t, start=38.0, level=-change))


def write_drive(path: Path, *, speed: float = 15.0, steer_gain: float = 1.0,
                x_imu: float = -7.85, z_imu: float = 1.3, x_zero: float | None = None,
                duration: float = 45.0, rate: float = 200.0, seed: int = 1,
                profile=issue_track, storage: str = 'mcap', frame_id: str = 'imu_link',
                accel_noise: float = 0.05, gyro_noise: float = 0.002,
                gravity_axis: int = 2, frozen_stamps: bool = False) -> dict[str, np.ndarray]:
    """Write the drive (module docstring) as a ROS 2 bag; returns its time series.

    Args:
        path: New bag folder.
        speed: Constant forward speed, m/s.
        steer_gain: Road-wheel angle per kinematic angle.
        x_imu, z_imu: IMU position in base_link, m.
        x_zero: Point without lateral velocity, m (default: the IMU's).
        duration: s.
        rate: IMU rate, Hz.
        seed: Noise seed.
        profile: ``profile(t) -> a_ref`` (m/s²).
        storage: ``mcap`` or ``sqlite3``.
        frame_id: IMU frame.
        accel_noise, gyro_noise: White noise, m/s² and rad/s (standard deviation).
        gravity_axis: IMU axis that points up (2: z, as REP 145 with no rotation; 1: the IMU
            mounted on its side with its +y up, its z along base_link -y).
        frozen_stamps: Every IMU header stamp the first one (a broken driver clock).
    """
    x_zero = x_imu if x_zero is None else x_zero
    n = round(duration * rate)
    t = np.arange(n) / rate
    a_ref = profile(t)
    r = a_ref / speed
    r_dot = np.gradient(r, t)
    lever = x_imu - x_zero
    rng = np.random.default_rng(seed)
    f_x = -r**2 * lever + rng.normal(0.0, accel_noise, n)
    f_y = a_ref + r_dot * lever + rng.normal(0.0, accel_noise, n)
    f_z = G + rng.normal(0.0, accel_noise, n)
    w_z = r + rng.normal(0.0, gyro_noise, n)
    w_x = rng.normal(0.0, gyro_noise, n)
    w_y = rng.normal(0.0, gyro_noise, n)
    if gravity_axis == 1:
        # IMU turned by +90° about x: its y is base_link z, its z is base_link -y.
        f_x, f_y, f_z = f_x, f_z, -f_y
        w_x, w_y, w_z = w_x, w_z, -w_y
    steer = steer_gain * np.arctan(a_ref * STEER_LENGTH / speed**2)

    _write_bag(path, t, np.column_stack([f_x, f_y, f_z]), np.column_stack([w_x, w_y, w_z]),
               np.full(n, speed), r, steer, storage=storage, frame_id=frame_id,
               frozen_stamps=frozen_stamps)
    return {'t': t, 'a_ref': a_ref, 'r': r, 'steer': steer}


def _write_bag(path: Path, t: np.ndarray, force: np.ndarray, rate: np.ndarray,
               speed: np.ndarray, yaw_rate: np.ndarray, steer: np.ndarray, *,
               storage: str = 'mcap',
               frame_id: str = 'imu_link', frozen_stamps: bool = False) -> None:
    """IMU at the samples of ``t`` (specific force, rate: ``(n, 3)`` in the IMU frame),
    steering (road-wheel angle, rad) and odometry (``speed`` m/s, ``yaw_rate`` rad/s) at
    50 Hz, as a ROS 2 bag."""
    store = get_typestore(Stores.ROS2_JAZZY)
    imu_t = store.types['sensor_msgs/msg/Imu']
    header_t = store.types['std_msgs/msg/Header']
    time_t = store.types['builtin_interfaces/msg/Time']
    vec_t = store.types['geometry_msgs/msg/Vector3']
    quat_t = store.types['geometry_msgs/msg/Quaternion']
    f64_t = store.types['std_msgs/msg/Float64']
    odom_t = store.types['nav_msgs/msg/Odometry']
    twist_cov_t = store.types['geometry_msgs/msg/TwistWithCovariance']
    twist_t = store.types['geometry_msgs/msg/Twist']
    pose_cov_t = store.types['geometry_msgs/msg/PoseWithCovariance']
    pose_t = store.types['geometry_msgs/msg/Pose']
    point_t = store.types['geometry_msgs/msg/Point']
    n = len(t)
    rate_hz = (n - 1) / (t[-1] - t[0])
    def stamp(sec: float):
        ns = EPOCH_NS + round(sec * 1e9)
        return time_t(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)

    def header(sec: float, frame: str):
        return header_t(stamp=stamp(sec), frame_id=frame)

    cov = np.zeros(9)
    no_orientation = np.array([-1.0] + [0.0] * 8)
    plugin = StoragePlugin.MCAP if storage == 'mcap' else StoragePlugin.SQLITE3
    with Writer(path, version=9, storage_plugin=plugin) as writer:
        c_imu = writer.add_connection('/imu/data', imu_t.__msgtype__, typestore=store)
        c_steer = writer.add_connection('/steering_angle', f64_t.__msgtype__, typestore=store)
        c_odom = writer.add_connection('/odom', odom_t.__msgtype__, typestore=store)
        step = max(1, round(rate_hz / 50.0))
        for k in range(n):
            sec = float(t[k])
            ns = EPOCH_NS + round(sec * 1e9)
            if k % step == 0:
                writer.write(c_steer, ns, store.serialize_cdr(
                    f64_t(data=float(steer[k])), f64_t.__msgtype__))
                odom = odom_t(
                    header=header(sec, 'odom'), child_frame_id='base_link',
                    pose=pose_cov_t(pose=pose_t(position=point_t(x=0.0, y=0.0, z=0.0),
                                                orientation=quat_t(x=0.0, y=0.0, z=0.0,
                                                                   w=1.0)),
                                    covariance=np.zeros(36)),
                    twist=twist_cov_t(twist=twist_t(linear=vec_t(x=float(speed[k]), y=0.0, z=0.0),
                                                    angular=vec_t(x=0.0, y=0.0,
                                                                  z=float(yaw_rate[k]))),
                                      covariance=np.zeros(36)))
                writer.write(c_odom, ns, store.serialize_cdr(odom, odom_t.__msgtype__))
            msg = imu_t(
                header=header(0.0 if frozen_stamps else sec, frame_id),
                orientation=quat_t(x=0.0, y=0.0, z=0.0, w=1.0),
                orientation_covariance=no_orientation,
                angular_velocity=vec_t(x=float(rate[k, 0]), y=float(rate[k, 1]),
                                        z=float(rate[k, 2])),
                angular_velocity_covariance=cov,
                linear_acceleration=vec_t(x=float(force[k, 0]), y=float(force[k, 1]),
                                            z=float(force[k, 2])),
                linear_acceleration_covariance=cov)
            writer.write(c_imu, ns + 1_000_000, store.serialize_cdr(msg, imu_t.__msgtype__))


def start_stop(t: np.ndarray, *, accel: float = 1.2, brake: float = 1.5, wait: float = 3.0,
               pull: float = 6.0, cruise: float = 4.0) -> np.ndarray:
    """Forward acceleration of a straight start and stop, m/s²: stand ``wait`` s, pull away
    at ``accel`` for ``pull`` s, cruise ``cruise`` s, brake at ``brake`` to a stop, stand."""
    a = np.zeros_like(t)
    a[(t >= wait) & (t < wait + pull)] = accel
    stop = wait + pull + cruise
    a[(t >= stop) & (t < stop + accel * pull / brake)] = -brake
    return a


def write_start_stop(path: Path, *, rotation: tuple[float, float, float], seed: int = 1,
                     duration: float = 25.0, rate: float = 200.0, accel_noise: float = 0.05,
                     gyro_noise: float = 0.002, **profile: float) -> dict[str, np.ndarray]:
    """A straight start and stop on a level road (``start_stop``), the IMU mounted at
    ``rotation`` = ``[roll, pitch, yaw]`` (rad, ``R = Rz Ry Rx`` maps IMU axes to base_link):
    it reads ``f = R^T (a_x, 0, g)`` and ``ω = 0`` plus white noise; odometry at 50 Hz."""
    n = round(duration * rate)
    t = np.arange(n) / rate
    a_x = start_stop(t, **profile)
    speed = np.concatenate(([0.0], np.cumsum(0.5 * (a_x[1:] + a_x[:-1]) / rate)))
    speed = np.maximum(speed, 0.0)
    roll, pitch, yaw = rotation
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch),
                              math.sin(pitch), math.cos(yaw), math.sin(yaw))
    rot = (np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
         @ np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
         @ np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]]))
    rng = np.random.default_rng(seed)
    f_b = np.column_stack([a_x, np.zeros(n), np.full(n, G)])
    force = f_b @ rot + rng.normal(0.0, accel_noise, (n, 3))       # rows: R^T f_b
    gyro = rng.normal(0.0, gyro_noise, (n, 3))
    _write_bag(path, t, force, gyro, speed, np.zeros(n), np.zeros(n))
    return {'t': t, 'a_x': a_x, 'speed': speed}
