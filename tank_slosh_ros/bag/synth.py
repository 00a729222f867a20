"""A simulated test-track drive written as a ROS 2 bag with ground truth (``tank-slosh synth``).

The coupled simulation (``physics.simulate.simulate``) runs at the IMU rate; its states become
the sensor topics and its outputs the truth topics (names, types and rates in the table of
``tank_slosh_ros.bag``):

- ``/imu/data``: ``imu_model.synthesise_imu`` (REP 145, IMU frame on the sprung body, lever
  arm and mounting rotation from ``imu.position`` / ``imu.rotation`` / ``imu.frame_id`` of the
  configuration, or the options), with seeded noise and bias;
- ``/steering_angle`` (road-wheel angle, rad, +left) and ``/odom`` (``twist.linear.x`` the
  speed, ``twist.angular.z`` the yaw rate, pose in ``odom``) at 50 Hz, linearly interpolated
  from the simulation samples;
- ``/fill_level``: the compartments' volume fractions at the start and every 1 s;
- truth, at every simulation sample: ``/truth/ltr``, ``/truth/roll`` (sprung roll, rad),
  ``/truth/lateral_acceleration`` (m/s²), ``/truth/wheel_loads`` (``[F_L, F_R]`` per axle
  group front to rear, N; ``layout.dim[0].label`` is ``axle_group=<names, comma-separated>``,
  ``dim[1]`` is ``side=left,right``), ``/truth/slosh_wrench`` (the liquid on the vehicle,
  ``base_link``, about its origin) and ``/truth/wheel_lift`` (``"<group> <side>"`` at each
  lift-off).

Time: header stamps are ``EPOCH_NS`` (2024-01-01T00:00:00Z) plus the simulation time.  Truth
topics are logged at their sample time; sensor topics are logged after a seeded transport
latency (uniform in ``[0.5, 1.5] x latency``), so the log (receive) order is not quite the
stamp order, as in a recorded bag.  Nothing depends on the wall clock: the same arguments and
seed give a byte-identical bag.  The bag is written beside its destination and renamed into
place when complete.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tank_slosh_ros.bag import topics
from tank_slosh_ros.bag.imu_model import ImuErrors, ImuMounting, synthesise_imu
from tank_slosh_ros.bag.messages import MessageFactory
from tank_slosh_ros.bag.typestore import BagError, load_typestore
from tank_slosh_ros.config import Config
from tank_slosh_ros.errors import ConfigError

__all__ = ['EPOCH_NS', 'INPUT_RATE', 'SynthResult', 'imu_mounting', 'write_synthetic_bag']

EPOCH_NS = 1_704_067_200_000_000_000
"""Stamp of simulation time 0: 2024-01-01T00:00:00Z, ns since the Unix epoch."""

INPUT_RATE = 50.0
"""Rate of ``/steering_angle`` and ``/odom``, Hz."""

FILL_PERIOD = 1.0
"""Period of ``/fill_level``, s."""

STORAGES = ('mcap', 'sqlite3')


@dataclass(frozen=True)
class SynthResult:
    """What ``write_synthetic_bag`` wrote.

    Attributes:
        path: The bag folder.
        duration: Simulated time, s (shorter than the manoeuvre if it rolled over).
        counts: Messages per topic.
        wheel_lift: ``(time s, group, side)`` of each lift-off.
        rolled_over: Whether the simulation ended in a rollover.
        peak_ltr: Largest ``|LTR|`` of the truth.
    """

    path: Path
    duration: float
    counts: dict[str, int]
    wheel_lift: list[tuple[float, str, str]]
    rolled_over: bool
    peak_ltr: float


def imu_mounting(config: Config, *, frame_id: str | None = None,
                 rotation: tuple[float, float, float] | None = None,
                 position: tuple[float, float, float] | None = None) -> ImuMounting:
    """The IMU mounting of the configuration (``imu.*``), with explicit overrides."""
    p = config.params
    base = ImuMounting()
    return ImuMounting(
        frame_id=frame_id or p.get('imu.frame_id', base.frame_id),
        rotation=tuple(float(v) for v in (rotation or p.get('imu.rotation', base.rotation))),
        position=tuple(float(v) for v in (position or p.get('imu.position', base.position))))


def _with_fill(config: Config, fill: float | None):
    tank = config.tank
    if fill is None:
        return tank
    if not 0.0 <= fill <= 1.0:
        raise ConfigError(f'--fill must be a volume fraction in [0, 1], got {fill!r}')
    return dataclasses.replace(tank, compartments=tuple(
        dataclasses.replace(c, fill=fill) for c in tank.compartments))


def _ns(t: float) -> int:
    return EPOCH_NS + round(t * 1e9)


def write_synthetic_bag(config: Config, manoeuvre: str, out: str | Path, *,
                        overrides: dict[str, float] | None = None,
                        speed: float | None = None, fill: float | None = None,
                        storage: str = 'mcap', seed: int = 0, imu_rate: float = 200.0,
                        errors: ImuErrors | None = None, mounting: ImuMounting | None = None,
                        latency: float = 0.002, overwrite: bool = False) -> SynthResult:
    """Simulate ``manoeuvre`` and write the bag folder ``out`` (module docstring).

    Args:
        config: Vehicle configuration (needs ``vehicle.*``).
        manoeuvre: Name from ``physics.manoeuvres.MANOEUVRES``.
        out: Bag folder to create.
        overrides: Manoeuvre parameters (SI).
        speed: Initial speed, m/s (default: the manoeuvre's).
        fill: Volume fraction of every compartment (default: the configuration's).
        storage: ``mcap`` or ``sqlite3``.
        seed: Seed of the sensor errors and latencies.
        imu_rate: IMU rate, Hz, in [100, 200]; the simulation samples at this rate.
        errors: Sensor error standard deviations (default ``ImuErrors()``).
        mounting: IMU mounting (default: the configuration's ``imu.*``).
        latency: Mean transport latency of the sensor topics, s, in [0, 0.1]; the default
            2 ms is a sensor driver plus one DDS hop (rclpy on loopback: 0.1-0.3 ms median,
            1-5 ms tails).
        overwrite: Replace an existing ``out``.

    Returns:
        Paths, counts and the truth's wheel lifts.

    Raises:
        ConfigError: Bad manoeuvre, fill or rates.
        BagError: ``out`` exists (without ``overwrite``) or cannot be written.
    """
    from rosbags.rosbag2 import StoragePlugin

    from tank_slosh_ros.bag.mcap import ResultWriter
    from tank_slosh_ros.physics.simulate import simulate
    from tank_slosh_ros.simulation_job import build_manoeuvre

    if storage not in STORAGES:
        raise ConfigError(f'--storage must be one of {", ".join(STORAGES)}, got {storage!r}')
    if not 100.0 <= imu_rate <= 200.0:
        raise ConfigError(f'--imu-rate must be in [100, 200] Hz, got {imu_rate!r}')
    if not (np.isfinite(latency) and 0.0 <= latency <= 0.1):
        raise ConfigError(f'--latency must be in [0, 0.1] s, got {latency!r}')
    out = Path(out)
    if out.exists() and not overwrite:
        raise BagError(f'{out} exists (use --overwrite to replace it)')
    vehicle = config.require_vehicle()
    tank = _with_fill(config, fill)
    m = build_manoeuvre(manoeuvre, vehicle, speed=speed, overrides=overrides)
    result = simulate(vehicle, tank, m, sample_time=1.0 / imu_rate)
    mounting = mounting or imu_mounting(config)
    errors = errors or ImuErrors()
    rng = np.random.default_rng(seed)
    imu = synthesise_imu(result, roll_axis_height=vehicle.roll_axis_height,
                         mounting=mounting, errors=errors, rng=rng,
                         hitch_x=vehicle.trailer.hitch_x if vehicle.trailer else None)
    store = load_typestore()
    f = MessageFactory(store)
    t, c = imu.t, result.columns
    records: list[tuple[int, str, bytes]] = []   # (log time ns, topic, CDR)

    def late(n: int) -> np.ndarray:
        return latency * (0.5 + rng.random(n))

    lag = late(len(t))
    for k, tk in enumerate(t):
        msg = f.imu(_ns(tk), mounting.frame_id, imu.orientation[k],
                    imu.angular_velocity[k], imu.linear_acceleration[k],
                    imu.orientation_covariance, imu.angular_velocity_covariance,
                    imu.linear_acceleration_covariance)
        records.append((_ns(tk + lag[k]), '/imu/data', f.cdr(msg, topics.IMU)))
    t_in = np.arange(0.0, t[-1] + 1e-9, 1.0 / INPUT_RATE)
    lag = late(len(t_in))
    lag_odom = late(len(t_in))
    delta, u = np.interp(t_in, t, c['delta']), np.interp(t_in, t, c['u'])
    v, r, psi = (np.interp(t_in, t, c[k]) for k in ('v', 'r', 'psi'))
    px, py = np.interp(t_in, t, c['X']), np.interp(t_in, t, c['Y'])
    for k, tk in enumerate(t_in):
        records.append((_ns(tk + lag[k]), '/steering_angle',
                        f.cdr(f.float64(delta[k]), topics.FLOAT64)))
        odom = f.odometry(_ns(tk), position=(px[k], py[k]), yaw=float(psi[k]),
                          speed=float(u[k]), yaw_rate=float(r[k]), lateral_speed=float(v[k]))
        records.append((_ns(tk + lag_odom[k]), '/odom', f.cdr(odom, topics.ODOMETRY)))
    fills = [comp.fill for comp in tank.compartments]
    fill_msg = f.cdr(f.float64_array(fills, [('compartment', len(fills))]),
                     topics.FLOAT64_ARRAY)
    t_fill = np.arange(0.0, t[-1] + 1e-9, FILL_PERIOD)
    for tk, lk in zip(t_fill, late(len(t_fill)), strict=True):
        records.append((_ns(tk + lk), '/fill_level', fill_msg))
    groups = [g.name for g in vehicle.axle_groups]
    loads = np.stack([c[f'Fz_{name}_{side}'] for name in groups for side in 'LR'], axis=1)
    dims = [(f'axle_group={",".join(groups)}', len(groups)), ('side=left,right', 2)]
    for k, tk in enumerate(t):
        ns = _ns(tk)
        records.append((ns, topics.TRUTH_LTR, f.cdr(f.float64(c['ltr'][k]), topics.FLOAT64)))
        records.append((ns, topics.TRUTH_ROLL,
                        f.cdr(f.float64(c['phi_s'][k]), topics.FLOAT64)))
        records.append((ns, topics.TRUTH_LATERAL_ACCELERATION,
                        f.cdr(f.float64(c['a_y'][k]), topics.FLOAT64)))
        records.append((ns, topics.TRUTH_WHEEL_LOADS,
                        f.cdr(f.float64_array(loads[k], dims), topics.FLOAT64_ARRAY)))
        wrench = f.wrench_stamped(ns, 'base_link',
                                  (c['X_liq'][k], c['Y_liq'][k], c['Z_liq'][k]),
                                  (c['K_liq'][k], c['M_liq'][k], c['N_liq'][k]))
        records.append((ns, topics.TRUTH_SLOSH_WRENCH, f.cdr(wrench, topics.WRENCH_STAMPED)))
    for when, group, side in result.wheel_lift:
        records.append((_ns(when), topics.TRUTH_WHEEL_LIFT,
                        f.cdr(f.string(f'{group} {side}'), topics.STRING)))
    types = {'/imu/data': topics.IMU, '/steering_angle': topics.FLOAT64,
             '/odom': topics.ODOMETRY, '/fill_level': topics.FLOAT64_ARRAY,
             topics.TRUTH_LTR: topics.FLOAT64, topics.TRUTH_ROLL: topics.FLOAT64,
             topics.TRUTH_LATERAL_ACCELERATION: topics.FLOAT64,
             topics.TRUTH_WHEEL_LOADS: topics.FLOAT64_ARRAY,
             topics.TRUTH_SLOSH_WRENCH: topics.WRENCH_STAMPED,
             topics.TRUTH_WHEEL_LIFT: topics.STRING}
    order = {name: i for i, name in enumerate(types)}
    records.sort(key=lambda rec: (rec[0], order[rec[1]]))
    info = {'config': config.path.name, 'manoeuvre': manoeuvre,
            'overrides': dict(sorted((overrides or {}).items())), 'speed': speed,
            'fill': fills, 'seed': seed, 'imu_rate': imu_rate, 'latency': latency,
            'errors': dataclasses.asdict(errors), 'mounting': dataclasses.asdict(mounting),
            'epoch_ns': EPOCH_NS, 'wheel_lift': result.wheel_lift,
            'rolled_over': result.rolled_over}
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f'.{out.name}.', suffix='.tmp', dir=out.parent))
    try:
        bag = tmp / out.name
        plugin = StoragePlugin.MCAP if storage == 'mcap' else StoragePlugin.SQLITE3
        with ResultWriter(bag, version=9, storage_plugin=plugin) as writer:
            writer.set_custom_data('tank_slosh_ros.synth', json.dumps(info, sort_keys=True))
            conns = {name: writer.add_connection(name, typ, typestore=store)
                     for name, typ in types.items()}
            for ns, name, data in records:
                writer.write(conns[name], ns, data)
        if out.exists():
            old = tmp / '.replaced'
            os.replace(out, old)
        os.replace(bag, out)
    except OSError as exc:
        raise BagError(f'{out}: cannot write the bag: {exc}') from None
    finally:
        with contextlib.suppress(OSError):
            shutil.rmtree(tmp)
    counts = {name: 0 for name in types}
    for _, name, _ in records:
        counts[name] += 1
    return SynthResult(out, float(t[-1]), counts, list(result.wheel_lift),
                       result.rolled_over, float(np.max(np.abs(c['ltr']))))
