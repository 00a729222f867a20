"""Slosh models built once per geometry, on disk, shared by every process.

A compartment's slosh model (the section's C.G. locus by polygon clipping, the FEM modes that
place the pendulum's hinge and give its inertia ratio) takes 0.1-1 s per distinct fill: a
cold process paid ~4 s for the shipped semitrailer's three compartments and its predictor
before its first IMU sample (issue 15).  These are pure functions of their arguments, so
``load_or_build`` keeps their results as pickles in the cache folder:

    $TANK_SLOSH_CACHE, else $XDG_CACHE_HOME/tank_slosh_ros/models,
    else ~/.cache/tank_slosh_ros/models

one file per result, named by a SHA-256 of its kind, its pickled key (the section, fill,
length, density and damping: everything the result depends on), the package version and the
source text of the modules that compute it (``tank_slosh_ros/physics/*.py``), so a change of
code or arguments is a different file.  A file holds that digest and a SHA-256 of its
payload; one that does not match or does not unpickle is built again and replaced.  Files are
written to a temporary name and renamed into place (atomic on POSIX): concurrent processes at
worst build the same entry twice.  Deleting the folder is always safe.  Where the folder
cannot be created or written the result is built and kept in memory only.

The files are pickles: load them only from a folder that you own (as numba's cache).
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import hashlib
import os
import pickle
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

__all__ = ['CACHE_ENV', 'cache_dir', 'load_or_build']

T = TypeVar('T')

CACHE_ENV = 'TANK_SLOSH_CACHE'
"""Environment variable naming the cache folder (empty: no disk cache)."""

_MAGIC = b'tank_slosh_ros model cache 1\n'


def cache_dir() -> Path | None:
    """The cache folder (not created here), or ``None`` if ``$TANK_SLOSH_CACHE`` is empty."""
    env = os.environ.get(CACHE_ENV)
    if env is not None:
        return Path(env) if env else None
    base = os.environ.get('XDG_CACHE_HOME') or str(Path.home() / '.cache')
    return Path(base) / 'tank_slosh_ros' / 'models'


@functools.cache
def code_fingerprint() -> bytes:
    """SHA-256 of the package version and the physics modules' source text."""
    from tank_slosh_ros import __version__

    digest = hashlib.sha256(__version__.encode())
    for path in sorted((Path(__file__).parent / 'physics').glob('*.py')):
        digest.update(path.name.encode() + b'\0' + path.read_bytes())
    return digest.digest()


def _canonical(value: Any) -> Any:
    """``value`` as plain tuples, strings and numbers: the same bytes whenever it is the same.

    A dataclass by its fields only (not the ``cached_property`` values its ``__dict__``
    gathers as it is used), an array by dtype, shape and bytes, a float by its hex digits.

    Raises:
        TypeError: For a value of another kind (then there is no disk cache for it).
    """
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return (type(value).__qualname__,
                tuple((f.name, _canonical(getattr(value, f.name)))
                      for f in dataclasses.fields(value)))
    if isinstance(value, np.ndarray):
        return ('ndarray', value.dtype.str, value.shape, np.ascontiguousarray(value).tobytes())
    if isinstance(value, tuple | list):
        return (type(value).__name__, tuple(_canonical(v) for v in value))
    if isinstance(value, float | np.floating):
        return float(value).hex()
    if value is None or isinstance(value, bool | int | str):
        return value
    raise TypeError(f'no canonical form for {type(value).__name__}')


def _digest(kind: str, key: tuple) -> str | None:
    try:
        canonical = pickle.dumps(_canonical(key), protocol=5)
    except TypeError:   # an argument of a kind with no canonical form: no disk cache
        return None
    return hashlib.sha256(code_fingerprint() + kind.encode() + b'\0' + canonical).hexdigest()


def _load(path: Path, digest: str) -> tuple[bool, Any]:
    """``(True, value)`` from a valid cache file, else ``(False, None)``."""
    try:
        data = path.read_bytes()
    except OSError:
        return False, None
    head = _MAGIC + digest.encode() + b'\n'
    body = data[len(head) + 32:]
    if not data.startswith(head) or hashlib.sha256(body).digest() != data[len(head):len(head)
                                                                           + 32]:
        return False, None
    try:
        return True, pickle.loads(body)
    except Exception:   # a class that changed shape without a code change seen here
        return False, None


def _store(folder: Path, path: Path, digest: str, value: Any) -> None:
    """Write ``value`` atomically; silently nothing if the folder is not writable."""
    try:
        body = pickle.dumps(value, protocol=5)
        folder.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=f'.{path.name}.', suffix='.tmp')
    except (OSError, pickle.PicklingError, TypeError, AttributeError):
        return
    try:
        with os.fdopen(fd, 'wb') as fh:
            fh.write(_MAGIC + digest.encode() + b'\n' + hashlib.sha256(body).digest() + body)
        os.replace(tmp, path)
    except OSError:
        with contextlib.suppress(OSError):
            os.unlink(tmp)


def load_or_build(kind: str, key: tuple, build: Callable[[], T]) -> T:
    """``build()``, or its result from the disk cache for ``(kind, key)``.

    Args:
        kind: What is built (part of the file name), e.g. ``'lateral_slosh'``.
        key: Everything the result depends on besides the code (picklable).
        build: Builds the result (picklable) when the cache has no valid one.

    Returns:
        The result.
    """
    folder = cache_dir()
    digest = _digest(kind, key) if folder is not None else None
    if folder is None or digest is None:
        return build()
    path = folder / f'{kind}-{digest[:40]}.pkl'
    hit, value = _load(path, digest)
    if hit:
        return value
    value = build()
    _store(folder, path, digest, value)
    return value
