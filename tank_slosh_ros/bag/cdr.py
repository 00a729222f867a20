"""Fixed CDR layouts of the few messages the replay reads and writes, with ``struct``.

rosbags' generic (de)serialiser builds a message object per message; the replay needs only a
handful of fields of its inputs and writes outputs of a fixed shape, so these functions read
and write the bytes directly.  The layout is OMG XCDR1 plain CDR as ROS 2 uses it (OMG DDS-XTypes
1.3, §7.4.3; ``rmw`` "CDR" encapsulation): a 4-byte encapsulation header (``00 01 00 00``
little-endian, ``00 00 00 00`` big-endian), then every primitive aligned to its own size
(at most 8) relative to the byte after that header; a string is a ``uint32`` length that counts
a terminating NUL, the UTF-8 bytes and the NUL; a sequence is a ``uint32`` count and its
elements.

The readers accept exactly what rosbags' ``Typestore.deserialize_cdr`` accepts for these types
and give the same values; on anything else they return ``None`` and the caller falls back to
rosbags (which then gives its own error).  The writers give the bytes of rosbags'
``serialize_cdr(little_endian=True)``.  Both are checked against rosbags in
``test/test_bag_cdr.py``.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence

import numpy as np

__all__ = ['FLOAT64_SIZE', 'DiagnosticStatusFields', 'StampedDoublesEncoder',
           'encode_diagnostic_array', 'encode_float64', 'encode_float64_many', 'read_float64',
           'read_float64_block', 'read_imu', 'read_imu_block', 'read_odometry_speed',
           'read_odometry_speed_block', 'read_twist_stamped_speed', 'read_wrench_stamped']

_LE_HEADER = b'\x00\x01\x00\x00'
_HEADERS = {b'\x00\x01': '<', b'\x00\x00': '>'}
_OFFSET = 4                      # alignment origin: the byte after the encapsulation header
_SLACK = 3                       # trailing bytes rosbags tolerates (padding to 4)

_IMU_DOUBLES = 37                # orientation 4, covariance 9, angular 3 + 9, linear 3 + 9
_ODOM_DOUBLES = 85               # pose 7 + 36, twist 6 + 36
_ODOM_SPEED = 43                 # twist.twist.linear.x among them
_TWIST_DOUBLES = 6
_WRENCH_DOUBLES = 6

_FRAME = _OFFSET + 12             # the header's frame_id text starts here
_STAMP_AND_LENGTH = {end: struct.Struct(f'{end}iII') for end in '<>'}

_STRUCTS: dict[str, struct.Struct] = {}


def _struct(fmt: str) -> struct.Struct:
    s = _STRUCTS.get(fmt)
    if s is None:
        s = _STRUCTS[fmt] = struct.Struct(fmt)
    return s


def _align(pos: int, size: int) -> int:
    """``pos`` (absolute) moved up to a multiple of ``size`` from the alignment origin."""
    return _OFFSET + (pos - _OFFSET + size - 1) // size * size


def _order(raw: bytes | memoryview) -> str | None:
    """``struct``'s byte order of the encapsulation header, ``None`` if not plain CDR."""
    return _HEADERS.get(bytes(raw[:2])) if len(raw) >= _OFFSET else None


def _string(raw: bytes | memoryview, pos: int, end: str) -> tuple[str, int] | None:
    """A CDR string at ``pos`` (aligned here) and the position after it; ``None`` if bad."""
    pos = _align(pos, 4)
    if pos + 4 > len(raw):
        return None
    (size,) = _struct(f'{end}I').unpack_from(raw, pos)
    stop = pos + 4 + size
    if size < 1 or stop > len(raw) or raw[stop - 1] != 0:
        return None
    try:
        return bytes(raw[pos + 4:stop - 1]).decode(), stop
    except UnicodeDecodeError:
        return None


def _header(raw: bytes | memoryview, end: str) -> tuple[int, str, int] | None:
    """``std_msgs/Header`` at the start: ``(stamp ns, frame_id, position after it)``.

    ``stamp.sec`` (``int32``), ``stamp.nanosec`` (``uint32``) and the frame's length are at
    bytes 4-16, already aligned; the frame's text follows.
    """
    if len(raw) < _FRAME:
        return None
    sec, nanosec, size = _STAMP_AND_LENGTH[end].unpack_from(raw, _OFFSET)
    stop = _FRAME + size
    if size < 1 or stop > len(raw) or raw[stop - 1] != 0:
        return None
    try:
        frame = bytes(raw[_FRAME:stop - 1]).decode()
    except UnicodeDecodeError:
        return None
    return sec * 1_000_000_000 + nanosec, frame, stop


_DOUBLES = {(end, count): struct.Struct(f'{end}{count}d') for end in '<>'
            for count in (1, _IMU_DOUBLES, _TWIST_DOUBLES, _WRENCH_DOUBLES)}


def _doubles(raw: bytes | memoryview, pos: int, count: int, end: str
             ) -> tuple[float, ...] | None:
    """``count`` doubles at ``pos`` (aligned here) that end the message; ``None`` if bad."""
    pos = _align(pos, 8)
    stop = pos + 8 * count
    if stop > len(raw) or stop + _SLACK < len(raw):
        return None
    return _DOUBLES[end, count].unpack_from(raw, pos)


def _double(raw: bytes | memoryview, pos: int, count: int, index: int, end: str
            ) -> float | None:
    """Double ``index`` of the ``count`` at ``pos`` that end the message (as ``_doubles``)."""
    pos = _align(pos, 8)
    stop = pos + 8 * count
    if stop > len(raw) or stop + _SLACK < len(raw):
        return None
    return _DOUBLES[end, 1].unpack_from(raw, pos + 8 * index)[0]


def read_imu(raw: bytes | memoryview) -> tuple[int, str, tuple[float, ...]] | None:
    """``sensor_msgs/Imu``: ``(stamp ns, frame_id, 37 doubles)`` or ``None``.

    The doubles in message order: orientation ``x, y, z, w`` (1), its covariance (9, rad²),
    angular velocity (3, rad/s), its covariance (9), linear acceleration (3, m/s²), its
    covariance (9).
    """
    end = _order(raw)
    head = _header(raw, end) if end else None
    if head is None:
        return None
    values = _doubles(raw, head[2], _IMU_DOUBLES, end)
    return None if values is None else (head[0], head[1], values)


def _uniform(rows: np.ndarray, stop: int) -> bool:
    """Whether every row has the first row's encapsulation header and bytes 12 to ``stop``.

    Bytes 4-12 are the header's stamp; from 12 the frame's length and text (and, in a longer
    ``stop``, what follows up to it).
    """
    fixed = np.r_[0:_OFFSET, _FRAME - 4:stop]
    return bool((rows[:, fixed] == rows[0, fixed]).all())


def _stamps(rows: np.ndarray) -> np.ndarray:
    """The header stamps (ns, int64) of little-endian rows."""
    sec = rows[:, _OFFSET:_OFFSET + 4].copy().view('<i4').ravel().astype(np.int64)
    nanosec = rows[:, _OFFSET + 4:_OFFSET + 8].copy().view('<u4').ravel().astype(np.int64)
    return sec * 1_000_000_000 + nanosec


def read_imu_block(rows: np.ndarray) -> tuple[np.ndarray, str, np.ndarray] | None:
    """``read_imu`` of many messages of one length at once, or ``None``.

    Args:
        rows: ``(n, size)`` uint8, one serialised ``sensor_msgs/Imu`` a row.

    Returns:
        ``(stamps ns (n,) int64, frame_id, (n, 37) doubles)``, exactly ``read_imu``'s values
        for every row; ``None`` unless every row has the first row's encapsulation header,
        stamp-independent header bytes and frame, and that row is one ``read_imu`` reads.
    """
    if not len(rows):
        return None
    first = read_imu(rows[0].tobytes())
    if first is None or _order(rows[0].tobytes()) != '<':
        return None
    stop = _FRAME + len(first[1].encode()) + 1          # the frame's text and NUL
    if not _uniform(rows, stop):
        return None
    pos = _align(stop, 8)
    values = rows[:, pos:pos + 8 * _IMU_DOUBLES].copy().view('<f8')
    return _stamps(rows), first[1], values


def read_odometry_speed_block(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """``read_odometry_speed`` of many messages of one length at once, or ``None``.

    Args:
        rows: ``(n, size)`` uint8, one serialised ``nav_msgs/Odometry`` a row.

    Returns:
        ``(stamps ns (n,) int64, twist.twist.linear.x (n,) m/s)``, exactly
        ``read_odometry_speed``'s for every row; ``None`` unless every row has the first row's
        encapsulation header, frame and child frame, and that row is one it reads.
    """
    if not len(rows):
        return None
    raw = rows[0].tobytes()
    if read_odometry_speed(raw) is None or _order(raw) != '<':
        return None
    head = _header(raw, '<')
    child = _string(raw, head[2], '<')
    if not _uniform(rows, child[1]):
        return None
    pos = _align(child[1], 8) + 8 * _ODOM_SPEED
    return _stamps(rows), rows[:, pos:pos + 8].copy().view('<f8').ravel()


def read_float64_block(rows: np.ndarray) -> np.ndarray | None:
    """``read_float64`` of many messages of one length at once (``(n,)``), or ``None``.

    ``None`` unless every row has the first row's encapsulation header and that row is one
    ``read_float64`` reads.
    """
    if not len(rows):
        return None
    raw = rows[0].tobytes()
    if read_float64(raw) is None or _order(raw) != '<' \
            or not (rows[:, :_OFFSET] == rows[0, :_OFFSET]).all():
        return None
    return rows[:, _OFFSET:_OFFSET + 8].copy().view('<f8').ravel()


def read_odometry_speed(raw: bytes | memoryview) -> tuple[int, float] | None:
    """``nav_msgs/Odometry``: ``(stamp ns, twist.twist.linear.x m/s)`` or ``None``."""
    end = _order(raw)
    head = _header(raw, end) if end else None
    if head is None:
        return None
    child = _string(raw, head[2], end)
    if child is None:
        return None
    value = _double(raw, child[1], _ODOM_DOUBLES, _ODOM_SPEED, end)
    return None if value is None else (head[0], value)


def read_twist_stamped_speed(raw: bytes | memoryview) -> tuple[int, float] | None:
    """``geometry_msgs/TwistStamped``: ``(stamp ns, twist.linear.x m/s)`` or ``None``."""
    end = _order(raw)
    head = _header(raw, end) if end else None
    if head is None:
        return None
    values = _doubles(raw, head[2], _TWIST_DOUBLES, end)
    return None if values is None else (head[0], values[0])


def read_wrench_stamped(raw: bytes | memoryview
                        ) -> tuple[int, tuple[float, ...]] | None:
    """``geometry_msgs/WrenchStamped``: ``(stamp ns, (Fx, Fy, Fz, Tx, Ty, Tz))`` or ``None``.

    Force in N, torque in N·m.
    """
    end = _order(raw)
    head = _header(raw, end) if end else None
    if head is None:
        return None
    values = _doubles(raw, head[2], _WRENCH_DOUBLES, end)
    return None if values is None else (head[0], values)


def read_float64(raw: bytes | memoryview) -> float | None:
    """``std_msgs/Float64``'s ``data`` or ``None``."""
    end = _order(raw)
    values = _doubles(raw, _OFFSET, 1, end) if end else None
    return None if values is None else values[0]


def encode_float64(value: float) -> bytes:
    """``std_msgs/Float64`` as little-endian CDR (12 bytes)."""
    return _LE_HEADER + _struct('<d').pack(value)


_FLOAT64 = np.dtype({'names': ['head', 'data'], 'formats': [('u1', 4), '<f8'],
                     'offsets': [0, _OFFSET], 'itemsize': _OFFSET + 8})
FLOAT64_SIZE = _FLOAT64.itemsize
"""Bytes of a ``std_msgs/Float64`` in CDR."""


def encode_float64_many(values: np.ndarray) -> np.ndarray:
    """``encode_float64`` of each value: ``(n, 12)`` uint8, row ``i`` the bytes of value ``i``."""
    out = np.zeros(len(values), dtype=_FLOAT64)
    out['head'] = np.frombuffer(_LE_HEADER, dtype=np.uint8)
    out['data'] = values
    return out.view(np.uint8).reshape(len(values), _FLOAT64.itemsize)


class StampedDoublesEncoder:
    """A message of a ``std_msgs/Header`` and ``count`` float64s as little-endian CDR.

    ``geometry_msgs/WrenchStamped`` (``count`` 6: force N, torque N·m) and
    ``geometry_msgs/Vector3Stamped`` (3) have this layout: the header, padding to 8, the
    doubles.

    Args:
        frame_id: ``header.frame_id``.
        count: Number of float64s after the header.
    """

    def __init__(self, frame_id: str, count: int) -> None:
        text = frame_id.encode() + b'\x00'
        after = _OFFSET + 8 + 4 + len(text)
        pad = _align(after, 8) - after
        self._struct = struct.Struct(f'<4siII{len(text)}s{pad}x{count}d')
        self._text = text
        self._dtype = np.dtype({   # the same layout for encode_many
            'names': ['head', 'sec', 'nanosec', 'length', 'text', 'values'],
            'formats': [('u1', 4), '<i4', '<u4', '<u4', ('u1', len(text)), ('<f8', count)],
            'offsets': [0, 4, 8, 12, 16, after + pad], 'itemsize': self._struct.size})

    def encode(self, stamp_ns: int, values: Sequence[float]) -> bytes:
        """The message at ``stamp_ns`` (ns) holding ``values`` (``count`` floats)."""
        sec, nanosec = divmod(stamp_ns, 1_000_000_000)
        return self._struct.pack(_LE_HEADER, sec, nanosec, len(self._text), self._text,
                                 *map(float, values))

    @property
    def size(self) -> int:
        """Bytes of one message."""
        return self._struct.size

    def encode_many(self, stamp_ns: np.ndarray, values: np.ndarray) -> np.ndarray:
        """``encode`` of each row, as ``(n, size)`` uint8.

        Args:
            stamp_ns: ``(n,)`` int64 stamps, ns.
            values: ``(n, count)`` the doubles of each message.
        """
        n = len(stamp_ns)
        out = np.zeros(n, dtype=self._dtype)
        out['head'] = np.frombuffer(_LE_HEADER, dtype=np.uint8)
        out['sec'], out['nanosec'] = np.divmod(np.asarray(stamp_ns, dtype=np.int64),
                                               1_000_000_000)
        out['length'] = len(self._text)
        out['text'] = np.frombuffer(self._text, dtype=np.uint8)
        out['values'] = values
        return out.view(np.uint8).reshape(n, self._dtype.itemsize)


DiagnosticStatusFields = tuple[int, str, str, str, Sequence[tuple[str, str]]]
"""``(level, name, message, hardware_id, [(key, value), ...])`` of one status."""


class _Buffer:
    """Little-endian CDR body being written (positions relative to the origin)."""

    def __init__(self) -> None:
        self.data = bytearray(_LE_HEADER)

    def pad(self, size: int) -> None:
        self.data += bytes(_align(len(self.data), size) - len(self.data))

    def uint32(self, value: int) -> None:
        self.pad(4)
        self.data += _struct('<I').pack(value)

    def string(self, text: str) -> None:
        raw = text.encode() + b'\x00'
        self.uint32(len(raw))
        self.data += raw


def encode_diagnostic_array(stamp_ns: int, frame_id: str,
                            statuses: Sequence[DiagnosticStatusFields]) -> bytes:
    """``diagnostic_msgs/DiagnosticArray`` as little-endian CDR.

    Args:
        stamp_ns: Header stamp, ns.
        frame_id: Header frame.
        statuses: The statuses (``DiagnosticStatusFields``; level 0-3 as the ``byte``).
    """
    buf = _Buffer()
    sec, nanosec = divmod(stamp_ns, 1_000_000_000)
    buf.data += _struct('<iI').pack(sec, nanosec)
    buf.string(frame_id)
    buf.uint32(len(statuses))
    for level, name, message, hardware_id, values in statuses:
        buf.data.append(level)
        buf.string(name)
        buf.string(message)
        buf.string(hardware_id)
        buf.uint32(len(values))
        for key, value in values:
            buf.string(key)
            buf.string(value)
    return bytes(buf.data)
