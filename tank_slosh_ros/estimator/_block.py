"""Compiled loop over a block of IMU samples: ``Estimator.update_imu`` without Python per sample.

``imu_block`` runs, sample after sample, exactly the steps that ``Estimator.update_imu`` runs
for an ordinary sample (one that is finite, plausible, no jump, the next on its time line,
through the gravity check, with no orientation glitch that needs a word): the same compiled
``_kernels.imu_step`` and ``_kernels.observer_step``, the prediction's ageing between two
predictions, and ``warning.WarningState.update``'s state machine (``_update_level``, the same
comparisons in the same order).  Every other sample is handed back to Python before anything
is changed (``PYTHON``): a rejection, a new time line, the first sample, a sample at which a
prediction is due or the observer or the prediction restarts, a status tick at which the IMU
may be stale.  A level change (``CHANGED``) and a state gone non-finite (``NON_FINITE``) are
handed back after the sample, for the words of the reason and the restart.  Where CPython and
LLVM might round differently (``math.hypot``), a value within ``_TIE`` of its threshold is
handed back too, so the two paths decide alike.

Array layouts:

- ``sc`` (``SC_SIZE``): the estimator's scalar state, read and written (``SC_*``).
- ``ecfg`` (``EC_SIZE``): the estimator's limits and the observer's state indices (``EC_*``).
- ``wcfg`` (``WC_SIZE``): the warning settings (``WC_*``).
- ``rows`` ``(n, ROW_SIZE)``: per accepted sample the replay table's values (``ROW_*``);
  ``extra`` ``(n, n_groups + 3 n_compartments)``: the LTR per group, the liquid C.G.s and the
  free-surface angles.
"""

from __future__ import annotations

import math

import numba

from tank_slosh_ros import numba_cache
from tank_slosh_ros.estimator._kernels import (
    ACCEPTED,
    AUX_IMU_LATERAL,
    AUX_LATERAL,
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
    SC_LAST_SPEED, SC_LAST_DISAGREES, SC_FIRST_NO_ORIENTATION, SC_FIRST_BAD_ORIENTATION = \
    0, 1, 4, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 23, 24, 25, 26, 27, 28
SC_SIZE = 29
"""``sc``: last accepted stamp (s; NaN none), its specific force in base_link (3, m/s²) and
rate in the IMU frame (3, rad/s), samples refused in a row for a jump, the candidate stamp of
a new time line (s), samples rejected in a row, received and accepted samples, the
``no_orientation`` and ``bad_orientation`` events, the last prediction's peak LTR, TTR (s) and
stamp (s), 1 while IMU-only, 1 while the observer is idle, the warning level, since when (s),
since when the LTR now is at least WARN and ERROR (2, s), the prediction grid's slot (NaN:
none), the block index of the last sample processed here (-1: none), the speed the warning saw
with it (m/s; inf unknown) and 1 if the observer disagreed then, and the block index at which
this loop counted the first ``no_orientation`` and ``bad_orientation`` (inf: none)."""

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


@_jit
def imu_block(coef_lat, par_lat, coef_lon, par_lon, offsets, states, lp, share, half, static,
              cp, inp, st, out, aux, obs_models, obs_index, obs_state, obs_cfg, wc, ec, imu,
              quat, no_quat, python, stamps, speed_stamp, speed_value, speed_rate, steer_stamp,
              steer_value, slot, tick_times, tick_start, sc, start, rows, extra, accepted):
    """Samples ``start, start + 1, ...`` of the block (module docstring); ``(index, code)``.

    Args (beyond ``_kernels.imu_step``'s, which are the estimator's own arrays):
        obs_models: ``(m, k)`` the observer's linear models (``YawObserver.linear``'s packed).
        obs_index: ``(n,)`` each sample's row of ``obs_models`` (-1: too slow or no inputs).
        obs_state, obs_cfg: The observer's state and constants (``observer_step``).
        wc, ec: Module docstring.
        imu: ``(n, 6)`` specific force (m/s²) and rate (rad/s), IMU frame.
        quat: ``(n, 4)`` orientation ``(x, y, z, w)``; ``no_quat``: ``(n,)`` True where
            ``orientation_covariance[0] == -1``.
        python: ``(n,)`` True for a sample only ``update_imu`` can judge (its stamp, frame or
            shape).
        stamps: ``(n,)`` s.
        speed_stamp, speed_value, speed_rate: The speed held at each sample (s, m/s, m/s²).
        steer_stamp, steer_value: The steering held (s, rad).
        slot: ``(n,)`` each stamp's prediction grid slot (``Predictor._grid``).
        tick_times, tick_start: The status ticks checked before sample ``k`` are
            ``tick_times[tick_start[k]:tick_start[k + 1]]`` (s).
        sc: The scalar state (module docstring).
        start: First sample to take.
        rows, extra, accepted: Outputs per sample (module docstring); ``accepted`` True where
            the sample gave an estimate here.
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
        if fresh and (sc[SC_WAS_IMU_ONLY] != 0.0 or slot[k] != sc[SC_SLOT]):
            return k, PYTHON    # a prediction is due, or the prediction restarts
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
