"""The executors ``tank-slosh monitor`` spins the node on (``tank_slosh_ros.ros.executor``):
the monitor's parameter services, timers, sim time and shutdown on each, an idle spin that
stays idle, and the properties of rclpy's ``EventsExecutor`` the monitor relies on.

The other ``test_node*.py`` modules run the node on the default, the ``EventsExecutor``.
"""

from __future__ import annotations

import contextlib
import gc
import threading
import time
from collections.abc import Iterator

import pytest
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import QoSProfile
from rclpy.task import Future
from rosgraph_msgs.msg import Clock
from test_node_harness import Harness, imu_msg, values

from tank_slosh_ros.ros.conversions import seconds_to_time
from tank_slosh_ros.ros.executor import EXECUTORS, SPIN_TIMEOUT, make_executor, spin


@pytest.fixture(params=EXECUTORS)
def harness(request) -> Iterator[Harness]:
    h = Harness(executor=request.param)
    yield h
    h.close()


# -- the monitor on it ----------------------------------------------------------------------
def _call(harness: Harness, future: Future, timeout: float = 10.0):
    harness.executor.spin_until_future_complete(future, timeout_sec=timeout)
    assert future.done(), 'no service response'
    return future.result()


def test_parameter_services_accept_and_reject(harness):
    """set_parameters / get_parameters over the node's services (a probe's client)."""
    client = AsyncParameterClient(harness.probe, harness.node.get_name())
    assert client.wait_for_services(timeout_sec=10.0)
    response = _call(harness, client.set_parameters([Parameter('warning.warn_ltr',
                                                               value=0.9)]))
    assert not response.results[0].successful
    assert 'warning.warn_ltr' in response.results[0].reason
    assert harness.node.get_parameter('warning.warn_ltr').value == 0.6
    response = _call(harness, client.set_parameters([Parameter('warning.hold_time',
                                                               value=0.7)]))
    assert response.results[0].successful, response.results[0].reason
    assert harness.node.config.params['warning.hold_time'] == 0.7
    got = _call(harness, client.get_parameters(['warning.hold_time', 'warning.warn_ltr']))
    assert [v.double_value for v in got.values] == [0.7, 0.6]
    # issue 12 item 6: a rate the timers cannot honour crashed the node; now refused with why
    response = _call(harness, client.set_parameters([Parameter('node.status_rate',
                                                               value=1e-10)]))
    assert not response.results[0].successful
    assert 'node.status_rate' in response.results[0].reason
    # IMU processing goes on through all of it.
    harness.stream(1.0, 1.1, 100.0)
    assert len(harness.got['slosh/wrench']) == 10


def test_timers_recreated_at_run_time_are_served(harness):
    """A node.* rate change destroys and re-creates the timers; the new ones fire."""
    harness.stream(1.0, 1.1, 100.0)
    assert harness.node.set_parameters([Parameter('node.diagnostics_rate',
                                                  value=10.0)])[0].successful
    n = len(harness.got['/diagnostics'])
    t, start = 1.1, time.monotonic()
    while time.monotonic() - start < 1.0:  # keep the IMU fresh meanwhile
        harness.imu(imu_msg(t))
        harness.spin_for(0.01)
        t += 0.01
    # 10 Hz for 1 s of wall time: about 10 (the old 1 Hz timer would give at most 2).
    assert len(harness.got['/diagnostics']) - n >= 5
    assert values(harness.diagnostics()['model health'])['node.rebuild_state'] == 'idle'


def test_use_sim_time_switched_on_at_run_time(harness):
    """The /clock subscription that rclpy adds then is served (the wait set is rebuilt; the
    events executor registers a listener on it)."""
    harness.stream(1.0, 1.1, 100.0)  # the wait set is built (and used) before the switch
    assert harness.node.set_parameters([Parameter('use_sim_time', value=True)])[0].successful
    pub = harness.probe.create_publisher(Clock, '/clock', QoSProfile(depth=10))
    assert harness.spin_until(lambda: pub.get_subscription_count() >= 1)
    pub.publish(Clock(clock=seconds_to_time(1234.5)))
    assert harness.spin_until(
        lambda: harness.node.get_clock().now().nanoseconds == 1_234_500_000_000)


@pytest.mark.parametrize('kind', EXECUTORS)
def test_spin_idles_and_ends_on_context_shutdown(kind):
    """What SIGINT/SIGTERM do (rclpy's handler shuts the context down): ``spin`` ends soon
    after (ExternalShutdownException, or a return from the single executor's loop); and until
    then an idle node costs next to no CPU (``EventsExecutor.spin()`` itself would take a whole
    core and never end)."""
    h = Harness(executor=kind)
    try:
        delay = 2.0
        timer = threading.Timer(delay, rclpy.shutdown, kwargs={'context': h.context})
        gc.collect()  # a full collection of this test process's heap is not the executor's
        start, cpu = time.monotonic(), time.thread_time()
        timer.start()
        with contextlib.suppress(ExternalShutdownException):  # single may just return
            spin(h.executor)
        assert not h.context.ok()
        elapsed, used = time.monotonic() - start, time.thread_time() - cpu
        timer.join()
        # Ends: the shutdown wakes the executor (5 s: ros2 launch's sigterm_timeout).
        assert elapsed < delay + 5.0
        # Idle: this (the spinning) thread runs the node's timers and the probe's
        # subscriptions; a busy wait is ~1.0 (DDS's and other tests' threads are not counted).
        assert used < 0.5 * elapsed, f'{used:.2f} s CPU in {elapsed:.2f} s of spin'
    finally:
        h.executor.shutdown(timeout_sec=1.0)
        h.node.destroy_node()
        h.probe.destroy_node()
        rclpy.try_shutdown(context=h.context)


# -- rclpy's EventsExecutor as the monitor relies on it ----------------------------------------
def test_events_executor_as_the_monitor_uses_it():
    """The ``EventsExecutor`` (``rclpy.experimental``, rclpy 7.1) properties named in
    ``ros/executor.py``.  A failure names the one that broke."""
    h = Harness(executor='events')
    try:
        # The node creates no guard condition (the EventsExecutor refuses them).
        assert not list(h.node.guards), 'the monitor node has a guard condition'
        guard = h.probe.create_guard_condition(lambda: None)
        with pytest.raises(RuntimeError, match='Guard conditions not supported'):
            # spin_once ends after the first user callback: the node's timers may come
            # before the entity update that finds the guard.
            for _ in range(200):
                h.executor.spin_once(timeout_sec=0.05)
        h.probe.destroy_guard_condition(guard)
        # A callback of (*args) (the node's guarded timers) is called with no argument.
        got = []
        timer = h.probe.create_timer(0.01, lambda *args: got.append(args))
        assert h.spin_until(lambda: len(got) >= 3)
        assert set(got) == {()}, got
        h.probe.destroy_timer(timer)
        # spin_until_future_complete with a timeout returns at its timeout, idle, and at once
        # when the future completes.
        gc.collect()
        wait = 2 * SPIN_TIMEOUT
        start, cpu = time.monotonic(), time.thread_time()
        h.executor.spin_until_future_complete(Future(), timeout_sec=wait)
        elapsed, used = time.monotonic() - start, time.thread_time() - cpu
        assert elapsed >= 0.9 * wait, f'returned after {elapsed:.2f} s of {wait:.1f}'
        assert used < 0.5 * elapsed, f'{used:.2f} s CPU in {elapsed:.2f} s of waiting'
        done = Future()
        threading.Timer(0.1, done.set_result, (7,)).start()
        h.executor.spin_until_future_complete(done, timeout_sec=30.0)
        assert done.result() == 7
    finally:
        h.close()


def test_make_executor_refuses_an_unknown_kind():
    with pytest.raises(ValueError, match="unknown executor 'lean'"):
        make_executor('lean')
