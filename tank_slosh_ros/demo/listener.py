"""The demo's own node: it records the monitor's outputs and reports level changes live.

Every output message is kept as the serialized bytes that arrived (``raw=True``
subscriptions), with its monotonic receive time, for the result bag and the summary; only
``rollover/status`` is decoded on arrival, to print each level change at once.  A level change
keeps the ``stamp`` its status carries, the IMU sample's (or the stale check's) at which the
monitor decided it, besides its receive time: a loaded host delays the delivery, not the
decision.
"""

from __future__ import annotations

import decimal
import math
import statistics
import struct
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

__all__ = ['OUTPUT_TOPICS', 'OutputListener', 'Received', 'StatusChange',
           'status_stamp_ns']

OUTPUT_TOPICS = {
    '/rollover/status': 'diagnostic_msgs/msg/DiagnosticArray',
    '/rollover/ltr': 'std_msgs/msg/Float64',
    '/rollover/ttr': 'std_msgs/msg/Float64',
    '/rollover/state': 'geometry_msgs/msg/Vector3Stamped',
    '/slosh/wrench': 'geometry_msgs/msg/WrenchStamped',
}
"""The monitor's outputs the demo records, with their types."""

RISK_SUFFIX = ': rollover risk'
"""End of the name of the monitor's rollover-risk ``DiagnosticStatus``."""

LEVELS = ('OK', 'WARN', 'ERROR', 'STALE')
"""Names of the ``diagnostic_msgs/DiagnosticStatus`` levels 0-3."""


@dataclass(frozen=True)
class Received:
    """One recorded message.

    Attributes:
        topic: Its topic.
        received_ns: Monotonic receive time, ns.
        data: Serialized CDR.
    """

    topic: str
    received_ns: int
    data: bytes


@dataclass(frozen=True)
class StatusChange:
    """The rollover-risk level changed.

    Attributes:
        received_ns: Monotonic receive time, ns.
        level: New level, 0-3 (OK, WARN, ERROR, STALE).
        ltr: LTR in the status, or nan.
        ttr: TTR in the status, s, or nan.
        message: The status message.
        stamp_ns: Stamp the level was decided at (the status's ``stamp`` value: the IMU
            sample's stamp, or the stale check's mapped to IMU stamp time), ns; ``None`` if
            the status has none (no IMU sample yet).
    """

    received_ns: int
    level: int
    ltr: float
    ttr: float
    message: str
    stamp_ns: int | None = None

    @property
    def level_name(self) -> str:
        """``OK``, ``WARN``, ``ERROR`` or ``STALE``."""
        return LEVELS[self.level] if 0 <= self.level < len(LEVELS) else str(self.level)


def _header_stamp_ns(data: bytes) -> int:
    """``header.stamp`` (ns) of a serialized stamped message, read from its first 12 bytes.

    CDR: a 4-byte encapsulation header (byte 1: 1 little-endian, 0 big-endian), then the
    ``std_msgs/Header``, whose ``builtin_interfaces/Time`` is ``int32 sec, uint32 nanosec``.
    """
    sec, nanosec = struct.unpack_from('<iI' if data[1] & 1 else '>iI', data, 4)
    return sec * 1_000_000_000 + nanosec


def status_stamp_ns(text: str | None) -> int | None:
    """A status's ``stamp`` value in ns, exactly as written.

    ``ros.diagnostics`` writes seconds as text (``'1704067201.700000'``); ``None`` if there is
    none or it is not a finite number.
    """
    try:
        value = decimal.Decimal(text) if text is not None else None
    except decimal.InvalidOperation:
        return None
    return int(value.scaleb(9).to_integral_value()) if value is not None and \
        value.is_finite() else None


def _number(text: str | None) -> float:
    try:
        return float(text) if text is not None else math.nan
    except ValueError:
        return math.nan


class OutputListener:
    """Subscriptions to :data:`OUTPUT_TOPICS` on a private context.

    Args:
        domain_id: ROS domain of the demo.
        on_change: Called with each :class:`StatusChange` as it arrives.

    Attributes:
        received: Every message, in arrival order.
    """

    def __init__(self, *, domain_id: int, on_change: Callable[[StatusChange], None]) -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
        from rclpy.signals import SignalHandlerOptions

        from tank_slosh_ros.playback.player import message_class

        self._context = Context()
        rclpy.init(args=[], context=self._context, domain_id=domain_id,
                   signal_handler_options=SignalHandlerOptions.NO)
        try:
            self.node = rclpy.create_node('tank_slosh_demo', context=self._context,
                                          start_parameter_services=False)
            self._executor = SingleThreadedExecutor(context=self._context)
            self._executor.add_node(self.node)
        except BaseException:
            rclpy.try_shutdown(context=self._context)
            raise
        self._on_change = on_change
        self._level: int | None = None
        self._wrench_offsets: list[int] = []
        self.received: list[Received] = []
        reliable = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                              reliability=ReliabilityPolicy.RELIABLE)
        latched = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self._status_cls = message_class(OUTPUT_TOPICS['/rollover/status'])
        self._subscriptions = {}
        for topic, msgtype in OUTPUT_TOPICS.items():
            self._subscriptions[topic] = self.node.create_subscription(
                message_class(msgtype), topic, self._callback(topic),
                latched if topic == '/rollover/status' else reliable, raw=True)

    def _callback(self, topic: str) -> Callable[[bytes], None]:
        def record(data: bytes) -> None:
            now = time.monotonic_ns()
            self.received.append(Received(topic, now, data))
            if topic == '/slosh/wrench':
                self._wrench_offsets.append(now - _header_stamp_ns(data))
            elif topic == '/rollover/status':
                self._status(now, data)

        return record

    def _status(self, now: int, data: bytes) -> None:
        from rclpy.serialization import deserialize_message

        msg: Any = deserialize_message(data, self._status_cls)
        for status in msg.status:
            if not status.name.endswith(RISK_SUFFIX):
                continue
            level = status.level[0] if isinstance(status.level, bytes) else int(status.level)
            if level != self._level:
                self._level = level
                values = {kv.key: kv.value for kv in status.values}
                self._on_change(StatusChange(now, level, _number(values.get('ltr')),
                                             _number(values.get('ttr')), status.message,
                                             status_stamp_ns(values.get('stamp'))))

    @property
    def offset_ns(self) -> int | None:
        """Median ``receive - stamp`` of the wrench messages so far, ns (``None`` before one)."""
        if not self._wrench_offsets:
            return None
        return int(statistics.median(self._wrench_offsets))

    def matched(self) -> bool:
        """Whether every subscription has found the monitor's publisher."""
        return all(s.get_publisher_count() > 0 for s in self._subscriptions.values())

    def subscribers(self, topic: str) -> int:
        """Subscriptions to ``topic`` in the ROS graph (the monitor's, once it is up)."""
        return self.node.count_subscribers(topic)

    def spin_for(self, seconds: float) -> None:
        """Process arriving messages for ``seconds`` s."""
        end = time.monotonic() + seconds
        while True:
            remaining = end - time.monotonic()
            if remaining <= 0.0:
                return
            self._executor.spin_once(timeout_sec=min(remaining, 0.05))

    def close(self) -> None:
        """Destroy the node and shut the private context down."""
        import rclpy

        self._executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self._context)
