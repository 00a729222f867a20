"""``tank-slosh record``: live topics into an MCAP bag that the bag tools read back."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from nav_msgs.msg import Odometry
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from rclpy.serialization import deserialize_message
from rosbags.highlevel import AnyReader
from sensor_msgs.msg import Imu
from std_msgs.msg import Float64
from test_node_harness import CONFIG, G, free_domain, imu_msg, odom_msg, probe_beside

from tank_slosh_ros.cli import main


def _record(args: list[str], domain: int) -> subprocess.Popen:
    env = {**os.environ, 'ROS_DOMAIN_ID': str(domain), 'PYTHONUNBUFFERED': '1'}
    return subprocess.Popen([sys.executable, '-m', 'tank_slosh_ros.cli', 'record', *args],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_record_until_a_signal_then_replay_reads_the_bag(tmp_path: Path, sig):
    """A 2 s drive (IMU at 100 Hz best effort, steering and odometry reliable at 20 Hz)
    published while ``record`` runs; the signal ends it with status 0 and a bag whose
    messages are the published ones, with their definitions, that ``replay`` takes."""
    domain = free_domain()
    out = tmp_path / 'drive'
    proc = _record(['--out', str(out), '--topics', 'imu/data', 'steering_angle', 'odom',
                    'rollover/ltr'], domain)
    # the messages as sent; compared after deserialising (CDR leaves its alignment padding
    # unspecified: serialize_message's holds stray bytes where the wire's holds zeros)
    sent: dict[str, list] = {'/imu/data': [], '/steering_angle': [], '/odom': []}
    with probe_beside(proc, domain) as (probe, executor):
        imu = probe.create_publisher(Imu, 'imu/data', qos_profile_sensor_data)
        steer = probe.create_publisher(Float64, 'steering_angle', QoSProfile(depth=10))
        odom = probe.create_publisher(Odometry, 'odom', QoSProfile(depth=10))
        end = time.monotonic() + 30.0
        while any(p.get_subscription_count() < 1 for p in (imu, steer, odom)):
            assert time.monotonic() < end and proc.poll() is None, proc.communicate()
            executor.spin_once(timeout_sec=0.05)
        for k in range(200):
            t = 1.0 + 0.01 * k
            msg = imu_msg(t, f=(0.0, 1.0, G), w=(0.0, 0.0, 0.1))
            imu.publish(msg)
            sent['/imu/data'].append(msg)
            if k % 5 == 0:
                s, o = Float64(data=0.01), odom_msg(t, 10.0)
                steer.publish(s)
                odom.publish(o)
                sent['/steering_angle'].append(s)
                sent['/odom'].append(o)
            executor.spin_once(timeout_sec=0.01)
        time.sleep(0.5)
        proc.send_signal(sig)
        stdout, stderr = proc.communicate(timeout=30)
    assert proc.returncode == 0, stderr
    assert 'Traceback' not in stderr
    assert f'wrote {out}' in stdout and '/rollover/ltr  x0  (no publisher seen)' in stdout
    assert sorted(p.name for p in tmp_path.iterdir()) == ['drive']   # no temporary left
    kinds = {'/imu/data': Imu, '/steering_angle': Float64, '/odom': Odometry}
    with AnyReader([out]) as reader:
        assert {c.topic for c in reader.connections} == set(sent)
        assert all(c.msgdef.data for c in reader.connections)           # definitions embedded
        got: dict[str, list] = {t: [] for t in sent}
        for conn, _, raw in reader.messages():
            got[conn.topic].append(deserialize_message(bytes(raw), kinds[conn.topic]))
    assert got['/steering_angle'] == sent['/steering_angle']            # reliable: all
    assert got['/odom'] == sent['/odom']
    imu_got = got['/imu/data']                                          # best effort: in order
    assert len(imu_got) >= 0.95 * len(sent['/imu/data'])
    stamps = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in imu_got]
    assert stamps == sorted(stamps)
    assert all(m in sent['/imu/data'] for m in imu_got)
    assert main(['replay', str(out), '--config', str(CONFIG), '--out', str(tmp_path / 'r'),
                 '--no-plots']) == 0


def test_record_refuses_an_existing_bag_and_bad_names(tmp_path: Path, capsys):
    (tmp_path / 'there').mkdir()
    for args, needle in (
            (['--out', str(tmp_path / 'there'), '--duration', '0.1'], 'exists'),
            (['--out', str(tmp_path / 'x'), '--topics', 'bad name!', '--duration', '0.1'],
             'not a valid ROS 2 topic name'),
            (['--out', str(tmp_path / 'y'), '--duration', '-1'], '--duration must be')):
        assert main(['record', *args]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and needle in err[0], err
    assert sorted(p.name for p in tmp_path.iterdir()) == ['there']
