"""MCAP files taken apart and damaged on purpose, for the tests of readers and writers.

MCAP layout (https://mcap.dev/spec): magic (8 bytes), then records ``op u8, length u64,
body``; a Chunk's (op ``0x06``) body is start, end, uncompressed size (u64 each), its CRC-32
(u32, 0: not computed), the compression string (u32 length, bytes), then its records (u64
length, bytes).  No tests here.
"""

from __future__ import annotations

import shutil
import struct
from binascii import crc32
from pathlib import Path

__all__ = ['chunk_crcs_zeroed', 'damaged_bag']


def chunk_crcs_zeroed(data: bytes) -> tuple[list[tuple[int, bytes]], bytes]:
    """Each uncompressed chunk's ``(CRC, records)`` in the MCAP file ``data``, and ``data``
    with those CRCs set to 0 (rosbags' value)."""
    out, chunks, pos = bytearray(data), [], 8
    while pos + 9 <= len(data) - 8:
        op, length = struct.unpack_from('<BQ', data, pos)
        if op == 0x06:
            size, crc = struct.unpack_from('<QI', data, pos + 9 + 16)
            kind_len = struct.unpack_from('<I', data, pos + 9 + 28)[0]
            assert kind_len == 0, 'uncompressed chunks only'
            body_at = pos + 9 + 32 + 8
            chunks.append((crc, data[body_at:body_at + size]))
            out[pos + 9 + 24:pos + 9 + 28] = bytes(4)
        pos += 9 + length
    return chunks, bytes(out)


def damaged_bag(bag: Path, dst: Path, how: str) -> Path:
    """A copy of the one-chunk MCAP bag ``bag`` damaged in its first chunk (issue 12 item 12).

    ``how``: ``'crc'`` (the chunk's CRC set, then one bit of its records flipped), or
    ``'length=N'`` (the first record inside the chunk claims N bytes; the chunk's CRC set to
    0, as rosbags' Writer leaves it, so nothing but the length tells).
    """
    shutil.copytree(bag, dst)
    path = next(dst.glob('*.mcap'))
    data = bytearray(path.read_bytes())
    pos = 8
    while data[pos] != 0x06:
        pos += 9 + struct.unpack_from('<Q', data, pos + 1)[0]
    body = pos + 9
    assert struct.unpack_from('<I', data, body + 28)[0] == 0, 'an uncompressed chunk'
    size = struct.unpack_from('<Q', data, body + 16)[0]
    records = body + 32 + 8
    if how == 'crc':
        struct.pack_into('<I', data, body + 24, crc32(data[records:records + size]))
        data[records + size // 2] ^= 0x10
    else:
        struct.pack_into('<I', data, body + 24, 0)
        struct.pack_into('<Q', data, records + 1, int(how.removeprefix('length=')))
    path.write_bytes(bytes(data))
    return dst
