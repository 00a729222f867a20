"""The whole ``tank-slosh replay`` command from a cold process, with and without the model cache.

A 10 s synthetic drive (200 Hz IMU, MCAP) is replayed by the command a user runs
(``tank-slosh replay BAG --config config/tank_semitrailer.yaml --out DIR --no-plots``) in a
new process each time: imports, configuration, the liquid and roll-plane models, the replay.
Once with an empty model cache (``TANK_SLOSH_CACHE`` a new empty folder: every slosh model
built by FEM and polygon clipping: the baseline, in the same run) and once with the cache
the first run left.  Each figure is the best of three (the machine is shared).
"""

import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchmarks._table import Row
from tank_slosh_ros.bag.synth import write_synthetic_bag
from tank_slosh_ros.config import load_config, shipped_config

DRIVE = {'manoeuvre': 'steady_turn', 'overrides': {'duration': 10.0, 'radius': 100.0}}


def _timed(command: list[str], env: dict[str, str]) -> float:
    start = time.perf_counter()
    subprocess.run(command, env=env, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - start


def main() -> list[Row]:
    config_path = shipped_config('tank_semitrailer.yaml')
    work = Path(tempfile.mkdtemp(prefix='bench_model_cache_'))
    try:
        return _measure(config_path, work)
    finally:
        shutil.rmtree(work, ignore_errors=True)


def _measure(config_path: Path, work: Path) -> list[Row]:
    drive = work / 'drive'
    write_synthetic_bag(load_config(config_path), DRIVE['manoeuvre'], drive,
                        overrides=DRIVE['overrides'], imu_rate=200.0)
    replay = [sys.executable, '-m', 'tank_slosh_ros.cli', 'replay', str(drive), '--config',
              str(config_path), '--out', str(work / 'out'), '--no-plots', '--overwrite']
    env = dict(os.environ, TANK_SLOSH_CACHE=str(work / 'warm'))
    cold, warm = [], []
    for k in range(3):
        cold.append(_timed(replay, dict(os.environ, TANK_SLOSH_CACHE=str(work / f'cold{k}'))))
        warm.append(_timed(replay, env))         # the first one fills work/warm
    t_cold, t_warm = min(cold), min(warm)
    print(f'whole command, 10 s drive: empty model cache {t_cold:.2f} s, warm {t_warm:.2f} s '
          f'({t_warm / t_cold:.2f} x)')
    return [Row('model cache', 'replay command, 10 s drive, warm model cache',
                f'{t_warm:.2f} s', f'empty cache {t_cold:.2f} s ({t_warm / t_cold:.2f} x)')]


if __name__ == '__main__':
    main()
