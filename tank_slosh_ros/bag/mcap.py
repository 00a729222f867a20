"""rosbags' rosbag2 ``Writer`` with a shorter per-message path for MCAP: the same bytes.

rosbags 0.11's ``Writer.write`` looks the connection up by equality in a list and its MCAP
storage assembles each message record from five small writes into a fresh ``BytesIO``; a
replay writes some 10 messages per IMU sample, so that bookkeeping costs more than reading
the bag.  ``ResultWriter`` keeps rosbags for everything else (connections, chunking, the
summary, ``metadata.yaml``) and writes a message record (MCAP specification, "Message"
record, op ``0x05``: channel id ``uint16``, sequence ``uint32``, log time and publish time
``uint64``, data; https://mcap.dev/spec#message-op0x05) with one ``struct.pack``, and packs
a chunk and its message indexes the same way (https://mcap.dev/spec#chunk-op0x06).  The file
is byte-for-byte what ``rosbags.rosbag2.Writer`` writes but for each chunk's
``uncompressed_crc``: rosbags 0.11 leaves it 0 ("not computed"), so a flipped bit in a chunk
went unnoticed; here it is the CRC-32 of the chunk's records (issue 12 item 15), which every
MCAP reader checks.  ``test/test_bag_cdr.py`` checks both, so an upgrade of rosbags that
changes its internals shows up there.

``copy_chunk`` writes a block of ready message records as one chunk: the chunks of an MCAP
input bag (``mcap_chunks``) and the outputs encoded a block at a time.  Chunks then overlap
in time, which MCAP readers order by the chunk indexes (``test/test_bag_mcap.py`` reads such
files with Foxglove's ``mcap`` library, CRCs checked).
"""

from __future__ import annotations

import functools
import itertools
import struct
from binascii import crc32
from collections import defaultdict
from io import BytesIO
from types import MappingProxyType
from typing import TYPE_CHECKING, ClassVar

import numpy as np
from rosbags.rosbag2 import StoragePlugin, Writer, WriterError
from rosbags.rosbag2.enums import CompressionMode
from rosbags.rosbag2.storage_mcap import McapWriter, PendingChunk

if TYPE_CHECKING:
    from collections.abc import Callable, Mapping, Sequence

    from rosbags.interfaces import Connection

    from tank_slosh_ros.bag.mcap_chunks import Chunk

__all__ = ['ResultWriter']

_MESSAGE = struct.Struct('<BQHIQQ')   # op, record length, channel, sequence, log, publish
_RECORD = struct.Struct('<BQ')        # op, record length
_CHUNK = struct.Struct('<QQQII')      # start, end, uncompressed size, crc, compression length
_CHUNK_INDEX = struct.Struct('<QQQQI')  # start, end, chunk offset, chunk length, offsets length
_INDEX_HEAD = struct.Struct('<HI')    # channel, entries length
_OFFSET = struct.Struct('<HQ')        # channel, message index offset
_SIZES = struct.Struct('<QQ')         # compressed, uncompressed size
_U64 = struct.Struct('<Q')
_U32 = struct.Struct('<I')
_MESSAGE_OP = 0x05
_MESSAGE_FIELDS = 2 + 4 + 8 + 8       # the record's bytes before the data
_CHUNK_SIZE = 2**20                   # rosbags closes a chunk beyond this many bytes


class _McapStorage(McapWriter):
    """rosbags' MCAP storage; a message record, a chunk and its indexes each packed at once."""

    def write(self, connection: Connection, timestamp: int, data: bytes | memoryview) -> None:
        """Append one message to the open chunk (as ``McapWriter.write``).

        The bag's time span and per-channel counts are added up per chunk (``close_chunk``).
        """
        chunk = self.chunk
        if timestamp < chunk.message_start_time:
            chunk.message_start_time = timestamp
        if timestamp > chunk.message_end_time:
            chunk.message_end_time = timestamp
        bio = chunk.bio
        pos = bio.tell()
        cid = connection.id
        chunk.msgs[cid].append((timestamp, pos))
        size = len(data) if type(data) is bytes else memoryview(data).nbytes
        bio.write(_MESSAGE.pack(_MESSAGE_OP, _MESSAGE_FIELDS + size, cid, 0, timestamp,
                                timestamp))
        bio.write(data)
        if pos + _MESSAGE.size + size > _CHUNK_SIZE:
            self.close_chunk()

    def write_many(self, items: Sequence[tuple[Connection, int, bytes | memoryview]]) -> None:
        """``write`` of each ``(connection, timestamp, data)`` in turn: the same bytes.

        One loop with the open chunk's position kept here and its records joined once, for
        the thousands of messages a replay copies.
        """
        pack, fields, limit = _MESSAGE.pack, _MESSAGE_FIELDS, _CHUNK_SIZE - _MESSAGE.size
        chunk = self.chunk
        start, end = chunk.message_start_time, chunk.message_end_time
        msgs, pos, parts = chunk.msgs, chunk.bio.tell(), []
        for connection, timestamp, data in items:
            if timestamp < start:
                start = timestamp
            if timestamp > end:
                end = timestamp
            cid = connection.id
            msgs[cid].append((timestamp, pos))
            size = len(data) if type(data) is bytes else memoryview(data).nbytes
            parts.append(pack(_MESSAGE_OP, fields + size, cid, 0, timestamp, timestamp))
            parts.append(data)
            if pos + size > limit:
                chunk.bio.write(b''.join(parts))
                chunk.message_start_time, chunk.message_end_time = start, end
                self.close_chunk()
                chunk = self.chunk
                start, end = chunk.message_start_time, chunk.message_end_time
                msgs, pos, parts = chunk.msgs, 0, []
            else:
                pos += _MESSAGE.size + size
        chunk.bio.write(b''.join(parts))
        chunk.message_start_time, chunk.message_end_time = start, end

    def close_chunk(self) -> None:
        """Write the open chunk and its message indexes; keep its chunk index (as rosbags)."""
        chunk = self.chunk
        self._emit(chunk.bio.getvalue(), chunk.message_start_time, chunk.message_end_time,
                   [(cid, len(msgs), struct.pack(f'<{2 * len(msgs)}Q',
                                                 *itertools.chain.from_iterable(msgs)))
                    for cid, msgs in chunk.msgs.items()])
        self.chunk = PendingChunk(2**63 - 1, 0, BytesIO(), defaultdict(list))

    def copy_chunk(self, chunk: Chunk) -> None:
        """Write the message records of another file's chunk as one chunk of this file.

        The records are taken as they are (sequence numbers and publish times included), so
        their channel ids must be this file's (``Chunk.with_channels``).  The open chunk stays
        open: MCAP readers order the messages of chunks that overlap in time by the chunk
        indexes.  Schema and Channel records waiting in it with no message yet are written
        before the copy, outside any chunk, so that they precede every message of theirs.
        """
        if not len(chunk):
            return
        pending = self.chunk
        if pending.msgs:
            self.close_chunk()
        elif pending.bio.tell():
            self.bio.write(pending.bio.getvalue())
            self.chunk = PendingChunk(2**63 - 1, 0, BytesIO(), defaultdict(list))
        entries = np.empty(len(chunk), dtype=[('log_time', '<u8'), ('offset', '<u8')])
        entries['log_time'], entries['offset'] = chunk.log_time, chunk.offset
        indexes = []
        for cid, n in chunk.counts().items():
            mine = entries[chunk.channel == cid]
            indexes.append((cid, n, mine.tobytes()))
        self._emit(chunk.body, int(chunk.log_time.min()), int(chunk.log_time.max()), indexes)

    def _emit(self, body: bytes, start: int, end: int,
              indexes: Sequence[tuple[int, int, bytes]]) -> None:
        """Write a chunk of the message records ``body`` and its message indexes.

        MCAP records "Chunk" (op ``0x06``, with the CRC-32 of ``body``), "Message Index"
        (``0x07``, one per channel: ``(channel id, message count, packed (log time, offset)
        pairs)`` of ``indexes``, in their order) and the pending "Chunk Index" (``0x08``), as
        rosbags' ``close_chunk``.
        """
        self.message_start_time = min(self.message_start_time, start)
        self.message_end_time = max(self.message_end_time, end)
        for cid, n, _ in indexes:
            self.channel_stats[cid] += n
        compressed = self.compressor(body)
        kind = self.compression.encode()
        record = b''.join((_CHUNK.pack(start, end, len(body), crc32(body), len(kind)), kind,
                           _U64.pack(len(compressed)), compressed))
        out = self.bio
        chunk_start = out.tell()
        out.write(_RECORD.pack(0x06, len(record)))
        out.write(record)
        chunk_end = out.tell()
        offsets = []
        for cid, _, packed in indexes:
            offsets.append((cid, out.tell()))
            out.write(_RECORD.pack(0x07, 2 + 4 + len(packed)))
            out.write(_INDEX_HEAD.pack(cid, len(packed)))
            out.write(packed)
        index = BytesIO()
        index.write(_CHUNK_INDEX.pack(start, end, chunk_start, chunk_end - chunk_start,
                                      10 * len(offsets)))
        for cid, offset in offsets:
            index.write(_OFFSET.pack(cid, offset))
        index.write(_U64.pack(out.tell() - chunk_end))
        index.write(_U32.pack(len(kind)) + kind)
        index.write(_SIZES.pack(len(compressed), len(body)))
        self.chunks.append(index)


class ResultWriter(Writer):
    """``rosbags.rosbag2.Writer`` whose MCAP messages take the short path (``writer_for``).

    ``Writer.write`` still works (rosbags' path into the same storage) and may be mixed.
    """

    STORAGE_PLUGINS: ClassVar[Mapping[StoragePlugin, type]] = MappingProxyType(
        {**Writer.STORAGE_PLUGINS, StoragePlugin.MCAP: _McapStorage})

    def writer_for(self, connection: Connection) -> Callable[[int, bytes | memoryview], None]:
        """``put(log time ns, data)`` writing messages of ``connection``, checked once here.

        Raises:
            WriterError: The bag is not open, or ``connection`` is not one of this writer's.
        """
        storage = self.storage
        if storage is None:
            raise WriterError('Bag was not opened.')
        if connection not in self.connections:
            raise WriterError(f'Tried to write to unknown connection {connection!r}.')
        if type(storage) is not _McapStorage or self.compression_mode == CompressionMode.MESSAGE:
            return functools.partial(self.write, connection)
        return functools.partial(storage.write, connection)

    def copy_chunk(self, chunk: Chunk) -> None:
        """Write another MCAP file's chunk, renumbered to this writer's channel ids.

        See ``_McapStorage.copy_chunk``.

        Raises:
            WriterError: The bag is not open, not an MCAP bag without per-message
                compression, or a channel id is not one of this writer's connections.
        """
        storage = self.storage
        if type(storage) is not _McapStorage or self.compression_mode == CompressionMode.MESSAGE:
            raise WriterError('Chunks are copied only into an open MCAP bag without '
                              'per-message compression.')
        unknown = set(chunk.counts()) - {c.id for c in self.connections}
        if unknown:
            raise WriterError(f'Tried to write to unknown connection ids {sorted(unknown)}.')
        storage.copy_chunk(chunk)

    def write_many(self, items: Sequence[tuple[Connection, int, bytes | memoryview]]) -> None:
        """Write each ``(connection, log time ns, data)`` in turn, as ``writer_for``'s ``put``.

        Raises:
            WriterError: The bag is not open, or a connection is not one of this writer's.
        """
        for connection in {id(c): c for c, _, _ in items}.values():
            self.writer_for(connection)       # the checks, once per connection
        storage = self.storage
        if type(storage) is _McapStorage and self.compression_mode != CompressionMode.MESSAGE:
            storage.write_many(items)
        else:
            for connection, timestamp, data in items:
                self.write(connection, timestamp, data)

    def close(self) -> None:
        """Close (``Writer.close``), with the counts and times the storage kept."""
        storage = self.storage
        if type(storage) is _McapStorage:      # the short path leaves Writer's own untouched
            if storage.chunk.bio.tell():
                storage.close_chunk()          # which McapWriter.close would do first
            self.counts.update(storage.channel_stats)
            self.min_timestamp = storage.message_start_time
            self.max_timestamp = storage.message_end_time
        super().close()
