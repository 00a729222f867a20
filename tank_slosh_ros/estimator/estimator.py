"""The estimator: IMU, steering, speed and fill in; liquid wrench, LTR, TTR and warnings out.

One object serves the live node and the bag replay.  It holds no clock of its own: every step is
taken with the IMU samples' header stamps, so identical input sequences give identical outputs.

Per accepted IMU sample (``update_imu``):

1. checks (below), then the IMU's specific force and rate into base_link and the specific force
   moved to the base_link origin (``frames``), with the angular acceleration from the gyro by
   finite differences, low-passed with ``_OMEGA_DOT_TAU`` (the same value drives the liquid,
   the lever arm and the LTR, so that lever-arm terms cancel exactly between the IMU and the
   tank);
2. roll and pitch (``attitude``): the IMU's orientation if it has one, else the complementary
   filter;
3. the liquid's slosh state stepped from the previous stamp (``liquid``) and its wrench;
4. LTR now, per axle group and overall (``ltr``);
5. with fresh steering and speed, every ``1/prediction_rate`` s a forward prediction
   (``prediction``) giving the peak LTR and the TTR (counted down between predictions);
   without them the estimate is IMU-only: no prediction, ``imu_only`` set, said in ``reason``;
6. the warning level (``warning``).

Bad input never raises.  A rejected sample returns ``None`` and is counted by reason in
``health()['imu']['rejected']``: ``bad_stamp`` (not finite or <= 0), ``wrong_frame``,
``malformed`` (wrong lengths), ``non_finite`` (rate or acceleration), ``implausible`` (a rate
over ``_RATE_LIMIT``, a specific force outside ``_FORCE_RANGE``, or a jump from the last
accepted sample beyond ``_STEP_LIMIT``/``_RATE_STEP_LIMIT``, checked before any state is
touched), ``duplicate`` (same stamp), ``backwards`` (older stamp), ``ahead`` (more than
``imu_timeout`` after the last accepted stamp, until a second sample confirms the new time
line), ``gravity`` (the filtered specific force is not along +z of base_link: not REP 145,
or ``imu.rotation`` wrong; health 'error' until it is).  Counted but
handled: ``no_orientation`` (covariance[0] = -1: the filter is used), ``bad_orientation``
(non-finite or zero quaternion: the filter is used), ``gap_reset`` (two consecutive
samples more than ``imu_timeout`` after the last accepted one: the dynamic state restarts from
the second), ``timeline_reset`` (two consecutive samples far behind the last one: a bag
looped; everything restarts).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from tank_slosh_ros.config import Config
from tank_slosh_ros.estimator import _block, _kernels
from tank_slosh_ros.estimator.attitude import YAW_ACCEL_GATE
from tank_slosh_ros.estimator.block import BlockResult, Held, ImuBlock
from tank_slosh_ros.estimator.frames import Mounting
from tank_slosh_ros.estimator.inputs import FillInput, ScalarInput
from tank_slosh_ros.estimator.liquid import LiquidModel
from tank_slosh_ros.estimator.ltr import LoadTransfer
from tank_slosh_ros.estimator.observer import (
    _SPEED_BIN,
    DISAGREE_NIS,
    DISAGREE_RESPONSE,
    MIN_SPEED,
    YawObserver,
)
from tank_slosh_ros.estimator.prediction import _MIN_SPEED as PREDICTION_MIN_SPEED
from tank_slosh_ros.estimator.prediction import OFFSET_DEADBAND, OFFSET_LIMIT, Predictor
from tank_slosh_ros.estimator.types import EstimatorOutput, ImuSample, Level
from tank_slosh_ros.estimator.warning import WarningState, stage_time_constant
from tank_slosh_ros.physics import rollover
from tank_slosh_ros.physics.sections import G0

__all__ = ['Estimator', 'zero_slip_x']

_OMEGA_DOT_TAU = 0.05
"""Low-pass time constant of the angular acceleration from the gyro, s: -3 dB at 3.2 Hz, above
the body's roll and yaw motion (roll modes 0.5-2 Hz).  Differentiated gyro noise grows with the
sample rate; at 200 Hz with 0.002 rad/s of gyro noise this keeps its share of the LTR noise at
0.005 (0.02 s: 0.015), below what 0.05 m/s² of accelerometer noise gives directly."""

_GRAVITY_TAU = 0.5
"""Low-pass time constant of the specific force for the gravity-axis check, s."""

_GRAVITY_BAD = math.radians(60.0)
"""Filtered specific force further than this from +z of base_link: the IMU is mis-mounted or
not REP 145 (a vehicle never sees a sustained 1.7 g sideways)."""

_GRAVITY_GOOD = math.radians(45.0)
"""... and closer than this again: accepted again (hysteresis)."""

_GRAVITY_MAGNITUDE = (0.3 * G0, 3.0 * G0)
"""Filtered specific force magnitude outside this: gravity removed or wrong units."""

_OFFSET_TAU = 2.0
"""Low-pass time constant of the LTR offset between the estimate and the model's steady turn,
s: the liquid's slosh period (2 s), so that a slosh in mid-swing does not pass for an offset."""

_RATE_LIMIT = 5.0
"""Largest plausible body rate on any axis, rad/s: a truck rolls over at 0.5-1 rad/s and cannot
yaw faster than ``μ g / u`` (~1 rad/s at walking pace); automotive gyros read to 5-35 rad/s,
so a larger reading is a glitch (issue 12 item 1: 1e3 rad/s once made every output NaN)."""

_FORCE_RANGE = (0.3 * G0, 5.0 * G0)
"""Plausible magnitude of the specific force, m/s²: a vehicle on the road is never in free fall
(an all-zero sample is a driver dropout: issue 12 item 3), and its sprung body sees at most a
few g in a pothole; larger is a glitch (item 2: 1e4 m/s² once poisoned the gravity check)."""

_ORIENTATION_AGREE = math.radians(45.0)
"""An orientation whose up is further than this from the low-passed specific force is not used
(counted ``bad_orientation``; the filter goes on): a turn at the friction limit tilts the
specific force by ~40°, a glitch by anything (issue 12 item 4: 90° and 180° quaternions for 3
samples gave LTR -1 and 3-4 s of ERROR)."""

_STEP_LIMIT = 5.0
"""m/s² of horizontal specific force a sample may differ from the last accepted one by, plus
``_JERK_LIMIT`` per second between them: a truck's lateral jerk is at most tens of m/s³ and its
vibration a few m/s²; a one-sample spike of 2 g set the liquid sloshing (0.05 of LTR for
seconds), as a real impulse of that size would."""

_JERK_LIMIT = 500.0
"""m/s³ (``_STEP_LIMIT``)."""

_RATE_STEP_LIMIT = 0.1
"""rad/s a sample's rate may differ from the last accepted one's by, plus ``_ANGULAR_ACCEL_LIMIT``
per second between them: a one-sample roll-rate spike of 1 rad/s was 100 rad/s² to the
estimator's ``ω̇`` and 0.9 of LTR through the sprung mass's roll inertia."""

_ANGULAR_ACCEL_LIMIT = 20.0
"""rad/s²: a truck body's roll and yaw accelerations are a few rad/s² even when it tips."""

_JERKS_TO_ACCEPT = 5
"""After this many samples in a row refused for a jump, the next one is taken: the jump was
real (or the mounting changed), and the estimator must not lock itself out."""

_REJECTED_IN_A_ROW = 10
"""Consecutive rejected IMU samples that make the IMU's health 'error'."""

_SELF_CHECK_HOLD = 5.0
"""How long the model's health stays 'error' after its state went non-finite and restarted,
s of stamp time (a ``/diagnostics`` period or more, so that it is seen)."""

_STEER_LIMIT = 1.0
"""Largest plausible road-wheel angle, rad (57°)."""

_SPEED_LIMIT = (-20.0, 70.0)
"""Plausible forward speed, m/s."""


def zero_slip_x(vehicle, on_trailer: bool) -> float:
    """X (m, base_link) of the point without lateral velocity of the IMU's unit.

    The cornering-stiffness weighted mean x of the unit's unsteered axle groups (the semitrailer's
    for an IMU behind the fifth wheel): the kinematic rear axle of a single-track model
    (``attitude`` module docstring).  A unit without unsteered groups: all of its groups.
    """
    groups = [a for a in vehicle.axle_groups if a.on_trailer == on_trailer] \
        if vehicle.trailer is not None else list(vehicle.axle_groups)
    rear = [a for a in groups if not a.steered] or groups
    total = sum(a.cornering_stiffness for a in rear)
    return sum(a.cornering_stiffness * a.x for a in rear) / total


class Estimator:
    """Rollover estimator of one configured vehicle (see the module docstring).

    Args:
        config: Tank, vehicle and the ``imu.*``, ``estimator.*`` and ``warning.*`` settings.

    Raises:
        ConfigError: If the configuration has no vehicle.
    """

    def __init__(self, config: Config) -> None:
        vehicle = config.require_vehicle()
        settings = config.settings
        self.config, self.settings = config, settings
        est = settings.estimator
        self._timeout = est.imu_timeout
        self._deadband = est.fill_deadband
        self._frame = settings.imu.frame_id
        self.mounting = Mounting(settings.imu.rotation, settings.imu.position)
        self.liquid = LiquidModel(config.tank, vehicle)
        self.load = LoadTransfer(vehicle, config.tank, g=G0)
        self.predictor = Predictor(vehicle, config.tank, horizon=est.horizon,
                                   rate=est.prediction_rate)
        self.warning = WarningState(settings.warning)
        self._imu_x = float(settings.imu.position[0])
        self.observer = YawObserver(self.predictor.model, self._imu_x)
        jump = est.imu_timeout
        self.steering = ScalarInput('steering', 'rad', -_STEER_LIMIT, _STEER_LIMIT,
                                    timeout=est.input_timeout, jump=jump)
        self.speed = ScalarInput('speed', 'm/s', *_SPEED_LIMIT, timeout=est.input_timeout,
                                 jump=jump)
        self.fill = FillInput(self.liquid.fills, jump=jump)
        self._received = 0
        self._accepted = 0
        self._rejected_in_a_row = 0
        self._rejected: dict[str, int] = {}
        self._events: dict[str, int] = {}
        self._last_error = ''
        self._predictions = 0
        self._prediction_errors = 0
        self._model_error = ''
        self._non_finite_stamp = -math.inf  # last restart after a non-finite state, s
        self._last_output: EstimatorOutput | None = None
        self._n_groups = len(vehicle.axle_groups)
        n_c = len(config.tank.compartments)
        self._inp = np.zeros(_kernels.IN_SIZE)
        self._st = np.zeros(_kernels.ST_SIZE)
        self._out = np.zeros(7 + self._n_groups + 2 * n_c)
        self._aux = np.zeros(_kernels.AUX_THETA + n_c)
        self._cp = np.zeros(_kernels.CP_SIZE)
        cp = self._cp
        cp[_kernels.CP_ROT:_kernels.CP_ROT + 9] = self.mounting.matrix
        cp[_kernels.CP_POS:_kernels.CP_POS + 3] = self.mounting.position
        cp[_kernels.CP_AXIS + 1] = vehicle.roll_axis_height
        cp[_kernels.CP_TAU_ATT] = est.attitude_time_constant
        cp[_kernels.CP_TAU_WD] = _OMEGA_DOT_TAU
        cp[_kernels.CP_TAU_G] = _GRAVITY_TAU
        cp[_kernels.CP_TIMEOUT] = est.imu_timeout
        cp[_kernels.CP_G_BAD] = _GRAVITY_BAD
        cp[_kernels.CP_G_GOOD] = _GRAVITY_GOOD
        cp[_kernels.CP_G_MIN], cp[_kernels.CP_G_MAX] = _GRAVITY_MAGNITUDE
        cp[_kernels.CP_ZERO] = zero_slip_x(vehicle, self.observer.on_trailer)
        cp[_kernels.CP_GATE] = YAW_ACCEL_GATE
        cp[_kernels.CP_Q_AGREE] = math.cos(_ORIENTATION_AGREE)
        cp[_kernels.CP_TAU_LTR] = stage_time_constant(settings.warning.ltr_bandwidth)
        cp[_kernels.CP_TAU_STATIC] = stage_time_constant(settings.warning.static_bandwidth)
        w = settings.warning
        self._wcfg = np.array([w.warn_ltr, w.error_ltr, w.warn_ttr, w.error_ttr, w.hysteresis,
                               w.hold_time, w.min_speed, w.min_duration], dtype=np.float64)
        """``_block``'s ``wcfg``."""
        n = self.observer.n
        o = n + n * n + n   # observer_views: w, P, w_open, then innov (4), gain, response, stats
        self._ecfg = np.array([est.imu_timeout, _RATE_LIMIT, *_FORCE_RANGE, _STEP_LIMIT,
                               _JERK_LIMIT, _RATE_STEP_LIMIT, _ANGULAR_ACCEL_LIMIT,
                               _JERKS_TO_ACCEPT, MIN_SPEED, est.input_timeout, DISAGREE_NIS,
                               DISAGREE_RESPONSE, o + 4 + 3, o + 9 + 3, o + 14],
                              dtype=np.float64)
        """``_block``'s ``ecfg``."""
        self._use_liquid()
        self.reset()

    def _use_liquid(self) -> None:
        """The kernels' arguments for the current liquid and load models (after a fill change)."""
        self._kargs = (*self.liquid.kernel_args, *self.load.kernel_args, self._cp, self._inp,
                       self._st, self._out, self._aux)
        self._cp[_kernels.CP_AXIS] = self.load.mass_centre_x
        self._cp[_kernels.CP_H_MAX] = self.liquid.h_max

    # -- state ----------------------------------------------------------------------------------
    def reset(self) -> None:
        """Forget the dynamic state and the time line (counters and fills stay)."""
        self._stamp = math.nan  # last accepted IMU stamp
        self._last_f = (0.0, 0.0, 0.0)  # its specific force, base_link axes, m/s²
        self._last_w = (0.0, 0.0, 0.0)  # its rate, IMU axes, rad/s
        self._jerks = 0  # samples refused in a row for a jump of the specific force
        self._candidate = math.nan  # first stamp of a possible new time line
        st = self._st
        st[:] = 0.0
        st[_kernels.ST_GRAV + 2] = st[_kernels.ST_F + 2] = G0
        st[_kernels.ST_GRAV_T] = math.nan
        st[_kernels.ST_GRAV_OK] = 1.0
        self._gravity_message = ''
        self._peak = math.nan
        self._ttr = math.inf
        self._pred_stamp = math.nan
        self._offset, self._offset_stamp = 0.0, math.nan
        self._was_imu_only = True
        self.predictor.reset()
        self.observer.reset()
        self.warning.reset()
        # steering and speed keep their values: their stamps decide whether they are fresh on
        # the new time line, and their holders follow a time line of their own

    # -- inputs ---------------------------------------------------------------------------------
    def update_steering(self, stamp: float, road_wheel_angle: float) -> None:
        """Road-wheel angle (rad, +left) at ``stamp`` (s); invalid values are counted."""
        self.steering.update(stamp, road_wheel_angle)

    def update_speed(self, stamp: float, speed: float) -> None:
        """Forward speed (m/s) at ``stamp`` (s); invalid values are counted."""
        self.speed.update(stamp, speed)

    def update_fill(self, stamp: float, fills: Sequence[float]) -> None:
        """Volume fraction per compartment at ``stamp`` (s).

        The liquid model changes when some compartment moves by more than
        ``estimator.fill_deadband`` (building a new fill's model takes 0.1-0.5 s once).
        """
        if not self.fill.update(stamp, fills):
            return
        new = self.fill.value
        if max(abs(a - b) for a, b in zip(new, self.liquid.fills, strict=True)) \
                <= self._deadband:
            return
        tank = self.liquid.with_fills(new)
        self.liquid.set_tank(tank)
        self.load.set_tank(tank)
        self.predictor.set_tank(tank)
        self.observer = YawObserver(self.predictor.model, self._imu_x, gain=self.observer.gain)
        self._use_liquid()

    # -- IMU ------------------------------------------------------------------------------------
    def _reject(self, reason: str, message: str) -> None:
        self._rejected[reason] = self._rejected.get(reason, 0) + 1
        self._last_error = message
        self._rejected_in_a_row += 1

    def _event(self, name: str) -> None:
        self._events[name] = self._events.get(name, 0) + 1

    def _check_time(self, stamp: float) -> str:
        """'first', 'timeline', 'next' or a rejection reason, for a finite stamp > 0.

        A stamp more than ``imu_timeout`` away from the last accepted one, ahead or behind,
        is taken only once a second sample follows it within ``imu_timeout`` (a new time
        line: the IMU came back after a gap, or a bag looped); until then it is refused
        (``ahead``, ``backwards``), so one wild stamp neither restarts the state nor makes
        the valid samples after it look old.
        """
        last = self._stamp
        if math.isnan(last):
            return 'first'
        dt = stamp - last
        if dt == 0.0:
            return 'duplicate'
        if abs(dt) > self._timeout:
            cand = self._candidate
            if not math.isnan(cand) and 0.0 < stamp - cand <= self._timeout:
                self._candidate = math.nan
                self._event('gap_reset' if dt > 0.0 else 'timeline_reset')
                return 'first' if dt > 0.0 else 'timeline'
            self._candidate = stamp
            return 'ahead' if dt > 0.0 else 'backwards'
        return 'backwards' if dt < 0.0 else 'next'

    def update_imu(self, sample: ImuSample, *,
                   present: Callable[[Sequence[float], float], None] | None = None
                   ) -> EstimatorOutput | None:
        """Take one IMU sample; the new estimate, or ``None`` if the sample was rejected.

        Args:
            sample: The IMU measurement.
            present: Called as ``present(wrench, ltr)`` once the present estimate is known,
                before the yaw observer, the forward prediction and the warning run:
                ``wrench`` the liquid's ``(X, Y, Z, K, M, N)`` (N, N·m, base_link axes, as
                ``EstimatorOutput.force`` and ``moment``), ``ltr`` as
                ``EstimatorOutput.ltr``.  The node publishes the wrench and LTR from it, so
                that a prediction (~0.3 ms, at 10 Hz) does not delay them.  Not called for a
                rejected sample; what it raises propagates.
        """
        return self._update_imu(sample, self.held_inputs(), present)

    def _update_imu(self, sample: ImuSample, held: Held,
                    present: Callable[[Sequence[float], float], None] | None
                    ) -> EstimatorOutput | None:
        """``update_imu`` with the steering and speed ``held`` (``held_inputs``).

        It reads no other steering or speed: ``update_imu_block`` runs it with each sample's
        own (``_python_sample``), and leaves the estimator's holders alone.
        """
        self._received += 1
        stamp = sample.stamp
        if not (type(stamp) is float and 0.0 < stamp < math.inf) and (
                isinstance(stamp, bool) or not isinstance(stamp, (int, float))
                or not math.isfinite(stamp) or stamp <= 0.0):
            self._reject('bad_stamp', f'IMU stamp {stamp!r} is not a time > 0 s')
            return None
        if self._frame and sample.frame_id != self._frame:
            self._reject('wrong_frame', f'IMU frame_id {sample.frame_id!r} is not imu.frame_id '
                                        f'{self._frame!r}')
            return None
        try:
            ax, ay, az = map(float, sample.linear_acceleration)
            gx, gy, gz = map(float, sample.angular_velocity)
            cov0 = float(sample.orientation_covariance[0])
        except (TypeError, ValueError, IndexError):
            self._reject('malformed', 'IMU sample: linear_acceleration and angular_velocity '
                                      'need 3 numbers, orientation_covariance 9')
            return None
        # (A finite sum means all finite; an infinite one may still be an overflow.)
        if not math.isfinite(ax + ay + az + gx + gy + gz) and not (
                math.isfinite(ax) and math.isfinite(ay) and math.isfinite(az)
                and math.isfinite(gx) and math.isfinite(gy) and math.isfinite(gz)):
            self._reject('non_finite', 'IMU sample with non-finite angular_velocity or '
                                       'linear_acceleration')
            return None
        # Plausibility before state: nothing the sensor can show on a truck's body, and a
        # dropout's zeros, are refused before any filter sees them.
        rate = max(abs(gx), abs(gy), abs(gz))
        norm = math.sqrt(ax * ax + ay * ay + az * az)
        if rate > _RATE_LIMIT or not (_FORCE_RANGE[0] <= norm <= _FORCE_RANGE[1]):
            self._reject('implausible', f'IMU sample implausible for a vehicle body: rate '
                                        f'{rate:.3g} rad/s (limit {_RATE_LIMIT:g}), specific '
                                        f'force {norm:.3g} m/s² (range {_FORCE_RANGE[0]:g}-'
                                        f'{_FORCE_RANGE[1]:g})')
            return None
        dt = stamp - self._stamp     # NaN before the first sample
        f_b = self.mounting.rotate((ax, ay, az))
        if 0.0 < dt <= self._timeout and self._jerks < _JERKS_TO_ACCEPT:
            step = math.hypot(f_b[0] - self._last_f[0], f_b[1] - self._last_f[1])
            lw = self._last_w
            turn = max(abs(gx - lw[0]), abs(gy - lw[1]), abs(gz - lw[2]))
            if step > _STEP_LIMIT + _JERK_LIMIT * dt:
                why = f'its horizontal specific force jumped {step:.3g} m/s²'
            elif turn > _RATE_STEP_LIMIT + _ANGULAR_ACCEL_LIMIT * dt:
                why = f'its rate jumped {turn:.3g} rad/s'
            else:
                why = ''
            if why:
                self._jerks += 1
                self._reject('implausible', f'IMU sample implausible for a vehicle body: {why} '
                                            f'in {dt * 1e3:.3g} ms')
                return None
        when = 'next' if 0.0 < dt <= self._timeout else self._check_time(stamp)
        if when in ('duplicate', 'backwards', 'ahead'):
            self._reject(when, f'IMU stamp {stamp:.6f} s is {when} (last {self._stamp:.6f} s)')
            return None
        if when == 'timeline':
            self.reset()
            when = 'first'
        first = when == 'first'
        if first:
            dt = 0.0
        quat = (0.0, 0.0, 0.0, 0.0, 0.0)   # x, y, z, w and "use it"
        unreadable = False
        if cov0 != -1.0:
            try:
                qx, qy, qz, qw = map(float, sample.orientation)
                quat = (qx, qy, qz, qw, 1.0)
            except (TypeError, ValueError):
                unreadable = True
        speed_ok = self.speed.fresh(stamp, held[0])
        fresh = speed_ok and self.steering.fresh(stamp, held[3])
        speed = held[1] if speed_ok else 0.0
        accel = held[2] if speed_ok else 0.0
        self._inp[:] = (ax, ay, az, gx, gy, gz, *quat, stamp, dt, float(first), speed, accel)
        # Steps 1-4 of the module docstring in one compiled call (_kernels.imu_step).
        flags = _kernels.imu_step(*self._kargs)
        aux = self._aux.tolist()
        if not flags & _kernels.ACCEPTED:
            norm, angle = aux[_kernels.AUX_G_NORM], aux[_kernels.AUX_G_ANGLE]
            self._gravity_message = (
                f'specific force {norm:.2f} m/s² at {math.degrees(angle):.0f}° from +z of '
                f'base_link: expected +9.8 m/s² up at rest (REP 145); '
                + self.mounting.diagnose(self._st[_kernels.ST_GRAV:_kernels.ST_GRAV + 3]))
            self._reject('gravity', self._gravity_message)
            self._stamp = math.nan  # restart cleanly once it is right again
            return None
        if flags & _kernels.GRAVITY_RECOVERED:
            self._event('gravity_recovered')
        if cov0 == -1.0:
            self._event('no_orientation')
        elif unreadable or flags & _kernels.BAD_ORIENTATION:
            self._event('bad_orientation')
        self._candidate = math.nan
        self._jerks = 0
        self._last_f = f_b
        self._last_w = (gx, gy, gz)
        if first and self._accepted:
            self.predictor.reset()
        self._stamp = stamp
        self._accepted += 1
        self._rejected_in_a_row = 0
        vals = self._out.tolist()
        if not math.isfinite(sum(vals)):
            self._non_finite(stamp)
            return None
        ng = self._n_groups
        ltr = vals[6]
        if present is not None:
            present(vals[0:6], ltr)
        roll = aux[_kernels.AUX_ROLL]
        cg = vals[7 + ng:]
        st = self._st
        if fresh and speed >= MIN_SPEED:
            self.observer.update(dt, steer=held[4], speed=speed,
                                 yaw_rate=float(st[_kernels.ST_W + 2]),
                                 lateral=aux[_kernels.AUX_IMU_LATERAL],
                                 yaw_accel=float(st[_kernels.ST_RD + 1]))
        elif not self.observer.idle:
            self.observer.reset()
        ltr_smooth = aux[_kernels.AUX_LTR_LP]
        lateral = aux[_kernels.AUX_LATERAL_LP]
        peak, ttr = self._prediction(stamp, fresh, speed, accel, held[4], ltr_smooth, roll,
                                     float(st[_kernels.ST_W]), lateral)
        level, changed = self.warning.update(
            stamp, ltr=ltr_smooth, peak_ltr=peak, ttr=ttr,
            speed=speed if speed_ok else math.inf,
            static_ltr=aux[_kernels.AUX_LTR_STATIC],
            disagrees=fresh and self.observer.disagrees)
        reason = self.warning.reason
        if not fresh:
            reason += '; IMU only: ' + self._missing(stamp, held) + ', no prediction'
        out = EstimatorOutput(
            stamp=float(stamp), force=tuple(vals[0:3]), moment=tuple(vals[3:6]), ltr=ltr,
            ttr=ttr, predicted_peak_ltr=peak, roll=roll,
            lateral_acceleration=aux[_kernels.AUX_LATERAL], level=level, level_changed=changed,
            reason=reason, imu_only=not fresh, fills=self.liquid.fills,
            liquid_cg=tuple(zip(cg[0::2], cg[1::2], strict=True)),
            free_surface_angle=tuple(aux[_kernels.AUX_THETA:]),
            ltr_groups=tuple(vals[7:7 + ng]))
        self._last_output = out
        return out

    def _non_finite(self, stamp: float) -> None:
        """A guard at the output: a state that went non-finite restarts from the next sample."""
        self._event('non_finite_state')
        self._non_finite_stamp = stamp
        self._reject('non_finite_state', f'estimator state not finite at {stamp:.6f} s: '
                                         f'restarted')
        self.reset()

    def _missing(self, stamp: float, held: Held | None = None) -> str:
        """Which of steering and speed are not fresh at ``stamp`` (s), in words.

        As held now, or as in ``held`` (``held_inputs``): e.g. ``'no steering and no speed'``.
        """
        at = (None, None) if held is None else (held[3], held[0])
        gone = [h.name for h, then in zip((self.steering, self.speed), at, strict=True)
                if not h.fresh(stamp, then)]
        return ' and '.join(f'no {name}' for name in gone)

    # -- a block of IMU samples (replay) --------------------------------------------------------
    def held_inputs(self) -> Held:
        """The speed and steering held now (``block.Held``), for ``block.ImuBlock.add``."""
        return (*self.speed.snapshot(), *self.steering.snapshot())

    def update_imu_block(self, block: ImuBlock) -> BlockResult:
        """``check_stale`` at each tick and ``update_imu`` at each sample of ``block``, in order.

        The same outputs and the same state after it as those calls, sample by sample, with
        the steering and speed each sample was added with (``block`` module docstring).  The
        estimator's own steering and speed are neither read nor written (``_update_imu``).

        Args:
            block: The samples, their held inputs and ticks.

        Returns:
            The estimates as rows, the level changes and the last estimate.
        """
        n = len(block)
        ng, nc = self._n_groups, len(self.liquid.fills)
        rows = np.full((n, _block.ROW_SIZE), math.nan)
        extra = np.zeros((n, ng + 3 * nc))
        accepted = np.zeros(n, dtype=np.bool_)
        changes: list[tuple[int, EstimatorOutput]] = []
        arrays = self._block_arrays(block)
        sc = np.zeros(_block.SC_SIZE)
        saved = np.zeros(self._st.size + self.liquid.states.size + self.observer.state.size
                         + _block.SC_SIZE)
        k = 0
        while k < n:
            if arrays is not None:
                self._to_block(sc)
                k, code = _block.imu_block(*self._kargs, *arrays, sc, k, rows, extra, accepted,
                                           saved)
                self._from_block(sc)
                last = int(sc[_block.SC_LAST])
                if last >= 0:
                    self._last_output = self._block_output(
                        block, rows, extra, last, sc, changed=code == _block.CHANGED)
                if code == _block.END:
                    break
                if code == _block.CHANGED:
                    changes.append((k, self._last_output))
                    k += 1
                    continue
                if code == _block.NON_FINITE:
                    self._non_finite(block.samples[k].stamp)
                    k += 1
                    continue
            self._python_sample(block, k, rows, accepted, changes)
            k += 1
        return BlockResult(rows=rows[:, :_block.ROW_IMU_ONLY + 1], accepted=accepted,
                           fills=self.liquid.fills, changes=changes, last=self._last_output)

    def _python_sample(self, block: ImuBlock, k: int, rows: np.ndarray, accepted: np.ndarray,
                       changes: list[tuple[int, EstimatorOutput]]) -> None:
        """Sample ``k`` of ``block`` and its ticks through ``check_stale`` and ``update_imu``."""
        for now in block.ticks(k):
            stale = self.check_stale(now)
            if stale is not None:
                changes.append((k, stale))
        out = self._update_imu(block.samples[k], block.held[k], None)
        if out is None:
            return
        rows[k, :_block.ROW_IMU_ONLY + 1] = (
            out.ltr, out.ttr, out.predicted_peak_ltr, out.roll, out.lateral_acceleration,
            *out.force, *out.moment, int(out.level), float(out.imu_only))
        accepted[k] = True
        if out.level_changed:
            changes.append((k, out))

    def _block_arrays(self, block: ImuBlock) -> tuple | None:
        """``_block.imu_block``'s arguments after the estimator's arrays and before ``sc``.

        ``None`` if the samples do not pack into arrays (fields of the wrong length or not
        numbers): then every sample goes through ``update_imu``, which says what is wrong.
        """
        samples = block.samples
        frame = self._frame
        try:
            imu = np.array([(*s.linear_acceleration, *s.angular_velocity) for s in samples],
                           dtype=np.float64).reshape(len(samples), 6)
            cov0 = np.array([s.orientation_covariance[0] for s in samples], dtype=np.float64)
            no_quat = cov0 == -1.0
            quat = np.zeros((len(samples), 4))
            if not no_quat.all():
                quat[~no_quat] = np.array([s.orientation for s, skip in zip(samples, no_quat,
                                                                               strict=True)
                                           if not skip], dtype=np.float64).reshape(-1, 4)
        except (TypeError, ValueError, IndexError):
            return None
        # what only update_imu judges: a stamp that is not a float > 0, the wrong frame
        python = np.array([not (type(s.stamp) is float and 0.0 < s.stamp < math.inf)
                           or (frame and s.frame_id != frame) for s in samples],
                          dtype=np.bool_).reshape(len(samples))
        stamps = np.array([s.stamp if type(s.stamp) is float else math.nan for s in samples],
                          dtype=np.float64).reshape(len(samples))
        held = np.array(block.held, dtype=np.float64).reshape(len(samples), 6)
        speed_stamp, speed_value, speed_rate = (np.ascontiguousarray(held[:, i])
                                                for i in range(3))
        steer_stamp, steer_value = (np.ascontiguousarray(held[:, i]) for i in (3, 4))
        # the observer's linear model per speed bin (YawObserver.linear's key: round(u/bin))
        timeout = self.speed.timeout
        speed_ok = np.abs(stamps - speed_stamp) <= timeout
        fresh = speed_ok & (np.abs(stamps - steer_stamp) <= self.steering.timeout)
        observe = fresh & (np.where(speed_ok, speed_value, 0.0) >= MIN_SPEED)
        keys = np.rint(np.where(observe, speed_value, 0.0) / _SPEED_BIN)
        obs_index = np.full(len(samples), -1, dtype=np.int64)
        models = [np.zeros(0)]
        if observe.any():
            unique, inverse = np.unique(keys[observe], return_inverse=True)
            models = [self.observer.linear(float(key) * _SPEED_BIN)[5] for key in unique]
            obs_index[observe] = inverse
        pr = self.predictor
        grid = pr._grid
        slot = np.array([grid(t) for t in stamps.tolist()], dtype=np.float64)
        # the prediction's steps where one may be due: fresh, in a new slot (elsewhere NaN,
        # and a prediction due there goes through update_imu)
        steps = np.full((2, len(samples)), math.nan)
        new_slot = fresh & np.r_[True, slot[1:] != slot[:-1]]
        for k in np.flatnonzero(new_slot).tolist():
            speed = float(speed_value[k])
            try:
                steps[:, k] = (pr._step(speed), rollover.prediction_yaw_step(pr.model, speed))
            except (ArithmeticError, ValueError):
                continue
        ob = self.observer
        eq = pr._equilibrium
        return (np.vstack(models), obs_index, ob.state, ob._cfg, self._wcfg, self._ecfg,
                *pr._arrays, pr._lat, pr._lon, eq['a_y'], eq['susp'], eq['z_u'], eq['ltr'],
                self._pcfg(), imu, quat, no_quat, python, stamps, speed_stamp, speed_value,
                speed_rate, steer_stamp, steer_value, slot, steps[0], steps[1],
                np.array(block.tick_times, dtype=np.float64),
                np.array(block.tick_start, dtype=np.int64))

    def _pcfg(self) -> np.ndarray:
        """``_block``'s ``pcfg`` for the current predictor."""
        pr = self.predictor
        return np.array([pr.period, _OFFSET_TAU, OFFSET_LIMIT, OFFSET_DEADBAND,
                         rollover.LIFT_MARGIN, PREDICTION_MIN_SPEED, pr._ltr_gain,
                         pr._axle_share, pr.horizon], dtype=np.float64)

    def _to_block(self, sc: np.ndarray) -> None:
        """The scalar state into ``_block``'s ``sc``."""
        w = self.warning
        slot = self.predictor._slot
        sc[:] = (
            self._stamp, *self._last_f, *self._last_w, self._jerks, self._candidate,
            self._rejected_in_a_row, self._received, self._accepted,
            self._events.get('no_orientation', 0), self._events.get('bad_orientation', 0),
            self._peak, self._ttr, self._pred_stamp, float(self._was_imu_only),
            float(self.observer.idle), int(w.level), w.since, *w._above,
            math.nan if slot is None else slot, -1.0, math.inf, 0.0, math.inf, math.inf,
            self._offset, self._offset_stamp, self._predictions, self.predictor.last)

    def _from_block(self, sc: np.ndarray) -> None:
        """``sc`` back into the scalar state."""
        v = sc.tolist()
        self._stamp = v[_block.SC_STAMP]
        self._last_f = tuple(v[_block.SC_LAST_F:_block.SC_LAST_F + 3])
        self._last_w = tuple(v[_block.SC_LAST_W:_block.SC_LAST_W + 3])
        self._jerks = int(v[_block.SC_JERKS])
        self._candidate = v[_block.SC_CANDIDATE]
        self._rejected_in_a_row = int(v[_block.SC_IN_A_ROW])
        self._received = int(v[_block.SC_RECEIVED])
        self._accepted = int(v[_block.SC_ACCEPTED])
        # counted in the order they first came, as update_imu's dict would have them
        firsts = sorted((v[first], name, v[count]) for name, count, first in (
            ('no_orientation', _block.SC_NO_ORIENTATION, _block.SC_FIRST_NO_ORIENTATION),
            ('bad_orientation', _block.SC_BAD_ORIENTATION, _block.SC_FIRST_BAD_ORIENTATION)))
        for _, name, count in firsts:
            if count:
                self._events[name] = int(count)
        self._peak, self._ttr = v[_block.SC_PEAK], v[_block.SC_TTR]
        self._pred_stamp = v[_block.SC_PRED_STAMP]
        self._was_imu_only = v[_block.SC_WAS_IMU_ONLY] != 0.0
        self.observer.idle = v[_block.SC_IDLE] != 0.0
        w = self.warning
        w.level, w.since = Level(int(v[_block.SC_LEVEL])), v[_block.SC_SINCE]
        w._above = v[_block.SC_ABOVE:_block.SC_ABOVE + 2]
        self._offset, self._offset_stamp = v[_block.SC_OFFSET], v[_block.SC_OFFSET_STAMP]
        predictions = int(v[_block.SC_PREDICTIONS])
        if predictions != self._predictions:
            self._predictions = predictions
            self._model_error = ''
            self.predictor.last = v[_block.SC_PREDICTED_AT]
            self.predictor._slot = v[_block.SC_SLOT]

    def _block_output(self, block: ImuBlock, rows: np.ndarray, extra: np.ndarray, k: int,
                      sc: np.ndarray, *, changed: bool) -> EstimatorOutput:
        """Sample ``k``'s estimate from ``_block``'s rows, as ``update_imu`` makes it."""
        row = rows[k].tolist()
        ext = extra[k].tolist()
        ng, nc = self._n_groups, len(self.liquid.fills)
        stamp = block.samples[k].stamp
        level = Level(int(row[_block.ROW_LEVEL]))
        imu_only = row[_block.ROW_IMU_ONLY] != 0.0
        self.warning.reason = self.warning.describe(
            level, abs(row[_block.ROW_LTR_LP]), row[_block.ROW_PEAK], row[_block.ROW_TTR],
            float(sc[_block.SC_LAST_SPEED]), row[_block.ROW_STATIC],
            sc[_block.SC_LAST_DISAGREES] != 0.0)
        reason = self.warning.reason
        if imu_only:
            reason += '; IMU only: ' + self._missing(stamp, block.held[k]) + ', no prediction'
        cg = ext[ng:ng + 2 * nc]
        return EstimatorOutput(
            stamp=float(stamp), force=tuple(row[_block.ROW_FORCE:_block.ROW_FORCE + 3]),
            moment=tuple(row[_block.ROW_MOMENT:_block.ROW_MOMENT + 3]),
            ltr=row[_block.ROW_LTR], ttr=row[_block.ROW_TTR],
            predicted_peak_ltr=row[_block.ROW_PEAK], roll=row[_block.ROW_ROLL],
            lateral_acceleration=row[_block.ROW_LATERAL], level=level, level_changed=changed,
            reason=reason, imu_only=imu_only, fills=self.liquid.fills,
            liquid_cg=tuple(zip(cg[0::2], cg[1::2], strict=True)),
            free_surface_angle=tuple(ext[ng + 2 * nc:]), ltr_groups=tuple(ext[:ng]))

    def _prediction(self, stamp: float, fresh: bool, speed: float, accel: float,
                    road_wheel_angle: float, ltr: float, roll: float, roll_rate: float,
                    lateral: float) -> tuple[float, float]:
        """``(peak |LTR|, TTR)`` now: a new prediction when due, else the last one aged.

        ``road_wheel_angle`` (rad, +left) is the steering held, before the observer's gain.
        """
        if not fresh:
            self._was_imu_only = True
            self._peak, self._ttr, self._pred_stamp = math.nan, math.inf, math.nan
            return math.nan, math.inf
        if self._was_imu_only:
            self.predictor.reset()
            self._was_imu_only = False
        if self.predictor.due(stamp):
            # the truck's steady LTR less the model's (prediction module docstring), low-passed
            # at the prediction rate (from LTR and lateral acceleration already low-passed to
            # the load transfer's bandwidth)
            dt = stamp - self._offset_stamp
            self._offset_stamp = stamp
            raw = ltr - self.predictor.steady_ltr(lateral)
            self._offset = self._offset + dt / (_OFFSET_TAU + dt) * (raw - self._offset) \
                if 0.0 < dt <= 2.0 * self.predictor.period + self._timeout else 0.0
            steer = road_wheel_angle * self.observer.steering_gain
            try:
                peak, ttr = self.predictor.predict(
                    stamp, steer=steer, speed=speed, accel=accel, ltr=ltr, roll=roll,
                    roll_rate=roll_rate, slosh=self.liquid.states, yaw_state=self.observer.w,
                    lateral=lateral, offset=self._offset)
                self._model_error = ''
            except (ArithmeticError, ValueError, np.linalg.LinAlgError) as exc:
                self._prediction_errors += 1
                self._model_error = f'prediction failed at {stamp:.3f} s: {exc}'
                peak, ttr = math.nan, math.inf
            self._predictions += 1
            self._peak, self._ttr, self._pred_stamp = peak, ttr, stamp
            return peak, ttr
        if math.isnan(self._pred_stamp):
            return math.nan, math.inf
        return self._peak, max(0.0, self._ttr - (stamp - self._pred_stamp))

    # -- staleness and health -------------------------------------------------------------------
    def check_stale(self, now: float) -> EstimatorOutput | None:
        """A STALE output if the IMU has just gone missing at ``now``, else ``None``.

        Missing: no accepted sample for ``estimator.imu_timeout`` s, or none ever; ``now`` is
        in s on the clock of the stamps.

        The STALE output carries the last estimate's numbers (or the vehicle at rest if there
        was none), stamped ``now``; it is not a new estimate.
        """
        if not math.isnan(self._stamp) and now - self._stamp <= self._timeout:
            return None
        if math.isnan(self._stamp) and self._accepted == 0:
            why = 'no IMU data received' if not self._received else \
                f'no usable IMU data: {self._last_error}'
        elif math.isnan(self._stamp):
            why = f'no usable IMU data: {self._last_error}'
        else:
            why = f'no IMU data for {now - self._stamp:.2f} s (timeout {self._timeout:g} s)'
            if self._rejected_in_a_row:
                why += (f'; {self._rejected_in_a_row} samples rejected since, last: '
                        f'{self._last_error}')
        if not self.warning.stale(now, why):
            return None
        last = self._last_output
        n = len(self.liquid.fills)
        return EstimatorOutput(
            stamp=float(now),
            force=last.force if last else (0.0, 0.0, -self.liquid.mass * G0),
            moment=last.moment if last else (0.0, 0.0, 0.0),
            ltr=last.ltr if last else 0.0, ttr=math.inf, predicted_peak_ltr=math.nan,
            roll=last.roll if last else 0.0,
            lateral_acceleration=last.lateral_acceleration if last else 0.0,
            level=Level.STALE, level_changed=True, reason=why, imu_only=True,
            fills=self.liquid.fills,
            liquid_cg=last.liquid_cg if last else self.liquid.centroids(),
            free_surface_angle=last.free_surface_angle if last else (0.0,) * n,
            ltr_groups=last.ltr_groups if last else ())

    def health(self) -> dict[str, dict]:
        """Input and model health at the last IMU stamp.

        Returns:
            ``{'imu', 'steering', 'speed', 'fill', 'model'}``, each ``{'status': 'ok' |
            'stale' | 'missing' | 'error', 'message': str, ...counters}``.
        """
        now = self._stamp if not math.isnan(self._stamp) else (
            self._last_output.stamp if self._last_output else 0.0)
        if self._st[_kernels.ST_GRAV_OK] == 0.0:
            imu = ('error', self._gravity_message)
        elif self._received == 0:
            imu = ('missing', 'no IMU data received')
        elif self._accepted == 0 or math.isnan(self._stamp):
            imu = ('error', f'no usable IMU data: {self._last_error}')
        elif self._rejected_in_a_row >= _REJECTED_IN_A_ROW:
            imu = ('error', f'{self._rejected_in_a_row} samples in a row rejected, last: '
                            f'{self._last_error}')
        elif self.warning.level == Level.STALE:
            imu = ('stale', self.warning.reason)
        else:
            imu = ('ok', f'{self._accepted} of {self._received} samples used')
        out = {'imu': {'status': imu[0], 'message': imu[1], 'received': self._received,
                       'accepted': self._accepted, 'rejected': dict(self._rejected),
                       'events': dict(self._events), 'last_error': self._last_error,
                       'rejected_in_a_row': self._rejected_in_a_row,
                       'last_stamp': self._stamp}}
        out['steering'] = self.steering.health(now)
        out['speed'] = self.speed.health(now)
        out['fill'] = self.fill.health(now)
        fresh = self.steering.fresh(now) and self.speed.fresh(now)
        if self._model_error:
            model = ('error', self._model_error)
        elif now - self._non_finite_stamp <= _SELF_CHECK_HOLD:
            model = ('error', f'estimator state went non-finite at {self._non_finite_stamp:.3f}'
                              f' s and restarted from the next sample')
        elif self._accepted == 0:
            model = ('error' if self._received else 'missing',
                     'no IMU sample accepted: nothing estimated')
        elif not fresh:
            model = ('ok', f'IMU only ({self._missing(now)}): liquid and LTR, no prediction')
        else:
            model = ('ok', f'liquid, LTR and prediction over {self.predictor.horizon:g} s')
        ob = self.observer
        out['model'] = {'status': model[0], 'message': model[1],
                        'liquid_mass': self.liquid.mass, 'fills': list(self.liquid.fills),
                        'predictions': self._predictions,
                        'prediction_errors': self._prediction_errors,
                        'imu_only': not fresh, 'level': int(self.warning.level),
                        'reason': self.warning.reason,
                        'steering_gain': ob.gain.value, 'steering_gain_learned_s': ob.gain.learned,
                        'response_gain': ob.response.value, 'innovation_outliers': ob.outliers,
                        'innovation_nis': ob.nis, 'ltr_offset': self._offset,
                        'innovation_yaw_rate': float(ob.innovation[0]),
                        'innovation_lateral': float(ob.innovation[1]),
                        'disagrees': ob.disagrees}
        if ob.disagrees and model[0] == 'ok':
            out['model']['status'] = 'warn'
            out['model']['message'] = (
                f'model disagrees with sensors (innovation NIS {ob.nis:.1f}, steering response '
                f'{ob.response.value:.2f} against the learned gain {ob.gain.value:.2f}): '
                f'prediction advisory only; ' + model[1])
        return out

