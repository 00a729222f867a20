"""The estimator against the ground truth in a bag (``tank-slosh validate``).

The bag is replayed as by ``replay`` (same reader, same stamp order, same estimator) and the
estimates are compared with the truth topics that ``synth`` writes (``/truth/ltr``,
``/truth/roll``, ``/truth/lateral_acceleration``, ``/truth/slosh_wrench``,
``/truth/wheel_lift``; headerless truth is timed by its log time, which ``synth`` sets to the
sample time).  The estimate is interpolated linearly onto the truth's times within the span
of the estimates.  Metrics (SI):

- ``ltr_rms``, ``ltr_peak``: RMS and largest ``|LTR_est - LTR_true|``; ``peak_ltr_truth``,
  ``peak_ltr_estimate``: largest ``|LTR|`` of each;
- ``roll_rms`` (rad), ``lateral_acceleration_rms`` (m/s²);
- ``force_rms``, ``force_peak`` (N): RMS and largest norm of the force error vector;
  ``force_y_rms``, ``force_y_peak`` (N), ``moment_x_rms``, ``moment_x_peak`` (N·m);
- warnings: a *warning* is a run of WARN or ERROR estimates (adjacent runs merged).  A truth
  wheel lift at ``t_l`` is *warned* by a warning that starts at or before ``t_l`` and ends no
  earlier than ``t_l - tolerance``; its lead time is ``t_l - start``.  ``lifts``, ``missed``
  (lifts not warned), ``lead_min``, ``lead_mean`` (s, over warned lifts; None without any),
  ``error_lead_min`` (the same for ERROR alone);
- ``warnings`` and ``false``: warnings with neither a lift nor a truth ``|LTR|`` at or above
  ``warning.warn_ltr`` within ``tolerance`` of them.

``--fail-if`` conditions have the grammar ``NAME OP NUMBER`` with ``NAME`` one of
``METRICS``, ``OP`` one of ``< <= > >= == !=`` and a decimal number, e.g. ``ltr_rms>0.1``,
``missed>0``, ``lead_min<0.5``; spaces are allowed.  A condition on a metric that is None
(no lift, so no lead time) is not met.
"""

from __future__ import annotations

import operator
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from tank_slosh_ros.bag import topics
from tank_slosh_ros.bag.outputs import json_safe, level_segments, write_json
from tank_slosh_ros.bag.reader import Copy, InputBag, bag_name
from tank_slosh_ros.bag.replay import ReplayResult, run_estimator, staged_output
from tank_slosh_ros.bag.typestore import BagError, load_typestore, shared_typestore
from tank_slosh_ros.config import Config
from tank_slosh_ros.estimator.types import Level

if TYPE_CHECKING:
    from collections.abc import Mapping

    from tank_slosh_ros.bag.mcap_chunks import Chunk

__all__ = ['METRICS', 'Condition', 'Truth', 'ValidateOptions', 'compute_metrics',
           'parse_condition', 'validate_bag']

METRICS = {
    'ltr_rms': '', 'ltr_peak': '', 'peak_ltr_truth': '', 'peak_ltr_estimate': '',
    'roll_rms': 'rad', 'lateral_acceleration_rms': 'm/s²', 'force_rms': 'N',
    'force_peak': 'N', 'force_y_rms': 'N', 'force_y_peak': 'N', 'moment_x_rms': 'N·m',
    'moment_x_peak': 'N·m', 'lifts': '', 'missed': '', 'warnings': '', 'false': '',
    'lead_min': 's', 'lead_mean': 's', 'error_lead_min': 's', 'samples': '',
}
"""Scalar metrics by name, with their units (the names ``--fail-if`` accepts)."""

_OPS: dict[str, Callable[[float, float], bool]] = {
    '<=': operator.le, '>=': operator.ge, '==': operator.eq, '!=': operator.ne,
    '<': operator.lt, '>': operator.gt}
_CONDITION = re.compile(r'^\s*([a-z_]+)\s*(<=|>=|==|!=|<|>)\s*([-+]?(\d+\.?\d*|\.\d+)'
                        r'([eE][-+]?\d+)?)\s*$')


@dataclass(frozen=True)
class Condition:
    """One ``--fail-if`` condition: ``name op value``."""

    name: str
    op: str
    value: float

    def met(self, metrics: dict[str, Any]) -> bool:
        """Whether the metrics meet it (never for a None metric)."""
        have = metrics.get(self.name)
        return have is not None and _OPS[self.op](float(have), self.value)

    def __str__(self) -> str:
        return f'{self.name}{self.op}{self.value:g}'


def parse_condition(text: str) -> Condition:
    """Parse ``NAME OP NUMBER`` (module docstring).

    Raises:
        ValueError: Bad syntax or an unknown metric (the message lists the names).
    """
    m = _CONDITION.match(text)
    if not m:
        raise ValueError(f'--fail-if {text!r}: expected NAME OP NUMBER with OP one of '
                         f'{" ".join(_OPS)}, e.g. ltr_rms>0.1')
    name, op, value = m.group(1), m.group(2), float(m.group(3))
    if name not in METRICS:
        raise ValueError(f'--fail-if {text!r}: unknown metric {name!r} (known: '
                         f'{", ".join(METRICS)})')
    return Condition(name, op, value)


@dataclass(frozen=True)
class ValidateOptions:
    """How to validate: the replay's input options, the lift tolerance and the plots.

    Attributes:
        replay: Topics and type store (``replay.ReplayOptions``; its table format and plot
            flags are not used).
        tolerance: Slack of the warning/lift matching, s.
        overwrite: Replace an existing output folder.
        plots: Write ``validate.png``.
        conditions: ``--fail-if`` conditions, reported per bag.
    """

    replay: Any = None
    tolerance: float = 0.5
    overwrite: bool = False
    plots: bool = True
    conditions: tuple[Condition, ...] = ()


@dataclass
class Truth:
    """Ground-truth series (times in ns) read from the truth topics."""

    ltr: list[tuple[int, float]] = field(default_factory=list)
    roll: list[tuple[int, float]] = field(default_factory=list)
    lateral_acceleration: list[tuple[int, float]] = field(default_factory=list)
    wrench: list[tuple[int, tuple[float, ...]]] = field(default_factory=list)
    lifts: list[tuple[int, str]] = field(default_factory=list)

    def collector(self, bag: InputBag) -> Copy:
        """A ``copy`` for ``InputBag.events`` that decodes the truth topics."""
        return _TruthCollector(self, bag)


class _TruthCollector:
    """``reader.Copy`` filling a ``Truth`` from the truth topics of the messages it is given."""

    def __init__(self, truth: Truth, bag: InputBag) -> None:
        self._truth, self._bag = truth, bag
        self._scalars = {topics.TRUTH_LTR: truth.ltr, topics.TRUTH_ROLL: truth.roll,
                         topics.TRUTH_LATERAL_ACCELERATION: truth.lateral_acceleration}
        self._fast_float = bag.has_standard_layout(topics.FLOAT64)
        self._fast_wrench = bag.has_standard_layout(topics.WRENCH_STAMPED)
        self._wanted = {*self._scalars, topics.TRUTH_SLOSH_WRENCH, topics.TRUTH_WHEEL_LIFT}

    def chunk(self, chunk: Chunk, connections: Mapping[int, Any]) -> None:
        """The truth messages of one chunk of an indexed MCAP bag."""
        for cid, conn in connections.items():
            if _absolute(conn.topic) in self._wanted:
                for i in np.flatnonzero(chunk.channel == cid).tolist():
                    self.message(conn, int(chunk.log_time[i]), chunk.data(i))

    def message(self, conn: Any, log_ns: int, raw: bytes) -> None:
        """One message: kept if it is a truth topic of the expected type."""
        from tank_slosh_ros.bag import cdr

        bag, truth = self._bag, self._truth
        topic = _absolute(conn.topic)
        if topic in self._scalars and conn.msgtype == topics.FLOAT64:
            value = cdr.read_float64(raw) if self._fast_float else None
            if value is None:          # not the fixed layout: rosbags (and its error)
                value = float(bag.decode(conn, raw).data)
            self._scalars[topic].append((log_ns, value))
        elif topic == topics.TRUTH_SLOSH_WRENCH and conn.msgtype == topics.WRENCH_STAMPED:
            fields = cdr.read_wrench_stamped(raw) if self._fast_wrench else None
            if fields is None:
                m = bag.decode(conn, raw)
                f, t = m.wrench.force, m.wrench.torque
                fields = (m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec,
                          (f.x, f.y, f.z, t.x, t.y, t.z))
            truth.wrench.append(fields)
        elif topic == topics.TRUTH_WHEEL_LIFT and conn.msgtype == topics.STRING:
            truth.lifts.append((log_ns, str(bag.decode(conn, raw).data)))


def _absolute(topic: str) -> str:
    return topic if topic.startswith('/') else f'/{topic}'


def _series(pairs: list[tuple[int, Any]], t0: float) -> tuple[np.ndarray, np.ndarray]:
    pairs = sorted(pairs, key=lambda p: p[0])
    t = np.array([p[0] * 1e-9 - t0 for p in pairs])
    return t, np.array([p[1] for p in pairs], dtype=float)


def _err(t_est: np.ndarray, est: np.ndarray, t_true: np.ndarray, true: np.ndarray
         ) -> np.ndarray:
    """``estimate - truth`` at the truth times within the estimates' span."""
    inside = (t_true >= t_est[0]) & (t_true <= t_est[-1])
    return np.interp(t_true[inside], t_est, est) - true[inside]


def _rms(e: np.ndarray) -> float | None:
    return float(np.sqrt(np.mean(e**2))) if e.size else None


def _peak(e: np.ndarray) -> float | None:
    return float(np.max(np.abs(e))) if e.size else None


def _episodes(runs: list[dict], levels: Sequence[int]) -> list[tuple[float, float]]:
    """Merged ``(start, end)`` of adjacent runs whose level is in ``levels``."""
    out: list[list[float]] = []
    for r in runs:
        if r['level'] not in levels:
            continue
        if out and abs(out[-1][1] - r['start']) < 1e-9:
            out[-1][1] = r['end']
        else:
            out.append([r['start'], r['end']])
    return [(a, b) for a, b in out]


def _lead(t_lift: float, episodes: list[tuple[float, float]], tol: float) -> float | None:
    leads = [t_lift - a for a, b in episodes if a <= t_lift and b >= t_lift - tol]
    return max(leads) if leads else None


def compute_metrics(replay: ReplayResult, truth: Truth, *, warn_ltr: float,
                    tolerance: float) -> tuple[dict[str, Any], dict[str, Any]]:
    """The scalar metrics (module docstring) and the lists behind them.

    Args:
        replay: The estimates.
        truth: The truth series.
        warn_ltr: ``|LTR|`` that makes a warning justified (``warning.warn_ltr``).
        tolerance: Slack of the warning/lift matching, s.

    Returns:
        ``(metrics, details)``; details: lifts with lead times, warnings with their
        verdicts, the level intervals and the truth series for the plot (s from the first
        estimate).

    Raises:
        BagError: The bag has no ``/truth/ltr`` or no estimates.
    """
    tab = replay.table
    if not truth.ltr:
        raise BagError(f'no ground truth: {topics.TRUTH_LTR} is missing or empty (validate '
                       f'needs truth topics, e.g. a bag from tank-slosh synth)')
    if len(tab['t']) < 2:
        raise BagError(f'only {len(tab["t"])} estimates: nothing to compare')
    t0 = float(tab['stamp'][0])
    te = tab['t']
    t_ltr, ltr = _series(truth.ltr, t0)
    e_ltr = _err(te, tab['ltr'], t_ltr, ltr)
    m: dict[str, Any] = {'samples': int(e_ltr.size), 'ltr_rms': _rms(e_ltr),
                         'ltr_peak': _peak(e_ltr),
                         'peak_ltr_truth': float(np.max(np.abs(ltr))),
                         'peak_ltr_estimate': float(np.max(np.abs(tab['ltr'])))}
    plot_truth: dict[str, np.ndarray] = {'t': t_ltr, 'ltr': ltr}
    for key, pairs in (('roll', truth.roll), ('lateral_acceleration',
                                              truth.lateral_acceleration)):
        if pairs:
            t, x = _series(pairs, t0)
            m[f'{key}_rms'] = _rms(_err(te, tab[key], t, x))
            plot_truth[key] = np.interp(t_ltr, t, x)
        else:
            m[f'{key}_rms'] = None
    if truth.wrench:
        tw, w = _series(truth.wrench, t0)
        comps = [_err(te, tab[f'force_{a}'], tw, w[:, k]) for k, a in enumerate('xyz')]
        norm = np.sqrt(sum(c**2 for c in comps))
        e_mx = _err(te, tab['moment_x'], tw, w[:, 3])
        m.update(force_rms=_rms(norm), force_peak=_peak(norm), force_y_rms=_rms(comps[1]),
                 force_y_peak=_peak(comps[1]), moment_x_rms=_rms(e_mx),
                 moment_x_peak=_peak(e_mx))
        plot_truth['force_y'] = np.interp(t_ltr, tw, w[:, 1])
    else:
        m.update(force_rms=None, force_peak=None, force_y_rms=None, force_y_peak=None,
                 moment_x_rms=None, moment_x_peak=None)
    runs = level_segments(tab['stamp'], tab['level'], replay.changes)
    for r in runs:
        r['start'] -= t0
        r['end'] -= t0
    warn = _episodes(runs, (Level.WARN, Level.ERROR))
    error = _episodes(runs, (Level.ERROR,))
    lifts = [((ns * 1e-9 - t0), text) for ns, text in sorted(truth.lifts)]
    lift_rows = []
    for t_l, text in lifts:
        lead, error_lead = _lead(t_l, warn, tolerance), _lead(t_l, error, tolerance)
        lift_rows.append({'t': t_l, 'wheel': text, 'warned': lead is not None, 'lead': lead,
                          'error_lead': error_lead})
    leads = [r['lead'] for r in lift_rows if r['lead'] is not None]
    error_leads = [r['error_lead'] for r in lift_rows if r['error_lead'] is not None]
    warning_rows = []
    for a, b in warn:
        near = (t_ltr >= a - tolerance) & (t_ltr <= b + tolerance)
        peak = float(np.max(np.abs(ltr[near]))) if near.any() else 0.0
        lifted = any(a - tolerance <= t_l <= b + tolerance for t_l, _ in lifts)
        warning_rows.append({'start': a, 'end': b, 'truth_peak_ltr': peak,
                             'lift': lifted, 'false': not lifted and peak < warn_ltr})
    m.update(lifts=len(lift_rows), missed=sum(not r['warned'] for r in lift_rows),
             warnings=len(warning_rows), false=sum(r['false'] for r in warning_rows),
             lead_min=min(leads) if leads else None,
             lead_mean=float(np.mean(leads)) if leads else None,
             error_lead_min=min(error_leads) if error_leads else None)
    levels = [int(v) for v in tab['level'] if v in (Level.WARN, Level.ERROR)]
    m['max_level'] = Level(max(levels, default=Level.OK)).name
    m['peak_ltr'] = m['peak_ltr_estimate']
    ttr = tab['ttr'][np.isfinite(tab['ttr'])]
    m['min_ttr'] = float(np.min(ttr)) if ttr.size else None
    details = {'lifts': lift_rows, 'warnings': warning_rows,
               'intervals': [{'level': Level(r['level']).name, 'start': r['start'],
                              'end': r['end']} for r in runs if r['level'] != Level.OK],
               'truth': plot_truth}
    return m, details


_MODEL_STATE = {'steering_gain': '', 'steering_gain_learned_s': 's', 'response_gain': '',
                'innovation_nis': '', 'innovation_outliers': '', 'disagrees': '',
                'status': '', 'message': ''}
"""The estimator's model figures at the end of the drive that the report shows, with units."""


def _model_state(health: dict) -> dict:
    """The observer's learned steering gain, innovations and agreement (``health()['model']``)."""
    model = health.get('model', {})
    return {k: model.get(k) for k in _MODEL_STATE}


def _markdown(name: str, config: Config, metrics: dict, details: dict, conditions: Sequence[
        Condition], plots: bool, model: dict) -> str:
    def fmt(v: Any) -> str:
        if v is None:
            return '-'
        return f'{v:.4g}' if isinstance(v, float) else str(v)

    lines = [f'# Validation: {name}', '', f'Configuration `{config.path.name}`.', '',
             '| metric | value | unit |', '|---|---|---|']
    lines += [f'| {k} | {fmt(metrics.get(k))} | {u} |' for k, u in METRICS.items()]
    lines += ['', '## The estimator\'s model at the end of the drive', '',
              '| figure | value | unit |', '|---|---|---|']
    lines += [f'| {k} | {fmt(model.get(k))} | {u} |' for k, u in _MODEL_STATE.items()]
    lines += ['', '## Wheel lifts (truth)', '']
    if details['lifts']:
        lines += ['| t [s] | wheel | warned | lead [s] | ERROR lead [s] |', '|---|---|---|---|---|']
        lines += [f'| {r["t"]:.3f} | {r["wheel"]} | {"yes" if r["warned"] else "MISSED"} | '
                  f'{fmt(r["lead"])} | {fmt(r["error_lead"])} |' for r in details['lifts']]
    else:
        lines.append('None.')
    lines += ['', '## Warnings (WARN or ERROR)', '']
    if details['warnings']:
        lines += ['| start [s] | end [s] | truth peak abs LTR | lift | verdict |',
                  '|---|---|---|---|---|']
        lines += [f'| {w["start"]:.3f} | {w["end"]:.3f} | {w["truth_peak_ltr"]:.3f} | '
                  f'{"yes" if w["lift"] else "no"} | {"FALSE" if w["false"] else "ok"} |'
                  for w in details['warnings']]
    else:
        lines.append('None.')
    if conditions:
        lines += ['', '## Conditions', '']
        lines += [f'- `{c}`: {"MET (fail)" if c.met(metrics) else "not met"}'
                  for c in conditions]
    if plots:
        lines += ['', '![estimate against truth](validate.png)']
    return '\n'.join(lines) + '\n'


def validate_bag(path: str | Path, config: Config, out_dir: str | Path,
                 options: ValidateOptions | None = None) -> tuple[dict, Path]:
    """Replay one bag against its truth and write ``out_dir/<bag name>/``.

    The folder gets ``report.md``, ``report.json`` and ``validate.png``.

    Returns:
        ``({'metrics', 'lifts', 'warnings', 'failed_conditions', ...}, folder)``.

    Raises:
        BagError: Unreadable bag, no truth, or an output that cannot be written.
    """
    from tank_slosh_ros.bag.replay import ReplayOptions

    options = options or ValidateOptions()
    conditions = options.conditions
    replay_options = options.replay or ReplayOptions()
    path = Path(path)
    store = shared_typestore(replay_options.typestore) if replay_options.msg_dir is None \
        else load_typestore(replay_options.typestore, msg_dir=replay_options.msg_dir)
    warn_ltr = float(config.params.get('warning.warn_ltr', 0.6))
    name = bag_name(path)
    with staged_output(out_dir, name, overwrite=options.overwrite) as tmp:
        truth = Truth()
        with InputBag(path, typestore=store, inputs=replay_options.inputs) as bag:
            if not ({topics.TRUTH_LTR, topics.TRUTH_LTR[1:]} & set(bag.topics)):
                raise BagError(f'no ground truth: no topic {topics.TRUTH_LTR} (validate needs '
                               f'truth topics, e.g. a bag from tank-slosh synth)')
            replay = run_estimator(config, bag, copy=truth.collector(bag))
        metrics, details = compute_metrics(replay, truth, warn_ltr=warn_ltr,
                                           tolerance=options.tolerance)
        failed = [str(c) for c in conditions if c.met(metrics)]
        report = {'bag': name, 'source': str(path), 'config': config.path.name,
                  'tolerance': options.tolerance, 'warn_ltr': warn_ltr, 'metrics': metrics,
                  'lifts': details['lifts'], 'warnings': details['warnings'],
                  'intervals': details['intervals'], 'failed_conditions': failed,
                  'model': _model_state(replay.health)}
        write_json(tmp / 'report.json', report)
        (tmp / 'report.md').write_text(
            _markdown(name, config, metrics, details, conditions, options.plots,
                      report['model']),
            encoding='utf-8')
        if options.plots:
            from tank_slosh_ros.bag.plotting import plot_replay

            plot_replay(tmp / 'validate.png', replay.table, details['intervals'],
                        title=f'{name}: estimate against truth', truth=details['truth'],
                        lifts=[r['t'] for r in details['lifts']])
    return json_safe(report), Path(out_dir) / name
