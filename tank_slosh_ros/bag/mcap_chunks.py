"""The chunks of an indexed MCAP file, with their messages located by the message indexes.

A replay copies every message of the input bag into the result bag and decodes only the
estimator's few topics.  Message by message through ``rosbags`` that is a Python loop over
every record of the bag (39,000 for 30 s of a synthetic drive, of which 9,000 are inputs);
here one chunk at a time is decompressed, its message records are found from its "Message
Index" records with numpy, and checked all at once: the result bag takes the chunk's records
as a block (``mcap.ResultWriter.copy_chunk``) and only the inputs are sliced out one by one.

MCAP specification (https://mcap.dev/spec): a "Chunk" (op ``0x06``: message start and end
time, uncompressed size, CRC-32 of the uncompressed records, compression, compressed
records) holds records back to back; a "Message" (``0x05``) is op ``uint8``, record length
``uint64``, channel id ``uint16``, sequence ``uint32``, log time and publish time ``uint64``,
then the data; each chunk is followed by one "Message Index" (``0x07``: channel id, then
``(log time, offset in the uncompressed chunk)`` pairs) per channel it holds, and the
summary's "Chunk Index" (``0x08``) records point at both.  The summary is read with
Foxglove's ``mcap`` library (``SeekingReader.get_summary``, its public API), the chunks'
compression undone with ``zstandard`` and ``lz4``; no private part of ``rosbags`` is used.

Applies to a ROS 2 bag of one MCAP file with a summary, not compressed per message or as a
whole file (``indexed_mcap`` says ``None`` otherwise, and the bag is read message by message
through ``rosbags``).
"""

from __future__ import annotations

import struct
from binascii import crc32
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from tank_slosh_ros.bag.typestore import BagError

if TYPE_CHECKING:
    from mcap.records import ChunkIndex
    from rosbags.interfaces import Connection

__all__ = ['Chunk', 'IndexedMcap', 'indexed_mcap', 'message_records']

_MESSAGE_OP = 0x05
_INDEX_OP = 0x07
_HEAD = 1 + 8                  # op and record length
_FIELDS = 2 + 4 + 8 + 8        # channel, sequence, log time, publish time
_CHUNK_FIXED = 8 + 8 + 8 + 4   # start, end, uncompressed size, CRC before the compression
DATA_OFFSET = _HEAD + _FIELDS
"""Where a message's data starts in its record, bytes."""
_U32 = struct.Struct('<I')
_U64 = struct.Struct('<Q')
_INDEX_HEAD = struct.Struct('<BQHI')   # op, record length, channel, entries length
_ENTRY = np.dtype([('log_time', '<u8'), ('offset', '<u8')])


@dataclass(frozen=True)
class Chunk:
    """The message records of one chunk, uncompressed, in record order (a block to write).

    Attributes:
        body: The chunk's records: exactly its message records, back to back (other records
            a writer put into the chunk, such as Schema and Channel, are left out).
        channel: ``(n,)`` uint16 channel id of each message record.
        log_time: ``(n,)`` uint64 log time, ns (the record's own).
        offset: ``(n,)`` int64 start of each record in ``body``, increasing.
        size: ``(n,)`` int64 bytes of each record (op and length included).
        file_offset: Where the chunk record starts in its file (ties in log order); 0 for
            records made here (``message_records``).
    """

    body: bytes
    channel: np.ndarray
    log_time: np.ndarray
    offset: np.ndarray
    size: np.ndarray
    file_offset: int

    def __len__(self) -> int:
        return len(self.channel)

    def data(self, i: int) -> bytes:
        """The serialised message of record ``i``."""
        start = int(self.offset[i]) + DATA_OFFSET
        return self.body[start:int(self.offset[i] + self.size[i])]

    def counts(self) -> dict[int, int]:
        """Messages per channel id, in the order of the channels' first records."""
        ids, first, n = np.unique(self.channel, return_index=True, return_counts=True)
        order = np.argsort(first, kind='stable')
        return {int(ids[k]): int(n[k]) for k in order}

    def back_to_back(self) -> bool:
        """Whether ``body`` is the message records and nothing else."""
        ends = self.offset + self.size
        return not len(self) or bool(self.offset[0] == 0 and ends[-1] == len(self.body)
                                     and np.array_equal(ends[:-1], self.offset[1:]))

    def with_channels(self, ids: Mapping[int, int]) -> Chunk:
        """The records of the channels in ``ids``, renumbered ``old id -> new id``.

        ``self`` if that changes nothing.
        """
        if not len(self):
            return self
        table = np.zeros(int(self.channel.max()) + 1, dtype=np.int64)
        known = np.zeros(len(table), dtype=bool)
        for old, new in ids.items():
            if old < len(table):
                table[old], known[old] = new, True
        keep = known[self.channel]
        channel = table[self.channel[keep]].astype(np.uint16)
        if keep.all() and np.array_equal(channel, self.channel) and self.back_to_back():
            return self
        if not keep.any():
            empty = np.zeros(0, dtype=np.int64)
            return Chunk(b'', channel, self.log_time[keep], empty, empty, self.file_offset)
        src, size = self.offset[keep], self.size[keep]
        # Joined a run of adjacent records at a time (typically the whole chunk but its
        # Schema and Channel records).
        run = np.flatnonzero(np.r_[True, src[1:] != src[:-1] + size[:-1]])
        ends = np.r_[run[1:], len(src)] - 1
        view = memoryview(self.body)
        body = bytearray(b''.join([view[a:b] for a, b in zip(
            src[run].tolist(), (src[ends] + size[ends]).tolist(), strict=True)]))
        offset = np.concatenate(([0], np.cumsum(size)[:-1])).astype(np.int64)
        patch = np.frombuffer(body, dtype=np.uint8)     # a view: writes go into body
        patch[offset + _HEAD] = channel & 0xFF
        patch[offset + _HEAD + 1] = channel >> 8
        return Chunk(bytes(body), channel, self.log_time[keep], offset, size,
                     self.file_offset)


def message_records(log_time: np.ndarray, messages: Sequence[tuple[int, np.ndarray]]
                    ) -> Chunk:
    """A chunk of fixed-size messages: row after row, one record per channel of ``messages``.

    Record ``(i, k)`` is a Message of channel ``messages[k][0]`` at ``log_time[i]`` (publish
    time the same, sequence 0: as rosbags' writer) with data ``messages[k][1][i]``.

    Args:
        log_time: ``(n,)`` log times, ns.
        messages: ``(channel id, (n, size_k) uint8 data)`` per channel.
    """
    n = len(log_time)
    fields: dict[str, list] = {'names': [], 'formats': []}
    for k, (_, data) in enumerate(messages):
        fields['names'] += [f'op{k}', f'len{k}', f'ch{k}', f'seq{k}', f'log{k}', f'pub{k}',
                            f'data{k}']
        fields['formats'] += ['u1', '<u8', '<u2', '<u4', '<u8', '<u8', ('u1', data.shape[1])]
    rows = np.zeros(n, dtype=np.dtype(fields))       # packed: no alignment padding
    for k, (cid, data) in enumerate(messages):
        rows[f'op{k}'] = _MESSAGE_OP
        rows[f'len{k}'] = _FIELDS + data.shape[1]
        rows[f'ch{k}'] = cid
        rows[f'log{k}'] = rows[f'pub{k}'] = log_time
        rows[f'data{k}'] = data
    sizes = np.array([_HEAD + _FIELDS + data.shape[1] for _, data in messages], dtype=np.int64)
    starts = np.concatenate(([0], np.cumsum(sizes)[:-1]))
    offset = (np.arange(n, dtype=np.int64)[:, None] * rows.dtype.itemsize + starts).ravel()
    return Chunk(rows.tobytes(), np.tile(np.array([c for c, _ in messages], dtype=np.uint16), n),
                 np.repeat(np.asarray(log_time, dtype=np.uint64), len(messages)), offset,
                 np.tile(sizes, n), 0)


def _gather(buf: np.ndarray, at: np.ndarray, dtype: str) -> np.ndarray:
    """The little-endian ``dtype`` values at byte offsets ``at`` of ``buf`` (unaligned)."""
    width = np.dtype(dtype).itemsize
    return buf[at[:, None] + np.arange(width)].copy().view(dtype).ravel()


class IndexedMcap:
    """The chunks of one MCAP file, located by its summary's chunk indexes, checked as read.

    Args:
        path: The MCAP file.
        chunk_indexes: Its summary's "Chunk Index" records (``mcap.records.ChunkIndex``), in
            file order.
        connections: The bag's connection (what ``rosbags`` yields) of each channel id.
    """

    def __init__(self, path: Path, chunk_indexes: Sequence[ChunkIndex],
                 connections: Mapping[int, Connection]) -> None:
        self.path = path
        self._chunk_indexes = sorted(chunk_indexes, key=lambda c: c.chunk_start_offset)
        self.connections = dict(connections)

    def chunks(self) -> Iterator[Chunk]:
        """Every chunk that holds records, in file order.

        Raises:
            BagError: A chunk or its message index is corrupt or truncated.
        """
        with self.path.open('rb') as bio:
            for info in self._chunk_indexes:
                if info.uncompressed_size:
                    yield _read(bio, info)


def _read(bio: Any, info: ChunkIndex) -> Chunk:
    """The message records of the chunk ``info`` points at in the open file ``bio``."""
    where = f'chunk at byte {info.chunk_start_offset}'
    bio.seek(info.chunk_start_offset)
    record = bio.read(info.chunk_length)
    bio.seek(info.chunk_start_offset + info.chunk_length)
    indexes = bio.read(info.message_index_length)
    if len(record) != info.chunk_length or len(indexes) != info.message_index_length:
        raise BagError(f'cannot read: {where} is truncated')
    kind = len(info.compression)
    start = _HEAD + _CHUNK_FIXED + 4 + kind + 8
    crc = _U32.unpack_from(record, _HEAD + 24)[0]
    compressed = record[start:start + info.compressed_size]
    if len(compressed) != info.compressed_size:
        raise BagError(f'cannot read: {where} is truncated')
    body = _decompress(compressed, info.compression, info.uncompressed_size, where)
    if crc and crc32(body) != crc:
        raise BagError(f'cannot read: {where} fails its CRC check')
    offsets = []
    for cid, at in info.message_index_offsets.items():
        pos = at - info.chunk_start_offset - info.chunk_length
        if pos < 0 or pos + _INDEX_HEAD.size > len(indexes):
            raise BagError(f'cannot read: message index of {where} is out of place')
        op, length, channel, n_bytes = _INDEX_HEAD.unpack_from(indexes, pos)
        if op != _INDEX_OP or channel != cid or n_bytes % 16 or length != 6 + n_bytes \
                or pos + _INDEX_HEAD.size + n_bytes > len(indexes):
            raise BagError(f'cannot read: message index of {where} is corrupt')
        entries = np.frombuffer(indexes, dtype=_ENTRY, count=n_bytes // 16,
                                offset=pos + _INDEX_HEAD.size)
        offsets.append(entries['offset'])
    offset = np.sort(np.concatenate(offsets)).astype(np.int64) if offsets \
        else np.zeros(0, dtype=np.int64)
    return _checked(body, offset, info.chunk_start_offset, where)


def _decompress(data: bytes, compression: str, size: int, where: str) -> bytes:
    """A chunk's records, uncompressed (MCAP's compressions: ``''``, ``'zstd'``, ``'lz4'``)."""
    try:
        if compression == '':
            body = data
        elif compression == 'zstd':
            import zstandard

            body = zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
        elif compression == 'lz4':
            import lz4.frame

            body = lz4.frame.decompress(data)
        else:
            raise BagError(f'cannot read: {where} has unknown compression {compression!r}')
    except BagError:
        raise
    except Exception as exc:      # lz4 and zstd raise their own types
        raise BagError(f'cannot read: {where} does not decompress ({exc})') from None
    if len(body) != size:
        raise BagError(f'cannot read: {where} is {len(body)} bytes, its index says {size}')
    return bytes(body)


def _checked(body: bytes, offset: np.ndarray, file_offset: int, where: str) -> Chunk:
    """The chunk's message records, each checked against ``body``.

    Those the message indexes point at (``offset``, sorted), and any message record among the
    others between them (a writer may index only some channels; rosbags, which scans the
    chunk, would read them too).  The other records (rosbags puts Schema and Channel records
    into the first chunk) are left out: the result bag writes its own.
    """
    buf = np.frombuffer(body, dtype=np.uint8)
    size = _record_sizes(buf, offset, where)
    unindexed = _messages_between(body, offset, offset + size, where)
    if unindexed:
        offset = np.sort(np.concatenate((offset, unindexed))).astype(np.int64)
        size = _record_sizes(buf, offset, where)
    n = len(offset)
    channel = _gather(buf, offset + _HEAD, '<u2') if n else np.zeros(0, dtype=np.uint16)
    log_time = _gather(buf, offset + _HEAD + 6, '<u8') if n else np.zeros(0, dtype=np.uint64)
    chunk = Chunk(body, channel, log_time, offset, size, file_offset)
    return chunk.with_channels({int(c): int(c) for c in np.unique(channel)})


def _record_sizes(buf: np.ndarray, offset: np.ndarray, where: str) -> np.ndarray:
    """Bytes of the message records at ``offset`` (sorted), checked to be such and apart."""
    if not len(offset):
        return np.zeros(0, dtype=np.int64)
    if offset[0] < 0 or offset[-1] + DATA_OFFSET > len(buf) \
            or np.any(np.diff(offset) < DATA_OFFSET):
        raise BagError(f'cannot read: message index of {where} points outside its records')
    if np.any(buf[offset] != _MESSAGE_OP):
        raise BagError(f'cannot read: message index of {where} points at a record that is '
                       f'not a message')
    length = _gather(buf, offset + 1, '<u8').astype(np.int64)
    ends = offset + length + _HEAD
    if np.any(length < _FIELDS) or np.any(ends[:-1] > offset[1:]) or ends[-1] > len(buf):
        raise BagError(f'cannot read: a message record of {where} overruns the next record')
    return length + _HEAD


def _messages_between(body: bytes, offset: np.ndarray, ends: np.ndarray, where: str
                      ) -> list[int]:
    """Offsets of message records in the gaps between the records ``[offset, ends)``.

    Each gap is walked record by record (op ``uint8``, length ``uint64``); it must hold whole
    records.
    """
    found: list[int] = []
    starts, stops = np.r_[0, ends], np.r_[offset, len(body)]
    gaps = np.flatnonzero(starts < stops)          # most records follow each other directly
    for a, b in zip(starts[gaps].tolist(), stops[gaps].tolist(), strict=True):
        pos = a
        while pos < b:
            if pos + _HEAD > b:
                raise BagError(f'cannot read: a record of {where} is cut short')
            (length,) = _U64.unpack_from(body, pos + 1)
            if pos + _HEAD + length > b:
                raise BagError(f'cannot read: a record of {where} overruns the next record')
            if body[pos] == _MESSAGE_OP:
                found.append(pos)
            pos += _HEAD + length
    return found


def indexed_mcap(reader: Any) -> IndexedMcap | None:
    """The chunks of a ``rosbags.highlevel.AnyReader``'s bag if it is one indexed MCAP file.

    Only public parts are used: the reader's ``paths``, ``readers`` and ``connections``, the
    bag's ``metadata.yaml`` (rosbag2's documented format) and the file's summary.  ``None``
    for anything else (ROS 1, sqlite3, several files, no summary, messages or the file
    compressed): those are read message by message.
    """
    if not reader.is2 or len(reader.paths) != 1:
        return None
    path = _mcap_file(Path(reader.paths[0]))
    if path is None:
        return None
    from mcap.exceptions import McapError
    from mcap.reader import make_reader

    try:
        with path.open('rb') as stream:
            summary = make_reader(stream).get_summary()
    except (McapError, OSError, ValueError, EOFError):
        return None                    # rosbags, which opened it, reports what is wrong
    if summary is None or not summary.chunk_indexes:
        return None
    # The bag's connection of each channel: the one of its topic and type.
    by_type: dict[tuple[str, str], list[Connection]] = {}
    for conn in reader.connections:
        by_type.setdefault((conn.topic, conn.msgtype), []).append(conn)
    by_channel: dict[int, Connection] = {}
    for cid, channel in summary.channels.items():
        schema = summary.schemas.get(channel.schema_id)
        conns = by_type.get((channel.topic, schema.name if schema else ''), [])
        if len(conns) > 1:
            return None                # one topic of one type twice: rosbags tells them apart
        if conns:
            by_channel[cid] = conns[0]
    return IndexedMcap(path, summary.chunk_indexes, by_channel)


def _mcap_file(path: Path) -> Path | None:
    """The one uncompressed MCAP file of the bag at ``path`` (a file or a rosbag2 folder)."""
    if path.is_file():
        return path if path.suffix == '.mcap' else None
    meta_path = path / 'metadata.yaml'
    if not meta_path.is_file():
        return None
    import yaml

    try:
        meta = yaml.load(meta_path.read_text(), Loader=getattr(yaml, 'CSafeLoader',
                                                             yaml.SafeLoader))
        info = meta['rosbag2_bagfile_information']
        files = info['relative_file_paths']
        storage = info.get('storage_identifier')
        compression = str(info.get('compression_mode') or '').upper()
    except (yaml.YAMLError, OSError, KeyError, TypeError):
        return None
    if storage != 'mcap' or compression not in ('', 'NONE') or len(files) != 1:
        return None
    file = path / str(files[0])
    return file if file.suffix == '.mcap' and file.is_file() else None
