"""The monitor's ``DiagnosticArray`` messages: ``rollover/status`` and ``/diagnostics``.

``diagnostic_msgs/DiagnosticStatus`` levels are OK 0, WARN 1, ERROR 2, STALE 3, the values of
``tank_slosh_ros.estimator.Level``; rclpy holds the level as one ``bytes`` character.  Status
names follow ``diagnostic_updater``'s ``"<node>: <task>"`` form so that an aggregator can
group them:

- ``<node>: rollover risk``: the estimator's level with its reason; key-values LTR, TTR,
  predicted peak LTR, roll, lateral acceleration, the liquid's force and moment, fills.
- ``<node>: input health``: per input (imu, steering, speed, fill) the estimator's status and
  counters plus the node's receive counters, rates and callback errors.
- ``<node>: model health``: the estimator's model status, table rebuilds, exceptions and the
  IMU processing time;
- ``<node>: <topic> topic status``, one per sensor input (imu/data, steering_angle, odom):
  ``diagnostic_updater``'s ``TopicDiagnostic`` (``HeaderlessTopicDiagnostic`` for a
  ``Float64`` steering topic), that is a ``FrequencyStatus`` (no message in the window ERROR,
  a rate outside ``[min, max]`` by more than ``FREQUENCY_TOLERANCE`` WARN) merged with a
  ``TimeStampStatus`` (a receive-time-minus-stamp delay outside the accepted range, or a zero
  stamp, ERROR; no stamped message since the last update WARN), with their key names.
  ``diagnostic_updater`` has no PyPI wheel, so this follows its Python implementation
  (``diagnostic_updater/_update_functions.py``, ros/diagnostics, Jazzy) rather than calling it;
  its clock is the node clock, as the C++ updater's since ros/diagnostics#243.

STALE is left to the aggregator (no status received), as ``diagnostic_updater`` does: an input
that stopped is ERROR in ``input health`` and in its topic status.  ``rollover risk`` keeps the
monitor's own levels, where STALE means "no estimate: inputs missing" (README).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from tank_slosh_ros.estimator import EstimatorOutput, Level

__all__ = [
    'FREQUENCY_TOLERANCE',
    'FREQUENCY_WINDOW',
    'FrequencyStatus',
    'InputCounters',
    'TimeStampStatus',
    'diagnostic_array',
    'input_health_status',
    'level_byte',
    'model_health_status',
    'rollover_status',
    'topic_status',
]

_STATUS_LEVEL = {'ok': Level.OK, 'warn': Level.WARN, 'missing': Level.WARN, 'stale': Level.ERROR,
                 'error': Level.ERROR}
"""Level of an estimator health status (``health()[name]['status']``)."""

_OPTIONAL_INPUTS = frozenset({'fill'})
"""Inputs whose absence is normal: the ``tank.fill`` parameter is the default fill."""


def level_byte(level: int) -> bytes:
    """A level as the one-character ``bytes`` that rclpy's ``DiagnosticStatus.level`` holds."""
    return bytes((int(level),))


def _text(value: Any) -> str:
    """A key-value's value: 6 significant digits (times in s: microseconds), lists with commas."""
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, Level):
        return value.name
    if isinstance(value, float):
        return f'{value:.6f}' if math.isfinite(value) and abs(value) >= 1e5 else f'{value:.6g}'
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return value
    if isinstance(value, Mapping):
        return ', '.join(f'{k}={_text(v)}' for k, v in value.items()) or 'none'
    try:
        return ', '.join(_text(float(v)) for v in value)
    except (TypeError, ValueError):
        return str(value)


def _values(pairs: Iterable[tuple[str, Any]]) -> list[KeyValue]:
    return [KeyValue(key=k, value=_text(v)) for k, v in pairs]


def _status(name: str, level: int, message: str, hardware_id: str,
            pairs: Iterable[tuple[str, Any]]) -> DiagnosticStatus:
    return DiagnosticStatus(level=level_byte(level), name=name, message=message,
                            hardware_id=hardware_id, values=_values(pairs))


@dataclass
class InputCounters:
    """What the node itself counts about one input topic.

    Attributes:
        received: Messages received since start.
        errors: Messages whose callback raised (conversion or estimator), since start.
        rejected: IMU samples the estimator refused (``update_imu`` returned ``None``).
        last_error: Text of the most recent callback error ('' if none).
        window_received: Messages in the current diagnostics window.
        window_errors: Callback errors in the current window.
        window_rejected: Rejected samples in the current window.
        rate: Receive rate over the last closed window, Hz (node clock).
        last_window_errors: Callback errors in the last closed window.
        last_window_rejected: Rejected samples in the last closed window.
        lost: Messages the middleware reported lost in transport (``message_lost`` event;
            an overflowing subscriber queue is not reported by Fast DDS).
        window_lost: Lost messages in the current window.
        last_window_lost: Lost messages in the last closed window.
    """

    received: int = 0
    errors: int = 0
    rejected: int = 0
    last_error: str = ''
    window_received: int = 0
    window_errors: int = 0
    window_rejected: int = 0
    rate: float = math.nan
    last_window_errors: int = 0
    last_window_rejected: int = 0
    lost: int = 0
    window_lost: int = 0
    last_window_lost: int = 0

    def roll_window(self, seconds: float) -> None:
        """Close the current window, ``seconds`` s long (node clock), and start a new one."""
        self.rate = self.window_received / seconds if seconds > 0.0 else math.nan
        self.last_window_errors = self.window_errors
        self.last_window_rejected = self.window_rejected
        self.last_window_lost = self.window_lost
        self.window_received = self.window_errors = self.window_rejected = 0
        self.window_lost = 0


def rollover_status(output: EstimatorOutput | None, *, node_name: str, hardware_id: str,
                    waiting: str = 'no IMU sample yet') -> DiagnosticStatus:
    """``<node>: rollover risk`` from the newest estimator output.

    Args:
        output: Newest output (``None`` before the first accepted IMU sample: STALE).
        node_name: The node's name, the status name's prefix.
        hardware_id: The vehicle/tank identification (the configuration's name).
        waiting: Message while there is no output.

    Returns:
        The status; its key-values are in SI units (ltr 1, ttr s, roll rad, a_y m/s²,
        force N, moment N·m, fills volume fractions).

    """
    name = f'{node_name}: rollover risk'
    if output is None:
        return _status(name, Level.STALE, waiting, hardware_id, [('level', 'STALE')])
    level = Level(output.level)
    message = f'{level.name}: {output.reason}' if output.reason else level.name
    return _status(name, level, message, hardware_id, [
        ('level', level.name),
        ('stamp', output.stamp),
        ('ltr', output.ltr),
        ('ttr', output.ttr),
        ('predicted_peak_ltr', output.predicted_peak_ltr),
        ('roll', output.roll),
        ('lateral_acceleration', output.lateral_acceleration),
        ('imu_only', output.imu_only),
        ('force', output.force),
        ('moment', output.moment),
        ('fills', output.fills),
        ('reason', output.reason),
    ])


def input_health_status(health: Mapping[str, Mapping[str, Any]],
                        counters: Mapping[str, InputCounters], *, node_name: str,
                        hardware_id: str) -> DiagnosticStatus:
    """``<node>: input health`` from the estimator's ``health()`` and the node's counters.

    The level is the worst of the inputs: an estimator status maps ok -> OK, missing -> WARN
    (OK for the optional fill), stale -> STALE, error -> ERROR; callback errors or rejected
    samples in the last closed window make an input at least WARN.

    Args:
        health: ``Estimator.health()``.
        counters: Per input topic name (imu, steering, speed, fill), the node's counters
            with their last window closed.
        node_name: The node's name.
        hardware_id: The vehicle/tank identification.

    Returns:
        The status with ``<input>.<key>`` key-values.

    """
    level, problems, pairs = Level.OK, [], []
    for name in ('imu', 'steering', 'speed', 'fill'):
        h = health.get(name, {})
        status = str(h.get('status', 'missing'))
        lvl = _STATUS_LEVEL.get(status, Level.ERROR)
        if name in _OPTIONAL_INPUTS and status == 'missing':
            lvl = Level.OK
        c = counters.get(name, InputCounters())
        notes = []
        if c.last_window_rejected:
            notes.append(f'{c.last_window_rejected} samples rejected in the last window '
                         f'(last: {h.get("last_error") or "?"})')
        if c.last_window_errors:
            notes.append(f'{c.last_window_errors} bad messages ({c.last_error})')
        if c.last_window_lost:
            notes.append(f'{c.last_window_lost} messages lost in transport in the last window')
        if notes:
            lvl = max(lvl, Level.WARN)
        if lvl != Level.OK:
            text = '; '.join(notes) if status == 'ok' else \
                '; '.join([str(h.get('message') or status), *notes])
            problems.append(f'{name}: {text}')
        level = max(level, lvl)
        pairs.append((f'{name}.status', status))
        pairs.append((f'{name}.message', str(h.get('message', ''))))
        pairs.extend((f'{name}.{k}', v) for k, v in h.items() if k not in ('status', 'message'))
        pairs += [(f'{name}.node_received', c.received), (f'{name}.rate_hz', c.rate),
                  (f'{name}.callback_errors', c.errors),
                  (f'{name}.window_callback_errors', c.last_window_errors),
                  (f'{name}.last_callback_error', c.last_error)]
        if name == 'imu':
            pairs += [('imu.window_rejected', c.last_window_rejected),
                      ('imu.lost_in_transport', c.lost)]
    message = '; '.join(problems) if problems else 'all inputs ok'
    return _status(f'{node_name}: input health', level, message, hardware_id, pairs)


def model_health_status(health: Mapping[str, Mapping[str, Any]], *, node_name: str,
                        hardware_id: str, node_values: Sequence[tuple[str, Any]],
                        node_problem: str = '') -> DiagnosticStatus:
    """``<node>: model health`` from ``health()['model']`` and the node's own figures.

    Args:
        health: ``Estimator.health()``.
        node_name: The node's name.
        hardware_id: The vehicle/tank identification.
        node_values: The node's key-values (rebuild state, processing time in s, ...).
        node_problem: A node-side problem (a failed rebuild, estimator exceptions): at
            least WARN with this message.

    Returns:
        The status.

    """
    h = health.get('model', {})
    status = str(h.get('status', 'error'))
    level = _STATUS_LEVEL.get(status, Level.ERROR)
    message = str(h.get('message') or status)
    if node_problem:
        level = max(level, Level.WARN)
        message = node_problem if status == 'ok' else f'{message}; {node_problem}'
    pairs = [('model.status', status), ('model.message', str(h.get('message', '')))]
    pairs.extend((f'model.{k}', v) for k, v in h.items() if k not in ('status', 'message'))
    pairs.extend(node_values)
    return _status(f'{node_name}: model health', level, message, hardware_id, pairs)


FREQUENCY_WINDOW = 5
"""Updates a ``FrequencyStatus`` counts its events over (``FrequencyStatusParam``'s default
``window_size``): at 1 Hz of ``/diagnostics``, the last 5 s."""
FREQUENCY_TOLERANCE = 0.1
"""Fraction by which a rate may leave ``[min, max]`` before WARN (the default tolerance)."""

Summary = tuple[int, str, list[tuple[str, str]]]
"""``(level, message, key-values)`` of one diagnostic task."""


class FrequencyStatus:
    """Events of one topic over the last ``window`` updates (``diagnostic_updater``'s).

    Args:
        now: Node clock at the start, s.
        window: Updates the rate is taken over.
    """

    def __init__(self, now: float, window: int = FREQUENCY_WINDOW) -> None:
        self.count = 0
        self._times = [now] * window
        self._counts = [0] * window
        self._index = 0

    def tick(self) -> None:
        """One message received."""
        self.count += 1

    def run(self, now: float, low: float, high: float) -> Summary:
        """Close an update at ``now`` (s): the level against ``[low, high]`` Hz.

        ERROR "No events recorded." if no message came within the window; WARN "Frequency
        too low." / "Frequency too high." outside ``[low (1 - tol), high (1 + tol)]``; else OK
        "Desired frequency met".
        """
        i = self._index
        events, window = self.count - self._counts[i], now - self._times[i]
        self._counts[i], self._times[i] = self.count, now
        self._index = (i + 1) % len(self._times)
        freq = events / window if window > 0.0 else math.nan
        if events == 0:
            level, message = Level.ERROR, 'No events recorded.'
        elif freq < low * (1.0 - FREQUENCY_TOLERANCE):
            level, message = Level.WARN, 'Frequency too low.'
        elif freq > high * (1.0 + FREQUENCY_TOLERANCE):
            level, message = Level.WARN, 'Frequency too high.'
        else:
            level, message = Level.OK, 'Desired frequency met'
        pairs = [('Events in window', f'{events:d}'),
                 ('Events since startup', f'{self.count:d}'),
                 ('Duration of window (s)', f'{window:f}'),
                 ('Actual frequency (Hz)', f'{freq:f}')]
        if low == high:
            pairs.append(('Target frequency (Hz)', f'{low:f}'))
        if low > 0.0:
            pairs.append(('Minimum acceptable frequency (Hz)',
                          f'{low * (1.0 - FREQUENCY_TOLERANCE):f}'))
        pairs.append(('Maximum acceptable frequency (Hz)',
                      f'{high * (1.0 + FREQUENCY_TOLERANCE):f}'))
        return level, message, pairs


class TimeStampStatus:
    """Receive time minus header stamp of one topic between updates (``diagnostic_updater``'s).

    Counts, as its namesake, the updates that saw a stamp too late, too early or zero.
    """

    def __init__(self) -> None:
        self._zero_seen = False
        self._deltas: tuple[float, float] | None = None   # (min, max) since the last update, s
        self.late_count = self.early_count = self.zero_count = 0

    def tick(self, stamp: float, now: float) -> None:
        """A message stamped ``stamp`` received at ``now`` (s, node clock; stamp 0: unset)."""
        if stamp == 0.0:
            self._zero_seen = True
            return
        delta = now - stamp
        lo, hi = self._deltas or (delta, delta)
        self._deltas = (min(lo, delta), max(hi, delta))

    def run(self, low: float, high: float) -> Summary:
        """Close an update: its level against the accepted delays ``[low, high]``, s.

        ERROR for a delay outside them or a zero stamp, WARN "No data since last update."
        without a stamped message, else OK.
        """
        level, messages = Level.OK, ['Timestamps are reasonable.']
        lo, hi = self._deltas or (0.0, 0.0)
        if self._deltas is None:
            level, messages = Level.WARN, ['No data since last update.']
        else:
            errors = []
            if lo < low:
                errors.append('Timestamps too far in future seen.')
                self.early_count += 1
            if hi > high:
                errors.append('Timestamps too far in past seen.')
                self.late_count += 1
            if self._zero_seen:
                errors.append('Zero timestamp seen.')
                self.zero_count += 1
            if errors:
                level, messages = Level.ERROR, errors[-1:]
        pairs = [('Earliest timestamp delay:', f'{lo:f}'), ('Latest timestamp delay:', f'{hi:f}'),
                 ('Earliest acceptable timestamp delay:', f'{low:f}'),
                 ('Latest acceptable timestamp delay:', f'{high:f}'),
                 ('Late diagnostic update count:', f'{self.late_count:d}'),
                 ('Early diagnostic update count:', f'{self.early_count:d}'),
                 ('Zero seen diagnostic update count:', f'{self.zero_count:d}')]
        self._zero_seen, self._deltas = False, None
        return level, messages[0], pairs


def topic_status(topic: str, summaries: Sequence[Summary], *, node_name: str,
                 hardware_id: str) -> DiagnosticStatus:
    """``<node>: <topic> topic status``: the tasks' summaries merged.

    As ``diagnostic_updater``'s ``CompositeDiagnosticTask`` merges them: the level is the
    worst; messages of the same kind (all OK, or all above OK) are joined with ``'; '``, and
    a worse level replaces an OK message.
    """
    level, message, pairs = Level.OK, '', []
    for lvl, msg, kv in summaries:
        if (lvl > 0) == (level > 0) and msg:
            message = f'{message}; {msg}' if message else msg
        elif lvl > level:
            message = msg
        level = max(level, lvl)
        pairs.extend(kv)
    return _status(f'{node_name}: {topic} topic status', level, message, hardware_id, pairs)


def diagnostic_array(statuses: Sequence[DiagnosticStatus], stamp: Time) -> DiagnosticArray:
    """A ``DiagnosticArray`` of ``statuses`` stamped ``stamp`` (node clock)."""
    msg = DiagnosticArray(status=list(statuses))
    msg.header.stamp = stamp
    return msg
