"""``model_cache``: results kept on disk, checked on load, rebuilt when damaged or stale."""

from __future__ import annotations

import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tank_slosh_ros import model_cache
from tank_slosh_ros.config import load_config
from tank_slosh_ros.physics.slosh import TankSlosh

CONFIG = Path(__file__).resolve().parents[1] / 'config' / 'tank_semitrailer.yaml'


@pytest.fixture
def folder(tmp_path, monkeypatch) -> Path:
    monkeypatch.setenv(model_cache.CACHE_ENV, str(tmp_path / 'cache'))
    return tmp_path / 'cache'


def _counting(value):
    calls = []

    def build():
        calls.append(1)
        return value

    return build, calls


def test_a_result_is_built_once_then_loaded(folder: Path):
    build, calls = _counting({'omega': 1.25, 'path': [0.0, 0.1]})
    first = model_cache.load_or_build('demo', ('section', 0.6), build)
    again = model_cache.load_or_build('demo', ('section', 0.6), build)
    other = model_cache.load_or_build('demo', ('section', 0.7), build)
    assert first == again == other and len(calls) == 2
    assert len(list(folder.glob('demo-*.pkl'))) == 2
    assert not list(folder.glob('.*.tmp'))                    # renamed into place


@pytest.mark.parametrize('damage', ['flip', 'truncate', 'empty', 'foreign'])
def test_a_damaged_file_is_rebuilt_and_replaced(folder: Path, damage: str):
    build, calls = _counting([1.0, 2.0, 3.0])
    model_cache.load_or_build('demo', (1,), build)
    (path,) = folder.glob('demo-*.pkl')
    data = path.read_bytes()
    path.write_bytes({'flip': data[:-1] + bytes([data[-1] ^ 1]), 'truncate': data[:-5],
                      'empty': b'', 'foreign': pickle.dumps([9.0])}[damage])
    assert model_cache.load_or_build('demo', (1,), build) == [1.0, 2.0, 3.0]
    assert len(calls) == 2
    assert model_cache.load_or_build('demo', (1,), build) == [1.0, 2.0, 3.0]
    assert len(calls) == 2                                    # the replacement is valid


def test_a_code_change_is_a_different_entry(folder: Path, monkeypatch):
    build, calls = _counting('v1')
    model_cache.load_or_build('demo', (1,), build)
    monkeypatch.setattr(model_cache, 'code_fingerprint', lambda: b'another version')
    model_cache.load_or_build('demo', (1,), build)
    assert len(calls) == 2 and len(list(folder.glob('demo-*.pkl'))) == 2


def test_an_unwritable_or_disabled_cache_only_builds(tmp_path, monkeypatch):
    blocker = tmp_path / 'a_file'
    blocker.write_text('not a folder')
    for where in (str(blocker / 'cache'), ''):
        monkeypatch.setenv(model_cache.CACHE_ENV, where)
        build, calls = _counting(42)
        assert model_cache.load_or_build('demo', (1,), build) == 42
        assert model_cache.load_or_build('demo', (1,), build) == 42
        assert len(calls) == 2
    assert blocker.read_text() == 'not a folder'


def test_default_folder_follows_xdg(monkeypatch, tmp_path):
    monkeypatch.delenv(model_cache.CACHE_ENV, raising=False)
    monkeypatch.setenv('XDG_CACHE_HOME', str(tmp_path))
    assert model_cache.cache_dir() == tmp_path / 'tank_slosh_ros' / 'models'


def test_a_cached_tank_model_is_the_one_built(folder: Path):
    """The semitrailer's three compartments: the model loaded from disk pickles to the same
    bytes as one built now (every array and float equal), and the files are the ones the
    estimator's liquid model and the predictor's roll plane use."""
    from tank_slosh_ros.estimator import liquid

    tank = load_config(CONFIG).tank
    liquid._tank_slosh.cache_clear()
    built = liquid._tank_slosh(tank)
    liquid._tank_slosh.cache_clear()
    loaded = liquid._tank_slosh(tank)
    assert loaded is not built
    fresh = TankSlosh.from_tank(tank)
    assert pickle.dumps(loaded, protocol=5) == pickle.dumps(fresh, protocol=5)
    assert len(list(folder.glob('tank_slosh-*.pkl'))) == 1


def test_a_cached_equilibrium_path_is_the_one_built(folder: Path):
    """The predictor's equilibrium table comes from the cache as built (every array equal)."""
    from tank_slosh_ros.estimator import prediction
    from tank_slosh_ros.physics import rollover

    config = load_config(CONFIG)
    prediction._equilibria.cache_clear()
    built = prediction._equilibria(config.vehicle, config.tank)
    prediction._equilibria.cache_clear()
    loaded = prediction._equilibria(config.vehicle, config.tank)
    assert loaded is not built
    fresh = rollover.equilibrium_path(config.vehicle, config.tank,
                                      step=prediction._EQUILIBRIUM_STEP)
    assert pickle.dumps(loaded, protocol=5) == pickle.dumps(built, protocol=5)
    assert np.array_equal(loaded['a_y'], fresh['a_y'])
    assert len(list(folder.glob('equilibrium_path-*.pkl'))) == 1


def test_a_warm_cache_leaves_the_model_building_code_unimported(folder: Path):
    """Issue 15's imports on demand: with the cache filled, an estimator (the node's start,
    each replay) imports none of the FEM, the root finders, the splines or the plots.

    The first process fills the cache; the second, fresh, builds the same estimator and lists
    what it imported of them.  scipy.linalg stays: numba's own import loads it (its check for
    a BLAS), so it is not listed.
    """
    code = (
        'import sys\n'
        'from tank_slosh_ros.config import load_config\n'
        'from tank_slosh_ros.estimator.warm_up import warm_up_block\n'
        f'warm_up_block(load_config({str(CONFIG)!r}))\n'
        'heavy = ("skfem", "triangle", "shapely", "matplotlib", "scipy.optimize", '
        '"scipy.interpolate", "scipy.integrate", "scipy.sparse", '
        '"tank_slosh_ros.physics.modes", "tank_slosh_ros.physics._fem3d")\n'
        'print(sorted(m for m in sys.modules if m.startswith(heavy)))\n')
    runs = [subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                           timeout=600, check=False) for _ in range(2)]
    for run in runs:
        assert run.returncode == 0, run.stderr
    assert runs[0].stdout.strip() != '[]'    # the build needed them: the check can fail
    assert runs[1].stdout.strip() == '[]'
