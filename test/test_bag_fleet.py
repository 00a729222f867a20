"""Fleets of bags: process pool and Dask give the same outputs as one process, sorted by risk."""

import re
import subprocess
import sys

import pytest
from test_bag_helpers import CONFIG, MILD, SEVERE, synth_bag, tree_hashes

from tank_slosh_ros.bag import fleet
from tank_slosh_ros.bag.fleet import Job, risk_key, run_jobs, warm
from tank_slosh_ros.bag.replay import ReplayOptions
from tank_slosh_ros.bag.typestore import BagError
from tank_slosh_ros.cli import main


@pytest.fixture(scope='module')
def bags(tmp_path_factory):
    return [synth_bag(tmp_path_factory, 'fleet_mild', spec=MILD),
            synth_bag(tmp_path_factory, 'fleet_severe', spec=SEVERE)]


def _products(folder):
    # The result bags and tables (the PNGs are covered by the replay determinism test).
    return {k: v for k, v in tree_hashes(folder).items() if not k.endswith('.png')}


def test_jobs_2_equals_jobs_1_and_sorts_by_risk(bags, tmp_path, capsys):
    for jobs in ('1', '2'):
        assert main(['replay', *map(str, bags), '--config', str(CONFIG), '--out',
                     str(tmp_path / jobs), '--jobs', jobs, '--no-plots']) == 0
    assert _products(tmp_path / '1') == _products(tmp_path / '2')
    rows = (tmp_path / '2' / 'fleet.csv').read_text().splitlines()
    assert rows[0].startswith('bag,status,max_level,peak_ltr,')
    assert [r.split(',')[0] for r in rows[1:]] == ['fleet_severe', 'fleet_mild']
    out = capsys.readouterr().out
    assert out.index('fleet_severe') < out.index('fleet_mild')


def test_dask_scheduler_runs_the_same_jobs(bags, tmp_path):
    distributed = pytest.importorskip('dask.distributed')
    options = ReplayOptions(plots=False)
    jobs = [Job('replay', str(b), str(CONFIG), str(tmp_path / 'dask'), options) for b in bags]
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        rows = run_jobs(jobs, scheduler=cluster.scheduler_address)
    local = run_jobs([Job('replay', str(b), str(CONFIG), str(tmp_path / 'local'), options)
                      for b in bags])
    assert [r['status'] for r in rows] == ['ok', 'ok']
    assert [r['bag'] for r in rows] == [r['bag'] for r in local] == ['fleet_severe',
                                                                     'fleet_mild']
    assert _products(tmp_path / 'dask') == _products(tmp_path / 'local')


def test_unreachable_scheduler_is_one_clear_error(bags, tmp_path):
    pytest.importorskip('dask.distributed')
    jobs = [Job('replay', str(bags[0]), str(CONFIG), str(tmp_path), ReplayOptions())]
    with pytest.raises(BagError, match=re.escape('cannot reach the Dask scheduler tcp://127.0.0.1:9')):
        run_jobs(jobs, scheduler='tcp://127.0.0.1:9', connect_timeout=1.0)
    assert not list(tmp_path.iterdir())


def test_issue12_a_malformed_scheduler_address_is_refused_at_once(bags, tmp_path):
    """Item 14: ``--scheduler garbage`` printed its error, then a traceback 20 s later (the
    half-built Client's loop timing out at exit); now one line before any Client exists."""
    proc = subprocess.run(
        [sys.executable, '-m', 'tank_slosh_ros.cli', 'replay', str(bags[0]), '--config',
         str(CONFIG), '--out', str(tmp_path / 'o'), '--no-plots', '--scheduler', 'garbage'],
        capture_output=True, text=True, timeout=120, check=False)
    assert proc.returncode == 2
    err = proc.stderr.strip().splitlines()
    assert len(err) == 1 and "--scheduler 'garbage'" in err[0] and 'Traceback' not in proc.stderr


def test_risk_order():
    rows = [{'bag': 'a', 'status': 'ok', 'max_level': 'WARN', 'peak_ltr': 0.7, 'min_ttr': 2.0},
            {'bag': 'b', 'status': 'failed'},
            {'bag': 'c', 'status': 'ok', 'max_level': 'ERROR', 'peak_ltr': 0.5,
             'min_ttr': None},
            {'bag': 'd', 'status': 'ok', 'max_level': 'WARN', 'peak_ltr': 0.9, 'min_ttr': 3.0},
            {'bag': 'e', 'status': 'ok', 'max_level': 'OK', 'peak_ltr': 0.2, 'min_ttr': None}]
    assert [r['bag'] for r in sorted(rows, key=risk_key)] == ['c', 'd', 'a', 'e', 'b']


def test_a_warm_process_replays_as_a_fresh_one(bags, tmp_path):
    # Here: warmed, then another bag, then the severe one (fresh Estimator each, warm caches).
    warm([str(CONFIG)])
    options = ReplayOptions(plots=False)
    for bag in bags:
        assert run_jobs([Job('replay', str(bag), str(CONFIG), str(tmp_path / 'warm'),
                             options)])[0]['status'] == 'ok'
    # A new interpreter that never built an Estimator replays the severe bag alone.
    out = subprocess.run([sys.executable, '-m', 'tank_slosh_ros.cli', 'replay', str(bags[1]),
                          '--config', str(CONFIG), '--out', str(tmp_path / 'cold'),
                          '--no-plots'], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert _products(tmp_path / 'warm' / 'fleet_severe') == \
        _products(tmp_path / 'cold' / 'fleet_severe')


def test_warm_builds_once_per_configuration_content(tmp_path, monkeypatch):
    from tank_slosh_ros.estimator import Estimator, warm_up

    built = []

    class Counting(Estimator):
        def __init__(self, config):
            built.append(config.path.name)
            super().__init__(config)

    monkeypatch.setattr(warm_up, 'Estimator', Counting)
    monkeypatch.setattr(fleet, '_WARM', set())
    a, b, c = (tmp_path / n for n in ('a.yaml', 'b.yaml', 'c.yaml'))
    a.write_text(CONFIG.read_text())
    b.write_text(CONFIG.read_text())                     # same content: same estimator
    c.write_text(CONFIG.read_text() + '\n# another vehicle\n')
    warm([str(a), str(b), str(a)])
    warm([str(b)])
    assert built == ['a.yaml']
    warm([str(c), str(tmp_path / 'missing.yaml')])      # unreadable: left to its job
    assert built == ['a.yaml', 'c.yaml']
    bad = tmp_path / 'bad.yaml'
    bad.write_text('not: [a, config')
    warm([str(bad)])
    assert built == ['a.yaml', 'c.yaml']


def test_issue12_a_bag_that_is_none_fails_before_the_model_is_built(tmp_path, monkeypatch):
    """Item 15: a path that is no bag used to cost the model build (~5 s) before its error."""
    def no_build(_configs):
        raise AssertionError('the model was built for a bag that is none')

    monkeypatch.setattr(fleet, 'warm', no_build)
    for path in (tmp_path / 'missing', tmp_path):
        row = fleet.run_job(Job('replay', str(path), str(CONFIG), str(tmp_path / 'o'),
                                ReplayOptions()))
        assert row['status'] == 'failed' and ('no such bag' in row['error']
                                              or 'not a bag' in row['error']), row
