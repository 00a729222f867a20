"""``tank-slosh monitor``: run the live rollover monitor node until SIGINT or SIGTERM.

Also the console script ``tank_slosh_monitor`` and ``ros2 run tank_slosh_ros monitor`` after
colcon (``scripts/monitor``). ``--lifecycle`` runs the managed node
(``tank_slosh_ros.ros.lifecycle``), ``--autostart`` brings it up at once.
"""

from __future__ import annotations

import _thread
import argparse
import gc
import math
import os
import signal
import sys
import threading
from pathlib import Path
from types import FrameType

from tank_slosh_ros.ros.executor import (
    DEFAULT_EXECUTOR,
    EXECUTORS,
    make_executor,
    spin,
    spin_events,
)

__all__ = ['DESCRIPTION', 'HELP', 'add_arguments', 'interrupt', 'process_age', 'run']

HELP = 'run the live ROS 2 rollover monitor node'
DESCRIPTION = (
    'Run the node tank_slosh_monitor: subscribes to imu/data (sensor_msgs/Imu), '
    'steering_angle, odom and fill_level, publishes slosh/wrench, rollover/ltr, rollover/ttr, '
    'rollover/state, rollover/status, /diagnostics and slosh/markers (README, "The ROS '
    'interface"). '
    'The vehicle comes from a ROS 2 parameter file (--params-file; default: the shipped '
    'tank_semitrailer.yaml); everything after --ros-args goes to ROS (remappings -r, '
    'parameters -p, more --params-file, use_sim_time). Runs until SIGINT or SIGTERM, then '
    'exits with status 0.')

DEFAULT_CONFIG = 'tank_semitrailer.yaml'
_ROS_STANDARD = frozenset({'use_sim_time', 'start_type_description_service'})


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add ``--params-file`` and ``--ros-args ...`` to the ``monitor`` parser."""
    parser.add_argument('--params-file', type=Path, metavar='PATH',
                        help='ROS 2 parameter file of the vehicle (default: the shipped '
                             f'{DEFAULT_CONFIG})')
    parser.add_argument('--executor', choices=EXECUTORS, default=DEFAULT_EXECUTOR,
                        help="the rclpy executor that spins the node: events (rclpy's "
                             'EventsExecutor, rclpy.experimental) or single '
                             f"(SingleThreadedExecutor) (default: {DEFAULT_EXECUTOR})")
    parser.add_argument('--lifecycle', type=_flag, nargs='?', const=True, default=False,
                        metavar='BOOL',
                        help='run the managed (lifecycle) node: it waits unconfigured for '
                             'configure and activate through <node>/change_state, as nav2\'s '
                             'lifecycle manager drives nodes (default: false)')
    parser.add_argument('--autostart', type=_flag, nargs='?', const=True, default=False,
                        metavar='BOOL',
                        help='with --lifecycle: configure and activate at once (default: '
                             'false)')
    parser.add_argument('--ros-args', dest='ros_args', nargs=argparse.REMAINDER, default=[],
                        metavar='ARG',
                        help='ROS arguments, passed through: -r FROM:=TO, -p NAME:=VALUE, '
                             '--params-file PATH, --log-level LEVEL, ...')


def _flag(text: str) -> bool:
    """``true`` / ``false`` (the launch file's booleans) as a bool."""
    value = text.strip().lower()
    if value not in ('true', 'false', '1', '0'):
        raise argparse.ArgumentTypeError(f'expected true or false, got {text!r}')
    return value in ('true', '1')


def _params_files(args: argparse.Namespace) -> list[Path]:
    """Parameter files named by ``--params-file`` and inside ``--ros-args``."""
    files = [args.params_file] if args.params_file is not None else []
    ros = list(args.ros_args)
    files += [Path(ros[i + 1]) for i, a in enumerate(ros[:-1]) if a == '--params-file']
    return files


def check_parameter_file(path: Path) -> None:
    """Refuse a parameter file with a key the node does not know (ROS would ignore it).

    Raises:
        ConfigError: Naming the file and the unknown key.

    """
    from tank_slosh_ros.config import PARAMETERS, read_parameter_file
    from tank_slosh_ros.errors import ConfigError

    known = {p.name for p in PARAMETERS} | _ROS_STANDARD
    unknown = sorted(n for n in read_parameter_file(path)
                     if n not in known and not n.startswith('qos_overrides.'))
    if unknown:
        group = unknown[0].split('.')[0]
        near = sorted(n for n in known if n.startswith(f'{group}.'))
        raise ConfigError(f'{path}: unknown parameter {unknown[0]}'
                          + (f' (known: {", ".join(near)})' if near else ''))


def interrupt(signum: int, frame: FrameType | None) -> None:
    """SIGINT's Python handler: ``KeyboardInterrupt``, except in a finaliser or an events spin.

    rclpy's handler (installed by ``rclpy.init`` over this one) shuts the context down, wakes
    the executors and hands the signal on here, where it must end whatever the main thread is
    doing (the model build before the spin; a ``SingleThreadedExecutor``'s spin, which may wait
    without a timeout once a lifecycle node is finalized).  Two places must not see the
    exception:

    - inside a ``__del__`` (rclpy's ``Future.__del__`` runs after every callback) Python would
      print it as "Exception ignored in ..." and drop it, so there the interrupt is asked for
      again 1 ms later from another thread (``_thread.interrupt_main``; from this one Python
      would run this handler again at once, inside itself) and raised once the finaliser has
      returned;
    - under ``ros.executor.spin_events`` (a callback the ``EventsExecutor`` runs, or its loop)
      the executor would log it FATAL to rosout, whose context is gone; there nothing is
      raised, since the context's shutdown ends that spin by itself
      (``ExternalShutdownException``).

    Args:
        signum: The signal number.
        frame: The frame the main thread was executing.

    Raises:
        KeyboardInterrupt: Unless a frame on the stack is one of those above.
    """
    while frame is not None:
        if frame.f_code is spin_events.__code__:
            return
        if frame.f_code.co_name == '__del__' or frame.f_code is interrupt.__code__:
            later = threading.Timer(0.001, _thread.interrupt_main, (signum,))
            later.daemon = True
            later.start()
            return
        frame = frame.f_back
    raise KeyboardInterrupt


def process_age() -> float:
    """Seconds since this process started (Linux ``/proc``; NaN elsewhere)."""
    try:
        with open('/proc/self/stat') as f:
            start_ticks = int(f.read().rsplit(')', 1)[1].split()[19])  # field 22, starttime
        with open('/proc/uptime') as f:
            uptime = float(f.read().split()[0])
        return uptime - start_ticks / os.sysconf('SC_CLK_TCK')
    except (OSError, ValueError, IndexError):
        return math.nan


def run(args: argparse.Namespace) -> int:
    """Spin the node on the ``--executor`` until shutdown; return 0.

    Raises:
        ConfigError: If the parameters do not describe a valid vehicle (exit status 2).

    """
    import contextlib
    import faulthandler

    from tank_slosh_ros.config import shipped_config

    # A crash in compiled code (rare: once in ~150 signalled shutdowns during rebuilds, cause
    # not found) then prints every thread's Python stack to stderr, for the log; not where
    # stderr is no file (a caller's capture).
    with contextlib.suppress(OSError, ValueError, AttributeError):
        faulthandler.enable()
    files = _params_files(args)
    for path in files:
        check_parameter_file(path)
    ros_args = list(args.ros_args)
    if args.params_file is not None:
        ros_args = ['--params-file', str(args.params_file), *ros_args]
    elif not files:
        default = shipped_config(DEFAULT_CONFIG)
        print(f'tank-slosh monitor: no --params-file, using {default}', file=sys.stderr)
        ros_args = ['--params-file', str(default), *ros_args]
        files = [default]

    import rclpy
    from rclpy.executors import ExternalShutdownException

    from tank_slosh_ros.errors import ConfigError
    from tank_slosh_ros.ros.node import MonitorNode

    signal.signal(signal.SIGINT, interrupt)       # before rclpy.init, which chains to it
    try:
        rclpy.init(args=['tank-slosh-monitor', '--ros-args', *ros_args])
    except RuntimeError as exc:  # rclpy's RCLError: malformed --ros-args
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ValueError(f'bad ROS arguments {" ".join(ros_args)!r}: {first}') from None
    node = executor = None
    try:
        if args.lifecycle:
            from rclpy.lifecycle import TransitionCallbackReturn

            from tank_slosh_ros.ros.lifecycle import LifecycleMonitorNode

            node = LifecycleMonitorNode(where=str(files[-1]))
            if args.autostart:
                if node.trigger_configure() != TransitionCallbackReturn.SUCCESS:
                    raise ConfigError(f'configure failed: {node.failure}')
                node.trigger_activate()
        else:
            node = MonitorNode(where=str(files[-1]))
        # The estimator's tables and the message types are long-lived: move them out of the
        # garbage collector's generations so that a full collection does not walk them
        # while IMU samples queue up.
        gc.collect()
        gc.freeze()
        # docs/design_notes.md §7, trap 9: one single-threaded executor, held for the whole
        # run (the multi-threaded one drops messages at 1 kHz).
        executor = make_executor(args.executor)
        executor.add_node(node)
        if args.lifecycle and not args.autostart:
            node.get_logger().info(f'ready: unconfigured, waiting for its lifecycle '
                                   f'transitions, {process_age():.1f} s after the process '
                                   f'started')
        else:
            node.get_logger().info(f'ready: subscribed {process_age():.1f} s after the process '
                                   f'started (imports, model build, kernel warm-up)')
        spin(executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError:
        # rclpy's RCLError when SIGINT/SIGTERM shut the context down during an rcl call ("the
        # given context is not valid"): the same clean shutdown.
        if rclpy.ok():
            raise
    finally:
        if executor is not None:
            executor.shutdown(timeout_sec=1.0)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
