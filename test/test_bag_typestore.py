"""A bag's types: ``typestore.bag_typestore`` against rosbags' own ``AnyReader``, and shared."""

import sqlite3

import pytest
from rosbags.highlevel import AnyReader, AnyReaderError
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from test_bag_helpers import MILD, ROS1_BAG, synth_bag

from tank_slosh_ros.bag import topics
from tank_slosh_ros.bag.reader import InputBag
from tank_slosh_ros.bag.topics import InputTopics
from tank_slosh_ros.bag.typestore import BagError, load_typestore, shared_typestore

NOTE = 'string text\nint32 count\n'


@pytest.fixture(scope='module')
def mcap_bag(tmp_path_factory):
    return synth_bag(tmp_path_factory, 'mild_types', spec=MILD)


@pytest.fixture(scope='module')
def imu_raw(mcap_bag):
    with Reader(mcap_bag) as reader:
        conn = next(c for c in reader.connections if c.topic == '/imu/data')
        return next(raw for _, _, raw in reader.messages([conn]))


def _custom_bag(path, imu_raw, *, rihs01=None, storage=StoragePlugin.MCAP):
    """A bag with one IMU message and ``my_pkg/msg/Note`` defined in the bag itself."""
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(get_types_from_msg(NOTE, 'my_pkg/msg/Note'))
    with Writer(path, version=9, storage_plugin=storage) as writer:
        imu = writer.add_connection('/imu/data', topics.IMU, typestore=store)
        writer.write(imu, 1, imu_raw)
        kwargs = {'msgdef': NOTE, 'rihs01': rihs01} if rihs01 else {'typestore': store}
        note = writer.add_connection('/note', 'my_pkg/msg/Note', **kwargs)
        msg = store.types['my_pkg/msg/Note'](text='hello', count=3)
        writer.write(note, 1, bytes(store.serialize_cdr(msg, 'my_pkg/msg/Note')))
    return path


def _same_types_as_anyreader(path, default):
    with AnyReader([path], default_typestore=default) as theirs, \
            InputBag(path, typestore=default, inputs=InputTopics()) as ours:
        assert [(c.topic, c.msgtype) for c in ours.connections] == \
            [(c.topic, c.msgtype) for c in theirs.connections]
        mine = ours.typestore
        for name, fields in theirs.typestore.fielddefs.items():
            assert mine.fielddefs[name] == fields, name
        for conn in theirs.connections:
            if theirs.is2:
                assert mine.hash_rihs01(conn.msgtype) == theirs.typestore.hash_rihs01(
                    conn.msgtype)
            else:
                assert mine.generate_msgdef(conn.msgtype) == theirs.typestore.generate_msgdef(
                    conn.msgtype)
        return mine


def test_bag_types_are_anyreaders_and_shared(mcap_bag, imu_raw, tmp_path):
    jazzy = shared_typestore()
    first = _same_types_as_anyreader(mcap_bag, jazzy)
    with InputBag(mcap_bag, typestore=jazzy, inputs=InputTopics()) as again:
        assert again.typestore is first               # built once for these definitions
    custom = _custom_bag(tmp_path / 'custom', imu_raw)
    store = _same_types_as_anyreader(custom, jazzy)
    assert store is not first and 'my_pkg/msg/Note' in store.fielddefs
    with InputBag(custom, typestore=jazzy, inputs=InputTopics()) as bag:
        conn = next(c for c in bag.connections if c.topic == '/note')
        raw = next(raw for c, _, raw in bag._reader.messages([conn]))
        assert bag.decode(conn, raw).count == 3


def test_ros1_bag_types_are_anyreaders():
    if not ROS1_BAG.exists():
        pytest.skip(f'{ROS1_BAG} not available')
    noetic = load_typestore('ros1_noetic')
    _same_types_as_anyreader(ROS1_BAG, noetic)


def test_a_bag_without_definitions_takes_the_default_store(imu_raw, tmp_path):
    bag = _custom_bag(tmp_path / 'nodefs', imu_raw, storage=StoragePlugin.SQLITE3)
    db = sqlite3.connect(next(bag.glob('*.db3')))
    db.execute('DELETE FROM message_definitions')
    db.commit()
    db.close()
    jazzy = shared_typestore()
    with InputBag(bag, typestore=jazzy, inputs=InputTopics()) as plain:
        assert 'my_pkg/msg/Note' not in plain.typestore.fielddefs
        assert topics.IMU in plain.typestore.fielddefs
    folder = tmp_path / 'msgs' / 'my_pkg' / 'msg'
    folder.mkdir(parents=True)
    (folder / 'Note.msg').write_text(NOTE)
    with_note = load_typestore(msg_dir=tmp_path / 'msgs')
    with InputBag(bag, typestore=with_note, inputs=InputTopics()) as extended:
        assert extended.typestore is not plain.typestore   # another default, another store
        assert 'my_pkg/msg/Note' in extended.typestore.fielddefs


def test_a_digest_that_does_not_match_its_definition_is_refused(imu_raw, tmp_path):
    bag = _custom_bag(tmp_path / 'wrong', imu_raw, rihs01='RIHS01_' + '0' * 64)
    with pytest.raises(AnyReaderError, match='hash mismatch'):   # what rosbags says
        AnyReader([bag]).open()
    with pytest.raises(BagError, match=r"cannot open: .*'my_pkg/msg/Note' hash mismatch"):
        InputBag(bag, typestore=shared_typestore(), inputs=InputTopics()).__enter__()
