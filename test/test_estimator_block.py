"""The block estimator against the per-sample one: the same outputs to the last bit.

``Estimator.update_imu_block`` (issue 15) must give exactly what ``check_stale`` at each status
tick and ``update_imu`` at each sample give.  The oracle here is the replay loop as it was
before blocks: one ``update_imu`` per IMU event, ``check_stale`` on the status clock.  Both are
fed the same events and compared by ``repr`` (exact for floats, NaN included) on every table
column, every level change (the whole ``EstimatorOutput``: reasons, liquid C.G.s, free-surface
angles) and the health report.

The drives: a truck our model did not make (rosbags and numpy alone, ``independent_drives``)
hard enough to pass WARN and ERROR, with every kind of bad input the estimator knows spliced
in (rejections of each reason, gaps and ticks that go STALE, a new time line, orientation on
and glitched, gravity on the wrong axis, steering lost and back, a crawl, fill changes); the
same drive clean, where the compiled loop must take almost every sample; random glitches
(hypothesis); samples that do not pack into arrays; and the real ROS 1 recording.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from independent_drives import issue_track, write_drive
from test_bag_helpers import CONFIG, ROS1_BAG

from tank_slosh_ros.bag import replay, topics
from tank_slosh_ros.bag.reader import FILL, IMU, SPEED, STEERING, Event, InputBag
from tank_slosh_ros.bag.typestore import shared_typestore
from tank_slosh_ros.config import load_config
from tank_slosh_ros.estimator import Estimator, Level
from tank_slosh_ros.estimator.block import ImuBlock
from tank_slosh_ros.estimator.inputs import ScalarInput

PERIOD = 0.1
"""The status clock of the replay (``node.status_rate`` 10 Hz), s."""


class _Bag:
    """What ``replay.run_estimator`` reads of an ``InputBag``: these events, in this order."""

    def __init__(self, events: list[Event]) -> None:
        self._events = events
        self.path = Path('drive')
        self.missing: list[str] = []
        self.ros1 = False

    def events(self, copy=None):
        return list(self._events), {'imu': 0, 'steering': 0, 'speed': 0, 'fill': 0}


def _per_sample(config, events, setup=lambda est: None):
    """The oracle: ``update_imu`` per sample, ``check_stale`` at each tick (replay before #15)."""
    est = Estimator(config)
    setup(est)
    rows, stamps, changes = [], [], []
    next_tick = None
    for event in events:
        stamp = event.stamp
        if next_tick is not None and stamp >= next_tick:
            for k in range(min(int((stamp - next_tick) / PERIOD) + 1, replay.MAX_STALE_TICKS)):
                stale = est.check_stale(next_tick + k * PERIOD)
                if stale is not None:
                    changes.append(stale)
        if next_tick is None or stamp >= next_tick:
            next_tick = (math.floor(stamp / PERIOD) + 1) * PERIOD
        if event.kind == IMU:
            out = est.update_imu(event.value)
            if out is not None:
                rows.append((out.ltr, out.ttr, out.predicted_peak_ltr, out.roll,
                             out.lateral_acceleration, *out.force, *out.moment,
                             int(out.level), float(out.imu_only), *out.fills))
                stamps.append(event.stamp_ns)
                if out.level_changed:
                    changes.append(out)
        elif event.kind == STEERING:
            est.update_steering(stamp, event.value)
        elif event.kind == SPEED:
            est.update_speed(stamp, event.value)
        else:
            est.update_fill(stamp, event.value)
    return est, rows, stamps, changes


def _compare(config, events, setup=lambda est: None):
    """Both paths over ``events``; assert they agree; the block's result and level changes.

    ``setup(estimator)`` is applied to both estimators first.
    """
    est, rows, stamps, changes = _per_sample(config, events, setup)
    seen = []
    block_est = Estimator(config)
    setup(block_est)
    result = replay.run_estimator(config, _Bag(events), estimator=block_est,
                                  on_status=lambda out, log, ns: seen.append(out))
    table = result.table
    names = replay.COLUMNS[2:] + tuple(f'fill_{i}' for i in range(len(config.tank.compartments)))
    expected = np.array(rows, dtype=float)
    assert len(table['ltr']) == len(rows)
    for i, name in enumerate(names):
        assert repr(table[name].astype(float).tolist()) == repr(expected[:, i].tolist()), name
    assert result.stamp_ns.tolist() == stamps
    assert repr(seen) == repr(changes)
    assert repr(block_est.health()) == repr(est.health())
    assert repr(block_est._last_output) == repr(est._last_output)
    return result, changes


def _read(path: Path, inputs: topics.InputTopics | None = None) -> list[Event]:
    with InputBag(path, typestore=shared_typestore('ros2_jazzy'),
                  inputs=inputs or topics.InputTopics()) as bag:
        events, _ = bag.events()
    return events


@pytest.fixture(scope='module')
def hard_drive(tmp_path_factory):
    """A kinematic truck on the issue's track, harder: 4 m/s² turn, 5 m/s² lane changes."""
    path = tmp_path_factory.mktemp('block') / 'hard'
    write_drive(path, duration=30.0, profile=lambda t: issue_track(t, turn=4.0, change=5.0))
    return _read(path)


def _imu(events):
    return [i for i, e in enumerate(events) if e.kind == IMU]


def _spliced(events):
    """``events`` with every kind of bad input spliced in (module docstring), in arrival order."""
    out = list(events)
    imu = _imu(out)

    def edit(k, **fields):
        i = imu[k]
        out[i] = out[i]._replace(value=out[i].value._replace(**fields))

    def sample(k):
        return out[imu[k]].value

    a = sample(500).linear_acceleration
    edit(500, linear_acceleration=(a[0], math.nan, a[2]))                    # non_finite
    edit(600, linear_acceleration=(a[0], a[1] + 30.0, a[2]))                 # a jump
    for k in range(700, 707):                                                # taken at last
        edit(k, linear_acceleration=(a[0], a[1] + 30.0, a[2]))
    edit(800, stamp=sample(799).stamp)                                       # duplicate
    edit(900, stamp=sample(899).stamp - 0.05)                                # backwards
    edit(1000, stamp=sample(1000).stamp + 5.0)                               # ahead, once
    edit(1100, frame_id='elsewhere')                                         # wrong_frame
    edit(1150, angular_velocity=(0.0, 0.0, 9.0))                             # implausible
    edit(1160, linear_acceleration=(0.0, 0.0, 0.0))                          # a dropout
    edit(1170, stamp=True)                                                   # bad_stamp
    for k in range(2000, 2400):                                              # orientation on
        edit(k, orientation=(0.0, 0.0, 0.0, 1.0), orientation_covariance=(0.01,) + (0.0,) * 8)
    edit(2100, orientation=(0.7071, 0.0, 0.0, 0.7071))                       # ... glitched
    edit(2200, orientation=(0.0, 0.0, 0.0, 0.0))                             # ... unusable
    for k in range(2600, 2900):                                              # gravity on +y
        f = sample(k).linear_acceleration
        edit(k, linear_acceleration=(f[0], f[2], -f[1]))
    t_lost = (sample(3500).stamp, sample(4000).stamp)                        # steering lost
    slow = (sample(4300).stamp, sample(4500).stamp)                          # a crawl
    drop = set(imu[1500:1800])                                               # a 1.5 s gap
    kept = []
    for i, e in enumerate(out):
        if i in drop or (e.kind == STEERING and t_lost[0] <= e.stamp <= t_lost[1]):
            continue
        if e.kind == SPEED and slow[0] <= e.stamp <= slow[1]:
            e = e._replace(value=0.5)
        kept.append(e)
    fills = [(3100, (0.5, 0.55, 0.6)), (3101, (0.5001, 0.55, 0.6)), (4100, (0.3, 0.3, 0.3))]
    for k, value in fills:                                                   # fill changes
        at = kept.index(out[imu[k]])
        e = kept[at]
        kept.insert(at, Event(e.stamp, FILL, -k, value, e.log_ns, e.stamp_ns))
    # the bag played again from its start 1 s before its end: a new time line
    tail = len(kept) - round(0.2 * len(kept))
    return kept[:tail] + [e._replace(seq=e.seq + 10**6) for e in kept[:len(kept) // 5]]


def test_a_hard_drive_with_every_bad_input_agrees_to_the_bit(hard_drive):
    config = load_config(CONFIG)
    result, changes = _compare(config, _spliced(hard_drive))
    levels = {int(c.level) for c in changes}
    assert levels >= {Level.OK, Level.WARN, Level.ERROR, Level.STALE}, levels
    rejected = result.health['imu']['rejected']
    assert set(rejected) >= {'non_finite', 'implausible', 'duplicate', 'backwards', 'ahead',
                             'wrong_frame', 'bad_stamp', 'gravity'}, rejected
    events = result.health['imu']['events']
    assert set(events) >= {'gap_reset', 'timeline_reset', 'no_orientation', 'bad_orientation',
                           'gravity_recovered'}, events
    assert result.table['imu_only'].any() and not result.table['imu_only'].all()
    assert len(set(result.table['fill_0'].tolist())) == 3


def _watched(writes):
    """``ScalarInput`` that records every attribute written into ``writes``."""
    class Watched(ScalarInput):
        def __setattr__(self, name, value):
            writes.append(name)
            super().__setattr__(name, value)

    return Watched


def test_a_block_neither_reads_nor_changes_the_held_steering_and_speed(short_drive):
    """``update_imu_block`` takes each sample's steering and speed from the block alone, its
    samples in Python (the first, rejections) too: the estimator's own, here wild and
    changed on purpose, are neither used nor written (not even put back as they were)."""
    config = load_config(CONFIG)
    events = list(short_drive)
    k = _imu(events)[300]
    events[k] = events[k]._replace(value=events[k].value._replace(frame_id='elsewhere'))
    outs = []
    for wild in (False, True):
        est, block = Estimator(config), ImuBlock()
        for event in events:
            if event.kind == IMU:
                block.add(event.value, est.held_inputs())
            elif event.kind == STEERING:
                est.update_steering(event.stamp, event.value)
            else:
                est.update_speed(event.stamp, event.value)
        if wild:
            est.update_steering(events[-1].stamp + 0.001, -0.5)
            est.update_speed(events[-1].stamp + 0.001, 40.0)
        held = est.held_inputs()
        writes = []
        for holder in (est.speed, est.steering):
            holder.__class__ = _watched(writes)
        result = est.update_imu_block(block)
        assert writes == [] and est.held_inputs() == held
        outs.append(repr((result.rows.tolist(), result.changes, est.health()['imu'],
                          est.health()['model'])))
    assert outs[0] == outs[1]
    assert 'wrong_frame' in outs[0] and "'predictions': 0" not in outs[0]


def test_a_clean_drive_agrees_and_runs_in_the_compiled_loop(hard_drive, monitor_calls):
    config = load_config(CONFIG)
    result, changes = _compare(config, hard_drive)
    assert {int(c.level) for c in changes} >= {Level.WARN, Level.ERROR}
    n = len(result.table['ltr'])
    predictions = result.health['model']['predictions']
    # update_imu ran for the first sample and a handful of others; the 10 Hz predictions
    # (at 200 Hz, one sample in 20) in the compiled loop
    assert predictions > 0.09 * n / 2
    assert monitor_calls['block'] <= 10, monitor_calls


@pytest.fixture
def monitor_calls(monkeypatch):
    """How often ``update_imu``'s Python runs inside ``update_imu_block``."""
    calls = {'block': 0}
    inner = Estimator._update_imu
    block = Estimator.update_imu_block
    depth = [0]

    def update_imu(self, sample, held, present):
        calls['block'] += depth[0]
        return inner(self, sample, held, present)

    def update_imu_block(self, *args):
        depth[0] += 1
        try:
            return block(self, *args)
        finally:
            depth[0] -= 1

    monkeypatch.setattr(Estimator, '_update_imu', update_imu)
    monkeypatch.setattr(Estimator, 'update_imu_block', update_imu_block)
    return calls


GLITCH = st.tuples(st.integers(0, 799), st.sampled_from(['ay', 'gz', 'stamp', 'q']),
                   st.sampled_from([math.nan, math.inf, 0.0, -0.0, 1e3, -1e3, 1e-300, 0.3]))


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                  HealthCheck.data_too_large])
@given(st.lists(GLITCH, min_size=1, max_size=12))
def test_random_glitches_agree_to_the_bit(short_drive, glitches):
    events = list(short_drive)
    imu = _imu(events)
    for k, field, value in glitches:
        e = events[imu[k]]
        s = e.value
        if field == 'ay':
            s = s._replace(linear_acceleration=(s.linear_acceleration[0], value,
                                                s.linear_acceleration[2]))
        elif field == 'gz':
            s = s._replace(angular_velocity=(0.0, 0.0, value))
        elif field == 'stamp':
            s = s._replace(stamp=s.stamp + value if math.isfinite(value) else value)
        else:
            s = s._replace(orientation=(value, 0.0, 0.0, 1.0),
                           orientation_covariance=(0.0,) * 9)
        events[imu[k]] = e._replace(value=s)
    _compare(load_config(CONFIG), events)


@pytest.fixture(scope='module')
def short_drive(hard_drive):
    """4 s of the hard drive from its first lane change (800 IMU samples)."""
    start = next(i for i, e in enumerate(hard_drive) if e.stamp - hard_drive[0].stamp >= 21.0)
    imu = [i for i in range(start, len(hard_drive)) if hard_drive[i].kind == IMU][:800]
    return hard_drive[start:imu[-1] + 1]


def test_samples_that_do_not_pack_into_arrays_go_sample_by_sample(short_drive):
    events = list(short_drive)
    k = _imu(events)[100]
    events[k] = events[k]._replace(value=events[k].value._replace(angular_velocity=(0.0, 0.1)))
    result, _ = _compare(load_config(CONFIG), events)
    assert result.health['imu']['rejected'] == {'malformed': 1}


def test_the_real_recording_agrees_to_the_bit(tmp_path):
    if not ROS1_BAG.exists():
        pytest.skip(f'{ROS1_BAG} not available')
    text = CONFIG.read_text().replace('frame_id: imu_link', "frame_id: ''")
    assert text != CONFIG.read_text()
    path = tmp_path / 'any_frame.yaml'
    path.write_text(text)
    events = _read(ROS1_BAG, topics.InputTopics(speed='/jackal_velocity_controller/odom'))
    result, _ = _compare(load_config(path), events)
    assert len(result.table['ltr']) > 3000


def test_a_prediction_that_raises_is_taken_again_by_update_imu(short_drive):
    """A prediction that raises inside the compiled loop (here: a negative horizon) puts the
    sample's state back and hands it to ``update_imu``, which counts the error and says it."""
    def negative_horizon(est):
        est.predictor.horizon = -1.0

    result, _ = _compare(load_config(CONFIG), short_drive, negative_horizon)
    model = result.health['model']
    assert model['prediction_errors'] == model['predictions'] > 30
    assert 'prediction failed at' in model['message'] and 'negative dimensions' in \
        model['message']


def test_a_state_gone_non_finite_restarts_alike(short_drive, monkeypatch):
    """The liquid's state poisoned after the first sample (as a defect in a kernel would): the
    next sample, the compiled loop's, restarts the estimator as ``update_imu`` does."""
    inner = Estimator._update_imu     # update_imu's, and the block's samples in Python

    def poisoned(self, sample, held, present):
        out = inner(self, sample, held, present)
        if self._accepted == 1 and not getattr(self, '_poisoned', False):
            self._poisoned = True
            self.liquid.states[:] = math.nan
        return out

    monkeypatch.setattr(Estimator, '_update_imu', poisoned)
    config = load_config(CONFIG)
    est, rows, _, changes = _per_sample(config, short_drive)
    # (the replay refuses such a drive, so the block is fed here as the replay feeds it)
    block_est, block, ticks, next_tick = Estimator(config), ImuBlock(), [], None
    for event in short_drive:
        if next_tick is not None and event.stamp >= next_tick:
            ticks += [next_tick + k * PERIOD
                      for k in range(int((event.stamp - next_tick) / PERIOD) + 1)]
        if next_tick is None or event.stamp >= next_tick:
            next_tick = (math.floor(event.stamp / PERIOD) + 1) * PERIOD
        if event.kind == IMU:
            block.add(event.value, block_est.held_inputs(), ticks)
            ticks = []
        elif event.kind == STEERING:
            block_est.update_steering(event.stamp, event.value)
        else:
            block_est.update_speed(event.stamp, event.value)
    result = block_est.update_imu_block(block)
    expected = np.array(rows)[:, :result.rows.shape[1]]
    assert repr(result.rows[result.accepted].tolist()) == repr(expected.tolist())
    assert repr([out for _, out in result.changes]) == repr(changes)
    assert repr(block_est.health()) == repr(est.health())
    assert est.health()['imu']['rejected'] == {'non_finite_state': 1}


def test_numba_interp_is_numpys_to_the_bit():
    """The loop's LTR offset takes the model's steady LTR from numba's ``np.interp``, the
    per-sample path from numpy's (``Predictor.steady_ltr``): the same algorithm, so the same
    bits (an assumption about numba, checked here on the table the estimator uses)."""
    import numba

    interp = numba.njit(lambda x, xp, fp: np.interp(x, xp, fp))
    eq = Estimator(load_config(CONFIG)).predictor._equilibrium
    xp, fp = eq['a_y'], eq['ltr']
    rng = np.random.default_rng(7)
    xs = np.concatenate([rng.uniform(-0.1, 1.2 * xp[-1], 20000), xp, [0.0, -0.0, 1e-300]])
    ours = np.array([interp(x, xp, fp) for x in xs])
    theirs = np.array([np.interp(x, xp, fp) for x in xs])
    assert repr(ours.tolist()) == repr(theirs.tolist())
