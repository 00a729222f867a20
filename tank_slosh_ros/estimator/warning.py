"""Warning levels OK / WARN / ERROR / STALE with thresholds, hysteresis and a minimum hold.

The risk is judged on two numbers: ``|LTR|``, the larger of now and the predicted peak over the
horizon, and the time-to-rollover ``TTR``.  The LTR "now" is the estimate low-passed to the
load transfer's physical bandwidth (``ltr_bandwidth``, 3 Hz: two first-order stages of
``ω_p = 2π f/0.6436``, critically damped, -3 dB at ``f``; the sprung and liquid roll modes of a
tank truck are 0.5-2 Hz, so a real load transfer passes and a 10 ms spike of the accelerometer
is cut to a tenth):

- ERROR ("imminent") when the LTR now reaches ``error_ltr`` or ``TTR <= error_ttr``;
- WARN ("advisory") when ``|LTR|`` (now or the predicted peak) reaches ``warn_ltr`` or
  ``TTR <= warn_ttr``; a predicted peak above ``error_ltr`` without a predicted lift is a WARN:
  the prediction holds the steering of now, which in a lane change is about to be reversed;
- OK otherwise; STALE when the IMU is missing (set from outside, ``stale``).

A higher level is taken once its condition on the LTR now has held for ``min_duration`` s of
stamp time (50 ms: ten samples at 200 Hz, no single bad sample), or at once from a prediction
(which holds until the next one and starts from filtered states).  Below ``min_speed`` (3 m/s,
walking pace to a crawl) a vehicle does not roll over dynamically: the prediction does not count
and the LTR that warns is low-passed to ``static_bandwidth`` (0.2 Hz) instead, which a side
slope or a shifted load passes and the vibration of a slow vehicle's accelerometer does not.
When the yaw-plane observer says that model and sensors disagree (``observer``), the
prediction may raise WARN but not ERROR: an advisory "model disagrees with sensors" rather than
an alarm from a model that does not fit this truck.  A lower one only after the current level
has been held for
``hold_time`` s of stamp time *and* the numbers have left the current level's band by the
hysteresis: ``|LTR|`` below its threshold minus ``hysteresis``, ``TTR`` above its threshold
times ``1 + hysteresis``; so a signal dithering at a threshold does not make the level flicker.

Defaults and why (advisory values for this package, **not validated thresholds**: they have not
been checked against instrumented rollovers and must be tuned per vehicle):

- ``warn_ltr = 0.6``: 40 % of the margin to wheel lift left, about what a driver's reaction
  (~1 s) and the liquid's dynamic overshoot in a lane change (10-30 % over the quasi-static
  load shift, ``physics.slosh``) can use up; LTR as defined by Larish, Piyabongkarn, Tsourapas
  & Rajamani, IEEE T. Veh. Technol. 62(7), 2013.
- ``error_ltr = 0.85``: one group's inner wheels are close to lifting (a tandem lifts first);
  beyond this only braking helps.
- ``warn_ttr = 2.5 s``: driver reaction time for an unexpected warning is 1.5-2.5 s (Green,
  Transp. Human Factors 2(3), 2000), so a warning 2.5 s ahead leaves time to steer out or brake.
- ``error_ttr = 1.0 s``: less than a reaction time: imminent.
- ``hysteresis = 0.05`` (LTR units, and 5 % of the TTR thresholds): above the LTR noise of a
  good IMU (~0.01-0.02 at 0.02 g of accelerometer noise) and small against the band widths.
- ``hold_time = 1.0 s``: a raised level stays visible for at least a second (the slosh period
  is ~2 s, so an oscillating liquid keeps the warning up between its peaks).
"""

from __future__ import annotations

import math

from tank_slosh_ros.config import WarningSettings
from tank_slosh_ros.estimator.types import Level

__all__ = ['WarningState', 'stage_time_constant']


def stage_time_constant(bandwidth: float) -> float:
    """Time constant (s) of each of two equal first-order stages, -3 dB at ``bandwidth`` (Hz).

    ``|H|² = 1/(1 + (ωτ)²)² = 1/2`` at ``ωτ = √(√2 - 1) = 0.6436``.
    """
    return 0.6436 / (2.0 * math.pi * float(bandwidth))


class WarningState:
    """The current level and its bookkeeping.

    Args:
        settings: Thresholds, hysteresis and hold time.
    """

    def __init__(self, settings: WarningSettings) -> None:
        self.s = settings
        self.reset()

    def reset(self) -> None:
        """Back to OK (as if just started)."""
        self.level = Level.OK
        self.since = -math.inf
        self.reason = 'starting'
        self._above = [math.inf, math.inf]

    def classify(self, ltr: float, ttr: float, margin: float = 0.0) -> Level:
        """Level for ``|LTR|`` (the larger of now and predicted) and TTR (s).

        ``margin`` widens every band by the hysteresis (LTR units, TTR fraction).
        """
        s = self.s
        if ltr >= s.error_ltr - margin or ttr <= s.error_ttr * (1.0 + margin):
            return Level.ERROR
        if ltr >= s.warn_ltr - margin or ttr <= s.warn_ttr * (1.0 + margin):
            return Level.WARN
        return Level.OK

    def _levels(self, ltr: float, peak: float, ttr: float, speed: float, static: float,
                disagrees: bool, margin: float = 0.0) -> tuple[Level, Level]:
        """``(from the LTR now, from the prediction)``; ``margin`` widens the bands."""
        s = self.s
        if speed < s.min_speed:
            return self.classify(abs(static), math.inf, margin), Level.OK
        now = self.classify(abs(ltr), math.inf, margin)
        pred = Level.OK if math.isnan(peak) and math.isinf(ttr) else \
            self.classify(0.0 if math.isnan(peak) else peak, ttr, margin)
        if pred == Level.ERROR and not ttr <= s.error_ttr * (1.0 + margin):
            pred = Level.WARN   # a predicted peak alone is advisory: ERROR needs the lift near
        if disagrees:
            pred = min(pred, Level.WARN)
        return now, pred

    def update(self, stamp: float, *, ltr: float, peak_ltr: float, ttr: float,
               speed: float = math.inf, static_ltr: float = 0.0, disagrees: bool = False
               ) -> tuple[Level, bool]:
        """Take new numbers.

        Args:
            stamp: Now, s.
            ltr: LTR now, low-passed (module docstring).
            peak_ltr: Predicted peak ``|LTR|`` (NaN without prediction).
            ttr: Time to rollover, s (``inf`` if none).
            speed: Forward speed, m/s (``inf``: unknown, no speed gate).
            static_ltr: The LTR low-passed to ``static_bandwidth`` (below ``min_speed``).
            disagrees: The observer's model disagrees with the sensors.

        Returns:
            ``(level, changed)``.
        """
        now, pred = self._levels(ltr, peak_ltr, ttr, speed, static_ltr, disagrees)
        # Since when the LTR now has been at least WARN, at least ERROR: it raises the highest
        # level held for min_duration.  A prediction's level holds until the next prediction
        # (0.1 s) anyway, and comes from filtered states: it raises at once.
        for i, lvl in enumerate((Level.WARN, Level.ERROR)):
            if now < lvl:
                self._above[i] = math.inf
            elif math.isinf(self._above[i]):
                self._above[i] = stamp
        held = Level.OK
        for i, lvl in enumerate((Level.WARN, Level.ERROR)):
            if stamp - self._above[i] >= self.s.min_duration:
                held = lvl
        target = max(now, pred)
        old = self.level
        if old == Level.STALE:
            new = target
        elif max(held, pred) > old:
            new = max(held, pred)
        elif target < old and stamp - self.since >= self.s.hold_time:
            new = min(old, max(self._levels(ltr, peak_ltr, ttr, speed, static_ltr, disagrees,
                                            self.s.hysteresis)))
        else:
            new = old
        if new != old:
            self.level, self.since = new, stamp
        self.reason = self.describe(new, abs(ltr), peak_ltr, ttr, speed, static_ltr, disagrees)
        return new, new != old

    def stale(self, stamp: float, reason: str) -> bool:
        """Go STALE (the IMU is missing); True if that is a change."""
        self.reason = reason
        if self.level == Level.STALE:
            return False
        self.level, self.since = Level.STALE, stamp
        return True

    def describe(self, level: Level, ltr: float, peak: float, ttr: float, speed: float,
                 static: float, disagrees: bool) -> str:
        """The reason in words for ``level`` at these numbers (``update``'s arguments).

        Args:
            level: The level.
            ltr: ``|LTR|`` now, low-passed.
            peak: Predicted peak ``|LTR|`` (NaN without prediction).
            ttr: Time to rollover, s (``inf`` if none).
            speed: Forward speed, m/s (``inf``: unknown).
            static: The static LTR.
            disagrees: The observer's model disagrees with the sensors.
        """
        s = self.s
        pred = '' if math.isnan(peak) else f', predicted peak {peak:.2f}'
        ttr_text = 'none' if math.isinf(ttr) else f'{ttr:.2f} s'
        numbers = f'LTR {ltr:.2f}{pred}, TTR {ttr_text}'
        note = '; model disagrees with sensors: prediction advisory only' if disagrees else ''
        if speed < s.min_speed:
            slow = (f'static LTR {abs(static):.2f} at {speed:.1f} m/s (below {s.min_speed:g} '
                    f'm/s: no dynamic rollover)')
            if level == Level.ERROR:
                return f'rollover imminent: {slow}'
            if level == Level.WARN:
                return f'rollover risk: {slow}'
            return f'ok ({slow})'
        if level == Level.ERROR:
            why = (f'TTR <= {s.error_ttr:g} s' if ttr <= s.error_ttr * (1 + s.hysteresis)
                   else f'LTR >= {s.error_ltr:g}')
            return f'rollover imminent: {why} ({numbers}){note}'
        if level == Level.WARN:
            why = (f'TTR <= {s.warn_ttr:g} s' if ttr <= s.warn_ttr * (1 + s.hysteresis)
                   else f'LTR >= {s.warn_ltr:g}' if ltr >= s.warn_ltr - s.hysteresis
                   else f'predicted peak LTR >= {s.warn_ltr:g}')
            return f'rollover risk: {why} ({numbers}){note}'
        return f'ok ({numbers}){note}'
