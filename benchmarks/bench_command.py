"""Whole ``tank-slosh replay`` commands, cold processes, against a bare rosbags read (issue 15).

What a user runs, timed from outside: ``tank-slosh replay BAG --config
config/tank_semitrailer.yaml --out DIR`` in a fresh process (imports, model build or its disk
cache, the estimator, the result bag, the table, the plot), on drives written here with
rosbags' ``Writer`` alone (not our synthesiser): a kinematic drive with a weaving steering,
IMU at 200 Hz, steering and odometry at 50 Hz each.  Baseline, in the same run: a fresh
process that opens the same bag with rosbags' ``AnyReader`` and deserialises every IMU message
(imports included, as in the command).  Figures (best of ``REPEAT``):

1. a 600 s MCAP drive (180,000 messages): the command with an empty model cache, then again
   with it filled, against the baseline (issue 15: no more than 1.1x the baseline);
2. the same drive as sqlite3 (issue 15: no more than 1.5x);
3. eight 30 s drives with ``--jobs 2`` against ``--jobs 1``, whole commands (issue 15:
   >= 1.7x).

Run: ``python -m benchmarks.bench_command`` from the repository root (``make bench`` runs it
with the others).
"""

from __future__ import annotations

import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from benchmarks._table import Row

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / 'config' / 'tank_semitrailer.yaml'
REPEAT = 2
EPOCH_NS = 1_700_000_000 * 1_000_000_000
BASELINE = """
import sys
from pathlib import Path
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore
with AnyReader([Path(sys.argv[1])], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as r:
    conns = [c for c in r.connections if c.topic == '/imu/data']
    n = sum(1 for c, _, raw in r.messages(connections=conns) if r.deserialize(raw, c.msgtype))
print(n)
"""


def write_drive(path: Path, seconds: float, *, storage: str = 'mcap') -> int:
    """A kinematic drive at 20 m/s weaving (0.2 Hz) with rosbags alone; returns messages."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    t_ = store.types
    imu_rate, input_rate, speed, wheelbase = 200.0, 50.0, 20.0, 6.0
    t = np.arange(round(seconds * imu_rate)) / imu_rate
    delta = 0.01 * np.sin(2.0 * math.pi * 0.2 * t)
    r = speed * delta / wheelbase

    def header(sec: float):
        ns = EPOCH_NS + round(sec * 1e9)
        return t_['std_msgs/msg/Header'](
            stamp=t_['builtin_interfaces/msg/Time'](sec=ns // 10**9, nanosec=ns % 10**9),
            frame_id='imu_link')

    vec, quat = t_['geometry_msgs/msg/Vector3'], t_['geometry_msgs/msg/Quaternion']
    zero9 = np.zeros(9)
    no_orientation = np.r_[-1.0, np.zeros(8)]
    plugin = StoragePlugin.MCAP if storage == 'mcap' else StoragePlugin.SQLITE3
    count = 0
    with Writer(path, version=9, storage_plugin=plugin) as writer:
        c_imu = writer.add_connection('/imu/data', 'sensor_msgs/msg/Imu', typestore=store)
        c_steer = writer.add_connection('/steering_angle', 'std_msgs/msg/Float64',
                                        typestore=store)
        c_odom = writer.add_connection('/odom', 'nav_msgs/msg/Odometry', typestore=store)
        every = round(imu_rate / input_rate)
        for k, sec in enumerate(t.tolist()):
            ns = EPOCH_NS + round(sec * 1e9)
            imu = t_['sensor_msgs/msg/Imu'](
                header=header(sec), orientation=quat(x=0.0, y=0.0, z=0.0, w=1.0),
                orientation_covariance=no_orientation,
                angular_velocity=vec(x=0.0, y=0.0, z=float(r[k])),
                angular_velocity_covariance=zero9,
                linear_acceleration=vec(x=0.0, y=float(speed * r[k]), z=9.80665),
                linear_acceleration_covariance=zero9)
            writer.write(c_imu, ns, store.serialize_cdr(imu, 'sensor_msgs/msg/Imu'))
            count += 1
            if k % every:
                continue
            steer = t_['std_msgs/msg/Float64'](data=float(delta[k]))
            writer.write(c_steer, ns, store.serialize_cdr(steer, 'std_msgs/msg/Float64'))
            odom = t_['nav_msgs/msg/Odometry'](
                header=header(sec), child_frame_id='base_link',
                pose=t_['geometry_msgs/msg/PoseWithCovariance'](
                    pose=t_['geometry_msgs/msg/Pose'](
                        position=t_['geometry_msgs/msg/Point'](x=0.0, y=0.0, z=0.0),
                        orientation=quat(x=0.0, y=0.0, z=0.0, w=1.0)),
                    covariance=np.zeros(36)),
                twist=t_['geometry_msgs/msg/TwistWithCovariance'](
                    twist=t_['geometry_msgs/msg/Twist'](
                        linear=vec(x=speed, y=0.0, z=0.0),
                        angular=vec(x=0.0, y=0.0, z=float(r[k]))),
                    covariance=np.zeros(36)))
            writer.write(c_odom, ns, store.serialize_cdr(odom, 'nav_msgs/msg/Odometry'))
            count += 2
    return count


def _timed(command: list[str], env: dict[str, str]) -> float:
    start = time.perf_counter()
    done = subprocess.run(command, env=env, capture_output=True, text=True, check=False)
    seconds = time.perf_counter() - start
    if done.returncode != 0:
        raise RuntimeError(f'{command[:3]} exited {done.returncode}: {done.stderr[-500:]}')
    return seconds


def _best(command: list[str], env: dict[str, str], repeat: int = REPEAT) -> float:
    return min(_timed(command, env) for _ in range(repeat))


def main() -> list[Row]:
    work = Path(tempfile.mkdtemp(prefix='bench_command_'))
    env = {**os.environ, 'TANK_SLOSH_CACHE': str(work / 'models')}
    tool = [sys.executable, '-m', 'tank_slosh_ros.cli']
    try:
        drive, sqlite = work / 'drive600', work / 'drive600_db3'
        n = write_drive(drive, 600.0)
        write_drive(sqlite, 600.0, storage='sqlite3')
        read = [sys.executable, '-c', BASELINE]

        def replay(bags: list[Path], *extra: str) -> list[str]:
            return [*tool, 'replay', *map(str, bags), '--config', str(CONFIG), '--out',
                    str(work / 'out'), '--overwrite', *extra]

        t_read = _best([*read, str(drive)], env)
        t_cold = _timed(replay([drive]), env)              # the model cache empty
        t_warm = _best(replay([drive]), env)
        t_read_sql = _best([*read, str(sqlite)], env)
        t_sql = _best(replay([sqlite]), env)
        batch = [work / f'drive30_{k}' for k in range(8)]
        for path in batch:
            write_drive(path, 30.0)
        t_j1 = _best(replay(batch, '--jobs', '1'), env)
        t_j2 = _best(replay(batch, '--jobs', '2'), env)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    print(f'600 s drive, {n} messages (rosbags Writer); whole commands in fresh processes, '
          f'best of {REPEAT}')
    print(f'{"":54s} {"s":>7s} {"x baseline":>10s}')
    for label, seconds, base in (
            ('baseline: AnyReader read + deserialise the IMU, MCAP', t_read, t_read),
            ('tank-slosh replay, MCAP, empty model cache', t_cold, t_read),
            ('tank-slosh replay, MCAP, model cache filled', t_warm, t_read),
            ('baseline: the same, sqlite3', t_read_sql, t_read_sql),
            ('tank-slosh replay, sqlite3', t_sql, t_read_sql)):
        print(f'{label:54s} {seconds:7.2f} {seconds / base:10.2f}')
    print(f'eight 30 s drives: --jobs 1 {t_j1:.2f} s, --jobs 2 {t_j2:.2f} s: '
          f'{t_j1 / t_j2:.2f}x (load average {os.getloadavg()[0]:.1f})')
    return [
        Row('command', 'replay of a 600 s MCAP drive, whole command (cache filled)',
            f'{t_warm:.2f} s = {t_warm / t_read:.2f}x',
            f'AnyReader read+deserialise of its IMU {t_read:.2f} s; target <= 1.1x'),
        Row('command', 'the same with an empty model cache', f'{t_cold:.2f} s',
            f'{t_cold / t_read:.2f}x the baseline'),
        Row('command', 'replay of its sqlite3 copy', f'{t_sql:.2f} s = {t_sql / t_read_sql:.2f}x',
            f'its read {t_read_sql:.2f} s; target <= 1.5x'),
        Row('command', '--jobs 2 vs --jobs 1, eight 30 s drives, whole commands',
            f'{t_j1 / t_j2:.2f}x', f'{t_j1:.2f} s vs {t_j2:.2f} s; target >= 1.7x'),
    ]


if __name__ == '__main__':
    main()
