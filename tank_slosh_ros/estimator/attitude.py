"""Roll and pitch of base_link: from the IMU's orientation when it has one, else a filter.

With a valid orientation (``orientation_covariance[0] != -1``, a finite quaternion of non-zero
norm within 45° of the low-passed specific force) the roll and pitch are those of the
quaternion turned into base_link (``frames.Mounting.roll_pitch``).  The filter below runs on
beside it and is never set from it: when the orientation goes away the filter goes on from its
own state, so that a glitched orientation leaves nothing behind (a one-sample quaternion that
seeded the filter with 0.9 rad of roll kept the LTR 0.26 off for seconds).

Without one, a complementary filter (Mahony, Hamel & Pflimlin, IEEE T-AC 53(5), 2008, in its
first-order Euler-angle form): the Euler-angle rates from the gyro (ZYX kinematics, Fossen 2011
eq. 2.41: ``φ̇ = p + (q sin φ + r cos φ) tan θ``, ``θ̇ = q cos φ - r sin φ``) are integrated and
pulled towards the angles of the gravity vector seen by the accelerometer with the time constant
``τ`` (``estimator.attitude_time_constant``, default 1 s)::

    φ ← φ + (φ̇ + (φ_acc - φ)/τ) dt.

The accelerometer sees gravity plus its own point's acceleration, which is taken out before
the angles are read.  A truck's body is kinematically known only at the point of its unit that
has no lateral velocity, the rear axle group (of the tractor, or of the semitrailer for an IMU
behind the fifth wheel; the cornering-stiffness weighted mean x of its groups, at y = z = 0):
there the acceleration in the body's axes is ``(u̇, u r)``.  So the specific force is moved
from the IMU to that point by rigid-body kinematics (``f_0 = f - ω̇ × Δ - ω × (ω × Δ)``,
``Δ`` the IMU's position from the point; Greenwood 1988 sec. 2.3; ``ω̇`` the raw difference of
the gyro, unlagged, whose noise telescopes in the filter's average) and then
``φ_acc = atan2(f_0y - u r, f_0z)``, ``θ_acc = atan2(-(f_0x - u̇), √((f_0y - u r)² + f_0z²))``.
Removing ``u r`` at base_link's origin instead, as a single-track model's C.G. would, turned an
IMU 7.85 m behind the steer axle into 0.12 rad of false roll in a lane change.  Tyre slip moves
the point without lateral velocity with the lateral acceleration, so in yaw transients the
correction is least sure: there the accelerometer's pull is reduced by ``1/(1 + (ṙ/ṙ_g)²)``
(``YAW_ACCEL_GATE``, with ``ṙ`` smoothed by two 0.1 s stages), and the gyro, which sees the
body's roll directly, carries the estimate; in a steady turn ``ṙ = 0`` and ``u r`` is exact at
any point.  Without speed nothing is taken out, and the roll reads ``atan(a_y/g)`` too high in
a steady turn after a few ``τ``: the estimate is flagged IMU-only then.  ``τ = 1 s`` trusts
the gyro over the body's roll and pitch motion (suspension
roll modes 0.5-2 Hz) and the accelerometer beyond a few seconds, where gyro bias drift
(0.01-0.1 °/s for automotive MEMS gyros) would otherwise add up.
"""

from __future__ import annotations

from tank_slosh_ros.estimator import _kernels
from tank_slosh_ros.estimator.frames import Vec3

__all__ = ['YAW_ACCEL_GATE', 'AttitudeFilter']

YAW_ACCEL_GATE = 0.05
"""``ṙ_g``, rad/s²: at the 0.3-0.5 rad/s² of a lane change the accelerometer's pull is 1/40 to
1/100 of its steady value, at 0.05 rad/s² (the start of a gentle turn) half."""


class AttitudeFilter:
    """Roll and pitch of base_link, rad.

    The filter's arithmetic is the compiled ``estimator._kernels`` one (``gravity_angles``,
    ``attitude_step``) that the estimator runs per sample inside ``_kernels.imu_step``.

    Args:
        time_constant: ``τ`` of the complementary filter, s.
    """

    __slots__ = ('pitch', 'roll', 'tau')

    def __init__(self, *, time_constant: float) -> None:
        self.tau = float(time_constant)
        self.roll = 0.0
        self.pitch = 0.0

    def reset(self, f: Vec3, *, speed: float = 0.0, yaw_rate: float = 0.0,
              accel: float = 0.0) -> None:
        """Start from the accelerometer's angles.

        Args:
            f: Specific force at the unit's point without lateral velocity, base_link axes,
                m/s².
            speed: Forward speed, m/s.
            yaw_rate: Yaw rate, rad/s.
            accel: Forward acceleration, m/s².
        """
        self.roll, self.pitch = _kernels.gravity_angles(
            float(f[0]), float(f[1]), float(f[2]), float(speed), float(yaw_rate), float(accel))

    def set(self, roll: float, pitch: float) -> None:
        """Take the angles from an orientation, rad."""
        self.roll, self.pitch = roll, pitch

    def update(self, dt: float, f: Vec3, omega: Vec3, *, speed: float = 0.0,
               accel: float = 0.0, yaw_accel: float = 0.0,
               gate: float = YAW_ACCEL_GATE) -> tuple[float, float]:
        """One filter step.

        Args:
            dt: Time since the previous sample, s.
            f: Specific force at the unit's point without lateral velocity, base_link axes,
                m/s².
            omega: Angular rate in base_link, rad/s.
            speed: Forward speed, m/s (0 when unknown).
            accel: Forward acceleration ``u̇``, m/s² (0 when unknown).
            yaw_accel: Smoothed yaw acceleration ``ṙ``, rad/s² (the gate's).
            gate: ``ṙ_g``, rad/s² (0: no gate).

        Returns:
            ``(roll, pitch)``, rad.
        """
        self.roll, self.pitch = _kernels.attitude_step(
            self.roll, self.pitch, float(dt), self.tau, float(f[0]), float(f[1]), float(f[2]),
            float(omega[0]), float(omega[1]), float(omega[2]), float(speed), float(accel),
            float(gate), float(yaw_accel))
        return self.roll, self.pitch
