"""Read a bag's estimator inputs: ROS 2 (sqlite3, MCAP, with or without definitions) or ROS 1.

``rosbags.highlevel.AnyReader`` opens every kind; types come from the definitions the bag
carries, and the chosen type store fills in what it lacks (old sqlite3 bags carry none), one
store per set of definitions in a process (``typestore.bag_typestore``).  The
input topics (``topics.InputTopics``) are checked against their expected types; the IMU
topic must be present, steering, speed and fill may be missing (the estimator then runs
IMU-only or on the configured fill).

Stamps: messages with a header are ordered by ``header.stamp``; headerless ones
(``std_msgs/Float64`` steering, ``Float64MultiArray`` fill) by their log time, the only time
they have.  AnyReader yields log (receive) order, so ``InputBag.events`` sorts.

Decoding: the inputs of the standard layouts (``cdr``) are decoded a block at a time, the
messages of one topic and one length as rows of one array: an indexed MCAP bag a chunk at a
time (``mcap_chunks``), any other bag ``BATCH`` messages at a time (``_batches``: a 600 s
sqlite3 drive's reading took 0.66 s instead of 1.31 s, its whole replay 0.90 x the time).
"""

from __future__ import annotations

import functools
import itertools
import math
import sqlite3
import struct
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple, Protocol

import numpy as np
from rosbags.highlevel import AnyReader
from rosbags.interfaces import MessageDefinitionFormat

from tank_slosh_ros.bag import mcap_chunks, topics
from tank_slosh_ros.bag.typestore import BagError, bag_typestore
from tank_slosh_ros.estimator.types import ImuSample

if TYPE_CHECKING:
    from collections.abc import Mapping

    from rosbags.interfaces import Connection
    from rosbags.typesys.store import Typestore

    from tank_slosh_ros.bag.mcap_chunks import Chunk, IndexedMcap

__all__ = ['BAG_SUFFIXES', 'Copy', 'Event', 'InputBag', 'bag_name', 'check_bag_path',
           'find_bags', 'is_bag',
           'read_errors']

BAG_SUFFIXES = ('.bag', '.mcap', '.db3')

# Event kinds, in the order they are applied at equal stamps: the inputs before the IMU
# sample, so that a sample sees every input stamped with or before it.
FILL, STEERING, SPEED, IMU = 0, 1, 2, 3


class Event(NamedTuple):
    """One estimator input (a named tuple: cheap to make by the thousand).

    Events compare as tuples: by stamp, then kind (the inputs before the IMU sample at equal
    stamps), then log order; ``seq`` is unique, so the fields after it never decide.

    Attributes:
        stamp: Header stamp (log time for headerless messages), s.
        kind: ``FILL``, ``STEERING``, ``SPEED`` or ``IMU``.
        seq: Position in the bag's log order (ties).
        value: ``ImuSample``, road-wheel angle (rad), speed (m/s) or fills.
        log_ns: Log time, ns.
        stamp_ns: The stamp exactly, ns.
    """

    stamp: float
    kind: int
    seq: int
    value: Any
    log_ns: int
    stamp_ns: int


class Copy(Protocol):
    """What takes every message of a bag as ``InputBag.events`` reads it (a result bag)."""

    def message(self, conn: Connection, log_ns: int, raw: bytes) -> None:
        """One message: its connection, log time (ns) and serialised data."""

    def chunk(self, chunk: Chunk, connections: Mapping[int, Connection]) -> None:
        """One chunk of an indexed MCAP bag, with the connection of each channel id."""


def read_errors() -> tuple[type[BaseException], ...]:
    """Exceptions that mean a bag is unreadable (corrupt, truncated, undecodable)."""
    from rosbags.highlevel import AnyReaderError
    from rosbags.rosbag1 import ReaderError as Reader1Error
    from rosbags.rosbag2 import ReaderError as Reader2Error
    from rosbags.serde import SerdeError
    from rosbags.typesys import TypesysError

    return (AnyReaderError, Reader1Error, Reader2Error, SerdeError, TypesysError,
            sqlite3.Error, struct.error, EOFError, UnicodeDecodeError, IndexError, KeyError,
            ValueError, AssertionError)


class _Reader(AnyReader):
    """``AnyReader`` whose type store comes from ``typestore.bag_typestore`` (shared).

    ``_open`` is the hook ``AnyReader.open`` calls (rosbags 0.11.9): its readers are entered
    and its connections gathered as there; only the store is taken from the cache instead of
    being built anew.  The store must not be registered into (it is shared).
    """

    def _open(self) -> None:
        assert self.stack
        for reader in self.readers:
            self.stack.enter_context(reader)
        connections = [c for reader in self.readers for c in reader.connections]
        definitions = tuple((c.msgtype, c.msgdef.format.name, c.msgdef.data, c.digest)
                            for c in connections
                            if c.msgdef.format != MessageDefinitionFormat.NONE)
        self.typestore = bag_typestore(definitions, frozenset(c.msgtype for c in connections),
                                       ros2=self.is2, default=self.default_typestore)
        self.connections = connections


@functools.lru_cache(maxsize=64)
def _jazzy_layout(store: Typestore, msgtype: str) -> bool:
    """Whether ``msgtype`` of ``store`` hashes (RIHS01) as ROS 2 Jazzy's ``msgtype`` does.

    Once per store and type: the bags of a fleet share their stores (``bag_typestore``,
    never registered into), and the hashes cost ~1 ms a type.
    """
    from tank_slosh_ros.bag.typestore import shared_typestore

    try:
        return store.hash_rihs01(msgtype) == shared_typestore().hash_rihs01(msgtype)
    except read_errors():
        return False


def is_bag(path: Path) -> bool:
    """Whether ``path`` is a bag: a rosbag2 folder or a ``.bag``/``.mcap``/``.db3`` file."""
    if path.is_dir():
        return (path / 'metadata.yaml').is_file()
    return path.suffix in BAG_SUFFIXES and path.is_file()


def check_bag_path(path: Path) -> None:
    """Raise ``BagError`` unless ``path`` exists and is a bag (``is_bag``).

    The checks that need no reader, made before anything is built for the bag.
    """
    if not path.exists():
        raise BagError(f'{path}: no such bag')
    if not is_bag(path):
        raise BagError(f'{path}: not a bag (a rosbag2 folder with metadata.yaml, or a '
                       f'{"/".join(BAG_SUFFIXES)} file)')


def bag_name(path: Path) -> str:
    """Output name of a bag: its folder name, or its file name without the suffix."""
    return path.name if path.is_dir() else path.stem


def find_bags(paths: Sequence[str | Path]) -> list[Path]:
    """The bags named by ``paths``: bags themselves, or folders holding bags (one level).

    A path that does not exist, or a folder that holds no bag, is kept as it is: opening it
    fails for that bag alone with one line (``InputBag``), and a fleet goes on with the others
    (issue 12 item 11: one such path used to abort the whole run).
    """
    found: list[Path] = []
    for item in map(Path, paths):
        if not item.exists() or is_bag(item) or not item.is_dir():
            found.append(item)
            continue
        children = sorted(p for p in item.iterdir()
                          if not p.name.startswith('.') and (is_bag(p) or _looks_like_bag(p)))
        found.extend(children or [item])
    return found


def _looks_like_bag(path: Path) -> bool:
    # A rosbag2 folder whose metadata.yaml is missing or broken is still reported (as bad).
    return path.is_dir() and any(p.suffix in ('.mcap', '.db3') for p in path.iterdir())


def _stamp_ns(header: Any) -> int:
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


class InputBag:
    """An open bag with its input topics checked.

    Args:
        path: Bag folder or file.
        typestore: Types for bags without definitions (``typestore.load_typestore``).
        inputs: Which topics feed the estimator.

    Raises:
        BagError: Unreadable bag, no IMU topic, a topic of the wrong type, a type without a
            definition.

    Use as a context manager.
    """

    def __init__(self, path: str | Path, *, typestore: Typestore,
                 inputs: topics.InputTopics) -> None:
        self.path = Path(path)
        self.inputs = inputs
        self._default = typestore
        self._reader: Any = None
        self._cdr_store: Typestore | None = None
        self.roles: dict[int, str] = {}      # connection id -> role
        self.counts: dict[str, int] = {}
        self.topics: dict[str, str] = {}     # topic -> type
        self.missing: list[str] = []

    def __enter__(self) -> InputBag:
        check_bag_path(self.path)
        try:
            reader = _Reader([self.path], default_typestore=self._default)
            reader.open()
        except read_errors() as exc:
            raise BagError(f'cannot open: {_text(exc)}') from None
        self._reader = reader
        try:
            self._select()
        except BaseException:
            reader.close()
            raise
        return self

    def __exit__(self, *exc: object) -> None:
        if self._reader is not None and self._reader.stack is not None:
            self._reader.close()

    @property
    def ros1(self) -> bool:
        """Whether this is a ROS 1 bag (messages in ROS 1 serialisation)."""
        return not self._reader.is2

    @property
    def typestore(self) -> Typestore:
        """Types of this bag (its own definitions, completed from the default store)."""
        return self._reader.typestore

    @property
    def connections(self) -> list[Connection]:
        """All connections of the bag."""
        return list(self._reader.connections)

    def _select(self) -> None:
        by_topic: dict[str, list] = {}
        for conn in self._reader.connections:
            by_topic.setdefault(conn.topic, []).append(conn)
            self.topics[conn.topic] = conn.msgtype
        wanted = {'imu': self.inputs.imu, 'steering': self.inputs.steering,
                  'speed': self.inputs.speed, 'fill': self.inputs.fill}
        expected = self.inputs.expected_types()
        known = self._reader.typestore.fielddefs
        for role, topic in wanted.items():
            conns = by_topic.get(topic) or by_topic.get(_toggle_slash(topic)) or []
            if not conns:
                if role == 'imu':
                    listing = ', '.join(f'{t} ({m})' for t, m in sorted(self.topics.items()))
                    raise BagError(f'no IMU topic {topic} (topics: {listing or "none"}; '
                                   f'choose one with --topic-imu)')
                self.missing.append(role)
                continue
            for conn in conns:
                if conn.msgtype != expected[role]:
                    raise BagError(f'topic {conn.topic} has type {conn.msgtype}, expected '
                                   f'{expected[role]} for {role}')
                if conn.msgtype not in known:
                    raise BagError(f'no definition of {conn.msgtype} (topic {conn.topic}); '
                                   f'give --typestore or --msg-dir')
                self.roles[conn.id] = role
            self.counts[role] = sum(c.msgcount for c in conns)
        if not self.counts.get('imu'):
            raise BagError(f'no messages on the IMU topic {wanted["imu"]}')

    def events(self, copy: Copy | None = None) -> tuple[list[Event], dict[str, int]]:
        """The decoded inputs in stamp order, and counts of unusable inputs per role.

        One pass over the bag.  A message whose values cannot be used (a non-finite angle,
        a missing joint) is counted and skipped, as the node does; a message that cannot be
        deserialised at all is an error of the bag.

        Args:
            copy: Given every message of the bag (to copy it into a result bag): an indexed
                MCAP bag a chunk at a time (``mcap_chunks``), any other in log order one
                message at a time (a batch of them before it is decoded); ``None`` reads only
                the inputs.

        Raises:
            BagError: The bag is corrupt, truncated or a message undecodable.
        """
        out: list[Event] = []
        bad = {'imu': 0, 'steering': 0, 'speed': 0, 'fill': 0}
        decoders = self._decoders()
        decode = {cid: decoders[role] for cid, role in self.roles.items()}
        roles = self.roles
        seq = 0
        append = out.append
        try:
            indexed = mcap_chunks.indexed_mcap(self._reader)
            if indexed is not None:
                source: Any = self._chunk_inputs(indexed, copy)
                copy = None
            else:
                conns = () if copy is not None else [c for c in self._reader.connections
                                                     if c.id in roles]
                readers = self._reader.readers    # one bag: its reader directly, not a merge
                source = (readers[0] if len(readers) == 1 else self._reader).messages(
                    connections=conns)
                blocks = self._block_readers()
                by_conn = {cid: blocks[role] for cid, role in roles.items() if role in blocks}
                if by_conn:
                    source = itertools.chain.from_iterable(_batches(source, by_conn, copy))
                    copy = None
            # One loop over the reader's own generator: a wrapping generator per message
            # costs more than the decoding of a Float64.  The reader's errors (corrupt or
            # truncated data) become BagError here; the decoders raise BagError themselves.
            for conn, ns, raw in source:
                if copy is not None:
                    copy.message(conn, ns, raw)
                fn = decode.get(conn.id)
                if fn is None:
                    continue
                event = fn(conn, raw, ns, seq)
                seq += 1
                if event is None:
                    bad[roles[conn.id]] += 1
                else:
                    append(event)
        except read_errors() as exc:
            raise BagError(f'cannot read: {_text(exc)}') from None
        out.sort()      # by stamp, kind, seq: Event's first fields (seq is unique)
        return out, bad

    def _chunk_inputs(self, indexed: IndexedMcap, copy: Copy | None
                      ) -> list[tuple[Connection, int, bytes | tuple]]:
        """The inputs of an indexed MCAP bag in rosbags' log order; each chunk to ``copy``.

        rosbags yields a chunk's messages sorted by log time (stably) and merges the chunks
        by ``(log time, chunk position in the file)``; the same key orders them here (when
        no chunk starts before an earlier one ends, as a recorder writes them, that is the
        chunks one after the other).  Inputs of the standard layouts come decoded a block
        of one chunk at a time (``_block_readers``) as tuples; the others as their
        serialised data.
        """
        conns = indexed.connections
        wanted = np.array([cid for cid, c in conns.items() if c.id in self.roles],
                          dtype=np.int64)
        readers = self._block_readers()
        by_channel = {cid: readers[self.roles[c.id]] for cid, c in conns.items()
                      if self.roles.get(c.id) in readers}
        blocks = []
        in_order, last, last_at = True, -1, -1
        for chunk in indexed.chunks():
            if copy is not None:
                copy.chunk(chunk, conns)
            at = np.flatnonzero(np.isin(chunk.channel, wanted))
            at = at[np.argsort(chunk.log_time[at], kind='stable')]
            if not len(at):
                continue
            times = chunk.log_time[at]
            in_order = in_order and times[0] >= last and chunk.file_offset > last_at
            last, last_at = max(last, int(times[-1])), chunk.file_offset
            channel = chunk.channel[at]
            payload: list = [None] * len(at)
            for cid in set(channel.tolist()) & by_channel.keys():
                mine = np.flatnonzero(channel == cid)
                for k, item in zip(mine.tolist(), _decoded(chunk, at[mine], by_channel[cid]),
                                   strict=True):
                    payload[k] = item
            data = chunk.data
            blocks.append((chunk.file_offset, times.tolist(), channel.tolist(),
                           [data(i) if p is None else p
                            for i, p in zip(at.tolist(), payload, strict=True)]))
        if in_order:
            return [(conns[cid], ns, raw) for _, times, channel, items in blocks
                    for ns, cid, raw in zip(times, channel, items, strict=True)]
        found = [(ns, where, rank, conns[cid], raw) for where, times, channel, items in blocks
                 for rank, (ns, cid, raw) in enumerate(zip(times, channel, items, strict=True))]
        found.sort()    # by log time, chunk, rank (unique): the tuples' first fields
        return [(conn, ns, raw) for ns, _, _, conn, raw in found]

    def _block_readers(self) -> dict[str, Callable[[np.ndarray], list[tuple] | None]]:
        """Per role whose type has the standard layout here: a block decoder for ``_decoded``.

        Each takes ``(n, size)`` uint8 rows and gives one tuple a row or ``None``: the IMU's
        ``(stamp ns, ImuSample)``, the odometry's ``(stamp ns, speed m/s)``, a Float64
        steering angle's ``(data,)`` (in the bag's units), exactly the per-message decoders'
        values (``cdr``).
        """
        from tank_slosh_ros.bag import cdr

        types = self.inputs.expected_types()
        readers: dict[str, Callable[[np.ndarray], list[tuple] | None]] = {}
        if self.has_standard_layout(types['imu']):
            readers['imu'] = _imu_block
        if self.inputs.steering_message == 'float64' \
                and self.has_standard_layout(types['steering']):
            readers['steering'] = lambda rows: _tuples(cdr.read_float64_block(rows))
        if self.inputs.speed_message == 'odometry' and self.has_standard_layout(types['speed']):
            readers['speed'] = lambda rows: _tuples(cdr.read_odometry_speed_block(rows))
        return readers

    def has_standard_layout(self, msgtype: str) -> bool:
        """Whether ``cdr``'s fixed layouts read ``msgtype`` of this bag (ROS 2, Jazzy's type).

        The bag's definition of the type (with its nested types) must hash (RIHS01) as
        ROS 2 Jazzy's does (``_jazzy_layout``).
        """
        return not self.ros1 and _jazzy_layout(self.typestore, msgtype)

    def _decoders(self) -> dict[str, Callable[[Connection, bytes, int, int], Event | None]]:
        """Per role: ``(connection, raw, log ns, seq) -> Event`` (``None``: unusable).

        Each reads the raw CDR through ``cdr`` where the type has the standard layout and
        falls back to rosbags' deserialiser otherwise (ROS 1, a custom definition, or a
        message the fixed layout does not take, for which rosbags gives the error).
        """
        from tank_slosh_ros.bag import cdr

        inputs = self.inputs
        ratio = inputs.steering_ratio
        types = inputs.expected_types()
        fast = {role: self.has_standard_layout(types[role])
                for role in ('imu', 'steering', 'speed')}
        decode = self.decode

        def imu(conn, raw, ns, seq):
            if type(raw) is tuple:          # (stamp ns, ImuSample): decoded already
                stamp, sample = raw
                return Event(sample.stamp, IMU, seq, sample, ns, stamp)
            fields = cdr.read_imu(raw) if fast['imu'] else None
            if fields is not None:
                stamp, frame, v = fields
                return Event(stamp * 1e-9, IMU, seq, _imu_sample(stamp, frame, v), ns, stamp)
            msg = decode(conn, raw)
            q, w, a = msg.orientation, msg.angular_velocity, msg.linear_acceleration
            stamp = _stamp_ns(msg.header)
            sample = ImuSample(stamp=stamp * 1e-9, frame_id=msg.header.frame_id,
                               orientation=(q.x, q.y, q.z, q.w),
                               orientation_covariance=tuple(msg.orientation_covariance.tolist()),
                               angular_velocity=(w.x, w.y, w.z),
                               linear_acceleration=(a.x, a.y, a.z))
            return Event(sample.stamp, IMU, seq, sample, ns, stamp)

        def steering_float(conn, raw, ns, seq):
            if type(raw) is tuple:          # (data,): decoded already
                value = raw[0]
            else:
                value = cdr.read_float64(raw) if fast['steering'] else None
            if value is None:
                value = decode(conn, raw).data
            if not math.isfinite(value):
                return None
            return Event(ns * 1e-9, STEERING, seq, value / ratio, ns, ns)

        def steering_joint(conn, raw, ns, seq):
            msg = decode(conn, raw)
            names = list(msg.name)
            if inputs.steering_joint not in names:
                return None
            i = names.index(inputs.steering_joint)
            if i >= len(msg.position) or not math.isfinite(msg.position[i]):
                return None
            stamp = _stamp_ns(msg.header)
            return Event(stamp * 1e-9, STEERING, seq, float(msg.position[i]) / ratio, ns,
                         stamp)

        odometry = inputs.speed_message == 'odometry'
        read_speed = cdr.read_odometry_speed if odometry else cdr.read_twist_stamped_speed

        def speed(conn, raw, ns, seq):
            if type(raw) is tuple:          # (stamp ns, speed): decoded already
                fields = raw
            else:
                fields = read_speed(raw) if fast['speed'] else None
            if fields is None:
                msg = decode(conn, raw)
                twist = msg.twist.twist if odometry else msg.twist
                fields = _stamp_ns(msg.header), twist.linear.x
            stamp, v = fields
            return Event(stamp * 1e-9, SPEED, seq, v, ns, stamp) if math.isfinite(v) else None

        def fill(conn, raw, ns, seq):
            fills = [float(v) for v in decode(conn, raw).data]
            if not fills or not all(math.isfinite(v) for v in fills):
                return None
            return Event(ns * 1e-9, FILL, seq, fills, ns, ns)

        return {'imu': imu,
                'steering': steering_float if inputs.steering_message == 'float64'
                else steering_joint,
                'speed': speed, 'fill': fill}

    def decode(self, conn: Connection, raw: bytes) -> Any:
        """Deserialise one message of this bag.

        Raises:
            BagError: The message cannot be decoded.
        """
        try:
            return self._reader.deserialize(raw, conn.msgtype)
        except read_errors() as exc:
            raise BagError(f'cannot decode a {conn.msgtype} on {conn.topic}: '
                           f'{_text(exc)}') from None

    @property
    def cdr_typestore(self) -> Typestore:
        """The ROS 2 types that ROS 1 messages are converted to (ROS 2 Jazzy's)."""
        if self._cdr_store is None:
            from tank_slosh_ros.bag.typestore import shared_typestore

            self._cdr_store = shared_typestore()
        return self._cdr_store

    def convertible(self, msgtype: str) -> bool:
        """Whether messages of ``msgtype`` can go into a ROS 2 (CDR) bag."""
        return not self.ros1 or msgtype in self.cdr_typestore.fielddefs

    def to_cdr(self, conn: Connection, raw: bytes) -> bytes:
        """A message as CDR, for a ROS 2 result bag.

        ROS 1 messages are converted to the ROS 2 type of the same name (ROS 1's
        ``Header.seq`` dropped), so only types that ROS 2 Jazzy knows are convertible.
        """
        if not self.ros1:
            return raw
        try:
            return bytes(self.cdr_typestore.ros1_to_cdr(raw, conn.msgtype))
        except read_errors() as exc:
            raise BagError(f'cannot convert a {conn.msgtype} on {conn.topic} to CDR: '
                           f'{_text(exc)}') from None


def _decoded(chunk: Chunk, at: np.ndarray, read: Callable[[np.ndarray], list[tuple] | None]
             ) -> list[bytes | tuple]:
    """The messages ``at`` of ``chunk``, each block of one length decoded by ``read``.

    A block ``read`` declines stays serialised (decoded one by one).
    """
    start = (chunk.offset[at] + mcap_chunks.DATA_OFFSET).tolist()
    end = (chunk.offset[at] + chunk.size[at]).tolist()
    body = chunk.body
    raws = [body[a:b] for a, b in zip(start, end, strict=True)]    # each as chunk.data gives
    return [raw if item is None else item
            for raw, item in zip(raws, _decoded_rows(raws, read), strict=True)]


BATCH = 4096
"""Messages of a bag without MCAP chunks (sqlite3, a non-indexed MCAP) decoded as one batch."""


def _batches(source: Iterable[tuple[Connection, int, bytes]],
             by_conn: Mapping[int, Callable[[np.ndarray], list[tuple] | None]],
             copy: Copy | None) -> Iterator[list[tuple[Connection, int, bytes | tuple]]]:
    """``source``'s messages in order, ``BATCH`` at a time, the inputs of ``by_conn`` decoded.

    As ``InputBag._chunk_inputs`` does for a chunk: each batch goes to ``copy`` message by
    message first; then the messages of each connection in ``by_conn`` are decoded a block of
    one length at a time by its block decoder (``_decoded_rows``), the others stay serialised.
    """
    while batch := list(itertools.islice(source, BATCH)):
        if copy is not None:
            for conn, ns, raw in batch:
                copy.message(conn, ns, raw)
        mine: dict[int, list[int]] = {}
        for k, (conn, _, _) in enumerate(batch):
            if conn.id in by_conn:
                mine.setdefault(conn.id, []).append(k)
        for cid, at in mine.items():
            items = _decoded_rows([batch[k][2] for k in at], by_conn[cid])
            for k, item in zip(at, items, strict=True):
                if item is not None:
                    conn, ns, _ = batch[k]
                    batch[k] = (conn, ns, item)
        yield batch


def _decoded_rows(raws: Sequence[bytes], read: Callable[[np.ndarray], list[tuple] | None]
                  ) -> list[tuple | None]:
    """``raws`` decoded by ``read`` a block of one length at a time (``None``: declined)."""
    out: list[tuple | None] = [None] * len(raws)
    lengths = np.fromiter(map(len, raws), dtype=np.int64, count=len(raws))
    for size in np.unique(lengths).tolist():
        rows = np.flatnonzero(lengths == size).tolist()
        # One slice a message joined: 4-5 times as fast as numpy's gather by an index array.
        block = b''.join([raws[k] for k in rows])
        items = read(np.frombuffer(block, dtype=np.uint8).reshape(len(rows), size))
        if items is not None:
            for k, item in zip(rows, items, strict=True):
                out[k] = item
    return out


def _tuples(block: np.ndarray | tuple[np.ndarray, ...] | None) -> list[tuple] | None:
    """Rows of a block decoder's columns as tuples of Python numbers (``None`` passed on)."""
    if block is None:
        return None
    columns = (block,) if isinstance(block, np.ndarray) else block
    return list(zip(*(c.tolist() for c in columns), strict=True))


def _imu_block(rows: np.ndarray) -> list[tuple[int, ImuSample]] | None:
    """``(stamp ns, ImuSample)`` of each IMU message row, as ``_imu_sample`` gives them."""
    from tank_slosh_ros.bag import cdr

    block = cdr.read_imu_block(rows)
    if block is None:
        return None
    stamps, frame, values = block
    # A field of every sample at a time: only the 19 doubles used become floats.
    samples = map(ImuSample, (stamps * 1e-9).tolist(), itertools.repeat(frame),
                  *(map(tuple, values[:, s].tolist()) for s in _IMU_FIELDS))
    return list(zip(stamps.tolist(), samples, strict=True))


_IMU_FIELDS = (slice(0, 4), slice(4, 13), slice(13, 16), slice(25, 28))
"""Where ``ImuSample``'s orientation, its covariance, the rate and the specific force are
in ``cdr.read_imu``'s 37 doubles (message order; the rate's and the specific force's
covariances are not used)."""


def _imu_sample(stamp_ns: int, frame: str, v: Sequence[float]) -> ImuSample:
    """The sample of ``cdr.read_imu``'s stamp (ns), frame and 37 doubles (in message order)."""
    return ImuSample(stamp_ns * 1e-9, frame, *(tuple(v[s]) for s in _IMU_FIELDS))


def _toggle_slash(topic: str) -> str:
    return topic[1:] if topic.startswith('/') else f'/{topic}'


def _text(exc: BaseException) -> str:
    text = ' '.join(str(a) for a in exc.args) if exc.args else ''
    return f'{type(exc).__name__}: {text}' if text else type(exc).__name__
