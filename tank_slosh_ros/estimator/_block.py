"""Compiled loop over a block of IMU samples: ``Estimator.update_imu`` without Python per sample.

``imu_block`` runs, sample after sample, exactly the steps that ``Estimator.update_imu`` runs
for an ordinary sample (one that is finite, plausible, no jump, the next on its time line,
through the gravity check): the same compiled ``_kernels.imu_step`` and
``_kernels.observer_step``; the forward prediction where one is due (``_predict``: the offset
and the steering of ``Estimator._prediction``, then ``Predictor.predict``'s arithmetic around
the same compiled ``_kernels.predict``), else its ageing; and
``warning.WarningState.update``'s state machine (``_update_level``, the same comparisons in the
same order).  Every other sample is handed back to Python before anything is changed
(``PYTHON``): a rejection, a new time line, the first sample, a sample at which the observer or
the prediction restarts, a status tick at which the IMU may be stale, a prediction whose step
was not found or that raised (the sample's state is put back first).  A level change
(``CHANGED``) and a state gone non-finite (``NON_FINITE``) are handed back after the sample,
for the words of the reason and the restart.  Where CPython and LLVM might round differently
(``math.hypot``), a value within ``_TIE`` of its threshold is handed back too, so the two paths
decide alike; Python's ``min`` and ``max`` are mirrored by ``_first_min`` and ``_first_max``
(the first of equals: ``-0.0`` and ``0.0`` stay apart); numba's ``np.interp`` is numpy's
algorithm (the tests hold the two together).

Array layouts:

- ``sc`` (``SC_SIZE``): the estimator's scalar state, read and written (``SC_*``).
- ``ecfg`` (``EC_SIZE``): the estimator's limits and the observer's state indices (``EC_*``).
- ``wcfg`` (``WC_SIZE``): the warning settings (``WC_*``).
- ``pcfg`` (``PC_SIZE``): the prediction's constants (``PC_*``).
- ``rows`` ``(n, ROW_SIZE)``: per accepted sample the replay table's values (``ROW_*``);
  ``extra`` ``(n, n_groups + 3 n_compartments)``: the LTR per group, the liquid C.G.s and the
  free-surface angles.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from tank_slosh_ros import numba_cache
from tank_slosh_ros.estimator._kernels import (
    ACCEPTED,
    AUX_IMU_LATERAL,
    AUX_LATERAL,
    AUX_LATERAL_LP,
    AUX_LTR_LP,
    AUX_LTR_STATIC,
    AUX_ROLL,
    AUX_THETA,
    BAD_ORIENTATION,
    ST_RD,
    ST_W,
    gravity_check,
    imu_step,
    observer_step,
    predict,
    rotate,
)

__all__ = ['imu_block']

numba_cache.seed(__file__)
_jit = numba.njit(cache=True, fastmath=False, nogil=True)
_jit_leaf = numba.njit(cache=True, fastmath=False, nogil=True, _nrt=False)

# Return codes of ``imu_block``: (index, code).
END, PYTHON, CHANGED, NON_FINITE = 0, 1, 2, 3

SC_STAMP, SC_LAST_F, SC_LAST_W, SC_JERKS, SC_CANDIDATE, SC_IN_A_ROW, SC_RECEIVED, \
    SC_ACCEPTED, SC_NO_ORIENTATION, SC_BAD_ORIENTATION, SC_PEAK, SC_TTR, SC_PRED_STAMP, \
    SC_WAS_IMU_ONLY, SC_IDLE, SC_LEVEL, SC_SINCE, SC_ABOVE, SC_SLOT, SC_LAST, \
    SC_LAST_SPEED, SC_LAST_DISAGREES, SC_FIRST_NO_ORIENTATION, SC_FIRST_BAD_ORIENTATION, \
    SC_OFFSET, SC_OFFSET_STAMP, SC_PREDICTIONS, SC_PREDICTED_AT = \
    0, 1, 4, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 23, 24, 25, 26, 27, 28, \
    29, 30, 31, 32
SC_SIZE = 33
"""``sc``: last accepted stamp (s; NaN none), its specific force in base_link (3, m/s²) and
rate in the IMU frame (3, rad/s), samples refused in a row for a jump, the candidate stamp of
a new time line (s), samples rejected in a row, received and accepted samples, the
``no_orientation`` and ``bad_orientation`` events, the last prediction's peak LTR, TTR (s) and
stamp (s), 1 while IMU-only, 1 while the observer is idle, the warning level, since when (s),
since when the LTR now is at least WARN and ERROR (2, s), the prediction grid's slot (NaN:
none), the block index of the last sample processed here (-1: none), the speed the warning saw
with it (m/s; inf unknown) and 1 if the observer disagreed then, and the block index at which
this loop counted the first ``no_orientation`` and ``bad_orientation`` (inf: none); the LTR
offset and its stamp (s), the predictions made, the last one's stamp (s; -inf none)."""

PC_PERIOD, PC_OFFSET_TAU, PC_OFFSET_LIMIT, PC_OFFSET_DEADBAND, PC_LIFT_MARGIN, PC_MIN_SPEED, \
    PC_LTR_GAIN, PC_AXLE_SHARE, PC_HORIZON = range(9)
PC_SIZE = 9
"""``pcfg``: the prediction period (s), the offset's time constant (s), limit and dead band
(LTR), the lift margin (LTR), the least speed that predicts (m/s), ``W / Σ k_t T`` (rad per
unit LTR), the axle's share of the roll rate, the horizon (s)."""

EC_TIMEOUT, EC_RATE_LIMIT, EC_FORCE_LOW, EC_FORCE_HIGH, EC_STEP, EC_JERK, EC_RATE_STEP, \
    EC_ANGULAR_ACCEL, EC_JERKS, EC_MIN_SPEED, EC_INPUT_TIMEOUT, EC_NIS, EC_RESPONSE, \
    EC_I_GAIN, EC_I_RESPONSE, EC_I_NIS = range(16)
EC_SIZE = 16
"""``ecfg``: IMU timeout (s), rate limit (rad/s), specific-force range (2, m/s²), step and jerk
limits (m/s², m/s³), rate step and angular acceleration limits (rad/s, rad/s²), jumps refused
before one is taken, the observer's least speed (m/s), the input timeout (s), the observer's
disagreement NIS and response fraction, and the indices in the observer's state of the learned
gain, the response gain and the low-passed NIS."""

WC_WARN_LTR, WC_ERROR_LTR, WC_WARN_TTR, WC_ERROR_TTR, WC_HYSTERESIS, WC_HOLD, WC_MIN_SPEED, \
    WC_MIN_DURATION = range(8)
WC_SIZE = 8
"""``wcfg``: ``warning.*`` thresholds (LTR, LTR, s, s), hysteresis, hold time (s), least speed
(m/s), minimum duration (s)."""

ROW_LTR, ROW_TTR, ROW_PEAK, ROW_ROLL, ROW_LATERAL, ROW_FORCE, ROW_MOMENT, ROW_LEVEL, \
    ROW_IMU_ONLY, ROW_LTR_LP, ROW_STATIC = 0, 1, 2, 3, 4, 5, 8, 11, 12, 13, 14
ROW_SIZE = 15
"""``rows``: LTR, TTR (s), predicted peak, roll (rad), lateral acceleration (m/s²), force (3, N),
moment (3, N·m), level, 1 if IMU-only (``bag.replay.COLUMNS`` from ``ltr`` on), then the
warning's low-passed LTR and static LTR (the reason's numbers)."""

_TIE = 1e-9
"""Relative distance from a threshold within which a sample goes to Python (module
docstring): far above the last-bit differences of two correct ``hypot``s (1e-16)."""


@_jit_leaf
def _classify(wc, ltr, ttr, margin):
    """``WarningState.classify``: 0 OK, 1 WARN, 2 ERROR."""
    if ltr >= wc[WC_ERROR_LTR] - margin or ttr <= wc[WC_ERROR_TTR] * (1.0 + margin):
        return 2
    if ltr >= wc[WC_WARN_LTR] - margin or ttr <= wc[WC_WARN_TTR] * (1.0 + margin):
        return 1
    return 0


@_jit_leaf
def _levels(wc, ltr, peak, ttr, speed, static, disagrees, margin):
    """``WarningState._levels``: ``(from the LTR now, from the prediction)``."""
    if speed < wc[WC_MIN_SPEED]:
        return _classify(wc, abs(static), math.inf, margin), 0
    now = _classify(wc, abs(ltr), math.inf, margin)
    if math.isnan(peak) and math.isinf(ttr):
        pred = 0
    else:
        pred = _classify(wc, 0.0 if math.isnan(peak) else peak, ttr, margin)
    if pred == 2 and not ttr <= wc[WC_ERROR_TTR] * (1.0 + margin):
        pred = 1
    if disagrees:
        pred = min(pred, 1)
    return now, pred


@_jit_leaf
def _update_level(wc, sc, stamp, ltr, peak, ttr, speed, static, disagrees):
    """``WarningState.update`` on ``sc``'s level, since and above; True if it changed."""
    now, pred = _levels(wc, ltr, peak, ttr, speed, static, disagrees, 0.0)
    for i in range(2):
        if now < i + 1:
            sc[SC_ABOVE + i] = math.inf
        elif math.isinf(sc[SC_ABOVE + i]):
            sc[SC_ABOVE + i] = stamp
    held = 0
    for i in range(2):
        if stamp - sc[SC_ABOVE + i] >= wc[WC_MIN_DURATION]:
            held = i + 1
    target = max(now, pred)
    old = int(sc[SC_LEVEL])
    if old == 3:
        new = target
    elif max(held, pred) > old:
        new = max(held, pred)
    elif target < old and stamp - sc[SC_SINCE] >= wc[WC_HOLD]:
        now_h, pred_h = _levels(wc, ltr, peak, ttr, speed, static, disagrees,
                                wc[WC_HYSTERESIS])
        new = min(old, max(now_h, pred_h))
    else:
        new = old
    if new != old:
        sc[SC_LEVEL] = new
        sc[SC_SINCE] = stamp
        return True
    return False


@_jit_leaf
def _near(value, limit):
    return abs(value - limit) <= _TIE * abs(limit)


@_jit_leaf
def _first_max(a, b):
    """Python's ``max(a, b)``: ``a`` unless ``b`` is greater."""
    return b if b > a else a


@_jit_leaf
def _first_min(a, b):
    """Python's ``min(a, b)``: ``a`` unless ``b`` is smaller."""
    return b if b < a else a


@_jit
def _predict(yp, rp, lq, cf, lat_coord, lon_coord, eq_ay, eq_susp, eq_heave, eq_ltr, pc, ec,
             obs_state, states, sc, stamp, steer, speed, accel, ltr, roll, roll_rate, lateral,
             step, yaw_step):
    """``Estimator._prediction`` where a prediction is due: ``(peak |LTR|, TTR s)``.

    The offset low-passed, the steering at the observer's gain, then ``Predictor.predict``
    (its speed floor, the offset's dead band, the compiled ``_kernels.predict`` and the
    peak's offset); ``sc``'s offset, prediction count and stamps updated.  Raises what
    ``_kernels.predict`` raises.
    """
    dt = stamp - sc[SC_OFFSET_STAMP]
    sc[SC_OFFSET_STAMP] = stamp
    steady = math.copysign(np.interp(abs(lateral), eq_ay, eq_ltr), lateral)
    raw = ltr - steady
    offset = sc[SC_OFFSET]
    if 0.0 < dt <= 2.0 * pc[PC_PERIOD] + ec[EC_TIMEOUT]:
        offset = offset + dt / (pc[PC_OFFSET_TAU] + dt) * (raw - offset)
    else:
        offset = 0.0
    sc[SC_OFFSET] = offset
    g = obs_state[int(ec[EC_I_GAIN])]
    r = obs_state[int(ec[EC_I_RESPONSE])]
    held = steer * (r if abs(r / g - 1.0) > ec[EC_RESPONSE] else g)
    sc[SC_PREDICTED_AT] = stamp
    if speed < pc[PC_MIN_SPEED]:
        peak, ttr = math.nan, math.inf
    else:
        d = math.copysign(
            _first_max(0.0, _first_min(pc[PC_OFFSET_LIMIT], abs(offset))
                       - pc[PC_OFFSET_DEADBAND]), offset)
        towards = d if ltr >= 0.0 else -d
        ttr, peak = predict(yp, rp, lq, cf, obs_state, lat_coord, lon_coord, states, held,
                            accel, speed, pc[PC_LTR_GAIN], ltr - d, roll, roll_rate,
                            pc[PC_AXLE_SHARE], pc[PC_HORIZON], step, yaw_step,
                            _first_max(pc[PC_LIFT_MARGIN], towards), lateral, eq_ay, eq_susp,
                            eq_heave)
        peak = 1.0 if peak >= 1.0 else _first_min(1.0, _first_max(abs(ltr), peak + towards))
    sc[SC_PREDICTIONS] += 1.0
    sc[SC_PEAK], sc[SC_TTR], sc[SC_PRED_STAMP] = peak, ttr, stamp
    return peak, ttr


@_jit
def _save(saved, st, states, obs_state, sc, back):
    """``st``, ``states``, ``obs_state`` and ``sc`` into ``saved`` (``back``: from it)."""
    i = 0
    for a in (st, obs_state, sc):
        for j in range(a.shape[0]):
            if back:
                a[j] = saved[i]
            else:
                saved[i] = a[j]
            i += 1
    for c in range(states.shape[0]):
        for j in range(states.shape[1]):
            if back:
                states[c, j] = saved[i]
            else:
                saved[i] = states[c, j]
            i += 1


@_jit
def imu_block(coef_lat, par_lat, coef_lon, par_lon, offsets, states, lp, share, half, static,
              cp, inp, st, out, aux, obs_models, obs_index, obs_state, obs_cfg, wc, ec, yp, rp,
              lq, cf, lat_coord, lon_coord, eq_ay, eq_susp, eq_heave, eq_ltr, pc, imu, quat,
              no_quat, python, stamps, speed_stamp, speed_value, speed_rate, steer_stamp,
              steer_value, slot, pred_step, pred_yaw_step, tick_times, tick_start, sc, start,
              rows, extra, accepted, saved):
    """Samples ``start, start + 1, ...`` of the block (module docstring); ``(index, code)``.

    Args (beyond ``_kernels.imu_step``'s, which are the estimator's own arrays):
        obs_models: ``(m, k)`` the observer's linear models (``YawObserver.linear``'s packed).
        obs_index: ``(n,)`` each sample's row of ``obs_models`` (-1: too slow or no inputs).
        obs_state, obs_cfg: The observer's state and constants (``observer_step``).
        wc, ec: Module docstring.
        yp, rp, lq, cf, lat_coord, lon_coord: The predictor's model arrays and where each
            slosh angle sits (``_kernels.predict``).
        eq_ay, eq_susp, eq_heave, eq_ltr: Its equilibrium table (``prediction._equilibria``).
        pc: The prediction's constants (module docstring).
        imu: ``(n, 6)`` specific force (m/s²) and rate (rad/s), IMU frame.
        quat: ``(n, 4)`` orientation ``(x, y, z, w)``; ``no_quat``: ``(n,)`` True where
            ``orientation_covariance[0] == -1``.
        python: ``(n,)`` True for a sample only ``update_imu`` can judge (its stamp, frame or
            shape).
        stamps: ``(n,)`` s.
        speed_stamp, speed_value, speed_rate: The speed held at each sample (s, m/s, m/s²).
        steer_stamp, steer_value: The steering held (s, rad).
        slot: ``(n,)`` each stamp's prediction grid slot (``Predictor._grid``).
        pred_step, pred_yaw_step: ``(n,)`` the prediction's RK4 steps at each sample's speed
            (s; NaN where not found: a prediction due there goes to Python).
        tick_times, tick_start: The status ticks checked before sample ``k`` are
            ``tick_times[tick_start[k]:tick_start[k + 1]]`` (s).
        sc: The scalar state (module docstring).
        start: First sample to take.
        rows, extra, accepted: Outputs per sample (module docstring); ``accepted`` True where
            the sample gave an estimate here.
        saved: Scratch of ``st.size + states.size + obs_state.size + sc.size`` floats (a due
            sample's state, put back if its prediction raises).
    """
    n = stamps.shape[0]
    ng = share.shape[0]
    nc = states.shape[0]
    timeout = ec[EC_TIMEOUT]
    for k in range(start, n):
        # the status ticks before the sample: Python's unless the IMU is fresh at each
        last = sc[SC_STAMP]
        for j in range(tick_start[k], tick_start[k + 1]):
            if math.isnan(last) or not tick_times[j] - last <= timeout:
                return k, PYTHON
        if python[k]:
            return k, PYTHON
        stamp = stamps[k]
        ax, ay, az = imu[k, 0], imu[k, 1], imu[k, 2]
        gx, gy, gz = imu[k, 3], imu[k, 4], imu[k, 5]
        if not (math.isfinite(ax) and math.isfinite(ay) and math.isfinite(az)
                and math.isfinite(gx) and math.isfinite(gy) and math.isfinite(gz)):
            return k, PYTHON
        rate = max(abs(gx), abs(gy), abs(gz))
        norm = math.sqrt(ax * ax + ay * ay + az * az)
        if rate > ec[EC_RATE_LIMIT] or not (ec[EC_FORCE_LOW] <= norm <= ec[EC_FORCE_HIGH]):
            return k, PYTHON
        dt = stamp - last
        if not (0.0 < dt <= timeout) or dt > 1.0 or sc[SC_JERKS] >= ec[EC_JERKS]:
            return k, PYTHON
        fbx, fby, _ = rotate(cp, ax, ay, az)
        step = math.hypot(fbx - sc[SC_LAST_F], fby - sc[SC_LAST_F + 1])
        turn = max(abs(gx - sc[SC_LAST_W]), abs(gy - sc[SC_LAST_W + 1]),
                   abs(gz - sc[SC_LAST_W + 2]))
        step_limit = ec[EC_STEP] + ec[EC_JERK] * dt
        if step > step_limit or _near(step, step_limit) \
                or turn > ec[EC_RATE_STEP] + ec[EC_ANGULAR_ACCEL] * dt:
            return k, PYTHON
        speed_ok = abs(stamp - speed_stamp[k]) <= ec[EC_INPUT_TIMEOUT]
        fresh = speed_ok and abs(stamp - steer_stamp[k]) <= ec[EC_INPUT_TIMEOUT]
        speed = speed_value[k] if speed_ok else 0.0
        accel = speed_rate[k] if speed_ok else 0.0
        observe = fresh and speed >= ec[EC_MIN_SPEED]
        due = fresh and slot[k] != sc[SC_SLOT]
        if fresh and sc[SC_WAS_IMU_ONLY] != 0.0:
            return k, PYTHON    # the prediction restarts
        if due and not (math.isfinite(pred_step[k]) and math.isfinite(pred_yaw_step[k])):
            return k, PYTHON
        if not observe and sc[SC_IDLE] == 0.0:
            return k, PYTHON    # the observer restarts
        if observe and obs_index[k] < 0:
            return k, PYTHON
        for i in range(6):
            inp[i] = imu[k, i]
        have_q = not no_quat[k]
        for i in range(4):
            inp[6 + i] = quat[k, i] if have_q else 0.0
        inp[10] = 1.0 if have_q else 0.0
        inp[11], inp[12], inp[13], inp[14], inp[15] = stamp, dt, 0.0, speed, accel
        _, _, _, _, _, _, _, _, ok, was_ok = gravity_check(cp, inp, st)
        if not (ok and was_ok):
            return k, PYTHON
        # -- from here on the sample is this loop's (update_imu's steps in its order) --
        if due:
            _save(saved, st, states, obs_state, sc, False)
        sc[SC_RECEIVED] += 1.0
        flags = imu_step(coef_lat, par_lat, coef_lon, par_lon, offsets, states, lp, share,
                         half, static, cp, inp, st, out, aux)
        if not flags & ACCEPTED:       # cannot happen after gravity_check: said loudly
            raise RuntimeError('imu_block: imu_step refused a sample gravity_check passed')
        if no_quat[k]:
            sc[SC_NO_ORIENTATION] += 1.0
            sc[SC_FIRST_NO_ORIENTATION] = min(sc[SC_FIRST_NO_ORIENTATION], k)
        elif flags & BAD_ORIENTATION:
            sc[SC_BAD_ORIENTATION] += 1.0
            sc[SC_FIRST_BAD_ORIENTATION] = min(sc[SC_FIRST_BAD_ORIENTATION], k)
        sc[SC_CANDIDATE] = math.nan
        sc[SC_JERKS] = 0.0
        sc[SC_LAST_F], sc[SC_LAST_F + 1], sc[SC_LAST_F + 2] = rotate(cp, ax, ay, az)
        sc[SC_LAST_W], sc[SC_LAST_W + 1], sc[SC_LAST_W + 2] = gx, gy, gz
        sc[SC_STAMP] = stamp
        sc[SC_ACCEPTED] += 1.0
        sc[SC_IN_A_ROW] = 0.0
        total = 0.0
        for i in range(out.shape[0]):
            total += out[i]
        if not math.isfinite(total):
            return k, NON_FINITE
        if observe:
            observer_step(obs_models[obs_index[k]], obs_state, obs_cfg, steer_value[k], speed,
                          st[ST_W + 2], aux[AUX_IMU_LATERAL], st[ST_RD + 1], dt)
            sc[SC_IDLE] = 0.0
        # the prediction between two predictions (Estimator._prediction)
        if not fresh:
            sc[SC_WAS_IMU_ONLY] = 1.0
            sc[SC_PEAK], sc[SC_TTR], sc[SC_PRED_STAMP] = math.nan, math.inf, math.nan
            peak, ttr = math.nan, math.inf
        elif due:
            try:
                peak, ttr = _predict(yp, rp, lq, cf, lat_coord, lon_coord, eq_ay, eq_susp,
                                     eq_heave, eq_ltr, pc, ec, obs_state, states, sc, stamp,
                                     steer_value[k], speed, accel, aux[AUX_LTR_LP],
                                     aux[AUX_ROLL], st[ST_W], aux[AUX_LATERAL_LP],
                                     pred_step[k], pred_yaw_step[k])
            except Exception:  # update_imu takes the sample again, and says what failed
                _save(saved, st, states, obs_state, sc, True)
                return k, PYTHON
            sc[SC_SLOT] = slot[k]
        elif math.isnan(sc[SC_PRED_STAMP]):
            peak, ttr = math.nan, math.inf
        else:
            peak = sc[SC_PEAK]
            left = sc[SC_TTR] - (stamp - sc[SC_PRED_STAMP])
            ttr = left if left > 0.0 else 0.0
        disagrees = False
        if fresh:
            g = obs_state[int(ec[EC_I_GAIN])]
            disagrees = obs_state[int(ec[EC_I_NIS])] > ec[EC_NIS] or \
                abs(obs_state[int(ec[EC_I_RESPONSE])] / g - 1.0) > ec[EC_RESPONSE]
        ltr_lp = aux[AUX_LTR_LP]
        seen_speed = speed if speed_ok else math.inf
        changed = _update_level(wc, sc, stamp, ltr_lp, peak, ttr, seen_speed,
                                aux[AUX_LTR_STATIC], disagrees)
        row = rows[k]
        row[ROW_LTR], row[ROW_TTR], row[ROW_PEAK] = out[6], ttr, peak
        row[ROW_ROLL], row[ROW_LATERAL] = aux[AUX_ROLL], aux[AUX_LATERAL]
        for i in range(3):
            row[ROW_FORCE + i] = out[i]
            row[ROW_MOMENT + i] = out[3 + i]
        row[ROW_LEVEL] = sc[SC_LEVEL]
        row[ROW_IMU_ONLY] = 0.0 if fresh else 1.0
        row[ROW_LTR_LP], row[ROW_STATIC] = ltr_lp, aux[AUX_LTR_STATIC]
        for i in range(ng + 2 * nc):
            extra[k, i] = out[7 + i]
        for c in range(nc):
            extra[k, ng + 2 * nc + c] = aux[AUX_THETA + c]
        accepted[k] = True
        sc[SC_LAST] = k
        sc[SC_LAST_SPEED] = seen_speed
        sc[SC_LAST_DISAGREES] = 1.0 if disagrees else 0.0
        if changed:
            return k, CHANGED
    return n, END
