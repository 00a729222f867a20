"""``colcon build`` of a copy of the package: the ament_python layout that ``ros2 run`` needs.

Needs colcon-core, colcon-ros and ros-jazzy-ament-package in the interpreter's environment (the
Makefile installs them from the requirements file). The copy leaves out ``.venv``: colcon would
otherwise also find the ``package.xml`` files that the PyPI ROS wheels put inside it.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = 'tank_slosh_ros'
_LEAVE_OUT = shutil.ignore_patterns(
    '.venv', '.git', 'build', 'install', 'log', 'demo_output', 'figures_output',
    '__pycache__', '.pytest_cache', '.ruff_cache', '.hypothesis', '*.egg-info')


@pytest.mark.slow
def test_colcon_build_installs_the_monitor_and_the_configs(tmp_path: Path):
    colcon = Path(sys.executable).parent / 'colcon'
    assert colcon.is_file(), 'colcon is not installed: pip install colcon-core colcon-ros ' \
        'ros-jazzy-ament-package'
    src = tmp_path / 'ws' / 'src' / PACKAGE
    shutil.copytree(ROOT, src, ignore=_LEAVE_OUT)
    ws = tmp_path / 'ws'
    build = subprocess.run([str(colcon), 'build', '--base-paths', 'src'], cwd=ws,
                           capture_output=True, text=True, timeout=300)
    assert build.returncode == 0, build.stdout + build.stderr
    assert f'Finished <<< {PACKAGE}' in build.stdout

    prefix = ws / 'install' / PACKAGE
    monitor = prefix / 'lib' / PACKAGE / 'monitor'     # ros2 run tank_slosh_ros monitor
    assert monitor.is_file() and os.access(monitor, os.X_OK)
    console = prefix / 'lib' / PACKAGE / 'tank_slosh_monitor'
    assert console.is_file() and os.access(console, os.X_OK)
    assert not (prefix / 'bin' / 'monitor').exists()
    shipped = sorted(p.name for p in (ROOT / 'config').glob('*.yaml'))
    installed = sorted(p.name for p in (prefix / 'share' / PACKAGE / 'config').glob('*.yaml'))
    assert shipped and installed == shipped
    assert (prefix / 'share' / 'ament_index' / 'resource_index' / 'packages' / PACKAGE).is_file()
    assert (prefix / 'share' / PACKAGE / 'package.xml').is_file()
    assert sorted(p.name for p in (prefix / 'share' / PACKAGE / 'launch').iterdir()) == [
        'monitor.launch.py', 'monitor.launch.xml']

    # the installed script runs the installed copy of the package (not the checkout)
    site = next((prefix / 'lib').glob('python3*/site-packages'))
    # as a sourced workspace: python3 on PATH is the one ROS runs on (monitor's shebang)
    env = dict(os.environ, PYTHONPATH=str(site), AMENT_PREFIX_PATH=str(prefix),
               PATH=f'{Path(sys.executable).parent}{os.pathsep}{os.environ["PATH"]}')
    probe = subprocess.run(
        [sys.executable, '-c', 'import tank_slosh_ros, ament_index_python.packages as a; '
         'print(tank_slosh_ros.__file__); print(a.get_package_share_directory('
         f'"{PACKAGE}"))'], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60)
    assert probe.returncode == 0, probe.stderr
    module, share = probe.stdout.split()
    assert Path(module).is_relative_to(site)
    assert Path(share) == prefix / 'share' / PACKAGE
    run = subprocess.run([str(monitor), '--help'], cwd=tmp_path, env=env, capture_output=True,
                         text=True, timeout=60)
    assert run.returncode == 0, run.stderr
    assert 'usage: tank-slosh monitor' in run.stdout and '--params-file' in run.stdout
    assert '--lifecycle' in run.stdout
