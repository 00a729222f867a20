"""IMU mounting: IMU-frame measurements into base_link (REP 145 specific force, REP 103 axes).

The IMU frame is turned by ``imu.rotation = [roll, pitch, yaw]`` relative to base_link, so a
vector's base_link components are ``v_b = R v_imu`` with ``R = Rz(yaw) Ry(pitch) Rx(roll)``
(``rigid_body.rotation_zyx``, Fossen 2011 eq. 2.18).  The IMU sits at ``r = imu.position`` in
base_link on the rigid sprung body, so the specific force at the base_link origin follows from
rigid-body kinematics (gravity is the same at both points; e.g. Greenwood, *Principles of
Dynamics*, 1988, sec. 2.3)::

    f_O = f_IMU - ω̇ × r - ω × (ω × r).

Roll and pitch of base_link come from an IMU orientation (IMU frame in a gravity-aligned world
frame) as ``R_wb = R_wi Rᵀ``; roll ``atan2(R_wb[2,1], R_wb[2,2])``, pitch ``-asin(R_wb[2,0])``
(ZYX Euler angles, Fossen 2011 eq. 2.32).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from tank_slosh_ros.estimator import _kernels
from tank_slosh_ros.physics.rigid_body import rotation_zyx

__all__ = ['Mounting', 'Vec3']

Vec3 = tuple[float, float, float]


class Mounting:
    """The IMU's rotation and lever arm in base_link.

    The arithmetic is the compiled ``estimator._kernels`` one (``rotate``, ``at_origin``,
    ``roll_pitch``) that the estimator runs per sample inside ``_kernels.imu_step``.

    Args:
        rotation: ``(roll, pitch, yaw)`` of the IMU frame in base_link, rad.
        position: ``(x, y, z)`` of the IMU in base_link, m.
    """

    __slots__ = ('matrix', 'position')

    def __init__(self, rotation: Sequence[float], position: Sequence[float]) -> None:
        roll, pitch, yaw = (float(v) for v in rotation)
        self.matrix = np.ascontiguousarray(rotation_zyx(roll, pitch, yaw), dtype=float).ravel()
        """``R`` row-major, ``(9,)``."""
        self.position: Vec3 = tuple(float(v) for v in position)  # type: ignore[assignment]

    def rotate(self, v: Sequence[float]) -> Vec3:
        """IMU-frame components of a vector into base_link components (same units)."""
        return _kernels.rotate(self.matrix, float(v[0]), float(v[1]), float(v[2]))

    def specific_force_at_origin(self, f_b: Vec3, omega: Vec3, omega_dot: Vec3) -> Vec3:
        """Specific force at the base_link origin from the IMU's (base_link axes).

        Args:
            f_b: Specific force at the IMU, base_link axes, m/s².
            omega: Angular rate, base_link axes, rad/s.
            omega_dot: Angular acceleration, rad/s².

        Returns:
            ``f_O``, m/s².
        """
        return _kernels.at_origin(*map(float, f_b), *map(float, omega), *map(float, omega_dot),
                                  *self.position)

    def diagnose(self, f_b: Sequence[float]) -> str:
        """Which IMU axis the specific force ``f_b`` (base_link, m/s²) lies on, and the fix.

        ``f_b`` turned back into the IMU frame (``Rᵀ f_b``); its largest component names the
        axis that points up, and the ``imu.rotation`` that maps that axis to +z of base_link
        (REP 145).  Gravity fixes roll and pitch only: the rotation's yaw is not known from it.
        """
        r = self.matrix.reshape(3, 3)
        f = r.T @ np.asarray(f_b, dtype=float)
        if not np.all(np.isfinite(f)) or not np.any(f):
            return 'check imu.rotation and that linear_acceleration includes gravity'
        i = int(np.argmax(np.abs(f)))
        sign = '+' if f[i] > 0.0 else '-'
        axis = f'{sign}{"xyz"[i]}'
        fix = {'+x': (0.0, -math.pi / 2), '-x': (0.0, math.pi / 2), '+y': (math.pi / 2, 0.0),
               '-y': (-math.pi / 2, 0.0), '+z': (0.0, 0.0), '-z': (math.pi, 0.0)}[axis]
        where = f'gravity lies on the IMU\'s {axis} axis ({f[i]:.2f} m/s²)'
        if axis == '+z':
            return (f'{where}: imu.rotation is as expected there; check that '
                    f'linear_acceleration includes gravity and is in m/s²')
        return (f'{where}: imu.rotation [{fix[0]:.4f}, {fix[1]:.4f}, 0.0] (plus the yaw of the '
                f'mounting, which gravity does not show) puts it on +z of base_link')

    def roll_pitch(self, q: Sequence[float]) -> tuple[float, float]:
        """Roll and pitch of base_link (rad) from the IMU orientation quaternion ``(x, y, z, w)``.

        The quaternion must be normalised.
        """
        return _kernels.roll_pitch(self.matrix, *(float(v) for v in q[:4]))
