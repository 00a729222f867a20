"""``MonitorNode``: the live rollover monitor, a thin ROS 2 adapter over ``Estimator``.

Topics (README, "The ROS interface"; all relative, so remappable, except ``/diagnostics``):

- in, sensor-data QoS: ``imu/data`` (``sensor_msgs/Imu``), ``steering_angle``
  (``std_msgs/Float64`` or ``sensor_msgs/JointState`` by ``steering.message``), ``odom``
  (``nav_msgs/Odometry`` or ``geometry_msgs/TwistStamped`` by ``speed.message``),
  ``fill_level`` (``std_msgs/Float64MultiArray``, optional; ``tank.fill`` is the default);
- out: ``slosh/wrench`` (``geometry_msgs/WrenchStamped``, ``base_link``), ``rollover/ltr``,
  ``rollover/ttr`` (``std_msgs/Float64``) and ``rollover/state`` (``Vector3Stamped``: LTR,
  TTR, predicted peak LTR), published per accepted IMU sample, the stamped ones with its
  stamp; ``rollover/status`` (``DiagnosticArray``, on every level change and at
  ``node.status_rate``), ``/diagnostics`` (at ``node.diagnostics_rate``, with
  ``diagnostic_updater``'s topic statuses: ``ros/diagnostics.py``), ``slosh/markers``
  (``MarkerArray`` at ``node.marker_rate`` while it has a subscriber).

Life: ``Monitor`` holds the behaviour in steps (declare, configure, activate, deactivate,
cleanup); ``MonitorNode`` runs the first three in its constructor, the managed
``ros/lifecycle.py`` ``LifecycleMonitorNode`` on its lifecycle transitions.

Time: every timer runs on the node clock, so ``use_sim_time`` (a standard parameter) drives
them from ``/clock``.  The estimator works in IMU stamp time; the node maps its clock to it
with the newest accepted IMU sample, ``t = stamp_last + (now - received_last)``, so the
staleness check measures how long no sample has *arrived* whatever the sensor's time base.
``Float64`` steering (no header) and inputs with a zero stamp are stamped with that mapped
time; other inputs keep their header stamps.

Start-up: a throwaway estimator is driven through a second of synthetic turn first
(``warm_up_estimator``), so numba's kernels are compiled or loaded before live samples (a
cold cache otherwise stalls the first sample and the first prediction for seconds).

IMU path: at 1 kHz rclpy's message objects cost more than the estimator, so ``imu/data`` is
taken serialized (``raw=True``) and read with fixed-layout CDR (``conv.imu_sample_from_cdr``;
a message of another layout goes through rclpy's deserialiser, and bytes neither can read are
a counted, logged ``imu`` error), and ``slosh/wrench``, ``rollover/ltr``, ``rollover/ttr``
and ``rollover/state`` are published as serialized bytes (``conv.OutputBytes``,
``conv.float64_bytes``).
``tank-slosh monitor`` spins the node on rclpy's ``EventsExecutor`` (``--executor single``: its
``SingleThreadedExecutor``; ``tank_slosh_ros/ros/executor.py``); the node creates no guard
condition, which the ``EventsExecutor`` would refuse.

Robustness: every callback is guarded.  An exception is caught, counted per input, shown in
``/diagnostics`` and logged at most every ``LOG_THROTTLE`` s per input; the node carries on.

Parameter changes are validated whole (``parameters.apply_changes``); a rejected change
returns ``successful=False`` with the reason and leaves the node as it was.  A change of the
tank, the vehicle, the IMU mounting, the estimator or warning settings, and a fill (parameter
``tank.fill`` or a ``fill_level`` message) that moves by more than ``estimator.fill_deadband``,
builds a new ``Estimator`` in the node's one worker thread (0.5-2 s; ``Rebuilder``: the
newest request wins, a flood of changes costs at most two builds, ``destroy_node`` joins it)
while the old one keeps processing; it is swapped in just before the next IMU sample, with
the newest steering, speed and fill replayed into it (the liquid's dynamic state restarts
from that sample).  Smaller fill changes go to ``Estimator.update_fill``.  ``node.*`` rates
re-create the timers; ``steering.ratio`` and ``steering.joint_name`` apply at the next
message.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import TwistStamped, Vector3Stamped, WrenchStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import SetParametersResult
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64, Float64MultiArray
from visualization_msgs.msg import MarkerArray

from tank_slosh_ros.config import NODE_NAME, Config, config_from_parameters
from tank_slosh_ros.errors import TankSloshError
from tank_slosh_ros.estimator import Estimator, EstimatorOutput, ImuSample, Level
from tank_slosh_ros.estimator.warm_up import warm_up_estimator
from tank_slosh_ros.ros import conversions as conv
from tank_slosh_ros.ros.diagnostics import (
    FrequencyStatus,
    InputCounters,
    TimeStampStatus,
    diagnostic_array,
    input_health_status,
    model_health_status,
    rollover_status,
    topic_status,
)
from tank_slosh_ros.ros.markers import TankDrawing
from tank_slosh_ros.ros.parameters import apply_changes, declare_parameters, parameter_values
from tank_slosh_ros.ros.qos import (
    DIAGNOSTICS_QOS,
    IMU_QOS,
    INPUT_QOS,
    MARKER_QOS,
    OUTPUT_QOS,
    STATUS_QOS,
    no_publisher_events,
    no_subscription_events,
)
from tank_slosh_ros.ros.rebuilder import Rebuilder

__all__ = ['LOG_THROTTLE', 'REBUILD_JOIN_TIMEOUT', 'STALE_CHECK_PERIOD', 'Monitor', 'MonitorNode']

LOG_THROTTLE = 5.0
"""Shortest interval between two log lines about the same input's bad messages, s."""

STALE_CHECK_PERIOD = 0.05
"""Period of the staleness check, s of node clock (adds at most this to a timeout)."""

REBUILD_JOIN_TIMEOUT = 30.0
"""Longest wait at ``destroy_node`` for a rebuild in progress, s (a build takes 0.1-2 s, more
while numba compiles)."""

_INPUTS = ('imu', 'steering', 'speed', 'fill')
_TOPIC_INPUTS = ('imu', 'steering', 'speed')
"""Inputs with a topic status (``fill_level`` may never come: its absence is normal)."""
_REBUILD_PREFIXES = ('tank.', 'vehicle.', 'axles.', 'trailer.', 'imu.', 'estimator.',
                     'warning.')
"""Parameters the estimator is built from: a change rebuilds it."""


_LOST_LIMIT = 1 << 32
"""A ``message_lost`` count change at or above this is no count (issue 12 item 9: after large
messages the middleware reported 18446744086594453504, a negative change read as unsigned)."""


def lost_change(change: int) -> int:
    """The number of IMU messages a ``message_lost`` event adds.

    Its ``total_count_change``, or 0 where that cannot be a count (negative, or wrapped through
    64 bits).
    """
    change = int(change)
    return change if 0 <= change < _LOST_LIMIT else 0


class EstimatorFailureError(TankSloshError):
    """The estimator raised: it never does on bad input, so this is a failure of the model."""


def _build(config: Config) -> tuple[Estimator, TankDrawing]:
    """What a rebuild makes (in the ``Rebuilder``'s worker thread)."""
    return Estimator(config), TankDrawing.from_config(config)


class Monitor:
    """What the monitor node does, over the ``rclpy.node.Node`` API of its class.

    Mixed into ``MonitorNode`` (a plain node, configured and active from its constructor) and
    ``tank_slosh_ros.ros.lifecycle.LifecycleMonitorNode`` (a managed node).

    Its life: ``_declare`` (the parameters, in the constructor); ``_configure`` (read them,
    build the model, warm the kernels, create the publishers, take parameter changes);
    ``_activate`` (subscriptions and timers: IMU processing starts); ``_deactivate`` (they
    go: nothing is processed or published); ``_cleanup`` (the model, the publishers and the
    rebuild worker go).
    """

    def _declare(self) -> None:
        declare_parameters(self)
        self._active = False
        self._subscriptions_made: list[Any] = []
        self._timers_made: list[Any] = []
        self._rate_timers: dict[str, Any] = {}

    def _publisher(self, kind: type, topic: str, qos: Any) -> Any:
        """An output publisher (``LifecycleMonitorNode``: one enabled only while active)."""
        return self.create_publisher(kind, topic, qos, event_callbacks=no_publisher_events())

    # -- set-up -----------------------------------------------------------------------------
    def _configure(self, where: str, warm_up: bool) -> None:
        """Read the parameters, build the estimator (once), create the publishers.

        Raises:
            ConfigError: If the parameters do not make a valid configuration.

        """
        self._where = where
        self._values = parameter_values(self)
        self._config = config_from_parameters(self._values, where)
        if warm_up:
            warm_up_estimator(self._config)
        self._estimator = Estimator(self._config)
        self._drawing = TankDrawing.from_config(self._config)
        self._hardware_id = self._config.hardware_id

        self._counters = {name: InputCounters() for name in _INPUTS}
        self._topics: dict[str, str] = {}   # input -> its resolved topic name
        self._loggers = {name: self.get_logger().get_child(name)
                         for name in (*_INPUTS, 'timer', 'parameters')}
        self._model_errors = 0
        self._model_window_errors = 0
        self._model_last_error = ''
        self._last_output: EstimatorOutput | None = None
        self._last_accepted: tuple[float, float] | None = None  # (IMU stamp, node clock), s
        self._latest: dict[str, tuple[float, Any]] = {}  # newest steering, speed, fill
        self._target_fills = [c.fill for c in self._config.tank.compartments]
        self._proc_sum = 0.0
        self._proc_max = 0.0
        self._proc_count = 0

        self._rebuilder: Rebuilder[Config, tuple[Estimator, TankDrawing]] = Rebuilder(
            _build, name=f'{NODE_NAME}-rebuild')
        self._rebuilds = 0
        self._rebuild_state = 'idle'
        self._rebuild_seconds = math.nan

        p = self._config.params  # validated, with the defaults
        self._steering_ratio = float(p['steering.ratio'])
        self._joint_name = str(p['steering.joint_name'])

        self._output_bytes = conv.OutputBytes()
        self._pub_wrench = self._publisher(WrenchStamped, 'slosh/wrench', OUTPUT_QOS)
        self._pub_ltr = self._publisher(Float64, 'rollover/ltr', OUTPUT_QOS)
        self._pub_ttr = self._publisher(Float64, 'rollover/ttr', OUTPUT_QOS)
        self._pub_state = self._publisher(Vector3Stamped, 'rollover/state', OUTPUT_QOS)
        self._pub_status = self._publisher(DiagnosticArray, 'rollover/status', STATUS_QOS)
        self._pub_diagnostics = self._publisher(DiagnosticArray, '/diagnostics',
                                                DIAGNOSTICS_QOS)
        self._pub_markers = self._publisher(MarkerArray, 'slosh/markers', MARKER_QOS)
        self._publishers_made = [self._pub_wrench, self._pub_ltr, self._pub_ttr, self._pub_state,
                                 self._pub_status, self._pub_diagnostics, self._pub_markers]

        self._accepted: tuple[dict[str, Any], Config, set[str]] | None = None
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._on_parameters_set)
        self._parameter_callbacks = (self._on_set_parameters, self._on_parameters_set)
        tank = self._config.tank
        self.get_logger().info(
            f'monitoring ({self._hardware_id}): {tank.section.kind} section, '
            f'{len(tank.compartments)} compartments, fills '
            f'{", ".join(f"{c.fill:.2f}" for c in tank.compartments)}, liquid '
            f'{tank.total_liquid_mass:.0f} kg')

    def _activate(self) -> None:
        """Subscribe to the inputs and start the timers: IMU processing starts."""
        p = self._config.params
        self._stamped = {'imu', 'speed'} | ({'steering'} if p['steering.message'] ==
                                              'joint_state' else set())
        self._frequency = {name: FrequencyStatus(self._now()) for name in _TOPIC_INPUTS}
        self._stamps = {name: TimeStampStatus() for name in _TOPIC_INPUTS}
        self._last_output, self._last_accepted = None, None

        def subscribe(kind: type, topic: str, name: str, fn: Callable[[Any], None],
                      qos: Any, events: Any = None, *, raw: bool = False) -> None:
            sub = self.create_subscription(kind, topic, self._guard(name, fn), qos,
                                           event_callbacks=events or no_subscription_events(),
                                           raw=raw)
            self._topics[name] = sub.topic_name
            self._subscriptions_made.append(sub)

        subscribe(Imu, 'imu/data', 'imu', self._on_imu, IMU_QOS, SubscriptionEventCallbacks(
            message_lost=self._guard('imu', self._on_imu_lost), use_default_callbacks=False),
            raw=True)
        if p['steering.message'] == 'joint_state':
            subscribe(JointState, 'steering_angle', 'steering', self._on_joint_state, INPUT_QOS)
        else:
            subscribe(Float64, 'steering_angle', 'steering', self._on_steering, INPUT_QOS)
        if p['speed.message'] == 'twist_stamped':
            subscribe(TwistStamped, 'odom', 'speed', self._on_twist, INPUT_QOS)
        else:
            subscribe(Odometry, 'odom', 'speed', self._on_odometry, INPUT_QOS)
        subscribe(Float64MultiArray, 'fill_level', 'fill', self._on_fill, INPUT_QOS)

        self._window_start = self._now()
        self._timers_made.append(
            self.create_timer(STALE_CHECK_PERIOD, self._guard('timer', self._on_stale_check)))
        self._active = True
        self._make_timers()
        self._publish_status()

    def _deactivate(self) -> None:
        """Drop the subscriptions and timers: nothing is processed or published."""
        self._active = False
        for sub in self._subscriptions_made:
            self.destroy_subscription(sub)
        for timer in (*self._timers_made, *self._rate_timers.values()):
            self.destroy_timer(timer)
        self._subscriptions_made, self._timers_made, self._rate_timers = [], [], {}

    def _cleanup(self) -> None:
        """Drop the estimator, the publishers and the rebuild worker (back to unconfigured).

        Also after a ``_configure`` that failed half-way.
        """
        self._close_rebuilder()
        for pub in getattr(self, '_publishers_made', ()):
            self._destroy_publisher(pub)
        self._publishers_made = []
        callbacks = getattr(self, '_parameter_callbacks', None)
        if callbacks is not None:
            self.remove_on_set_parameters_callback(callbacks[0])
            self.remove_post_set_parameters_callback(callbacks[1])
        self._parameter_callbacks = None
        for name in ('_estimator', '_drawing', '_rebuilder'):
            self.__dict__.pop(name, None)

    def _destroy_publisher(self, publisher: Any) -> None:
        self.destroy_publisher(publisher)

    def destroy_node(self) -> None:
        """Join the rebuild worker (after the build it may be in), then destroy the node."""
        self._close_rebuilder()
        super().destroy_node()

    def _close_rebuilder(self) -> None:
        """Join the rebuild worker (after the build it may be in)."""
        rebuilder = getattr(self, '_rebuilder', None)
        if rebuilder is not None and not rebuilder.close(REBUILD_JOIN_TIMEOUT):
            self.get_logger().warning(f'a rebuild did not end within {REBUILD_JOIN_TIMEOUT} s '
                                      f'of shutdown')

    def _make_timers(self) -> None:
        """(Re)create the rate-driven timers from the ``node.*`` parameters (while active)."""
        for timer in self._rate_timers.values():
            self.destroy_timer(timer)
        self._rate_timers = {}
        if not self._active:
            return
        for key, fn in (('node.status_rate', self._publish_status),
                        ('node.diagnostics_rate', self._publish_diagnostics),
                        ('node.marker_rate', self._publish_markers)):
            rate = float(self._config.params[key])
            if rate > 0.0:
                self._rate_timers[key] = self.create_timer(1.0 / rate, self._guard('timer', fn))

    # -- time -------------------------------------------------------------------------------
    def _now(self) -> float:
        """Node clock (ROS time: ``/clock`` under ``use_sim_time``), s."""
        return self.get_clock().now().nanoseconds * 1e-9

    def _stamp_now(self) -> float:
        """The node clock mapped to IMU stamp time through the newest accepted sample, s."""
        now = self._now()
        if self._last_accepted is None:
            return now
        stamp, received = self._last_accepted
        return stamp + max(0.0, now - received)

    def _input_stamp(self, name: str, header_stamp: Any) -> float:
        """Input ``name``'s header stamp in s (the mapped node clock if it is zero: unset)."""
        t = conv.time_to_seconds(header_stamp)
        self._stamps[name].tick(t, self._now())
        return t if t > 0.0 else self._stamp_now()

    # -- callbacks --------------------------------------------------------------------------
    def _guard(self, name: str, fn: Callable[..., None]) -> Callable[..., None]:
        """``fn`` wrapped so that an exception is counted, reported and logged, not raised.

        Once the context is shut down (SIGINT or SIGTERM while a callback ran) an exception is
        dropped: it is the closed context's, and a log line could not reach rosout either.
        """
        counters = self._counters.get(name)
        logger = self._loggers[name]

        def guarded(*args: Any) -> None:
            try:
                fn(*args)
            except Exception as exc:  # a bad message or a bug must not stop the node
                if not self.context.ok():
                    return  # shutting down: a publication failed on the closed context
                text = f'{type(exc).__name__}: {exc}' if not isinstance(
                    exc, TankSloshError | ValueError) else str(exc)
                if isinstance(exc, EstimatorFailureError):
                    self._model_errors += 1
                    self._model_window_errors += 1
                    self._model_last_error = text
                if counters is not None:
                    counters.errors += 1
                    counters.window_errors += 1
                    counters.last_error = text
                logger.warning(f'{name}: {text}', throttle_duration_sec=LOG_THROTTLE)

        return guarded

    def _call(self, fn: Callable[..., Any], *args: Any, **options: Any) -> Any:
        """Call the estimator; any exception is a model failure (it never raises on bad input).

        Raises:
            EstimatorFailureError: Wrapping what the estimator raised.

        """
        try:
            return fn(*args, **options)
        except Exception as exc:
            raise EstimatorFailureError(f'estimator {fn.__name__} raised '
                                        f'{type(exc).__name__}: {exc}') from exc

    def _on_imu_lost(self, info: Any) -> None:
        """IMU samples the middleware reports lost in transport (not queue overflow)."""
        counters = self._counters['imu']
        change = lost_change(info.total_count_change)
        counters.lost += change
        counters.window_lost += change

    def _on_imu(self, raw: bytes) -> None:
        """One serialized ``Imu``: estimate, publish the wrench, LTR and TTR as bytes.

        The wrench and LTR go out from the estimator's ``present`` hook, before its 10 Hz
        forward prediction runs; TTR, ``rollover/state`` and a changed status after it.

        Raises:
            InputError: If the bytes are not an ``Imu`` message.
            EstimatorFailureError: If the estimator raised.

        """
        start = time.perf_counter()
        self._swap_if_ready()
        counters = self._counters['imu']
        counters.received += 1
        counters.window_received += 1
        self._frequency['imu'].tick()
        decoded = conv.imu_sample_from_cdr(raw)
        if decoded is None:
            decoded = self._imu_fallback(raw)
        sample, stamp_ns = decoded
        now = self._now()
        self._stamps['imu'].tick(sample.stamp, now)
        failed: list[BaseException] = []

        def present(wrench: Sequence[float], ltr: float) -> None:
            # the wrench and LTR as soon as they are known, before the prediction
            try:
                self._pub_wrench.publish(self._output_bytes.wrench(wrench, stamp_ns))
                self._pub_ltr.publish(conv.float64_bytes(ltr))
            except Exception as exc:     # rclpy's own, not the estimator's: raised below
                failed.append(exc)

        out = self._call(self._estimator.update_imu, sample, present=present)
        if failed:
            raise failed[0]
        if out is None:
            counters.rejected += 1
            counters.window_rejected += 1
            return
        self._last_accepted = (sample.stamp, now)
        self._pub_ttr.publish(conv.float64_bytes(out.ttr))
        self._pub_state.publish(self._output_bytes.state(out, stamp_ns))
        self._last_output = out
        if out.level_changed or out.level != self._published_level:
            self._publish_status()
        elapsed = time.perf_counter() - start
        self._proc_sum += elapsed
        self._proc_count += 1
        self._proc_max = max(self._proc_max, elapsed)

    @staticmethod
    def _imu_fallback(raw: bytes) -> tuple[ImuSample, int]:
        """Bytes the fixed layout does not read, through rclpy's deserialiser.

        Returns:
            ``(sample, header stamp in ns)``.

        Raises:
            InputError: If rclpy cannot deserialize them either.

        """
        try:
            msg = deserialize_message(raw, Imu)
        except Exception as exc:  # rclpy's RMWError (Fast CDR cannot read them)
            raise conv.InputError(f'imu/data: {len(raw)} bytes are not a serialized '
                                  f'sensor_msgs/Imu ({type(exc).__name__}: {exc})') from None
        stamp = msg.header.stamp
        return conv.imu_to_sample(msg), stamp.sec * 1_000_000_000 + stamp.nanosec

    def _count(self, name: str) -> None:
        counters = self._counters[name]
        counters.received += 1
        counters.window_received += 1
        if name in self._frequency:
            self._frequency[name].tick()

    def _steer(self, stamp: float, angle: float) -> None:
        self._call(self._estimator.update_steering, stamp, angle)
        self._latest['steering'] = (stamp, angle)

    def _on_steering(self, msg: Float64) -> None:
        self._count('steering')
        self._steer(self._stamp_now(), conv.steering_from_float64(msg,
                                                                  ratio=self._steering_ratio))

    def _on_joint_state(self, msg: JointState) -> None:
        self._count('steering')
        angle = conv.steering_from_joint_state(msg, joint_name=self._joint_name,
                                               ratio=self._steering_ratio)
        self._steer(self._input_stamp('steering', msg.header.stamp), angle)

    def _speed(self, stamp: float, speed: float) -> None:
        self._call(self._estimator.update_speed, stamp, speed)
        self._latest['speed'] = (stamp, speed)

    def _on_odometry(self, msg: Odometry) -> None:
        self._count('speed')
        self._speed(self._input_stamp('speed', msg.header.stamp), conv.speed_from_odometry(msg))

    def _on_twist(self, msg: TwistStamped) -> None:
        self._count('speed')
        self._speed(self._input_stamp('speed', msg.header.stamp), conv.speed_from_twist(msg))

    def _on_fill(self, msg: Float64MultiArray) -> None:
        self._count('fill')
        self._request_fills(self._stamp_now(), conv.fills_from_array(msg), 'fill_level')

    def _request_fills(self, stamp: float, fills: list[float], source: str) -> None:
        """Apply new fills: directly within the dead band, else by a rebuild in a worker.

        Building the liquid model of new fills takes 0.1-0.5 s (``estimator.liquid``), far
        longer than one IMU period, so it never runs in the executor thread: a fill that
        differs from the target by more than ``estimator.fill_deadband`` builds a whole new
        estimator for it in the background (``_start_rebuild``); a smaller change goes to
        ``Estimator.update_fill``, which does not rebuild for it.

        Raises:
            InputError: If the count is not one per compartment or a fill is outside [0, 1].

        """
        n = len(self._target_fills)
        if len(fills) != n:
            raise conv.InputError(f'{source} gives {len(fills)} fills for {n} compartments')
        bad = [f for f in fills if not 0.0 <= f <= 1.0]
        if bad:
            raise conv.InputError(f'{source}: fill {bad[0]!r} is not a volume fraction in '
                                  f'[0, 1]')
        self._latest['fill'] = (stamp, list(fills))
        deadband = float(self._config.params['estimator.fill_deadband'])
        if max(abs(a - b) for a, b in zip(fills, self._target_fills, strict=True)) > deadband:
            self._target_fills = list(fills)
            self._loggers['parameters'].info(f'fills {fills} from {source}: rebuilding the '
                                             f'liquid model in the background')
            self._start_rebuild()
        elif not self._rebuilder.busy:
            self._call(self._estimator.update_fill, stamp, list(fills))

    def _on_stale_check(self) -> None:
        # No swap here: a fresh estimator without a sample would report STALE at once.
        if self._last_accepted is None:
            return  # no IMU sample yet: the status says so (STALE) without the estimator
        out = self._call(self._estimator.check_stale, self._stamp_now())
        if out is not None:
            self._last_output = out
            self._publish_status()

    # -- publications -----------------------------------------------------------------------
    def _publish_status(self) -> None:
        self._published_level = (Level.STALE if self._last_output is None
                                 else self._last_output.level)
        status = rollover_status(self._last_output, node_name=self.get_name(),
                                 hardware_id=self._hardware_id)
        self._pub_status.publish(diagnostic_array([status], self.get_clock().now().to_msg()))

    def _publish_diagnostics(self) -> None:
        now = self._now()
        window = now - self._window_start
        self._window_start = now
        for c in self._counters.values():
            c.roll_window(window)
        model_window = self._model_window_errors
        self._model_window_errors = 0
        health = self._call(self._estimator.health)
        name, hw = self.get_name(), self._hardware_id
        problem = ''
        if self._rebuild_state.startswith('failed'):
            problem = f'parameter change not applied: rebuild {self._rebuild_state}'
        elif model_window:
            problem = f'{model_window} estimator exceptions ({self._model_last_error})'
        mean = self._proc_sum / self._proc_count if self._proc_count else math.nan
        node_values = [
            ('node.config', str(self._config.path)),
            ('node.rebuild_state', self._rebuild_state),
            ('node.rebuilds', self._rebuilds),
            ('node.builds', self._rebuilder.builds),
            ('node.last_rebuild_s', self._rebuild_seconds),
            ('node.estimator_exceptions', self._model_errors),
            ('node.last_estimator_exception', self._model_last_error),
            ('node.imu_processing_mean_s', mean),
            ('node.imu_processing_max_s', self._proc_max if self._proc_count else math.nan),
        ]
        self._proc_sum, self._proc_max, self._proc_count = 0.0, 0.0, 0
        statuses = [
            rollover_status(self._last_output, node_name=name, hardware_id=hw),
            input_health_status(health, self._counters, node_name=name, hardware_id=hw),
            model_health_status(health, node_name=name, hardware_id=hw,
                                node_values=node_values, node_problem=problem),
            *self._topic_statuses(now),
        ]
        self._pub_diagnostics.publish(diagnostic_array(statuses, self.get_clock().now().to_msg()))

    def _topic_statuses(self, now: float) -> list[Any]:
        """``<node>: <topic> topic status`` of each sensor input, closing an update at ``now``."""
        node = self._config.settings.node
        rates = {'imu': node.imu_rate, 'steering': node.steering_rate, 'speed': node.speed_rate}
        statuses = []
        for name in _TOPIC_INPUTS:
            summaries = [self._frequency[name].run(now, *rates[name])]
            if name in self._stamped:
                summaries.append(self._stamps[name].run(*node.stamp_delay))
            statuses.append(topic_status(self._topics[name], summaries,
                                         node_name=self.get_name(),
                                         hardware_id=self._hardware_id))
        return statuses

    def _publish_markers(self) -> None:
        """Publish ``slosh/markers`` if anyone subscribes (RViz).

        A ``MarkerArray`` takes ~1.5 ms of CPU to build and publish here: without a reader
        that is only a stall of the IMU stream at ``node.marker_rate`` (10 Hz by default).
        The topic is volatile with depth 1, so a late subscriber misses nothing by it.
        """
        if self._pub_markers.get_subscription_count() == 0:
            return
        out = self._last_output
        stamp = (self.get_clock().now().to_msg() if out is None
                 else conv.seconds_to_time(max(out.stamp, 0.0)))
        self._pub_markers.publish(self._drawing.markers(out, stamp))

    # -- parameters -------------------------------------------------------------------------
    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        """Accept a change only if the whole merged set builds a configuration."""
        try:
            merged, config, changed = apply_changes(self._values, params, where=self._where)
        except (TankSloshError, ValueError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self._accepted = (merged, config, changed)
        return SetParametersResult(successful=True)

    def _on_parameters_set(self, params: list[Parameter]) -> None:
        """Apply an accepted change (after rclpy stored it)."""
        accepted, self._accepted = self._accepted, None
        if accepted is None:
            return
        merged, config, changed = accepted
        if not changed:
            return
        self._values, self._config = merged, config
        self._hardware_id = config.hardware_id
        self._steering_ratio = float(config.params['steering.ratio'])
        self._joint_name = str(config.params['steering.joint_name'])
        log = self._loggers['parameters']
        if any(n.startswith('node.') for n in changed):
            self._make_timers()
        fill_changed = 'tank.fill' in changed
        rebuild = {n for n in changed if n.startswith(_REBUILD_PREFIXES)} - {'tank.fill'}
        if rebuild:
            if fill_changed or len(merged['tank.fill']) != len(self._target_fills):
                self._target_fills = list(merged['tank.fill'])  # newer than any fill_level
                self._latest['fill'] = (self._stamp_now(), list(merged['tank.fill']))
            log.info(f'rebuilding the estimator in the background for '
                     f'{", ".join(sorted(rebuild))}')
            self._start_rebuild()
        elif fill_changed:
            self._guard('fill', self._request_fills)(self._stamp_now(),
                                                     list(merged['tank.fill']),
                                                     'parameter tank.fill')

    def _start_rebuild(self) -> None:
        """Build an estimator for the current parameters and target fills in the worker.

        IMU processing goes on with the old estimator; ``_swap_if_ready`` swaps the new one
        in.  A newer request supersedes one still waiting or building (``Rebuilder``).
        """
        values = {**self._values, 'tank.fill': list(self._target_fills)}
        self._rebuilder.request(config_from_parameters(values, self._where))
        self._rebuild_state = 'building'

    def _swap_if_ready(self) -> None:
        """In the executor thread, just before an IMU sample: swap a rebuilt estimator in."""
        built = self._rebuilder.take()
        if built is None:
            return
        self._rebuild_seconds = built.seconds
        if built.result is None:
            self._rebuild_state = f'failed: {built.error}'
            self._loggers['parameters'].error(f'estimator rebuild failed, keeping the old '
                                              f'one: {built.error}')
            return
        estimator, drawing = built.result
        for key, update in (('steering', estimator.update_steering),
                            ('speed', estimator.update_speed),
                            ('fill', estimator.update_fill)):
            if key in self._latest:
                update(*self._latest[key])
        self._estimator, self._drawing = estimator, drawing
        self._hardware_id = built.config.hardware_id
        self._rebuilds += 1
        self._rebuild_state = 'idle'
        self._loggers['parameters'].info(f'estimator rebuilt in {built.seconds:.2f} s '
                                         f'and swapped in')

    # -- for tests and tools ----------------------------------------------------------------
    @property
    def config(self) -> Config:
        """The configuration the parameters currently describe."""
        return self._config

    @property
    def counters(self) -> Mapping[str, InputCounters]:
        """The node's per-input counters (imu, steering, speed, fill)."""
        return self._counters

    @property
    def builds(self) -> int:
        """Estimator builds started in the worker (a superseded request is never built)."""
        return self._rebuilder.builds

    @property
    def rebuild_state(self) -> str:
        """'idle', 'building' or 'failed: ...' (the newest parameter-driven rebuild)."""
        return self._rebuild_state


class MonitorNode(Monitor, Node):
    """The node ``tank_slosh_monitor``: IMU, steering, speed, fill in; slosh and rollover out.

    Configured and active from its constructor (``LifecycleMonitorNode``: the managed one).

    Args:
        where: What the parameters came from, for configuration error messages.
        node_options: ``rclpy.node.Node``'s keywords (``context``, ``cli_args``,
            ``namespace``, ``parameter_overrides``, ``use_global_arguments``, ...).
        warm_up: Run a throwaway estimator through ``WARM_UP_SECONDS`` of a synthetic turn
            before subscribing, so that numba compiles (or loads from its cache) every kernel
            now rather than stalling the first IMU sample and the first prediction (seconds
            when the cache is cold or not writable, e.g. in a read-only install).

    Raises:
        ConfigError: If the parameters do not make a valid configuration (the node is
            destroyed again before raising).

    """

    def __init__(self, *, where: str | None = None, warm_up: bool = True,
                 **node_options: Any) -> None:
        super().__init__(NODE_NAME, **node_options)
        try:
            self._declare()
            self._configure(where or f'parameters of node {self.get_fully_qualified_name()}',
                            warm_up)
            self._activate()
        except BaseException:
            self.destroy_node()
            raise

