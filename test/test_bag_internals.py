"""The rosbags internals the bag tools rely on, each named, for rosbags 0.11 (fenced <0.12).

``bag/reader.py`` overrides ``AnyReader._open`` (the hook ``AnyReader.open`` calls) to share one
type store per set of definitions; ``bag/mcap.py``'s ``ResultWriter`` packs records into
rosbags' ``McapWriter`` state.  rosbags' public API offers neither (its writer takes one
message at a time, a lookup and five writes per message; the block path is what lets a replay
keep up with reading the bag, ``benchmarks/bench_replay.py``).  A failure here names the
assumption that broke after an upgrade.  The writer's bytes are checked against rosbags' own in
``test_bag_cdr.py``.  (``bag/mcap_chunks.py`` reads MCAP chunks through the public API of
Foxglove's ``mcap`` library; no rosbags internal.)
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.storage_mcap import McapWriter, PendingChunk
from rosbags.typesys import Stores, get_typestore

from tank_slosh_ros.bag.mcap import ResultWriter
from tank_slosh_ros.bag.reader import _Reader

STORE = get_typestore(Stores.ROS2_JAZZY)


@pytest.fixture(scope='module')
def bag(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp('internals') / 'bag'
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection('/x', 'std_msgs/msg/Float64', typestore=STORE)
        for k in range(50):
            msg = STORE.types['std_msgs/msg/Float64'](data=float(k))
            writer.write(conn, 1_000_000_000 + k * 10_000_000,
                         STORE.serialize_cdr(msg, 'std_msgs/msg/Float64'))
    return path


def test_any_reader_open_calls_the_open_hook(bag):
    """``AnyReader.open`` calls ``self._open()`` once the readers are set up: ``_Reader``'s
    override runs (its type store is the shared one, the same object for a second open)."""
    calls = []

    class Probe(_Reader):
        def _open(self) -> None:
            calls.append(self)
            super()._open()

    with Probe([bag]) as first, Probe([bag]) as second:
        assert calls == [first, second], 'AnyReader.open no longer calls _open'
        assert first.typestore is second.typestore
        assert [c.topic for c in first.connections] == ['/x']


def test_mcap_writer_state_that_result_writer_packs_into(tmp_path):
    """``Writer.STORAGE_PLUGINS`` maps ``StoragePlugin.MCAP`` to ``McapWriter``, whose open
    state ``ResultWriter`` writes into: ``chunk`` (a ``PendingChunk`` of start and end time,
    ``bio`` and per-channel ``msgs``), ``bio``, ``chunks``, ``channel_stats``, ``compressor``,
    ``compression`` and the message time span; the ``Writer`` keeps ``storage``,
    ``connections``, ``compression_mode``, ``counts`` and the time span."""
    assert Writer.STORAGE_PLUGINS[StoragePlugin.MCAP] is McapWriter
    assert [f.name for f in dataclasses.fields(PendingChunk)] == [
        'message_start_time', 'message_end_time', 'bio', 'msgs']
    writer = ResultWriter(tmp_path / 'w', version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    try:
        storage = writer.storage
        assert isinstance(storage, McapWriter)
        for name in ('chunk', 'bio', 'chunks', 'channel_stats', 'compressor', 'compression',
                     'message_start_time', 'message_end_time'):
            assert hasattr(storage, name), f'McapWriter.{name}'
        assert isinstance(storage.chunk, PendingChunk)
        for name in ('storage', 'connections', 'compression_mode', 'counts', 'min_timestamp',
                     'max_timestamp'):
            assert hasattr(writer, name), f'Writer.{name}'
    finally:
        writer.close()
