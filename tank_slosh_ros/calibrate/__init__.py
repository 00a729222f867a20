"""``tank-slosh calibrate``: a truck's own parameters from its recorded drives (no ROS).

This version identifies the IMU mounting (``imu.rotation``, ``calibrate.mounting``): roll and
pitch from gravity at standstill, yaw from the direction of straight-line acceleration, each
with a 95 % interval.  The steering ratio and understeer gradient, the axle cornering
stiffnesses, the roll stiffness and damping and the C.G. height are not identified yet: they
keep their configured values, and the report says so.

- :mod:`.drives` reads a bag's IMU and odometry with the readers of ``replay``;
- :mod:`.mounting` estimates the mounting;
- :mod:`.paramfile` writes the new parameter file, the input's keys and comments kept;
- :mod:`.report` writes the Markdown report and its plot.
"""

from tank_slosh_ros.calibrate.drives import read_drive
from tank_slosh_ros.calibrate.mounting import (
    AngleEstimate,
    DriveSignals,
    MountingEstimate,
    estimate_mounting,
    rotation_matrix,
)
from tank_slosh_ros.calibrate.paramfile import write_parameter_file

NOT_IDENTIFIED = (
    ('steering.ratio', 'steering ratio and understeer gradient'),
    ('axles.cornering_stiffness', 'axle cornering stiffnesses'),
    ('axles.suspension_stiffness', 'suspension roll stiffness and roll damping'),
    ('vehicle.sprung_cg_height', 'C.G. height'),
)
"""What this version does not identify (a parameter, and what it stands for): kept as
configured."""

__all__ = ['NOT_IDENTIFIED', 'AngleEstimate', 'DriveSignals', 'MountingEstimate',
           'estimate_mounting', 'read_drive', 'rotation_matrix',
           'write_parameter_file']
