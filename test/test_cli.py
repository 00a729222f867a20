"""The ``tank-slosh`` command line as a user runs it: exit codes, one-line errors, outputs."""

import csv
import itertools
import subprocess
import sys
from pathlib import Path

import pytest

from tank_slosh_ros.cli import main

ROOT = Path(__file__).resolve().parents[1]


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, '-m', 'tank_slosh_ros.cli', *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=300)


def test_help_lists_every_subcommand():
    out = run('--help')
    assert out.returncode == 0
    for name in ('monitor', 'demo', 'simulate', 'synth', 'replay', 'play', 'validate',
                 'figures', 'info'):
        assert name in out.stdout


def test_info_prints_fill_table_cg_curve_and_frequencies():
    out = run('info', 'config/paper_tank_ellipse_2400x1800.yaml')
    assert out.returncode == 0, out.stderr
    assert 'Fill table' in out.stdout
    assert 'Quasi-static liquid C.G.' in out.stdout
    assert 'lateral modes 1-2 (FEM)' in out.stdout
    assert 'longitudinal mode 1' in out.stdout


@pytest.mark.parametrize('args, match', [
    (('info', 'no_such.yaml'), 'cannot read the configuration file'),
    (('info', 'README.md'), 'error'),
])
def test_bad_input_is_one_line_and_non_zero(args, match):
    out = run(*args)
    assert out.returncode == 2
    assert match in out.stderr
    assert 'Traceback' not in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1


def test_figures_writes_fig2(tmp_path):
    assert main(['figures', '--out', str(tmp_path), '--figure', '2']) == 0
    rows = list(csv.DictReader((tmp_path / 'fig2_cg_vs_ay.csv').open()))
    assert (tmp_path / 'fig2_cg_vs_ay.png').stat().st_size > 10_000
    assert {r['section'] for r in rows} == {'ellipse 2.2 x 1.6 m', 'circle r = 0.94 m'}
    # The paper's finding: at the same fill the equal-area circle keeps a higher C.G.
    by = {(r['section'][:5], r['height_ratio'], r['a_y']): float(r['z_cg_above_bottom'])
          for r in rows}
    for (sec, ratio, a_y), z in by.items():
        if sec == 'ellip':
            assert by[('circl', ratio, a_y)] > z
    assert not list(tmp_path.glob('.*.tmp'))


@pytest.mark.slow
def test_figures_6_to_8_follow_the_papers_trends(tmp_path):
    assert main(['figures', '--out', str(tmp_path), '--figure', '6', '7-8']) == 0
    rows = list(csv.DictReader((tmp_path / 'fig6a_max_moments_vs_fill.csv').open()))
    roll = [float(r['max_abs_K']) for r in rows]
    # With the paper's constant 4000 kg, fuller tanks slosh less: the largest roll moment
    # falls with the fill over 40-90 %.
    assert all(b < a for a, b in itertools.pairwise(roll))
    for name in ('fig7_forces_vs_time', 'fig8_forces_vs_time'):
        assert (tmp_path / f'{name}.png').stat().st_size > 10_000
        assert (tmp_path / f'{name}.csv').stat().st_size > 10_000


def test_issue16_console_scripts_cannot_collide():
    """pip puts ``tank-slosh`` and ``tank_slosh_monitor`` on PATH, no generic ``monitor``
    (that one lives in ``lib/tank_slosh_ros`` for ``ros2 run``)."""
    from importlib.metadata import distribution

    scripts = {e.name for e in distribution('tank_slosh_ros').entry_points
               if e.group == 'console_scripts'}
    assert scripts == {'tank-slosh', 'tank_slosh_monitor'}
    assert not (Path(sys.executable).parent / 'monitor').exists()


def test_the_process_ends_with_its_status_and_all_of_its_output(capsys, tmp_path):
    """``end_process`` skips the interpreter's teardown: what the command printed must still
    arrive whole through a pipe, and its exit status be the process's."""
    args = ('info', 'config/tank_semitrailer.yaml')
    assert main(list(args)) == 0
    expected = capsys.readouterr().out
    out = run(*args)
    assert out.returncode == 0, out.stderr
    assert len(expected) > 2000 and out.stdout == expected
    failed = run('replay', 'no_such_bag', '--config', 'config/tank_semitrailer.yaml', '--out',
                 str(tmp_path))
    assert failed.returncode == 2 and 'no_such_bag' in failed.stderr
    assert 'no_such_bag' in (tmp_path / 'fleet.md').read_text()
