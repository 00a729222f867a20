"""ROS messages to estimator inputs, and estimator outputs to ROS messages.

Units and frames (README, "The ROS interface"):

- ``sensor_msgs/Imu``: REP 145, specific force in m/s² (+g up at rest), angular velocity in
  rad/s, both in the IMU frame; the orientation is used only if ``orientation_covariance[0]``
  is not -1 (REP 145 / the message definition).  Passed to the estimator unchanged: mounting
  rotation and plausibility checks are the estimator's.
- ``std_msgs/Float64`` steering: a road-wheel angle in rad (+left, REP 103), or a
  steering-wheel angle divided here by ``steering.ratio``.
- ``sensor_msgs/JointState`` steering: the position of the joint ``steering.joint_name``.
- ``nav_msgs/Odometry``: forward speed ``twist.twist.linear.x`` in ``child_frame_id``, the
  body frame (REP 105); ``geometry_msgs/TwistStamped``: ``twist.linear.x``.
- ``std_msgs/Float64MultiArray``: one volume fraction per compartment, front to rear.
- Outputs: ``geometry_msgs/WrenchStamped`` in ``base_link`` with the IMU sample's stamp.

The node's 1 kHz IMU path skips rclpy's message objects: it takes the serialized ``Imu``
(``imu_sample_from_cdr``) and publishes serialized outputs (``OutputBytes``,
``float64_bytes``), with the fixed CDR layouts of ``tank_slosh_ros.bag.cdr`` (checked byte for
byte against rosbags there, and against rclpy's own (de)serialisation in
``test/test_node_messages.py``).

Scalar inputs that are not finite raise ``InputError``; the node counts and reports them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from builtin_interfaces.msg import Time
from geometry_msgs.msg import TwistStamped, WrenchStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64, Float64MultiArray

from tank_slosh_ros.bag.cdr import StampedDoublesEncoder, encode_float64, read_imu
from tank_slosh_ros.errors import TankSloshError
from tank_slosh_ros.estimator import EstimatorOutput, ImuSample

__all__ = [
    'BASE_FRAME',
    'InputError',
    'OutputBytes',
    'fill_wrench',
    'fills_from_array',
    'float64_bytes',
    'imu_sample_from_cdr',
    'imu_to_sample',
    'seconds_to_time',
    'speed_from_odometry',
    'speed_from_twist',
    'steering_from_float64',
    'steering_from_joint_state',
    'time_to_seconds',
]

BASE_FRAME = 'base_link'
"""Frame of every spatial output (REP 105)."""


class InputError(TankSloshError):
    """An input message that cannot be turned into an estimator input."""


def time_to_seconds(stamp: Time) -> float:
    """A ``builtin_interfaces/Time`` as seconds (float).

    Args:
        stamp: The time, ``sec`` + ``nanosec``.

    Returns:
        Seconds, s: the stamp in ns times 1e-9, the double ``replay`` computes from a bag's
        ns, so that the live node and a replay of its recording see the same stamps.

    """
    return (stamp.sec * 1_000_000_000 + stamp.nanosec) * 1e-9


def seconds_to_time(seconds: float, out: Time | None = None) -> Time:
    """Seconds as a ``builtin_interfaces/Time`` (rounded to the nearest nanosecond).

    Args:
        seconds: Time, s; finite and >= 0.
        out: A message to fill instead of a new one.

    Returns:
        The filled message.

    Raises:
        InputError: If ``seconds`` is negative or not finite.

    """
    if not (math.isfinite(seconds) and seconds >= 0.0):
        raise InputError(f'cannot stamp a message with t = {seconds!r} s')
    ns = round(seconds * 1e9)
    msg = Time() if out is None else out
    msg.sec, msg.nanosec = divmod(ns, 1_000_000_000)
    return msg


def imu_to_sample(msg: Imu) -> ImuSample:
    """An ``Imu`` message as an estimator sample (no checks: the estimator rejects bad ones).

    Args:
        msg: REP 145 IMU message: specific force in m/s², angular velocity in rad/s, both in
            ``header.frame_id``; orientation as a unit quaternion ``(x, y, z, w)``.

    Returns:
        The sample with ``stamp`` in s from ``header.stamp``.

    """
    q, w, a = msg.orientation, msg.angular_velocity, msg.linear_acceleration
    return ImuSample(
        stamp=time_to_seconds(msg.header.stamp),
        frame_id=msg.header.frame_id,
        orientation=(q.x, q.y, q.z, q.w),
        orientation_covariance=tuple(msg.orientation_covariance.tolist()),
        angular_velocity=(w.x, w.y, w.z),
        linear_acceleration=(a.x, a.y, a.z),
    )


def imu_sample_from_cdr(raw: bytes) -> tuple[ImuSample, int] | None:
    """A serialized ``Imu`` message as an estimator sample, without a message object.

    Gives exactly what ``imu_to_sample`` gives for the deserialized message (the stamp is
    computed the same way, ``ns * 1e-9``); no checks beyond the layout.

    Args:
        raw: The message as CDR with its 4-byte encapsulation header (what an rclpy
            subscription with ``raw=True`` receives), either byte order.

    Returns:
        ``(sample, header stamp in ns)``, or ``None`` if ``raw`` is not a plain-CDR ``Imu``
        of the layout ``tank_slosh_ros.bag.cdr.read_imu`` reads (the caller may then try
        rclpy's own deserialiser).

    """
    decoded = read_imu(raw)
    if decoded is None:
        return None
    ns, frame, v = decoded
    return ImuSample(
        stamp=ns * 1e-9,
        frame_id=frame,
        orientation=v[0:4],
        orientation_covariance=v[4:13],
        angular_velocity=v[13:16],
        linear_acceleration=v[25:28],
    ), ns


class OutputBytes:
    """``slosh/wrench`` and ``rollover/state`` in ``base_link`` as little-endian CDR.

    The bytes of rclpy's serialisation of ``geometry_msgs/WrenchStamped`` (as ``fill_wrench``
    fills it) and ``geometry_msgs/Vector3Stamped`` (x LTR, y TTR, z predicted peak LTR), built
    with ``struct`` (``tank_slosh_ros.bag.cdr.StampedDoublesEncoder``) instead of message
    objects, for raw publishing.
    """

    def __init__(self) -> None:
        self._wrench = StampedDoublesEncoder(BASE_FRAME, 6)
        self._state = StampedDoublesEncoder(BASE_FRAME, 3)

    def wrench(self, wrench: Sequence[float], stamp_ns: int) -> bytes:
        """The ``WrenchStamped`` of ``wrench`` stamped ``stamp_ns``.

        Args:
            wrench: ``(X, Y, Z, K, M, N)``: the force (N) and the moment about the
                ``base_link`` origin (N·m), base_link axes (``EstimatorOutput.force`` and
                ``moment``).
            stamp_ns: Header stamp, ns (the IMU message's).

        Returns:
            The CDR bytes with their encapsulation header.

        """
        return self._wrench.encode(stamp_ns, wrench)

    def state(self, output: EstimatorOutput, stamp_ns: int) -> bytes:
        """The ``Vector3Stamped`` ``rollover/state`` of ``output`` stamped ``stamp_ns``.

        Args:
            output: LTR ``(F_R - F_L)/(F_R + F_L)`` in [-1, 1], TTR (s, +inf if none),
                predicted peak ``|LTR|`` (NaN without prediction).
            stamp_ns: Header stamp, ns (the IMU message's).

        Returns:
            The CDR bytes with their encapsulation header.

        """
        return self._state.encode(stamp_ns, (output.ltr, output.ttr, output.predicted_peak_ltr))


def float64_bytes(value: float) -> bytes:
    """``std_msgs/Float64`` of ``value`` as little-endian CDR, for raw publishing."""
    return encode_float64(float(value))


def _finite(value: float, what: str) -> float:
    if not math.isfinite(value):
        raise InputError(f'{what} is not finite ({value!r})')
    return value


def steering_from_float64(msg: Float64, *, ratio: float) -> float:
    """Road-wheel angle from a ``Float64`` steering message.

    Args:
        msg: Road-wheel angle (``ratio`` 1) or steering-wheel angle, rad, +left.
        ratio: Steering-wheel angle per road-wheel angle (1.0: the topic is the road wheel).

    Returns:
        Road-wheel angle, rad, +left.

    Raises:
        InputError: If the angle is not finite.

    """
    return _finite(msg.data, 'steering angle') / ratio


def steering_from_joint_state(msg: JointState, *, joint_name: str, ratio: float) -> float:
    """Road-wheel angle from the position of one joint of a ``JointState``.

    Args:
        msg: Joint states; positions of revolute joints in rad.
        joint_name: The steering joint's name.
        ratio: Steering-wheel angle per road-wheel angle (1.0: the joint is the road wheel).

    Returns:
        Road-wheel angle, rad, +left.

    Raises:
        InputError: If the joint is missing, has no position, or it is not finite.

    """
    try:
        i = list(msg.name).index(joint_name)
    except ValueError:
        raise InputError(f'JointState has no joint {joint_name!r} (has: '
                         f'{", ".join(msg.name) or "none"})') from None
    if i >= len(msg.position):
        raise InputError(f'JointState joint {joint_name!r} has no position')
    return _finite(float(msg.position[i]), f'position of joint {joint_name!r}') / ratio


def speed_from_odometry(msg: Odometry) -> float:
    """Forward speed from ``Odometry``: ``twist.twist.linear.x`` in the body frame, m/s."""
    return _finite(msg.twist.twist.linear.x, 'odometry forward speed')


def speed_from_twist(msg: TwistStamped) -> float:
    """Forward speed from ``TwistStamped``: ``twist.linear.x``, m/s."""
    return _finite(msg.twist.linear.x, 'twist forward speed')


def fills_from_array(msg: Float64MultiArray) -> list[float]:
    """Volume fractions per compartment (front to rear) from a ``Float64MultiArray``.

    Raises:
        InputError: If the array is empty or a fill is not finite (range and count are the
            estimator's to check).

    """
    fills = [_finite(float(v), f'fill_level[{i}]') for i, v in enumerate(msg.data)]
    if not fills:
        raise InputError('fill_level message holds no fills')
    return fills


def fill_wrench(msg: WrenchStamped, output: EstimatorOutput, stamp: Time | None = None) -> None:
    """Write the liquid's force and moment of ``output`` into ``msg`` (``base_link``).

    Args:
        msg: Message to fill (re-used between samples).
        output: Force (N) and moment about the ``base_link`` origin (N·m), base_link axes.
        stamp: Header stamp to copy (the IMU message's, exact to the nanosecond); ``None``
            converts ``output.stamp``.

    """
    if stamp is None:
        seconds_to_time(output.stamp, msg.header.stamp)
    else:
        msg.header.stamp = stamp
    msg.header.frame_id = BASE_FRAME
    (fx, fy, fz), (mx, my, mz) = output.force, output.moment
    f, m = msg.wrench.force, msg.wrench.torque
    f.x, f.y, f.z = float(fx), float(fy), float(fz)
    m.x, m.y, m.z = float(mx), float(my), float(mz)

