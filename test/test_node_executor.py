"""``LeanExecutor``: the monitor's parameter services, timers and shutdown on it, and the rclpy
executor semantics it must keep (tasks, coroutines, guard conditions, entities that come and go).

The other ``test_node*.py`` modules run the node on rclpy's ``SingleThreadedExecutor``, the
default of ``tank-slosh monitor``.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator

import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import QoSProfile
from rclpy.task import Future
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64
from test_node_harness import Harness, free_domain, imu_msg, values

from tank_slosh_ros.ros.conversions import seconds_to_time
from tank_slosh_ros.ros.executor import LeanExecutor


@pytest.fixture
def harness() -> Iterator[Harness]:
    h = Harness(executor=LeanExecutor)
    yield h
    h.close()


class _Bare:
    """A context, a node and a ``LeanExecutor`` for the executor-only tests."""

    def __init__(self) -> None:
        self.context = Context()
        rclpy.init(context=self.context, domain_id=free_domain())
        self.node = Node('lean_test', context=self.context)
        self.executor = LeanExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin_until(self, done, timeout: float = 5.0) -> bool:
        end = time.monotonic() + timeout
        while not done() and time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)
        return done()

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


@pytest.fixture
def bare() -> Iterator[_Bare]:
    b = _Bare()
    yield b
    b.close()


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
    """The /clock subscription that rclpy adds then is waited on (the wait set is rebuilt)."""
    harness.stream(1.0, 1.1, 100.0)  # the wait set is built (and used) before the switch
    assert harness.node.set_parameters([Parameter('use_sim_time', value=True)])[0].successful
    pub = harness.probe.create_publisher(Clock, '/clock', QoSProfile(depth=10))
    assert harness.spin_until(lambda: pub.get_subscription_count() >= 1)
    pub.publish(Clock(clock=seconds_to_time(1234.5)))
    assert harness.spin_until(
        lambda: harness.node.get_clock().now().nanoseconds == 1_234_500_000_000)


def test_context_shutdown_from_another_thread_ends_spin():
    """What SIGINT/SIGTERM do (rclpy's handler shuts the context down): spin raises
    ExternalShutdownException at once."""
    h = Harness()
    try:
        timer = threading.Timer(0.3, rclpy.shutdown, kwargs={'context': h.context})
        timer.start()
        start = time.monotonic()
        with pytest.raises(ExternalShutdownException):
            h.executor.spin()
        assert time.monotonic() - start < 2.0
        timer.join()
    finally:
        h.executor.shutdown(timeout_sec=1.0)
        h.node.destroy_node()
        h.probe.destroy_node()
        rclpy.try_shutdown(context=h.context)


def test_wait_set_is_kept_while_only_messages_arrive(harness, monkeypatch):
    """The per-message saving: no rebuild of the wait set while the entities stay the same."""
    rebuilds = []
    original = LeanExecutor._rebuild

    def counted(self):
        rebuilds.append(1)
        return original(self)

    monkeypatch.setattr(LeanExecutor, '_rebuild', counted)
    harness.stream(1.0, 1.5, 100.0, speed=10.0)
    assert len(harness.got['slosh/wrench']) == 50
    assert len(rebuilds) <= 1  # at most the one after the harness's own set-up


# -- rclpy semantics kept -------------------------------------------------------------------
def test_executor_shutdown_from_another_thread_ends_spin(bare):
    bare.node.create_timer(0.01, lambda: None)
    thread = threading.Thread(target=bare.executor.spin)
    thread.start()
    time.sleep(0.2)
    assert bare.executor.shutdown(timeout_sec=2.0)
    thread.join(timeout=2.0)
    assert not thread.is_alive()


def test_plain_and_coroutine_callbacks(bare):
    """A plain callback runs directly, a coroutine one through a Task that awaits a future."""
    node, plain, awaited = bare.node, [], []
    gate = Future()

    async def coroutine_callback(msg: Float64) -> None:
        await gate
        awaited.append(msg.data)

    pub = node.create_publisher(Float64, 'x', 10)
    node.create_subscription(Float64, 'x', lambda m: plain.append(m.data), 10)
    node.create_subscription(Float64, 'x', coroutine_callback, 10)
    assert bare.spin_until(lambda: pub.get_subscription_count() == 2)
    pub.publish(Float64(data=1.5))
    assert bare.spin_until(lambda: plain == [1.5])
    bare.spin_until(lambda: False, 0.2)
    assert awaited == []  # suspended on the gate; the executor goes on
    gate.set_result(None)
    assert bare.spin_until(lambda: awaited == [1.5])
    task = bare.executor.create_task(lambda: 42)
    assert bare.spin_until(task.done) and task.result() == 42


def test_guard_condition_and_timer_created_in_a_callback(bare):
    node, fired = bare.node, []
    guard = node.create_guard_condition(lambda: fired.append('guard'))

    def once() -> None:
        first.cancel()  # not destroyed: only the creation below tells the executor
        node.create_timer(0.01, lambda: fired.append('second'))
        fired.append('first')

    first = node.create_timer(0.01, once)
    assert bare.spin_until(lambda: 'second' in fired)
    assert fired.count('first') == 1
    guard.trigger()
    assert bare.spin_until(lambda: 'guard' in fired)
    bare.spin_until(lambda: False, 0.1)
    assert fired.count('guard') == 1
    node.destroy_timer(first)
    assert bare.spin_until(lambda: fired.count('second') >= 15)  # still served after it


def test_subscription_destroyed_by_an_earlier_callback(bare):
    node, got = bare.node, []
    pub = node.create_publisher(Float64, 'y', 10)
    sub = node.create_subscription(Float64, 'y', got.append, 10)
    assert bare.spin_until(lambda: pub.get_subscription_count() == 1)
    node.create_timer(0.01, lambda: node.destroy_subscription(sub))
    for _ in range(20):
        pub.publish(Float64(data=1.0))
    bare.spin_until(lambda: False, 0.3)  # no InvalidHandle escapes
    assert sub not in list(node.subscriptions)


@pytest.mark.parametrize('batch', [1, 4])
def test_batch_takes_the_queued_messages_in_one_wait(bare, batch):
    executor = LeanExecutor(context=bare.context, batch=batch)
    node, got = Node('batch', context=bare.context), []
    try:
        executor.add_node(node)
        pub = node.create_publisher(Float64, 'z', 10)
        node.create_subscription(Float64, 'z', got.append, 10)
        end = time.monotonic() + 5.0
        while pub.get_subscription_count() < 1 and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.01)
        for k in range(6):
            pub.publish(Float64(data=float(k)))
        time.sleep(0.2)  # all six delivered to the subscription's queue
        executor.spin_once(timeout_sec=1.0)
        assert [m.data for m in got] == [float(k) for k in range(batch)]
        end = time.monotonic() + 5.0
        while len(got) < 6 and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.01)
        assert [m.data for m in got] == [float(k) for k in range(6)]
    finally:
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
    with pytest.raises(ValueError, match='at least 1'):
        LeanExecutor(context=bare.context, batch=0)


def test_callback_exception_reaches_spin_once(bare):
    def boom() -> None:
        raise ValueError('from the callback')

    bare.node.create_timer(0.01, boom)
    with pytest.raises(ValueError, match='from the callback'):
        bare.spin_until(lambda: False, 2.0)


def test_spin_until_future_complete_times_out(bare):
    future = Future()
    start = time.monotonic()
    bare.executor.spin_until_future_complete(future, timeout_sec=0.2)
    assert not future.done()
    assert 0.15 < time.monotonic() - start < 1.5
    threading.Timer(0.1, future.set_result, args=(7,)).start()
    bare.executor.spin_until_future_complete(future, timeout_sec=5.0)
    assert future.result() == 7


# -- the rclpy internals it is built on -------------------------------------------------------
def test_rclpy_internals_that_lean_executor_relies_on():
    """Each private rclpy name ``LeanExecutor`` uses, as of rclpy 7.1 (Jazzy; fenced below 8 in
    ``requirements-ros.txt``).  A failure names the assumption that broke: the node still runs
    on the default ``--executor single`` (rclpy's own), and ``ros/executor.py`` needs porting
    before ``--executor lean`` can be offered again."""
    import inspect

    from rclpy.executors import Executor
    from rclpy.guard_condition import GuardCondition
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
    from rclpy.subscription import Subscription

    broken = []

    def expect(what: str, ok) -> None:
        try:
            if not ok():
                broken.append(what)
        except Exception as exc:  # an attribute gone, a signature changed
            broken.append(f'{what} ({type(exc).__name__}: {exc})')

    for name in ('add_subscription', 'add_timer', 'add_client', 'add_service',
                 'add_guard_condition', 'clear_entities', 'wait', 'get_ready_entities'):
        expect(f'_rclpy.WaitSet.{name}', lambda n=name: callable(getattr(_rclpy.WaitSet, n)))
    expect('_rclpy.RCLError is an exception',
           lambda: issubclass(_rclpy.RCLError, Exception))
    expect('Executor._make_handler(entity, node, take_from_wait_list)',
           lambda: list(inspect.signature(Executor._make_handler).parameters)[1:4]
           == ['entity', 'node', 'take_from_wait_list'])
    expect('Executor._take_timer(tmr)',
           lambda: list(inspect.signature(Executor._take_timer).parameters)[1:] == ['tmr'])
    expect('Subscription.CallbackType.MessageOnly',
           lambda: Subscription.CallbackType.MessageOnly is not None)
    context = Context()
    rclpy.init(context=context, domain_id=free_domain())
    try:
        executor = Executor(context=context)
        for name in ('_tasks', '_tasks_lock', '_context', '_is_shutdown', '_guard',
                     '_sigint_gc'):
            expect(f'Executor().{name}', lambda n=name: hasattr(executor, n))
        expect('Executor()._tasks is a list', lambda: isinstance(executor._tasks, list))
        expect('Executor()._guard is a GuardCondition',
               lambda: isinstance(executor._guard, GuardCondition))
        node = Node('internals', context=context)
        sub = node.create_subscription(Float64, 'x', lambda m: None, 1)
        timer = node.create_timer(1.0, lambda: None)
        guard = node.create_guard_condition(lambda: None)
        expect('Subscription._callback_type', lambda: sub._callback_type
               is Subscription.CallbackType.MessageOnly)
        expect('Subscription.handle.pointer is an int',
               lambda: isinstance(sub.handle.pointer, int))
        expect('Subscription.handle.take_message(msg_type, raw)',
               lambda: callable(sub.handle.take_message))
        expect('Timer.handle.call_timer', lambda: callable(timer.handle.call_timer))
        expect('GuardCondition._executor_triggered is a bool',
               lambda: isinstance(guard._executor_triggered, bool))
        expect('Context.handle enters', lambda: hasattr(context.handle, '__enter__'))
        node.destroy_node()
        executor.shutdown(timeout_sec=1.0)
    finally:
        rclpy.try_shutdown(context=context)
    assert not broken, f'rclpy internals that LeanExecutor relies on changed: {broken}'
