"""``tank-slosh record``: live topics into an MCAP bag that the bag tools read back."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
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


def _states(bag: Path) -> dict[int, tuple[float, float, float]]:
    """``/rollover/state`` of a bag: header stamp (ns) -> (LTR, TTR, predicted peak LTR)."""
    out = {}
    with AnyReader([bag]) as reader:
        conns = [c for c in reader.connections if c.topic == '/rollover/state']
        for conn, _, raw in reader.messages(conns):
            msg = reader.deserialize(raw, conn.msgtype)
            v = msg.vector
            out[msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec] = (
                v.x, v.y, v.z)
    return out


def _live_session(bag: Path, folder: Path) -> tuple[dict, dict]:
    """Monitor and recorder on ``/clock``, ``bag`` played into them; the live
    ``/rollover/state`` (recorded) and that of the recording's replay."""
    domain = free_domain()
    env = {**os.environ, 'ROS_DOMAIN_ID': str(domain), 'PYTHONUNBUFFERED': '1'}
    cli = [sys.executable, '-m', 'tank_slosh_ros.cli']
    sim = ['--ros-args', '-p', 'use_sim_time:=true']
    monitor = subprocess.Popen([*cli, 'monitor', '--params-file', str(CONFIG), *sim], env=env,
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    rec = folder / 'session'
    recorder = _record(['--out', str(rec), *sim], domain)
    try:
        with probe_beside(monitor, domain) as (probe, executor):
            # The recorder subscribes to a topic once it sees a publisher: offer the inputs
            # (best effort, which any player's QoS serves) and wait until both the monitor
            # and the recorder subscribe, so that no IMU sample is lost to discovery.
            offers = [probe.create_publisher(kind, topic, qos_profile_sensor_data)
                      for kind, topic in ((Imu, '/imu/data'), (Float64, '/steering_angle'),
                                          (Odometry, '/odom'))]
            end = time.monotonic() + 60.0
            while probe.count_publishers('/rollover/state') < 1 or \
                    probe.count_subscribers('/rollover/state') < 1 or \
                    any(p.get_subscription_count() < 2 for p in offers):
                assert time.monotonic() < end and monitor.poll() is None \
                    and recorder.poll() is None, 'monitor or recorder did not come up'
                executor.spin_once(timeout_sec=0.05)
            play = subprocess.run([*cli, 'play', str(bag), '--clock', '1000', '--wait-for',
                                   '/imu/data', '--delay', '2'], env=env, capture_output=True,
                                  text=True, timeout=120)
            assert play.returncode == 0, play.stderr
            time.sleep(1.0)
            recorder.send_signal(signal.SIGINT)
            rec_err = recorder.communicate(timeout=30)[1]
            assert recorder.returncode == 0, rec_err
            monitor.send_signal(signal.SIGINT)
            mon_out = monitor.communicate(timeout=30)[0]
            assert monitor.returncode == 0 and 'Traceback' not in mon_out, mon_out
    finally:
        for proc in (monitor, recorder):
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    assert main(['replay', str(rec), '--config', str(CONFIG), '--out', str(folder / 'r'),
                 '--no-plots']) == 0
    return _states(rec), _states(folder / 'r' / rec.name / f'{rec.name}_result')


def test_issue16_record_a_live_session_and_replay_reproduces_it(tmp_path: Path,
                                                                  tmp_path_factory):
    """``play --clock`` of a synthetic J-turn into a live monitor (``use_sim_time``) while
    ``record`` records both; ``replay`` of the recording gives the live outputs again.

    Same IMU bytes, stamps and estimator: every live output has a replayed one at its stamp.
    What can differ is when the headerless ``Float64`` steering and fill apply: the live node
    takes them in arrival order, stamped with its clock mapped through the newest IMU sample,
    the replay in the recorder's receive-time order (both on ``/clock``, at 1 kHz). Seen
    here: LTR and the predicted peak LTR bit for bit equal at all 301 samples, TTR within
    2e-5 s at the median and 0.1 s at most (a TTR is where the predicted LTR crosses 1, which
    one steering sample applied a step apart moves). Bounds allow for a loaded host: LTR
    within 0.01 (1e-3 at the median), the peak within 0.05, TTR 0.02 s at the median.
    """
    from test_bag_helpers import synth_bag

    bag = synth_bag(tmp_path_factory, 'severe')
    with AnyReader([bag]) as reader:
        imu = [c for c in reader.connections if c.topic == '/imu/data']
        first = min(ns for _, ns, _ in reader.messages(imu))   # log time = stamp + latency
    for attempt in range(3):
        live, replayed = _live_session(bag, tmp_path / f'attempt_{attempt}')
        # The recorder is a best-effort subscriber too: on a loaded host it may miss the first
        # samples to discovery (the IMU and the live outputs alike), and then the replay
        # starts later than the live node did, its filters a transient behind.  Such a
        # session is recorded again.
        if min(replayed) == min(live) and min(live) <= first:
            break
        print(f'attempt {attempt}: the recording starts {len(set(live) - set(replayed))} '
              f'samples late')
    else:
        pytest.fail('three sessions, each recorded without its first IMU samples')
    assert len(live) > 250                                  # 3 s at 100 Hz: all but a few
    # the IMU is best effort to the recorder too: an IMU message it missed has a live output
    # and none replayed (seen: the last one, once); one missed at the start would leave the
    # replay's filters a transient behind, hence the subscriptions made before playing
    missing = set(live) - set(replayed)
    assert len(missing) <= 3, sorted(missing)
    live = {t: v for t, v in live.items() if t not in missing}
    d_ltr = np.array([abs(live[t][0] - replayed[t][0]) for t in live])
    print(f'live {len(live)}, replayed {len(replayed)}; |dLTR| median {np.median(d_ltr):.2e}, '
          f'max {d_ltr.max():.2e}')
    assert np.median(d_ltr) < 1e-3 and d_ltr.max() < 0.01
    # The 10 Hz prediction integrates the held steering over the 3 s horizon: its predicted
    # peak LTR is continuous in the steering's timing, its TTR is not (finite only where the
    # predicted peak reaches 1 within the horizon, which a small change can flip).
    peak = np.array([(live[t][2], replayed[t][2]) for t in live])
    both = np.isfinite(peak).all(axis=1)
    d_peak = np.abs(peak[both, 0] - peak[both, 1])
    ttr = np.array([(live[t][1], replayed[t][1]) for t in live])
    finite = np.isfinite(ttr).all(axis=1)
    d_ttr = np.abs(ttr[finite, 0] - ttr[finite, 1])
    one_only = (np.isfinite(ttr).any(axis=1) & ~finite).sum()
    print(f'predicted peak |d| median {np.median(d_peak):.2e}, max {d_peak.max():.2e}; TTR '
          f'finite in both {finite.sum()}, in one only {one_only}; |dTTR| median '
          f'{np.median(d_ttr):.2e} s, max {d_ttr.max():.2e} s')
    assert both.sum() > 0.9 * len(live)
    assert np.median(d_peak) < 1e-3 and d_peak.max() < 0.05
    assert finite.sum() > 50 and one_only <= 0.1 * len(live)
    assert np.median(d_ttr) < 0.02
    peak_live = max(abs(v[0]) for v in live.values())
    assert peak_live > 0.5                                  # a drive that exercises it
