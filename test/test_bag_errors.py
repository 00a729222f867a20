"""Bad input to ``replay`` and ``validate``: one clear line per bag, non-zero exit, no debris."""

import shutil
from binascii import crc32

import pytest
from bag_damage import chunk_crcs_zeroed, damaged_bag
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
from test_bag_helpers import CONFIG, MILD, synth_bag

from tank_slosh_ros.cli import main

STORE = get_typestore(Stores.ROS2_JAZZY)


@pytest.fixture(scope='module')
def good(tmp_path_factory):
    return synth_bag(tmp_path_factory, 'good', spec=MILD)


@pytest.fixture(scope='module')
def good_sqlite(tmp_path_factory):
    return synth_bag(tmp_path_factory, 'good_sqlite', spec=MILD, storage='sqlite3')


def _copy(bag, dst):
    shutil.copytree(bag, dst)
    return dst


def _truncated(good, dst):
    _copy(good, dst)
    data = next(dst.glob('*.mcap'))
    data.write_bytes(data.read_bytes()[: data.stat().st_size // 2])
    return dst


def _corrupt_sqlite(good_sqlite, dst):
    _copy(good_sqlite, dst)
    db = next(dst.glob('*.db3'))
    raw = bytearray(db.read_bytes())
    raw[100:4000] = b'\xff' * 3900
    db.write_bytes(bytes(raw))
    return dst


def _bag(dst, topics_types, messages=()):
    with Writer(dst, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conns = {t: w.add_connection(t, m, typestore=STORE) for t, m in topics_types.items()}
        for topic, ns, raw in messages:
            w.write(conns[topic], ns, raw)
    return dst


def _replay(*bags, out, extra=()):
    return main(['replay', *map(str, bags), '--config', str(CONFIG), '--out', str(out),
                 '--no-plots', *extra])


def _one_line(capsys, *needles):
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    for needle in needles:
        assert needle in err[0], err[0]
    return err[0]


def _no_debris(out):
    assert not [p for p in out.rglob('*') if p.name.startswith('.')], list(out.rglob('.*'))


def test_truncated_mcap(good, tmp_path, capsys):
    bag = _truncated(good, tmp_path / 'cut')
    assert _replay(bag, out=tmp_path / 'out') == 2
    _one_line(capsys, str(bag), 'error: cannot')
    assert not (tmp_path / 'out' / 'cut').exists()
    _no_debris(tmp_path / 'out')


@pytest.mark.parametrize('how', ['crc', f'length={2**64 - 1}', 'length=100'])
def test_issue12_synth_writes_chunk_crcs_and_a_damaged_chunk_fails(good, tmp_path, capsys,
                                                                   how):
    """Item 15: ``synth`` wrote CRC 0 (a flipped bit went unnoticed); now every chunk carries
    the CRC-32 of its records, and a replay of a damaged chunk fails with one line."""
    chunks, _ = chunk_crcs_zeroed(next(good.glob('*.mcap')).read_bytes())
    assert chunks and all(crc == crc32(body) != 0 for crc, body in chunks)
    bag = damaged_bag(good, tmp_path / 'damaged', how)
    assert _replay(bag, out=tmp_path / 'out') == 2
    _one_line(capsys, str(bag), 'cannot read')
    assert not (tmp_path / 'out' / 'damaged').exists()
    _no_debris(tmp_path / 'out')


def test_corrupt_sqlite(good_sqlite, tmp_path, capsys):
    bag = _corrupt_sqlite(good_sqlite, tmp_path / 'broken')
    assert _replay(bag, out=tmp_path / 'out') == 2
    _one_line(capsys, str(bag), 'error: cannot')
    assert not (tmp_path / 'out' / 'broken').exists()
    _no_debris(tmp_path / 'out')


def test_empty_bags(tmp_path, capsys):
    no_messages = _bag(tmp_path / 'silent', {'/imu/data': 'sensor_msgs/msg/Imu'})
    no_topics = _bag(tmp_path / 'void', {})
    assert _replay(no_messages, out=tmp_path / 'out') == 2
    _one_line(capsys, 'no messages on the IMU topic /imu/data')
    assert _replay(no_topics, out=tmp_path / 'out') == 2
    _one_line(capsys, 'no IMU topic /imu/data (topics: none')
    _no_debris(tmp_path / 'out')


def test_missing_and_mismatched_topics(good, tmp_path, capsys):
    assert _replay(good, out=tmp_path / 'out', extra=['--topic-imu', '/imu/raw']) == 2
    line = _one_line(capsys, 'no IMU topic /imu/raw', '--topic-imu')
    assert '/odom (nav_msgs/msg/Odometry)' in line       # lists what the bag has
    assert _replay(good, out=tmp_path / 'out', extra=['--topic-imu', 'odom']) == 2
    _one_line(capsys, 'topic /odom has type nav_msgs/msg/Odometry, expected '
                      'sensor_msgs/msg/Imu for imu')
    assert _replay(good, out=tmp_path / 'out', extra=['--speed-message', 'twist_stamped']) == 2
    _one_line(capsys, 'expected geometry_msgs/msg/TwistStamped for speed')
    assert not (tmp_path / 'out' / 'good').exists()


def test_unknown_typestore_and_msg_dir(good, tmp_path, capsys):
    assert _replay(good, out=tmp_path / 'out', extra=['--msg-dir', str(tmp_path / 'nope')]) == 2
    _one_line(capsys, 'not a folder')
    bad = tmp_path / 'defs' / 'my_pkg' / 'msg'
    bad.mkdir(parents=True)
    (bad / 'Broken.msg').write_text('int32[ x\n')
    assert _replay(good, out=tmp_path / 'out', extra=['--msg-dir', str(tmp_path / 'defs')]) == 2
    _one_line(capsys, 'Broken.msg: cannot parse message definition')
    with pytest.raises(SystemExit):       # argparse: not one of the choices
        _replay(good, out=tmp_path / 'out', extra=['--typestore', 'ros2_latest'])


def test_unwritable_output_and_missing_paths(good, tmp_path, capsys):
    blocker = tmp_path / 'file'
    blocker.write_text('not a folder')
    assert _replay(good, out=blocker / 'out') == 2
    _one_line(capsys, 'cannot write into')
    assert _replay(tmp_path / 'no_such_bag', out=tmp_path / 'out') == 2
    _one_line(capsys, 'no_such_bag: no such bag')
    empty = tmp_path / 'empty_folder'
    empty.mkdir()
    assert _replay(empty, out=tmp_path / 'out') == 2
    _one_line(capsys, 'empty_folder: not a bag')


def test_issue12_a_missing_path_or_empty_folder_does_not_stop_a_fleet(good, tmp_path, capsys):
    """Item 11: the bad paths fail one line each, the good bag among them is replayed."""
    empty = tmp_path / 'empty_folder'
    empty.mkdir()
    out = tmp_path / 'out'
    assert main(['replay', str(tmp_path / 'no_such_bag'), str(good), str(empty), '--config',
                 str(CONFIG), '--out', str(out), '--no-plots']) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and any('no such bag' in e for e in err) \
        and any('not a bag' in e for e in err)
    assert (out / good.name / 'summary.json').is_file()


def test_folder_with_bad_bags_among_good_ones(good, good_sqlite, tmp_path, capsys):
    fleet = tmp_path / 'fleet'
    fleet.mkdir()
    _copy(good, fleet / 'a_good')
    _truncated(good, fleet / 'b_truncated')
    _bag(fleet / 'c_empty', {'/imu/data': 'sensor_msgs/msg/Imu'})
    (fleet / 'd_notes.txt').write_text('not a bag')            # ignored: not a bag
    (fleet / 'e_broken.bag').write_bytes(b'#ROSBAG V2.0\n' + b'\0' * 64)
    _corrupt_sqlite(good_sqlite, fleet / 'f_corrupt')
    out = tmp_path / 'out'
    assert _replay(fleet, out=out, extra=['--jobs', '2']) == 2
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    assert len(err) == 4, err
    assert sorted(line.split(':')[0] for line in err) == sorted(
        str(fleet / n) for n in ('b_truncated', 'c_empty', 'e_broken.bag', 'f_corrupt'))
    assert (out / 'a_good' / 'table.csv').is_file()
    assert sorted(p.name for p in out.iterdir()) == ['a_good', 'fleet.csv', 'fleet.md']
    rows = (out / 'fleet.csv').read_text().splitlines()
    assert rows[1].startswith('a_good,ok,')                     # good first, failed last
    assert sum(',failed,' in r for r in rows) == 4
    assert '| a_good | ok |' in captured.out


def test_validate_needs_truth_and_valid_conditions(tmp_path, capsys, good):
    imu_only = tmp_path / 'imu_only'
    from rosbags.rosbag2 import Reader

    with Reader(good) as reader:
        imu = [c for c in reader.connections if c.topic == '/imu/data']
        msgs = [(c.topic, ns, raw) for c, ns, raw in reader.messages(connections=imu)]
    _bag(imu_only, {'/imu/data': 'sensor_msgs/msg/Imu'}, msgs)
    args = ['validate', str(imu_only), '--config', str(CONFIG), '--out', str(tmp_path / 'v')]
    assert main(args) == 2
    _one_line(capsys, 'no ground truth: no topic /truth/ltr')
    assert main([*args, '--fail-if', 'ltr_rms>>0.1']) == 2
    _one_line(capsys, "--fail-if 'ltr_rms>>0.1': expected NAME OP NUMBER")
    assert main([*args, '--fail-if', 'accuracy>0.1']) == 2
    _one_line(capsys, "unknown metric 'accuracy'")
