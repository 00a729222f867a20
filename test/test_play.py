"""``tank-slosh play``: bag reading, type checks, absolute scheduling, live publishing."""

from __future__ import annotations

import os
import signal
import statistics
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from bag_damage import damaged_bag

from tank_slosh_ros.playback.schedule import (
    CLOCK,
    Schedule,
    clock_ticks,
    events,
    wait_until,
)
from tank_slosh_ros.playback.source import (
    BagSource,
    PlaybackError,
    normalise_topic,
    parse_remaps,
)

T0 = 1_700_000_000_000_000_000  # ns: bag start of the test bags
DOMAIN = 120 + os.getpid() % 60


def _imu(store, k: int, **header):
    t = store.types
    stamp = T0 + k * 5_000_000
    return t['sensor_msgs/msg/Imu'](
        header=t['std_msgs/msg/Header'](
            stamp=t['builtin_interfaces/msg/Time'](sec=stamp // 10**9, nanosec=stamp % 10**9),
            frame_id='imu_link', **header),
        orientation=t['geometry_msgs/msg/Quaternion'](x=0.0, y=0.0, z=0.0, w=1.0),
        orientation_covariance=np.full(9, -1.0),
        angular_velocity=t['geometry_msgs/msg/Vector3'](x=0.0, y=0.0, z=0.001 * k),
        angular_velocity_covariance=np.zeros(9),
        linear_acceleration=t['geometry_msgs/msg/Vector3'](x=0.0, y=0.01 * k, z=9.81),
        linear_acceleration_covariance=np.zeros(9))


def write_ros2_bag(path: Path, *, seconds: float = 1.0, imu_hz: float = 200.0,
                   steer_hz: float = 50.0, best_effort_imu: bool = False) -> Path:
    """A ROS 2 MCAP bag: /imu/data (Imu) and /steering_angle (Float64), log time = stamp."""
    from rosbags.interfaces import (
        Qos,
        QosDurability,
        QosHistory,
        QosLiveliness,
        QosReliability,
        QosTime,
    )
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    zero = QosTime(0, 0)
    qos = Qos(QosHistory.KEEP_LAST, 10,
              QosReliability.BEST_EFFORT if best_effort_imu else QosReliability.RELIABLE,
              QosDurability.VOLATILE, zero, zero, QosLiveliness.AUTOMATIC, zero, False)
    items = []
    for k in range(round(seconds * imu_hz) + 1):
        items.append((T0 + round(k * 1e9 / imu_hz), 'imu', k))
    for k in range(round(seconds * steer_hz) + 1):
        items.append((T0 + round(k * 1e9 / steer_hz), 'steer', k))
    items.sort()
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        imu = writer.add_connection('/imu/data', 'sensor_msgs/msg/Imu', typestore=store,
                                    offered_qos_profiles=[qos])
        steer = writer.add_connection('/steering_angle', 'std_msgs/msg/Float64',
                                      typestore=store)
        for stamp, kind, k in items:
            if kind == 'imu':
                msg = store.serialize_cdr(_imu(store, k), 'sensor_msgs/msg/Imu')
                writer.write(imu, stamp, msg)
            else:
                msg = store.types['std_msgs/msg/Float64'](data=0.001 * k)
                writer.write(steer, stamp, store.serialize_cdr(msg, 'std_msgs/msg/Float64'))
    return path


@pytest.fixture
def ros2_bag(tmp_path: Path) -> Path:
    return write_ros2_bag(tmp_path / 'drive')


# --- pure scheduling --------------------------------------------------------------------------

class FakeClock:
    """A monotonic clock whose sleeps overshoot by a fixed amount (the OS timer slack)."""

    def __init__(self, overshoot: float) -> None:
        self.now = 100.0
        self.overshoot = overshoot

    def __call__(self) -> float:
        return self.now

    def sleep(self, seconds: float) -> None:
        self.now += seconds + self.overshoot


def test_absolute_deadlines_do_not_accumulate_sleep_overshoot():
    # 60 s at 1 kHz with every sleep 0.3 ms late: relative sleeps would end 18 s late; absolute
    # deadlines keep every message within one overshoot of its due time.
    clock = FakeClock(overshoot=3e-4)
    schedule = Schedule(rate=1.0, origin_ns=T0, t0=clock())
    late = []
    for k in range(60_000):
        due = schedule.deadline(T0 + k * 1_000_000)
        assert wait_until(due, should_stop=lambda: False, clock=clock, sleep=clock.sleep)
        late.append(clock() - due)
    assert max(late) <= 3e-4 + 1e-9
    assert clock() - schedule.t0 == pytest.approx(59.999, abs=1e-3)


def test_schedule_rate_and_loop_passes():
    s = Schedule(rate=2.0, origin_ns=T0, t0=10.0)
    assert s.deadline(T0 + 3_000_000_000) == pytest.approx(11.5)
    # pass 2 of a bag whose pass lasts 4 s of bag time starts 2 * 4 / 2 = 4 s later
    assert s.deadline(T0, loop=2, period_ns=4_000_000_000) == pytest.approx(14.0)
    with pytest.raises(ValueError, match='rate'):
        Schedule(rate=0.0, origin_ns=0, t0=0.0)


def test_wait_until_stops_early():
    clock = FakeClock(0.0)
    calls = []

    def stop() -> bool:
        calls.append(clock())
        return len(calls) > 3

    assert not wait_until(clock() + 10.0, should_stop=stop, clock=clock, sleep=clock.sleep,
                          max_step=0.05)
    assert clock() == pytest.approx(100.15)  # three 50 ms steps, then the stop was seen


def test_events_merge_clock_ticks_first_on_ties_and_loop():
    msgs = [(0, 0, b'a'), (15, 1, b'b'), (20, 0, b'c')]
    out = list(events(lambda: iter(msgs), start_ns=0, end_ns=20, clock_period_ns=10))
    assert [(e.log_time, e.index) for e in out] == [
        (0, CLOCK), (0, 0), (10, CLOCK), (15, 1), (20, CLOCK), (20, 0)]
    looped = events(lambda: iter(msgs), start_ns=0, end_ns=20, loop=True)
    first7 = [next(looped) for _ in range(7)]
    assert [e.loop for e in first7] == [0, 0, 0, 1, 1, 1, 2]
    assert list(clock_ticks(5, 25, 10)) == [5, 15, 25]


def test_remap_parsing():
    assert parse_remaps(['imu/data:=/imu/raw', '/odom:=wheel_odom']) == {
        '/imu/data': '/imu/raw', '/odom': '/wheel_odom'}
    for bad in ('imu/data', ':=/x', '/x:='):
        with pytest.raises(PlaybackError, match='FROM:=TO'):
            parse_remaps([bad])
    assert normalise_topic('//a/b') == '/a/b'


# --- reading bags -----------------------------------------------------------------------------

def test_ros2_bag_plans_qos_and_bytes_pass_through(tmp_path: Path):
    from rosbags.highlevel import AnyReader

    bag = write_ros2_bag(tmp_path / 'b', best_effort_imu=True)
    with BagSource(bag, remap={'/steering_angle': '/steer'}) as source:
        plans = {p.bag_topic: p for p in source.plans}
        assert plans['/imu/data'].msgtype == 'sensor_msgs/msg/Imu'
        assert plans['/imu/data'].count == 201
        assert not plans['/imu/data'].reliable          # recorded best effort
        assert plans['/steering_angle'].topic == '/steer'
        assert source.duration == pytest.approx(1.0)
        got = list(source.messages())
    with AnyReader([bag]) as reader:
        want = [(t, bytes(raw)) for _, t, raw in reader.messages()]
    assert [(m.log_time, m.data) for m in got] == want
    assert got[0].data[:4] == b'\x00\x01\x00\x00'       # CDR little-endian encapsulation


def test_start_offset_and_topic_selection(ros2_bag: Path):
    with BagSource(ros2_bag, topics=['steering_angle']) as source:
        assert [p.bag_topic for p in source.plans] == ['/steering_angle']
        later = list(source.messages(T0 + 500_000_000))
    assert len(later) == 26 and later[0].log_time == T0 + 500_000_000
    with pytest.raises(PlaybackError, match='no topic /nope'):
        BagSource(ros2_bag, topics=['/nope'])


def test_missing_and_unreadable_bags(tmp_path: Path):
    with pytest.raises(PlaybackError, match='no such bag'):
        BagSource(tmp_path / 'absent')
    (tmp_path / 'junk').mkdir()
    (tmp_path / 'junk' / 'metadata.yaml').write_text('not: a bag\n')
    with pytest.raises(PlaybackError, match='cannot read'):
        BagSource(tmp_path / 'junk')


@pytest.mark.parametrize('how', ['crc', f'length={8 << 30}', f'length={1 << 62}',
                                 f'length={2**64 - 1}', 'length=100'])
def test_issue12_a_damaged_chunk_is_a_playback_error(ros2_bag: Path, tmp_path: Path, how):
    """Item 12: a traceback before (CRC mismatch, a length past 2^63), or a playback of 0
    messages with exit status 0 (rosbags skips the rest of a chunk whose record overruns)."""
    source = BagSource(damaged_bag(ros2_bag, tmp_path / 'damaged', how))
    with source, pytest.raises(PlaybackError, match=r'cannot read the bag|damaged: 0 of the'):
        list(source.messages())
    with BagSource(ros2_bag) as intact:
        assert len(list(intact.messages())) == sum(p.count for p in intact.plans)


def test_ros1_bag_converted_to_the_ros2_layout(tmp_path: Path):
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    ros1 = get_typestore(Stores.ROS1_NOETIC)
    jazzy = get_typestore(Stores.ROS2_JAZZY)
    path = tmp_path / 'old.bag'
    with Writer(path) as writer:
        conn = writer.add_connection('/imu/data', 'sensor_msgs/msg/Imu', typestore=ros1)
        latched = writer.add_connection('/tf_static_like', 'std_msgs/msg/String',
                                        typestore=ros1, latching=1)
        for k in range(5):
            msg = _imu(ros1, k, seq=1000 + k)           # seq: ROS 1 only, dropped in ROS 2
            writer.write(conn, T0 + k * 5_000_000, ros1.serialize_ros1(msg, conn.msgtype))
        writer.write(latched, T0, ros1.serialize_ros1(
            ros1.types['std_msgs/msg/String'](data='hello'), 'std_msgs/msg/String'))
    with BagSource(path) as source:
        plans = {p.bag_topic: p for p in source.plans}
        assert plans['/tf_static_like'].transient_local
        assert not plans['/imu/data'].transient_local
        msgs = [m for m in source.messages() if source.plans[m.index].bag_topic == '/imu/data']
    decoded = [jazzy.deserialize_cdr(m.data, 'sensor_msgs/msg/Imu') for m in msgs]
    assert [d.linear_acceleration.y for d in decoded] == pytest.approx([0.0, 0.01, 0.02,
                                                                        0.03, 0.04])
    assert decoded[3].header.frame_id == 'imu_link'
    assert decoded[3].header.stamp.nanosec == 15_000_000


def test_topic_with_a_different_recorded_definition_is_skipped(tmp_path: Path):
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    odd = get_typestore(Stores.EMPTY)
    odd.register(get_types_from_msg('float32 data', 'std_msgs/msg/Float64'))
    odd.register({k: v for k, v in store.fielddefs.items() if k.startswith('std_msgs/msg/S')})
    path = tmp_path / 'odd'
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        bad = writer.add_connection('/odd', 'std_msgs/msg/Float64', typestore=odd)
        good = writer.add_connection('/ok', 'std_msgs/msg/String', typestore=odd)
        writer.write(bad, T0, odd.serialize_cdr(odd.types['std_msgs/msg/Float64'](1.0),
                                                'std_msgs/msg/Float64'))
        writer.write(good, T0, odd.serialize_cdr(odd.types['std_msgs/msg/String']('x'),
                                                 'std_msgs/msg/String'))
    with BagSource(path) as source:
        assert [p.bag_topic for p in source.plans] == ['/ok']
        (topic, why), = source.skipped
    assert topic == '/odd' and 'float32 instead of float64' in why
    with pytest.raises(PlaybackError, match=r'nothing to publish.*float32 instead of float64'):
        BagSource(path, topics=['/odd'])


# --- live publishing --------------------------------------------------------------------------

@pytest.fixture
def ros_env(monkeypatch):
    monkeypatch.setenv('ROS_DOMAIN_ID', str(DOMAIN))
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    monkeypatch.delenv('ROS_LOCALHOST_ONLY', raising=False)


def test_live_playback_bytes_order_clock_and_drift(ros2_bag: Path, ros_env):
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rclpy.signals import SignalHandlerOptions
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Imu
    from std_msgs.msg import Float64

    from tank_slosh_ros.playback.player import Player, PlayOptions

    pub_ctx, sub_ctx = Context(), Context()
    for ctx in (pub_ctx, sub_ctx):
        rclpy.init(args=[], context=ctx, domain_id=DOMAIN,
                   signal_handler_options=SignalHandlerOptions.NO)
    received: dict[str, list] = {'/imu/data': [], '/steer': [], '/clock': []}
    sub_node = rclpy.create_node('probe', context=sub_ctx)
    best_effort = QoSProfile(depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT)
    for topic, cls in (('/imu/data', Imu), ('/steer', Float64)):
        sub_node.create_subscription(
            cls, topic, lambda raw, t=topic: received[t].append((time.monotonic(), raw)),
            best_effort if topic == '/imu/data' else 1000, raw=True)
    sub_node.create_subscription(Clock, '/clock', lambda m: received['/clock'].append(
        m.clock.sec * 10**9 + m.clock.nanosec), 1000)
    executor = SingleThreadedExecutor(context=sub_ctx)
    executor.add_node(sub_node)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    rate = 2.0
    try:
        with BagSource(ros2_bag, remap={'/steering_angle': '/steer'}) as source:
            player = Player(source, context=pub_ctx, options=PlayOptions(
                rate=rate, clock_hz=100.0, wait_for=['/imu/data', '/steer']))
            try:
                stats = player.run()
            finally:
                player.close()
            expected = {}
            for m in source.messages():
                expected.setdefault(source.plans[m.index].topic, []).append(
                    (m.log_time, m.data))
        end = time.monotonic() + 5.0
        while time.monotonic() < end and (len(received['/imu/data']) < 201
                                          or len(received['/steer']) < 51):
            time.sleep(0.01)
    finally:
        executor.shutdown()
        sub_node.destroy_node()
        for ctx in (pub_ctx, sub_ctx):
            rclpy.try_shutdown(context=ctx)
    assert not stats.interrupted and stats.published == {'/imu/data': 201, '/steer': 51}
    for topic in ('/imu/data', '/steer'):
        assert [raw for _, raw in received[topic]] == [d for _, d in expected[topic]]
    assert received['/clock'] == [T0 + k * 10_000_000 for k in range(101)]
    # drift: the arrival time against the bag's schedule at the end vs. the start (medians of
    # 20 messages, robust to a single late wake-up on a loaded machine)
    times = [t for t, _ in received['/imu/data']]
    offsets = [t - (log - T0) / (rate * 1e9)
               for t, (log, _) in zip(times, expected['/imu/data'], strict=True)]
    drift = statistics.median(offsets[-20:]) - statistics.median(offsets[:20])
    assert abs(drift) < 1e-3


def _play_cli(*args: str, env: dict) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, '-m', 'tank_slosh_ros.cli', 'play', *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)


def test_cli_sigint_and_sigterm_end_cleanly(tmp_path: Path, ros_env):
    bag = write_ros2_bag(tmp_path / 'long', seconds=1.0, imu_hz=50.0, steer_hz=10.0)
    for sig in (signal.SIGINT, signal.SIGTERM):
        proc = _play_cli(str(bag), '--loop', '--clock', env=dict(os.environ))
        try:
            line = proc.stdout.readline()
            assert line.startswith('playing ')
            time.sleep(1.5)
            proc.send_signal(sig)
            out, err = proc.communicate(timeout=10)
        finally:
            proc.kill()
        assert proc.returncode == 0, err
        assert 'stopped:' in out and 'Traceback' not in err


def test_cli_bad_input_is_one_line_and_exit_2(tmp_path: Path, ros2_bag: Path, ros_env):
    cases = [
        ([str(tmp_path / 'none')], 'no such bag'),
        ([str(ros2_bag), '--rate', '-1'], '--rate must be in (0, 1000]'),
        ([str(ros2_bag), '--start-offset', '5'], 'past the end of the bag'),
        ([str(ros2_bag), '--remap', 'x'], 'FROM:=TO'),
        # issue 12 item 14: an OverflowError, a traceback and a playback that never ended
        ([str(ros2_bag), '--start-offset', '1e308'], '--start-offset must be in [0, 1e+06]'),
        ([str(ros2_bag), '--remap', '/imu/data:=/bad name!'], 'not a valid ROS 2 topic name'),
        ([str(ros2_bag), '--clock', '1e9'], '--clock must be a rate in (0, 10000] Hz'),
        ([str(ros2_bag), '--wait-for', '/imu/data', '--wait-timeout', '0.2'],
         'no subscriber on /imu/data'),
        ([str(ros2_bag), '--delay', 'nan'], '--delay must be in [0, 1e+06] s'),
        # issue 12 item 12: tracebacks before
        ([str(damaged_bag(ros2_bag, tmp_path / 'crc', 'crc'))], 'Chunk checksum mismatch'),
        ([str(damaged_bag(ros2_bag, tmp_path / 'max', f'length={2**64 - 1}'))],
         'cannot read the bag after 0 messages'),
    ]
    for args, message in cases:
        proc = _play_cli(*args, env=dict(os.environ))
        _, err = proc.communicate(timeout=30)
        assert proc.returncode == 2, (args, err)
        assert message in err and len(err.strip().splitlines()) == 1, err
