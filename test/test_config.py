"""Configuration files: the shipped ones load, bad ones fail with a message naming the key."""

from pathlib import Path

import pytest

from tank_slosh_ros.config import PARAMETERS, load_config
from tank_slosh_ros.errors import ConfigError
from tank_slosh_ros.physics.sections import Circle, Ellipse, ModifiedOval

CONFIG = Path(__file__).resolve().parents[1] / 'config'


@pytest.mark.parametrize('path', sorted(CONFIG.glob('*.yaml')), ids=lambda p: p.name)
def test_shipped_configs_load(path):
    cfg = load_config(path)
    assert cfg.tank.total_liquid_mass > 0.0


def test_paper_tanks():
    assert load_config(CONFIG / 'paper_tank_ellipse_2400x1800.yaml').tank.section == \
        Ellipse(2.4, 1.8)
    assert load_config(CONFIG / 'paper_tank_ellipse_2200x1600.yaml').tank.section == \
        Ellipse(2.2, 1.6)
    assert load_config(CONFIG / 'paper_tank_circle_r940.yaml').tank.section == Circle(1.88)
    # 2.36 m makes the paper's 4000 kg of water a half fill of the 2.4 m x 1.8 m tank.
    tank = load_config(CONFIG / 'paper_tank_ellipse_2400x1800.yaml').tank
    assert tank.total_liquid_mass == pytest.approx(4000.0, rel=0.002)


def test_compartments_are_laid_front_to_rear():
    tank = load_config(CONFIG / 'example_modified_oval_3comp.yaml').tank
    assert isinstance(tank.section, ModifiedOval)
    assert [c.x_centre for c in tank.compartments] == [-1.75, -5.0, -8.25]
    assert tank.liquid_mass(1) == 0.0


def _write(tmp_path, body: str) -> Path:
    path = tmp_path / 'c.yaml'
    path.write_text(body)
    return path


GOOD = """\
tank_slosh_monitor:
  ros__parameters:
    tank:
      section: ellipse
      width: 2.4
      height: 1.8
      compartment_lengths: [4.0]
      fill: [0.5]
"""


def test_wildcard_and_node_entry_merge(tmp_path):
    body = GOOD + '/**:\n  ros__parameters:\n    tank:\n      liquid_density: 850.0\n'
    cfg = load_config(_write(tmp_path, body))
    assert cfg.tank.density == 850.0


@pytest.mark.parametrize('body, match', [
    (GOOD.replace('width', 'widht'), 'unknown parameter tank.widht'),
    (GOOD.replace('2.4', '2'), 'tank.width must be a floating-point number.*2.0'),
    (GOOD.replace('2.4', '-2.4'), r'tank.width = -2.4 is out of range \(0, 10\] m'),
    (GOOD.replace('[0.5]', '[1.5]'), r'tank.fill\[0\] = 1.5 is out of range'),
    (GOOD.replace('[0.5]', '[0.5, 0.5]'), 'one volume fraction per compartment'),
    (GOOD.replace('ellipse', 'triangle'), "tank.section = 'triangle' is not one of"),
    (GOOD.replace('      height: 1.8\n', ''), 'missing parameter tank.height'),
    (GOOD + '      diameter: 2.0\n', 'tank.diameter does not apply to section ellipse'),
    (GOOD.replace('tank_slosh_monitor', 'other_node'), 'no parameters for node'),
    ('tank: [', 'not valid YAML'),
    (GOOD.replace('section: ellipse', 'section: modified_oval') + '      side_radius: 1.0\n',
     'side_radius must be in'),
])
def test_bad_configs_name_the_key(tmp_path, body, match):
    with pytest.raises(ConfigError, match=match):
        load_config(_write(tmp_path, body))


def test_missing_file():
    with pytest.raises(ConfigError, match='cannot read'):
        load_config('/nonexistent/tank.yaml')


def test_every_parameter_is_documented():
    for p in PARAMETERS:
        assert p.description and p.name.count('.') >= 1


def test_monitor_settings_defaults_and_values(tmp_path):
    settings = load_config(_write(tmp_path, GOOD)).settings  # a tank-only file: all defaults
    assert settings.imu.frame_id == 'imu_link' and settings.imu.rotation == (0.0, 0.0, 0.0)
    assert settings.estimator.horizon == 3.0 and settings.estimator.prediction_rate == 10.0
    assert settings.warning.warn_ltr == 0.6 and settings.warning.error_ttr == 1.0
    assert settings.steering.message == 'float64' and settings.speed.message == 'odometry'
    assert settings.node.diagnostics_rate == 1.0
    shipped = load_config(CONFIG / 'tank_semitrailer.yaml').settings
    assert shipped.imu.position == (-7.85, 0.0, 1.3)
    body = GOOD + ('    imu:\n      position: [1.0, 0.0, 2.0]\n      frame_id: ""\n'
                   '    warning:\n      hold_time: 2.0\n')
    settings = load_config(_write(tmp_path, body)).settings
    assert settings.imu.position == (1.0, 0.0, 2.0) and settings.imu.frame_id == ''
    assert settings.warning.hold_time == 2.0


@pytest.mark.parametrize('extra, match', [
    ('    imu:\n      rotation: [0.0, 0.0]\n', 'imu.rotation must have 3 items'),
    ('    imu:\n      rotation: [0.0, 0.0, 7.0]\n', r'imu.rotation\[2\] = 7.0 is out of range'),
    ('    steering:\n      message: ackermann\n', "steering.message = 'ackermann' is not one"),
    ('    estimator:\n      horizon: 3\n', 'estimator.horizon must be a floating-point'),
    ('    estimator:\n      prediction_rate: 0.0\n', 'estimator.prediction_rate = 0.0 is out'),
    ('    warning:\n      warn_ltr: 0.9\n', 'warning.warn_ltr .* must be below warning.error_ltr'),
    ('    warning:\n      warn_ttr: 0.5\n', 'warning.warn_ttr .* must be above warning.error_ttr'),
    ('    warning:\n      hysteresis: 0.6\n', r'warning.hysteresis = 0.6 is out of range'),
    ('    node:\n      rate: 1.0\n', 'unknown parameter node.rate'),
    # issue 12 item 6: rates and timeouts the node cannot honour (a 1e-10 Hz timer overflowed
    # rclpy's nanosecond period; a 1e-300 s timeout left the node STALE for good)
    ('    node:\n      status_rate: 1.0e-10\n', r'node.status_rate = 1e-10 is out of range'),
    ('    node:\n      diagnostics_rate: 0.01\n', r'node.diagnostics_rate = 0.01 is out'),
    ('    node:\n      marker_rate: 1.0e-10\n', r'node.marker_rate = 1e-10 is out of range'),
    ('    estimator:\n      imu_timeout: 1.0e-300\n', r'estimator.imu_timeout = 1e-300 is out'),
    ('    estimator:\n      input_timeout: 0.001\n', r'estimator.input_timeout = 0.001 is out'),
    ('    warning:\n      ltr_bandwidth: 0.0\n', r'warning.ltr_bandwidth = 0.0 is out of range'),
    ('    warning:\n      static_bandwidth: 0.0\n', r'warning.static_bandwidth = 0.0 is out'),
    # issue 16: the topic statuses' windows are [min, max] pairs
    ('    node:\n      imu_rate: [200.0, 50.0]\n', r'node.imu_rate must be \[min, max\]'),
    ('    node:\n      stamp_delay: [-1.0]\n', r'node.stamp_delay must be \[min, max\]'),
    ('    node:\n      speed_rate: [-1.0, 5.0]\n', r'node.speed_rate\[0\] = -1.0 is out'),
])
def test_bad_monitor_settings_name_the_key(tmp_path, extra, match):
    with pytest.raises(ConfigError, match=match):
        load_config(_write(tmp_path, GOOD + extra))


@pytest.mark.parametrize(('body', 'match'), [
    (b'tank_slosh_monitor:\n  ros__parameters:\n    tank:\n      fill: &a [0.5]\n'
     b'      compartment_lengths: *a\n', 'aliases .* are not allowed'),
    (b'tank_slosh_monitor:\n  ros__parameters:\n    tank:\n      fill: [0.5]\n'
     b'      fill: [0.6]\n', "duplicate key 'fill'"),
    (b'tank_slosh_monitor:\n  ros__parameters:\n    tank:\n      section: \xff\xfe\n',
     'not UTF-8 text'),
    (b'# ' + b'x' * (1 << 20) + b'\n', 'larger than 1024 KiB'),
])
def test_issue12_config_inputs_are_bounded(tmp_path, body, match):
    """Item 13: an alias bomb, a duplicate key, a non-UTF-8 file and an oversized one are one
    clear error that names the file."""
    path = tmp_path / 'c.yaml'
    path.write_bytes(body)
    with pytest.raises(ConfigError, match=f'c.yaml: .*{match}'):
        load_config(path)


def test_issue12_a_device_is_not_read_as_a_config():
    """Item 13: ``info /dev/zero`` read until memory ran out."""
    with pytest.raises(ConfigError, match='/dev/zero: not a regular file'):
        load_config('/dev/zero')


def test_issue16_hardware_id_is_the_vehicles_name(tmp_path):
    assert load_config(CONFIG / 'tank_semitrailer.yaml').hardware_id == 'tank_semitrailer'
    named = load_config(_write(tmp_path, GOOD + '    node:\n      hardware_id: truck_7\n'))
    assert named.hardware_id == 'truck_7'
    node = load_config(_write(tmp_path, GOOD)).settings.node
    assert (node.imu_rate, node.stamp_delay) == ((50.0, 1000.0), (-1.0, 5.0))
