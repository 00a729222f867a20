"""QoS profiles of the monitor node's topics (README, "The ROS interface").

Inputs use the sensor-data profile (best effort, volatile, keep last), which matches any
publisher: a reliable publisher is compatible with a best-effort subscriber, not the reverse.
Only the subscriber's history depth is raised for the IMU, so that a short stall of the
executor (a garbage collection, a table swap) is absorbed instead of dropping samples: at
1 kHz a depth of 100 is 0.1 s.  The history depth is local to the subscriber and does not
affect compatibility.

Event handlers: by default rclpy gives every publisher and subscription two QoS event handlers
(incompatible QoS, incompatible type), and its executor re-adds every handler to the wait set
on each wake-up: with the node's 10 topics, 22 handlers.  In a cProfile of the node under
``benchmarks/bench_node`` (1 kHz) the executor's wait-set build took ~0.8 ms per wake-up with
them and ~0.2 ms without (profiler overhead included), the largest single cost per message.
The node therefore creates its topics without them (``no_publisher_events``,
``no_subscription_events``) and keeps one handler, ``message_lost`` on ``imu/data``.  None of
its input profiles can be QoS-incompatible with a publisher (best effort and volatile accept
every offer), so the incompatible-QoS warnings could only ever concern a subscriber of the
outputs, which its own side reports; the incompatible-type event is not supported by
``rmw_fastrtps_cpp`` in Jazzy (rclpy skips it silently), so it gave nothing.
"""

from __future__ import annotations

from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)

__all__ = [
    'DIAGNOSTICS_QOS',
    'IMU_QOS',
    'INPUT_QOS',
    'MARKER_QOS',
    'OUTPUT_QOS',
    'STATUS_QOS',
    'no_publisher_events',
    'no_subscription_events',
]

INPUT_QOS: QoSProfile = qos_profile_sensor_data
"""Steering, speed and fill: the standard sensor-data profile (best effort, depth 5)."""

IMU_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=100,
    reliability=qos_profile_sensor_data.reliability,
    durability=qos_profile_sensor_data.durability,
)
"""The IMU: sensor-data profile with a 100-sample subscriber queue (0.1 s at 1 kHz)."""

OUTPUT_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
"""Per-sample outputs (wrench, LTR, TTR): reliable, volatile, depth 10 (the ROS default)."""

STATUS_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
"""``rollover/status``: latched, so a late subscriber gets the current level at once."""

DIAGNOSTICS_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
"""``/diagnostics``: what ``diagnostic_updater`` publishes with (reliable, depth 10)."""

MARKER_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
"""``slosh/markers``: only the newest picture matters."""


def no_publisher_events() -> PublisherEventCallbacks:
    """Event callbacks that create no event handler for a publisher (see the module doc)."""
    return PublisherEventCallbacks(use_default_callbacks=False)


def no_subscription_events() -> SubscriptionEventCallbacks:
    """Event callbacks that create no event handler for a subscription."""
    return SubscriptionEventCallbacks(use_default_callbacks=False)
