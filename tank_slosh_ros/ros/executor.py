"""The executors ``tank-slosh monitor`` spins its node on, and the loop that spins them.

Both are rclpy's own, single-threaded (docs/design_notes.md §7, trap 9):

- ``events`` (the default): rclpy's ``EventsExecutor`` (``rclpy.experimental``, in Jazzy's
  rclpy 7.1).  It registers a listener with each subscription, timer, service and client (rmw's
  "on new data" callbacks) and runs the callbacks from one queue in C++: no wait set is built
  and no ``Task`` made per message.  In ``benchmarks/bench_node`` at 1 kHz the monitor on it
  takes less CPU per IMU message than a bare relay on ``single`` (README, "The ROS
  interface").
- ``single``: rclpy's ``SingleThreadedExecutor``, the standard wait-set executor, which
  rebuilds its wait set and wraps each callback in a ``Task`` on every wake-up.

Three properties of this ``EventsExecutor`` shape its use here, each checked by
``test/test_node_executor.py::test_events_executor_as_the_monitor_uses_it``:

- ``EventsExecutor.spin()`` (no timeout) busy-waits at 100 % of a core and does not end when
  the context is shut down (its queue waits until ``steady_clock::time_point::max()``).
  ``spin`` below therefore calls ``spin_until_future_complete`` with a timeout in a loop:
  that waits idle, and ends with ``ExternalShutdownException`` when the context is shut down
  (rclpy's SIGINT and SIGTERM handlers do that; the context's shutdown wakes the executor).
- An exception raised in a callback is logged FATAL through the node's logger before the
  spin re-raises it, so a signal must not raise ``KeyboardInterrupt`` inside a callback while
  it spins (``commands.monitor.interrupt`` leaves the shutdown to the context).
- Guard conditions are refused ("Guard conditions not supported"): the node creates none.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from rclpy.context import Context

__all__ = ['DEFAULT_EXECUTOR', 'EXECUTORS', 'SPIN_TIMEOUT', 'make_executor', 'spin',
           'spin_events']

EXECUTORS = ('events', 'single')
"""``tank-slosh monitor --executor`` choices: rclpy's ``EventsExecutor`` and
``SingleThreadedExecutor``."""
DEFAULT_EXECUTOR = 'events'
SPIN_TIMEOUT = 1.0
"""Wall seconds of each ``EventsExecutor.spin_until_future_complete`` call in ``spin_events``
(the loop's only cost: one return per second)."""


# rclpy is imported where it is used: ``tank-slosh monitor --help`` reads the choices above.
def make_executor(kind: str, *, context: Context | None = None) -> Any:
    """A new executor of ``kind`` (one of ``EXECUTORS``) on ``context`` (None: the default).

    Raises:
        ValueError: For a kind not in ``EXECUTORS``.

    """
    if kind == 'events':
        from rclpy.experimental import EventsExecutor

        return EventsExecutor(context=context)
    if kind == 'single':
        from rclpy.executors import SingleThreadedExecutor

        return SingleThreadedExecutor(context=context)
    raise ValueError(f'unknown executor {kind!r} (one of {", ".join(EXECUTORS)})')


def spin(executor: Any) -> None:
    """Spin ``executor`` (from ``make_executor``) until its context is shut down.

    A ``SingleThreadedExecutor`` returns or raises then (it returns if the shutdown came
    between two of its waits, as rclpy's ``Executor.spin`` does); an ``EventsExecutor`` raises.

    Raises:
        ExternalShutdownException: When the context is shut down (SIGINT, SIGTERM).

    """
    from rclpy.executors import Executor

    if isinstance(executor, Executor):   # SingleThreadedExecutor
        executor.spin()
    else:                                # EventsExecutor: not an rclpy.executors.Executor
        spin_events(executor)


def spin_events(executor: Any) -> None:
    """Spin an ``EventsExecutor`` in calls of ``SPIN_TIMEOUT`` s until its context is shut down.

    Its own ``spin()`` busy-waits (module docstring).

    Raises:
        ExternalShutdownException: When the context is shut down.

    """
    from rclpy.task import Future

    never = Future()
    while True:
        executor.spin_until_future_complete(never, timeout_sec=SPIN_TIMEOUT)
