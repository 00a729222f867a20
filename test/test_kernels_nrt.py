"""The private numba option ``_nrt=False`` of the leaf kernels, checked as numba compiles them.

``physics._kernels._jit_leaf``, ``estimator._kernels._jit_leaf`` and
``estimator._block._jit_leaf`` compile without numba's reference counting (numba's private flag
``_nrt``, numba >= 0.60 and < 0.69 in setup.py).  That
is sound only for a function that allocates nothing (numba refuses to compile an allocation
then) and returns no array (the caller would own a reference it was never given; nothing
would refuse that).  This test compiles every kernel afresh (an empty ``NUMBA_CACHE_DIR``, so
numba keeps its typing), runs the node's warm-up and a short simulation, and reads the return
type of every leaf kernel from its own overloads and from every call site in the compiled
callers (numba's ``type_annotation.calltypes``, which cached results do not carry).  It fails
loudly if the flag disappears, if a leaf kernel returns an array, or if a leaf kernel is not
exercised at all (then nothing was checked).  A fresh compile takes a minute: slow suite.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

_SCRIPT = textwrap.dedent('''
    import json
    import numba
    from numba.core import types
    from numba.core.registry import CPUDispatcher
    from tank_slosh_ros.config import load_config
    from tank_slosh_ros.estimator import _block as eb
    from tank_slosh_ros.estimator import _kernels as ek
    from tank_slosh_ros.physics import _kernels as pk
    from tank_slosh_ros.physics import manoeuvres
    from tank_slosh_ros.physics.simulate import simulate
    from tank_slosh_ros.estimator.warm_up import warm_up_block, warm_up_estimator

    config = load_config('config/tank_semitrailer.yaml')
    warm_up_estimator(config)
    warm_up_block(config)
    from tank_slosh_ros.estimator.frames import Mounting
    Mounting((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)).roll_pitch((0.0, 0.0, 0.0, 1.0))
    simulate(config.require_vehicle(), config.tank, manoeuvres.j_turn(speed=15.0, angle=0.02,
             duration=1.0))
    dispatchers = list({id(d): (f'{d.py_func.__module__}.{d.py_func.__name__}', d)
                        for m in (eb, ek, pk) for d in vars(m).values()
                        if isinstance(d, CPUDispatcher)}.values())
    leaf = {id(d.py_func): name for name, d in dispatchers
            if d.targetoptions.get('_nrt') is False}
    returns = {name: [] for name in leaf.values()}
    for name, d in dispatchers:
        for cres in d.overloads.values():
            if id(d.py_func) in leaf:
                returns[name].append(cres.signature.return_type)
            ta = cres.type_annotation
            for expr, sig in (ta.calltypes.items() if ta is not None else ()):
                if getattr(expr, 'op', None) != 'call':
                    continue
                callee = ta.typemap.get(expr.func.name)
                if isinstance(callee, types.Dispatcher) and id(callee.dispatcher.py_func) in leaf:
                    returns[leaf[id(callee.dispatcher.py_func)]].append(sig.return_type)

    def has_array(t):
        if isinstance(t, types.ArrayCompatible):
            return True
        return isinstance(t, types.BaseTuple) and any(has_array(e) for e in t.types)

    print(json.dumps({name: sorted({f'{"ARRAY " if has_array(t) else ""}{t}' for t in ts})
                      for name, ts in returns.items()}))
''')


@pytest.mark.slow
def test_no_kernel_without_reference_counting_returns_an_array(tmp_path):
    env = {**os.environ, 'NUMBA_CACHE_DIR': str(tmp_path / 'numba')}
    env.pop('NUMBA_DISABLE_JIT', None)
    proc = subprocess.run([sys.executable, '-c', _SCRIPT], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    returns = json.loads(proc.stdout.strip().splitlines()[-1])
    assert len(returns) >= 40, 'the _nrt=False kernels were not found: did the flag go?'
    unexercised = sorted(name for name, ts in returns.items() if not ts)
    assert not unexercised, f'leaf kernels never compiled here, so not checked: {unexercised}'
    arrays = {name: ts for name, ts in returns.items() if any(t.startswith('ARRAY') for t in ts)}
    assert not arrays, f'leaf kernels (_nrt=False) that return arrays: {arrays}'
