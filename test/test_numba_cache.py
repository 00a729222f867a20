"""numba's cache of a read-only install (``tank_slosh_ros.numba_cache``).

The package's own tree is mounted read-only over itself in a private mount namespace
(``unshare -m``; root only, skipped elsewhere), as an install in ``/opt`` or a read-only image
is to the user who runs the node, and the kernels are warmed with a fresh user cache:
numba must load every kernel (``NUMBA_DEBUG_CACHE`` shows its loads and saves) and compile
none.  The numba internal the seeding relies on is checked by name.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tank_slosh_ros import numba_cache

PACKAGE = Path(numba_cache.__file__).resolve().parent
WARM = ('from tank_slosh_ros.config import load_config, shipped_config\n'
        'from tank_slosh_ros.estimator.warm_up import warm_up_estimator\n'
        "warm_up_estimator(load_config(shipped_config('tank_semitrailer.yaml')))\n")


def test_numba_user_wide_locator_is_what_seed_assumes(tmp_path, monkeypatch):
    """``numba.core.caching.UserWideCacheLocator(py_func, py_file).get_cache_path()`` is a
    folder under ``$XDG_CACHE_HOME/numba`` named after the source's folder (numba < 0.69)."""
    monkeypatch.setenv('XDG_CACHE_HOME', str(tmp_path))
    path = numba_cache.user_cache_path(PACKAGE / 'estimator' / '_kernels.py')
    assert path.is_relative_to(tmp_path / 'numba'), path
    assert path.name.startswith('estimator_'), path


def test_seed_does_nothing_where_the_tree_is_writable(tmp_path, monkeypatch):
    monkeypatch.delenv('NUMBA_CACHE_DIR', raising=False)
    source = tmp_path / 'mod.py'
    source.write_text('x = 1\n')
    (tmp_path / '__pycache__').mkdir()
    (tmp_path / '__pycache__' / 'mod.f-1.py311.nbi').write_bytes(b'index')
    monkeypatch.setenv('XDG_CACHE_HOME', str(tmp_path / 'user'))
    assert numba_cache.seed(str(source)) == 0
    assert not (tmp_path / 'user').exists()


def _can_mount_read_only() -> bool:
    if os.geteuid() != 0 or shutil.which('unshare') is None:
        return False
    probe = subprocess.run(['unshare', '-m', '--propagation', 'private', 'sh', '-c',
                            f'mount --bind {PACKAGE} {PACKAGE} && '
                            f'mount -o remount,ro,bind {PACKAGE} {PACKAGE}'],
                           capture_output=True, check=False)
    return probe.returncode == 0


def _warm(env: dict, script: str) -> tuple[list[str], list[str]]:
    """Run the warm-up; its numba cache loads and saves (``NUMBA_DEBUG_CACHE``)."""
    done = subprocess.run(script, env={**env, 'WARM': WARM}, capture_output=True, text=True,
                          timeout=600, check=False)
    assert done.returncode == 0, done.stderr[-2000:]
    log = (done.stdout + done.stderr).splitlines()
    return ([ln for ln in log if 'data loaded from' in ln],
            [ln for ln in log if 'index saved to' in ln or 'data saved to' in ln])


@pytest.mark.skipif(not _can_mount_read_only(),
                    reason='needs root and mount namespaces (unshare -m)')
def test_a_read_only_install_loads_every_kernel_and_compiles_none(tmp_path):
    """First start of a user with an empty cache on a read-only install: every kernel a
    start from the writable tree loads is loaded, from the user's cache, and none compiled."""
    env = {**os.environ, 'NUMBA_DEBUG_CACHE': '1', 'PYTHONDONTWRITEBYTECODE': '1'}
    for name in ('NUMBA_CACHE_DIR', 'TANK_SLOSH_CACHE'):
        env.pop(name, None)
    # each run its own empty user cache (the model cache lives there too)
    in_tree, saved = _warm({**env, 'XDG_CACHE_HOME': str(tmp_path / 'first')},
                           [sys.executable, '-c', WARM])
    assert in_tree and saved == [], saved[:3]        # the install's own cache, complete
    script = (f'mount --bind {PACKAGE} {PACKAGE} && '
              f'mount -o remount,ro,bind {PACKAGE} {PACKAGE} && '
              f'exec {sys.executable} -c "$WARM"')
    loaded, saved = _warm({**env, 'XDG_CACHE_HOME': str(tmp_path / 'cache')},
                          ['unshare', '-m', '--propagation', 'private', 'sh', '-c', script])
    assert saved == [], saved[:5]                   # nothing compiled
    assert len(loaded) == len(in_tree), (len(loaded), len(in_tree))
    assert all(str(tmp_path / 'cache' / 'numba') in ln for ln in loaded), loaded[:3]
