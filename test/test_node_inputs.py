"""Bad input at the node level (issue 4 §3): the node stays up and /diagnostics says why."""

from __future__ import annotations

import math
import random
import time

import pytest
from rclpy.serialization import serialize_message
from sensor_msgs.msg import Imu, JointState
from test_node_harness import FRAME, G, Harness, imu_msg, level, turn_force, values

from tank_slosh_ros.estimator import Level

NAN, INF = math.nan, math.inf


@pytest.fixture
def harness():
    h = Harness()
    yield h
    h.close()


def alive(h: Harness, t0: float, n: int = 10) -> None:
    """Good samples after the bad ones still give outputs, one per sample."""
    h.settle()
    before = len(h.got['slosh/wrench'])
    t0 = max(t0, h.last_stamp + 0.01)
    h.stream(t0, t0 + n / 100.0, 100.0)
    assert h.spin_until(lambda: len(h.got['slosh/wrench']) == before + n)


def imu_health(h: Harness, *, feed: bool = True) -> tuple[int, dict[str, str], str]:
    status = h.diagnostics(feed=feed)['input health']
    return level(status), values(status), status.message


@pytest.mark.parametrize('field', ['f', 'w'])
@pytest.mark.parametrize('bad', [NAN, INF])
def test_non_finite_fields_are_rejected(harness, field, bad):
    harness.stream(1.0, 1.1, 100.0)
    kwargs = {'f': dict(f=(0.0, bad, G)), 'w': dict(w=(0.0, 0.0, bad))}[field]
    harness.imu(imu_msg(1.1, **kwargs))
    assert harness.node.counters['imu'].rejected == 1
    alive(harness, 1.11)
    lvl, v, message = imu_health(harness)
    assert lvl == Level.WARN
    assert v['imu.rejected'] == 'non_finite=1'
    assert 'imu: 1 samples rejected' in message and 'non-finite' in message


@pytest.mark.parametrize('q', [(0.0, 0.0, 0.0, 0.0), (0.0, 0.0, NAN, 1.0)])
def test_bad_quaternion_falls_back_to_the_filter(harness, q):
    """A zero or non-finite orientation with a covariance is not used; the sample is."""
    harness.stream(1.0, 1.1, 100.0)
    harness.imu(imu_msg(1.1, q=q, cov0=0.01))
    # orientation_covariance[0] == -1: no orientation at all, so any quaternion is fine.
    harness.imu(imu_msg(1.11, q=q, cov0=-1.0))
    assert harness.node.counters['imu'].rejected == 0
    alive(harness, 1.12)
    _, v, _ = imu_health(harness)
    assert 'bad_orientation=1' in v['imu.events']


@pytest.mark.parametrize('case', ['zero', 'backwards', 'duplicate'])
def test_bad_stamps_are_rejected(harness, case):
    harness.stream(5.0, 5.5, 100.0)
    stamp = {'zero': 0.0, 'backwards': 5.2, 'duplicate': 5.49}[case]
    n = len(harness.got['slosh/wrench'])
    harness.imu(imu_msg(stamp))
    harness.spin_for(0.05)
    assert len(harness.got['slosh/wrench']) == n
    assert harness.node.counters['imu'].rejected == 1
    alive(harness, 5.5)
    lvl, v, message = imu_health(harness)
    reason = {'zero': 'bad_stamp', 'backwards': 'backwards', 'duplicate': 'duplicate'}[case]
    assert v['imu.rejected'] == f'{reason}=1'
    assert lvl == Level.WARN and 'imu: 1 samples rejected' in message


def test_stamp_jump_resets_and_goes_on(harness):
    harness.stream(5.0, 5.5, 100.0)
    # a 54.5 s gap: the first sample after it is held back ('ahead'), the second confirms the
    # new time line and the dynamic state restarts from it
    harness.stream(60.0, 60.1, 100.0)
    assert harness.node.counters['imu'].rejected == 1
    assert harness.got['slosh/wrench'][-9].header.stamp.sec == 60
    alive(harness, 60.1)
    assert imu_health(harness)[1]['imu.rejected'] == 'ahead=1'


def test_issue12_one_stamp_far_ahead_neither_resets_nor_blocks(harness):
    """A single stamp 1000 s ahead among valid samples: refused, and the valid samples after
    it are answered (before, it restarted the state and the next valid sample was refused as
    going backwards)."""
    harness.stream(5.0, 5.5, 100.0)
    harness.imu(imu_msg(1005.5))
    harness.last_stamp = 5.49  # the valid stream goes on from where it was
    alive(harness, 5.5)
    assert harness.got['slosh/wrench'][-1].header.stamp.sec == 5
    assert harness.node.counters['imu'].rejected == 1


def test_burst_at_ten_times_the_rate(harness):
    harness.stream(1.0, 1.2, 100.0)
    n = 500
    start = time.monotonic()
    for k in range(n):  # 1 kHz (10 x the stream's rate), without waiting for each sample
        harness.imu(imu_msg(1.2 + k * 0.001), wait=False)
        while time.monotonic() < start + (k + 1) * 0.001:
            harness.executor.spin_once(timeout_sec=0.0002)
    harness.spin_until(lambda: harness.node.counters['imu'].received >= 20 + n, 3.0)
    received = harness.node.counters['imu'].received - 20
    # best effort into a queue of IMU_QOS's depth, published and taken in this one thread:
    # a stall of the test process drops some (76 % arrived once on a loaded 2-core host;
    # all of them on an idle one); what must hold is that none is rejected and the node goes on
    assert received >= 0.5 * n
    assert harness.node.counters['imu'].rejected == 0
    harness.settle()
    alive(harness, 2.0)
    _, v, _ = imu_health(harness)
    assert int(v['imu.received']) >= received + 20 + 10


def test_wrong_frame_id_is_rejected(harness):
    harness.stream(1.0, 1.1, 100.0)
    for k in range(5):
        harness.imu(imu_msg(1.1 + 0.01 * k, frame='camera_link'))
    assert harness.node.counters['imu'].rejected == 5
    alive(harness, 1.2)
    lvl, v, message = imu_health(harness)
    assert lvl == Level.WARN and 'camera_link' in message
    assert v['imu.rejected'] == 'wrong_frame=5'


def test_inputs_stop_then_stale_then_recovery(harness):
    harness.stream(1.0, 1.5, 100.0, speed=10.0)
    status = harness.got['rollover/status']
    assert harness.spin_until(lambda: level(status[-1].status[0]) == Level.OK)
    # Nothing arrives for longer than estimator.imu_timeout (0.5 s) of node clock.
    assert harness.spin_until(lambda: level(status[-1].status[0]) == Level.STALE, 3.0)
    lvl, v, _ = imu_health(harness, feed=False)
    # diagnostic_updater's levels: a stopped input is ERROR (STALE is the aggregator's)
    assert lvl == Level.ERROR and v['imu.status'] == 'stale'
    harness.stream(1.5 + 1.0, 3.0, 100.0, speed=10.0)
    assert harness.spin_until(lambda: level(status[-1].status[0]) == Level.OK, 3.0)
    assert imu_health(harness)[1]['imu.status'] == 'ok'


def test_gravity_on_the_wrong_axis(harness):
    """An IMU mounted 90 degrees off its configured rotation reads g along x."""
    for k in range(100):
        harness.imu(imu_msg(1.0 + 0.01 * k, f=(G, 0.0, 0.0)))
    lvl, v, message = imu_health(harness, feed=False)
    assert lvl == Level.ERROR
    assert 'imu.rotation' in message and 'REP 145' in message
    assert v['imu.rejected'].startswith('gravity=')
    # Once the IMU reads +g up again it is used again (after the filtered force has turned).
    rejected = harness.node.counters['imu'].rejected
    harness.stream(2.1, 3.1, 100.0)
    assert harness.node.counters['imu'].rejected < rejected + 50
    alive(harness, 3.1)


def test_non_finite_steering_and_speed_are_counted(harness):
    harness.stream(1.0, 1.1, 100.0)
    harness.steer(NAN)
    harness.odom(1.1, INF)
    lvl, v, _ = imu_health(harness)
    assert lvl >= Level.WARN
    assert v['steering.callback_errors'] == '1'
    assert 'not finite' in v['steering.last_callback_error']
    assert v['speed.callback_errors'] == '1'
    alive(harness, 1.2)


def test_bytes_that_are_no_imu_message_are_counted(harness):
    """The IMU subscription is raw: undecodable bytes are a callback error, not a crash."""
    harness.stream(1.0, 1.1, 100.0)
    before = harness.node.counters['imu'].received
    harness.imu_pub.publish(b'\x00\x01\x00\x00' + bytes(10))
    assert harness.spin_until(lambda: harness.node.counters['imu'].received > before)
    assert harness.node.counters['imu'].errors == 1
    assert harness.node.counters['imu'].rejected == 0
    alive(harness, 1.11)
    _, v, _ = imu_health(harness)
    assert v['imu.callback_errors'] == '1'
    assert 'not a serialized sensor_msgs/Imu' in v['imu.last_callback_error']


def test_joint_state_without_the_joint():
    h = Harness({'steering.message': 'joint_state', 'steering.joint_name': 'front_steer'})
    try:
        h.stream(1.0, 1.1, 100.0)
        pub = h.publisher(JointState, 'steering_angle')
        before = h.node.counters['steering'].received
        pub.publish(JointState(name=['left_wheel'], position=[0.1]))
        assert h.spin_until(lambda: h.node.counters['steering'].received > before)
        v = values(h.diagnostics(feed=True)['input health'])
        assert "no joint 'front_steer'" in v['steering.last_callback_error']
        pub.publish(JointState(name=['front_steer'], position=[0.05]))
        assert h.spin_until(lambda: h.node.counters['steering'].received > before + 1)
        assert h.node.counters['steering'].errors == 1
    finally:
        h.close()


def test_estimator_exception_is_caught_and_reported(harness, monkeypatch):
    harness.stream(1.0, 1.1, 100.0)

    def broken(sample, **options):
        raise ZeroDivisionError('simulated bug')

    monkeypatch.setattr(harness.node._estimator, 'update_imu', broken)
    for k in range(3):
        harness.imu(imu_msg(1.1 + 0.01 * k))
    status = harness.diagnostics()['model health']
    assert level(status) >= Level.WARN
    assert 'ZeroDivisionError' in status.message
    assert values(status)['node.estimator_exceptions'] == '3'
    monkeypatch.undo()
    alive(harness, 1.2)



def test_issue12_a_wrapped_lost_count_is_no_count():
    """Item 9: a ``message_lost`` change read as unsigned from a negative (2^64 - k) or beyond
    any real count adds nothing; real counts add themselves."""
    from tank_slosh_ros.ros.node import lost_change

    assert lost_change(3) == 3
    assert lost_change(0) == 0
    assert lost_change(18446744086594453504) == 0
    assert lost_change((1 << 64) - 5) == 0
    assert lost_change(-2) == 0


_SPECIAL = (math.nan, math.inf, -math.inf, 0.0, -0.0, 1e308, -1e308, 1e3, -1e4, 5e-324)


def _malformed(rng: random.Random, t: float, valid: bytes) -> Imu | bytes:
    """One malformed IMU message near stamp ``t``: bytes that are no message, a message cut
    short or with flipped bytes, or a message with one field (or all) out of any sense."""
    kind = rng.randrange(6)
    if kind == 0:
        return bytes(rng.randrange(256) for _ in range(rng.randrange(200)))
    if kind == 1:
        return valid[:rng.randrange(len(valid))]
    if kind == 2:
        raw = bytearray(valid)
        for _ in range(rng.randint(1, 8)):
            raw[rng.randrange(len(raw))] = rng.randrange(256)
        return bytes(raw)
    if kind == 3:
        return imu_msg(t, f=(0.0, 0.0, 0.0), w=(0.0, 0.0, 0.0))   # a driver's dropout
    f, w = [0.0, 1.0, G], [0.0, 0.0, 1.0 / 15.0]
    q, cov0, stamp, frame = [0.0, 0.0, 0.0, 1.0], -1.0, t, FRAME
    value = rng.choice(_SPECIAL)
    field = rng.randrange(12)
    if field < 3:
        f[field] = value
    elif field < 6:
        w[field - 3] = value
    elif field < 10:
        q[field - 6], cov0 = value, 0.01
    elif field == 10:
        stamp = rng.choice((1e-9, t - 100.0, t + 1e5, t + 0.6, 2.0**31 - 1.0))
    else:
        frame = rng.choice(('', 'base_link', 'x' * 300, 'ünï'))
    return imu_msg(stamp, f=tuple(f), w=tuple(w), q=tuple(q), cov0=cov0, frame=frame)


def _rss_mb() -> float:
    with open('/proc/self/statm') as f:
        return int(f.read().split()[1]) * 4096 / 1e6


def _check_outputs(h: Harness, live: list[int]) -> None:
    """Every wrench and LTR received so far finite, the levels kept in ``live``; then the
    received messages are dropped (the probe's lists would grow the process's memory)."""
    assert all(math.isfinite(v) for m in h.got['slosh/wrench']
               for v in (m.wrench.force.x, m.wrench.force.y, m.wrench.force.z,
                         m.wrench.torque.x, m.wrench.torque.y, m.wrench.torque.z))
    assert all(math.isfinite(m.data) and -1.0 <= m.data <= 1.0 for m in h.got['rollover/ltr'])
    live += [level(m.status[0]) for m in h.got['rollover/status']]
    for topic in ('slosh/wrench', 'rollover/ltr', 'rollover/ttr', 'rollover/status',
                  '/diagnostics', 'slosh/markers'):
        h.got[topic].clear()


@pytest.fixture
def sim_harness():
    h = Harness(use_sim_time=True)
    yield h
    h.close()


def test_issue12_malformed_messages_among_valid_ones(sim_harness, count=10_000):
    """Acceptance of issue 12: 10,000 malformed IMU messages among valid samples of a steady
    0.1 g turn at 15 m/s (one or two after each valid one): the node stays up, no estimator
    exception, every output finite, never ERROR, every valid sample after the last glitch
    answered with a finite wrench, and resident memory within 20 MB of that after the first
    1,000.

    The node runs on ``/clock`` set to each valid sample's stamp: whether the IMU went stale
    is then decided by the stream, not by how long this (shared, loaded) host took to pass
    30,000 messages (a 0.5 s stall of the wall clock was STALE in one CI run).
    """
    harness = sim_harness
    rng = random.Random(12)
    t, sent, rss, levels = 1.0, 0, [], []
    harness.stream(t, t + 0.5, 100.0, speed=15.0, f=turn_force(1.0),
                   w=lambda _: (0.0, 0.0, 1.0 / 15.0))
    t += 0.5
    while sent < count:
        harness.clock(t)
        if round(t * 100) % 10 == 0:
            harness.odom(t, 15.0)
        good = imu_msg(t, f=(0.0, 1.0, G), w=(0.0, 0.0, 1.0 / 15.0))
        harness.imu(good)
        valid = serialize_message(good)
        for _ in range(rng.randint(1, 2)):
            bad = _malformed(rng, t + 0.005, valid)
            before = harness.node.counters['imu'].received
            harness.imu_pub.publish(bad)
            assert harness.spin_until(lambda b=before: harness.node.counters['imu'].received > b)
            sent += 1
            if sent % 1_000 == 0:
                harness.spin_for(0.05)
                _check_outputs(harness, levels)
                rss.append(_rss_mb())
        t += 0.01
    harness.spin_for(0.05)
    _check_outputs(harness, levels)
    for k in range(100):                          # after the last glitch: all answered
        harness.clock(t + 0.01 * k)
        harness.imu(imu_msg(t + 0.01 * k, f=(0.0, 1.0, G), w=(0.0, 0.0, 1.0 / 15.0)))
    assert harness.spin_until(lambda: len(harness.got['slosh/wrench']) == 100)
    _check_outputs(harness, levels)
    live = levels[levels.index(Level.OK):]        # STALE before the first sample is right
    assert Level.ERROR not in live and Level.STALE not in live, sorted(set(live))
    model = values(harness.diagnostics(feed=True)['model health'])
    assert model['node.estimator_exceptions'] == '0'
    assert rss[-1] - rss[0] <= 20.0, rss
