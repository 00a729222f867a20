"""Topic names and message types of the bag tools (see the table in ``tank_slosh_ros.bag``).

Headerless messages (``std_msgs/Float64``, ``Float64MultiArray``, ``String``) carry no stamp:
their time is the bag's log time.  The synthesiser logs the truth topics at their sample time
exactly and the sensor topics a little later (a seeded transport latency), so a replay that
orders by header stamp differs from one that orders by receive time.
"""

from __future__ import annotations

__all__ = [
    'DIAGNOSTIC_ARRAY', 'FLOAT64', 'FLOAT64_ARRAY', 'IMU', 'JOINT_STATE', 'ODOMETRY',
    'OUT_LTR', 'OUT_STATE', 'OUT_STATUS', 'OUT_TTR', 'OUT_WRENCH', 'STRING',
    'TRUTH_LATERAL_ACCELERATION', 'TRUTH_LTR', 'TRUTH_ROLL', 'TRUTH_SLOSH_WRENCH',
    'TRUTH_WHEEL_LIFT', 'TRUTH_WHEEL_LOADS', 'TWIST_STAMPED', 'VECTOR3_STAMPED', 'WRENCH_STAMPED',
    'InputTopics',
]

from dataclasses import dataclass

IMU = 'sensor_msgs/msg/Imu'
JOINT_STATE = 'sensor_msgs/msg/JointState'
FLOAT64 = 'std_msgs/msg/Float64'
FLOAT64_ARRAY = 'std_msgs/msg/Float64MultiArray'
STRING = 'std_msgs/msg/String'
ODOMETRY = 'nav_msgs/msg/Odometry'
TWIST_STAMPED = 'geometry_msgs/msg/TwistStamped'
WRENCH_STAMPED = 'geometry_msgs/msg/WrenchStamped'
VECTOR3_STAMPED = 'geometry_msgs/msg/Vector3Stamped'
DIAGNOSTIC_ARRAY = 'diagnostic_msgs/msg/DiagnosticArray'

TRUTH_LTR = '/truth/ltr'
TRUTH_ROLL = '/truth/roll'
TRUTH_LATERAL_ACCELERATION = '/truth/lateral_acceleration'
TRUTH_WHEEL_LOADS = '/truth/wheel_loads'
TRUTH_SLOSH_WRENCH = '/truth/slosh_wrench'
TRUTH_WHEEL_LIFT = '/truth/wheel_lift'

OUT_WRENCH = '/slosh/wrench'
OUT_LTR = '/rollover/ltr'
OUT_TTR = '/rollover/ttr'
OUT_STATE = '/rollover/state'
OUT_STATUS = '/rollover/status'


@dataclass(frozen=True)
class InputTopics:
    """Which topics of a bag feed the estimator, and how to read them.

    Attributes:
        imu: ``sensor_msgs/Imu`` topic (required in the bag).
        steering: Steering topic (optional in the bag).
        steering_message: ``float64`` (``std_msgs/Float64``) or ``joint_state``.
        steering_joint: Joint name for ``joint_state``.
        steering_ratio: Steering-wheel angle per road-wheel angle (1.0: road-wheel angle).
        speed: Speed topic (optional in the bag).
        speed_message: ``odometry`` (``nav_msgs/Odometry``) or ``twist_stamped``.
        fill: ``std_msgs/Float64MultiArray`` fill topic (optional in the bag).
    """

    imu: str = '/imu/data'
    steering: str = '/steering_angle'
    steering_message: str = 'float64'
    steering_joint: str = 'steering'
    steering_ratio: float = 1.0
    speed: str = '/odom'
    speed_message: str = 'odometry'
    fill: str = '/fill_level'

    def expected_types(self) -> dict[str, str]:
        """``{role: message type}`` for the configured message kinds."""
        return {
            'imu': IMU,
            'steering': FLOAT64 if self.steering_message == 'float64' else JOINT_STATE,
            'speed': ODOMETRY if self.speed_message == 'odometry' else TWIST_STAMPED,
            'fill': FLOAT64_ARRAY,
        }
