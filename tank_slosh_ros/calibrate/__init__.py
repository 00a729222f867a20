"""``tank-slosh calibrate``: a truck's own parameters from its recorded drives (no ROS).

This version identifies the IMU mounting (``imu.rotation``, ``calibrate.mounting``: roll and
pitch from gravity at standstill, yaw from the direction of straight-line acceleration), the
effective steering ratio (``steering.ratio``, ``calibrate.steering``: steady turns, with the
understeer gradient where they are at two speeds) and the axle cornering stiffnesses
(``axles.cornering_stiffness``, ``calibrate.cornering``: the yaw plane fitted to the gyro over
transients, a factor per axle set) and the suspension roll stiffness
(``axles.suspension_stiffness``, ``calibrate.roll``: the roll gain of steady turns, the C.G.
height as configured) and the roll damping (``axles.suspension_damping``,
``calibrate.damping``: the coupled model's roll rate against the gyro over the transients),
each with a 95 % interval.  The C.G. height is not identified yet: it keeps its configured
value, and the report says so.

- :mod:`.drives` reads a bag's IMU and odometry with the readers of ``replay``;
- :mod:`.mounting` estimates the mounting;
- :mod:`.steering` the steering ratio and the understeer gradient;
- :mod:`.cornering` the cornering stiffnesses;
- :mod:`.roll` the suspension roll stiffness;
- :mod:`.damping` the suspension roll damping;
- :mod:`.lever` checks the sign of the IMU's lever arm (``imu.position`` x, not changed);
- :mod:`.paramfile` writes the new parameter file, the input's keys and comments kept;
- :mod:`.report` writes the Markdown report and its plot.
"""

from tank_slosh_ros.calibrate.drives import read_drive
from tank_slosh_ros.calibrate.mounting import (
    DriveSignals,
    Estimate,
    MountingEstimate,
    estimate_mounting,
    rotation_matrix,
)
from tank_slosh_ros.calibrate.paramfile import write_parameter_file
from tank_slosh_ros.calibrate.steering import (
    SteeringEstimate,
    estimate_steering,
    model_steady_gain,
)

NOT_IDENTIFIED = (
    ('vehicle.sprung_cg_height', 'C.G. height'),
)
"""What this version does not identify (a parameter, and what it stands for): kept as
configured."""

__all__ = [
    'NOT_IDENTIFIED',
    'DriveSignals',
    'Estimate',
    'MountingEstimate',
    'SteeringEstimate',
    'estimate_mounting',
    'estimate_steering',
    'model_steady_gain',
    'read_drive',
    'rotation_matrix',
    'write_parameter_file',
]
