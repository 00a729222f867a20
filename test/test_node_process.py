"""``tank-slosh monitor`` as a process: starts from a parameter file, ends cleanly on SIGTERM."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import Imu
from std_msgs.msg import Float64, Float64MultiArray
from test_node_harness import CONFIG, free_domain, imu_msg, probe_beside

from tank_slosh_ros.cli import main


def _monitor(args: list[str], domain: int) -> subprocess.Popen:
    env = {**os.environ, 'ROS_DOMAIN_ID': str(domain), 'PYTHONUNBUFFERED': '1'}
    return subprocess.Popen([sys.executable, '-m', 'tank_slosh_ros.cli', 'monitor', *args],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)


_SHUTDOWN_NOISE = ('Traceback', 'terminate called', 'Exception ignored', 'Failed to publish')
"""Lines that must not appear in the monitor's output on any exit path (issue 13)."""


@contextlib.contextmanager
def _monitor_and_probe(args: list[str]) -> Iterator[tuple[subprocess.Popen, Node,
                                                          SingleThreadedExecutor]]:
    """A ``tank-slosh monitor`` process and a probe node on its own ROS domain."""
    domain = free_domain()
    proc = _monitor(args, domain)
    with probe_beside(proc, domain) as (probe, executor):
        yield proc, probe, executor


def _wait_for_subscribers(proc: subprocess.Popen, executor: SingleThreadedExecutor,
                          *pubs: Any) -> None:
    end = time.monotonic() + 60.0
    while any(p.get_subscription_count() < 1 for p in pubs) and time.monotonic() < end:
        assert proc.poll() is None, proc.stdout.read()
        executor.spin_once(timeout_sec=0.05)
    assert all(p.get_subscription_count() >= 1 for p in pubs), 'monitor did not come up'


@pytest.mark.parametrize('sig', [signal.SIGTERM, signal.SIGINT])
def test_signal_exits_zero_quickly(sig):
    args = ['--params-file', str(CONFIG), '--ros-args', '-r', 'rollover/ltr:=/ltr_out']
    got = []
    with _monitor_and_probe(args) as (proc, probe, executor):
        pub = probe.create_publisher(Imu, 'imu/data', qos_profile_sensor_data)
        probe.create_subscription(Float64, '/ltr_out', got.append, 10)
        _wait_for_subscribers(proc, executor, pub)
        end = time.monotonic() + 30.0
        k = 0
        while not got and time.monotonic() < end:
            pub.publish(imu_msg(1.0 + 0.01 * k))
            k += 1
            executor.spin_once(timeout_sec=0.02)
        assert got, 'no rollover/ltr from the monitor process (remapped to /ltr_out)'
        start = time.monotonic()
        proc.send_signal(sig)
        code = proc.wait(timeout=10.0)
        elapsed = time.monotonic() - start
        output = proc.stdout.read()
    assert code == 0, output
    assert elapsed < 5.0        # ros2 launch's sigterm_timeout: then it escalates the signal
    assert not [line for line in output.splitlines() if line.startswith(_SHUTDOWN_NOISE)]
    assert 'monitoring' in output and 'ready: subscribed' in output


_FINALISER_LOOP = """
import os, signal, sys, time
from tank_slosh_ros.commands.monitor import interrupt
signal.signal(signal.SIGINT, interrupt if sys.argv[1] == 'monitor' else signal.default_int_handler)
signalled = False

class Finalised:
    def __del__(self):                 # the first one signals itself, then runs on for 5 ms
        global signalled
        if not signalled:
            signalled = True
            os.kill(os.getpid(), signal.SIGINT)
            end = time.perf_counter() + 0.005
            while time.perf_counter() < end:
                pass

end = time.monotonic() + 3.0
try:
    while time.monotonic() < end:
        Finalised()
    print('not interrupted')
except KeyboardInterrupt:
    print('interrupted')
"""


@pytest.mark.parametrize('handler', ['default', 'monitor'])
def test_sigint_inside_a_finaliser(handler):
    """Issue 13, no traceback on any exit path: a SIGINT that arrives while a ``__del__`` runs
    (rclpy's ``Future.__del__`` after each callback; once in ~50 signalled monitors), here
    made certain by a finaliser that signals its own process.

    The assumption the monitor's handler rests on, checked with Python's own: its
    ``KeyboardInterrupt`` is printed as "Exception ignored in ..." and lost, and the loop goes
    on.  ``commands.monitor.interrupt`` raises it once the finaliser has returned.
    """
    done = subprocess.run([sys.executable, '-c', _FINALISER_LOOP, handler], text=True,
                          capture_output=True, timeout=30)
    if handler == 'default':
        assert 'Exception ignored' in done.stderr and 'not interrupted' in done.stdout, done
    else:
        assert (done.returncode, done.stdout, done.stderr) == (0, 'interrupted\n', '')


def _signal_during_fill_flood(sig: signal.Signals, delay: float) -> tuple[int, str]:
    """Start the monitor, send it 20 fill changes in 0.5 s, signal it ``delay`` s later.

    Returns:
        The exit status and everything the process printed.
    """
    with _monitor_and_probe(['--params-file', str(CONFIG)]) as (proc, probe, executor):
        imu = probe.create_publisher(Imu, 'imu/data', qos_profile_sensor_data)
        fill = probe.create_publisher(Float64MultiArray, 'fill_level', 10)
        _wait_for_subscribers(proc, executor, imu, fill)
        for k in range(20):
            imu.publish(imu_msg(1.0 + 0.01 * k))
            executor.spin_once(timeout_sec=0.01)
        for j in range(20):
            fill.publish(Float64MultiArray(data=[0.2 + 0.03 * j] * 3))
            executor.spin_once(timeout_sec=0.025)
        start = time.monotonic()
        while time.monotonic() - start < delay:
            executor.spin_once(timeout_sec=0.01)
        proc.send_signal(sig)
        return proc.wait(timeout=60.0), proc.stdout.read()




@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_issue12_signal_during_rebuilds_exits_zero(sig):
    """Item 7: a signal while fill rebuilds run ends the process with status 0, silently.

    Before, a thread per rebuild was still in compiled code at exit: -6 ("terminate called
    without an active exception") or 120 (stdout's flush failing) in 3 of 6 tries.
    """
    code, output = _signal_during_fill_flood(sig, 0.1)
    assert code == 0, output[-2000:]
    assert not [line for line in output.splitlines() if line.startswith(_SHUTDOWN_NOISE)]


@pytest.mark.slow
def test_issue12_signal_during_rebuilds_twenty_of_twenty():
    """Item 7's acceptance: exit 0 in 20 of 20 tries, SIGINT and SIGTERM alternating, the
    signal at 0-0.6 s after the flood (during the build under way or the coalesced one)."""
    codes = []
    for k in range(20):
        code, output = _signal_during_fill_flood((signal.SIGINT, signal.SIGTERM)[k % 2],
                                                 0.03 * k)
        codes.append(code)
        assert code == 0, (codes, output[-2000:])


def test_unknown_key_in_parameter_file_is_a_one_line_error(tmp_path: Path, capsys):
    bad = tmp_path / 'bad.yaml'
    bad.write_text(CONFIG.read_text() + '    nodes:\n      x: 1.0\n')
    assert main(['monitor', '--params-file', str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert 'unknown parameter nodes.x' in err


def test_bad_value_in_parameter_file_is_a_one_line_error(tmp_path: Path, capsys, monkeypatch):
    bad = tmp_path / 'bad.yaml'
    bad.write_text(CONFIG.read_text().replace('warn_ltr: 0.6', 'warn_ltr: 0.95'))
    monkeypatch.setenv('ROS_DOMAIN_ID', str(free_domain()))
    assert main(['monitor', '--params-file', str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err and 'warning.warn_ltr' in err[-1]
