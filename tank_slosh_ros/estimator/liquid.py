"""The liquid of every compartment: its dynamic slosh state and its wrench on the vehicle.

Model: ``tank_slosh_ros.physics.slosh.TankSlosh`` (per compartment a lateral and a longitudinal
fixed-mass-plus-sloshing-mass model whose bob runs on the scaled quasi-static C.G. locus; see
that module).  It is driven by the measured specific force at the base_link origin, the
measured angular rate and the estimated angular acceleration, all in base_link axes, which are
the tank's axes (the tank is fixed on the sprung body): compartment ``i``'s centre sits at
``(tank_x_front + x_i, 0, tank_centre_height)`` in base_link, and each compartment feels the
specific force transported there by rigid-body kinematics.

Integration: classical RK4 with a fixed step, the inputs held as a first-order hold between two
IMU samples (``_kernels.rk4_step``), over sub-steps no longer than

    h_max = min(0.02 s, 0.25 / ω_max),

``ω_max`` the largest lateral or longitudinal sloshing frequency of the compartments (rad/s).
Why that is adequate: road tanks slosh at 2-6 rad/s (0.3-1 Hz; 3.2 rad/s laterally for the
shipped semitrailer at 60 %), so ``ω h <= 0.25``; RK4 applied to an oscillator has a relative
amplitude error per step of about ``(ωh)^6/144`` and a phase error of ``(ωh)^4/120`` per radian
(Hairer, Nørsett & Wanner, *Solving ODEs I*, 2nd ed., 1993, sec. II.2): at ``ωh = 0.25``,
2e-6 per step and 3e-5 of the period, far below the ~1 % to which the model itself is known;
the stability limit ``|ωh| < 2.8`` is ten times away.  At IMU rates of 100 Hz and above this is
one RK4 step per sample; a 50 Hz IMU gets 2 (dt = 20 ms > h_max only when ω_max > 12.5 rad/s).
What limits the accuracy is the hold between samples, not the integrator.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Sequence

import numpy as np

from tank_slosh_ros.estimator import _kernels
from tank_slosh_ros.model_cache import load_or_build
from tank_slosh_ros.physics import slosh
from tank_slosh_ros.physics.tank import Tank
from tank_slosh_ros.physics.vehicle import Vehicle

__all__ = ['H_MAX', 'LiquidModel']

H_MAX = 0.02
"""Longest integration sub-step, s (see the module docstring)."""

_OMEGA_H = 0.25
"""Largest ``ω h`` of a sub-step (rad)."""


@functools.lru_cache(maxsize=32)
def _tank_slosh(tank: Tank) -> slosh.TankSlosh:
    """``TankSlosh.from_tank``, cached per tank and fills (the models are immutable).

    A replay of many bags of one vehicle in one process builds each fill's model once, and
    ``model_cache`` keeps it on disk for the next process.
    """
    return load_or_build('tank_slosh', (tank,), lambda: slosh.TankSlosh.from_tank(tank))


def _tables(plane: slosh._PlanarSlosh, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Kernel arrays ``(coef (n, 3, 6), par (9,))`` of one plane model."""
    par = np.array([plane.mass, plane.m0, plane.m1, plane.omega1, plane.damping_ratio,
                    plane.quadratic_damping, *plane.fixed_mass_position,
                    1.0 if plane.sloshes else 0.0])
    if plane.curve is None:
        return np.zeros((n, 3, 6)), np.nan_to_num(par)
    # The path spline's per-interval Taylor coefficients (physics.slosh._PeriodicCurve).
    return np.asarray(plane.curve._coef, dtype=float), par


class LiquidModel:
    """Slosh state and wrench of every compartment of one tank on one vehicle.

    Args:
        tank: The tank with its current fills.
        vehicle: Where the tank sits (``tank_x_front``, ``tank_centre_height``).
    """

    def __init__(self, tank: Tank, vehicle: Vehicle) -> None:
        self.vehicle = vehicle
        self._cache: dict[tuple[float, ...], tuple] = {}
        self.states = np.zeros((len(tank.compartments), 4))
        self._dots = np.zeros((len(tank.compartments), 4))
        self._out6 = np.zeros(6)
        self._cg = np.zeros((len(tank.compartments), 2))
        self._f = np.zeros(3)
        self._f1 = np.zeros(3)
        self._w = np.zeros(3)
        self._w1 = np.zeros(3)
        self._wd = np.zeros(3)
        self.set_tank(tank)

    # -- construction -----------------------------------------------------------------------
    def set_tank(self, tank: Tank) -> None:
        """Use the models of ``tank``'s fills (built once per set of fills, ~0.1-0.5 s each).

        Slosh angles of compartments that still slosh are kept; the others are zeroed.
        """
        key = tuple(c.fill for c in tank.compartments)
        if key not in self._cache:
            model = _tank_slosh(tank)
            n_lat = max((c.lateral.curve._coef.shape[0] for c in model.compartments
                         if c.lateral.curve is not None), default=64)
            n_lon = max((c.longitudinal.curve._coef.shape[0] for c in model.compartments
                         if c.longitudinal.curve is not None), default=64)
            lat = [_tables(c.lateral, n_lat) for c in model.compartments]
            lon = [_tables(c.longitudinal, n_lon) for c in model.compartments]
            v = self.vehicle
            offsets = np.array([[v.tank_x_front + c.x_centre, 0.0, v.tank_centre_height]
                                for c in model.compartments])
            freqs = [p.omega1 for c in model.compartments
                     for p in (c.lateral, c.longitudinal) if p.sloshes]
            self._cache[key] = (model, np.stack([a for a, _ in lat]),
                                np.stack([b for _, b in lat]), np.stack([a for a, _ in lon]),
                                np.stack([b for _, b in lon]), offsets,
                                max(freqs, default=0.0))
        (self.model, self._coef_lat, self._par_lat, self._coef_lon, self._par_lon,
         self._offsets, omega_max) = self._cache[key]
        self.tank = tank
        self._fills = key
        self.h_max = min(H_MAX, _OMEGA_H / omega_max) if omega_max > 0.0 else H_MAX
        for c, comp in enumerate(self.model.compartments):
            if not comp.lateral.sloshes:
                self.states[c, 0:2] = 0.0
            if not comp.longitudinal.sloshes:
                self.states[c, 2:4] = 0.0

    def with_fills(self, fills: Sequence[float]) -> Tank:
        """A copy of the current tank with ``fills`` (volume fractions, front to rear)."""
        comps = tuple(dataclasses.replace(c, fill=float(f))
                      for c, f in zip(self.tank.compartments, fills, strict=True))
        return dataclasses.replace(self.tank, compartments=comps)

    @property
    def mass(self) -> float:
        """Liquid mass of all compartments, kg."""
        return self.model.mass

    @property
    def fills(self) -> tuple[float, ...]:
        """Volume fraction per compartment."""
        return self._fills

    @property
    def kernel_args(self) -> tuple[np.ndarray, ...]:
        """``(coef_lat, par_lat, coef_lon, par_lon, offsets, states)`` for ``_kernels``."""
        return (self._coef_lat, self._par_lat, self._coef_lon, self._par_lon, self._offsets,
                self.states)

    def substeps(self, dt: float) -> int:
        """RK4 sub-steps for an interval of ``dt`` s (``h <= h_max``)."""
        return max(1, math.ceil(dt / self.h_max - 1e-9))

    # -- state --------------------------------------------------------------------------------
    def reset(self, f: Sequence[float]) -> None:
        """At rest in equilibrium under the steady specific force ``f`` (base_link, m/s²)."""
        _kernels.rest_states(self._par_lat, self._par_lon, self.states, float(f[0]),
                             float(f[1]), float(f[2]))

    def step(self, dt: float, f0: Sequence[float], f1: Sequence[float], w0: Sequence[float],
             w1: Sequence[float], w_dot: Sequence[float]) -> None:
        """Advance the slosh state over ``dt`` s.

        Args:
            dt: Interval, s (> 0).
            f0: Specific force at the base_link origin at the start, m/s².
            f1: The same at the end, m/s².
            w0: Angular rate at the start, base_link axes, rad/s.
            w1: At the end, rad/s.
            w_dot: Angular acceleration over the interval, rad/s².
        """
        n_sub = self.substeps(dt)
        self._f[:] = f0
        self._f1[:] = f1
        self._w[:] = w0
        self._w1[:] = w1
        self._wd[:] = w_dot
        _kernels.rk4_step(self._coef_lat, self._par_lat, self._coef_lon, self._par_lon,
                          self._offsets, self.states, self._f, self._f1, self._w, self._w1,
                          self._wd, float(dt), n_sub)

    def wrench(self, f: Sequence[float], w: Sequence[float], w_dot: Sequence[float]
               ) -> tuple[float, float, float, float, float, float]:
        """``(X, Y, Z, K, M, N)`` of the liquid on the vehicle about the base_link origin.

        Args:
            f: Specific force at the base_link origin now, m/s².
            w: Angular rate, rad/s.
            w_dot: Angular acceleration, rad/s².

        Returns:
            N and N·m, base_link axes.
        """
        self._f[:] = f
        self._w[:] = w
        self._wd[:] = w_dot
        _kernels.wrench(self._coef_lat, self._par_lat, self._coef_lon, self._par_lon,
                        self._offsets, self.states, self._f, self._w, self._wd, self._out6)
        o = self._out6
        return (float(o[0]), float(o[1]), float(o[2]), float(o[3]), float(o[4]), float(o[5]))

    def centroids(self) -> tuple[tuple[float, float], ...]:
        """``(y, z)`` of each compartment's liquid, tank frame, m (NaN when empty)."""
        _kernels.centroids(self._coef_lat, self._par_lat, self.states, self._cg)
        return tuple((float(y), float(z)) for y, z in self._cg)
