"""``tank-slosh demo``: its parts, then the whole run over live ROS 2 topics in processes."""

from __future__ import annotations

import math
import os
import re
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from tank_slosh_ros.config import load_config
from tank_slosh_ros.demo.listener import (
    Received,
    StatusChange,
    _header_stamp_ns,
    status_stamp_ns,
)
from tank_slosh_ros.demo.processes import Child, DemoError, private_ros_environment
from tank_slosh_ros.demo.results import (
    Estimated,
    Truth,
    alerts,
    estimated_outputs,
    read_truth,
)
from tank_slosh_ros.demo.scenario import (
    DEFAULT,
    Scenario,
    effective_parameters,
    write_parameter_file,
)
from tank_slosh_ros.errors import ConfigError

ROOT = Path(__file__).resolve().parents[1]

# A 4 s J-turn of the default vehicle that lifts the inner wheels at about 2 s and does not
# roll over (tank-slosh simulate with the same values): the short end-to-end case.
SHORT = ['--manoeuvre', 'j_turn', '--speed', '20', '--set', 'angle=0.04', '--set',
         'duration=4', '--set', 'start=0.5']


# --- parts ------------------------------------------------------------------------------------

def test_default_scenario_is_a_half_filled_elliptical_tank_vehicle(tmp_path: Path):
    params = effective_parameters(DEFAULT)
    assert params['tank.section'] == 'ellipse' and 'tank.side_radius' not in params
    path = write_parameter_file(tmp_path / 'c.yaml', params, comment='test\nsecond line')
    assert path.read_text().startswith('# test\n# second line\ntank_slosh_monitor:\n')
    config = load_config(path)
    assert config.tank.section.kind == 'ellipse'
    assert [c.fill for c in config.tank.compartments] == [0.5, 0.5, 0.5]
    assert config.vehicle is not None and config.vehicle.trailer is not None


def test_scenario_fill_and_config_errors(tmp_path: Path):
    with pytest.raises(ConfigError, match='--fill'):
        effective_parameters(Scenario(fill=1.5))
    tank_only = ROOT / 'config' / 'paper_tank_ellipse_2400x1800.yaml'
    with pytest.raises(ConfigError, match='tank only'):
        effective_parameters(Scenario(config=tank_only, fill=None))
    params = effective_parameters(Scenario(config=ROOT / 'config' / 'paper_truck.yaml',
                                           fill=0.3))
    assert params['tank.fill'] == [0.3]


def test_private_environment():
    env = private_ros_environment(base={'ROS_LOCALHOST_ONLY': '1', 'PATH': '/bin'})
    assert 100 <= int(env['ROS_DOMAIN_ID']) < 200
    assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    assert 'ROS_LOCALHOST_ONLY' not in env and env['PATH'] == '/bin'
    assert private_ros_environment(7, base={})['ROS_DOMAIN_ID'] == '7'
    with pytest.raises(DemoError):
        private_ros_environment(233, base={})


def test_header_stamp_read_from_cdr():
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    t = store.types
    msg = t['geometry_msgs/msg/WrenchStamped'](
        header=t['std_msgs/msg/Header'](
            stamp=t['builtin_interfaces/msg/Time'](sec=1_704_067_203, nanosec=123_456_789),
            frame_id='base_link'),
        wrench=t['geometry_msgs/msg/Wrench'](
            force=t['geometry_msgs/msg/Vector3'](x=1.0, y=2.0, z=3.0),
            torque=t['geometry_msgs/msg/Vector3'](x=4.0, y=5.0, z=6.0)))
    for little in (True, False):
        data = bytes(store.serialize_cdr(msg, 'geometry_msgs/msg/WrenchStamped',
                                         little_endian=little))
        assert _header_stamp_ns(data) == 1_704_067_203_123_456_789


def test_status_stamp_read_exactly():
    # ros.diagnostics writes a stamp >= 1e5 s with six decimals, a smaller one (sim time) with
    # six significant digits: read as written, to the nanosecond, whatever float would round
    assert status_stamp_ns('1704067201.700000') == 1_704_067_201_700_000_000
    assert status_stamp_ns('1704067201.000005') == 1_704_067_201_000_005_000
    assert status_stamp_ns('12.345') == 12_345_000_000
    assert status_stamp_ns('1.5e+02') == 150_000_000_000
    for bad in (None, '', 'none', 'nan', 'inf', '1.7 s'):
        assert status_stamp_ns(bad) is None, bad


def _wrench_bytes(stamp_ns: int) -> bytes:
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    t = store.types
    msg = t['geometry_msgs/msg/WrenchStamped'](
        header=t['std_msgs/msg/Header'](
            stamp=t['builtin_interfaces/msg/Time'](sec=stamp_ns // 10**9,
                                                   nanosec=stamp_ns % 10**9),
            frame_id='base_link'),
        wrench=t['geometry_msgs/msg/Wrench'](
            force=t['geometry_msgs/msg/Vector3'](x=0.0, y=1.0, z=0.0),
            torque=t['geometry_msgs/msg/Vector3'](x=2.0, y=0.0, z=0.0)))
    return bytes(store.serialize_cdr(msg, 'geometry_msgs/msg/WrenchStamped'))


def test_a_level_change_is_placed_at_its_sample_not_its_arrival():
    # Outputs of 200 Hz samples arrive 2 ms after their stamps (on a receive clock 1e9 s off
    # the stamps'); the WARN raised at the sample 1.700 s into the drive arrives 160 ms late,
    # as in one run on a loaded host.  It is placed at 1.700 s, its delivery reported.
    origin, base, latency = 1_704_067_200_000_000_000, 10**18, 2_000_000
    stamps = [origin + k * 5_000_000 for k in range(400)]
    received = [Received('/slosh/wrench', s - base + latency, _wrench_bytes(s)) for s in stamps]
    raised_at = origin + 1_700_000_000
    warn = StatusChange(raised_at - base + latency + 160_000_000, 1, 0.06, 2.4, 'WARN',
                        raised_at)
    unstamped = StatusChange(stamps[0] - base + latency - 300_000_000, 3, math.nan, math.nan,
                             'no IMU sample yet')
    est = estimated_outputs(received, [unstamped, warn], origin_ns=origin)
    assert est.offset_ns == latency - base
    (t_stale, _), (t_warn, _) = est.changes
    assert t_warn == pytest.approx(1.7, abs=1e-9)      # ns integers to s: float rounding only
    assert t_stale == pytest.approx(-0.3, abs=1e-9)    # no stamp: the receive time less offset
    truth = Truth(origin, np.array([0.0, 2.0]), np.array([0.0, 0.0]), [(3.982, 'trailer right')])
    (alert,) = alerts(est, truth)
    assert alert.start == pytest.approx(1.7, abs=1e-9)
    assert alert.lead == pytest.approx(2.282, abs=1e-9)
    assert alert.delay == pytest.approx(0.160, abs=1e-9)


def _change(t: float, level: int) -> tuple[float, StatusChange]:
    return t, StatusChange(0, level, 0.5, math.inf, '')


def test_alert_lead_times_against_the_next_wheel_lift():
    truth = Truth(0, np.array([0.0, 10.0]), np.array([0.0, 0.0]),
                  [(3.0, 'trailer left'), (3.1, 'steer left'), (7.0, 'drive right')])
    empty = np.array([])
    est = Estimated(0, empty, empty, empty, empty, empty, empty, empty, [
        _change(0.0, 0), _change(1.5, 1), _change(2.5, 2), _change(4.0, 0), _change(6.0, 1),
        _change(8.0, 3)])
    found = alerts(est, truth)
    assert [(a.level, a.start, a.end) for a in found] == [
        ('WARN', 1.5, 2.5), ('ERROR', 2.5, 4.0), ('WARN', 6.0, 8.0)]
    assert [a.lead for a in found] == pytest.approx([1.5, 0.5, 1.0])
    assert [a.lift for a in found] == ['trailer left', 'trailer left', 'drive right']
    late = Estimated(0, empty, empty, empty, empty, empty, empty, empty, [_change(7.5, 2)])
    (only,) = alerts(late, truth)
    assert math.isnan(only.lead) and only.lift == '' and math.isnan(only.end)


def test_child_stop_escalates_to_kill(tmp_path: Path):
    script = tmp_path / 'stubborn.py'
    script.write_text(textwrap.dedent('''
        import signal, time
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        print('ready', flush=True)
        time.sleep(60)
    '''))
    child = Child('stubborn', [sys.executable, str(script)], env=os.environ,
                  log=tmp_path / 'log')
    end = time.monotonic() + 10
    while 'ready' not in child.log.read_text() and time.monotonic() < end:
        time.sleep(0.05)
    start = time.monotonic()
    assert child.stop(timeout=0.3) == -signal.SIGKILL
    assert time.monotonic() - start < 5 and child.proc.poll() is not None
    assert child.stop() == -signal.SIGKILL  # a second stop is harmless


# --- end to end -------------------------------------------------------------------------------

def _processes_in_domain(domain: int) -> list[int]:
    """Pids of live processes whose environment has ROS_DOMAIN_ID=<domain>."""
    needle = f'ROS_DOMAIN_ID={domain}'.encode()
    found = []
    for entry in Path('/proc').iterdir():
        if not entry.name.isdigit() or int(entry.name) == os.getpid():
            continue
        try:
            environ = (entry / 'environ').read_bytes()
            state = (entry / 'stat').read_text().split()[2]
        except OSError:
            continue
        if needle in environ.split(b'\0') and state != 'Z':
            found.append(int(entry.name))
    return found


def _run_demo(tmp_path: Path, *args: str, timeout: float) -> tuple[subprocess.CompletedProcess,
                                                                    Path, int]:
    out = tmp_path / 'demo_output'
    domain = 120 + os.getpid() % 60
    run = subprocess.run([sys.executable, '-m', 'tank_slosh_ros.cli', 'demo', '--out', str(out),
                          '--domain-id', str(domain), *args],
                         capture_output=True, text=True, timeout=timeout)
    return run, out, domain


def _check_demo(run: subprocess.CompletedProcess, out: Path, domain: int) -> None:
    from rosbags.highlevel import AnyReader

    assert run.returncode == 0, run.stdout + run.stderr
    assert 'Traceback' not in run.stderr
    for name in ('config.yaml', 'demo.png', 'summary.txt', 'monitor.log', 'player.log',
                 'drive/metadata.yaml', 'result/metadata.yaml', 'result/result.mcap'):
        assert (out / name).is_file(), name
    assert (out / 'demo.png').read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    assert not [p for p in out.iterdir() if p.name.startswith('.')]  # no temporary left
    assert _processes_in_domain(domain) == []                          # every child ended

    truth = read_truth(out / 'drive')
    assert truth.lifts, 'the drive must lift a wheel'
    first_lift = truth.lifts[0][0]
    live = [(float(m.group(1)), m.group(2)) for m in re.finditer(
        r'^  t = +([-\d.]+) s  (OK|WARN|ERROR|STALE) ', run.stdout, re.MULTILINE)]
    raised = [t for t, level in live if level in ('WARN', 'ERROR')]
    with AnyReader([out / 'drive']) as reader:
        imu = [c for c in reader.connections if c.topic == '/imu/data']
        heads = [reader.deserialize(data, c.msgtype).header.stamp
                 for c, _, data in reader.messages(imu)]
    samples = np.array([(s.sec * 10**9 + s.nanosec - truth.origin_ns) * 1e-9 for s in heads])
    # each raised level is printed at the IMU sample it was raised at (to the printed 1 ms),
    # not at its arrival (a receive time is off the samples by the latency and its jitter)
    assert all(np.min(np.abs(samples - t)) <= 0.0005 + 1e-9 for t in raised), (raised, run.stdout)
    # issue 4: a J-turn whose steering comes before its lateral acceleration warns at least
    # 0.5 s before the truth's wheel lift, over real topics between processes
    assert raised and raised[0] <= first_lift - 0.5, run.stdout
    assert 'first warning' in run.stdout and 'before the first wheel lift' in run.stdout
    # the delivery of the warnings' statuses is reported beside them (no "-0.0")
    delivery = re.search(r"^  delivery: +the warnings' statuses came ([+-][\d.]+) to "
                         r"([+-][\d.]+) ms off", run.stdout, re.MULTILINE)
    assert delivery and '-0.0' not in delivery.groups(), run.stdout
    assert 'no rollover' in run.stdout  # a near-rollover: the wheels come back down

    with AnyReader([out / 'result']) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        wrench = [c for c in reader.connections if c.topic == '/slosh/wrench']
        heads = [(t, reader.deserialize(data, c.msgtype).header.stamp)
                 for c, t, data in reader.messages(wrench)]
    logged = np.array([t for t, _ in heads])
    stamps = np.array([s.sec * 1_000_000_000 + s.nanosec for _, s in heads])
    assert set(counts) == {'/rollover/status', '/rollover/ltr', '/rollover/ttr',
                           '/rollover/state', '/slosh/wrench'}
    # every IMU sample played and answered, the last one too (the player lingers after it:
    # playback.player.LINGER)
    assert counts['/slosh/wrench'] == counts['/rollover/ltr'] == counts['/rollover/ttr'] \
        == counts['/rollover/state'] == len(samples)
    # logged on the drive's clock: each wrench at its receive time less the median latency,
    # so log - stamp has median 0 (a wall-clock log would be years off, a wrong drive origin
    # seconds), in receive order.  How far single messages stray from the median is the live
    # latency's jitter, which a loaded host sets (317 ms seen on one: issue 13), so it is not
    # bounded here; benchmarks/bench_node.py measures the latency.
    late = logged - stamps
    assert abs(np.median(late)) < 1e6, late
    assert np.all(np.diff(logged) >= 0)
    assert truth.origin_ns <= stamps[0] < stamps[-1] < truth.origin_ns + (truth.t[-1] + 1) * 1e9


def test_demo_short_drive_end_to_end(tmp_path: Path):
    run, out, domain = _run_demo(tmp_path, *SHORT, timeout=180)
    _check_demo(run, out, domain)


def test_demo_ordinary_drive_raises_nothing(tmp_path: Path):
    # The default lane change at half its speed (8 m/s: truth peak LTR about 0.24), played at
    # twice real time: no WARN or ERROR arrives.
    run, out, domain = _run_demo(tmp_path, '--speed', '8', '--rate', '2', timeout=180)
    assert run.returncode == 0, run.stdout + run.stderr
    assert _processes_in_domain(domain) == []
    assert read_truth(out / 'drive').lifts == []
    levels = re.findall(r'^  t = +[-\d.]+ s  (OK|WARN|ERROR|STALE) ', run.stdout, re.MULTILINE)
    assert levels and not {'WARN', 'ERROR'} & set(levels), run.stdout
    assert 'warnings:  none' in run.stdout


@pytest.mark.slow
def test_demo_default_drive_end_to_end(tmp_path: Path):
    run, out, domain = _run_demo(tmp_path, timeout=300)
    _check_demo(run, out, domain)
    assert 'paper_lane_change at 16 m/s' in run.stdout


def test_demo_bad_input_is_one_line(tmp_path: Path):
    for args, message in ((['--fill', '2'], '--fill'), (['--set', 'x'], '--set'),
                          (['--set', 'nope=1'], 'has no parameter nope'),
                          (['--config', str(tmp_path / 'none.yaml')], 'cannot read')):
        run, _, _ = _run_demo(tmp_path, *args, timeout=120)
        assert run.returncode == 2, (args, run.stderr)
        assert message in run.stderr and len(run.stderr.strip().splitlines()) == 1, run.stderr
