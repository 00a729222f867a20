"""What a replay writes: the result bag, the table, ``summary.json`` and the plots.

Every file is deterministic for the same input: the result bag's log times come from the
input bag, the JSON is written with sorted keys, the CSV with each double's shortest
round-trip digits, and the PNGs without a software or date stamp.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import orjson

from tank_slosh_ros.bag import topics
from tank_slosh_ros.bag.cdr import (
    FLOAT64_SIZE,
    StampedDoublesEncoder,
    encode_diagnostic_array,
    encode_float64_many,
)
from tank_slosh_ros.bag.mcap_chunks import message_records
from tank_slosh_ros.bag.messages import rollover_fields
from tank_slosh_ros.bag.typestore import BagError, shared_typestore
from tank_slosh_ros.config import Config
from tank_slosh_ros.estimator.types import Level

if TYPE_CHECKING:
    from collections.abc import Mapping

    from tank_slosh_ros.bag.mcap_chunks import Chunk
    from tank_slosh_ros.bag.reader import InputBag
    from tank_slosh_ros.bag.replay import ReplayResult

__all__ = ['ResultBag', 'json_safe', 'level_segments', 'require_parquet', 'summarise',
           'write_json', 'write_products', 'write_table']

OUTPUT_TOPICS = {topics.OUT_WRENCH: topics.WRENCH_STAMPED, topics.OUT_LTR: topics.FLOAT64,
                 topics.OUT_TTR: topics.FLOAT64, topics.OUT_STATE: topics.VECTOR3_STAMPED,
                 topics.OUT_STATUS: topics.DIAGNOSTIC_ARRAY}


_COPY_BATCH = 4096
"""Copied messages held before they are written..."""
_COPY_BATCH_BYTES = 8 * 2**20
"""... or bytes of them (camera images)."""
_CHUNK_BYTES = 2**20
"""Chunk size of the outputs (rosbags' writer closes a chunk beyond this)."""
_MESSAGE_RECORD = 1 + 8 + 2 + 4 + 8 + 8
"""Bytes of an MCAP Message record before its data."""


class ResultBag:
    """An MCAP rosbag2 (version 9) of the input bag's messages plus the node's outputs.

    Input topics that carry the same name as an output (a result bag replayed again) are not
    copied: the new outputs replace them.  Input messages of a type without a definition, and
    ROS 1 messages of a type ROS 2 Jazzy does not have, cannot be written and are left out
    (counted in ``skipped``).

    Args:
        path: Bag folder to create.
        bag: The open input bag.
        config: The vehicle configuration (its file name is the status's hardware id).
    """

    def __init__(self, path: Path, bag: InputBag, config: Config) -> None:
        from rosbags.rosbag2 import StoragePlugin

        from tank_slosh_ros.bag.mcap import ResultWriter

        self.path = path
        self._bag = bag
        self._ros1 = bag.ros1
        self._writer = ResultWriter(path, version=9, storage_plugin=StoragePlugin.MCAP)
        self._store = shared_typestore()
        self._wrench = StampedDoublesEncoder('base_link', 6)
        self._state = StampedDoublesEncoder('base_link', 3)
        self._hardware_id = config.hardware_id
        self._map: dict[int, Any] = {}       # input connection id -> result connection
        self._pending: list[tuple[Any, int, Any]] = []   # copies not yet written
        self._pending_bytes = 0
        self._out: dict[str, Any] = {}       # output topic -> put(log ns, data)
        self._ids: dict[str, int] = {}       # output topic -> channel id
        self.skipped: dict[str, int] = {}

    def __enter__(self) -> ResultBag:
        from rosbags.interfaces import MessageDefinitionFormat

        w = self._writer
        w.open()
        added: dict[tuple[str, str], Any] = {}
        for conn in self._bag.connections:
            key = (conn.topic, conn.msgtype)
            if conn.topic in OUTPUT_TOPICS:
                continue
            if key in added:
                self._map[conn.id] = added[key]
                continue
            if not self._bag.ros1 and conn.msgdef.format != MessageDefinitionFormat.NONE \
                    and conn.digest:
                new = w.add_connection(conn.topic, conn.msgtype, msgdef=conn.msgdef.data,
                                       rihs01=conn.digest)
            elif self._bag.ros1 and self._bag.convertible(conn.msgtype):
                new = w.add_connection(conn.topic, conn.msgtype,
                                       typestore=self._bag.cdr_typestore)
            elif not self._bag.ros1 and conn.msgtype in self._bag.typestore.fielddefs:
                new = w.add_connection(conn.topic, conn.msgtype,
                                       typestore=self._bag.typestore)
            else:
                self.skipped[conn.topic] = 0
                continue
            added[key] = self._map[conn.id] = new
        for name, msgtype in OUTPUT_TOPICS.items():
            conn = w.add_connection(name, msgtype, typestore=self._store)
            self._out[name] = w.writer_for(conn)
            self._ids[name] = conn.id
        return self

    def __exit__(self, exc_type: object, exc: object, tb: object) -> None:
        if exc_type is None:
            self._flush()
            self._writer.close()
        else:
            self._writer.abort()   # the temporary output folder is removed by the caller

    def message(self, conn: Any, log_ns: int, raw: bytes) -> None:
        """Copy one input message as it is (converted to CDR if it comes from a ROS 1 bag).

        Copies are written in batches (``ResultWriter.write_many``), in the order given.
        """
        out = self._map.get(conn.id)
        if out is None:
            if conn.topic in self.skipped:
                self.skipped[conn.topic] += 1
            return
        data = self._bag.to_cdr(conn, raw) if self._ros1 else raw
        self._pending.append((out, log_ns, data))
        self._pending_bytes += len(data)
        if len(self._pending) >= _COPY_BATCH or self._pending_bytes >= _COPY_BATCH_BYTES:
            self._flush()

    def chunk(self, chunk: Chunk, connections: Mapping[int, Any]) -> None:
        """Copy the messages of one chunk of an MCAP input bag as a chunk of the result bag.

        Args:
            chunk: The chunk (``mcap_chunks.Chunk``).
            connections: The input bag's connection of each channel id in it.
        """
        self._flush()
        ids = {}
        for cid, n in chunk.counts().items():
            conn = connections.get(cid)
            out = self._map.get(conn.id) if conn is not None else None
            if out is not None:
                ids[cid] = out.id
            elif conn is not None and conn.topic in self.skipped:
                self.skipped[conn.topic] += n
        self._writer.copy_chunk(chunk.with_channels(ids))

    def _flush(self) -> None:
        if self._pending:
            self._writer.write_many(self._pending)
            self._pending, self._pending_bytes = [], 0

    def write_outputs(self, replay: ReplayResult) -> None:
        """``/slosh/wrench``, ``/rollover/ltr``, ``/rollover/ttr``, ``/rollover/state`` of each.

        Each estimate's four are logged at its IMU message's log time with its exact stamp, in
        that order and the estimates one after the other, in chunks of ~1 MiB of their own,
        encoded a block at a time.
        """
        self._flush()
        tab, ids, wrench_enc, state_enc = replay.table, self._ids, self._wrench, self._state
        wrench = [tab[f'force_{a}'] for a in 'xyz'] + [tab[f'moment_{a}'] for a in 'xyz']
        state = [tab['ltr'], tab['ttr'], tab['predicted_peak_ltr']]
        row_size = 4 * _MESSAGE_RECORD + wrench_enc.size + 2 * FLOAT64_SIZE + state_enc.size
        step = max(1, _CHUNK_BYTES // row_size)
        for start in range(0, len(replay.stamp_ns), step):
            part = slice(start, start + step)
            stamps = replay.stamp_ns[part]
            self._writer.copy_chunk(message_records(replay.log_ns[part], [
                (ids[topics.OUT_WRENCH], wrench_enc.encode_many(
                    stamps, np.column_stack([c[part] for c in wrench]))),
                (ids[topics.OUT_LTR], encode_float64_many(tab['ltr'][part])),
                (ids[topics.OUT_TTR], encode_float64_many(tab['ttr'][part])),
                (ids[topics.OUT_STATE], state_enc.encode_many(
                    stamps, np.column_stack([c[part] for c in state])))]))

    def write_status(self, out: Any, log_ns: int, stamp_ns: int) -> None:
        """``/rollover/status`` of a level change (log time and stamp in ns)."""
        if self._pending:
            self._flush()
        status = rollover_fields(out, hardware_id=self._hardware_id)
        self._out[topics.OUT_STATUS](log_ns, encode_diagnostic_array(stamp_ns, '', [status]))


def require_parquet() -> None:
    """Raise ``BagError`` unless pyarrow (for ``--format parquet``) is installed."""
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        raise BagError('--format parquet needs pyarrow (pip install "pyarrow>=14"); '
                       'use --format csv') from None


_CSV_BLOCK = 10_000
"""Rows of the table formatted at once."""


def write_table(path: Path, table: dict[str, np.ndarray], *, table_format: str = 'csv'
                ) -> Path:
    """The output table as CSV (``_csv_rows``) or Parquet; returns the file written."""
    names = list(table)
    if table_format == 'parquet':
        require_parquet()
        import pyarrow as pa
        import pyarrow.parquet as pq

        out = path.with_suffix('.parquet')
        pq.write_table(pa.table({n: table[n] for n in names}), out,
                       compression='zstd', store_schema=True)
        return out
    if table_format != 'csv':
        raise BagError(f'unknown table format {table_format!r} (csv or parquet)')
    out = path.with_suffix('.csv')
    n_rows = len(table[names[0]]) if names else 0
    with out.open('wb') as fh:
        fh.write((','.join(names) + '\r\n').encode())
        for start in range(0, n_rows, _CSV_BLOCK):
            fh.write(_csv_rows([table[n][start:start + _CSV_BLOCK] for n in names]))
    return out


def _csv_rows(columns: list[np.ndarray]) -> bytes:
    """Rows of ``columns`` (at least one row) as CSV lines ending in CR LF (as csv.writer).

    A float is written with the shortest digits that read back as the same double (the
    digits of Python's ``repr``) by orjson, ~4x as fast as ``repr`` and a join (the table
    was a sixth of a 30 s drive's replay).  The layout is ``repr``'s but for small numbers:
    negative exponents without a leading zero (``1e-07`` is ``1e-7``) and numbers from 1e-5
    to 1e-4 positionally (``2.5e-05`` is ``0.000025``); every CSV reader takes either.
    Infinities and NaN as ``inf``, ``-inf``, ``nan`` (Python's, which pandas and numpy
    read); integer columns as integers.
    """
    values = []
    for column in columns:
        items = column.tolist()
        if column.dtype.kind == 'f':
            bad = np.flatnonzero(~np.isfinite(column)).tolist()
            for i in bad:
                items[i] = repr(items[i])     # orjson would write null; quoted, unquoted below
        values.append(items)
    text = orjson.dumps(list(zip(*values, strict=True)))   # [[a,b],[c,d]]
    return text[2:-2].replace(b'],[', b'\r\n').replace(b'"', b'') + b'\r\n'


def json_safe(value: Any) -> Any:
    """``value`` with tuples as lists, enums by name, non-finite floats as None."""
    if isinstance(value, Level):
        return value.name
    if isinstance(value, dict):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [json_safe(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    return value


def write_json(path: Path, data: dict) -> Path:
    """``data`` as indented JSON with sorted keys."""
    path.write_text(json.dumps(json_safe(data), indent=2, sort_keys=True) + '\n',
                    encoding='utf-8')
    return path


def level_segments(stamps: np.ndarray, levels: np.ndarray,
                   changes: list[tuple[float, int, str]]) -> list[dict]:
    """Runs of one level: ``{level, start, end}`` stamps (s), in order.

    The rows give the level at each estimate; STALE changes from the status clock fall
    between rows.  A run ends where the next begins, the last at the last stamp.
    """
    stale = [(s, v) for s, v, _ in changes if v == Level.STALE]
    t = np.concatenate([np.asarray(stamps, dtype=float), [s for s, _ in stale]])
    v = np.concatenate([np.asarray(levels).astype(int), [v for _, v in stale]]).astype(int)
    order = np.argsort(t, kind='stable')       # rows before STALE changes at equal stamps
    t, v = t[order], v[order]
    if not len(t):
        return []
    first = np.flatnonzero(np.r_[True, v[1:] != v[:-1]])
    ends = np.r_[t[first[1:]], t[-1]]
    return [{'level': int(v[i]), 'start': float(t[i]), 'end': float(end)}
            for i, end in zip(first, ends, strict=True)]


def _peak(t: np.ndarray, x: np.ndarray) -> dict:
    if not len(x):
        return {'value': None, 't': None}
    k = int(np.argmax(np.abs(x)))
    return {'value': float(x[k]), 't': float(t[k])}


def summarise(replay: ReplayResult, config: Config) -> dict:
    """``summary.json``'s content: peaks, minimum TTR, warning intervals, counters.

    Times ``t`` are seconds from the first estimate; ``start_stamp`` is its stamp.
    """
    tab = replay.table
    t, stamps = tab['t'], tab['stamp']
    t0 = float(stamps[0]) if len(stamps) else 0.0
    runs = level_segments(stamps, tab['level'], replay.changes)
    intervals = [{'level': Level(r['level']).name, 'start': r['start'] - t0,
                  'end': r['end'] - t0, 'duration': r['end'] - r['start']}
                 for r in runs if r['level'] != Level.OK]
    time_at = {lv.name: sum(i['duration'] for i in intervals if i['level'] == lv.name)
               for lv in (Level.WARN, Level.ERROR, Level.STALE)}
    levels = tab['level']
    risky = levels[(levels == Level.WARN) | (levels == Level.ERROR)]
    ttr = tab['ttr']
    finite = np.isfinite(ttr)
    k_ttr = int(np.argmin(np.where(finite, ttr, np.inf))) if finite.any() else None
    return {
        'bag': replay.name,
        'source': replay.source,
        'ros1': replay.ros1,
        'config': config.path.name,
        'estimates': len(t),
        'start_stamp': t0,
        'duration': float(t[-1]) if len(t) else 0.0,
        'counts': replay.counts,
        'missing_inputs': replay.missing,
        'estimator_errors': replay.errors,
        'skipped_topics': replay.skipped,
        'peak_ltr': _peak(t, tab['ltr']),
        'min_ttr': {'value': float(ttr[k_ttr]) if k_ttr is not None else None,
                    't': float(t[k_ttr]) if k_ttr is not None else None},
        'peak_roll': _peak(t, tab['roll']),
        'peak_lateral_acceleration': _peak(t, tab['lateral_acceleration']),
        'peak_force': {axis: _peak(t, tab[f'force_{axis}']) for axis in 'xyz'},
        'peak_moment': {axis: _peak(t, tab[f'moment_{axis}']) for axis in 'xyz'},
        'max_level': Level(int(risky.max()) if len(risky) else Level.OK).name,
        'warning_intervals': intervals,
        'time_at_level': time_at,
        'imu_only_fraction': float(np.mean(tab['imu_only'])) if len(t) else None,
        'level_changes': len(replay.changes),
        'health': replay.health,
    }


def write_products(folder: Path, replay: ReplayResult, config: Config, *,
                   table_format: str = 'csv', plots: bool = True) -> dict:
    """Write ``table.csv``/``.parquet``, ``summary.json`` and ``replay.png`` into ``folder``.

    Returns:
        The summary.
    """
    write_table(folder / 'table', replay.table, table_format=table_format)
    summary = summarise(replay, config)
    write_json(folder / 'summary.json', summary)
    if plots:
        from tank_slosh_ros.bag.plotting import plot_replay

        plot_replay(folder / 'replay.png', replay.table, summary['warning_intervals'],
                    title=f'{replay.name}: {config.path.name}')
    return summary
