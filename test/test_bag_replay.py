"""``tank-slosh replay``: outputs, stamp order, determinism, ROS 1 and definition-less bags."""

import json
import math
import sqlite3
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from test_bag_helpers import CONFIG, MILD, ROS1_BAG, synth_bag, tree_hashes

from tank_slosh_ros.bag import topics
from tank_slosh_ros.bag.messages import STATUS_NAME
from tank_slosh_ros.cli import main

NOTE_MSG = 'string text\n'


@pytest.fixture(scope='module')
def severe(tmp_path_factory):
    return synth_bag(tmp_path_factory, 'severe')


@pytest.fixture(scope='module')
def replayed(severe, tmp_path_factory):
    out = tmp_path_factory.mktemp('replay')
    assert main(['replay', str(severe), '--config', str(CONFIG), '--out', str(out / 'a')]) == 0
    assert main(['replay', str(severe), '--config', str(CONFIG), '--out', str(out / 'b')]) == 0
    return out


def _messages(path):
    out = {}
    with AnyReader([path]) as reader:
        for conn, ns, raw in reader.messages():
            out.setdefault(conn.topic, []).append((ns, reader.deserialize(raw, conn.msgtype)))
    return out


def _ns(header):
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


def test_replay_writes_result_bag_table_summary_and_plot(replayed, severe):
    folder = replayed / 'a' / 'severe'
    assert sorted(p.name for p in folder.iterdir()) == ['replay.png', 'severe_result',
                                                        'summary.json', 'table.csv']
    table = np.genfromtxt(folder / 'table.csv', delimiter=',', names=True)
    summary = json.loads((folder / 'summary.json').read_text())
    result = _messages(folder / 'severe_result')
    source = _messages(severe)
    for topic, msgs in source.items():            # every input copied
        assert len(result[topic]) == len(msgs)
    n = len(table)
    assert n == summary['estimates'] == len(result[topics.OUT_WRENCH])
    assert len(result[topics.OUT_LTR]) == len(result[topics.OUT_TTR]) == n
    # Outputs stamped with their IMU sample's exact stamp, logged at its log time.
    imu_stamps = sorted(_ns(m.header) for _, m in source['/imu/data'])
    wrench = result[topics.OUT_WRENCH]
    assert [_ns(m.header) for _, m in wrench] == imu_stamps[:n]
    assert all(m.header.frame_id == 'base_link' for _, m in wrench)
    assert np.allclose([m.wrench.force.y for _, m in wrench], table['force_y'])
    assert np.allclose([m.data for _, m in result[topics.OUT_LTR]], table['ltr'])
    statuses = result[topics.OUT_STATUS]
    assert len(statuses) == summary['level_changes'] >= 1
    status = statuses[0][1].status[0]
    assert status.name == STATUS_NAME
    assert {kv.key for kv in status.values} >= {'level', 'ltr', 'ttr', 'roll', 'force'}
    # The summary agrees with the table.
    k = int(np.argmax(np.abs(table['ltr'])))
    assert summary['peak_ltr']['value'] == pytest.approx(table['ltr'][k])
    assert summary['peak_ltr']['t'] == pytest.approx(table['t'][k])
    levels = {iv['level'] for iv in summary['warning_intervals']}
    assert levels <= {'WARN', 'ERROR', 'STALE'}
    assert summary['max_level'] in ('OK', 'WARN', 'ERROR')
    assert summary['counts']['imu'] == len(source['/imu/data'])
    assert summary['missing_inputs'] == []
    fleet = (replayed / 'a' / 'fleet.md').read_text()
    assert '| severe | ok |' in fleet


def test_replay_is_deterministic_to_the_byte(replayed):
    a, b = tree_hashes(replayed / 'a' / 'severe'), tree_hashes(replayed / 'b' / 'severe')
    assert a == b
    assert 'severe_result/severe_result.mcap' in a and 'replay.png' in a


def test_existing_output_is_refused_without_overwrite(replayed, severe, capsys):
    args = ['replay', str(severe), '--config', str(CONFIG), '--out', str(replayed / 'a')]
    before = tree_hashes(replayed / 'a' / 'severe')
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and 'exists (use --overwrite' in err[0]
    assert tree_hashes(replayed / 'a' / 'severe') == before


def test_inputs_are_applied_in_header_stamp_order(tmp_path_factory):
    # 100 ms of log-time jitter scrambles the receive order of 10 ms IMU samples.
    bag = synth_bag(tmp_path_factory, 'jitter', spec=MILD, latency=0.1, storage='sqlite3')
    with AnyReader([bag]) as reader:
        conns = [c for c in reader.connections if c.topic == '/imu/data']
        stamps = [_ns(reader.deserialize(raw, c.msgtype).header)
                  for c, _, raw in reader.messages(connections=conns)]
    assert stamps != sorted(stamps), 'the log order should differ from the stamp order'
    out = tmp_path_factory.mktemp('jitter_out')
    assert main(['replay', str(bag), '--config', str(CONFIG), '--out', str(out),
                 '--no-plots']) == 0
    table = np.genfromtxt(out / 'jitter' / 'table.csv', delimiter=',', names=True)
    assert np.all(np.diff(table['stamp']) > 0)
    assert np.allclose(table['stamp'], np.array(sorted(stamps)[:len(table)]) * 1e-9,
                       rtol=0, atol=1e-6)


def _frame_free_config(tmp_path: Path) -> Path:
    doc = yaml.safe_load(CONFIG.read_text())
    params = next(iter(doc.values()))['ros__parameters']
    params['imu'] = {'frame_id': ''}                 # the Jackal's IMU is in base_link
    path = tmp_path / 'any_frame.yaml'
    path.write_text(yaml.safe_dump(doc))
    return path


def test_ros1_bag_replays_with_topic_options(tmp_path, capsys):
    if not ROS1_BAG.exists():
        pytest.skip(f'{ROS1_BAG} not available')
    out = tmp_path / 'out'
    args = ['replay', str(ROS1_BAG), '--out', str(out), '--no-plots',
            '--topic-speed', '/jackal_velocity_controller/odom']
    assert main([*args, '--config', str(_frame_free_config(tmp_path))]) == 0
    folder = out / 'robot_localization_test2'
    summary = json.loads((folder / 'summary.json').read_text())
    assert summary['ros1'] is True
    assert summary['counts']['imu'] == 3061 and summary['counts']['speed'] == 3060
    assert summary['missing_inputs'] == ['steering', 'fill']
    assert summary['estimates'] > 3000
    result = _messages(folder / 'robot_localization_test2_result')
    assert len(result['/imu/data']) == 3061             # converted to CDR
    assert len(result['/jackal_velocity_controller/odom']) == 3060
    assert result['/imu/data'][0][1].header.frame_id == 'base_link'
    # With the shipped config (imu.frame_id imu_link) every sample is refused: one line.
    capsys.readouterr()
    assert main([*args, '--config', str(CONFIG), '--out', str(tmp_path / 'refused')]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and 'accepted none of the 3061 IMU samples' in err[0]


def _strip_definitions(src: Path, dst: Path, *, note: bool) -> None:
    """Copy ``src`` to an sqlite3 bag without definitions, optionally with a custom type."""
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(get_types_from_msg(NOTE_MSG, 'my_pkg/msg/Note'))
    with Reader(src) as reader, Writer(dst, version=9,
                                       storage_plugin=StoragePlugin.SQLITE3) as writer:
        conns = {c.id: writer.add_connection(c.topic, c.msgtype, typestore=store)
                 for c in reader.connections}
        note_conn = writer.add_connection('/note', 'my_pkg/msg/Note', typestore=store)
        for conn, ns, raw in reader.messages():
            writer.write(conns[conn.id], ns, raw)
        if note:
            msg = store.types['my_pkg/msg/Note'](text='hello')
            writer.write(note_conn, 1_704_067_200_000_000_000,
                         bytes(store.serialize_cdr(msg, 'my_pkg/msg/Note')))
    db = sqlite3.connect(next(dst.glob('*.db3')))
    db.execute('DELETE FROM message_definitions')
    db.commit()
    db.close()


def test_bag_without_definitions_and_a_custom_type(tmp_path_factory, capsys):
    src = synth_bag(tmp_path_factory, 'mild_for_nodefs', spec=MILD)
    tmp = tmp_path_factory.mktemp('nodefs')
    bag = tmp / 'nodefs'
    _strip_definitions(src, bag, note=True)
    with Reader(bag) as reader:
        assert all(c.msgdef.data == '' for c in reader.connections)
    out = tmp / 'out'
    assert main(['replay', str(bag), '--config', str(CONFIG), '--out', str(out),
                 '--no-plots']) == 0
    summary = json.loads((out / 'nodefs' / 'summary.json').read_text())
    assert summary['skipped_topics'] == {'/note': 1}     # no definition of my_pkg/msg/Note
    assert summary['estimates'] == 201
    msg_dir = tmp / 'msgs' / 'my_pkg' / 'msg'
    msg_dir.mkdir(parents=True)
    (msg_dir / 'Note.msg').write_text(NOTE_MSG)
    assert main(['replay', str(bag), '--config', str(CONFIG), '--out', str(out),
                 '--no-plots', '--overwrite', '--msg-dir', str(tmp / 'msgs')]) == 0
    summary = json.loads((out / 'nodefs' / 'summary.json').read_text())
    assert summary['skipped_topics'] == {}
    note = _messages(out / 'nodefs' / 'nodefs_result')['/note']
    assert [m.text for _, m in note] == ['hello']


def test_parquet_needs_pyarrow(severe, tmp_path, capsys):
    args = ['replay', str(severe), '--config', str(CONFIG), '--out', str(tmp_path),
            '--format', 'parquet', '--no-plots']
    try:
        import pyarrow.parquet as pq
    except ImportError:
        assert main(args) == 2
        assert 'needs pyarrow' in capsys.readouterr().err
        assert not (tmp_path / 'severe').exists()
        return
    assert main(args) == 0
    table = pq.read_table(tmp_path / 'severe' / 'table.parquet')
    assert 'ltr' in table.column_names


def test_bag_tools_run_without_rclpy(tmp_path_factory, tmp_path):
    # Nor matplotlib with --no-plots; and from the bag's samples' estimate on, the replay
    # imports no module (which plotting.import_in_background's thread relies on: the two
    # threads never wait on each other's imports).
    bag = synth_bag(tmp_path_factory, 'mild_for_rclpy', spec=MILD)
    code = ('import sys\n'
            'from tank_slosh_ros.estimator import Estimator\n'
            'seen = []\n'
            'block = Estimator.update_imu_block\n'
            'def wrapped(self, b):\n'
            '    seen.append(set(sys.modules))\n'
            '    return block(self, b)\n'
            'Estimator.update_imu_block = wrapped\n'
            'from tank_slosh_ros.cli import main\n'
            f'rc = main(["replay", {str(bag)!r}, "--config", {str(CONFIG)!r}, "--out", '
            f'{str(tmp_path)!r}, "--no-plots"])\n'
            'bad = sorted(m for m in sys.modules if m.split(".")[0] in '
            '("rclpy", "rosidl_runtime_py", "sensor_msgs", "std_msgs", "matplotlib"))\n'
            'print(rc, bad, sorted(set(sys.modules) - seen[-1]))\n')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=300, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1] == '0 [] []'


def test_the_plot_is_imported_beside_the_estimate_and_drawn_the_same(severe, replayed,
                                                                    tmp_path):
    # A fresh process: matplotlib is imported by the replay's background thread, started as
    # the bag's samples go to the estimator, and joined by the plot, which is the same to the
    # byte as the one drawn in this process (matplotlib imported the ordinary way, or by
    # that thread: either way the same figure must come out).
    code = ('import sys\n'
            'from tank_slosh_ros.bag import plotting\n'
            'from tank_slosh_ros.estimator import Estimator\n'
            'seen = []\n'
            'block = Estimator.update_imu_block\n'
            'def wrapped(self, b):\n'
            '    seen.append(plotting._importing is not None)\n'
            '    return block(self, b)\n'
            'Estimator.update_imu_block = wrapped\n'
            'before = "matplotlib" in sys.modules\n'
            'from tank_slosh_ros.cli import main\n'
            f'rc = main(["replay", {str(severe)!r}, "--config", {str(CONFIG)!r}, "--out", '
            f'{str(tmp_path)!r}])\n'
            'done = plotting._importing is not None and not plotting._importing.is_alive()\n'
            'print(rc, before, seen[-1], done)\n')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=300, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1] == '0 False True True', out.stdout
    name = severe.name
    for product in ('replay.png', 'table.csv', 'summary.json'):
        assert (tmp_path / name / product).read_bytes() == \
            (replayed / 'a' / name / product).read_bytes(), product


def test_imu_gap_goes_stale_on_the_status_clock(tmp_path_factory):
    src = synth_bag(tmp_path_factory, 'mild_for_gap', spec=MILD)
    bag = tmp_path_factory.mktemp('gap') / 'gap'
    store = get_typestore(Stores.ROS2_JAZZY)
    start = 1_704_067_200_000_000_000
    with Reader(src) as reader, Writer(bag, version=9,
                                       storage_plugin=StoragePlugin.MCAP) as writer:
        conns = {c.id: writer.add_connection(c.topic, c.msgtype, typestore=store)
                 for c in reader.connections}
        for conn, ns, raw in reader.messages():
            if conn.topic == '/imu/data' and start + 0.8e9 <= ns < start + 1.6e9:
                continue                            # 0.8 s without IMU (timeout 0.5 s)
            writer.write(conns[conn.id], ns, raw)
    out = tmp_path_factory.mktemp('gap_out')
    assert main(['replay', str(bag), '--config', str(CONFIG), '--out', str(out),
                 '--no-plots']) == 0
    summary = json.loads((out / 'gap' / 'summary.json').read_text())
    stale = [iv for iv in summary['warning_intervals'] if iv['level'] == 'STALE']
    assert len(stale) == 1
    # Last sample before the gap at ~0.79 s; the status clock (10 Hz) sees the timeout at
    # the first tick after 1.29 s, and the next sample (~1.6 s) ends it.
    assert stale[0]['start'] == pytest.approx(1.3, abs=0.02)
    assert stale[0]['end'] == pytest.approx(1.6, abs=0.02)
    statuses = _messages(out / 'gap' / 'gap_result')[topics.OUT_STATUS]
    levels = [m.status[0].level for _, m in statuses]
    assert 3 in levels and levels[levels.index(3) + 1] != 3


def test_table_csv_reads_back_exactly_with_repr_digits(tmp_path):
    """write_table over several blocks: every double back bit for bit, in repr's digits.

    Decimal(text) is the exact value the text denotes, so ``Decimal(cell) == Decimal(repr(v))``
    says the cell has repr's (shortest round-trip) digits, whatever its layout.
    """
    import csv
    from decimal import Decimal

    from tank_slosh_ros.bag import outputs

    rng = np.random.default_rng(3)
    n = 2 * outputs._CSV_BLOCK + 17
    wide = rng.normal(size=n) * 10.0 ** rng.integers(-30, 30, n)
    wide[:12] = [0.0, -0.0, 1e-5, 2.5e-5, 9.99e-5, 1e-4, 1e16, 5e-324, 1.7976931348623157e308,
                 -np.inf, 0.1, 1 / 3]
    table = {'stamp': 1.7e9 + np.arange(n) * 0.005, 'ltr': rng.normal(size=n), 'wide': wide,
             'ttr': np.where(rng.random(n) < 0.5, np.inf, rng.random(n)),
             'level': rng.integers(0, 4, n), 'fill_0': np.full(n, np.nan)}
    written = outputs.write_table(tmp_path / 'table', table)
    data = written.read_bytes()
    assert data.startswith(b'stamp,ltr,wide,ttr,level,fill_0\r\n') and data.endswith(b'\r\n')
    assert data.count(b'\r\n') == n + 1 and b'\n' not in data.replace(b'\r\n', b'')
    with written.open(newline='', encoding='utf-8') as fh:
        rows = list(csv.reader(fh))[1:]
    assert len(rows) == n
    for k, (name, column) in enumerate(table.items()):
        cells = [row[k] for row in rows]
        if column.dtype.kind == 'i':
            assert cells == [str(v) for v in column.tolist()], name
            continue
        back = np.array([float(c) for c in cells])
        assert np.array_equal(back.view(np.int64), column.view(np.int64)), name   # bits
        for cell, value in zip(cells, column.tolist(), strict=True):
            if math.isfinite(value):
                assert Decimal(cell) == Decimal(repr(value)), (cell, value)
            else:
                assert cell == repr(value)
    back = np.genfromtxt(written, delimiter=',', names=True)   # as a user reads it
    assert np.array_equal(back['ltr'], table['ltr']) and np.array_equal(back['ttr'], table['ttr'])
