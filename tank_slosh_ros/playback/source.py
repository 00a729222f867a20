"""A bag's messages as CDR bytes ready for live publishing, checked against the installed types.

ROS 2 bags (sqlite3 or MCAP) store CDR already; it is passed through untouched, including its
4-byte encapsulation header, which is exactly what ``rclpy``'s ``Publisher.publish(bytes)``
expects.  ROS 1 bags are converted to CDR with rosbags' ``ros1_to_cdr``, against a type store in
which ``std_msgs/msg/Header`` is the ROS 2 one (ROS 1's ``seq`` dropped, as ``rosbag2``'s own
converter does).  Every recorded type is compared field by field with rosbags' ROS 2 Jazzy store,
which matches the Jazzy message packages rclpy uses; a topic whose recorded definition differs
is skipped with the reason, since raw bytes of another layout would not deserialize.

Times are the bag's log (receive) times in ns, not ``header.stamp`` (rosbags' ``AnyReader``
yields receive times).
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from tank_slosh_ros.errors import TankSloshError

if TYPE_CHECKING:
    from rosbags.highlevel import AnyReader
    from rosbags.interfaces import Connection

__all__ = ['BagMessage', 'BagSource', 'PlaybackError', 'TopicPlan', 'normalise_topic',
           'parse_remaps']


class PlaybackError(TankSloshError):
    """A bag cannot be played: missing, unreadable, or nothing in it can be published."""


def normalise_topic(name: str) -> str:
    """A topic name with exactly one leading slash (``imu/data`` -> ``/imu/data``)."""
    name = name.strip()
    if not name or name == '/':
        raise PlaybackError(f'empty topic name {name!r}')
    return '/' + name.lstrip('/')


def parse_remaps(items: Sequence[str]) -> dict[str, str]:
    """``FROM:=TO`` pairs (as ``ros2 bag play --remap``) as a mapping of normalised names.

    Raises:
        PlaybackError: For an item without ``:=``, with an empty side, or whose target is not a
            valid ROS 2 topic name (rclpy's ``validate_full_topic_name``).
    """
    from rclpy.exceptions import InvalidTopicNameException
    from rclpy.validate_full_topic_name import validate_full_topic_name

    out: dict[str, str] = {}
    for item in items:
        src, sep, dst = item.partition(':=')
        if not sep or not src.strip() or not dst.strip():
            raise PlaybackError(f'--remap expects FROM:=TO, got {item!r}')
        target = normalise_topic(dst)
        try:
            validate_full_topic_name(target)
        except InvalidTopicNameException:
            raise PlaybackError(f'--remap {item!r}: {target!r} is not a valid ROS 2 topic name '
                                f'(letters, digits, _ and /, not starting with a digit)'
                                ) from None
        out[normalise_topic(src)] = target
    return out


@dataclass(frozen=True)
class TopicPlan:
    """How one recorded topic is published.

    Attributes:
        bag_topic: Topic name in the bag.
        topic: Name it is published on (after ``--remap``).
        msgtype: ROS 2 type name, ``pkg/msg/Name``.
        count: Messages of this topic in the bag.
        reliable: Publish RELIABLE (every recorded offer was reliable) or BEST_EFFORT.
        transient_local: Publish TRANSIENT_LOCAL (every recorded offer was, or ROS 1 latched).
    """

    bag_topic: str
    topic: str
    msgtype: str
    count: int
    reliable: bool
    transient_local: bool


@dataclass(frozen=True)
class BagMessage:
    """One message to publish.

    Attributes:
        log_time: Bag log time, ns.
        index: Index of its topic in :attr:`BagSource.plans`.
        data: Serialized CDR with its encapsulation header.
    """

    log_time: int
    index: int
    data: bytes


def _layout_mismatch(have: Any, ref: Any, name: str, seen: set[str]) -> str | None:
    """Why type ``name`` in store ``have`` is not laid out as in ``ref``; ``None`` if it is.

    Types that ``ref`` does not know are not checked (custom types: trust the name).
    """
    from rosbags.interfaces import Nodetype

    if name in seen:
        return None
    seen.add(name)
    if name not in ref.fielddefs:
        return None
    if name not in have.fielddefs:
        return f'{name} has no definition in the bag'
    fields_have, fields_ref = have.fielddefs[name][1], ref.fielddefs[name][1]
    names_have, names_ref = [f[0] for f in fields_have], [f[0] for f in fields_ref]
    if names_have != names_ref:
        return f'{name} has fields {names_have}, the installed type {names_ref}'

    def same(a: Any, b: Any) -> str | None:
        if a[0] != b[0]:
            return 'a different kind of field'
        if a[0] == Nodetype.BASE:
            return None if a[1] == b[1] else f'{a[1][0]} instead of {b[1][0]}'
        if a[0] == Nodetype.NAME:
            if a[1] != b[1]:
                return f'{a[1]} instead of {b[1]}'
            return _layout_mismatch(have, ref, a[1], seen)
        if a[1][1] != b[1][1]:
            return f'length {a[1][1]} instead of {b[1][1]}'
        return same(a[1][0], b[1][0])

    for (field, a), (_, b) in zip(fields_have, fields_ref, strict=True):
        why = same(a, b)
        if why is not None:
            return f'{name}.{field}: {why}'
    return None


def _qos(connections: Sequence[Connection]) -> tuple[bool, bool]:
    """(reliable, transient_local) compatible with every recorded offer (ros2 bag play's rule).

    RELIABLE only if every offer was reliable, TRANSIENT_LOCAL only if every offer was; ROS 1
    connections are reliable (TCPROS) and transient-local when latched.
    """
    from rosbags.interfaces import (
        ConnectionExtRosbag1,
        QosDurability,
        QosReliability,
    )

    reliable, latched = [], []
    for c in connections:
        if isinstance(c.ext, ConnectionExtRosbag1):
            reliable.append(True)
            latched.append(bool(c.ext.latching))
            continue
        for q in c.ext.offered_qos_profiles:
            reliable.append(q.reliability != QosReliability.BEST_EFFORT)
            latched.append(q.durability == QosDurability.TRANSIENT_LOCAL)
    return all(reliable), bool(latched) and all(latched)


class BagSource:
    """An open bag: what will be published, and its messages in log-time order.

    Args:
        path: A ROS 2 bag folder (sqlite3 or MCAP), a ROS 2 ``.mcap``/``.db3`` file's folder, or
            a ROS 1 ``.bag`` file.
        topics: Bag topics to publish (default: all that can be).
        remap: Bag topic -> published topic, normalised names (see :func:`parse_remaps`).

    Attributes:
        path: The bag, as given.
        plans: One :class:`TopicPlan` per published topic.
        skipped: ``(bag topic, reason)`` of each topic that cannot be published.
        start_time: First log time in the bag, ns.
        end_time: Last log time in the bag, ns.

    Raises:
        PlaybackError: If the bag is missing or unreadable, a requested topic is not in it, or
            nothing in it can be published.
    """

    def __init__(self, path: str | Path, *, topics: Sequence[str] | None = None,
                 remap: Mapping[str, str] | None = None) -> None:
        from rosbags.highlevel import AnyReader, AnyReaderError
        from rosbags.typesys import Stores, get_typestore

        path = Path(path)
        self.path = path
        if not path.exists():
            raise PlaybackError(f'{path}: no such bag')
        self._jazzy = get_typestore(Stores.ROS2_JAZZY)
        self._reader: AnyReader = AnyReader([path], default_typestore=self._jazzy)
        try:
            self._reader.open()
        except AnyReaderError as exc:
            raise PlaybackError(f'{path}: cannot read the bag ({exc})') from None
        try:
            self._ros1 = not self._reader.is2
            self._store = self._conversion_store() if self._ros1 else self._reader.typestore
            by_topic: dict[str, list[Connection]] = {}
            for c in self._reader.connections:
                by_topic.setdefault(normalise_topic(c.topic), []).append(c)
            wanted = None if topics is None else [normalise_topic(t) for t in topics]
            missing = sorted(set(wanted or ()) - set(by_topic))
            if missing:
                raise PlaybackError(f'{path}: no topic {missing[0]} in the bag (it has: '
                                    f'{", ".join(sorted(by_topic))})')
            remap = dict(remap or {})
            self.plans: list[TopicPlan] = []
            self.skipped: list[tuple[str, str]] = []
            self._index: dict[int, int] = {}
            for topic in sorted(by_topic):
                if wanted is not None and topic not in wanted:
                    continue
                conns = by_topic[topic]
                why = self._why_not(conns)
                if why is not None:
                    self.skipped.append((topic, why))
                    continue
                reliable, latched = _qos(conns)
                self.plans.append(TopicPlan(topic, remap.get(topic, topic), conns[0].msgtype,
                                            sum(c.msgcount for c in conns), reliable, latched))
                for c in conns:
                    self._index[c.id] = len(self.plans) - 1
            if not self.plans:
                reasons = '; '.join(f'{t}: {w}' for t, w in self.skipped) or 'no messages'
                raise PlaybackError(f'{path}: nothing to publish ({reasons})')
            self._connections = [c for c in self._reader.connections if c.id in self._index]
            self.start_time: int = self._reader.start_time
            self.end_time: int = self._reader.end_time
        except BaseException:
            self._reader.close()
            raise

    def _conversion_store(self) -> Any:
        """The bag's types with the ROS 2 ``std_msgs/msg/Header`` (target of ROS 1 -> CDR)."""
        from rosbags.typesys import Stores, get_typestore

        defs = dict(self._reader.typestore.fielddefs)
        header = 'std_msgs/msg/Header'
        if header in defs:
            defs[header] = self._jazzy.fielddefs[header]
        store = get_typestore(Stores.EMPTY)
        store.register(defs)
        return store

    def _why_not(self, conns: Sequence[Connection]) -> str | None:
        types = {c.msgtype for c in conns}
        if len(types) != 1:
            return f'recorded with several types ({", ".join(sorted(types))})'
        (msgtype,) = types
        formats = {getattr(c.ext, 'serialization_format', 'cdr') for c in conns}
        if formats != {'cdr'}:
            return f'serialization {", ".join(sorted(formats))} is not CDR'
        why = _layout_mismatch(self._store, self._jazzy, msgtype, set())
        if why is not None:
            return f'recorded {msgtype} differs from the installed one ({why})'
        return None

    @property
    def duration(self) -> float:
        """Span of the bag's log times, s."""
        return (self.end_time - self.start_time) * 1e-9

    def messages(self, start_ns: int | None = None) -> Iterator[BagMessage]:
        """The selected messages from log time ``start_ns`` (ns, default: the start), in order.

        A damaged bag ends the iteration with ``PlaybackError``, never with a traceback nor
        silently: a chunk that fails its CRC, a record whose length overruns its chunk (rosbags
        raises, or skips the rest of the chunk), and a playback from the start that yields
        fewer messages than the bag's index lists (issue 12 item 12).

        Raises:
            PlaybackError: If the bag cannot be read to its end, or a ROS 1 message cannot be
                converted to CDR.
        """
        from rosbags.serde import SerdeError

        from tank_slosh_ros.bag.reader import read_errors

        n = 0
        messages = self._reader.messages(self._connections, start=start_ns)
        while True:
            try:
                conn, stamp, raw = next(messages)
            except StopIteration:
                break
            except (*read_errors(), OverflowError) as exc:
                raise PlaybackError(f'{self.path}: cannot read the bag after {n} messages '
                                    f'({type(exc).__name__}: {exc})') from None
            if self._ros1:
                try:
                    data = bytes(self._store.ros1_to_cdr(raw, conn.msgtype))
                except SerdeError as exc:
                    raise PlaybackError(f'{conn.topic}: cannot convert a {conn.msgtype} '
                                        f'message at {stamp} ns to CDR ({exc})') from None
            else:
                data = bytes(raw)
            n += 1
            yield BagMessage(stamp, self._index[conn.id], data)
        listed = sum(plan.count for plan in self.plans)
        if (start_ns is None or start_ns <= self.start_time) and n < listed:
            raise PlaybackError(f'{self.path}: damaged: {n} of the {listed} messages its '
                                f'index lists could be read')

    def close(self) -> None:
        """Close the bag."""
        if self._reader.stack is not None:
            self._reader.close()

    def __enter__(self) -> BagSource:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
