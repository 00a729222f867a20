"""numba's cache when the package is installed read-only: seeded from the install's own.

The kernels are ``numba.njit(cache=True)``.  numba keeps their machine code beside the source
in ``__pycache__`` when that folder is writable, and otherwise in the user's cache
(``$XDG_CACHE_HOME/numba`` or ``~/.cache/numba``, a folder per source folder), where a user
who did not compile them finds nothing and compiles for 40-60 s.  A colcon or pip install
that ran ``tank-slosh compile`` as its builder has the code in its ``__pycache__``; when that
prefix is then read-only to the user (an install in ``/opt``, a read-only image), ``seed``
copies the compiled files of one kernel module into the user's cache before numba looks for
them, so the first start loads them.  The copies are numba's own files: its index checks the
source's hash and numba's version on load, so a stale or foreign copy is recompiled, never
used.

numba internals relied on (numba fenced below 0.69; ``test/test_numba_cache.py`` names and
checks each): ``numba.core.caching.UserWideCacheLocator`` gives the user cache folder of a
source file (``get_cache_path``), and the cache files are ``<module>.<qualname>-<line>.py<XY>
.nbi`` / ``.nbc``, the same names in any location.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

__all__ = ['seed', 'user_cache_path', 'writable']


def writable(folder: Path) -> bool:
    """Whether numba can keep its cache in ``folder`` (it creates it, then writes a file)."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=folder).close()
    except OSError:
        return False
    return True


def user_cache_path(source: Path) -> Path:
    """The folder numba uses for ``source``'s kernels when its ``__pycache__`` is read-only."""
    from numba.core.caching import UserWideCacheLocator

    return Path(UserWideCacheLocator(seed, str(source)).get_cache_path())


def seed(module_file: str) -> int:
    """Copy ``module_file``'s compiled kernels into the user's cache if numba needs them there.

    Call it before the module's ``numba.njit(cache=True)`` decorations run (numba picks the
    cache folder of each function when it is decorated).  Nothing happens when the install's
    ``__pycache__`` is writable (numba uses it), when ``NUMBA_CACHE_DIR`` is set (the user
    chose), or when the files are already there.

    Returns:
        The number of files copied.
    """
    source = Path(module_file).resolve()
    tree = source.parent / '__pycache__'
    if os.environ.get('NUMBA_CACHE_DIR') or writable(tree):
        return 0
    built = sorted(tree.glob(f'{source.stem}.*.nb[ic]')) if tree.is_dir() else []
    if not built:
        return 0
    target = user_cache_path(source)
    copied = 0
    for path in built:
        dest = target / path.name
        if dest.exists():
            continue
        try:
            target.mkdir(parents=True, exist_ok=True)
            tmp = target / f'.{path.name}.{os.getpid()}.tmp'
            shutil.copyfile(path, tmp)
            os.replace(tmp, dest)              # never a half-written file under numba's name
        except OSError:
            return copied                      # no user cache: numba compiles, as without us
        copied += 1
    return copied
