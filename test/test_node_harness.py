"""Test harness for the monitor node over real rclpy pub/sub (no launch_testing).

Each ``Harness`` owns a private ``rclpy.context.Context`` on its own ROS domain, the node under
test and a probe node on one single-threaded executor (docs/design_notes.md §7, trap 9) — by
default the one ``tank-slosh monitor`` spins the node on, rclpy's ``EventsExecutor``
(``test_node_executor.py`` runs some tests on each choice) — with bounded spin loops.  No tests
here: the ``test_node*.py`` modules use it.
"""

from __future__ import annotations

import contextlib
import math
import os
import random
import subprocess
import time
from collections import defaultdict
from collections.abc import Callable, Iterable, Iterator, Mapping
from pathlib import Path
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.context import Context
from rclpy.executors import Executor, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu
from std_msgs.msg import Float64, Float64MultiArray
from visualization_msgs.msg import MarkerArray

from tank_slosh_ros.config import read_parameter_file
from tank_slosh_ros.estimator import ImuSample
from tank_slosh_ros.ros.conversions import seconds_to_time
from tank_slosh_ros.ros.executor import DEFAULT_EXECUTOR, make_executor
from tank_slosh_ros.ros.node import MonitorNode
from tank_slosh_ros.ros.qos import STATUS_QOS

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / 'config' / 'tank_semitrailer.yaml'
G = 9.80665
FRAME = 'imu_link'
_RELIABLE = QoSProfile(depth=100)


def free_domain() -> int:
    """A ROS domain id for one test: random in 1..101, the ids whose Fast DDS ports stay below
    Linux's ephemeral range (0 is everyone's default; the node benchmark uses 215..232)."""
    return random.Random(os.getpid() * 1_000_003 + time.monotonic_ns()).randint(1, 101)


@contextlib.contextmanager
def probe_beside(proc: subprocess.Popen, domain: int) -> Iterator[tuple[Node, Executor]]:
    """A probe node and its executor on ROS domain ``domain`` beside the process ``proc``
    (a command under test on that domain); on leaving, ``proc`` is killed if still running
    and the probe's context shut down."""
    context = Context()
    rclpy.init(context=context, domain_id=domain)
    probe = Node('probe', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(probe)
    try:
        yield probe, executor
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        executor.shutdown(timeout_sec=1.0)
        probe.destroy_node()
        rclpy.shutdown(context=context)


def await_outputs(proc: subprocess.Popen, probe: Node, executor: Executor, *,
                  imu_topic: str = 'imu/data', out_topic: str = 'rollover/ltr',
                  timeout: float = 60.0) -> list[Float64]:
    """IMU samples on ``imu_topic`` once ``proc`` subscribes, until ``out_topic`` answers.

    Returns:
        The ``Float64`` messages received on ``out_topic`` (at least one).
    """
    pub = probe.create_publisher(Imu, imu_topic, qos_profile_sensor_data)
    got: list[Float64] = []
    probe.create_subscription(Float64, out_topic, got.append, _RELIABLE)
    end, k = time.monotonic() + timeout, 0
    while not got and time.monotonic() < end:
        assert proc.poll() is None, proc.stdout.read() if proc.stdout else proc.returncode
        if pub.get_subscription_count():
            pub.publish(imu_msg(1.0 + 0.01 * k))
            k += 1
        executor.spin_once(timeout_sec=0.02)
    assert got, f'no {out_topic} from {imu_topic}'
    return got


def imu_msg(stamp: float, *, f: Iterable[float] = (0.0, 0.0, G),
            w: Iterable[float] = (0.0, 0.0, 0.0), frame: str = FRAME,
            q: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0),
            cov0: float = -1.0) -> Imu:
    """An ``Imu`` message: specific force ``f`` (m/s²), rate ``w`` (rad/s)."""
    msg = Imu()
    msg.header.stamp = seconds_to_time(stamp) if stamp >= 0 else msg.header.stamp
    msg.header.frame_id = frame
    msg.linear_acceleration.x, msg.linear_acceleration.y, msg.linear_acceleration.z = f
    msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z = w
    (msg.orientation.x, msg.orientation.y, msg.orientation.z, msg.orientation.w) = q
    msg.orientation_covariance[0] = cov0
    return msg


def sample_of(msg: Imu) -> ImuSample:
    """What the node makes of ``msg`` (for the offline estimator)."""
    from tank_slosh_ros.ros.conversions import imu_to_sample

    return imu_to_sample(msg)


def odom_msg(stamp: float, speed: float) -> Odometry:
    msg = Odometry()
    msg.header.stamp = seconds_to_time(stamp)
    msg.header.frame_id = 'odom'
    msg.child_frame_id = 'base_link'
    msg.twist.twist.linear.x = speed
    return msg


def file_parameters(path: Path = CONFIG) -> dict[str, Any]:
    return read_parameter_file(path)


class Harness:
    """The node under test, a probe node, their executor and what the probe received.

    Args:
        params: Parameter values on top of ``config`` (dotted names).
        config: Parameter file whose values become ``parameter_overrides`` (None: none).
        cli_args: Node-specific ROS arguments (``--ros-args ...``).
        use_sim_time: Start with ``use_sim_time`` and a ``/clock`` publisher.
        prefix: Namespace-like prefix of the probe's topic names.
        discover_imu: Wait until the node subscribes to the probe's ``imu/data`` (not when
            it is remapped away).
        executor: The ``tank-slosh monitor --executor`` choice both nodes are spun on.
    """

    def __init__(self, params: Mapping[str, Any] | None = None, *,
                 config: Path | None = CONFIG, cli_args: list[str] | None = None,
                 use_sim_time: bool = False, prefix: str = '',
                 discover_imu: bool = True,
                 executor: str = DEFAULT_EXECUTOR) -> None:
        self.context = Context()
        rclpy.init(context=self.context, domain_id=free_domain())
        values = dict(file_parameters(config)) if config is not None else {}
        values.update(params or {})
        overrides = [Parameter(k, value=v) for k, v in values.items()]
        if use_sim_time:
            overrides.append(Parameter('use_sim_time', value=True))
        try:
            # No warm-up: the kernels are compiled once per test process anyway.
            self.node = MonitorNode(context=self.context, parameter_overrides=overrides,
                                    cli_args=cli_args, use_global_arguments=False,
                                    warm_up=False)
        except BaseException:
            rclpy.shutdown(context=self.context)
            raise
        self.probe = Node('probe', context=self.context)
        self.executor = make_executor(executor, context=self.context)
        self.executor.add_node(self.node)
        self.executor.add_node(self.probe)
        self.got: dict[str, list] = defaultdict(list)
        p = self.probe
        for topic, kind, qos in ((f'{prefix}slosh/wrench', WrenchStamped, _RELIABLE),
                                 (f'{prefix}rollover/ltr', Float64, _RELIABLE),
                                 (f'{prefix}rollover/ttr', Float64, _RELIABLE),
                                 (f'{prefix}rollover/status', DiagnosticArray, STATUS_QOS),
                                 ('/diagnostics', DiagnosticArray, _RELIABLE),
                                 (f'{prefix}slosh/markers', MarkerArray, _RELIABLE)):
            key = topic.removeprefix(prefix)
            p.create_subscription(kind, topic, lambda m, k=key: self.got[k].append(m), qos)
        self.imu_pub = p.create_publisher(Imu, f'{prefix}imu/data', qos_profile_sensor_data)
        self.prefix = prefix
        self.last_stamp = 0.0
        self._pubs: dict[tuple[type, str], Any] = {}
        self.fill_pub = p.create_publisher(Float64MultiArray, f'{prefix}fill_level', _RELIABLE)
        self.clock_pub = p.create_publisher(Clock, '/clock', _RELIABLE) if use_sim_time \
            else None
        assert self.spin_until(lambda: (self.imu_pub.get_subscription_count() >= 1
                                        or not discover_imu)
                               and self.fill_pub.get_subscription_count() >= 1), \
            'node did not discover the probe'

    def publisher(self, kind: type, topic: str) -> Any:
        """The probe's publisher of ``kind`` on ``topic`` (made on first use)."""
        key = (kind, topic)
        if key not in self._pubs:
            self._pubs[key] = self.probe.create_publisher(kind, f'{self.prefix}{topic}',
                                                          _RELIABLE)
            self.spin_until(lambda: self._pubs[key].get_subscription_count() >= 1, 2.0)
        return self._pubs[key]

    # -- spinning ---------------------------------------------------------------------------
    def spin_until(self, done: Callable[[], bool], timeout: float = 5.0) -> bool:
        """Spin until ``done()`` or ``timeout`` s of wall time; return ``done()``."""
        end = time.monotonic() + timeout
        while not done():
            if time.monotonic() > end:
                return done()
            self.executor.spin_once(timeout_sec=0.01)
        return True

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)

    # -- inputs -----------------------------------------------------------------------------
    def _send(self, pub: Any, msg: Any, counter: str, wait: bool) -> None:
        before = self.node.counters[counter].received
        pub.publish(msg)
        if wait:
            assert self.spin_until(lambda: self.node.counters[counter].received > before), \
                f'{counter} message not received'

    def imu(self, msg: Imu, *, wait: bool = True) -> None:
        self.last_stamp = max(self.last_stamp, msg.header.stamp.sec
                              + msg.header.stamp.nanosec * 1e-9)
        self._send(self.imu_pub, msg, 'imu', wait)

    def odom(self, stamp: float, speed: float, *, wait: bool = True) -> None:
        self._send(self.publisher(Odometry, 'odom'), odom_msg(stamp, speed), 'speed', wait)

    def steer(self, angle: float, *, wait: bool = True) -> None:
        self._send(self.publisher(Float64, 'steering_angle'), Float64(data=angle), 'steering',
                   wait)

    def fill(self, fills: list[float], *, wait: bool = True) -> None:
        self._send(self.fill_pub, Float64MultiArray(data=fills), 'fill', wait)

    def clock(self, seconds: float) -> None:
        assert self.clock_pub is not None
        self.clock_pub.publish(Clock(clock=seconds_to_time(seconds)))

    def stream(self, t0: float, t1: float, rate: float, *, speed: float | None = None,
               f: Callable[[float], tuple] = lambda t: (0.0, 0.0, G),
               w: Callable[[float], tuple] = lambda t: (0.0, 0.0, 0.0)) -> list[Imu]:
        """Send an IMU stream at ``rate`` Hz of stamp time (with odometry every 10th; under
        ``use_sim_time`` each sample's stamp on ``/clock`` first)."""
        sent = []
        n = round((t1 - t0) * rate)
        for k in range(n):
            t = t0 + k / rate
            if self.clock_pub is not None:
                self.clock(t)
            if speed is not None and k % 10 == 0:
                self.odom(t, speed)
            msg = imu_msg(t, f=f(t), w=w(t))
            self.imu(msg)
            sent.append(msg)
        self.settle()
        return sent

    def settle(self, timeout: float = 3.0) -> None:
        """Wait until the probe has one wrench per IMU sample the node accepted."""
        c = self.node.counters['imu']
        assert self.spin_until(lambda: len(self.got['slosh/wrench']) == c.received - c.rejected
                               - c.errors, timeout), 'wrenches missing'

    # -- outputs ----------------------------------------------------------------------------
    def diagnostics(self, *, feed: bool = False,
                    timeout: float = 4.0) -> dict[str, DiagnosticStatus]:
        """The statuses of the next ``/diagnostics`` message by task name (after the prefix).

        Args:
            feed: Keep a 100 Hz IMU stream going meanwhile (stamps after the last sent), so
                that the IMU does not go stale while waiting; under ``use_sim_time`` the
                ``/clock`` follows the stamps.
            timeout: Longest wait, s.
        """
        n = len(self.got['/diagnostics'])
        end = time.monotonic() + timeout
        while len(self.got['/diagnostics']) <= n:
            assert time.monotonic() < end, 'no /diagnostics'
            if feed:
                if self.clock_pub is not None:
                    self.clock(self.last_stamp + 0.01)
                self.imu(imu_msg(self.last_stamp + 0.01))
            self.spin_for(0.01)
        msg = self.got['/diagnostics'][-1]
        return {s.name.split(': ', 1)[1]: s for s in msg.status}

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        self.probe.destroy_node()
        rclpy.shutdown(context=self.context)


def values(status: DiagnosticStatus) -> dict[str, str]:
    return {kv.key: kv.value for kv in status.values}


def level(status: DiagnosticStatus) -> int:
    return status.level[0] if isinstance(status.level, bytes) else int(status.level)


def turn_force(a_y: float) -> Callable[[float], tuple]:
    return lambda t: (0.0, a_y, G)


def is_finite_number(text: str) -> bool:
    try:
        return math.isfinite(float(text))
    except ValueError:
        return False
