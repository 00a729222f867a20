"""``tank-slosh compile``: fill numba's cache with every kernel, so that no command compiles.

The estimator's and the physics' kernels are ``numba.njit(cache=True)``: compiled at their
first call and kept in numba's cache (the package's ``__pycache__`` when writable, else a user
cache directory such as ``~/.cache/numba``).  From a cold cache that first call costs 40-60 s,
which would land on the monitor's first start after an install (issue 13).  ``make install``
runs this command once; after a ``colcon build`` or a ``pip install`` run it once while the
install is writable (``ros2 run tank_slosh_ros tank-slosh compile`` or ``tank-slosh compile``):
a user to whom the install is read-only then gets the compiled kernels copied into their own
cache on the first start (``numba_cache``).
"""

from __future__ import annotations

import argparse
import time

__all__ = ['DESCRIPTION', 'HELP', 'add_arguments', 'run']

HELP = 'compile every numba kernel into its cache (once after installing)'
DESCRIPTION = (
    "Compile the estimator's and the physics' numba kernels into numba's cache, so that the "
    "monitor's first start, replay and simulate load them instead of compiling for 40-60 s: "
    "a 1 s steady turn through the estimator of each shipped vehicle configuration (sample by "
    "sample as the monitor runs it, and as one block as replay does), and a "
    "2 s J-turn through the coupled simulation. Run once after installing, while the install "
    "is writable (make install does); users to whom it is read-only get the compiled kernels "
    "copied into their own cache on their first start.")

CONFIGS = ('tank_semitrailer.yaml', 'paper_truck.yaml')
"""Shipped configurations warmed: an articulated and a rigid vehicle (their code paths
differ; the kernels' argument types do not depend on anything else in a configuration)."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``tank-slosh compile`` takes no options."""


def run(args: argparse.Namespace) -> int:
    """Compile (or load) every kernel; print what took how long; exit status 0."""
    from tank_slosh_ros.config import load_config, shipped_config
    from tank_slosh_ros.estimator.warm_up import warm_up_block, warm_up_estimator
    from tank_slosh_ros.physics import manoeuvres
    from tank_slosh_ros.physics.simulate import simulate

    start = time.perf_counter()
    for name in CONFIGS:
        t0 = time.perf_counter()
        config = load_config(shipped_config(name))
        warm_up_estimator(config)
        warm_up_block(config)
        simulate(config.require_vehicle(), config.tank,
                 manoeuvres.j_turn(speed=15.0, angle=0.02, start=0.5, duration=2.0))
        print(f'{name}: estimator and simulation kernels ready in '
              f'{time.perf_counter() - t0:.1f} s', flush=True)
    print(f'all kernels compiled or loaded from the cache in {time.perf_counter() - start:.1f} s')
    return 0
