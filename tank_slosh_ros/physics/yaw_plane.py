"""Yaw-plane single-track models: a rigid vehicle, or a tractor with a semitrailer.

Single-track (bicycle) models with the axle groups' lateral tyre forces
``F_i = -μ F_zi tanh(C_i α_i / (μ F_zi))`` (linear ``-C_i α_i`` at small slip, saturating at
the friction limit; a smooth stand-in for the Fiala brush model; Gillespie, *Fundamentals of
Vehicle Dynamics*, 1992, ch. 6) and the forward speed ``u`` prescribed by the manoeuvre.

- Rigid vehicle: generalised speeds ``w = (v, r)`` (lateral velocity of the C.G., yaw rate).
- Tractor-semitrailer: ``w = (v_1, r_1, r_2)`` with the semitrailer pinned at the fifth wheel
  (articulation angle ``γ = ψ_1 - ψ_2``), the linear-tyre version of which is the classic
  three-degree-of-freedom articulated model (e.g. Vlk, Vehicle System Dynamics 11, 1982;
  Luijten, TU/e MSc thesis 2010).  A rigid single-unit model of a tractor-semitrailer would
  make the drive and trailer axles, 7-8 m apart, fight each other in every turn.

Equations by Kane's method: with ``∂v_b/∂w`` the partial velocities of each body's C.G. and of
each tyre contact point, ``M ẇ = Σ_tyres Pᵀ F - Σ_bodies m_b Pᵀ a_b0``, where ``a_b0`` holds the
velocity-product accelerations.  Ground frame: X along the initial heading, Y left, ψ
counter-clockwise (REP 103).  State ``[X, Y, ψ_1, u, v_1, r_1]`` plus ``[γ, r_2]`` for a
semitrailer; ``(X, Y)`` is the tractor's (or vehicle's) C.G.

The equations are evaluated by ``_kernels.yaw_derivatives`` (their one implementation); this
class packs the parameters into its array.
"""

from __future__ import annotations

import numpy as np

from tank_slosh_ros.physics import _kernels as kn

__all__ = ['YawPlane']


class YawPlane:
    """Single-track yaw-plane model of one vehicle with its load.

    Args:
        axle_x: Axle group positions in the vehicle frame (first axle at 0), m.
        cornering: Cornering stiffness per group, N/rad.
        steered: Whether each group is steered.
        on_trailer: Whether each group belongs to the semitrailer.
        axle_loads: Static vertical loads per group, N (the friction caps).
        friction: Tyre-road friction coefficient.
        masses: ``(m, x, yaw inertia about own C.G.)`` of every rigid part (kg, m, kg·m²) and
            whether it rides on the semitrailer, as ``(m, x, i_z, on_trailer)``.
        hitch_x: Fifth-wheel position, m, or ``None`` for a rigid vehicle.
    """

    def __init__(self, *, axle_x: np.ndarray, cornering: np.ndarray, steered: np.ndarray,
                 on_trailer: np.ndarray, axle_loads: np.ndarray, friction: float,
                 masses: list[tuple[float, float, float, bool]], hitch_x: float | None
                 ) -> None:
        self._arguments = {'axle_x': axle_x, 'steered': steered, 'on_trailer': on_trailer,
                           'axle_loads': axle_loads, 'friction': friction, 'masses': masses,
                           'hitch_x': hitch_x}
        self.articulated = hitch_x is not None
        self.n_states = 8 if self.articulated else 6
        self._cornering = np.asarray(cornering, dtype=float)
        self._steered = np.asarray(steered, dtype=bool)
        trailer = np.asarray(on_trailer, dtype=bool) & self.articulated
        self._trailer_axle = trailer
        self._cap = friction * np.asarray(axle_loads, dtype=float)
        units = [(False,), (True,)] if self.articulated else [(False,)]
        self.unit_mass, self.unit_cg, self.unit_inertia = [], [], []
        for (on_t,) in units:
            parts = [p for p in masses if (p[3] and self.articulated) == on_t]
            m = sum(p[0] for p in parts)
            x = sum(p[0] * p[1] for p in parts) / m
            i_z = sum(p[2] + p[0] * (p[1] - x) ** 2 for p in parts)
            self.unit_mass.append(m)
            self.unit_cg.append(x)
            self.unit_inertia.append(i_z)
        x_axle = np.asarray(axle_x, dtype=float)
        x1 = self.unit_cg[0]
        # Lever of each tyre point: from the tractor C.G. (tractor axles) or, backwards,
        # from the hitch (semitrailer axles).
        self._lever = np.where(trailer, (hitch_x or 0.0) - x_axle, x_axle - x1)
        self._l_hitch = hitch_x - x1 if self.articulated else 0.0
        self._d2 = hitch_x - self.unit_cg[1] if self.articulated else 0.0
        header = np.zeros(kn.YP_HEADER)
        header[kn.YP_ARTICULATED] = float(self.articulated)
        header[kn.YP_N_GROUPS] = len(x_axle)
        header[kn.YP_M1], header[kn.YP_I1] = self.unit_mass[0], self.unit_inertia[0]
        if self.articulated:
            header[kn.YP_M2], header[kn.YP_I2] = self.unit_mass[1], self.unit_inertia[1]
        header[kn.YP_L_HITCH], header[kn.YP_D2] = self._l_hitch, self._d2
        groups = np.column_stack([self._lever, trailer, self._steered, self._cornering,
                                  self._cap]).astype(np.float64)
        self.kernel_array = np.ascontiguousarray(np.concatenate([header, groups.ravel()]))
        """The parameter array ``yp`` of ``_kernels.yaw_derivatives``."""

    @property
    def cornering(self) -> np.ndarray:
        """Cornering stiffness per group, N/rad (a copy)."""
        return self._cornering.copy()

    @property
    def steered(self) -> np.ndarray:
        """Whether each group is steered (a copy)."""
        return self._steered.copy()

    @property
    def trailer_axles(self) -> np.ndarray:
        """Whether each group is on the semitrailer (a copy; all False when rigid)."""
        return self._trailer_axle.copy()

    def with_cornering(self, cornering: np.ndarray) -> YawPlane:
        """The same vehicle with the cornering stiffness per group ``cornering`` (N/rad)."""
        return YawPlane(cornering=np.asarray(cornering, dtype=float), **self._arguments)

    @property
    def mass(self) -> float:
        """Total mass, kg."""
        return float(sum(self.unit_mass))

    def initial_state(self, speed: float) -> np.ndarray:
        """Driving straight along +X at ``speed`` m/s."""
        x = np.zeros(self.n_states)
        x[3] = speed
        return x

    def derivatives(self, x: np.ndarray, delta: float, a_x: float
                    ) -> tuple[np.ndarray, float, np.ndarray]:
        """State derivative, the lateral acceleration for the roll plane and tyre forces.

        Args:
            x: Yaw-plane state (module docstring).
            delta: Road-wheel angle of the steered groups, rad (+left).
            a_x: Longitudinal acceleration ``u̇``, m/s².

        Returns:
            ``(ẋ, a_y, F)``: derivative, mass-weighted lateral acceleration of the units in
            their own axes ``Σ m_b a_b·n_b / Σ m_b`` (m/s², +left) and lateral tyre forces per
            group (N).
        """
        head = np.empty(self.n_states)
        forces = np.empty(len(self._lever))
        a_y = kn.yaw_derivatives(self.kernel_array, np.ascontiguousarray(x, dtype=np.float64),
                                 float(delta), float(a_x), head, forces)
        return head, float(a_y), forces
