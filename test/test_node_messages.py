"""The node's message adapters without pub/sub: conversions, diagnostics, markers, descriptors."""

from __future__ import annotations

import math

import pytest
from rcl_interfaces.msg import ParameterDescriptor
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray
from test_node_harness import CONFIG, imu_msg

from tank_slosh_ros.config import PARAMETERS, load_config
from tank_slosh_ros.estimator import EstimatorOutput, Level
from tank_slosh_ros.ros import conversions as conv
from tank_slosh_ros.ros.diagnostics import (
    FrequencyStatus,
    InputCounters,
    TimeStampStatus,
    input_health_status,
    level_byte,
    model_health_status,
    rollover_status,
    topic_status,
)
from tank_slosh_ros.ros.markers import TankDrawing
from tank_slosh_ros.ros.parameters import READ_ONLY, descriptor


def _output(**kw) -> EstimatorOutput:
    base = dict(stamp=12.5, force=(1.0, -2.0, -3.0), moment=(4.0, 5.0, -6.0), ltr=0.42,
                ttr=math.inf, predicted_peak_ltr=math.nan, roll=0.01,
                lateral_acceleration=1.5, level=Level.WARN, level_changed=True,
                reason='LTR 0.62 predicted', imu_only=False, fills=(0.6, 0.6, 0.6),
                liquid_cg=((-0.1, -0.3), (-0.1, -0.3), (-0.1, -0.3)),
                free_surface_angle=(0.15, 0.15, 0.15))
    base.update(kw)
    return EstimatorOutput(**base)


def test_time_round_trip():
    t = conv.seconds_to_time(1734260000.123456789)
    assert t.sec == 1734260000 and abs(t.nanosec - 123456789) <= 300
    assert conv.time_to_seconds(conv.seconds_to_time(5.25)) == 5.25
    with pytest.raises(conv.InputError):
        conv.seconds_to_time(math.nan)


def test_imu_to_sample_copies_rep145_fields():
    msg = imu_msg(3.5, f=(0.1, 0.2, 9.8), w=(0.01, 0.02, 0.03), q=(0.0, 0.0, 0.6, 0.8),
                  cov0=0.02)
    s = conv.imu_to_sample(msg)
    assert s.stamp == 3.5 and s.frame_id == 'imu_link'
    assert s.linear_acceleration == (0.1, 0.2, 9.8)
    assert s.angular_velocity == (0.01, 0.02, 0.03)
    assert s.orientation == (0.0, 0.0, 0.6, 0.8)
    assert s.orientation_covariance[0] == 0.02 and len(s.orientation_covariance) == 9


def test_steering_conversions():
    assert conv.steering_from_float64(Float64(data=2.0), ratio=20.0) == 0.1
    with pytest.raises(conv.InputError, match='not finite'):
        conv.steering_from_float64(Float64(data=math.nan), ratio=1.0)
    js = JointState(name=['a', 'steer'], position=[0.3, -0.05])
    assert conv.steering_from_joint_state(js, joint_name='steer', ratio=1.0) == -0.05
    with pytest.raises(conv.InputError, match="no joint 'x'"):
        conv.steering_from_joint_state(js, joint_name='x', ratio=1.0)
    with pytest.raises(conv.InputError, match='no position'):
        conv.steering_from_joint_state(JointState(name=['steer']), joint_name='steer',
                                       ratio=1.0)


def test_fills_from_array():
    assert conv.fills_from_array(Float64MultiArray(data=[0.2, 0.4])) == [0.2, 0.4]
    with pytest.raises(conv.InputError):
        conv.fills_from_array(Float64MultiArray(data=[]))
    with pytest.raises(conv.InputError, match=r'fill_level\[1\]'):
        conv.fills_from_array(Float64MultiArray(data=[0.2, math.nan]))


def test_wrench_is_base_link_with_the_imu_stamp():
    from geometry_msgs.msg import WrenchStamped

    msg = WrenchStamped()
    stamp = imu_msg(7.000000001).header.stamp
    conv.fill_wrench(msg, _output(), stamp)
    assert msg.header.frame_id == 'base_link'
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (7, 1)
    w = msg.wrench
    assert (w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z) == \
        (1.0, -2.0, -3.0, 4.0, 5.0, -6.0)


@pytest.mark.parametrize('frame', ['', 'i', 'imu_link', 'imu_link_with_a_longer_name_x'])
def test_imu_from_cdr_is_what_rclpy_deserializes(frame):
    """The node's raw IMU path gives the sample of rclpy's message, for every padding."""
    from rclpy.serialization import deserialize_message, serialize_message
    from sensor_msgs.msg import Imu

    msg = imu_msg(1734260000.123456789, f=(0.1, -1.5, 9.7), w=(-0.01, 0.02, 0.3),
                  frame=frame, q=(0.01, -0.02, 0.03, 0.9993), cov0=0.004)
    msg.orientation_covariance[8] = 0.5
    msg.angular_velocity_covariance[0] = 7.0  # not read: must not leak into the sample
    raw = serialize_message(msg)
    sample, ns = conv.imu_sample_from_cdr(raw)
    assert sample == conv.imu_to_sample(deserialize_message(raw, Imu))
    assert ns == msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
    assert conv.imu_sample_from_cdr(raw[:-9]) is None
    assert conv.imu_sample_from_cdr(b'\x00\x01\x00\x00' + bytes(8)) is None


def test_imu_layout_the_reader_refuses_goes_through_rclpy():
    """Trailing bytes beyond CDR's padding: not the fixed layout, still a valid message."""
    from rclpy.serialization import serialize_message

    from tank_slosh_ros.ros.node import MonitorNode

    raw = serialize_message(imu_msg(3.5, f=(1.0, 2.0, 3.0)))
    assert conv.imu_sample_from_cdr(raw + bytes(8)) is None
    assert MonitorNode._imu_fallback(raw + bytes(8)) == conv.imu_sample_from_cdr(raw)
    with pytest.raises(conv.InputError, match='not a serialized sensor_msgs/Imu'):
        MonitorNode._imu_fallback(b'\x00\x01\x00\x00' + bytes(10))


def test_output_bytes_are_rclpys_serialisation():
    from geometry_msgs.msg import Vector3, Vector3Stamped, WrenchStamped
    from rclpy.serialization import deserialize_message, serialize_message

    msg = WrenchStamped()
    stamp = imu_msg(7.000000001).header.stamp
    conv.fill_wrench(msg, _output(), stamp)
    out = _output(predicted_peak_ltr=0.7)   # (a NaN would make the messages unequal)
    state = Vector3Stamped(header=msg.header, vector=Vector3(x=out.ltr, y=out.ttr,
                                                            z=out.predicted_peak_ltr))
    encode = conv.OutputBytes()
    wrench = encode.wrench((*out.force, *out.moment), 7_000_000_001)
    for ours, kind, theirs in ((wrench, WrenchStamped, msg),
                               (encode.state(out, 7_000_000_001), Vector3Stamped, state)):
        assert deserialize_message(ours, kind) == theirs
        # Byte for byte but for the alignment padding between frame_id and the first double
        # (CDR body offsets 22..23, bytes 26..27 after the encapsulation header): Fast CDR
        # leaves it uninitialised, so rclpy's bytes there are whatever its buffer held.
        raw = serialize_message(theirs)
        assert len(ours) == len(raw)
        assert [i for i, (a, b) in enumerate(zip(ours, raw, strict=True)) if a != b
                and i not in (26, 27)] == []
        assert ours[26:28] == bytes(2)
    for value in (0.42, -1.0, math.inf):
        assert conv.float64_bytes(value) == serialize_message(Float64(data=value))


def test_rollover_status_key_values():
    s = rollover_status(_output(), node_name='n', hardware_id='truck')
    assert s.level == level_byte(Level.WARN) and s.name == 'n: rollover risk'
    v = {kv.key: kv.value for kv in s.values}
    assert v['ltr'] == '0.42' and v['ttr'] == 'inf' and v['predicted_peak_ltr'] == 'nan'
    assert v['fills'] == '0.6, 0.6, 0.6' and v['level'] == 'WARN'
    assert 'LTR 0.62' in s.message
    none = rollover_status(None, node_name='n', hardware_id='truck')
    assert none.level == level_byte(Level.STALE)


def test_input_health_levels():
    health = {'imu': {'status': 'ok', 'message': 'imu ok', 'received': 5,
                      'rejected': {'backwards': 2}},
              'steering': {'status': 'missing', 'message': 'no steering received'},
              'speed': {'status': 'stale', 'message': 'speed is 3 s old'},
              'fill': {'status': 'missing', 'message': 'no fill received'}}
    counters = {name: InputCounters() for name in health}
    s = input_health_status(health, counters, node_name='n', hardware_id='t')
    assert s.level == level_byte(Level.ERROR)  # a stale input (STALE is the aggregator's)
    assert 'steering: no steering received' in s.message and 'speed' in s.message
    assert 'fill' not in s.message  # the fill topic is optional
    v = {kv.key: kv.value for kv in s.values}
    assert v['imu.rejected'] == 'backwards=2'
    health['speed']['status'] = 'ok'
    health['steering']['status'] = 'ok'
    counters['steering'].last_error = 'steering angle is not finite (nan)'
    counters['steering'].window_errors = 3
    counters['imu'].window_rejected = 2
    counters['imu'].window_lost = 4
    for c in counters.values():
        c.roll_window(1.0)
    s = input_health_status(health, counters, node_name='n', hardware_id='t')
    assert s.level == level_byte(Level.WARN) and 'not finite' in s.message
    assert 'imu: 2 samples rejected' in s.message and '4 messages lost' in s.message


def test_model_health_with_a_node_problem():
    health = {'model': {'status': 'ok', 'message': 'model ok'}}
    s = model_health_status(health, node_name='n', hardware_id='t', node_values=[('x', 1.0)])
    assert s.level == level_byte(Level.OK)
    s = model_health_status(health, node_name='n', hardware_id='t', node_values=[],
                            node_problem='2 estimator exceptions')
    assert s.level == level_byte(Level.WARN) and s.message == '2 estimator exceptions'


def test_markers_per_compartment_in_base_link():
    config = load_config(CONFIG)
    drawing = TankDrawing.from_config(config)
    stamp = imu_msg(1.0).header.stamp
    arr = drawing.markers(_output(), stamp)
    by = {(m.ns, m.id): m for m in arr.markers}
    v = config.vehicle
    for i, c in enumerate(config.tank.compartments):
        wall = by[('tank_section', i)]
        assert wall.header.frame_id == 'base_link'
        assert all(p.x == pytest.approx(v.tank_x_front + c.x_centre) for p in wall.points)
        zs = [p.z for p in wall.points]
        assert max(zs) == pytest.approx(v.tank_centre_height + 0.85, abs=0.01)
        surface = by[('free_surface', i)]
        assert len(surface.points) == 2
        (p0, p1) = surface.points
        # inclined at the free-surface angle: the liquid moved to -y, the surface rises at -y
        slope = (p1.z - p0.z) / (p1.y - p0.y)
        assert slope == pytest.approx(-math.tan(0.15), rel=1e-6)
        cg = by[('liquid_cg', i)].pose.position
        assert (cg.y, cg.z) == pytest.approx((-0.1, v.tank_centre_height - 0.3))
    assert 'WARN' in by[('status', 0)].text
    rest = drawing.markers(None, stamp)
    assert len(rest.markers) == len(arr.markers)


def test_every_parameter_has_a_descriptor():
    for spec in PARAMETERS:
        d = descriptor(spec)
        assert isinstance(d, ParameterDescriptor)
        assert d.description.startswith(spec.description)
        assert d.read_only == (spec.name in READ_ONLY)
        if spec.kind == 'double' and spec.low is not None and spec.high is not None:
            (r,) = d.floating_point_range
            assert (r.from_value, r.to_value) == (spec.low, spec.high)


def test_issue16_frequency_status_counts_over_the_last_five_updates():
    """diagnostic_updater's FrequencyStatus: events since the update 5 updates ago."""
    f = FrequencyStatus(0.0)
    for _ in range(100):
        f.tick()
    results = [f.run(t, 50.0, 200.0) for t in (1.0, 2.0, 3.0, 4.0, 5.0, 6.0)]
    # windows: 100 in 1 s, 100 in 2 s, 100 in 3 s, ... then (t=6) from t=1: none
    assert [r[:2] for r in results] == [
        (Level.OK, 'Desired frequency met'), (Level.OK, 'Desired frequency met'),
        (Level.WARN, 'Frequency too low.'), (Level.WARN, 'Frequency too low.'),
        (Level.WARN, 'Frequency too low.'), (Level.ERROR, 'No events recorded.')]
    assert dict(results[1][2]) == {
        'Events in window': '100', 'Events since startup': '100',
        'Duration of window (s)': '2.000000', 'Actual frequency (Hz)': '50.000000',
        'Minimum acceptable frequency (Hz)': '45.000000',
        'Maximum acceptable frequency (Hz)': '220.000000'}
    fast = FrequencyStatus(0.0)
    for _ in range(250):
        fast.tick()
    assert fast.run(1.0, 50.0, 200.0)[:2] == (Level.WARN, 'Frequency too high.')
    assert dict(fast.run(2.0, 100.0, 100.0)[2])['Target frequency (Hz)'] == '100.000000'


def test_issue16_timestamp_status():
    t = TimeStampStatus()
    assert t.run(-1.0, 5.0)[:2] == (Level.WARN, 'No data since last update.')
    t.tick(9.0, 10.0)
    t.tick(10.5, 10.0)
    level_, message, pairs = t.run(-1.0, 5.0)
    assert (level_, message) == (Level.OK, 'Timestamps are reasonable.')
    assert dict(pairs)['Earliest timestamp delay:'] == '-0.500000'
    assert dict(pairs)['Latest timestamp delay:'] == '1.000000'
    t.tick(3.0, 10.0)
    assert t.run(-1.0, 5.0)[:2] == (Level.ERROR, 'Timestamps too far in past seen.')
    t.tick(12.0, 10.0)
    assert t.run(-1.0, 5.0)[:2] == (Level.ERROR, 'Timestamps too far in future seen.')
    t.tick(0.0, 10.0)
    t.tick(10.0, 10.0)
    level_, message, pairs = t.run(-1.0, 5.0)
    assert (level_, message) == (Level.ERROR, 'Zero timestamp seen.')
    assert dict(pairs)['Late diagnostic update count:'] == '1'
    assert dict(pairs)['Zero seen diagnostic update count:'] == '1'


def test_issue16_topic_status_merges_as_a_composite_task():
    ok = (Level.OK, 'Desired frequency met', [('a', '1')])
    stamps_ok = (Level.OK, 'Timestamps are reasonable.', [('b', '2')])
    low = (Level.WARN, 'Frequency too low.', [])
    late = (Level.ERROR, 'Timestamps too far in past seen.', [])
    s = topic_status('/imu/data', [ok, stamps_ok], node_name='n', hardware_id='truck')
    assert s.name == 'n: /imu/data topic status' and s.hardware_id == 'truck'
    assert (s.level, s.message) == (level_byte(Level.OK),
                                    'Desired frequency met; Timestamps are reasonable.')
    assert [(kv.key, kv.value) for kv in s.values] == [('a', '1'), ('b', '2')]
    s = topic_status('/imu/data', [low, late], node_name='n', hardware_id='truck')
    assert (s.level, s.message) == (level_byte(Level.ERROR),
                                    'Frequency too low.; Timestamps too far in past seen.')
    s = topic_status('/imu/data', [ok, late], node_name='n', hardware_id='truck')
    assert (s.level, s.message) == (level_byte(Level.ERROR), 'Timestamps too far in past seen.')
