"""The live node at 1 kHz: messages lost and IMU-to-wrench latency, against a bare relay.

Two processes per measurement, on a ROS domain of their own: the node under test (either
``tank-slosh monitor`` with the shipped semitrailer, or a bare relay node that turns each
``Imu`` into a ``WrenchStamped`` with the same stamp and does nothing else), and this process,
which publishes a 1 kHz ``Imu`` stream (stamps = wall clock at publication) of a steady turn
with steering and odometry at 50 Hz (so the monitor runs its 10 Hz forward prediction) from a
thread, and receives ``slosh/wrench`` on rclpy's ``EventsExecutor`` (on the
``SingleThreadedExecutor`` the probe's own reception, ~0.5 ms of CPU a message beside the 1 kHz
publisher thread in this one process, added to the measured latency of both nodes: 2026-12-15,
p99 2.8-22.9 ms for the monitor and 3.0-5.8 ms for the relay in seven runs). For each wrench the
latency is the wall clock at reception minus its stamp, so it covers DDS both ways, both
executors and, for the monitor, the estimator. The relay runs on rclpy's standard
``SingleThreadedExecutor`` (``relay``: what rclpy and DDS alone cost, the baseline of the
targets) and on the ``EventsExecutor`` (``relay events``: the same executor as the monitor's
default). CPU per message is the node process's user + system time over the measured part
divided by the messages sent (``/proc/<pid>/stat``), and of it the main thread's, the one that
spins the executor (the rest is Fast DDS's threads).

Targets: lost < 1 %, latency p50 <= 1 ms, p99 <= 5 ms (issue 4 part 5); p50, p99 and CPU per
message no worse than 1.2 x the relay's in the same run (issue 13), here the median of the
rounds' ratios.

Run: ``python -m benchmarks.bench_node [SECONDS [ROUNDS]]`` (default 10 s per node, 3 rounds)
from the repository root; ``make bench`` runs it with the others.
"""

from __future__ import annotations

import os
import random
import statistics
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np

from benchmarks._table import Row
from tank_slosh_ros.ros.executor import DEFAULT_EXECUTOR, EXECUTORS

RATE = 1000.0
SECONDS = 10.0
ROUNDS = 3
"""Rounds of the relays and the monitor on each executor in turn (the figures: medians of the
rounds)."""
INPUT_DIVIDER = 20
"""Steering and speed at 1/20 of the IMU rate (50 Hz): the estimator predicts (10 Hz)."""
WARMUP = 1.0
"""Seconds of stream before measuring (discovery, first-sample set-up)."""

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / 'config' / 'tank_semitrailer.yaml'


def relay_main(kind: str = 'single') -> int:
    """The baseline node: ``imu/data`` -> ``slosh/wrench`` (stamp copied), nothing else, on
    the executor ``kind`` (``tank_slosh_ros.ros.executor.EXECUTORS``)."""
    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from rclpy.executors import ExternalShutdownException
    from rclpy.node import Node
    from sensor_msgs.msg import Imu

    from tank_slosh_ros.ros.executor import make_executor, spin
    from tank_slosh_ros.ros.qos import IMU_QOS, OUTPUT_QOS

    rclpy.init()
    node = Node('relay')
    out = WrenchStamped()
    out.header.frame_id = 'base_link'
    pub = node.create_publisher(WrenchStamped, 'slosh/wrench', OUTPUT_QOS)

    def relay(msg: Imu) -> None:
        out.header.stamp = msg.header.stamp
        out.wrench.force.y = msg.linear_acceleration.y
        pub.publish(out)

    node.create_subscription(Imu, 'imu/data', relay, IMU_QOS)
    executor = make_executor(kind)
    executor.add_node(node)
    try:
        spin(executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def _cpu_seconds(pid: int, *, main_thread: bool = False) -> float:
    """User + system CPU time of process ``pid`` so far, s (Linux ``/proc``).

    Args:
        pid: Process id.
        main_thread: Only the main thread's (the one that spins the executor; the rest is the
            middleware's threads, Fast DDS receive and events).

    """
    stat = Path(f'/proc/{pid}/task/{pid}/stat' if main_thread else f'/proc/{pid}/stat')
    fields = stat.read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def _measure(command: list[str], seconds: float) -> dict[str, float]:
    """Start ``command`` (a node), stream IMU at 1 kHz into it, collect its wrenches."""
    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry
    from rclpy.context import Context
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, qos_profile_sensor_data
    from sensor_msgs.msg import Imu
    from std_msgs.msg import Float64

    from tank_slosh_ros.ros.executor import make_executor

    # 215..232: above Linux's ephemeral ports for Fast DDS, and away from the tests' 1..101.
    domain = random.Random(os.getpid() ^ time.monotonic_ns()).randint(215, 232)
    env = {**os.environ, 'ROS_DOMAIN_ID': str(domain)}
    proc = subprocess.Popen(command, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    context = Context()
    rclpy.init(context=context, domain_id=domain)
    node = Node('bench_probe', context=context)
    executor = make_executor('events', context=context)
    executor.add_node(node)
    arrivals: dict[int, float] = {}

    def on_wrench(msg: WrenchStamped) -> None:
        arrivals[msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec] = \
            time.time()

    node.create_subscription(WrenchStamped, 'slosh/wrench', on_wrench, QoSProfile(depth=1000))
    pub = node.create_publisher(Imu, 'imu/data', qos_profile_sensor_data)
    steer_pub = node.create_publisher(Float64, 'steering_angle', qos_profile_sensor_data)
    odom_pub = node.create_publisher(Odometry, 'odom', qos_profile_sensor_data)
    try:
        end = time.monotonic() + 60.0
        while (pub.get_subscription_count() < 1 or node.count_publishers('slosh/wrench') < 1) \
                and time.monotonic() < end:
            if proc.poll() is not None:
                raise RuntimeError(f'{command} exited with {proc.returncode}')
            executor.spin_once(timeout_sec=0.05)
        sent: list[int] = []
        stop = threading.Event()

        def publish() -> None:
            msg = Imu()
            msg.header.frame_id = 'imu_link'
            msg.orientation_covariance[0] = -1.0
            msg.linear_acceleration.z = 9.80665
            msg.linear_acceleration.y = 1.0  # a gentle left turn at 20 m/s
            msg.angular_velocity.z = 0.05
            steer, odom = Float64(data=0.02), Odometry()
            odom.twist.twist.linear.x = 20.0
            period = 1.0 / RATE
            start = time.monotonic()
            k = 0
            n = round((seconds + WARMUP) * RATE)
            while k < n and not stop.is_set():
                delay = start + k * period - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
                ns = time.time_ns()
                msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns, 1_000_000_000)
                pub.publish(msg)
                if k % INPUT_DIVIDER == 0:
                    odom.header.stamp = msg.header.stamp
                    odom_pub.publish(odom)
                    steer_pub.publish(steer)
                if k >= WARMUP * RATE:
                    sent.append(ns)
                k += 1

        thread = threading.Thread(target=publish, daemon=True)
        wall = time.monotonic()
        thread.start()
        cpu0 = main0 = None
        while thread.is_alive():
            executor.spin_once(timeout_sec=0.01)
            if cpu0 is None and time.monotonic() - wall >= WARMUP:
                cpu0 = _cpu_seconds(proc.pid)
                main0 = _cpu_seconds(proc.pid, main_thread=True)
        cpu = _cpu_seconds(proc.pid) - (cpu0 if cpu0 is not None else 0.0)
        main = (_cpu_seconds(proc.pid, main_thread=True)
                - (main0 if main0 is not None else 0.0))
        wall = time.monotonic() - wall
        drain = time.monotonic() + 1.0
        while time.monotonic() < drain:
            executor.spin_once(timeout_sec=0.01)
        stop.set()
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10.0)
        except subprocess.TimeoutExpired:
            proc.kill()
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.shutdown(context=context)
    lat = np.array([arrivals[s] - s * 1e-9 for s in sent if s in arrivals])
    lost = 1.0 - lat.size / len(sent) if sent else 1.0
    return {'sent': len(sent), 'lost': lost, 'rate': (len(sent) / (wall - WARMUP)),
            'cpu_per_msg': cpu / len(sent) if sent else np.nan,
            'main_cpu_per_msg': main / len(sent) if sent else np.nan,
            'p50': float(np.percentile(lat, 50)) if lat.size else np.nan,
            'p99': float(np.percentile(lat, 99)) if lat.size else np.nan,
            'max': float(lat.max()) if lat.size else np.nan}


def _ratio_text(ratios: list[float]) -> str:
    """``median x (min-max)`` of per-round ratios."""
    return (f'{statistics.median(ratios):.2f} x ({min(ratios):.2f}-{max(ratios):.2f} in '
            f'{len(ratios)} rounds)')


def main(argv: list[str] | None = None) -> list[Row]:
    """Measure the relay and the monitor on each executor, ``ROUNDS`` times in turn; ``argv``
    may give the seconds per node and run (default 10) and the rounds (default 3).

    Each round runs the relay and then the monitor on each executor, so a round's ratios
    compare measurements about ``3 x SECONDS`` apart; the headline figures are the median of
    the rounds' ratios (one round disturbed by another job on this shared machine moves the
    median little), with their range.
    """
    seconds = float(argv[0]) if argv else SECONDS
    rounds = int(argv[1]) if argv and len(argv) > 1 else ROUNDS
    python = sys.executable
    relay = [python, '-m', 'benchmarks.bench_node', 'relay']
    commands = {'relay': relay, 'relay events': [*relay, 'events']}
    for kind in EXECUTORS:
        commands[f'monitor {kind}'] = [python, '-m', 'tank_slosh_ros.cli', 'monitor',
                                       '--executor', kind, '--params-file', str(CONFIG)]
    runs = [{name: _measure(command, seconds) for name, command in commands.items()}
            for _ in range(rounds)]

    load = os.getloadavg()[0]
    print(f'{RATE:.0f} Hz Imu stream for {seconds:g} s into each node (after {WARMUP:g} s '
          f'warm-up), {rounds} rounds of the relays and each executor in turn; latency = '
          f'reception of slosh/wrench - Imu stamp; load average {load:.1f} on '
          f'{os.cpu_count()} CPUs (the pipeline needs about one free core)')
    print(f'{"round":<6} {"node":<16} {"sent":>7} {"pub Hz":>8} {"lost %":>7} {"p50 ms":>7} '
          f'{"p99 ms":>7} {"max ms":>7} {"CPU µs/msg":>10} {"of it main thread":>17}')
    for k, results in enumerate(runs, 1):
        for name, r in results.items():
            print(f'{k:<6d} {name:<16} {r["sent"]:>7d} {r["rate"]:>8.0f} '
                  f'{100 * r["lost"]:>7.2f} {1e3 * r["p50"]:>7.2f} {1e3 * r["p99"]:>7.2f} '
                  f'{1e3 * r["max"]:>7.2f} {1e6 * r["cpu_per_msg"]:>10.0f} '
                  f'{1e6 * r["main_cpu_per_msg"]:>17.0f}')
    print("(relay: on rclpy's SingleThreadedExecutor, relay events: on its EventsExecutor; the "
          "monitor on each executor of `tank-slosh monitor --executor`; the main thread spins "
          "the executor, the rest is Fast DDS's threads)")

    def ratios(name: str, key: str, baseline: str = 'relay') -> list[float]:
        return [r[name][key] / r[baseline][key] for r in runs]

    def median(name: str, key: str) -> float:
        return statistics.median(r[name][key] for r in runs)

    default = f'monitor {DEFAULT_EXECUTOR}'
    lost = max(r[default]['lost'] for r in runs)
    rows = [
        Row('node', f'monitor at 1 kHz: messages lost, worst round (load {load:.1f})',
            f'{100 * lost:.2f} %',
            f'relay {100 * max(r["relay"]["lost"] for r in runs):.2f} %; target < 1 %'),
    ]
    def ms(seconds: float) -> str:
        return f'{1e3 * seconds:.2f} ms'

    def us(seconds: float) -> str:
        return f'{1e6 * seconds:.0f} µs'

    for key, what, text in (('p50', 'IMU-to-wrench latency p50', ms),
                            ('p99', 'IMU-to-wrench latency p99', ms),
                            ('cpu_per_msg', 'CPU per IMU message', us)):
        rows.append(Row('node', f'monitor {what} / relay\'s, same round',
                        _ratio_text(ratios(default, key)),
                        f'medians {text(median(default, key))} against '
                        f'{text(median("relay", key))}; target <= 1.2 x'))
    for key, what, text in (('p99', 'IMU-to-wrench latency p99', ms),
                            ('cpu_per_msg', 'CPU per IMU message', us)):
        rows.append(Row('node', f'monitor {what} / relay events\'s, same round',
                        _ratio_text(ratios(default, key, 'relay events')),
                        f'medians {text(median(default, key))} against '
                        f'{text(median("relay events", key))}; both on the EventsExecutor'))
    for kind in EXECUTORS:
        if kind != DEFAULT_EXECUTOR:
            name = f'monitor {kind}'
            rows.append(Row('node', f'monitor CPU per IMU message, --executor {kind}',
                            _ratio_text(ratios(name, 'cpu_per_msg', default)),
                            f'against the default {DEFAULT_EXECUTOR}\'s, same round'))
            rows.append(Row('node', f'monitor latency p99, --executor {kind} / relay\'s',
                            _ratio_text(ratios(name, 'p99')), 'same round'))
    return rows


if __name__ == '__main__':
    if sys.argv[1:2] == ['relay']:
        sys.exit(relay_main(*sys.argv[2:3]))
    main(sys.argv[1:])
