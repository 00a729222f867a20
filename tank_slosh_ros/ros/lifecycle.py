"""``LifecycleMonitorNode``: the monitor as a managed (lifecycle) node.

The ROS 2 node life cycle (design article "Managed nodes"; ``rclpy.lifecycle``), driven
through the ``lifecycle_msgs`` services ``<node>/change_state`` and ``<node>/get_state`` as
nav2's lifecycle manager drives its nodes, or by ``autostart``:

- unconfigured: parameters declared and settable, nothing built;
- ``on_configure`` -> inactive: parameters read and validated, the estimator built (the FEM
  modes and slosh tables of the tank), numba's kernels warmed, publishers created; a
  configuration error fails the transition with its reason logged (the node stays
  unconfigured and can be configured again after a parameter change);
- ``on_activate`` -> active: subscriptions and timers created; outputs published;
- ``on_deactivate`` -> inactive: subscriptions and timers destroyed, so no IMU sample is
  processed and nothing is published; the estimator is kept (reactivating builds nothing);
- ``on_cleanup`` -> unconfigured: estimator, publishers and rebuild worker dropped;
- ``on_shutdown`` -> finalized, from any of those states;
- ``on_error``: what was made is dropped, back to unconfigured.

rclpy turns an exception in a transition callback into ERROR without a word, so each
callback here logs what went wrong itself.
"""

from __future__ import annotations

from typing import Any

from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn

from tank_slosh_ros.config import NODE_NAME
from tank_slosh_ros.errors import TankSloshError
from tank_slosh_ros.ros.node import Monitor
from tank_slosh_ros.ros.qos import no_publisher_events

__all__ = ['LifecycleMonitorNode']


class LifecycleMonitorNode(Monitor, LifecycleNode):
    """The node ``tank_slosh_monitor``, managed: it waits unconfigured for its transitions.

    Args:
        where: What the parameters came from, for configuration error messages.
        node_options: ``rclpy.node.Node``'s keywords (``context``, ``cli_args``,
            ``namespace``, ``parameter_overrides``, ``use_global_arguments``, ...).
        warm_up: Warm numba's kernels in ``on_configure`` (``MonitorNode``'s ``warm_up``).
    """

    def __init__(self, *, where: str | None = None, warm_up: bool = True,
                 **node_options: Any) -> None:
        super().__init__(NODE_NAME, **node_options)
        self._lifecycle_where = where or f'parameters of node {self.get_fully_qualified_name()}'
        self._warm_up = warm_up
        self._configured = False
        self.configurations = 0
        """Successful ``on_configure`` transitions (each builds the estimator once)."""
        self.failure = ''
        """Why the newest transition failed ('' if none has)."""
        self._declare()

    def _publisher(self, kind: type, topic: str, qos: Any) -> Any:
        return self.create_lifecycle_publisher(kind, topic, qos,
                                               event_callbacks=no_publisher_events())

    def _destroy_publisher(self, publisher: Any) -> None:
        self.destroy_lifecycle_publisher(publisher)

    def _transition(self, name: str, step: Any, state: LifecycleState,
                    then: Any) -> TransitionCallbackReturn:
        """Run ``step``; log and fail on a configuration error, log and ERROR on a bug."""
        try:
            step()
        except TankSloshError as exc:
            self.failure = str(exc)
            self.get_logger().error(f'{name} failed: {exc}')
            return TransitionCallbackReturn.FAILURE
        except Exception as exc:  # rclpy would turn it into ERROR silently
            self.failure = f'{type(exc).__name__}: {exc}'
            self.get_logger().error(f'{name} raised {self.failure}')
            return TransitionCallbackReturn.ERROR
        return then(state)

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Read the parameters, build the model, warm the kernels, create the publishers."""
        def configure() -> None:
            try:
                self._configure(self._lifecycle_where, self._warm_up)
            except BaseException:
                self._cleanup()
                raise
            self._configured = True
            self.configurations += 1

        return self._transition('configure', configure, state, super().on_configure)

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Subscribe and start the timers; the lifecycle publishers are enabled."""
        result = self._transition('activate', self._activate, state, super().on_activate)
        if result == TransitionCallbackReturn.SUCCESS:
            self.get_logger().info('active: processing imu/data')
        return result

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Unsubscribe and stop the timers; the lifecycle publishers are disabled."""
        result = self._transition('deactivate', self._deactivate, state,
                                  super().on_deactivate)
        if result == TransitionCallbackReturn.SUCCESS:
            self.get_logger().info('inactive: imu/data no longer processed')
        return result

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Drop the estimator, the publishers and the rebuild worker."""
        return self._transition('cleanup', self._drop, state, super().on_cleanup)

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Drop whatever the node holds, from any primary state."""
        return self._transition('shutdown', self._drop, state, super().on_shutdown)

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Drop what a failed transition left; the node goes back to unconfigured."""
        return self._transition('error processing', self._drop, state, super().on_error)

    def _drop(self) -> None:
        if self._active:
            self._deactivate()
        if self._configured:
            self._configured = False
            self._cleanup()

    def destroy_node(self) -> None:
        """Destroy the node (``Monitor.destroy_node``), then its lifecycle state machine.

        rclpy (Jazzy) leaves the state machine (``LifecycleNode._state_machine``, with its
        transition publisher and services) to the garbage collector, which may finalise it at
        interpreter exit after the context; a ``--lifecycle`` process once ended with SIGSEGV
        on SIGINT.  It is destroyed here instead, at a known point (the assumption is checked
        by ``test_node_lifecycle.py::test_rclpy_lifecycle_internals_this_relies_on``).
        """
        super().destroy_node()          # Monitor's: the rebuild worker first
        machine = getattr(self, '_state_machine', None)
        if machine is not None:
            machine.destroy_when_not_in_use()
