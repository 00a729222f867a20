"""``launch/monitor.launch.py`` and its XML twin, as far as a machine without ``launch`` allows.

The PyPI ROS wheels have no ``launch`` / ``launch_ros`` (docs/design_notes.md §7), so the
launch files are read here as source: the Python one with ``ast``, the XML one with
ElementTree.  Both must declare the same arguments with the same defaults, start the console
script ``monitor`` of this package with the remappings of its inputs, and the command line
that ``launch_ros`` builds from them (executable, the ``arguments``, then ``--ros-args`` with
the node name, namespace, parameter files and remappings) is run here for real.
"""

from __future__ import annotations

import ast
import os
import signal
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from test_node_harness import CONFIG, await_outputs, free_domain, probe_beside

ROOT = Path(__file__).resolve().parents[1]
LAUNCH = ROOT / 'launch'
ARGUMENTS = {'params_file': 'config/tank_semitrailer.yaml', 'namespace': '',
             'use_sim_time': 'false', 'imu_topic': 'imu/data',
             'steering_topic': 'steering_angle', 'odom_topic': 'odom', 'log_level': 'info',
             'lifecycle': 'false', 'autostart': 'true'}
"""Each argument and its default (``params_file``: the end of its path)."""
REMAPS = {'imu/data': 'imu_topic', 'steering_angle': 'steering_topic', 'odom': 'odom_topic'}


def _python_launch() -> tuple[dict[str, str], dict[str, ast.expr]]:
    """The declared arguments (name -> default as source text) and the Node's keywords."""
    tree = ast.parse((LAUNCH / 'monitor.launch.py').read_text())
    args, node = {}, {}
    for call in ast.walk(tree):
        if not isinstance(call, ast.Call) or not isinstance(call.func, ast.Name):
            continue
        keywords = {k.arg: k.value for k in call.keywords}
        if call.func.id == 'DeclareLaunchArgument':
            default = keywords['default_value']
            args[ast.literal_eval(call.args[0])] = (
                ast.literal_eval(default) if isinstance(default, ast.Constant)
                else ast.unparse(default))
        elif call.func.id == 'Node':
            node = keywords
    return args, node


def test_python_and_xml_declare_the_same_arguments_and_defaults():
    args, node = _python_launch()
    assert set(args) == set(ARGUMENTS)
    for name, default in ARGUMENTS.items():
        if name == 'params_file':
            assert "'config', 'tank_semitrailer.yaml'" in args[name]
        else:
            assert args[name] == default, name
    assert ast.literal_eval(node['package']) == 'tank_slosh_ros'
    assert ast.literal_eval(node['executable']) == 'monitor'
    remaps = {ast.literal_eval(t.elts[0]): ast.literal_eval(t.elts[1].args[0])
              for t in node['remappings'].elts}
    assert remaps == REMAPS
    xml = ET.parse(LAUNCH / 'monitor.launch.xml').getroot()
    xml_args = {a.get('name'): a.get('default') for a in xml.iter('arg')}
    assert set(xml_args) == set(ARGUMENTS)
    for name, default in ARGUMENTS.items():
        assert xml_args[name].endswith(default) if name == 'params_file' \
            else xml_args[name] == default, name
    (xml_node,) = xml.iter('node')
    assert (xml_node.get('pkg'), xml_node.get('exec')) == ('tank_slosh_ros', 'monitor')
    assert {r.get('from'): r.get('to') for r in xml_node.iter('remap')} == {
        k: f'$(var {v})' for k, v in REMAPS.items()}
    assert [ast.literal_eval(a) if isinstance(a, ast.Constant) else ast.unparse(a)
            for a in node['arguments'].elts] == [
        '--lifecycle', "LaunchConfiguration('lifecycle')", '--autostart',
        "LaunchConfiguration('autostart')", '--ros-args', '--log-level',
        "LaunchConfiguration('log_level')"]
    assert xml_node.get('args') == ('--lifecycle $(var lifecycle) --autostart $(var autostart) '
                                    '--ros-args --log-level $(var log_level)')
    setup = (ROOT / 'setup.py').read_text()
    assert "('lib/tank_slosh_ros', ['scripts/monitor'])" in setup  # ros2 run ... monitor
    assert "glob('launch/*.launch.*')" in setup          # installed to share/<pkg>/launch


@pytest.mark.parametrize('lifecycle', ['false', 'true'])
def test_the_command_line_the_launch_file_builds_runs(tmp_path: Path, lifecycle: str):
    """``namespace:=/truck1 imu_topic:=/sensors/imu log_level:=warn use_sim_time:=false``
    (``lifecycle:=true``: the managed node, autostarted), as launch_ros runs it: outputs under
    the namespace from the remapped IMU, exit 0 on SIGINT."""
    domain = free_domain()
    sim_time = tmp_path / 'use_sim_time.yaml'     # launch_ros writes a dict parameter so
    sim_time.write_text('/**:\n  ros__parameters:\n    use_sim_time: false\n')
    command = [sys.executable, '-m', 'tank_slosh_ros.cli', 'monitor',
               '--lifecycle', lifecycle, '--autostart', 'true',        # the Node's arguments
               '--ros-args', '--log-level', 'warn',
               '--ros-args', '-r', '__node:=tank_slosh_monitor', '-r', '__ns:=/truck1',
               '--params-file', str(CONFIG), '--params-file', str(sim_time),
               '-r', 'imu/data:=/sensors/imu', '-r', 'steering_angle:=steering_angle',
               '-r', 'odom:=odom']
    env = {**os.environ, 'ROS_DOMAIN_ID': str(domain), 'PYTHONUNBUFFERED': '1'}
    proc = subprocess.Popen(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)
    with probe_beside(proc, domain) as (probe, executor):
        await_outputs(proc, probe, executor, imu_topic='/sensors/imu',
                      out_topic='/truck1/rollover/ltr')
        proc.send_signal(signal.SIGINT)
        code = proc.wait(timeout=30)
        output = proc.stdout.read()
    assert code == 0, output
    assert 'Traceback' not in output
    assert '[INFO]' not in output                 # --log-level warn took effect


def test_the_readmes_launch_arguments_are_the_launch_files():
    """The README's table of launch arguments names each argument with its default."""
    text = (ROOT / 'README.md').read_text()
    table = text.split('| argument | default | meaning |\n| --- | --- | --- |\n', 1)[1]
    documented = {}
    for row in table.split('\n\n', 1)[0].splitlines():
        names, defaults = (cell.strip() for cell in row.strip('|').split('|')[:2])
        names = [n.strip('` ') for n in names.split(',')]
        values = [d.strip('` ') for d in defaults.split(',')]
        documented.update(zip(names, values if len(values) == len(names) else
                              values * len(names), strict=True))
    assert set(documented) == set(ARGUMENTS)
    for name, default in ARGUMENTS.items():
        if name == 'params_file':
            assert 'tank_semitrailer.yaml' in documented[name]
        elif default == '':
            assert documented[name] == 'none', name
        else:
            assert documented[name] == default, name
