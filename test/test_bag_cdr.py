"""The fixed CDR layouts and the MCAP writer against rosbags, byte for byte and value for value."""

import math
import random
import struct
from binascii import crc32

import numpy as np
import pytest
from bag_damage import chunk_crcs_zeroed
from rosbags.rosbag2 import StoragePlugin, Writer, WriterError
from rosbags.serde import SerdeError
from rosbags.typesys import Stores, get_typestore

from tank_slosh_ros.bag import cdr, topics
from tank_slosh_ros.bag.mcap import ResultWriter
from tank_slosh_ros.bag.messages import MessageFactory

STORE = get_typestore(Stores.ROS2_JAZZY)
F = MessageFactory(STORE)
FRAMES = ['', 'a', 'ab', 'abc', 'abcd', 'abcde', 'imu_link', 'base_link', 'ünïcødé', 'x' * 13]
SPECIAL = [0.0, -0.0, 1.5, -2.25e300, 5e-324, math.inf, -math.inf, math.nan]


def _bits(values):
    return [struct.pack('<d', v) for v in values]    # NaN-safe exact comparison


def _value(rng):
    return rng.choice(SPECIAL) if rng.random() < 0.2 else rng.uniform(-1e3, 1e3)


def _stamp(rng):
    return rng.randrange(0, 2**31) * 1_000_000_000 + rng.randrange(0, 1_000_000_000)


def _imu(rng, frame):
    v = [_value(rng) for _ in range(37)]
    return F.imu(_stamp(rng), frame, v[0:4], v[13:16], v[25:28], v[4:13], v[16:25], v[28:37])


def _imu_doubles(msg):
    return [msg.orientation.x, msg.orientation.y, msg.orientation.z, msg.orientation.w,
            *msg.orientation_covariance.tolist(),
            msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z,
            *msg.angular_velocity_covariance.tolist(),
            msg.linear_acceleration.x, msg.linear_acceleration.y, msg.linear_acceleration.z,
            *msg.linear_acceleration_covariance.tolist()]


def _ns(header):
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


def _odometry(rng, frame, child):
    t = STORE.types
    msg = F.odometry(_stamp(rng), position=(_value(rng), _value(rng)), yaw=0.3,
                     speed=_value(rng), yaw_rate=_value(rng), lateral_speed=_value(rng))
    return t[topics.ODOMETRY](header=F.header(_ns(msg.header), frame), child_frame_id=child,
                              pose=msg.pose, twist=msg.twist)


def _twist(rng, frame):
    t = STORE.types
    twist = t['geometry_msgs/msg/Twist'](linear=F.vector([_value(rng) for _ in range(3)]),
                                         angular=F.vector([_value(rng) for _ in range(3)]))
    return t[topics.TWIST_STAMPED](header=F.header(_stamp(rng), frame), twist=twist)


def _raw(msg, msgtype, little_endian=True):
    return bytes(STORE.serialize_cdr(msg, msgtype, little_endian=little_endian))


@pytest.mark.parametrize('little_endian', [True, False])
def test_readers_give_rosbags_values(little_endian):
    rng = random.Random(1)
    for frame in FRAMES:
        msg = _imu(rng, frame)
        stamp, got_frame, values = cdr.read_imu(_raw(msg, topics.IMU, little_endian))
        assert (stamp, got_frame) == (_ns(msg.header), frame)
        assert _bits(values) == _bits(_imu_doubles(msg))
        for child in ('', 'base_link', 'abc'):
            odom = _odometry(rng, frame, child)
            stamp, speed = cdr.read_odometry_speed(_raw(odom, topics.ODOMETRY, little_endian))
            assert stamp == _ns(odom.header)
            assert _bits([speed]) == _bits([odom.twist.twist.linear.x])
        wrench = F.wrench_stamped(_stamp(rng), frame, [_value(rng) for _ in range(3)],
                                  [_value(rng) for _ in range(3)])
        stamp, values = cdr.read_wrench_stamped(_raw(wrench, topics.WRENCH_STAMPED,
                                                     little_endian))
        w = wrench.wrench
        assert stamp == _ns(wrench.header)
        assert _bits(values) == _bits([w.force.x, w.force.y, w.force.z, w.torque.x,
                                       w.torque.y, w.torque.z])
        tw = _twist(rng, frame)
        stamp, speed = cdr.read_twist_stamped_speed(_raw(tw, topics.TWIST_STAMPED,
                                                         little_endian))
        assert stamp == _ns(tw.header) and _bits([speed]) == _bits([tw.twist.linear.x])
    for value in SPECIAL:
        raw = _raw(F.float64(value), topics.FLOAT64, little_endian)
        assert _bits([cdr.read_float64(raw)]) == _bits([value])


def _rows(raws):
    return np.frombuffer(b''.join(raws), dtype=np.uint8).reshape(len(raws), -1)


def test_imu_block_reader_gives_read_imu_values_or_declines():
    rng = random.Random(3)
    for frame in FRAMES:
        raws = [_raw(_imu(rng, frame), topics.IMU) for _ in range(12)]
        stamps, got_frame, values = cdr.read_imu_block(_rows(raws))
        assert got_frame == frame
        for raw, stamp, row in zip(raws, stamps.tolist(), values.tolist(), strict=True):
            want = cdr.read_imu(raw)
            assert stamp == want[0] and _bits(row) == _bits(want[2])
    same_length = [_raw(_imu(rng, f), topics.IMU) for f in ('abc', 'xyz')]   # frames differ
    big_endian = [_raw(_imu(rng, 'abc'), topics.IMU, little_endian=False)] * 2
    broken = bytearray(same_length[0])
    broken[-1:] = b''
    for raws in (same_length, big_endian, [bytes(broken) + b'\x00' * 5]):
        assert cdr.read_imu_block(_rows(raws)) is None


def test_odometry_and_float64_block_readers_give_the_message_values_or_decline():
    rng = random.Random(4)
    for frame, child in zip(FRAMES, reversed(FRAMES), strict=True):
        raws = [_raw(_odometry(rng, frame, child), topics.ODOMETRY) for _ in range(12)]
        stamps, speeds = cdr.read_odometry_speed_block(_rows(raws))
        for raw, stamp, speed in zip(raws, stamps.tolist(), speeds.tolist(), strict=True):
            want = cdr.read_odometry_speed(raw)
            assert stamp == want[0] and _bits([speed]) == _bits([want[1]])
    values = [_value(rng) for _ in range(40)] + SPECIAL
    raws = [_raw(F.float64(v), topics.FLOAT64) for v in values]
    assert _bits(cdr.read_float64_block(_rows(raws)).tolist()) == _bits(values)
    # Declined: other frames of one length, big-endian, a row the message reader refuses.
    odom = [_raw(_odometry(rng, 'abc', c), topics.ODOMETRY) for c in ('xy', 'zw')]
    big = [_raw(_odometry(rng, 'abc', 'xy'), topics.ODOMETRY, little_endian=False)] * 2
    for raws in (odom, big, [odom[0][:-8]]):
        assert cdr.read_odometry_speed_block(_rows(raws)) is None
    big = [_raw(F.float64(1.0), topics.FLOAT64, little_endian=False)] * 2
    for raws in (big, [b'\x00\x01\x00\x00' + bytes(4)]):    # big-endian; 4 bytes short
        assert cdr.read_float64_block(_rows(raws)) is None


def _mutations(raw, rng):
    yield from (raw[:n] for n in range(len(raw)))                 # every truncation
    yield raw + bytes(3)                                           # padding rosbags allows
    yield raw + bytes(4)
    yield raw + bytes(11)
    yield b'\x00\x02' + raw[2:]                                     # unknown encapsulation
    yield b'\x01\x01' + raw[2:]
    for _ in range(60):                                             # random byte damage
        damaged = bytearray(raw)
        for _ in range(rng.randint(1, 3)):
            damaged[rng.randrange(4, len(raw))] = rng.randrange(256)
        yield bytes(damaged)
    length = bytearray(raw)
    length[12:16] = struct.pack('<I', 2**31)                        # absurd string length
    yield bytes(length)


@pytest.mark.parametrize(('msgtype', 'read'), [
    (topics.IMU, cdr.read_imu), (topics.ODOMETRY, cdr.read_odometry_speed),
    (topics.TWIST_STAMPED, cdr.read_twist_stamped_speed), (topics.FLOAT64, cdr.read_float64),
    (topics.WRENCH_STAMPED, cdr.read_wrench_stamped)])
def test_readers_take_only_what_rosbags_takes(msgtype, read):
    rng = random.Random(2)
    make = {topics.IMU: lambda: _imu(rng, 'imu'), topics.ODOMETRY: lambda: _odometry(
        rng, 'odom', 'base_link'), topics.TWIST_STAMPED: lambda: _twist(rng, 'ab'),
        topics.FLOAT64: lambda: F.float64(1.25), topics.WRENCH_STAMPED: lambda: F.wrench_stamped(
            7, 'base_link', (1.0, 2.0, 3.0), (4.0, 5.0, 6.0))}[msgtype]
    taken = refused = 0
    for raw in _mutations(_raw(make(), msgtype), rng):
        fast = read(raw)
        try:
            slow = STORE.deserialize_cdr(raw, msgtype)
        except SerdeError:
            assert fast is None, raw
            refused += 1
            continue
        if fast is None:      # a message rosbags takes but the layout does not: never here
            pytest.fail(f'fixed layout refused a message rosbags reads: {raw!r}')
        taken += 1
        if msgtype == topics.IMU:
            assert fast[:2] == (_ns(slow.header), slow.header.frame_id)
            assert _bits(fast[2]) == _bits(_imu_doubles(slow))
        elif msgtype == topics.FLOAT64:
            assert _bits([fast]) == _bits([slow.data])
        elif msgtype == topics.WRENCH_STAMPED:
            f, t = slow.wrench.force, slow.wrench.torque
            assert fast[0] == _ns(slow.header)
            assert _bits(fast[1]) == _bits([f.x, f.y, f.z, t.x, t.y, t.z])
        else:
            x = slow.twist.twist.linear.x if msgtype == topics.ODOMETRY else slow.twist.linear.x
            assert fast[0] == _ns(slow.header) and _bits([fast[1]]) == _bits([x])
    assert taken > 3 and refused > 10


def test_writers_give_rosbags_bytes():
    rng = random.Random(3)
    for frame in FRAMES:
        encoder = cdr.StampedDoublesEncoder(frame, 6)
        state = cdr.StampedDoublesEncoder(frame, 3)
        for _ in range(5):
            stamp = _stamp(rng)
            force, torque = [_value(rng) for _ in range(3)], [_value(rng) for _ in range(3)]
            msg = F.wrench_stamped(stamp, frame, force, torque)
            assert encoder.encode(stamp, force + torque) == _raw(msg, topics.WRENCH_STAMPED)
            vec = STORE.types[topics.VECTOR3_STAMPED](
                header=msg.header, vector=STORE.types['geometry_msgs/msg/Vector3'](*force))
            assert state.encode(stamp, force) == _raw(vec, topics.VECTOR3_STAMPED)
    for value in SPECIAL:
        assert cdr.encode_float64(value) == _raw(F.float64(value), topics.FLOAT64)
    t = STORE.types
    words = ['', 'a', 'ok', 'three', 'WARN: TTR <= 3 s', 'ünï', 'x' * 9]
    for _ in range(30):
        statuses = [(rng.randrange(4), rng.choice(words), rng.choice(words), rng.choice(words),
                     [(rng.choice(words), rng.choice(words)) for _ in range(rng.randrange(4))])
                    for _ in range(rng.randrange(3))]
        stamp, frame = _stamp(rng), rng.choice(FRAMES)
        msg = t[topics.DIAGNOSTIC_ARRAY](header=F.header(stamp, frame), status=[
            t['diagnostic_msgs/msg/DiagnosticStatus'](
                level=level, name=name, message=message, hardware_id=hw,
                values=[t['diagnostic_msgs/msg/KeyValue'](key=k, value=v) for k, v in kv])
            for level, name, message, hw, kv in statuses])
        assert cdr.encode_diagnostic_array(stamp, frame, statuses) == \
            _raw(msg, topics.DIAGNOSTIC_ARRAY)


def _write(cls, path, messages):
    path.parent.mkdir()
    with cls(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conns = [writer.add_connection(f'/t{k}', msgtype, typestore=STORE)
                 for k, msgtype in enumerate((topics.FLOAT64, topics.IMU, topics.FLOAT64))]
        if cls is ResultWriter:
            # The short path, mixed with rosbags' own now and then, and runs of write_many.
            puts = [writer.writer_for(c) for c in conns]
            batch: list = []
            for n, (k, ns, raw) in enumerate(messages):
                if (n // 500) % 3 == 2:
                    batch.append((conns[k], ns, raw))
                    continue
                if batch:
                    writer.write_many(batch)
                    batch = []
                if n % 7:
                    puts[k](ns, raw)
                else:
                    writer.write(conns[k], ns, raw)
            writer.write_many(batch)
        else:
            for k, ns, raw in messages:
                writer.write(conns[k], ns, raw)
    return sorted(p.name for p in path.iterdir())


def test_result_writer_writes_the_bytes_of_rosbags_writer(tmp_path):
    rng = random.Random(4)
    raw_imu = _raw(_imu(rng, 'imu_link'), topics.IMU)
    messages = []
    for n in range(12000):                   # > 2 MiB: several chunks
        k = rng.randrange(3)
        raw = raw_imu if k == 1 else _raw(F.float64(rng.random()), topics.FLOAT64)
        if n % 997 == 0:
            raw = bytes(rng.randrange(256) for _ in range(rng.randrange(1, 70000)))
        messages.append((k, 1_700_000_000_000_000_000 + n * 1000 + rng.randrange(-5000, 5000),
                         memoryview(raw) if n % 2 else raw))
    names = _write(Writer, tmp_path / 'a' / 'bag', messages)
    assert _write(ResultWriter, tmp_path / 'b' / 'bag', messages) == names
    for name in names:
        ours = (tmp_path / 'b' / 'bag' / name).read_bytes()
        if name.endswith('.mcap'):
            chunks, ours = chunk_crcs_zeroed(ours)
            assert len(chunks) >= 3
            assert all(crc == crc32(body) for crc, body in chunks)
        assert (tmp_path / 'a' / 'bag' / name).read_bytes() == ours, name
    assert (tmp_path / 'a' / 'bag' / 'bag.mcap').stat().st_size > 2 * 2**20


def test_result_writer_refuses_what_rosbags_refuses(tmp_path):
    other = Writer(tmp_path / 'other', version=9, storage_plugin=StoragePlugin.MCAP)
    other.open()
    stranger = other.add_connection('/x', topics.FLOAT64, typestore=STORE)
    writer = ResultWriter(tmp_path / 'r', version=9, storage_plugin=StoragePlugin.MCAP)
    with pytest.raises(WriterError, match='not opened'):
        writer.writer_for(stranger)
    writer.open()
    mine = writer.add_connection('/y', topics.FLOAT64, typestore=STORE)
    with pytest.raises(WriterError, match='unknown connection'):
        writer.writer_for(stranger)
    with pytest.raises(WriterError, match='unknown connection'):
        writer.write_many([(mine, 4, cdr.encode_float64(0.0)), (stranger, 5, b'')])
    writer.writer_for(mine)(5, cdr.encode_float64(1.0))
    writer.close()
    other.close()
    with pytest.raises(WriterError, match='not opened'):
        writer.writer_for(mine)


def test_fixed_layouts_are_used_for_standard_types_only(tmp_path):
    # A bag whose sensor_msgs/msg/Imu is not the standard one must go through rosbags.
    from rosbags.typesys import get_types_from_msg

    from tank_slosh_ros.bag.reader import InputBag
    from tank_slosh_ros.bag.topics import InputTopics
    from tank_slosh_ros.bag.typestore import load_typestore

    custom = get_typestore(Stores.EMPTY)
    custom.register(get_types_from_msg('std_msgs/Header header\nfloat64 extra\n'
                                       'geometry_msgs/Quaternion orientation\n'
                                       'float64[9] orientation_covariance\n'
                                       'geometry_msgs/Vector3 angular_velocity\n'
                                       'float64[9] angular_velocity_covariance\n'
                                       'geometry_msgs/Vector3 linear_acceleration\n'
                                       'float64[9] linear_acceleration_covariance\n',
                                       topics.IMU))
    custom.register({k: v for k, v in STORE.fielddefs.items() if k != topics.IMU})
    t = custom.types
    vec = t['geometry_msgs/msg/Vector3']
    msg = t[topics.IMU](header=t['std_msgs/msg/Header'](
        stamp=t['builtin_interfaces/msg/Time'](sec=5, nanosec=7), frame_id='imu_link'),
        extra=123.0, orientation=t['geometry_msgs/msg/Quaternion'](0.0, 0.0, 0.0, 1.0),
        orientation_covariance=np.full(9, -1.0), angular_velocity=vec(0.1, 0.2, 0.3),
        angular_velocity_covariance=np.zeros(9), linear_acceleration=vec(1.0, 2.0, 9.0),
        linear_acceleration_covariance=np.zeros(9))
    with Writer(tmp_path / 'bag', version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conn = w.add_connection('/imu/data', topics.IMU, typestore=custom)
        w.write(conn, 5_000_000_007, bytes(custom.serialize_cdr(msg, topics.IMU)))
    with InputBag(tmp_path / 'bag', typestore=load_typestore(), inputs=InputTopics()) as bag:
        assert not bag.has_standard_layout(topics.IMU)
        events, _ = bag.events()
    sample = events[0].value
    assert sample.angular_velocity == (0.1, 0.2, 0.3)
    assert sample.linear_acceleration == (1.0, 2.0, 9.0)
    assert sample.orientation == (0.0, 0.0, 0.0, 1.0)
    with Writer(tmp_path / 'std', version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conn = w.add_connection('/imu/data', topics.IMU, typestore=STORE)
        w.write(conn, 5, _raw(_imu(random.Random(5), 'imu_link'), topics.IMU))
    with InputBag(tmp_path / 'std', typestore=load_typestore(), inputs=InputTopics()) as bag:
        assert bag.has_standard_layout(topics.IMU)
