"""A parameter file with calibrated values: the input's keys and comments kept.

ruamel.yaml's round-trip mode keeps the comments, the order and the flow style of the input;
each changed value gets an end-of-line comment naming where it came from.  The file read back
must be a valid configuration (``config.load_config``), or nothing is written.
"""

from __future__ import annotations

import contextlib
import io
import os
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from tank_slosh_ros.config import load_config
from tank_slosh_ros.errors import ConfigError

__all__ = ['write_parameter_file']


def _parameters_node(doc: Any, path: Path) -> Any:
    """The ``ros__parameters`` mapping of the file's one node entry (``/**`` or a name)."""
    entries = [v for v in doc.values() if isinstance(v, dict) and 'ros__parameters' in v] \
        if isinstance(doc, dict) else []
    if len(entries) != 1:
        raise ConfigError(f'{path}: expected one node entry with ros__parameters, found '
                          f'{len(entries)}')
    return entries[0]['ros__parameters']


def write_parameter_file(source: Path, target: Path,
                         changes: Mapping[str, tuple[float | Sequence[float], str]]) -> Path:
    """Write ``target``: ``source`` with the dotted parameters of ``changes`` replaced.

    Args:
        source: The configuration the drives were calibrated against.
        target: The file to write (atomically: a temporary file renamed).
        changes: ``name -> (new value, comment)``, e.g. ``'imu.rotation' -> ([r, p, y],
            'calibrated from drive_1, drive_2')``.

    Returns:
        ``target``.

    Raises:
        ConfigError: If ``source`` is not a single-node parameter file, or the result is not a
            valid configuration.
    """
    from ruamel.yaml import YAML
    from ruamel.yaml.comments import CommentedMap, CommentedSeq

    yaml = YAML()                 # round trip
    yaml.width = 100
    doc = yaml.load(source.read_text())
    params = _parameters_node(doc, source)
    for name, (value, comment) in changes.items():
        group, key = name.split('.', 1)
        section = params.setdefault(group, CommentedMap())
        old = section.get(key)
        if isinstance(value, int | float):
            section[key] = round(float(value), 6)
        else:
            seq = CommentedSeq([round(float(v), 7) for v in value])  # 1e-7: below a sensor's
            seq.fa.set_flow_style()
            section[key] = seq
        was = '' if old is None else f'; was {list(old) if isinstance(old, list) else old}'
        section.yaml_add_eol_comment(f'{comment}{was}', key, column=42)
    text = io.StringIO()
    yaml.dump(doc, text)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f'.{target.name}.', suffix='.tmp')
    try:
        with os.fdopen(fd, 'w') as fh:
            fh.write(text.getvalue())
        load_config(tmp)          # a valid configuration, or nothing written
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    return target
