"""ROS 2 messages as rosbags objects: the synthetic sensors, the truth and the node's outputs.

The node's outputs follow the README's ROS interface: ``slosh/wrench`` (force and moment of
the liquid on the vehicle, ``base_link``, stamped with the IMU sample's stamp),
``rollover/ltr`` and ``rollover/ttr`` (``Float64``; TTR ``+inf`` when there is none) and
``rollover/status`` (``DiagnosticArray``, level OK/WARN/ERROR/STALE, the numbers as
key-values).  The live node builds the same messages with rclpy; this module builds them
with the rosbags type store so that the bag tools need no ROS installation.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from tank_slosh_ros.bag import topics
from tank_slosh_ros.config import NODE_NAME
from tank_slosh_ros.estimator.types import EstimatorOutput, Level

if TYPE_CHECKING:
    from rosbags.typesys.store import Typestore

__all__ = ['STATUS_NAME', 'MessageFactory', 'rollover_fields', 'rollover_values', 'split_stamp',
           'value_text']

STATUS_NAME = f'{NODE_NAME}: rollover risk'
"""Name of the rollover status, as the node's (``diagnostic_updater``'s ``<node>: <task>``)."""


def value_text(value: Any) -> str:
    """A key-value's value as the node writes it: 6 significant digits, lists comma-separated."""
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, Level):
        return value.name
    if isinstance(value, float):
        return 'inf' if value == math.inf else '-inf' if value == -math.inf else f'{value:.6g}'
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return value
    return ', '.join(value_text(float(v)) for v in value)


def rollover_values(output: EstimatorOutput) -> list[tuple[str, str]]:
    """The rollover status's key-values (SI: ltr 1, ttr s, roll rad, a_y m/s², N, N·m).

    The same keys and formatting as the node's ``ros.diagnostics.rollover_status``.
    """
    level = Level(output.level)
    pairs = [('level', level.name), ('stamp', output.stamp), ('ltr', output.ltr),
             ('ttr', output.ttr), ('predicted_peak_ltr', output.predicted_peak_ltr),
             ('roll', output.roll), ('lateral_acceleration', output.lateral_acceleration),
             ('imu_only', output.imu_only), ('force', output.force),
             ('moment', output.moment), ('fills', output.fills), ('reason', output.reason)]
    return [(k, value_text(v)) for k, v in pairs]


def rollover_fields(output: EstimatorOutput, *, hardware_id: str
                    ) -> tuple[int, str, str, str, list[tuple[str, str]]]:
    """``(level, name, message, hardware_id, key-values)`` of the rollover status of ``output``.

    Args:
        output: The estimate.
        hardware_id: The vehicle's identification (the configuration's name).
    """
    level = Level(output.level)
    message = f'{level.name}: {output.reason}' if output.reason else level.name
    return int(level), STATUS_NAME, message, hardware_id, rollover_values(output)


def split_stamp(stamp: float | int) -> tuple[int, int]:
    """``(sec, nanosec)`` of a stamp: a float in s (rounded to the ns) or an int in ns."""
    ns = stamp if isinstance(stamp, int) else round(stamp * 1e9)
    return ns // 1_000_000_000, ns % 1_000_000_000


class MessageFactory:
    """Builds and serialises messages of one rosbags type store.

    Args:
        typestore: A ROS 2 type store (``typestore.load_typestore``).
    """

    def __init__(self, typestore: Typestore) -> None:
        self.store = typestore
        t = typestore.types
        self._time = t['builtin_interfaces/msg/Time']
        self._header = t['std_msgs/msg/Header']
        self._vector = t['geometry_msgs/msg/Vector3']
        self._quat = t['geometry_msgs/msg/Quaternion']
        self._dim = t['std_msgs/msg/MultiArrayDimension']
        self._layout = t['std_msgs/msg/MultiArrayLayout']
        self._kv = t['diagnostic_msgs/msg/KeyValue']
        self._status = t['diagnostic_msgs/msg/DiagnosticStatus']
        self.types = t

    def cdr(self, message: object, msgtype: str) -> bytes:
        """CDR bytes of ``message``."""
        return bytes(self.store.serialize_cdr(message, msgtype))

    def header(self, stamp: float | int, frame_id: str) -> Any:
        """``std_msgs/Header`` at ``stamp`` (float s, or int ns to keep it exact)."""
        sec, nsec = split_stamp(stamp)
        return self._header(stamp=self._time(sec=sec, nanosec=nsec), frame_id=frame_id)

    def vector(self, v: Sequence[float]) -> Any:
        """``geometry_msgs/Vector3``."""
        return self._vector(x=float(v[0]), y=float(v[1]), z=float(v[2]))

    def float64(self, value: float) -> Any:
        """``std_msgs/Float64``."""
        return self.types[topics.FLOAT64](data=float(value))

    def string(self, text: str) -> Any:
        """``std_msgs/String``."""
        return self.types[topics.STRING](data=text)

    def float64_array(self, values: Sequence[float], dims: Sequence[tuple[str, int]] = ()
                      ) -> Any:
        """``std_msgs/Float64MultiArray``; ``dims`` are ``(label, size)``, outermost first."""
        sizes = [s for _, s in dims]
        layout = self._layout(
            dim=[self._dim(label=label, size=size, stride=int(np.prod(sizes[k:])))
                 for k, (label, size) in enumerate(dims)],
            data_offset=0)
        return self.types[topics.FLOAT64_ARRAY](layout=layout,
                                                data=np.asarray(values, dtype=np.float64))

    def wrench_stamped(self, stamp: float | int, frame_id: str, force: Sequence[float],
                       torque: Sequence[float]) -> Any:
        """``geometry_msgs/WrenchStamped``: force N, torque N·m."""
        wrench = self.types['geometry_msgs/msg/Wrench'](force=self.vector(force),
                                                          torque=self.vector(torque))
        return self.types[topics.WRENCH_STAMPED](header=self.header(stamp, frame_id),
                                                 wrench=wrench)

    def imu(self, stamp: float | int, frame_id: str, orientation: Sequence[float],
            angular_velocity: Sequence[float], linear_acceleration: Sequence[float],
            orientation_covariance: Sequence[float], angular_velocity_covariance:
            Sequence[float], linear_acceleration_covariance: Sequence[float]) -> Any:
        """``sensor_msgs/Imu``: quaternion ``(x, y, z, w)``, rad/s, m/s² specific force."""
        q = orientation
        return self.types[topics.IMU](
            header=self.header(stamp, frame_id),
            orientation=self._quat(x=float(q[0]), y=float(q[1]), z=float(q[2]),
                                   w=float(q[3])),
            orientation_covariance=np.asarray(orientation_covariance, dtype=np.float64),
            angular_velocity=self.vector(angular_velocity),
            angular_velocity_covariance=np.asarray(angular_velocity_covariance,
                                                   dtype=np.float64),
            linear_acceleration=self.vector(linear_acceleration),
            linear_acceleration_covariance=np.asarray(linear_acceleration_covariance,
                                                      dtype=np.float64))

    def odometry(self, stamp: float | int, *, position: Sequence[float], yaw: float,
                 speed: float, yaw_rate: float, lateral_speed: float = 0.0) -> Any:
        """``nav_msgs/Odometry`` in ``odom``, child ``base_link``: m, rad, m/s, rad/s."""
        t = self.types
        pose = t['geometry_msgs/msg/Pose'](
            position=t['geometry_msgs/msg/Point'](x=float(position[0]), y=float(position[1]),
                                                  z=0.0),
            orientation=self._quat(x=0.0, y=0.0, z=math.sin(yaw / 2.0),
                                   w=math.cos(yaw / 2.0)))
        twist = t['geometry_msgs/msg/Twist'](linear=self.vector((speed, lateral_speed, 0.0)),
                                             angular=self.vector((0.0, 0.0, yaw_rate)))
        zeros = np.zeros(36)
        return t[topics.ODOMETRY](
            header=self.header(stamp, 'odom'), child_frame_id='base_link',
            pose=t['geometry_msgs/msg/PoseWithCovariance'](pose=pose, covariance=zeros),
            twist=t['geometry_msgs/msg/TwistWithCovariance'](twist=twist, covariance=zeros))

    def rollover_status(self, output: EstimatorOutput, *, hardware_id: str,
                        stamp: int | None = None) -> Any:
        """``diagnostic_msgs/DiagnosticArray`` with the rollover status of ``output``.

        Args:
            output: The estimate.
            hardware_id: The vehicle's identification (the configuration's name).
            stamp: Header stamp, ns (default: ``output.stamp``).
        """
        level, name, message, hardware_id, values = rollover_fields(output,
                                                                    hardware_id=hardware_id)
        status = self._status(level=level, name=name, message=message, hardware_id=hardware_id,
                              values=[self._kv(key=k, value=v) for k, v in values])
        return self.types[topics.DIAGNOSTIC_ARRAY](header=self.header(output.stamp if stamp is None
                                                               else stamp, ''),
                                                   status=[status])
