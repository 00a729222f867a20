"""The monitor node over real pub/sub: outputs, parameters, fills, remapping, sim time."""

from __future__ import annotations

import math
import threading
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.parameter import Parameter
from test_node_harness import (
    CONFIG,
    FRAME,
    G,
    Harness,
    imu_msg,
    level,
    sample_of,
    values,
)
from visualization_msgs.msg import MarkerArray

from tank_slosh_ros.config import load_config
from tank_slosh_ros.errors import ConfigError
from tank_slosh_ros.estimator import Estimator, Level
from tank_slosh_ros.ros.markers import TankDrawing


@pytest.fixture
def harness():
    h = Harness()
    yield h
    h.close()


def test_steady_turn_matches_offline_estimator(harness):
    """The wrench and LTR of a steady turn equal an offline Estimator's on the same samples."""
    a_y, speed, rate = 2.0, 15.0, 100.0
    offline = Estimator(load_config(CONFIG))
    expected = []
    for k in range(300):
        t = 100.0 + k / rate
        if k % 10 == 0:
            harness.odom(t, speed)
            offline.update_speed(t, speed)
        msg = imu_msg(t, f=(0.0, a_y, G), w=(0.0, 0.0, a_y / speed))
        harness.imu(msg)
        out = offline.update_imu(sample_of(msg))
        assert out is not None
        expected.append(out)
    assert harness.spin_until(lambda: len(harness.got['slosh/wrench']) == len(expected)
                              and len(harness.got['rollover/ttr']) == len(expected))
    wrenches = harness.got['slosh/wrench']
    for msg, out in zip(wrenches, expected, strict=True):
        assert msg.header.frame_id == 'base_link'
        assert msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9 == pytest.approx(
            out.stamp, abs=1e-9)
        got = [msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z,
               msg.wrench.torque.x, msg.wrench.torque.y, msg.wrench.torque.z]
        np.testing.assert_allclose(got, out.wrench, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose([m.data for m in harness.got['rollover/ltr']],
                               [o.ltr for o in expected], rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal([m.data for m in harness.got['rollover/ttr']],
                                  [o.ttr for o in expected])
    # The liquid pushes outwards: F_y = -m a_y in a steady turn, F_z = -m g.
    m = harness.node.config.tank.total_liquid_mass
    last = wrenches[-1].wrench.force
    assert last.y == pytest.approx(-m * a_y, rel=0.02)
    assert last.z == pytest.approx(-m * G, rel=0.02)
    assert expected[-1].ltr > 0.05  # left turn: load on the right wheels, LTR > 0


def test_status_and_diagnostics_report_the_state(harness):
    harness.stream(10.0, 11.0, 100.0, speed=10.0)
    diag = harness.diagnostics(feed=True)
    assert set(diag) == {'rollover risk', 'input health', 'model health',
                         '/imu/data topic status', '/steering_angle topic status',
                         '/odom topic status'}
    assert all(s.hardware_id == 'tank_slosh_monitor' for s in diag.values())  # no file
    imu = diag['/imu/data topic status']   # stamps of 10 s: decades behind the node clock
    assert (level(imu), imu.message) == (Level.ERROR, 'Timestamps too far in past seen.')
    assert float(values(imu)['Latest timestamp delay:']) > 1e8
    risk = diag['rollover risk']
    assert level(risk) == Level.OK
    v = values(risk)
    assert float(v['ltr']) == pytest.approx(0.0, abs=0.02)
    assert v['level'] == 'OK'
    inputs = values(diag['input health'])
    assert int(inputs['imu.node_received']) >= 100
    assert inputs['imu.received'] == inputs['imu.node_received']  # all reached the estimator
    assert inputs['imu.status'] == 'ok'
    status = harness.got['rollover/status'][-1].status[0]
    assert status.name == 'tank_slosh_monitor: rollover risk'
    markers = harness.got['slosh/markers']
    assert harness.spin_until(lambda: len(markers) > 0)
    spaces = {(m.ns, m.id) for m in markers[-1].markers}
    assert {('tank_section', 2), ('free_surface', 2), ('liquid_cg', 2)} <= spaces
    assert all(m.header.frame_id == 'base_link' for m in markers[-1].markers)


def test_markers_are_built_only_for_a_subscriber(harness, monkeypatch):
    built, markers = [], TankDrawing.markers
    monkeypatch.setattr(TankDrawing, 'markers',
                        lambda self, *a: built.append(1) or markers(self, *a))
    for sub in [s for s in harness.probe.subscriptions if s.topic_name == '/slosh/markers']:
        harness.probe.destroy_subscription(sub)
    assert harness.spin_until(
        lambda: harness.node._pub_markers.get_subscription_count() == 0)
    built.clear()
    harness.spin_for(0.5)  # 5 periods of node.marker_rate (10 Hz)
    assert built == []
    got = []
    harness.probe.create_subscription(MarkerArray, '/slosh/markers', got.append, 10)
    assert harness.spin_until(lambda: len(got) >= 2)
    assert len(built) >= 2


def test_parameter_file_via_ros_args():
    """``--ros-args --params-file`` loads the shipped file as rcl parses it."""
    h = Harness(config=None, cli_args=['--ros-args', '--params-file', str(CONFIG)])
    try:
        c = h.node.config
        assert c.tank.section.kind == 'modified_oval'
        assert [comp.fill for comp in c.tank.compartments] == [0.6, 0.6, 0.6]
        assert h.node.get_parameter('imu.frame_id').value == FRAME
        assert c.vehicle is not None
    finally:
        h.close()


def test_missing_parameters_raise_config_error():
    with pytest.raises(ConfigError, match=r'tank\.compartment_lengths'):
        Harness(config=None, params={'tank.width': 2.0, 'tank.height': 1.5})


def test_rejected_parameter_leaves_node_as_it_was(harness):
    node = harness.node
    before = node.config
    result = node.set_parameters([Parameter('warning.warn_ltr', value=0.9)])[0]
    assert not result.successful
    assert 'warning.warn_ltr' in result.reason and 'error_ltr' in result.reason
    result = node.set_parameters([Parameter('tank.fill', value=[0.5, 0.5])])[0]
    assert not result.successful and 'tank.fill' in result.reason
    result = node.set_parameters([Parameter('tank.width', value=20.0)])[0]
    assert not result.successful  # ROS's own range check from the descriptor
    result = node.set_parameters([Parameter('speed.message', value='twist_stamped')])[0]
    assert not result.successful  # read-only
    assert node.config is before
    assert node.get_parameter('warning.warn_ltr').value == 0.6
    assert node.rebuild_state == 'idle'
    harness.stream(1.0, 1.2, 100.0)
    assert harness.spin_until(lambda: len(harness.got['slosh/wrench']) == 20)


def _liquid_force_z(harness) -> float:
    return harness.got['slosh/wrench'][-1].wrench.force.z


def _run_while_building(harness, t: float) -> float:
    """Feed IMU samples at 100 Hz while a rebuild runs; return the next stamp.

    Paced at 100 Hz of wall time, as a sensor does: a loop that publishes as fast as it can
    keeps the GIL from the rebuild thread and measures nothing a vehicle would do.
    """
    n = len(harness.got['slosh/wrench'])
    end = time.monotonic() + 30.0  # a rebuild takes 0.5-3 s (more if numba recompiles)
    while harness.node.rebuild_state == 'building' and time.monotonic() < end:
        harness.imu(imu_msg(t))
        harness.spin_for(0.01)
        t += 0.01
    assert harness.node.rebuild_state == 'idle'
    assert harness.spin_until(lambda: len(harness.got['slosh/wrench']) >= n + 1)
    return t


def test_fill_change_by_topic_rebuilds_in_background(harness):
    harness.stream(1.0, 1.5, 100.0, speed=10.0)
    m60 = -_liquid_force_z(harness) / G
    harness.fill([0.3, 0.3, 0.3])
    assert harness.node.rebuild_state == 'building'
    # IMU processing goes on with the old model while the new one is built.
    n = len(harness.got['slosh/wrench'])
    t = _run_while_building(harness, 1.5)
    assert len(harness.got['slosh/wrench']) > n  # outputs went on during the build
    harness.stream(t, t + 0.3, 100.0, speed=10.0)
    m30 = -_liquid_force_z(harness) / G
    assert m30 == pytest.approx(m60 * 0.5, rel=0.01)
    diag = harness.diagnostics(feed=True)
    assert values(diag['model health'])['node.rebuilds'] == '1'
    risk = values(diag['rollover risk'])
    assert risk['fills'] == '0.3, 0.3, 0.3'


def test_fill_change_by_parameter(harness):
    harness.stream(1.0, 1.2, 100.0)
    m60 = -_liquid_force_z(harness) / G
    assert harness.node.set_parameters([Parameter('tank.fill', value=[0.6, 0.6, 0.9])])[0] \
        .successful
    t = _run_while_building(harness, 1.2)
    harness.stream(t, t + 0.1, 100.0)
    comps = load_config(CONFIG).tank.compartments
    share = comps[2].length / sum(c.length for c in comps)
    m = -_liquid_force_z(harness) / G
    assert m == pytest.approx(m60 * (1.0 + share * 0.3 / 0.6), rel=0.01)


def test_rejected_fill_topic_is_reported(harness):
    harness.stream(1.0, 1.2, 100.0)
    harness.fill([0.5, 0.5])
    harness.fill([0.5, 1.5, 0.5])
    diag = harness.diagnostics(feed=True)
    health = diag['input health']
    assert level(health) >= Level.WARN
    assert '[0, 1]' in values(health)['fill.last_callback_error']
    assert values(health)['fill.callback_errors'] == '2'
    assert harness.node.rebuild_state == 'idle'


def test_geometry_change_by_parameter(harness):
    harness.stream(1.0, 1.2, 100.0)
    m = -_liquid_force_z(harness) / G
    assert harness.node.set_parameters([Parameter('tank.liquid_density', value=1000.0)])[0] \
        .successful
    t = _run_while_building(harness, 1.2)
    harness.stream(t, t + 0.1, 100.0)
    assert -_liquid_force_z(harness) / G == pytest.approx(m * 1000.0 / 840.0, rel=1e-3)


def test_topics_are_remappable():
    h = Harness(cli_args=['--ros-args', '-r', 'imu/data:=/sensors/imu',
                          '-r', 'slosh/wrench:=/out/wrench'], discover_imu=False)
    try:
        got = []
        from geometry_msgs.msg import WrenchStamped
        from rclpy.qos import qos_profile_sensor_data
        from sensor_msgs.msg import Imu

        pub = h.probe.create_publisher(Imu, '/sensors/imu', qos_profile_sensor_data)
        h.probe.create_subscription(WrenchStamped, '/out/wrench', got.append, 10)
        assert h.spin_until(lambda: pub.get_subscription_count() >= 1)
        for k in range(5):
            pub.publish(imu_msg(1.0 + 0.01 * k))
            h.spin_until(lambda k=k: len(got) > k, 2.0)
        assert len(got) == 5
        assert not h.got['slosh/wrench']
    finally:
        h.close()


def test_use_sim_time_drives_the_stale_check():
    """Under use_sim_time the stale timer follows /clock, not the wall clock."""
    h = Harness(use_sim_time=True)
    try:
        h.clock(50.0)
        h.spin_for(0.2)
        for k in range(50):
            h.clock(50.0 + k * 0.01)
            h.imu(imu_msg(50.0 + k * 0.01))
        status = h.got['rollover/status']
        # Wall time passes, the sim clock stands still: not STALE.
        h.spin_for(1.0)
        assert level(status[-1].status[0]) != Level.STALE
        # The sim clock moves on past estimator.imu_timeout: STALE.
        for k in range(1, 11):
            h.clock(50.5 + 0.1 * k)
            h.spin_for(0.05)
        assert h.spin_until(lambda: level(status[-1].status[0]) == Level.STALE, 3.0)
    finally:
        h.close()


def test_j_turn_through_topics_raises_warn():
    """A short J-turn at speed through the topics raises at least WARN on rollover/status."""
    h = Harness()
    try:
        speed, rate = 20.0, 100.0
        status = h.got['rollover/status']
        for k in range(int(4.0 * rate)):
            t = 10.0 + k / rate
            ramp = min(max((t - 10.5) / 0.5, 0.0), 1.0)
            a_y = 3.0 * ramp
            if k % 10 == 0:
                h.odom(t, speed)
                h.steer(0.1 * ramp)
            h.imu(imu_msg(t, f=(0.0, a_y, G), w=(0.0, 0.0, a_y / speed)))
        raising = (Level.WARN, Level.ERROR)
        assert h.spin_until(lambda: any(level(m.status[0]) in raising for m in status))
        raised = next(m.status[0] for m in status if level(m.status[0]) in raising)
        assert math.isfinite(float(values(raised)['ltr']))
    finally:
        h.close()


def test_joint_state_steering_and_twist_speed():
    """steering.message joint_state and speed.message twist_stamped feed the prediction."""
    from geometry_msgs.msg import TwistStamped
    from sensor_msgs.msg import JointState

    from tank_slosh_ros.ros.conversions import seconds_to_time

    h = Harness({'steering.message': 'joint_state', 'steering.joint_name': 'steer',
                 'steering.ratio': 20.0, 'speed.message': 'twist_stamped'})
    try:
        joints = h.publisher(JointState, 'steering_angle')
        twists = h.publisher(TwistStamped, 'odom')
        for k in range(100):
            t = 3.0 + 0.01 * k
            if k % 5 == 0:
                js = JointState(name=['left', 'steer'], position=[0.0, 0.4])  # wheel 0.02 rad
                js.header.stamp = seconds_to_time(t)
                tw = TwistStamped()
                tw.header.stamp = seconds_to_time(t)
                tw.twist.linear.x = 15.0
                n_s, n_v = h.node.counters['steering'].received, h.node.counters['speed'].received
                joints.publish(js)
                twists.publish(tw)
                assert h.spin_until(lambda n_s=n_s, n_v=n_v: h.node.counters['steering']
                                    .received > n_s and h.node.counters['speed'].received > n_v)
            h.imu(imu_msg(t, f=(0.0, 15.0 * 15.0 * 0.02 / 9.0, G)))
        diag = h.diagnostics()  # health is taken at the last IMU stamp
        inputs = values(diag['input health'])
        assert inputs['steering.status'] == 'ok' and inputs['speed.status'] == 'ok'
        assert 'steering 0.02' in inputs['steering.message']
        statuses = [values(m.status[0]) for m in h.got['rollover/status']]
        assert any(v.get('imu_only') == 'false' for v in statuses)
        assert h.node.counters['steering'].errors == 0
    finally:
        h.close()


def _rss_mb() -> float:
    """This process's resident memory, MB (Linux ``/proc/self/statm``)."""
    with open('/proc/self/statm') as f:
        return int(f.read().split()[1]) * 4096 / 1e6


def test_issue12_fill_flood_is_coalesced(harness):
    """Item 8: 20 fill changes within 0.5 s, three times over, with IMU samples between.

    One rebuild thread at any time, fewer builds than requests (a request that arrives while
    a build runs replaces the one waiting), the newest fills end up in the model, and memory
    after the third flood is within 20 MB of that after the first (the same fills: a
    superseded model is not kept).
    """
    harness.stream(1.0, 1.2, 100.0, speed=10.0)
    m60 = -_liquid_force_z(harness) / G
    # A cold model build takes 0.1-0.5 s; with the disk model cache warm it takes ~0, and
    # then every request would be built before the next came: hold each build 0.15 s.
    rebuilder = harness.node._rebuilder
    build = rebuilder._build
    rebuilder._build = lambda config: time.sleep(0.3) or build(config)
    floods = [[0.2 + 0.03 * j] * 3 for j in range(20)]
    t, builds, rss, threads = 1.2, [], [], set()
    for _ in range(3):
        before = harness.node.builds
        for fills in floods:
            harness.fill(fills)
            threads.add(sum('rebuild' in th.name for th in threading.enumerate()))
            for _ in range(2):  # 100 Hz of IMU beside 40 Hz of fills
                harness.imu(imu_msg(t))
                t += 0.01
                harness.spin_for(0.0125)
        t = _run_while_building(harness, t)
        harness.settle()
        builds.append(harness.node.builds - before)
        rss.append(_rss_mb())
    assert threads == {1}
    assert all(1 <= b < len(floods) for b in builds), builds
    harness.stream(t, t + 0.2, 100.0, speed=10.0)
    m = -_liquid_force_z(harness) / G
    assert m == pytest.approx(m60 * floods[-1][0] / 0.6, rel=0.01)
    assert rss[2] - rss[0] <= 20.0, (rss, builds)


def _paced(harness, seconds: float, rate: float) -> dict[str, DiagnosticStatus]:
    """IMU, steering and odometry at ``rate`` Hz of wall time (0: none), stamped with the node
    clock, for ``seconds``; the topic statuses of the last ``/diagnostics`` after it."""
    n0 = len(harness.got['/diagnostics'])
    end, next_send = time.monotonic() + seconds, time.monotonic()
    while time.monotonic() < end:
        if rate > 0.0 and time.monotonic() >= next_send:
            now = harness.node.get_clock().now().nanoseconds * 1e-9
            harness.imu(imu_msg(now), wait=False)
            harness.odom(now, 10.0, wait=False)
            harness.steer(0.0, wait=False)
            next_send += 1.0 / rate
        harness.executor.spin_once(timeout_sec=0.002)
    assert len(harness.got['/diagnostics']) > n0 + 5
    return {s.name.split(': ', 1)[1]: s for s in harness.got['/diagnostics'][-1].status
            if s.name.endswith('topic status')}


def test_issue16_topic_status_moves_ok_warn_error_as_an_input_slows_and_stops():
    """diagnostic_updater's FrequencyStatus and TimeStampStatus per input: in [50, 200] Hz
    OK, at 10 Hz WARN (below 45 Hz, the 10 % tolerance), stopped ERROR; a window of 5
    updates at 10 Hz of /diagnostics, so each phase of 1.5 s holds two whole windows."""
    bounds = [50.0, 200.0]
    h = Harness({'node.diagnostics_rate': 10.0, 'node.imu_rate': bounds,
                 'node.steering_rate': bounds, 'node.speed_rate': bounds})
    try:
        names = ['/imu/data topic status', '/steering_angle topic status', '/odom topic status']
        ok = _paced(h, 1.5, 100.0)
        slow = _paced(h, 1.5, 10.0)
        stopped = _paced(h, 1.5, 0.0)
        for name in names:
            assert (level(ok[name]), ok[name].message) == (
                Level.OK, 'Desired frequency met; Timestamps are reasonable.'
                if name != '/steering_angle topic status' else 'Desired frequency met')
            rate = float(values(ok[name])['Actual frequency (Hz)'])
            assert 45.0 <= rate <= 220.0
            assert values(ok[name])['Minimum acceptable frequency (Hz)'] == '45.000000'
            assert level(slow[name]) == Level.WARN
            assert slow[name].message.startswith('Frequency too low.')
            assert level(stopped[name]) == Level.ERROR
            assert stopped[name].message.startswith('No events recorded.')
            assert values(stopped[name])['Events in window'] == '0'
        # the steering topic (Float64, no header) has no timestamp keys
        assert 'Latest timestamp delay:' not in values(ok['/steering_angle topic status'])
        assert float(values(ok['/imu/data topic status'])['Latest timestamp delay:']) < 5.0
    finally:
        h.close()
