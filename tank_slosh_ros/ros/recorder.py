"""``Recorder``: live topics written into an MCAP rosbag2 as they arrive (``tank-slosh record``).

A stand-in for ``ros2 bag record``, which the PyPI ROS wheels do not have.  Each topic is
subscribed serialized (``raw=True``) once a publisher of it is in the graph, with the QoS its
publishers offer (reliable only if every publisher is, transient-local likewise, as
``ros2 bag record`` adapts), and every message is written unchanged with its receive time as
the log time (rosbag2's convention) through ``bag.mcap.ResultWriter``: rosbags' writer, with
the message definitions embedded and CRCs on the chunks, so that ``replay``, ``validate`` and
``play`` read the bag back.  The bag is written in a temporary folder beside the target and
renamed when complete (``close``), so an interrupted recording never leaves half a bag under
the target's name.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from tank_slosh_ros.errors import TankSloshError
from tank_slosh_ros.playback.player import message_class

__all__ = ['RecordError', 'Recorder']

DEPTH = 1000
"""History depth of each subscription (a burst between two spins is not dropped)."""


class RecordError(TankSloshError):
    """The bag cannot be written, or a topic name is not valid."""


class Recorder:
    """Record ``topics`` seen by ``node`` into the MCAP bag ``out``.

    Args:
        node: The node that subscribes (its executor must be spun).
        out: The bag folder to create; it must not exist.
        topics: Topic names (relative ones in the node's namespace).
        now_ns: Clock of the log times, ns (default: the node's clock).

    Raises:
        RecordError: If ``out`` exists, cannot be written, or a name is not a topic name.
    """

    def __init__(self, node: Node, out: str | Path, topics: Sequence[str], *,
                 now_ns: Callable[[], int] | None = None) -> None:
        from rclpy.validate_full_topic_name import validate_full_topic_name
        from rosbags.rosbag2 import StoragePlugin
        from rosbags.typesys import Stores, get_typestore

        from tank_slosh_ros.bag.mcap import ResultWriter

        self._node = node
        self.out = Path(out)
        if self.out.exists():
            raise RecordError(f'{self.out}: exists (choose a new bag folder)')
        self._now_ns = now_ns or (lambda: node.get_clock().now().nanoseconds)
        self.topics: list[str] = []
        for name in topics:
            try:
                full = node.resolve_topic_name(name)
                validate_full_topic_name(full)
            except Exception as exc:  # rclpy's InvalidTopicNameException and RCLError
                raise RecordError(f'{name!r} is not a valid ROS 2 topic name ({exc})') \
                    from None
            self.topics.append(full)
        self._store = get_typestore(Stores.ROS2_JAZZY)
        try:
            self.out.parent.mkdir(parents=True, exist_ok=True)
            self._tmp = Path(tempfile.mkdtemp(prefix=f'.{self.out.name}.', suffix='.tmp',
                                              dir=self.out.parent))
        except OSError as exc:
            raise RecordError(f'{self.out}: cannot write the bag: {exc}') from None
        self._writer = ResultWriter(self._tmp / self.out.name, version=9,
                                    storage_plugin=StoragePlugin.MCAP)
        self._writer.open()
        self._subscriptions: dict[str, Any] = {}
        self.counts: dict[str, int] = {}
        self.skipped: dict[str, str] = {}

    def poll(self) -> None:
        """Subscribe to every wanted topic that has a publisher now (call it now and then)."""
        types = dict(self._node.get_topic_names_and_types())
        now_ns = self._now_ns
        for topic in self.topics:
            if topic in self._subscriptions or topic in self.skipped or topic not in types:
                continue
            kinds = types[topic]
            if len(kinds) != 1:
                self.skipped[topic] = f'published with several types ({", ".join(kinds)})'
                continue
            msgtype = kinds[0]
            try:
                kind = message_class(msgtype)
                conn = self._writer.add_connection(topic, msgtype, typestore=self._store)
            except Exception as exc:  # unknown to rclpy or to rosbags' Jazzy store
                self.skipped[topic] = f'type {msgtype} cannot be recorded ({exc})'
                continue
            put = self._writer.writer_for(conn)
            self.counts[topic] = 0

            def on_message(data: bytes, topic: str = topic, put: Callable = put) -> None:
                put(now_ns(), data)
                self.counts[topic] += 1

            self._subscriptions[topic] = self._node.create_subscription(
                kind, topic, on_message, self._qos(topic), raw=True)

    def _qos(self, topic: str) -> QoSProfile:
        """Reliable / transient-local only where every publisher offers it."""
        offers = self._node.get_publishers_info_by_topic(topic)
        reliable = bool(offers) and all(
            o.qos_profile.reliability == ReliabilityPolicy.RELIABLE for o in offers)
        latched = bool(offers) and all(
            o.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for o in offers)
        return QoSProfile(depth=DEPTH,
                          reliability=(ReliabilityPolicy.RELIABLE if reliable
                                       else ReliabilityPolicy.BEST_EFFORT),
                          durability=(DurabilityPolicy.TRANSIENT_LOCAL if latched
                                      else DurabilityPolicy.VOLATILE))

    def close(self) -> Path:
        """Unsubscribe, finish the bag and move it to ``out``; the bag's path.

        Raises:
            RecordError: If the bag cannot be finished or moved into place.
        """
        for sub in self._subscriptions.values():
            self._node.destroy_subscription(sub)
        self._subscriptions.clear()
        try:
            self._writer.close()
            os.replace(self._tmp / self.out.name, self.out)
        except OSError as exc:
            raise RecordError(f'{self.out}: cannot write the bag: {exc}') from None
        finally:
            with contextlib.suppress(OSError):
                shutil.rmtree(self._tmp)
        return self.out

    def discard(self) -> None:
        """Drop the bag (an error before it was complete): nothing is left behind."""
        for sub in self._subscriptions.values():
            self._node.destroy_subscription(sub)
        self._subscriptions.clear()
        with contextlib.suppress(Exception):
            self._writer.close()
        with contextlib.suppress(OSError):
            shutil.rmtree(self._tmp)

