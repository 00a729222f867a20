"""Vehicle configuration files: ROS 2 parameter files read the same way by every entry point.

One YAML file describes one vehicle.  It is a ROS 2 parameter file, so the live node takes it
with ``--params-file`` unchanged, and the library and every CLI subcommand read it with
``load_config``::

    tank_slosh_monitor:          # the node's name, or /** for any node
      ros__parameters:
        tank:
          section: ellipse       # circle | ellipse | rectangle | modified_oval | polygon
          width: 2.4             # m
          height: 1.8            # m
          compartment_lengths: [2.36]   # m, front to rear
          fill: [0.5]            # volume fraction per compartment, 0..1
          liquid_density: 1000.0 # kg/m³

Besides ``tank.*`` and the vehicle (``vehicle.*``, ``axles.*``, ``trailer.*``), a file may set
the monitor's sensor, estimator, warning and node parameters (``imu.*``, ``steering.*``,
``speed.*``, ``estimator.*``, ``warning.*``, ``node.*``; all optional, ``MONITOR_PARAMETERS``);
``Config.settings`` gives them typed (``MonitorSettings``).

Nested keys become dotted ROS parameter names (``tank.width``).  Unknown keys, keys that do
not apply to the chosen section, wrong types (ROS 2 rejects an integer for a double: write
``2.0``) and out-of-range values raise ``ConfigError`` naming the key.  ``PARAMETERS`` is the
schema; the node declares its parameters from it.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from tank_slosh_ros.errors import ConfigError
from tank_slosh_ros.physics.sections import (
    Circle,
    Ellipse,
    ModifiedOval,
    Polygon,
    Rectangle,
    Section,
)
from tank_slosh_ros.physics.tank import Tank
from tank_slosh_ros.physics.vehicle import AxleGroup, Trailer, Vehicle

__all__ = [
    'MONITOR_PARAMETERS',
    'NODE_NAME',
    'PARAMETERS',
    'Config',
    'EstimatorSettings',
    'ImuSettings',
    'MonitorSettings',
    'NodeSettings',
    'Param',
    'SpeedSettings',
    'SteeringSettings',
    'WarningSettings',
    'load_config',
    'read_parameter_file',
    'settings_from_parameters',
    'shipped_config',
]

NODE_NAME = 'tank_slosh_monitor'


@dataclass(frozen=True)
class Param:
    """One parameter of the schema.

    Attributes:
        name: Dotted ROS parameter name.
        kind: ROS 2 parameter type: ``double``, ``string``, ``bool``, ``double_array``,
            ``string_array`` or ``bool_array``.
        default: Default value; ``None`` means required where it applies.
        description: One line for ``--help``, ROS parameter descriptors and the README.
        unit: SI unit of the value ('' if none).
        low: Lower bound (exclusive if ``open_low``), for numbers and array items.
        high: Upper bound (inclusive).
        open_low: Whether ``low`` itself is excluded.
        choices: Allowed strings.
        sections: Section kinds the key applies to (``None``: all).

    """

    name: str
    kind: str
    default: Any
    description: str
    unit: str = ''
    low: float | None = None
    high: float | None = None
    open_low: bool = False
    choices: tuple[str, ...] | None = None
    sections: tuple[str, ...] | None = None

    def check(self, value: Any, where: str) -> Any:
        """Return ``value`` if it has the right type and range, else raise ``ConfigError``."""
        if self.kind.endswith('_array'):
            if not isinstance(value, list) or not value:
                raise ConfigError(f'{where}: {self.name} must be a non-empty list '
                                  f'({self.kind}), got {value!r}')
            item = self.kind.removesuffix('_array')
            return [self._scalar(item, v, f'{self.name}[{i}]', where)
                    for i, v in enumerate(value)]
        return self._scalar(self.kind, value, self.name, where)

    def _scalar(self, kind: str, value: Any, label: str, where: str) -> Any:
        if kind == 'double':
            return self._number(value, label, where)
        if kind == 'bool':
            if not isinstance(value, bool):
                raise ConfigError(f'{where}: {label} must be true or false, got {value!r}')
            return value
        if not isinstance(value, str):
            raise ConfigError(f'{where}: {label} must be a string, got {value!r}')
        if self.choices and value not in self.choices:
            raise ConfigError(f'{where}: {label} = {value!r} is not one of '
                              f'{", ".join(self.choices)}')
        return value

    def _number(self, value: Any, label: str, where: str) -> float:
        if isinstance(value, bool) or not isinstance(value, float):
            hint = f' (write {value}.0: ROS 2 rejects an integer for a double)' \
                if isinstance(value, int) and not isinstance(value, bool) else ''
            raise ConfigError(f'{where}: {label} must be a floating-point number in '
                              f'{self.unit or "SI units"}, got {value!r}{hint}')
        lo_ok = self.low is None or (value > self.low if self.open_low else value >= self.low)
        hi_ok = self.high is None or value <= self.high
        if not (math.isfinite(value) and lo_ok and hi_ok):
            raise ConfigError(f'{where}: {label} = {value!r} is out of range '
                              f'{self.range_text()}')
        return value

    def range_text(self) -> str:
        """Human-readable allowed range, e.g. ``(0, 10] m``."""
        lo = '-inf' if self.low is None else f'{self.low:g}'
        hi = 'inf' if self.high is None else f'{self.high:g}'
        bracket = '(' if self.open_low or self.low is None else '['
        return f'{bracket}{lo}, {hi}] {self.unit}'.rstrip()


_SECTIONS = ('circle', 'ellipse', 'rectangle', 'modified_oval', 'polygon')

_D, _DA = 'double', 'double_array'
TANK_PARAMETERS: tuple[Param, ...] = (
    Param('tank.section', 'string', 'ellipse', 'Cross-section shape of the tank',
          choices=_SECTIONS),
    Param('tank.diameter', _D, None, 'Diameter of a circular section', 'm', 0.0, 10.0,
          open_low=True, sections=('circle',)),
    Param('tank.width', _D, None, 'Overall section width (lateral extent)', 'm', 0.0, 10.0,
          open_low=True, sections=('ellipse', 'rectangle', 'modified_oval')),
    Param('tank.height', _D, None, 'Overall section height', 'm', 0.0, 10.0,
          open_low=True, sections=('ellipse', 'rectangle', 'modified_oval')),
    Param('tank.side_radius', _D, None, 'Radius of the side arcs of a modified oval', 'm',
          0.0, 5.0, open_low=True, sections=('modified_oval',)),
    Param('tank.polygon_y', _DA, None, 'Vertex y (lateral, +left) of a convex polygon section',
          'm', -10.0, 10.0, sections=('polygon',)),
    Param('tank.polygon_z', _DA, None, 'Vertex z (up) of a convex polygon section', 'm',
          -10.0, 10.0, sections=('polygon',)),
    Param('tank.compartment_lengths', _DA, None, 'Compartment lengths, front to rear', 'm',
          0.0, 30.0, open_low=True),
    Param('tank.fill', _DA, None, 'Volume fraction of liquid per compartment, front to rear',
          '', 0.0, 1.0),
    Param('tank.liquid_density', _D, 1000.0, 'Liquid density', 'kg/m³', 500.0, 2000.0),
)


def _v(name: str, description: str, unit: str, low: float, high: float, *,
       open_low: bool = True) -> Param:
    """A required ``vehicle.*`` double."""
    return Param(f'vehicle.{name}', _D, None, description, unit, low, high, open_low)


def _a(name: str, description: str, unit: str, low: float, high: float, *,
       open_low: bool = True) -> Param:
    """A required ``axles.*`` array of doubles, one item per axle group, front to rear."""
    return Param(f'axles.{name}', _DA, None, description, unit, low, high, open_low)


VEHICLE_PARAMETERS: tuple[Param, ...] = (
    _v('sprung_mass', 'Sprung mass without the liquid', 'kg', 0.0, 1e5),
    _v('sprung_cg_x', 'x of the sprung C.G. (first axle at 0, rearward negative)', 'm',
       -30.0, 5.0, open_low=False),
    _v('sprung_cg_height', 'Height of the sprung C.G. above ground', 'm', 0.0, 5.0),
    _v('sprung_roll_inertia', 'Roll inertia of the sprung mass about its C.G.', 'kg·m²',
       0.0, 1e7),
    _v('yaw_inertia', 'Yaw inertia without liquid about its C.G. (of the tractor if there is '
       'a trailer)', 'kg·m²', 0.0, 1e8),
    _v('roll_axis_height', 'Height of the roll axis above ground', 'm', 0.0, 3.0,
       open_low=False),
    _v('unsprung_cg_height', "Height of the axles' C.G. (wheel radius)", 'm', 0.0, 2.0),
    _v('unsprung_roll_inertia', 'Roll inertia of all axle groups', 'kg·m²', 0.0, 1e6),
    _v('auxiliary_roll_stiffness', 'Anti-roll bar and fifth-wheel roll stiffness',
       'N·m/rad', 0.0, 1e9, open_low=False),
    _v('roll_stop', 'Suspension roll travel before the bump stops', 'rad', 0.0, 0.5),
    _v('friction', 'Tyre-road friction coefficient', '', 0.0, 1.5),
    _v('tank_x_front', "x of the tank's front end", 'm', -30.0, 5.0, open_low=False),
    _v('tank_centre_height', "Height of the tank section's centre above ground", 'm',
       0.0, 6.0),
    _v('steering_ratio', 'Steering-wheel angle over road-wheel angle', '', 0.0, 50.0),
    Param('axles.names', 'string_array', None, 'Axle group names, front to rear'),
    _a('x', 'Axle group positions (first at 0, rearward negative)', 'm', -30.0, 0.0,
       open_low=False),
    _a('track', 'Axle group tracks (tyre contact centres)', 'm', 0.0, 5.0),
    _a('spring_spacing', 'Lateral spring spacing per group', 'm', 0.0, 8.0),
    _a('suspension_stiffness', 'Suspension stiffness per side per group', 'N/m', 0.0, 1e8),
    _a('suspension_damping', 'Suspension damping per side per group', 'N·s/m', 0.0, 1e7,
       open_low=False),
    _a('tyre_stiffness', 'Tyre vertical stiffness per side per group', 'N/m', 0.0, 1e9),
    _a('tyre_damping', 'Tyre vertical damping per side per group', 'N·s/m', 0.0, 1e7,
       open_low=False),
    _a('cornering_stiffness', 'Cornering stiffness per group (all tyres)', 'N/rad', 0.0,
       1e8),
    _a('unsprung_mass', 'Unsprung mass per group', 'kg', 0.0, 1e5),
    Param('axles.steered', 'bool_array', None, 'Whether each group is steered'),
)

TRAILER_PARAMETERS: tuple[Param, ...] = (
    Param('trailer.hitch_x', _D, None, 'x of the fifth wheel (kingpin)', 'm', -30.0, 0.0,
          open_low=False),
    Param('trailer.sprung_mass', _D, None, "The semitrailer's share of vehicle.sprung_mass",
          'kg', 0.0, 1e5, open_low=True),
    Param('trailer.sprung_cg_x', _D, None, "x of the semitrailer's sprung C.G.", 'm', -30.0,
          0.0, open_low=False),
    Param('trailer.yaw_inertia', _D, None, 'Yaw inertia of the semitrailer without liquid',
          'kg·m²', 0.0, 1e8, open_low=True),
    Param('axles.on_trailer', 'bool_array', None,
          'Whether each group is under the semitrailer (with trailer.*)'),
)

_PI = math.pi
MONITOR_PARAMETERS: tuple[Param, ...] = (
    # -- sensors -------------------------------------------------------------------------------
    Param('imu.frame_id', 'string', 'imu_link', "The IMU messages' header.frame_id; samples "
          "in another frame are rejected and counted ('' accepts any frame)"),
    Param('imu.rotation', _DA, [0.0, 0.0, 0.0], 'Mounting rotation [roll, pitch, yaw] of the '
          'IMU frame in base_link (extrinsic x-y-z, i.e. R = Rz(yaw) Ry(pitch) Rx(roll) maps '
          'IMU axes to base_link axes)', 'rad', -2.0 * _PI, 2.0 * _PI),
    Param('imu.position', _DA, [0.0, 0.0, 0.0], 'Position [x, y, z] of the IMU in base_link '
          '(lever arm for the specific force)', 'm', -30.0, 30.0),
    Param('steering.message', 'string', 'float64', 'Steering topic type: std_msgs/Float64 or '
          'sensor_msgs/JointState', choices=('float64', 'joint_state')),
    Param('steering.joint_name', 'string', 'steering', 'Joint of a JointState steering topic '
          'whose position is the angle'),
    Param('steering.ratio', _D, 1.0, 'Angle on the steering topic per road-wheel angle (1.0: '
          'the topic carries the road-wheel angle; the steering-wheel angle: '
          'vehicle.steering_ratio)', '', 0.0, 50.0, open_low=True),
    Param('speed.message', 'string', 'odometry', 'Speed topic type: nav_msgs/Odometry or '
          'geometry_msgs/TwistStamped (twist.linear.x)', choices=('odometry', 'twist_stamped')),
    # -- estimator ------------------------------------------------------------------------------
    Param('estimator.horizon', _D, 3.0, 'Prediction horizon of the time-to-rollover', 's',
          0.0, 10.0, open_low=True),
    Param('estimator.prediction_rate', _D, 10.0, 'Forward predictions per second of stamp '
          'time', 'Hz', 0.0, 100.0, open_low=True),
    Param('estimator.input_timeout', _D, 0.5, 'Steering and speed older than this (relative to '
          'the IMU stamp) are missing: IMU-only estimate without prediction', 's', 0.01, 10.0),
    Param('estimator.imu_timeout', _D, 0.5, 'No IMU sample for this long: STALE; a stamp gap '
          'longer than this resets the dynamic state (at least a sample period of a 100 Hz '
          'IMU)', 's', 0.01, 10.0),
    Param('estimator.attitude_time_constant', _D, 1.0, 'Time constant of the complementary '
          'roll/pitch filter used when the IMU gives no orientation', 's', 0.0, 60.0,
          open_low=True),
    Param('estimator.fill_deadband', _D, 0.01, 'A fill update changes the liquid model only '
          'when some compartment moves by more than this (volume fraction)', '', 0.0, 0.5),
    # -- warning --------------------------------------------------------------------------------
    Param('warning.warn_ltr', _D, 0.6, 'WARN when |LTR| now or predicted reaches this', '',
          0.0, 1.0, open_low=True),
    Param('warning.error_ltr', _D, 0.85, 'ERROR when |LTR| now or predicted reaches this', '',
          0.0, 1.0, open_low=True),
    Param('warning.warn_ttr', _D, 2.5, 'WARN when the time-to-rollover falls to this', 's',
          0.0, 10.0),
    Param('warning.error_ttr', _D, 1.0, 'ERROR when the time-to-rollover falls to this', 's',
          0.0, 10.0),
    Param('warning.hysteresis', _D, 0.05, 'A level clears only when |LTR| is this much below '
          'its threshold and the TTR this fraction above its threshold', '', 0.0, 0.5),
    Param('warning.hold_time', _D, 1.0, 'Shortest time a raised level is held before it may '
          'drop', 's', 0.0, 30.0),
    Param('warning.min_speed', _D, 3.0, 'Below this speed no dynamic-rollover warning: the '
          'level follows the static load transfer alone (warning.static_bandwidth)', 'm/s',
          0.0, 30.0),
    Param('warning.static_bandwidth', _D, 0.2, 'Below warning.min_speed the LTR that warns is '
          'low-passed to this bandwidth: a side slope or a tilting load, not vibration', 'Hz',
          0.01, 5.0),
    Param('warning.ltr_bandwidth', _D, 3.0, 'The LTR that warns is low-passed to this '
          'bandwidth (critically damped, -3 dB here): the roll modes of the load transfer',
          'Hz', 0.1, 50.0),
    Param('warning.min_duration', _D, 0.05, 'A level above OK is raised only when its '
          'condition has held this long (stamp time)', 's', 0.0, 2.0),
    # -- node -----------------------------------------------------------------------------------
    Param('node.status_rate', _D, 10.0, 'Rate of rollover/status besides every level change',
          'Hz', 0.1, 1000.0),
    Param('node.diagnostics_rate', _D, 1.0, 'Rate of /diagnostics', 'Hz', 0.1, 100.0),
    Param('node.marker_rate', _D, 10.0, 'Rate of slosh/markers', 'Hz', 0.1, 100.0),
    Param('node.hardware_id', 'string', '', 'hardware_id of every status the node publishes '
          "('': the parameter file's name without .yaml, the vehicle's name)"),
    Param('node.imu_rate', _DA, [50.0, 1000.0], 'Expected imu/data rate [min, max]: outside '
          'it by more than 10 % its topic status is WARN, with no message in its window ERROR '
          "(diagnostic_updater's FrequencyStatus)", 'Hz', 0.0, 1e5),
    Param('node.steering_rate', _DA, [5.0, 200.0], 'Expected steering_angle rate [min, max] '
          '(as node.imu_rate)', 'Hz', 0.0, 1e5),
    Param('node.speed_rate', _DA, [5.0, 200.0], 'Expected odom rate [min, max] (as '
          'node.imu_rate)', 'Hz', 0.0, 1e5),
    Param('node.stamp_delay', _DA, [-1.0, 5.0], 'Accepted receive time (node clock) minus '
          'header stamp [min, max]: outside it the topic status is ERROR '
          "(diagnostic_updater's TimeStampStatus and its defaults)", 's', -1e6, 1e6),
)
"""Sensor mounting, estimator, warning and node parameters (all optional, with defaults)."""

_VECTOR3 = ('imu.rotation', 'imu.position')
_RANGES = ('node.imu_rate', 'node.steering_rate', 'node.speed_rate', 'node.stamp_delay')
"""``[min, max]`` pairs."""

PARAMETERS: tuple[Param, ...] = (TANK_PARAMETERS + VEHICLE_PARAMETERS + TRAILER_PARAMETERS
                                 + MONITOR_PARAMETERS)
"""Every parameter a configuration file may hold (dotted ROS names)."""
_BY_NAME = {p.name: p for p in PARAMETERS}


@dataclass(frozen=True)
class ImuSettings:
    """How the IMU is mounted (``imu.*``).

    Attributes:
        frame_id: Expected ``header.frame_id`` ('' accepts any).
        rotation: ``(roll, pitch, yaw)`` of the IMU frame in base_link, rad.
        position: ``(x, y, z)`` of the IMU in base_link, m.
    """

    frame_id: str
    rotation: tuple[float, float, float]
    position: tuple[float, float, float]


@dataclass(frozen=True)
class SteeringSettings:
    """The steering topic (``steering.*``): its type, joint and angle ratio (dimensionless)."""

    message: str
    joint_name: str
    ratio: float


@dataclass(frozen=True)
class SpeedSettings:
    """The speed topic (``speed.*``): ``odometry`` or ``twist_stamped``."""

    message: str


@dataclass(frozen=True)
class EstimatorSettings:
    """Estimator timing (``estimator.*``).

    Attributes:
        horizon: Prediction horizon, s.
        prediction_rate: Predictions per second of stamp time, Hz.
        input_timeout: Age beyond which steering or speed count as missing, s.
        imu_timeout: IMU silence before STALE, and the stamp gap that resets the state, s.
        attitude_time_constant: Complementary filter time constant, s.
        fill_deadband: Fill change (volume fraction) that rebuilds the liquid model.
    """

    horizon: float
    prediction_rate: float
    input_timeout: float
    imu_timeout: float
    attitude_time_constant: float
    fill_deadband: float


@dataclass(frozen=True)
class WarningSettings:
    """Warning thresholds (``warning.*``).

    LTR dimensionless, TTR, hold time and minimum duration in s, speed in m/s, bandwidths in Hz.
    """

    warn_ltr: float
    error_ltr: float
    warn_ttr: float
    error_ttr: float
    hysteresis: float
    hold_time: float
    min_speed: float
    static_bandwidth: float
    ltr_bandwidth: float
    min_duration: float


@dataclass(frozen=True)
class NodeSettings:
    """Publication rates (Hz) and diagnostics windows of the node (``node.*``).

    Attributes:
        status_rate: Rate of ``rollover/status`` besides every level change, Hz.
        diagnostics_rate: Rate of ``/diagnostics``, Hz.
        marker_rate: Rate of ``slosh/markers``, Hz.
        hardware_id: ``hardware_id`` of the statuses ('': the parameter file's stem).
        imu_rate, steering_rate, speed_rate: Expected ``(min, max)`` rate of each input, Hz.
        stamp_delay: Accepted ``(min, max)`` receive time minus header stamp, s.
    """

    status_rate: float
    diagnostics_rate: float
    marker_rate: float
    hardware_id: str
    imu_rate: tuple[float, float]
    steering_rate: tuple[float, float]
    speed_rate: tuple[float, float]
    stamp_delay: tuple[float, float]


@dataclass(frozen=True)
class MonitorSettings:
    """The typed sensor, estimator, warning and node settings of one configuration."""

    imu: ImuSettings
    steering: SteeringSettings
    speed: SpeedSettings
    estimator: EstimatorSettings
    warning: WarningSettings
    node: NodeSettings


def _group(cls: type, p: Mapping[str, Any], prefix: str) -> Any:
    return cls(**{name: (tuple(p[f'{prefix}.{name}'])
                         if f'{prefix}.{name}' in (*_VECTOR3, *_RANGES)
                         else p[f'{prefix}.{name}'])
                  for name in cls.__dataclass_fields__})


def settings_from_parameters(p: Mapping[str, Any], where: str = '<parameters>'
                             ) -> MonitorSettings:
    """Build the typed settings from validated parameters and check them against each other.

    Raises:
        ConfigError: If a vector does not have 3 items, a ``[min, max]`` pair is not one, or
            the warning thresholds are not
            ordered (``warn_ltr < error_ltr``, ``warn_ttr > error_ttr``, hysteresis below
            ``warn_ltr``).

    """
    for name in _VECTOR3:
        if len(p[name]) != 3:
            raise ConfigError(f'{where}: {name} must have 3 items, got {len(p[name])}')
    for name in _RANGES:
        if len(p[name]) != 2 or p[name][0] > p[name][1]:
            raise ConfigError(f'{where}: {name} must be [min, max] with min <= max, got '
                              f'{p[name]}')
    w = p
    if not w['warning.warn_ltr'] < w['warning.error_ltr']:
        raise ConfigError(f'{where}: warning.warn_ltr ({w["warning.warn_ltr"]}) must be below '
                          f'warning.error_ltr ({w["warning.error_ltr"]})')
    if not w['warning.warn_ttr'] > w['warning.error_ttr']:
        raise ConfigError(f'{where}: warning.warn_ttr ({w["warning.warn_ttr"]} s) must be above '
                          f'warning.error_ttr ({w["warning.error_ttr"]} s)')
    if not w['warning.hysteresis'] < w['warning.warn_ltr']:
        raise ConfigError(f'{where}: warning.hysteresis must be below warning.warn_ltr')
    return MonitorSettings(
        imu=_group(ImuSettings, p, 'imu'),
        steering=_group(SteeringSettings, p, 'steering'),
        speed=_group(SpeedSettings, p, 'speed'),
        estimator=_group(EstimatorSettings, p, 'estimator'),
        warning=_group(WarningSettings, p, 'warning'),
        node=_group(NodeSettings, p, 'node'),
    )


@dataclass(frozen=True)
class Config:
    """A vehicle configuration read from one parameter file.

    Attributes:
        path: Where it was read from.
        tank: The tank with its compartments and fills.
        vehicle: The vehicle carrying it, or ``None`` for a tank-only file.
        params: The validated, flattened parameters (dotted names).
    """

    path: Path
    tank: Tank
    vehicle: Vehicle | None
    params: Mapping[str, Any]

    @property
    def settings(self) -> MonitorSettings:
        """The typed sensor, estimator, warning and node settings (``imu.*`` ... ``node.*``)."""
        return settings_from_parameters(self.params, str(self.path))

    @property
    def hardware_id(self) -> str:
        """``hardware_id`` of the statuses (the vehicle's name).

        ``node.hardware_id``, else the parameter file's name without ``.yaml``, else the
        node's name.
        """
        named = str(self.params.get('node.hardware_id') or '')
        return named or (self.path.stem if self.path.suffix in ('.yaml', '.yml')
                         else NODE_NAME)

    def require_vehicle(self) -> Vehicle:
        """The vehicle, or ``ConfigError`` if the file describes a tank only."""
        if self.vehicle is None:
            raise ConfigError(f'{self.path}: describes a tank only; this needs the vehicle.* '
                              f'and axles.* parameters (see config/tank_semitrailer.yaml)')
        return self.vehicle


def _flatten(tree: Mapping, prefix: str = '') -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in tree.items():
        name = f'{prefix}{key}'
        if isinstance(value, Mapping):
            out.update(_flatten(value, f'{name}.'))
        else:
            out[name] = value
    return out


MAX_CONFIG_BYTES = 1 << 20
"""Largest parameter file read, bytes (issue 12 item 13: ``info /dev/zero`` read until memory
ran out)."""


class _StrictLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that refuses aliases and duplicate keys.

    A parameter file needs neither; an alias bomb under ``tank.fill`` made a 312 MB error line
    and a duplicate key silently replaced the first (issue 12 item 13).
    """

    def compose_node(self, parent: Any, index: Any) -> Any:
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            raise yaml.composer.ComposerError(None, None, 'aliases (*name) are not allowed in a '
                                              'parameter file', event.start_mark)
        return super().compose_node(parent, index)

    def construct_mapping(self, node: Any, deep: bool = False) -> dict:
        seen: set = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f'duplicate key {key!r}', key_node.start_mark)
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


def read_parameter_file(path: str | Path) -> dict[str, Any]:
    """Read a ROS 2 parameter file and return the node's parameters with dotted names.

    The file holds ``<node>: ros__parameters: {...}`` for the node ``tank_slosh_monitor``
    (also as ``/tank_slosh_monitor``) and/or the wildcard ``/**``; the node's own entry wins
    over the wildcard, key by key, as in ROS 2.

    Raises:
        ConfigError: If the file is missing, not YAML, or not a parameter file for this node.

    """
    p = Path(path)
    try:
        if p.exists() and not p.is_file():
            raise ConfigError(f'{p}: not a regular file')
        with p.open('rb') as f:
            data = f.read(MAX_CONFIG_BYTES + 1)
    except OSError as exc:
        raise ConfigError(f'{p}: cannot read the configuration file ({exc.strerror})') from None
    if len(data) > MAX_CONFIG_BYTES:
        raise ConfigError(f'{p}: larger than {MAX_CONFIG_BYTES // 1024} KiB: not a parameter '
                          f'file')
    try:
        text = data.decode('utf-8')
    except UnicodeDecodeError as exc:
        raise ConfigError(f'{p}: not UTF-8 text (byte {exc.start})') from None
    try:
        doc = yaml.load(text, Loader=_StrictLoader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, 'problem_mark', None)
        at = f' at line {mark.line + 1}' if mark else ''
        problem = str(getattr(exc, 'problem', '') or '')
        why = f': {problem}' if ('alias' in problem or 'duplicate' in problem) else ''
        raise ConfigError(f'{p}: not valid YAML{at}{why}') from None
    if not isinstance(doc, Mapping):
        raise ConfigError(f'{p}: expected a ROS 2 parameter file (a mapping of node names)')
    params: dict[str, Any] = {}
    found = False
    for node in ('/**', NODE_NAME, f'/{NODE_NAME}'):
        entry = doc.get(node)
        if entry is None:
            continue
        if not isinstance(entry, Mapping) or not isinstance(entry.get('ros__parameters'),
                                                            Mapping):
            raise ConfigError(f'{p}: {node} must hold a ros__parameters mapping')
        params.update(_flatten(entry['ros__parameters']))
        found = True
    if not found:
        raise ConfigError(f'{p}: no parameters for node {NODE_NAME} (expected a top-level '
                          f"'{NODE_NAME}:' or '/**:' with 'ros__parameters:')")
    return params


def validate_parameters(params: Mapping[str, Any], where: str) -> dict[str, Any]:
    """Check names, types, ranges and applicability; fill in defaults.

    Returns:
        The parameters that apply to the configured section, with defaults.

    """
    unknown = sorted(set(params) - set(_BY_NAME))
    if unknown:
        group = unknown[0].split('.')[0]
        known = sorted(n for n in _BY_NAME if n.startswith(f'{group}.')) or sorted(_BY_NAME)
        raise ConfigError(f'{where}: unknown parameter {unknown[0]} (known: '
                          f'{", ".join(known)})')
    section = _BY_NAME['tank.section'].check(params.get('tank.section', 'ellipse'), where)
    has_vehicle = any(name.startswith(('vehicle.', 'axles.')) for name in params)
    has_trailer = any(name.startswith('trailer.') for name in params)
    out: dict[str, Any] = {}
    for spec in PARAMETERS:
        if spec.name.startswith('trailer.') or spec.name == 'axles.on_trailer':
            applies = has_trailer
        elif spec.name.startswith(('vehicle.', 'axles.')):
            applies = has_vehicle
        else:
            applies = spec.sections is None or section in spec.sections
        if spec.name in params:
            if not applies:
                raise ConfigError(f'{where}: {spec.name} does not apply to section {section} '
                                  f'(only to {", ".join(spec.sections or ())})')
            out[spec.name] = spec.check(params[spec.name], where)
        elif applies:
            if spec.default is None:
                raise ConfigError(f'{where}: missing parameter {spec.name} '
                                  f'({spec.description}, {spec.unit or "no unit"})')
            out[spec.name] = list(spec.default) if isinstance(spec.default, list) \
                else spec.default
    return out


def section_from_parameters(p: Mapping[str, Any], where: str) -> Section:
    """Build the cross-section named by ``tank.section`` from validated parameters."""
    kind = p['tank.section']
    try:
        if kind == 'circle':
            return Circle(p['tank.diameter'])
        if kind == 'ellipse':
            return Ellipse(p['tank.width'], p['tank.height'])
        if kind == 'rectangle':
            return Rectangle(p['tank.width'], p['tank.height'])
        if kind == 'modified_oval':
            return ModifiedOval(p['tank.width'], p['tank.height'], p['tank.side_radius'])
        ys, zs = p['tank.polygon_y'], p['tank.polygon_z']
        if len(ys) != len(zs):
            raise ConfigError(f'{where}: tank.polygon_y and tank.polygon_z must have the same '
                              f'length, got {len(ys)} and {len(zs)}')
        return Polygon(list(zip(ys, zs, strict=True)))
    except ConfigError:
        raise
    except ValueError as exc:
        raise ConfigError(f'{where}: tank section: {exc}') from None


def config_from_parameters(params: Mapping[str, Any], where: str = '<parameters>') -> Config:
    """Validate flattened parameters and build the configuration objects."""
    p = validate_parameters(params, where)
    section = section_from_parameters(p, where)
    lengths, fills = p['tank.compartment_lengths'], p['tank.fill']
    if len(lengths) != len(fills):
        raise ConfigError(f'{where}: tank.fill must give one volume fraction per compartment '
                          f'({len(lengths)} compartment_lengths, {len(fills)} fills)')
    tank = Tank.from_lengths(section, lengths, fills, density=p['tank.liquid_density'])
    vehicle = vehicle_from_parameters(p, where) if 'vehicle.sprung_mass' in p else None
    settings_from_parameters(p, where)
    return Config(Path(where), tank, vehicle, p)


_AXLE_FIELDS = ('x', 'track', 'spring_spacing', 'suspension_stiffness', 'suspension_damping',
                'tyre_stiffness', 'tyre_damping', 'cornering_stiffness', 'unsprung_mass')


def vehicle_from_parameters(p: Mapping[str, Any], where: str) -> Vehicle:
    """Build the vehicle and its axle groups from validated parameters."""
    names = p['axles.names']
    on_trailer = p.get('axles.on_trailer', [False] * len(names))
    for key in (*_AXLE_FIELDS, 'steered', 'on_trailer'):
        if len(p.get(f'axles.{key}', on_trailer)) != len(names):
            raise ConfigError(f'{where}: axles.{key} must have one item per axle group '
                              f'({len(names)} in axles.names), got {len(p[f"axles.{key}"])}')
    try:
        groups = tuple(
            AxleGroup(name, *(p[f'axles.{key}'][i] for key in _AXLE_FIELDS),
                      steered=p['axles.steered'][i], on_trailer=on_trailer[i])
            for i, name in enumerate(names))
        fields = {k.removeprefix('vehicle.'): v for k, v in p.items()
                  if k.startswith('vehicle.')}
        trailer = Trailer(**{k.removeprefix('trailer.'): v for k, v in p.items()
                             if k.startswith('trailer.')}) if 'trailer.hitch_x' in p else None
        return Vehicle(**fields, axle_groups=groups, trailer=trailer)
    except ValueError as exc:
        raise ConfigError(f'{where}: vehicle: {exc}') from None


def shipped_config(name: str) -> Path:
    """Path of a configuration shipped with the package, e.g. ``'tank_semitrailer.yaml'``.

    Looks in the source checkout's ``config/``, then in ``share/tank_slosh_ros/config`` of the
    Python prefix (pip) and of the ament index (colcon).

    Raises:
        ConfigError: If no such file is shipped.
    """
    here = Path(__file__).resolve().parent
    places = [here.parent / 'config', Path(sys.prefix) / 'share' / 'tank_slosh_ros' / 'config']
    try:
        from ament_index_python.packages import get_package_share_directory

        places.append(Path(get_package_share_directory('tank_slosh_ros')) / 'config')
    except Exception:  # no ament index (plain pip install), or the package is not in it
        pass
    for place in places:
        if (place / name).is_file():
            return place / name
    raise ConfigError(f'no shipped configuration {name!r} (looked in '
                      f'{", ".join(map(str, places))})')


def load_config(path: str | Path) -> Config:
    """Read and validate a vehicle configuration (a ROS 2 parameter file).

    Raises:
        ConfigError: Naming the file and the offending key, on any problem.

    """
    return config_from_parameters(read_parameter_file(path), str(path))
