"""Linear sloshing modes of a partly filled tank section, by finite elements.

The liquid at rest fills the region ``Ω`` of a tank cross-section below the horizontal free
surface ``Γ_F``; the rest of its boundary is the wetted wall ``Γ_W``.  Small-amplitude sloshing
in potential flow is the eigenproblem of the seed paper's eq. (17) (Abramson, NASA SP-106,
1966, ch. 2; Ibrahim, *Liquid Sloshing Dynamics*, 2005, sec. 2.2)::

    ∇²φ = 0 in Ω,    ∂φ/∂n = 0 on Γ_W,    ∂φ/∂n = λ φ on Γ_F,    λ = ω²/g,

with ``φ`` the velocity potential (m²/s), ``ω`` the natural frequency (rad/s), ``g`` gravity
(m/s²) and ``λ`` (1/m) the eigenvalue.  Its weak form, find ``φ`` with
``∫_Ω ∇φ·∇v dA = λ ∫_Γ_F φ v ds`` for every ``v``, is discretised with quadratic triangles
(scikit-fem ``ElementTriP2``) on a ``triangle`` mesh graded towards the free surface and its
contact points.  Only the free-surface unknowns carry "mass", so the interior unknowns are
condensed out (the discrete Dirichlet-to-Neumann map) and a small dense generalized eigenproblem
on the free surface remains; its zero eigenvalue (the constant potential) is dropped.

Frame: tank frame, y lateral (left), z up, origin at the section centre, metres.  ``fill`` is a
volume fraction in (0, 1) throughout.  Every mode counts: for a symmetric section the ascending
list alternates between antisymmetric (lateral: 1st, 3rd, ...) and symmetric (2nd, 4th, ...)
modes as they come; only the antisymmetric ones are excited by lateral acceleration.

A prismatic compartment of length ``L`` with flat end walls separates exactly: its 3-D modes are
``cos(mπx/L) φ(y, z)`` with ``∇²φ - (mπ/L)² φ = 0`` in the section, which is the same 2-D
problem with an extra zero-order term (``compartment_frequencies``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import numpy as np
import scipy.interpolate
import scipy.linalg
import scipy.sparse
import scipy.sparse.linalg
import triangle
from skfem import Basis, BilinearForm, ElementTriP2, FacetBasis, LinearForm, MeshTri
from skfem.helpers import grad

from tank_slosh_ros.physics._checks import check_fill, check_positive
from tank_slosh_ros.physics.sections import G0

__all__ = [
    'G_STANDARD',
    'MechanicalAnalogy',
    'ModeTable',
    'compartment_frequencies',
    'lateral_modal_masses',
    'locus_sloshing_mass_fraction',
    'longitudinal_frequency',
    'mechanical_analogy',
    'mode_table',
    'sloshing_frequencies',
]

G_STANDARD = G0
"""Standard gravity (m/s²), the default ``g`` of every function here."""

DEFAULT_RESOLUTION = 24
"""Default number of quadratic elements across the free surface (~1e-4 error on modes 1-3)."""

_ELEMENTS_PER_MODE = 12
"""Free-surface elements per requested mode: mode ``n`` has ``n/2`` wavelengths on the surface."""

_AXIAL_ELEMENTS = 4.0
"""Free-surface elements per unit ``k w`` of a prism mode (element size <= 1/(4k))."""

_CONTACT_REFINEMENT = 0.25
"""Element size at the free-surface contact points, relative to the free-surface size."""

_GRADING = 7.2
"""Growth of the element size with distance from the free surface, times the resolution.

At the default 24 surface elements sizes grow by 0.3 m per m of depth; finer meshes grow
proportionally slower, so that refining refines everywhere."""

_MAX_SIZE = 6.0
"""Largest element size over ``max(width, depth)``, times the resolution (1/4 at 24)."""

_SAGITTA = 0.1
"""Largest chord sagitta on curved walls, times ``resolution² / min(width, depth)``.

Curved walls become chords, which changes the liquid area by about ``(2/3) sagitta / depth``
and the eigenvalues by as much: ``0.1 / 24²`` gives about 1e-4 at the default resolution."""

_CORNER_TURN = math.radians(20.0)
"""A wall vertex turning by more than this (rad) is a corner and is always retained."""

_MIN_ANGLE_DEG = 30.0
"""Minimum triangle angle (degrees) asked of ``triangle``'s quality mesher."""

_MAX_REFINEMENTS = 6
"""Refinement passes of the triangulation towards the size field (two or three suffice)."""

_AREA_SLACK = 1.25
"""A triangle fits the size field if its area is at most this times the target's."""


# --------------------------------------------------------------------------------------------
# argument checks


def _check_n_modes(n_modes: int) -> int:
    """Return ``n_modes`` as int if it is an integer >= 1, else raise ``ValueError``."""
    if isinstance(n_modes, bool) or not isinstance(n_modes, (int, np.integer)) or n_modes < 1:
        raise ValueError(f'n_modes must be an integer >= 1, got {n_modes!r}')
    return int(n_modes)


def _check_resolution(resolution: int) -> int:
    """Return ``resolution`` as int if it is an integer >= 4, else raise ``ValueError``."""
    if (
        isinstance(resolution, bool)
        or not isinstance(resolution, (int, np.integer))
        or resolution < 4
    ):
        raise ValueError(f'resolution must be an integer >= 4 elements, got {resolution!r}')
    return int(resolution)


# --------------------------------------------------------------------------------------------
# meshing


@dataclass(frozen=True)
class _SizeField:
    """Target element size (m) at a point of the (stretched) mesh plane.

    ``s(p) = min(s_F + k d_F, s_C + k d_C, s_max)`` with ``d_F`` the distance (m) to the
    free-surface segment, ``d_C`` the distance to the nearer contact point, ``s_F`` the
    free-surface size, ``s_C = _CONTACT_REFINEMENT s_F`` and ``k`` the grading.  Distances are
    physical (vertical offsets divided by the stretch ``α`` of ``_LiquidMesh``): the modes decay
    with physical depth, so stretched shallow liquid is meshed uniformly.  The contact points
    carry the eigenfunctions' corner singularities where the wall meets the surface at an angle
    other than 90°.  ``sagitta`` (m) bounds the chords' distance from curved walls.
    """

    y_min: float
    y_max: float
    z_surface: float
    stretch: float
    s_surface: float
    grading: float
    s_max: float
    sagitta: float

    def __call__(self, p: np.ndarray) -> np.ndarray:
        """Sizes (m) at points ``p`` of shape (N, 2), (y, ζ) in m."""
        y, dz = p[:, 0], (p[:, 1] - self.z_surface) / self.stretch
        d_f = np.hypot(y - np.clip(y, self.y_min, self.y_max), dz)
        d_c = np.minimum(np.hypot(y - self.y_min, dz), np.hypot(y - self.y_max, dz))
        s_c = _CONTACT_REFINEMENT * self.s_surface
        return np.minimum.reduce([
            self.s_surface + self.grading * d_f,
            s_c + self.grading * d_c,
            np.full_like(y, self.s_max),
        ])


def _closed_boundary(wall: np.ndarray, spacing: float) -> np.ndarray:
    """Close the wall polyline with the free surface, subdivided at ``spacing`` (m).

    ``wall`` runs counter-clockwise from one free-surface end over the wetted wall to the other;
    the free surface is appended from the last point back towards the first.
    """
    first, last = wall[0], wall[-1]
    n = max(2, math.ceil(float(np.hypot(*(first - last))) / spacing))
    t = np.arange(1, n)[:, None] / n
    return np.vstack([wall, last + t * (first - last)])


def _turning_angles(loop: np.ndarray) -> np.ndarray:
    """Exterior turning angle (rad) at every vertex of a closed polygon."""
    d_in = loop - np.roll(loop, 1, axis=0)
    d_out = np.roll(loop, -1, axis=0) - loop
    cross = d_in[:, 0] * d_out[:, 1] - d_in[:, 1] * d_out[:, 0]
    return np.abs(np.arctan2(cross, np.einsum('ij,ij->i', d_in, d_out)))


def _coarsen(loop: np.ndarray, forced: set[int], size: _SizeField) -> np.ndarray:
    """Keep a subset of a fine closed polygon's vertices, spaced as the size field asks.

    Retained vertices are original ones, so they stay exactly on the true wall.  A vertex is
    kept if it is forced (the contact points), a corner, or if skipping it would make the next
    edge longer than the local target size or its sagitta (``length × turning / 8`` for an arc)
    larger than ``size.sagitta``.
    """
    turn = _turning_angles(loop)
    target = size(loop)
    step = np.hypot(*(np.roll(loop, -1, axis=0) - loop).T)
    keep = [0]
    length = turned = 0.0
    for i in range(1, len(loop)):
        length += step[i - 1]
        turned += turn[i]
        if (
            i in forced
            or turn[i] > _CORNER_TURN
            or length + step[i] > target[i]
            or (length + step[i]) * (turned + turn[(i + 1) % len(loop)]) > 8.0 * size.sagitta
        ):
            keep.append(i)
            length = turned = 0.0
    return loop[keep]


def _triangulate(boundary: np.ndarray, size: _SizeField) -> tuple[np.ndarray, np.ndarray]:
    """Quality triangulation of a polygon, refined until every triangle fits the size field.

    Returns:
        ``(points (N, 2) in m, triangles (M, 3) vertex indices)``.

    """
    n = len(boundary)
    segments = np.column_stack([np.arange(n), (np.arange(n) + 1) % n])
    opts = f'pq{_MIN_ANGLE_DEG:g}aQ'
    mesh = triangle.triangulate(
        {'vertices': boundary, 'segments': segments},
        f'{opts}{_equilateral_area(size.s_max):.6g}',
    )
    for _ in range(_MAX_REFINEMENTS):
        pts, tri = mesh['vertices'], mesh['triangles']
        target = _equilateral_area(size(pts[tri].mean(axis=1)))
        if np.all(_areas(pts[tri]) <= _AREA_SLACK * target):
            break
        mesh = triangle.triangulate({**mesh, 'triangle_max_area': target}, f'r{opts}')
    return mesh['vertices'], mesh['triangles']


def _equilateral_area(s: np.ndarray | float) -> np.ndarray | float:
    """Area (m²) of an equilateral triangle of side ``s`` (m)."""
    return math.sqrt(3.0) / 4.0 * np.square(s)


def _areas(corners: np.ndarray) -> np.ndarray:
    """Areas (m²) of triangles given as corners of shape (M, 3, 2), m."""
    ab, ac = corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]
    return 0.5 * np.abs(ab[:, 0] * ac[:, 1] - ab[:, 1] * ac[:, 0])


def _polygon_centroid_z(loop: np.ndarray) -> float:
    """Height z (m) of the centroid of a closed polygon (shoelace formula)."""
    y, z = loop[:, 0], loop[:, 1]
    y1, z1 = np.roll(y, -1), np.roll(z, -1)
    cross = y * z1 - y1 * z
    return float((cross * (z + z1)).sum() / (3.0 * cross.sum()))


@dataclass(frozen=True)
class _LiquidMesh:
    """Triangulated liquid region at rest and the facts about it the modal analysis needs.

    The mesh lives in stretched coordinates ``(y, ζ)``, ``ζ = z_s + α (z - z_s)``: liquid
    shallower than one free-surface element ``s_F`` is stretched to that depth
    (``α = max(1, s_F / depth)``), so it is meshed by well-shaped triangles about one layer deep
    instead of many tiny ones.  (More layers of stretched triangles would lock: a function of
    y alone is not in the unstructured P2 space, and its ζ-gradients are weighted by ``α``.)

    Attributes:
        mesh: The triangulation in ``(y, ζ)``, m.
        z_surface: z of the free surface, ``z_s`` (m); unchanged by the stretch.
        width: Free-surface width (m), from wall vertices on the true wall.
        cg_z: Height z of the liquid's centroid (m), from the fine wall polygon.
        stretch: The vertical stretch factor ``α >= 1``.

    """

    mesh: MeshTri
    z_surface: float
    width: float
    cg_z: float
    stretch: float


def _rest_wall(section: Any, fill: float, max_edge: float) -> np.ndarray:
    """The wetted wall at rest from ``section.rest_liquid_polygon``, near-duplicates removed.

    A wall vertex lying within ``1e-6 max_edge`` of its predecessor or of the far contact point
    (a clipped vertex that sits on the free surface) would force needless tiny triangles.
    """
    wall = np.asarray(section.rest_liquid_polygon(fill, max_edge=max_edge), dtype=float)
    tol = 1e-6 * max_edge
    to_previous = np.hypot(*(wall[1:] - wall[:-1]).T)
    to_last = np.hypot(*(wall - wall[-1]).T)
    keep = np.ones(len(wall), dtype=bool)
    keep[1:-1] = (to_previous[:-1] > tol) & (to_last[1:-1] > tol)
    return wall[keep]


def _liquid_mesh(section: Any, fill: float, surface_elements: int) -> _LiquidMesh:
    """Mesh the liquid region of ``section`` at rest at volume fraction ``fill``.

    The size field's free-surface size is ``w / surface_elements`` (``w`` the free-surface
    width, m); the wall is taken from a fine ``rest_liquid_polygon`` and coarsened.
    """
    estimate = _rest_wall(section, fill, section.width / 64.0)
    fine_edge = 0.5 * _CONTACT_REFINEMENT * abs(estimate[-1, 0] - estimate[0, 0]) / surface_elements
    wall = _rest_wall(section, fill, fine_edge)
    z_surface = float(wall[0, 1])
    width = float(abs(wall[-1, 0] - wall[0, 0]))
    loop = _closed_boundary(wall, fine_edge)
    depth = z_surface - float(loop[:, 1].min())
    stretch = max(1.0, width / (surface_elements * depth))
    stretched = np.column_stack([loop[:, 0], z_surface + stretch * (loop[:, 1] - z_surface)])
    size = _SizeField(
        y_min=float(min(wall[0, 0], wall[-1, 0])),
        y_max=float(max(wall[0, 0], wall[-1, 0])),
        z_surface=z_surface,
        stretch=stretch,
        s_surface=width / surface_elements,
        grading=_GRADING / surface_elements,
        s_max=_MAX_SIZE * max(width, stretch * depth) / surface_elements,
        sagitta=_SAGITTA * min(width, stretch * depth) / surface_elements**2,
    )
    pts, tri = _triangulate(_coarsen(stretched, {0, len(wall) - 1}, size), size)
    return _LiquidMesh(
        mesh=MeshTri(pts.T.copy(), tri.T.copy()),
        z_surface=z_surface,
        width=width,
        cg_z=_polygon_centroid_z(loop),
        stretch=stretch,
    )


# --------------------------------------------------------------------------------------------
# finite elements


@BilinearForm
def _stiffness(u, v, w):
    """``∫ (∇u·∇v + k² u v) dA`` in the stretched coordinates ``(y, ζ)`` of ``_LiquidMesh``.

    With ``∂_z = α ∂_ζ`` and ``dA = dy dζ / α``:
    ``∫ (u_y v_y / α + α u_ζ v_ζ + k² u v / α) dy dζ``; ``k`` (1/m) is the axial wavenumber of
    a prism mode (0 for the 2-D problem).
    """
    alpha = w['alpha']
    du, dv = grad(u), grad(v)
    return du[0] * dv[0] / alpha + alpha * du[1] * dv[1] + w['k2'] * u * v / alpha


@BilinearForm
def _surface_mass(u, v, _):
    """``∫_Γ_F u v ds`` (m)."""
    return u * v


@LinearForm
def _roll_lever(v, w):
    """``∫_Γ_W v (y n_z - z n_y) ds``: the x-moment lever of a wall pressure ``v`` (m²).

    In stretched coordinates ``n_y ds = n_ζy ds_ζ / α`` and ``n_z ds = n_ζz ds_ζ`` (both are
    the boundary's ``dz`` and ``-dy``), and ``z = z_s + (ζ - z_s)/α``.
    """
    alpha = w['alpha']
    y, zeta = w.x
    z = w['z_s'] + (zeta - w['z_s']) / alpha
    return v * (y * w.n[1] - z * w.n[0] / alpha)


@dataclass(frozen=True)
class _FreeSurfaceModes:
    """Discrete sloshing modes of one section and fill, independent of ``g``.

    Attributes:
        lam: Eigenvalues ``λ_n = ω_n²/g`` (1/m), ascending, zero mode removed.
        lateral: ``Y_n = ∫_Γ_F y φ_n ds`` (m^1.5) for modes with ``∫_Γ_F φ_n² ds = 1`` (m).
        roll: ``W_n = ∫_Γ_W φ_n (y n_z - z n_y) ds`` (m^1.5), same normalisation.
        area: Liquid area at rest (m²), exact (``section.area * fill``).
        width: Free-surface width (m), between wall vertices of the fine rest polygon.
        cg_z: z of the liquid's centroid at rest (m).

    """

    lam: np.ndarray
    lateral: np.ndarray
    roll: np.ndarray
    area: float
    width: float
    cg_z: float


def _free_surface_facets(liquid: _LiquidMesh) -> tuple[np.ndarray, np.ndarray]:
    """Boundary facet indices on the free surface and on the wetted wall."""
    mesh = liquid.mesh
    facets = mesh.boundary_facets()
    z = mesh.p[1, mesh.facets[:, facets]]
    on_surface = np.all(np.abs(z - liquid.z_surface) <= 1e-9 * liquid.width, axis=0)
    return facets[on_surface], facets[~on_surface]


def _condense(k: scipy.sparse.spmatrix, surface: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Static condensation of ``k`` onto the ``surface`` unknowns.

    Returns:
        ``(S, R)``: the Schur complement ``S = K_FF - K_FI K_II⁻¹ K_IF`` (dense) and the interior
        response ``R = -K_II⁻¹ K_IF`` that recovers interior values from surface values.

    """
    interior = np.setdiff1d(np.arange(k.shape[0]), surface)
    k = k.tocsr()
    k_ii = k[interior][:, interior].tocsc()
    k_if = k[interior][:, surface].toarray()
    response = -scipy.sparse.linalg.splu(k_ii).solve(k_if)
    schur = k[surface][:, surface].toarray() + k[surface][:, interior] @ response
    return 0.5 * (schur + schur.T), response


def _read_only(a: np.ndarray) -> np.ndarray:
    """``a`` made read-only, so that cached results cannot be changed through a reference."""
    a.setflags(write=False)
    return a


@lru_cache(maxsize=256)
def _free_surface_modes(
    section: Any, fill: float, surface_elements: int, k_axial: float
) -> _FreeSurfaceModes:
    """Solve the discrete eigenproblem (paper eq. 17, plus ``-k²φ`` for a prism mode), cached."""
    liquid = _liquid_mesh(section, fill, surface_elements)
    basis = Basis(liquid.mesh, ElementTriP2())
    surface_facets, wall_facets = _free_surface_facets(liquid)
    surface = basis.get_dofs(surface_facets).all()
    interior = np.setdiff1d(np.arange(basis.N), surface)
    stiffness = _stiffness.assemble(basis, k2=k_axial**2, alpha=liquid.stretch)
    schur, response = _condense(stiffness, surface)
    mass = _surface_mass.assemble(FacetBasis(liquid.mesh, ElementTriP2(), facets=surface_facets))
    mass = mass.tocsr()[surface][:, surface].toarray()
    lam, vec = scipy.linalg.eigh(schur, mass)
    if k_axial == 0.0:
        lam, vec = lam[1:], vec[:, 1:]
    lever = _roll_lever.assemble(
        FacetBasis(liquid.mesh, ElementTriP2(), facets=wall_facets),
        alpha=liquid.stretch,
        z_s=liquid.z_surface,
    )
    y_surface = basis.doflocs[0, surface]
    return _FreeSurfaceModes(
        lam=_read_only(lam),
        lateral=_read_only(vec.T @ (mass @ y_surface)),
        roll=_read_only(vec.T @ (lever[surface] + response.T @ lever[interior])),
        area=float(section.area) * fill,
        width=liquid.width,
        cg_z=liquid.cg_z,
    )


def _surface_elements(resolution: int, n_modes: int) -> int:
    """Free-surface elements for ``n_modes`` modes at ``resolution`` (validated, >= both)."""
    return max(_check_resolution(resolution), _ELEMENTS_PER_MODE * _check_n_modes(n_modes))


def _modes(
    section: Any, fill: float, surface_elements: int, k_axial: float = 0.0
) -> _FreeSurfaceModes:
    """The cached modal solution; computed afresh for a section that is not hashable."""
    fill = check_fill(fill)
    try:
        hash(section)
    except TypeError:
        return _free_surface_modes.__wrapped__(section, fill, surface_elements, k_axial)
    return _free_surface_modes(section, fill, surface_elements, k_axial)


# --------------------------------------------------------------------------------------------
# frequencies


def sloshing_frequencies(
    section: Any,
    fill: float,
    n_modes: int = 2,
    *,
    g: float = G_STANDARD,
    resolution: int = DEFAULT_RESOLUTION,
) -> np.ndarray:
    """Natural frequencies of lateral (cross-section) sloshing, by finite elements.

    Solves the paper's eq. (17) on the liquid at rest (module docstring): ``ω_n = sqrt(g λ_n)``.
    All modes count, in ascending order: for a symmetric section the 1st, 3rd, ... are
    antisymmetric (excited by lateral acceleration and roll), the 2nd, 4th, ... symmetric.
    Checked against the rectangle's ``ω_n² = g (nπ/L) tanh(nπh/L)`` (Abramson 1966, ch. 2;
    Ibrahim 2005, ch. 2) and the half-full circle's ``ω_1² R/g = 1.3557`` (McIver 1989,
    J. Fluid Mech. 201); converged, this FEM gives 1.35572.

    Results are cached per ``(section, fill, resolution, n_modes)`` (sections are hashable).

    Args:
        section: Tank section with ``width`` (m), ``area`` (m²) and
            ``rest_liquid_polygon(fill, *, max_edge)`` (see ``tank_slosh_ros.physics.sections``).
        fill: Volume fraction of liquid in (0, 1).
        n_modes: Number of modes wanted, >= 1.
        g: Gravitational acceleration, m/s² (> 0).
        resolution: Quadratic elements across the free surface (>= 4, raised to
            ``12 n_modes`` if smaller).  The default 24 gives about 1e-4 relative error on the
            first three modes in 10-60 ms; the error falls roughly as ``resolution⁻²``.

    Returns:
        ``ω_1 <= ω_2 <= ... <= ω_n``, rad/s, shape ``(n_modes,)``.

    Raises:
        ValueError: If ``fill``, ``n_modes``, ``g`` or ``resolution`` is out of range.

    """
    g = check_positive('g', g, 'm/s²')
    n = _check_n_modes(n_modes)
    modes = _modes(section, fill, _surface_elements(resolution, n))
    return np.sqrt(g * modes.lam[:n])


@dataclass(frozen=True, eq=False)
class ModeTable:
    """Sloshing frequencies tabulated over fill, with smooth interpolation.

    ``log ω`` is interpolated by a not-a-knot cubic spline in ``logit(fill) = log(f/(1-f))``.
    Near either end ``log ω`` is close to linear in that variable (shallow liquid:
    ``ω ∝ sqrt(depth)``; nearly full: ``ω ∝ w^(-1/2)`` with ``1 - f ∝ w³``), so the spline stays
    accurate into the ends: at the default 31 nodes the interpolation error is about 1e-5, under
    the FEM's own error.

    Attributes:
        fills: Volume fractions, strictly increasing in (0, 1), shape ``(n_fill,)``, >= 4.
        omega: Frequencies ``ω`` (rad/s), shape ``(n_fill, n_modes)``, ascending per row.

    """

    fills: np.ndarray
    omega: np.ndarray
    _spline: scipy.interpolate.CubicSpline = field(init=False, repr=False)

    def __post_init__(self) -> None:
        fills = _check_fills(self.fills)
        omega = np.array(self.omega, dtype=float)
        if omega.ndim != 2 or omega.shape[0] != fills.size or not np.all(omega > 0.0):
            raise ValueError(
                f'omega must be positive rad/s of shape (n_fill={fills.size}, n_modes), '
                f'got shape {omega.shape}'
            )
        fills.setflags(write=False)
        omega.setflags(write=False)
        object.__setattr__(self, 'fills', fills)
        object.__setattr__(self, 'omega', omega)
        spline = scipy.interpolate.CubicSpline(_logit(fills), np.log(omega))
        object.__setattr__(self, '_spline', spline)

    @property
    def n_modes(self) -> int:
        """Number of modes per fill."""
        return self.omega.shape[1]

    def omega_at(self, fill: float | np.ndarray) -> np.ndarray:
        """Interpolated frequencies (rad/s) at volume fraction(s) ``fill``.

        Args:
            fill: Scalar or array of volume fractions within ``[fills[0], fills[-1]]``.

        Returns:
            Shape ``np.shape(fill) + (n_modes,)``, rad/s.

        Raises:
            ValueError: If a fill lies outside the table.

        """
        f = np.asarray(fill, dtype=float)
        lo, hi = self.fills[0], self.fills[-1]
        if not np.all((f >= lo) & (f <= hi)):
            raise ValueError(f'fill must be in the table range [{lo:g}, {hi:g}], got {fill!r}')
        return np.exp(self._spline(_logit(f)))


def _logit(fill: np.ndarray) -> np.ndarray:
    """``log(f / (1 - f))``: the table's abscissa, which straightens both ends."""
    return np.log(fill / (1.0 - fill))


DEFAULT_TABLE_FILLS = 0.5 - 0.49 * np.cos(np.linspace(0.0, math.pi, 31))
"""Default fills of ``mode_table``: 31 nodes from 0.01 to 0.99, denser towards both ends."""


def _check_fills(fills: Any) -> np.ndarray:
    """Return ``fills`` as a float array if strictly increasing in (0, 1) with >= 4 entries."""
    f = np.array(fills, dtype=float).ravel()
    if f.size < 4 or not (np.all(np.diff(f) > 0.0) and f[0] > 0.0 and f[-1] < 1.0):
        raise ValueError(
            'fills must be >= 4 strictly increasing volume fractions in (0, 1), '
            f'got {fills!r}'
        )
    return f


def mode_table(
    section: Any,
    *,
    fills: Any = None,
    n_modes: int = 2,
    g: float = G_STANDARD,
    resolution: int = DEFAULT_RESOLUTION,
) -> ModeTable:
    """Tabulate ``sloshing_frequencies`` over fill for interpolation by an estimator.

    Args:
        section: Tank section (see ``sloshing_frequencies``).
        fills: Volume fractions, strictly increasing in (0, 1), >= 4 of them; default
            ``DEFAULT_TABLE_FILLS`` (31 nodes in [0.01, 0.99]).
        n_modes: Modes per fill, >= 1.
        g: Gravitational acceleration, m/s².
        resolution: As in ``sloshing_frequencies``.

    Returns:
        The table; about 1 s for the default 31 fills.

    Raises:
        ValueError: If an argument is out of range.

    """
    f = _check_fills(DEFAULT_TABLE_FILLS if fills is None else fills)
    omega = [sloshing_frequencies(section, x, n_modes, g=g, resolution=resolution) for x in f]
    return ModeTable(fills=f, omega=np.array(omega))


# --------------------------------------------------------------------------------------------
# equivalent mechanical model


@dataclass(frozen=True)
class MechanicalAnalogy:
    """Pendulum model of the first lateral sloshing mode, per metre of tank length.

    A fixed mass ``m_0`` rigidly attached at ``(y_G, fixed_mass_z)`` plus a pendulum of mass
    ``m_1`` and length ``l_1 = g/ω_1²`` hinged at ``hinge_z`` (Abramson 1966, ch. 6; Dodge
    2000; Ibrahim 2005).  It reproduces the FEM's lateral force and roll
    moment of mode 1 on the tank, and ``m_0 fixed_mass_z + m_1 pendulum_mass_z = m z_G`` keeps
    the liquid's static C.G.  Heights are z in the tank frame (origin at the section centre,
    z up), m; higher modes (a few % of the mass) are lumped into ``m_0``.

    Attributes:
        fill: Volume fraction.
        omega1: First lateral sloshing frequency ``ω_1``, rad/s.
        m1_fraction: Sloshing mass over liquid mass, ``m_1/m``.
        l1: Pendulum length ``g/ω_1²``, m.
        hinge_z: z of the pendulum hinge, m.
        pendulum_mass_z: z of the pendulum bob at rest, ``hinge_z - l1``, m.
        m0_fraction: Fixed mass over liquid mass, ``1 - m1_fraction``.
        fixed_mass_z: z of the fixed mass, m.
        liquid_cg_z: z of the liquid's C.G. at rest, m.

    """

    fill: float
    omega1: float
    m1_fraction: float
    l1: float
    hinge_z: float
    pendulum_mass_z: float
    m0_fraction: float
    fixed_mass_z: float
    liquid_cg_z: float


def _modal_mass_fractions(modes: _FreeSurfaceModes) -> np.ndarray:
    """``m_n/m = λ_n Y_n² / A`` for every discrete mode (derivation in ``mechanical_analogy``)."""
    return modes.lam * modes.lateral**2 / modes.area


def mechanical_analogy(
    section: Any,
    fill: float,
    *,
    g: float = G_STANDARD,
    resolution: int = DEFAULT_RESOLUTION,
) -> MechanicalAnalogy:
    """Equivalent pendulum of the first lateral mode from the FEM modes.

    Derivation (linear potential flow in the tank frame, per unit tank length, tank lateral
    acceleration ``Ÿ``; as in Abramson 1966, ch. 6, and Ibrahim 2005).  Take the modes with
    ``∫_Γ_F φ_n² dy = 1`` and write the surface elevation ``η = Σ a_n φ_n`` and the potential
    ``Φ = Σ b_n φ_n``.  Kinematic condition: ``ȧ_n = λ_n b_n``; dynamic condition
    ``Φ_t + g η + Ÿ y = 0`` projected on ``φ_n``: ``ḃ_n + g a_n + Ÿ Y_n = 0`` with
    ``Y_n = ∫_Γ_F y φ_n dy``.  Hence ``ä_n + ω_n² a_n = -λ_n Y_n Ÿ``.  The liquid's momentum
    relative to the tank is ``ρ d/dt ∫_Γ_F y η dy = ρ Σ Y_n ȧ_n``, so the force on the liquid is
    ``m Ÿ + ρ Σ Y_n ä_n``.  A mass ``m_n`` on a spring (``ẍ_n + ω_n² x_n = -Ÿ``) gives the same
    with ``a_n = λ_n Y_n x_n`` and

        ``m_n = ρ λ_n Y_n²``   (``ρ λ_n (∫ y φ_n)² / ∫ φ_n²`` for any normalisation).

    Parseval on ``Γ_F`` gives the sum rule ``Σ m_n l_n = ρ Σ Y_n² = ρ ∫ (y - ȳ)² dy =
    ρ w³/12 = m w³/(12 A)``: the metacentric radius of the liquid (for a circle its C.G.
    distance from the centre).  Roll moment about the x axis: the pressure ``ρ g a_n φ_n`` of
    mode ``n`` on the wall gives ``ρ g a_n W_n``, ``W_n = ∫_Γ_W φ_n (y n_z - z n_y) ds``; a
    pendulum hinged at ``z_h`` gives ``-z_h m_n ω_n² x_n``, so ``z_h = -W_n / (λ_n Y_n)``.  In
    a circle the wall pressure passes through the centre: ``W_n = 0``, the hinge is the centre.
    For a rectangle (width ``L``, depth ``h``, ``k = π/L``) this is
    ``z_h = z_bottom + h [1 - (cosh kh - 2)/(kh sinh kh)]``, the convective height with base
    pressure of Housner (1963) and ACI 350.3, and the bob sits at
    ``z_bottom + h - (2/k) tanh(kh/2)``.

    Args:
        section: Tank section (see ``sloshing_frequencies``).
        fill: Volume fraction in (0, 1).
        g: Gravitational acceleration, m/s².
        resolution: As in ``sloshing_frequencies``.

    Returns:
        The model for the mode with the largest lateral mass (the first mode of every convex
        section).

    Raises:
        ValueError: If an argument is out of range.

    """
    g = check_positive('g', g, 'm/s²')
    modes = _modes(section, fill, _surface_elements(resolution, 1))
    fractions = _modal_mass_fractions(modes)
    n = int(np.argmax(fractions))
    m1, lam = float(fractions[n]), float(modes.lam[n])
    hinge_z = -float(modes.roll[n]) / (lam * float(modes.lateral[n]))
    bob_z = hinge_z - 1.0 / lam
    return MechanicalAnalogy(
        fill=float(fill),
        omega1=math.sqrt(g * lam),
        m1_fraction=m1,
        l1=1.0 / lam,
        hinge_z=hinge_z,
        pendulum_mass_z=bob_z,
        m0_fraction=1.0 - m1,
        fixed_mass_z=(modes.cg_z - m1 * bob_z) / (1.0 - m1),
        liquid_cg_z=modes.cg_z,
    )


def lateral_modal_masses(
    section: Any,
    fill: float,
    n_modes: int | None = None,
    *,
    resolution: int = DEFAULT_RESOLUTION,
) -> tuple[np.ndarray, np.ndarray]:
    """Sloshing mass fractions and pendulum lengths of the modes, for sum rules and checks.

    Args:
        section: Tank section (see ``sloshing_frequencies``).
        fill: Volume fraction in (0, 1).
        n_modes: Number of modes (ascending frequency, symmetric ones with ``m_n = 0``
            included); ``None`` for every mode of the discretisation, which then satisfies
            ``Σ m_n l_n = m w³/(12 A)`` to rounding.
        resolution: As in ``sloshing_frequencies``.

    Returns:
        ``(m_n/m, l_n)``: dimensionless fractions and pendulum lengths ``g/ω_n² = 1/λ_n`` in m
        (both independent of ``g``).

    Raises:
        ValueError: If an argument is out of range.

    """
    count = 1 if n_modes is None else _check_n_modes(n_modes)
    modes = _modes(section, fill, _surface_elements(resolution, count))
    stop = None if n_modes is None else count
    return _modal_mass_fractions(modes)[:stop], 1.0 / modes.lam[:stop]


def locus_sloshing_mass_fraction(
    section: Any, fill: float, *, resolution: int = DEFAULT_RESOLUTION
) -> float:
    """Sloshing mass fraction of the C.G.-locus slosh model, ``m_1/m = (w³/12A) ω_1²/g``.

    The dynamic model (docs/design_notes.md §4) runs the sloshing mass along the quasi-static
    C.G. locus scaled by ``m/m_1``; its radius of curvature ``(m/m_1) w³/(12A)`` (``w``
    free-surface width, ``A`` liquid area, m) must equal the pendulum length ``g/ω_1²`` of the
    FEM first mode.  By the sum rule (``mechanical_analogy``) this is ``Σ m_n l_n / (m l_1)``,
    slightly above Abramson's ``m_1/m``: by ``π⁴/96 = 1.0147`` (1.5 %) for every rectangular
    tank, and exactly equal for a circle only in the limit where mode 1 carries the whole sum
    (about 1 % above at half fill).  Independent of ``g``.

    Args:
        section: Tank section (see ``sloshing_frequencies``).
        fill: Volume fraction in (0, 1).
        resolution: As in ``sloshing_frequencies``.

    Returns:
        ``m_1/m``, dimensionless.

    Raises:
        ValueError: If an argument is out of range.

    """
    modes = _modes(section, fill, _surface_elements(resolution, 1))
    n = int(np.argmax(_modal_mass_fractions(modes)))
    return modes.width**3 / (12.0 * modes.area) * float(modes.lam[n])


# --------------------------------------------------------------------------------------------
# longitudinal slosh


def _rest_surface_width(section: Any, fill: float) -> float:
    """Free-surface width at rest (m), from a fine rest polygon (1e-3 width edges)."""
    wall = np.asarray(section.rest_liquid_polygon(fill, max_edge=1e-3 * section.width))
    return float(abs(wall[-1, 0] - wall[0, 0]))


def longitudinal_frequency(
    section: Any, fill: float, length: float, *, g: float = G_STANDARD
) -> float:
    """First longitudinal sloshing frequency of a compartment, mean-depth rectangle rule.

    ``ω² = g (π/L_c) tanh(π h_mean / L_c)`` with ``h_mean = A/w`` (liquid area over free-surface
    width, m): the rectangular-tank formula (Abramson 1966, eq. 2.19) with the mean depth, which
    is the exact long-wave speed ``c² = g A/w`` of a channel of any section (Lamb,
    *Hydrodynamics*, 1932, ch. VIII).  Against the exact prism modes
    (``compartment_frequencies``) of a circular tank with ``L_c = 8R`` at liquid depths
    0.05-1 R it is within 0.22 % in ``ω`` (0.44 % in ``ω²``); the true depth instead would
    overestimate ``ω²`` by 25 % (half depth) to 49 % (shallow; 12-22 % in ``ω``).

    Args:
        section: Tank section (see ``sloshing_frequencies``).
        fill: Volume fraction in (0, 1).
        length: Compartment length ``L_c`` between its end walls (bulkheads), m.
        g: Gravitational acceleration, m/s².

    Returns:
        ``ω``, rad/s.

    Raises:
        ValueError: If an argument is out of range.

    """
    fill = check_fill(fill)
    length = check_positive('length', length)
    g = check_positive('g', g, 'm/s²')
    h_mean = float(section.area) * fill / _rest_surface_width(section, fill)
    k = math.pi / length
    return math.sqrt(g * k * math.tanh(k * h_mean))


def compartment_frequencies(
    section: Any,
    fill: float,
    length: float,
    *,
    axial_order: int = 1,
    n_modes: int = 1,
    g: float = G_STANDARD,
    resolution: int = DEFAULT_RESOLUTION,
) -> np.ndarray:
    """Exact 3-D sloshing frequencies of a prismatic compartment with flat end walls.

    The modes separate as ``Φ = cos(mπx/L_c) φ(y, z)`` (x along the tank), with
    ``∇²φ - k²φ = 0`` in the section (``k = mπ/L_c``), ``∂φ/∂n = 0`` on the wall and
    ``∂φ/∂n = (ω²/g) φ`` on the free surface (as for the rectangular box, Ibrahim 2005,
    ch. 2).  This 2-D problem is solved by the same FEM; ``axial_order = 1``, first mode, is the
    longitudinal slosh that ``longitudinal_frequency`` approximates.

    Args:
        section: Tank section (see ``sloshing_frequencies``).
        fill: Volume fraction in (0, 1).
        length: Compartment length ``L_c``, m.
        axial_order: ``m >= 0``, half-wavelengths along the tank (0: the 2-D lateral modes).
        n_modes: Number of cross-section modes at that axial order, >= 1.
        g: Gravitational acceleration, m/s².
        resolution: As in ``sloshing_frequencies``; the free-surface element size is also
            kept below a quarter of the axial decay length ``1/k``.

    Returns:
        Ascending ``ω``, rad/s, shape ``(n_modes,)``.

    Raises:
        ValueError: If an argument is out of range.

    """
    length = check_positive('length', length)
    g = check_positive('g', g, 'm/s²')
    if isinstance(axial_order, bool) or not isinstance(axial_order, (int, np.integer)) or (
        axial_order < 0
    ):
        raise ValueError(f'axial_order must be an integer >= 0, got {axial_order!r}')
    n = _check_n_modes(n_modes)
    k = math.pi * int(axial_order) / length
    elements = max(
        _surface_elements(resolution, n),
        math.ceil(_AXIAL_ELEMENTS * k * section.width),
    )
    return np.sqrt(g * _modes(section, fill, elements, k).lam[:n])
