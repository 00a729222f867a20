"""The managed (lifecycle) monitor, driven the way nav2's lifecycle manager drives nodes.

``tank-slosh monitor --lifecycle`` runs in its own process; a probe in this one calls its
``lifecycle_msgs`` services ``change_state`` and ``get_state`` over DDS and watches what it
subscribes to and publishes in each state.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from typing import Any

import pytest
import rclpy
from lifecycle_msgs.msg import State, Transition
from lifecycle_msgs.srv import ChangeState, GetState
from rclpy.context import Context
from rclpy.lifecycle import TransitionCallbackReturn
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from sensor_msgs.msg import Imu
from std_msgs.msg import Float64
from test_node_harness import (
    CONFIG,
    await_outputs,
    file_parameters,
    free_domain,
    imu_msg,
    probe_beside,
)

from tank_slosh_ros.estimator import Estimator
from tank_slosh_ros.ros.lifecycle import LifecycleMonitorNode

NODE = '/tank_slosh_monitor'


def _call(executor: Any, client: Any, request: Any, *, timeout: float = 60.0,
          tries: int = 1) -> Any:
    """The service's response, or ``None`` if none came within ``timeout`` s per try.

    A reply can be lost when a call leaves before the server's response writer has matched
    this client (a discovery race of ROS 2 services; nav2's lifecycle manager meets it with
    timeouts): ``tries`` > 1 sends an idempotent request again.
    """
    assert client.wait_for_service(timeout_sec=60.0), f'no service {client.srv_name}'
    for _ in range(tries):
        future = client.call_async(request)
        executor.spin_until_future_complete(future, timeout_sec=timeout)
        if future.done():
            return future.result()
        client.remove_pending_request(future)
    return None


def test_issue16_lifecycle_over_its_services(tmp_path):
    """unconfigured -> inactive -> active -> inactive -> active -> inactive -> finalized:
    subscribed to imu/data only while active, outputs only then, one model build."""
    domain = free_domain()
    env = {**os.environ, 'ROS_DOMAIN_ID': str(domain), 'PYTHONUNBUFFERED': '1'}
    proc = subprocess.Popen([sys.executable, '-m', 'tank_slosh_ros.cli', 'monitor',
                             '--lifecycle', '--params-file', str(CONFIG)], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    ltr: list[Float64] = []
    with probe_beside(proc, domain) as (probe, executor):
        change = probe.create_client(ChangeState, f'{NODE}/change_state')
        get = probe.create_client(GetState, f'{NODE}/get_state')
        imu = probe.create_publisher(Imu, 'imu/data', qos_profile_sensor_data)
        probe.create_subscription(Float64, 'rollover/ltr', ltr.append, QoSProfile(depth=100))
        stamp = [1.0]

        def state() -> int:
            reply = _call(executor, get, GetState.Request(), timeout=10.0, tries=6)
            assert reply is not None, 'get_state did not answer in 60 s'
            return reply.current_state.id

        def transition(tid: int, goal: int) -> bool:
            reply = _call(executor, change, ChangeState.Request(
                transition=Transition(id=tid)), timeout=30.0)
            # a lost reply: the transition may still have been made (not sent twice)
            return reply.success if reply is not None else state() == goal

        def feed(seconds: float) -> int:
            """IMU at 100 Hz for ``seconds``; the LTR messages that came meanwhile."""
            before, end = len(ltr), time.monotonic() + seconds
            while time.monotonic() < end:
                imu.publish(imu_msg(stamp[0]))
                stamp[0] += 0.01
                executor.spin_once(timeout_sec=0.01)
            executor.spin_once(timeout_sec=0.2)
            return len(ltr) - before

        def subscribed(count: int, timeout: float = 10.0) -> bool:
            end = time.monotonic() + timeout
            while imu.get_subscription_count() != count and time.monotonic() < end:
                executor.spin_once(timeout_sec=0.05)
            return imu.get_subscription_count() == count

        assert state() == State.PRIMARY_STATE_UNCONFIGURED
        assert subscribed(0, 2.0) and feed(0.3) == 0
        assert transition(Transition.TRANSITION_CONFIGURE, State.PRIMARY_STATE_INACTIVE)
        assert state() == State.PRIMARY_STATE_INACTIVE
        assert subscribed(0, 2.0) and feed(0.3) == 0          # inactive: nothing processed
        for _ in range(2):
            assert transition(Transition.TRANSITION_ACTIVATE, State.PRIMARY_STATE_ACTIVE)
            assert state() == State.PRIMARY_STATE_ACTIVE
            assert subscribed(1)
            assert feed(1.0) > 20                               # active: LTR per sample
            assert transition(Transition.TRANSITION_DEACTIVATE, State.PRIMARY_STATE_INACTIVE)
            assert state() == State.PRIMARY_STATE_INACTIVE
            assert subscribed(0)
            assert feed(0.3) == 0
        assert transition(Transition.TRANSITION_INACTIVE_SHUTDOWN,
                          State.PRIMARY_STATE_FINALIZED)
        assert state() == State.PRIMARY_STATE_FINALIZED
        proc.send_signal(signal.SIGINT)
        code = proc.wait(timeout=30)
        output = proc.stdout.read()
    assert code == 0, output
    assert 'Traceback' not in output and 'rosout' not in output
    assert output.count('monitoring (tank_semitrailer)') == 1, output   # one model build
    assert output.count('active: processing imu/data') == 2
    assert 'ready: unconfigured' in output


def test_issue16_configure_fails_with_its_reason_then_succeeds(monkeypatch):
    """A configuration error fails ``configure`` (not ERROR), logged, nothing built; after a
    parameter change the same node configures, building the estimator once."""
    builds = []
    real = Estimator.__init__

    def counted(self, *args, **kwargs):
        builds.append(1)
        real(self, *args, **kwargs)

    monkeypatch.setattr(Estimator, '__init__', counted)
    context = Context()
    rclpy.init(context=context, domain_id=free_domain())
    values = {**file_parameters(CONFIG), 'warning.warn_ltr': 0.9}   # above error_ltr 0.85
    node = LifecycleMonitorNode(context=context, use_global_arguments=False, warm_up=False,
                                parameter_overrides=[Parameter(k, value=v)
                                                     for k, v in values.items()])
    try:
        assert node.trigger_configure() == TransitionCallbackReturn.FAILURE
        assert 'warning.warn_ltr' in node.failure and builds == []
        assert node._state_machine.current_state[1] == 'unconfigured'
        node.set_parameters([Parameter('warning.warn_ltr', value=0.6)])
        assert node.trigger_configure() == TransitionCallbackReturn.SUCCESS
        assert node.trigger_activate() == TransitionCallbackReturn.SUCCESS
        assert node.trigger_deactivate() == TransitionCallbackReturn.SUCCESS
        assert node.trigger_activate() == TransitionCallbackReturn.SUCCESS
        assert builds == [1] and node.configurations == 1
        assert node.trigger_deactivate() == TransitionCallbackReturn.SUCCESS
        assert node.trigger_cleanup() == TransitionCallbackReturn.SUCCESS
        assert not hasattr(node, '_estimator')
        assert node.trigger_shutdown() == TransitionCallbackReturn.SUCCESS
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_issue16_autostart_runs_and_exits_zero(sig):
    """``--lifecycle --autostart``: active without a manager; a signal ends it cleanly."""
    domain = free_domain()
    env = {**os.environ, 'ROS_DOMAIN_ID': str(domain), 'PYTHONUNBUFFERED': '1'}
    proc = subprocess.Popen([sys.executable, '-m', 'tank_slosh_ros.cli', 'monitor',
                             '--lifecycle', '--autostart', '--params-file', str(CONFIG)],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)
    with probe_beside(proc, domain) as (probe, executor):
        await_outputs(proc, probe, executor)
        proc.send_signal(sig)
        code = proc.wait(timeout=30)
        output = proc.stdout.read()
    assert code == 0, output
    assert 'Traceback' not in output and 'rosout' not in output
    assert 'ready: subscribed' in output


def test_issue16_autostart_with_a_bad_configuration_is_one_line_and_exit_2(tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text(CONFIG.read_text().replace('warn_ltr: 0.6', 'warn_ltr: 0.95'))
    assert bad.read_text() != CONFIG.read_text()
    run = subprocess.run([sys.executable, '-m', 'tank_slosh_ros.cli', 'monitor', '--lifecycle',
                          '--autostart', '--params-file', str(bad)],
                         env={**os.environ, 'ROS_DOMAIN_ID': str(free_domain())},
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 2, run.stderr
    assert 'Traceback' not in run.stderr
    assert 'configure failed' in run.stderr and 'warning.warn_ltr' in run.stderr


def test_rclpy_lifecycle_internals_this_relies_on():
    """``LifecycleMonitorNode.destroy_node`` destroys rclpy's private ``_state_machine``
    (rclpy 7, Jazzy): it must exist, be the C extension's state machine, and be destroyable."""
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

    context = Context()
    rclpy.init(context=context, domain_id=free_domain())
    node = LifecycleMonitorNode(context=context, use_global_arguments=False, warm_up=False,
                                parameter_overrides=[Parameter(k, value=v) for k, v in
                                                     file_parameters(CONFIG).items()])
    try:
        assert isinstance(node._state_machine, _rclpy.LifecycleStateMachine)
        assert callable(node._state_machine.destroy_when_not_in_use)
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)
