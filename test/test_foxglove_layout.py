"""``docs/foxglove_layout.json``: every panel's message path reads a field of a result bag.

The layout is for a result bag of ``replay`` (and a live session through a bridge). Each
Foxglove message path ``/topic.field.field[index]`` is resolved here on the first message of
its topic in a real result bag, deserialised with rosbags, and must give a number; the 3D
panel's ``/slosh/markers`` is the live node's ``MarkerArray`` (result bags do not hold it).
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Any

import pytest
from rosbags.highlevel import AnyReader
from test_bag_helpers import synth_bag

from tank_slosh_ros.cli import main

ROOT = Path(__file__).resolve().parents[1]
LAYOUT = ROOT / 'docs' / 'foxglove_layout.json'
CONFIG = ROOT / 'config' / 'tank_semitrailer.yaml'
_PATH = re.compile(r'^(/[A-Za-z0-9_/]+?)((?:\.[A-Za-z_]\w*|\[\d+\])*)$')


def _leaves(node: Any) -> list[str]:
    if isinstance(node, str):
        return [node]
    return _leaves(node['first']) + _leaves(node['second'])


def _message_paths(config_by_id: dict[str, Any]) -> list[str]:
    paths = []
    for panel, cfg in config_by_id.items():
        kind = panel.split('!')[0]
        if kind in ('Plot', 'StateTransitions'):
            paths += [p['value'] for p in cfg['paths']]
        elif kind == 'Indicator':
            paths.append(cfg['path'])
        elif kind == 'RawMessages':
            paths.append(cfg['topicPath'])
    return paths


def _resolve(msg: Any, fields: str) -> Any:
    for name, index in re.findall(r'\.(\w+)|\[(\d+)\]', fields):
        msg = getattr(msg, name) if name else msg[int(index)]
    return msg


@pytest.fixture(scope='module')
def result_bag(tmp_path_factory) -> Path:
    bag = synth_bag(tmp_path_factory, 'severe')
    out = tmp_path_factory.mktemp('foxglove') / 'run'
    assert main(['replay', str(bag), '--config', str(CONFIG), '--out', str(out),
                 '--no-plots']) == 0
    return out / bag.name / f'{bag.name}_result'


def test_layout_panels_and_tree_agree():
    layout = json.loads(LAYOUT.read_text())
    assert sorted(_leaves(layout['layout'])) == sorted(layout['configById'])
    # the 3D panel draws the node's slosh/markers (test_node.py checks what it publishes)
    panels = [c for k, c in layout['configById'].items() if k.startswith('3D!')]
    assert [list(p['topics']) for p in panels] == [['/slosh/markers']]
    assert panels[0]['followTf'] == 'base_link'


def test_every_message_path_reads_a_field_of_a_result_bag(result_bag: Path):
    layout = json.loads(LAYOUT.read_text())
    paths = _message_paths(layout['configById'])
    assert len(paths) >= 7
    wanted: dict[str, list[str]] = {}
    for path in paths:
        match = _PATH.match(path)
        assert match, f'not a message path: {path}'
        wanted.setdefault(match[1], []).append(match[2])
    with AnyReader([result_bag]) as reader:
        conns = {c.topic: c for c in reader.connections}
        assert set(wanted) <= set(conns), set(wanted) - set(conns)
        first: dict[str, Any] = {}
        for conn, _, raw in reader.messages([conns[t] for t in wanted]):
            first.setdefault(conn.topic, reader.deserialize(raw, conn.msgtype))
            if len(first) == len(wanted):
                break
    for topic, field_paths in wanted.items():
        for fields in field_paths:
            value = _resolve(first[topic], fields)
            if fields.endswith(']'):       # RawMessages: a whole status
                assert hasattr(value, 'level'), (topic, fields)
            else:
                assert isinstance(value, int | float) and not isinstance(value, bool), \
                    (topic, fields, value)
    state = first['/rollover/state']
    assert state.header.frame_id == 'base_link' and -1.0 <= state.vector.x <= 1.0
    assert state.vector.y > 0.0 or math.isinf(state.vector.y)
