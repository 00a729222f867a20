"""The rclpy side of ``tank-slosh play``: publishers with the bag's types, raw CDR, ``/clock``.

Messages are published as the serialized bytes read from the bag
(``rclpy.publisher.Publisher.publish`` takes ``bytes`` and hands them to ``publish_raw``), so
no message is deserialized on the way: the publisher only needs the rclpy message class of each
topic for its type support, looked up by the type's name (``sensor_msgs/msg/Imu`` ->
``sensor_msgs.msg.Imu``).  Each message is sent at its absolute deadline on the monotonic clock
(:mod:`.schedule`).
"""

from __future__ import annotations

import importlib
import math
import queue
import sys
import threading
import time
from array import array
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

from tank_slosh_ros.playback.schedule import CLOCK, Event, Schedule, events, wait_until
from tank_slosh_ros.playback.source import BagSource, PlaybackError, normalise_topic

__all__ = ['PlayOptions', 'PlayStats', 'Player', 'message_class']

_DEPTH = 100
"""KEEP_LAST history depth of every publisher (a burst of 100 messages is not dropped)."""


_SWITCH_INTERVAL = 5e-4
"""GIL switch interval during playback, s (``sys.setswitchinterval``)."""

_READ_AHEAD = 2000
"""Events read ahead of the publishing loop (bag reading and MCAP chunk decompression happen
in a thread, off the timing path)."""

LINGER = 0.25
"""How long the publishers stay after the last message while a subscriber is matched, s.

A best-effort subscription (the monitor's sensor-data inputs) sends no acknowledgement to wait
for, and the last message of a player that ended at once was sometimes lost to it: the demo's
monitor answered 1662 of the drive's 1663 IMU samples in 3 of 12 runs, all 1663 in each of the
18 runs with this linger.
"""


class _ReadAhead:
    """Iterate ``items`` in a background thread through a bounded queue.

    ``get()`` returns the next item, or ``None`` at the end or once ``stop`` is set; an
    exception raised by the iteration is raised again by ``get()``.
    """

    _END = object()

    def __init__(self, items: Iterator[Event], stop: threading.Event) -> None:
        self._queue: queue.Queue = queue.Queue(maxsize=_READ_AHEAD)
        self._stop = stop
        self._closed = threading.Event()
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._fill, args=(items,), daemon=True,
                                        name='bag-read-ahead')
        self._thread.start()

    def _put(self, item: object) -> bool:
        while not (self._closed.is_set() or self._stop.is_set()):
            try:
                self._queue.put(item, timeout=0.05)
                return True
            except queue.Full:
                continue
        return False

    def _fill(self, items: Iterator[Event]) -> None:
        try:
            for item in items:
                if not self._put(item):
                    return
        except BaseException as exc:  # handed to the consumer by get()
            self._error = exc
        self._put(self._END)

    def get(self) -> Event | None:
        """The next event, or ``None`` at the end or on stop."""
        while not self._stop.is_set():
            try:
                item = self._queue.get(timeout=0.05)
            except queue.Empty:
                continue
            if item is self._END:
                if self._error is not None:
                    raise self._error
                return None
            return item
        return None

    def close(self) -> None:
        """Stop the reader thread and wait for it."""
        self._closed.set()
        self._thread.join(timeout=5.0)


def message_class(msgtype: str) -> type:
    """The rclpy message class of a ROS 2 type name such as ``sensor_msgs/msg/Imu``.

    Raises:
        PlaybackError: If the name is malformed or its package is not installed.
    """
    parts = msgtype.split('/')
    if len(parts) != 3 or parts[1] != 'msg':
        raise PlaybackError(f'{msgtype}: not a message type name (pkg/msg/Name)')
    package, _, name = parts
    try:
        return getattr(importlib.import_module(f'{package}.msg'), name)
    except (ImportError, AttributeError):
        raise PlaybackError(f'{msgtype}: no such message type installed (Python package '
                            f'{package}.msg)') from None


MAX_RATE = 1000.0
"""Fastest playback, times the recorded speed."""

MAX_CLOCK_HZ = 10000.0
"""Fastest ``/clock`` rate, Hz (issue 12 item 14: 1e9 Hz never finished)."""

MAX_OFFSET = 1.0e6
"""Largest ``--start-offset``, s (11 days; 1e308 overflowed the nanosecond clock)."""


@dataclass(frozen=True)
class PlayOptions:
    """How to play.

    Attributes:
        rate: Speed factor, > 0 (1.0: as recorded).
        loop: Start again at the start offset after the last message, until stopped.
        clock_hz: Publish ``rosgraph_msgs/Clock`` on ``/clock`` at this rate in bag time, Hz
            (``None``: no clock).
        start_offset: Skip this much of the bag's start, s.
        wait_for: Published topics that need a matched subscriber before playing starts.
        wait_timeout: Longest wait for them, s.
        delay: Pause after the wait, before the first message, s (``ros2 bag play --delay``):
            time for subscribers that appear with the player's publishers, such as
            ``tank-slosh record``'s, to be matched.
        node_name: Name of the player's node.
    """

    rate: float = 1.0
    loop: bool = False
    clock_hz: float | None = None
    start_offset: float = 0.0
    wait_for: Sequence[str] = ()
    wait_timeout: float = 10.0
    delay: float = 0.0
    node_name: str = 'tank_slosh_player'

    def __post_init__(self) -> None:
        if not (math.isfinite(self.rate) and 0.0 < self.rate <= MAX_RATE):
            raise PlaybackError(f'--rate must be in (0, {MAX_RATE:g}], got {self.rate!r}')
        if self.clock_hz is not None and not (math.isfinite(self.clock_hz)
                                              and 0.0 < self.clock_hz <= MAX_CLOCK_HZ):
            raise PlaybackError(f'--clock must be a rate in (0, {MAX_CLOCK_HZ:g}] Hz, got '
                                f'{self.clock_hz!r}')
        if not (math.isfinite(self.start_offset) and 0.0 <= self.start_offset <= MAX_OFFSET):
            raise PlaybackError(f'--start-offset must be in [0, {MAX_OFFSET:g}] s, got '
                                f'{self.start_offset!r}')
        if not (math.isfinite(self.wait_timeout) and self.wait_timeout >= 0.0):
            raise PlaybackError(f'--wait-timeout must be >= 0 s, got {self.wait_timeout!r}')
        if not (math.isfinite(self.delay) and 0.0 <= self.delay <= MAX_OFFSET):
            raise PlaybackError(f'--delay must be in [0, {MAX_OFFSET:g}] s, got {self.delay!r}')


@dataclass
class PlayStats:
    """What a playback did.

    Attributes:
        published: Messages published per published topic.
        clock_ticks: ``/clock`` messages published.
        passes: Passes over the bag begun (1 without ``loop``).
        interrupted: Stopped before the end (by a signal or the caller).
        deadlines: Monotonic deadline of each bag message, s.
        sent: Monotonic time just before each bag message was handed to rclpy, s.
        wall_time: From the first deadline to the end, s.
    """

    published: dict[str, int]
    clock_ticks: int = 0
    passes: int = 0
    interrupted: bool = False
    deadlines: array = field(default_factory=lambda: array('d'))
    sent: array = field(default_factory=lambda: array('d'))
    wall_time: float = 0.0

    def lateness(self) -> list[float]:
        """``sent - deadline`` of every message, s."""
        return [s - d for s, d in zip(self.sent, self.deadlines, strict=True)]


class Player:
    """Publish a :class:`BagSource` on live topics.

    Args:
        source: The open bag.
        options: How to play.
        context: The rclpy context to use (initialised by the caller).

    Attributes:
        skipped: ``(topic, reason)`` of topics without an installed message type.

    Raises:
        PlaybackError: If the start offset is past the end of the bag, a ``wait_for`` topic is
            not published, or no topic has an installed message type.
    """

    def __init__(self, source: BagSource, *, options: PlayOptions, context: Any = None
                 ) -> None:
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

        self.source = source
        self.options = options
        self.skipped: list[tuple[str, str]] = []
        self._start_ns = source.start_time + round(options.start_offset * 1e9)
        if self._start_ns > source.end_time:
            raise PlaybackError(f'--start-offset {options.start_offset:g} s is past the end of '
                                f'the bag ({source.duration:.3f} s)')
        if options.loop and source.end_time == self._start_ns:
            raise PlaybackError('--loop needs a bag (after the start offset) longer than 0 s')
        import rclpy.node

        self.node = rclpy.node.Node(options.node_name, context=context,
                                    start_parameter_services=False)
        self._publishers: dict[int, Any] = {}
        for index, plan in enumerate(source.plans):
            try:
                cls = message_class(plan.msgtype)
            except PlaybackError as exc:
                self.skipped.append((plan.bag_topic, str(exc)))
                continue
            qos = QoSProfile(
                history=HistoryPolicy.KEEP_LAST, depth=_DEPTH,
                reliability=(ReliabilityPolicy.RELIABLE if plan.reliable
                             else ReliabilityPolicy.BEST_EFFORT),
                durability=(DurabilityPolicy.TRANSIENT_LOCAL if plan.transient_local
                            else DurabilityPolicy.VOLATILE))
            self._publishers[index] = self.node.create_publisher(cls, plan.topic, qos)
        if not self._publishers:
            self.node.destroy_node()
            raise PlaybackError('nothing to publish: ' + '; '.join(
                f'{t}: {w}' for t, w in self.skipped))
        self._clock_pub = None
        if options.clock_hz is not None:
            from rosgraph_msgs.msg import Clock

            self._clock_pub = self.node.create_publisher(Clock, '/clock', 10)
            self._clock_msg = Clock()
        published = {source.plans[i].topic: i for i in self._publishers}
        self._wait_for = []
        for name in options.wait_for:
            topic = normalise_topic(name)
            if topic not in published:
                self.node.destroy_node()
                raise PlaybackError(f'--wait-for {topic}: not a published topic (published: '
                                    f'{", ".join(sorted(published))})')
            self._wait_for.append((topic, self._publishers[published[topic]]))

    def _wait_for_subscribers(self, should_stop: Any) -> bool:
        end = time.monotonic() + self.options.wait_timeout
        for topic, pub in self._wait_for:
            while pub.get_subscription_count() == 0:
                if should_stop():
                    return False
                if time.monotonic() >= end:
                    raise PlaybackError(f'no subscriber on {topic} after '
                                        f'{self.options.wait_timeout:g} s')
                time.sleep(0.01)
        return True

    def run(self, stop: threading.Event | None = None) -> PlayStats:
        """Play to the end (or until ``stop`` is set); return what was done.

        Raises:
            PlaybackError: If a ``wait_for`` topic got no subscriber in time.
        """
        stop = stop or threading.Event()
        should_stop = stop.is_set
        source, opts = self.source, self.options
        stats = PlayStats(dict.fromkeys((source.plans[i].topic for i in self._publishers), 0))
        if not self._wait_for_subscribers(should_stop) or stop.wait(opts.delay):
            stats.interrupted = True
            return stats
        period_ns = source.end_time - self._start_ns
        clock_period = None if opts.clock_hz is None else max(1, round(1e9 / opts.clock_hz))

        def messages() -> Iterator[tuple[int, int, bytes]]:
            for m in source.messages(self._start_ns):
                if m.index in self._publishers:
                    yield m.log_time, m.index, m.data

        # While the reader thread holds the GIL (an MCAP chunk takes milliseconds to load), a
        # publishing thread woken from its sleep waits up to the switch interval for it: 5 ms
        # by default, 0.5 ms here for the duration of the playback.
        switch = sys.getswitchinterval()
        sys.setswitchinterval(_SWITCH_INTERVAL)
        ahead = _ReadAhead(events(messages, start_ns=self._start_ns, end_ns=source.end_time,
                                  clock_period_ns=clock_period, loop=opts.loop), stop)
        try:
            first = ahead.get()
            schedule = Schedule(rate=opts.rate, origin_ns=self._start_ns, t0=time.monotonic())
            self._play(first, ahead, schedule, period_ns, stats, should_stop)
        finally:
            ahead.close()
            sys.setswitchinterval(switch)
        stats.wall_time = time.monotonic() - schedule.t0
        if not stats.interrupted:
            self._flush()
        return stats

    def _play(self, event: Event | None, ahead: _ReadAhead, schedule: Schedule, period_ns: int,
              stats: PlayStats, should_stop: Callable[[], bool]) -> None:
        source = self.source
        counts = [0] * len(source.plans)
        clock_pub, clock_msg = self._clock_pub, getattr(self, '_clock_msg', None)
        monotonic = time.monotonic
        while event is not None:
            if event.loop >= stats.passes:
                stats.passes = event.loop + 1
            deadline = schedule.deadline(event.log_time, event.loop, period_ns)
            if not wait_until(deadline, should_stop=should_stop):
                stats.interrupted = True
                break
            if event.index == CLOCK:
                clock_msg.clock.sec, clock_msg.clock.nanosec = divmod(event.log_time,
                                                                      1_000_000_000)
                clock_pub.publish(clock_msg)
                stats.clock_ticks += 1
            else:
                stats.deadlines.append(deadline)
                stats.sent.append(monotonic())
                self._publishers[event.index].publish(event.data)
                counts[event.index] += 1
            event = ahead.get()
        stats.interrupted = stats.interrupted or should_stop()
        for i in self._publishers:
            stats.published[source.plans[i].topic] += counts[i]

    def _flush(self, timeout: float = 1.0) -> None:
        """Wait (up to ``timeout`` s) until reliable subscribers acknowledged everything.

        Then, while any subscriber is matched, ``LINGER`` s more for the best-effort ones.
        """
        from rclpy.duration import Duration

        matched = False
        for index, pub in self._publishers.items():
            if self.source.plans[index].reliable:
                pub.wait_for_all_acked(Duration(nanoseconds=round(timeout * 1e9)))
            matched = matched or pub.get_subscription_count() > 0
        if matched:
            time.sleep(LINGER)

    def close(self) -> None:
        """Destroy the node and its publishers."""
        self.node.destroy_node()
