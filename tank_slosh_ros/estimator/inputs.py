"""Steering, speed and fill: the latest valid value of each, its age and its health.

Each holder keeps the newest accepted value with its stamp (s, the message's header stamp or
the node's clock for header-less messages) and counts what it rejected and why.  A value is
*fresh* at the IMU stamp ``now`` when ``|now - stamp| <= timeout``; a value that is not fresh is
missing for the estimator (IMU-only estimate).  A stamp older than the held one is rejected as
out of order, unless it is older by more than ``jump`` s: then the clock has started over (a bag
looped, a simulator restarted) and the holder starts over with it (counted as
``timeline_reset``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

__all__ = ['FillInput', 'ScalarInput']


class _Holder:
    """Shared bookkeeping: counters, last stamp, status."""

    def __init__(self, name: str, timeout: float, jump: float) -> None:
        self.name = name
        self.timeout = float(timeout)
        self.jump = float(jump)
        self.stamp = math.nan
        self.received = 0
        self.accepted = 0
        self.rejected: dict[str, int] = {}
        self.last_error = ''

    def _reject(self, reason: str, message: str) -> bool:
        self.rejected[reason] = self.rejected.get(reason, 0) + 1
        self.last_error = message
        return False

    def _check_stamp(self, stamp: Any) -> bool:
        self.received += 1
        if not isinstance(stamp, (int, float)) or not math.isfinite(stamp) or stamp <= 0.0:
            return self._reject('bad_stamp', f'{self.name}: stamp {stamp!r} is not a time > 0')
        if stamp < self.stamp - self.jump:
            # a new timeline (a bag played again, a restarted clock): start over
            self.rejected['timeline_reset'] = self.rejected.get('timeline_reset', 0) + 1
            self.reset()
        elif stamp < self.stamp:
            return self._reject('backwards', f'{self.name}: stamp {stamp:.6f} s is older than '
                                             f'the last one ({self.stamp:.6f} s)')
        return True

    def fresh(self, now: float, stamp: float | None = None) -> bool:
        """Whether the value is usable at ``now`` (s); ``stamp``: held from then instead (s)."""
        at = self.stamp if stamp is None else stamp
        return abs(now - at) <= self.timeout  # False while stamp is NaN

    def reset(self) -> None:
        """Forget the value's stamp (after a time jump): the counters stay."""
        self.stamp = math.nan

    def health(self, now: float) -> dict:
        """``{'status', 'message', counters...}`` at ``now`` (s)."""
        if math.isnan(self.stamp):
            status = 'error' if self.received and not self.accepted else 'missing'
            message = self.last_error if status == 'error' else f'no {self.name} received'
        elif self.fresh(now):
            status, message = 'ok', f'{self.name} {self.describe()}'
        else:
            status = 'stale'
            message = f'{self.name} is {now - self.stamp:.2f} s old (timeout {self.timeout:g} s)'
        return {'status': status, 'message': message, 'received': self.received,
                'accepted': self.accepted, 'rejected': dict(self.rejected),
                'age': now - self.stamp if not math.isnan(self.stamp) else math.inf}

    def describe(self) -> str:
        """The value in words."""
        raise NotImplementedError


class ScalarInput(_Holder):
    """A scalar input (road-wheel angle in rad, speed in m/s) within ``[low, high]``.

    Args:
        name: For messages.
        unit: For messages.
        low: Smallest valid value.
        high: Largest valid value.
        timeout: Freshness, s.
        jump: Backward stamp jump that starts a new timeline, s.
    """

    def __init__(self, name: str, unit: str, low: float, high: float, *,
                 timeout: float, jump: float) -> None:
        super().__init__(name, timeout, jump)
        self.unit, self.low, self.high = unit, low, high
        self.value = math.nan
        self.rate = 0.0  # low-passed time derivative, unit/s

    def update(self, stamp: float, value: float) -> bool:
        """Take a new value; False (counted) if invalid."""
        if not self._check_stamp(stamp):
            return False
        if isinstance(value, bool) or not isinstance(value, (int, float)) \
                or not math.isfinite(value):
            return self._reject('non_finite', f'{self.name}: {value!r} is not a finite number')
        if not self.low <= value <= self.high:
            return self._reject('out_of_range', f'{self.name} = {value:g} {self.unit} is out '
                                                f'of range [{self.low:g}, {self.high:g}]')
        if not math.isnan(self.stamp) and stamp > self.stamp:
            # derivative by finite differences, low-passed with a 0.5 s time constant
            dt = stamp - self.stamp
            k = dt / (0.5 + dt)
            self.rate += k * ((value - self.value) / dt - self.rate)
        elif math.isnan(self.stamp):
            self.rate = 0.0
        self.stamp, self.value = float(stamp), float(value)
        self.accepted += 1
        return True

    def describe(self) -> str:
        """The value with its unit."""
        return f'{self.value:.4g} {self.unit}'

    def snapshot(self) -> tuple[float, float, float]:
        """``(stamp s, value, rate per s)`` as held now."""
        return self.stamp, self.value, self.rate


class FillInput(_Holder):
    """Volume fraction per compartment, each in [0, 1].

    Args:
        defaults: The fills of the configuration, used until a valid update arrives (a fill
            holds until replaced: it is never stale).
        jump: Backward stamp jump that starts a new timeline, s.
    """

    def __init__(self, defaults: Sequence[float], *, jump: float) -> None:
        super().__init__('fill', math.inf, jump)
        self.defaults = tuple(float(f) for f in defaults)
        self.value = self.defaults

    def update(self, stamp: float, fills: Sequence[float]) -> bool:
        """Take new fills; False (counted) if invalid."""
        if not self._check_stamp(stamp):
            return False
        try:
            vals = tuple(float(f) for f in fills)
        except (TypeError, ValueError):
            return self._reject('not_numbers', f'fill: {fills!r} is not a list of numbers')
        if len(vals) != len(self.defaults):
            return self._reject('wrong_length', f'fill: {len(vals)} values for '
                                                f'{len(self.defaults)} compartments')
        if not all(math.isfinite(f) and 0.0 <= f <= 1.0 for f in vals):
            return self._reject('out_of_range', f'fill: {vals} must be volume fractions in '
                                                f'[0, 1]')
        self.stamp, self.value = float(stamp), vals
        self.accepted += 1
        return True

    def health(self, now: float) -> dict:
        """As ``_Holder.health``; without a topic the configured fills are 'ok'."""
        out = super().health(now)
        if out['status'] != 'error':
            out['status'] = 'ok'
            source = 'topic' if self.accepted else 'configuration'
            out['message'] = f'fill from the {source} {self.describe()}'
        out['fills'] = list(self.value)
        return out

    def describe(self) -> str:
        """The fills in percent."""
        return '[' + ', '.join(f'{100.0 * f:.1f} %' for f in self.value) + ']'
