"""MCAP chunks copied whole (``bag.mcap_chunks``) and the outputs written as blocks.

The reference here is independent of this package: the MCAP specification's record layout,
Foxglove's ``mcap`` library (reader with CRC checks, and its writer for input bags of another
writer's layout), and the message-by-message path through rosbags, which must give the same
messages and the same table.
"""

import io
import struct

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from mcap.writer import CompressionType
from mcap.writer import Writer as McapFileWriter
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
from test_bag_helpers import CONFIG, synth_bag

from tank_slosh_ros.bag import mcap_chunks, topics
from tank_slosh_ros.bag import reader as reader_module
from tank_slosh_ros.bag.cdr import StampedDoublesEncoder, encode_float64, encode_float64_many
from tank_slosh_ros.bag.mcap_chunks import Chunk, message_records
from tank_slosh_ros.bag.typestore import BagError
from tank_slosh_ros.cli import main


@pytest.fixture(scope='module')
def drive(tmp_path_factory):
    return synth_bag(tmp_path_factory, 'severe')


def _replay(bag, out, *extra):
    assert main(['replay', str(bag), '--config', str(CONFIG), '--out', str(out), '--no-plots',
                 *extra]) == 0
    return out / (bag.stem if bag.is_file() else bag.name)


def _result_file(folder):
    return next((folder / f'{folder.name}_result').glob('*.mcap'))


def _records(path):
    """Every message of an MCAP file as read by Foxglove's library, CRCs checked."""
    with path.open('rb') as fh:
        reader = make_reader(fh, validate_crcs=True)
        summary = reader.get_summary()
        out = sorted((channel.topic, message.log_time, message.publish_time, message.sequence,
                      message.data) for _, channel, message in reader.iter_messages())
    assert summary is not None and summary.statistics is not None
    assert summary.statistics.message_count == len(out)
    return out


@pytest.fixture(scope='module')
def both_paths(drive, tmp_path_factory):
    """The drive replayed with its chunks copied and, forced, message by message.

    Message by message with every input decoded on its own, as a bag of another storage
    whose types this package has no block decoder for (``InputBag._block_readers`` empty).
    """
    out = tmp_path_factory.mktemp('paths')
    fast = _replay(drive, out / 'chunks')
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(mcap_chunks, 'indexed_mcap', lambda reader: None)
        mp.setattr(reader_module.InputBag, '_block_readers', lambda self: {})
        slow = _replay(drive, out / 'messages')
    return fast, slow


def test_batches_of_messages_give_what_single_messages_give(drive, both_paths, tmp_path):
    # A bag without chunks (sqlite3, a non-indexed MCAP) is decoded BATCH messages at a time:
    # here 500 (the drive has several thousand: many batches and a short last one).  The
    # table, summary and result bag are those of the message-by-message path, to the byte.
    _, slow = both_paths
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(mcap_chunks, 'indexed_mcap', lambda reader: None)
        mp.setattr(reader_module, 'BATCH', 500)
        batched = _replay(drive, tmp_path / 'batches')
    with AnyReader([drive]) as reader:
        assert sum(c.msgcount for c in reader.connections) > 4 * 500
    for name in ('table.csv', 'summary.json'):
        assert (batched / name).read_bytes() == (slow / name).read_bytes(), name
    assert _records(_result_file(batched)) == _records(_result_file(slow))


def test_rows_of_several_lengths_are_decoded_a_length_at_a_time():
    raws = [b'ab', b'xyz', b'cd', b'uvw', b'ef']

    def read(rows):
        if rows.shape[1] == 3:
            return None                        # declined: these stay serialised
        return [(bytes(r).decode(),) for r in rows]

    assert reader_module._decoded_rows(raws, read) == [('ab',), None, ('cd',), None, ('ef',)]


def test_chunk_copy_gives_the_messages_and_table_of_the_message_path(both_paths):
    fast, slow = both_paths
    for name in ('table.csv', 'summary.json'):
        assert (fast / name).read_bytes() == (slow / name).read_bytes(), name
    a, b = _records(_result_file(fast)), _records(_result_file(slow))
    assert a == b
    meta = [_result_file(f).parent / 'metadata.yaml' for f in (fast, slow)]
    assert meta[0].read_bytes() == meta[1].read_bytes()     # counts, start, duration
    assert {t for t, *_ in a} >= {topics.OUT_WRENCH, topics.OUT_LTR, topics.OUT_TTR,
                                  topics.OUT_STATUS, '/imu/data'}
    # rosbags reads the copy in log order with its metadata.yaml's counts.
    with AnyReader([_result_file(fast).parent]) as reader:
        times = [ns for _, ns, _ in reader.messages()]
        counts = {c.topic: c.msgcount for c in reader.connections}
    assert times == sorted(times) and len(times) == len(a)
    assert counts == {t: sum(1 for r in a if r[0] == t) for t in counts}


def test_validate_reads_the_same_truth_from_chunks(drive, tmp_path):
    reports = []
    for name, forced in (('chunks', False), ('messages', True)):
        with pytest.MonkeyPatch.context() as mp:
            if forced:
                mp.setattr(mcap_chunks, 'indexed_mcap', lambda reader: None)
            assert main(['validate', str(drive), '--config', str(CONFIG), '--out',
                         str(tmp_path / name), '--no-plots']) == 0
        reports.append((tmp_path / name / drive.name / 'report.json').read_bytes())
    assert reports[0] == reports[1] and b'"lead_min": ' in reports[0]


def test_a_result_bag_replays_again_with_its_outputs_replaced(both_paths, tmp_path):
    fast, _ = both_paths
    again = _replay(_result_file(fast).parent, tmp_path)
    assert (again / 'table.csv').read_bytes() == (fast / 'table.csv').read_bytes()
    assert _records(_result_file(again)) == _records(_result_file(fast))


def _copy_with_mcap_library(src, dst, compression):
    """``src``'s messages in a bare ``.mcap`` file from Foxglove's writer (CRCs on)."""
    with AnyReader([src]) as reader, dst.open('wb') as fh:
        writer = McapFileWriter(fh, chunk_size=64 * 1024, compression=compression)
        writer.start(profile='ros2', library='test')
        ids = {}
        for conn in reader.connections:
            schema = writer.register_schema(conn.msgtype, 'ros2msg', conn.msgdef.data.encode())
            ids[conn.id] = writer.register_channel(conn.topic, 'cdr', schema)
        for conn, ns, raw in reader.messages():
            writer.add_message(ids[conn.id], ns, raw, ns, sequence=7)
        writer.finish()


@pytest.mark.parametrize('compression', [CompressionType.ZSTD, CompressionType.LZ4,
                                         CompressionType.NONE])
def test_a_bag_of_another_mcap_writer_replays_the_same(drive, both_paths, tmp_path,
                                                      compression):
    fast, _ = both_paths
    bag = tmp_path / 'other.mcap'
    _copy_with_mcap_library(drive, bag, compression)
    folder = _replay(bag, tmp_path / 'out')
    assert (folder / 'table.csv').read_bytes() == (fast / 'table.csv').read_bytes()
    copied = [r for r in _records(_result_file(folder)) if r[0] == '/imu/data']
    assert copied and all(r[3] == 7 for r in copied)     # its records taken as they are


def _rewrite(src, dst, storage, compression=None):
    """``src``'s messages in a rosbag2 folder written by rosbags' own ``Writer``."""
    writer = Writer(dst, version=9, storage_plugin=storage)
    if compression is not None:
        writer.set_compression(compression, CompressionFormat.ZSTD)
    with AnyReader([src]) as reader, writer:
        ids = {c.id: writer.add_connection(c.topic, c.msgtype, msgdef=c.msgdef.data,
                                           rihs01=c.digest) for c in reader.connections}
        for conn, ns, raw in reader.messages():
            writer.write(ids[conn.id], ns, raw)


def _chunked(bag):
    with AnyReader([bag]) as reader:
        indexed = mcap_chunks.indexed_mcap(reader)
        if indexed is None:
            return None
        topics_by_id = {cid: c.topic for cid, c in indexed.connections.items()}
        return sum(len(chunk) for chunk in indexed.chunks()), sorted(topics_by_id.values())


def test_the_chunk_path_is_taken_exactly_where_it_applies(drive, tmp_path):
    """An MCAP file with a summary, in a folder or bare and with any chunk compression, is
    read a chunk at a time (every message, each channel matched to its connection); sqlite3,
    messages compressed one by one and a compressed file go message by message (``None``)."""
    with AnyReader([drive]) as reader:
        total = sum(c.msgcount for c in reader.connections)
        names = sorted(c.topic for c in reader.connections)
    assert _chunked(drive) == (total, names)                     # synth's folder
    for compression in (CompressionType.ZSTD, CompressionType.LZ4):
        bare = tmp_path / f'{compression.name}.mcap'
        _copy_with_mcap_library(drive, bare, compression)
        assert _chunked(bare) == (total, names), compression
    _rewrite(drive, tmp_path / 'rosbags', StoragePlugin.MCAP)
    assert _chunked(tmp_path / 'rosbags') == (total, names)
    _rewrite(drive, tmp_path / 'db3', StoragePlugin.SQLITE3)
    assert _chunked(tmp_path / 'db3') is None
    _rewrite(drive, tmp_path / 'storage', StoragePlugin.MCAP, CompressionMode.STORAGE)
    assert _chunked(tmp_path / 'storage') == (total, names)      # zstd chunks
    for mode in (CompressionMode.MESSAGE, CompressionMode.FILE):
        _rewrite(drive, tmp_path / mode.name, StoragePlugin.MCAP, mode)
        assert _chunked(tmp_path / mode.name) is None, mode


def test_a_chunk_failing_its_crc_is_a_clear_error(drive, tmp_path, capsys):
    bag = tmp_path / 'other.mcap'
    _copy_with_mcap_library(drive, bag, CompressionType.NONE)
    data = bytearray(bag.read_bytes())
    data[_last_record_byte_of_first_chunk(bytes(data))] ^= 0x01   # only the CRC tells
    bag.write_bytes(bytes(data))
    assert main(['replay', str(bag), '--config', str(CONFIG), '--out', str(tmp_path / 'o'),
                 '--no-plots']) == 2          # a bag failed
    err = capsys.readouterr().err
    assert 'CRC' in err and err.count('\n') == 1
    assert not (tmp_path / 'o' / 'other').exists()


def _last_record_byte_of_first_chunk(data):
    """The last byte of the first chunk's (uncompressed) records: a message's data."""
    chunk = make_reader(io.BytesIO(data)).get_summary().chunk_indexes[0]
    at = chunk.chunk_start_offset + 1 + 8 + 8 + 8 + 8 + 4     # op, length, times, size, CRC
    (n,) = struct.unpack_from('<I', data, at)                  # compression name
    (size,) = struct.unpack_from('<Q', data, at + 4 + n)       # records length
    return at + 4 + n + 8 + size - 1


def test_message_records_are_the_specifications_records():
    t = np.array([5, 7, 7], dtype=np.uint64)
    a = np.arange(6, dtype=np.uint8).reshape(3, 2)
    b = np.arange(9, dtype=np.uint8).reshape(3, 3) + 100
    chunk = message_records(t, [(3, a), (9, b)])
    expected = b''.join(struct.pack('<BQHIQQ', 5, 22 + len(d), cid, 0, int(ns), int(ns))
                        + d.tobytes()
                        for ns, ra, rb in zip(t, a, b, strict=True)
                        for cid, d in ((3, ra), (9, rb)))
    assert chunk.body == expected
    assert chunk.channel.tolist() == [3, 9, 3, 9, 3, 9]
    assert chunk.back_to_back()
    assert [chunk.data(i) for i in range(6)] == [bytes(a[0]), bytes(b[0]), bytes(a[1]),
                                                 bytes(b[1]), bytes(a[2]), bytes(b[2])]
    assert chunk.counts() == {3: 3, 9: 3}


def test_with_channels_drops_renumbers_and_closes_gaps():
    records = message_records(np.array([1, 2], dtype=np.uint64),
                              [(1, np.full((2, 2), 1, np.uint8)),
                               (2, np.full((2, 3), 2, np.uint8))])
    schema = b'\x03' + struct.pack('<Q', 4) + b'abcd'          # a record that is not a message
    body = schema + records.body
    chunk = Chunk(body, records.channel, records.log_time, records.offset + len(schema),
                  records.size, 0)
    assert not chunk.back_to_back()
    same = chunk.with_channels({1: 1, 2: 2})
    assert same.body == records.body and same.back_to_back()
    only = chunk.with_channels({2: 5})
    assert only.channel.tolist() == [5, 5] and only.back_to_back()
    assert [only.data(i) for i in range(2)] == [b'\x02\x02\x02'] * 2
    assert only.body == message_records(np.array([1, 2], dtype=np.uint64),
                                        [(5, np.full((2, 3), 2, np.uint8))]).body
    assert records.with_channels({1: 1, 2: 2}) is records


def test_messages_the_indexes_leave_out_are_found_and_damage_is_an_error():
    records = message_records(np.array([1, 2, 3], dtype=np.uint64),
                              [(4, np.full((3, 2), 7, np.uint8))])
    schema = b'\x03' + struct.pack('<Q', 3) + b'abc'
    body = schema + records.body
    indexed = records.offset[[0, 2]] + len(schema)             # the middle one not indexed
    chunk = mcap_chunks._checked(body, indexed, 0, 'chunk')
    assert chunk.body == records.body and chunk.log_time.tolist() == [1, 2, 3]
    with pytest.raises(BagError, match='overruns'):
        mcap_chunks._checked(body[:-1], indexed[:1], 0, 'chunk')    # the last record cut
    with pytest.raises(BagError, match='not a message'):
        mcap_chunks._checked(body, np.array([0]), 0, 'chunk')       # points at the schema


finite_or_not = st.floats(allow_nan=True, allow_infinity=True, width=64)


@settings(max_examples=50, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 2**31 * 10**9 - 1),
                          st.lists(finite_or_not, min_size=8, max_size=8)),
                min_size=1, max_size=20),
       st.sampled_from(['base_link', '', 'a_much_longer_frame_name']))
def test_block_encoders_give_the_bytes_of_the_message_encoders(rows, frame):
    ns = np.array([r[0] for r in rows], dtype=np.int64)
    values = np.array([r[1] for r in rows], dtype=float)
    encoder, state = StampedDoublesEncoder(frame, 6), StampedDoublesEncoder(frame, 3)
    wrench = encoder.encode_many(ns, values[:, :6])
    states = state.encode_many(ns, values[:, 5:8])
    floats = encode_float64_many(values[:, 6])
    for i, (stamp, v) in enumerate(rows):
        assert wrench[i].tobytes() == encoder.encode(stamp, v[:6])
        assert states[i].tobytes() == state.encode(stamp, v[5:8])
        assert floats[i].tobytes() == encode_float64(v[6])
