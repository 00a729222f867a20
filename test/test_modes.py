"""Linear sloshing modes (``tank_slosh_ros.physics.modes``) against closed forms and literature.

Tolerances, and why:
- FEM frequencies: the default mesh (24 quadratic elements across the free surface) converges
  to about 1e-4; the brief asks for 0.1 % on rectangle modes 1-3 and 0.3 % on the half-full
  circle, so those are the bounds (a regression in the mesher shows up as a factor-10 miss).
- Derived quantities (masses, hinge heights) inherit the same ~1e-4 discretisation error; their
  bounds are a few times that, or the literature's own precision where that is coarser.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tank_slosh_ros.physics import modes
from tank_slosh_ros.physics._fem3d import prism_sloshing_frequencies
from tank_slosh_ros.physics.modes import (
    ModeTable,
    compartment_frequencies,
    lateral_modal_masses,
    locus_sloshing_mass_fraction,
    longitudinal_frequency,
    mechanical_analogy,
    mode_table,
    sloshing_frequencies,
)
from tank_slosh_ros.physics.sections import Circle, Ellipse, ModifiedOval, Polygon, Rectangle

G = 9.80665


# --------------------------------------------------------------------------------------------
# stand-in sections: bare rest polygons, independent of sections.py


def _subdivide(a: np.ndarray, b: np.ndarray, max_edge: float) -> np.ndarray:
    """Points from ``a`` (included) towards ``b`` (excluded), edges <= max_edge."""
    n = max(1, math.ceil(float(np.hypot(*(b - a))) / max_edge))
    return a + (np.arange(n)[:, None] / n) * (b - a)


@dataclass(frozen=True)
class BoxPolygon:
    """Rectangle ``width`` x ``height`` centred on the origin: a bare rest-polygon provider."""

    width: float
    height: float

    @property
    def area(self) -> float:
        return self.width * self.height

    def rest_liquid_polygon(self, fill: float, *, max_edge: float) -> np.ndarray:
        a, b = self.width / 2, self.height / 2
        z_s = -b + fill * self.height
        corners = np.array([(-a, z_s), (-a, -b), (a, -b), (a, z_s)])
        sides = [_subdivide(corners[i], corners[i + 1], max_edge) for i in range(3)]
        return np.vstack([*sides, corners[3:]])


@dataclass(frozen=True)
class DiscPolygon:
    """Circle of ``diameter``: the rest liquid as a polygon with vertices on the circle."""

    diameter: float

    @property
    def width(self) -> float:
        return self.diameter

    @property
    def area(self) -> float:
        return math.pi * self.diameter**2 / 4

    def rest_liquid_polygon(self, fill: float, *, max_edge: float) -> np.ndarray:
        r = self.diameter / 2
        beta = _segment_angle(fill)  # wetted angle 2π·fill = beta - sin(beta)
        t_start = -math.pi / 2 - beta / 2  # wetted arc from the left end, through the bottom
        n = max(2, math.ceil(r * beta / max_edge))
        t = t_start + beta * np.arange(n + 1) / n  # counter-clockwise from the smaller-y end
        return np.column_stack([r * np.cos(t), r * np.sin(t)])


def _segment_angle(fill: float) -> float:
    """Central angle of the circular segment holding ``fill`` of the disc (Newton)."""
    beta = math.pi
    for _ in range(60):
        beta -= (beta - math.sin(beta) - 2 * math.pi * fill) / (1 - math.cos(beta))
    return beta


@dataclass(eq=True)
class MutableBox:
    """An unhashable section (plain mutable dataclass): must work, uncached."""

    width: float
    height: float

    @property
    def area(self) -> float:
        return self.width * self.height

    def rest_liquid_polygon(self, fill: float, *, max_edge: float) -> np.ndarray:
        return BoxPolygon(self.width, self.height).rest_liquid_polygon(fill, max_edge=max_edge)


# --------------------------------------------------------------------------------------------
# closed forms


def rect_omega(width: float, depth: float, n: np.ndarray) -> np.ndarray:
    """``ω_n² = g (nπ/L) tanh(nπh/L)`` (Abramson 1966; Ibrahim 2005), rad/s."""
    k = n * math.pi / width
    return np.sqrt(G * k * np.tanh(k * depth))


def rect_m1_fraction(width: float, depth: float) -> float:
    """Abramson/Ibrahim first sloshing mass ``8 tanh(πh/L) / (π³ h/L)``."""
    return 8 * math.tanh(math.pi * depth / width) / (math.pi**3 * depth / width)


def rect_hinge_above_bottom(width: float, depth: float) -> float:
    """Pendulum hinge ``h [1 - (cosh kh - 2) / (kh sinh kh)]``, k = π/L (Housner, ACI 350.3)."""
    x = math.pi * depth / width
    return depth * (1 - (math.cosh(x) - 2) / (x * math.sinh(x)))


def rect_bob_above_bottom(width: float, depth: float) -> float:
    """Pendulum bob at rest ``h - (2L/π) tanh(πh/2L)``: h/2 - (2L/π) tanh(πh/2L) above the C.G."""
    return depth - 2 * width / math.pi * math.tanh(math.pi * depth / (2 * width))


def height_to_circle_fill(ratio: float) -> float:
    """Volume fraction of a circle filled to ``ratio`` of its diameter."""
    beta = 2 * math.acos(1 - 2 * ratio)
    return (beta - math.sin(beta)) / (2 * math.pi)


def rectangle(width: float, depth_ratio: float) -> tuple[Rectangle, float]:
    """A Rectangle half filled to ``depth = depth_ratio * width``, and that fill."""
    return Rectangle(width, 2 * depth_ratio * width), 0.5


# --------------------------------------------------------------------------------------------
# frequencies


@pytest.mark.parametrize('depth_ratio', [0.05, 0.1, 0.25, 0.5, 1.0])
@pytest.mark.parametrize('make', [Rectangle, BoxPolygon], ids=['Rectangle', 'BoxPolygon'])
def test_rectangle_modes_1_to_3_within_0p1_percent(make, depth_ratio):
    width = 2.0
    depth = depth_ratio * width
    omega = sloshing_frequencies(make(width, 2 * depth), 0.5, 3)
    exact = rect_omega(width, depth, np.arange(1, 4))
    np.testing.assert_allclose(omega, exact, rtol=1e-3)


@settings(max_examples=12, deadline=None)
@given(
    width=st.floats(0.5, 5.0),
    depth_ratio=st.floats(0.05, 1.0),
    fill=st.floats(0.1, 0.9),
)
def test_rectangle_closed_form_any_size_and_fill(width, depth_ratio, fill):
    depth = depth_ratio * width
    omega = sloshing_frequencies(Rectangle(width, depth / fill), fill, 3)
    np.testing.assert_allclose(omega, rect_omega(width, depth, np.arange(1, 4)), rtol=1e-3)


@pytest.mark.parametrize('section', [Circle(2.0), DiscPolygon(2.0)], ids=['Circle', 'DiscPolygon'])
def test_half_full_circle_mciver(section):
    # McIver (1989): ω₁²R/g = 1.3557 (4-5 digits); the brief's bound is 0.3 %.
    (omega,) = sloshing_frequencies(section, 0.5, 1)
    assert omega**2 * 1.0 / G == pytest.approx(1.3557, rel=3e-3)
    # Tighter: our default mesh is within 3e-4 of McIver's value.
    assert omega**2 / G == pytest.approx(1.3557, rel=3e-4)


def test_refinement_converges_on_rectangle():
    # Eigenvalue errors of P2 elements fall as h⁴: 5.6e-5, 5.2e-6, 2.5e-7 measured.
    width, depth = 2.0, 0.6
    (exact,) = rect_omega(width, depth, np.array([1]))
    errors = [
        abs(sloshing_frequencies(Rectangle(width, 2 * depth), 0.5, 1, resolution=r)[0] / exact - 1)
        for r in (12, 24, 48)
    ]
    assert all(fine < coarse / 3 for coarse, fine in itertools.pairwise(errors))
    assert errors[-1] < 1e-6


def test_modes_ascend_and_alternate_antisymmetric_symmetric():
    section, fill = rectangle(2.0, 0.4)
    masses, _ = lateral_modal_masses(section, fill, 4)
    assert np.all(np.diff(sloshing_frequencies(section, fill, 4)) > 0)
    # Modes 2 and 4 are symmetric: no lateral mass (rounding only).
    assert masses[1] < 1e-8 and masses[3] < 1e-8
    assert masses[0] > 0.5 and masses[2] > 0.005


def test_frequency_scales_with_sqrt_g_and_size():
    base = sloshing_frequencies(Circle(2.0), 0.4, 2)
    np.testing.assert_allclose(sloshing_frequencies(Circle(2.0), 0.4, 2, g=4 * G), 2 * base)
    # Froude scaling: a 4x larger tank sloshes at half the frequency (mesh is scale-free).
    np.testing.assert_allclose(sloshing_frequencies(Circle(8.0), 0.4, 2), base / 2, rtol=1e-9)


def test_ellipse_with_equal_axes_is_the_circle():
    np.testing.assert_allclose(
        sloshing_frequencies(Ellipse(2.0, 2.0), 0.3, 2),
        sloshing_frequencies(Circle(2.0), 0.3, 2),
        rtol=1e-3,
    )


def test_mirrored_polygon_has_the_same_modes():
    pts = [(1.0, -0.8), (1.2, 0.5), (0.0, 0.9), (-1.1, 0.4), (-0.9, -0.8)]
    mirrored = [(-y, z) for y, z in pts]
    np.testing.assert_allclose(
        sloshing_frequencies(Polygon(pts), 0.45, 3),
        sloshing_frequencies(Polygon(mirrored), 0.45, 3),
        rtol=1e-3,
    )


@pytest.mark.parametrize(
    'section',
    [Circle(2.0), Ellipse(2.4, 1.8), ModifiedOval(2.4, 1.6, 0.5), Rectangle(2.4, 1.6)],
    ids=['circle', 'ellipse', 'oval', 'rectangle'],
)
def test_first_mode_rises_with_fill(section):
    fills = np.linspace(0.05, 0.95, 10)
    omega1 = [sloshing_frequencies(section, f, 1)[0] for f in fills]
    assert np.all(np.diff(omega1) > 0)


def test_extreme_fills_stay_finite():
    for section in (Circle(2.0), Rectangle(2.0, 1.0), Ellipse(2.4, 1.8)):
        for fill in (1e-3, 0.999):
            omega = sloshing_frequencies(section, fill, 2)
            assert np.all(np.isfinite(omega)) and 0 < omega[0] < omega[1]


def test_very_shallow_rectangle_uses_stretched_mesh_accurately():
    # depth/width = 0.005: meshed one stretched layer deep; still 0.1 % on modes 1-3.
    width, depth = 2.0, 0.01
    omega = sloshing_frequencies(Rectangle(width, 10 * depth), 0.1, 3)
    np.testing.assert_allclose(omega, rect_omega(width, depth, np.arange(1, 4)), rtol=1e-3)


# --------------------------------------------------------------------------------------------
# caching


def test_results_are_cached_and_safe_to_modify():
    section = Ellipse(2.2, 1.7)
    before = modes._free_surface_modes.cache_info()
    first = sloshing_frequencies(section, 0.37, 2)
    first[:] = 0.0  # the caller's copy: must not reach the cache
    second = sloshing_frequencies(section, 0.37, 2)
    after = modes._free_surface_modes.cache_info()
    assert after.hits == before.hits + 1 and after.misses == before.misses + 1
    assert np.all(second > 0)


def test_unhashable_section_works_uncached():
    omega = sloshing_frequencies(MutableBox(2.0, 1.0), 0.5, 1)
    np.testing.assert_allclose(omega, rect_omega(2.0, 0.5, np.array([1])), rtol=1e-3)


# --------------------------------------------------------------------------------------------
# bad input


@pytest.mark.parametrize('fill', [0.0, 1.0, -0.1, 1.5, float('nan')])
def test_fill_out_of_range(fill):
    with pytest.raises(ValueError, match=r'fill must be a volume fraction in \(0, 1\)'):
        sloshing_frequencies(Circle(2.0), fill)
    with pytest.raises(ValueError, match='fill'):
        mechanical_analogy(Circle(2.0), fill)
    with pytest.raises(ValueError, match='fill'):
        longitudinal_frequency(Circle(2.0), fill, 8.0)


@pytest.mark.parametrize('n_modes', [0, -1, 1.5, True, '2'])
def test_n_modes_out_of_range(n_modes):
    with pytest.raises(ValueError, match=r'n_modes must be an integer >= 1'):
        sloshing_frequencies(Circle(2.0), 0.5, n_modes)


def test_other_bad_arguments():
    with pytest.raises(ValueError, match='resolution'):
        sloshing_frequencies(Circle(2.0), 0.5, resolution=2)
    with pytest.raises(ValueError, match='g must'):
        sloshing_frequencies(Circle(2.0), 0.5, g=0.0)
    with pytest.raises(ValueError, match='length'):
        longitudinal_frequency(Circle(2.0), 0.5, -1.0)
    with pytest.raises(ValueError, match='axial_order'):
        compartment_frequencies(Circle(2.0), 0.5, 8.0, axial_order=-1)
    with pytest.raises(ValueError, match='fills'):
        mode_table(Circle(2.0), fills=[0.1, 0.3, 0.2, 0.5])
    with pytest.raises(ValueError, match='fills'):
        mode_table(Circle(2.0), fills=[0.0, 0.3, 0.4, 0.5])
    with pytest.raises(ValueError, match='omega'):
        ModeTable(fills=[0.1, 0.2, 0.3, 0.4], omega=np.ones((3, 2)))


# --------------------------------------------------------------------------------------------
# mode table


@pytest.mark.parametrize('section', [Circle(2.0), Rectangle(2.0, 1.0)], ids=['circle', 'box'])
def test_mode_table_interpolates_to_1e_4(section):
    table = mode_table(section, n_modes=2)
    probe = np.array([0.012, 0.03, 0.17, 0.42, 0.66, 0.93, 0.985])
    direct = np.array([sloshing_frequencies(section, f, 2) for f in probe])
    # 1e-3 is the brief's target; measured interpolation error is ~1e-5.
    np.testing.assert_allclose(table.omega_at(probe), direct, rtol=1e-3)
    np.testing.assert_allclose(table.omega_at(probe), direct, rtol=1e-4)
    assert table.omega_at(0.5).shape == (2,)
    assert table.omega_at(probe.reshape(7, 1)).shape == (7, 1, 2)
    with pytest.raises(ValueError, match='fill must be in the table range'):
        table.omega_at(0.995)


def test_mode_table_is_frozen():
    table = mode_table(Circle(2.0), fills=[0.2, 0.4, 0.6, 0.8], n_modes=1)
    with pytest.raises(ValueError):
        table.omega[0, 0] = 1.0
    with pytest.raises(AttributeError):
        table.fills = np.array([0.1])


# --------------------------------------------------------------------------------------------
# mechanical analogy


@pytest.mark.parametrize('depth_ratio', [0.05, 0.2, 0.5, 1.0])
def test_rectangle_mechanical_analogy_closed_forms(depth_ratio):
    width = 2.0
    depth = depth_ratio * width
    section, fill = rectangle(width, depth_ratio)
    model = mechanical_analogy(section, fill)
    z_bottom = section.z_bottom
    # m1/m = 8 tanh(πh/L)/(π³ h/L) (Abramson 1966; Ibrahim 2005); FEM error ~1e-4.
    assert model.m1_fraction == pytest.approx(rect_m1_fraction(width, depth), rel=1e-3)
    # l1 = g/ω1² = L/(π tanh(πh/L)).
    assert model.l1 == pytest.approx(width / (math.pi * math.tanh(math.pi * depth / width)),
                                     rel=1e-3)
    # Hinge and bob heights above the bottom: compared in metres, to 1e-3 of the width.
    assert model.hinge_z - z_bottom == pytest.approx(
        rect_hinge_above_bottom(width, depth), abs=1e-3 * width)
    assert model.pendulum_mass_z - z_bottom == pytest.approx(
        rect_bob_above_bottom(width, depth), abs=1e-3 * width)
    # Static C.G. kept: m0 z0 + m1 z1 = m z_G, z_G = z_bottom + h/2 for the rectangle.
    assert model.liquid_cg_z == pytest.approx(z_bottom + depth / 2, abs=1e-9)
    m1 = rect_m1_fraction(width, depth)
    z0 = (depth / 2 - m1 * rect_bob_above_bottom(width, depth)) / (1 - m1)
    assert model.fixed_mass_z - z_bottom == pytest.approx(z0, abs=5e-3 * width)
    assert model.m0_fraction == pytest.approx(1 - model.m1_fraction)


def test_half_full_circle_mechanical_analogy():
    section = Circle(2.0)
    model = mechanical_analogy(section, 0.5)
    # Literature m1/m = 0.569 (3 digits): FEM 0.5691.
    assert model.m1_fraction == pytest.approx(0.569, abs=1e-3)
    assert model.l1 == pytest.approx(1.0 / 1.3557, rel=3e-3)
    assert model.omega1 == pytest.approx(math.sqrt(G / model.l1))


@pytest.mark.parametrize('fill', [0.1, 0.5, 0.8])
@pytest.mark.parametrize('section', [Circle(2.0), DiscPolygon(2.0)], ids=['Circle', 'DiscPolygon'])
def test_circle_pendulum_hinges_at_the_centre(section, fill):
    # Wall pressure acts through the centre, so W_n = 0: hinge at z = 0 (to the mesh error).
    assert abs(mechanical_analogy(section, fill).hinge_z) < 2e-3


@pytest.mark.parametrize('fill', [0.2, 0.5, 0.8])
def test_sum_rule_circle(fill):
    section = Circle(2.0)
    masses, lengths = lateral_modal_masses(section, fill)
    d = -section.liquid_region(fill).z  # C.G. distance from the centre = w³/(12A)
    # Parseval makes the discrete sum exact; 1e-4 covers chord-vs-arc ends of the surface.
    assert np.sum(masses * lengths) == pytest.approx(d, rel=1e-4)
    share = masses[0] * lengths[0] / d
    assert 0.95 <= share <= 1.0


@pytest.mark.parametrize('depth_ratio', [0.1, 0.5])
def test_sum_rule_rectangle(depth_ratio):
    width = 2.0
    depth = depth_ratio * width
    section, fill = rectangle(width, depth_ratio)
    masses, lengths = lateral_modal_masses(section, fill)
    # Σ m_n l_n / m = L²/(12 h) for the rectangle (sum over odd n of 8L²/(n⁴π⁴h)).
    assert np.sum(masses * lengths) == pytest.approx(width**2 / (12 * depth), rel=1e-6)
    # Mode 1 carries 96/π⁴ = 98.55 % of it.
    assert masses[0] * lengths[0] / (width**2 / (12 * depth)) == pytest.approx(
        96 / math.pi**4, rel=1e-3)
    # Second antisymmetric mode (n = 3): 8 tanh(3πh/L)/(27π³h/L).
    x = 3 * math.pi * depth / width
    assert masses[2] == pytest.approx(8 * math.tanh(x) / (27 * math.pi**3 * depth_ratio), rel=2e-3)


def test_sloshing_mass_falls_with_fill():
    fills = np.linspace(0.1, 0.9, 9)
    for section in (Circle(2.0), Rectangle(2.0, 1.0), Ellipse(2.4, 1.8)):
        m1 = [mechanical_analogy(section, f).m1_fraction for f in fills]
        assert np.all(np.diff(m1) < 0)
        assert 0 < m1[-1] < m1[0] < 1


def test_locus_mass_fraction_shallow_rectangle_within_1p5_percent():
    width, depth = 2.0, 0.1  # h/L = 0.05
    section = Rectangle(width, 2 * depth)
    ratio = locus_sloshing_mass_fraction(section, 0.5) / rect_m1_fraction(width, depth)
    # Exactly π⁴/96 = 1.0147 for every rectangle (sum rule over mode 1): the 1.5 % of
    # docs/design_notes.md §4.
    assert ratio == pytest.approx(math.pi**4 / 96, rel=2e-4)
    assert 1.0 < ratio < 1.015


def test_locus_mass_fraction_circle_slightly_above_m1():
    model = mechanical_analogy(Circle(2.0), 0.5)
    ratio = locus_sloshing_mass_fraction(Circle(2.0), 0.5) / model.m1_fraction
    assert 1.0 < ratio < 1.015


# --------------------------------------------------------------------------------------------
# longitudinal slosh


CIRCLE_DEPTHS = [0.05, 0.1, 0.2, 0.3, 0.4, 0.5]  # depth / diameter, up to half depth


@pytest.mark.parametrize('depth_ratio', CIRCLE_DEPTHS)
def test_mean_depth_rule_against_exact_prism_modes(depth_ratio):
    section, radius = Circle(2.0), 1.0
    length = 8 * radius
    fill = height_to_circle_fill(depth_ratio)
    (exact,) = compartment_frequencies(section, fill, length)
    # docs/design_notes.md §3: within 0.4 % (measured: <= 0.22 % in ω, <= 0.44 % in ω²).
    assert longitudinal_frequency(section, fill, length) == pytest.approx(exact, rel=4e-3)
    # The true depth is far off: ω² 25 % (half depth) to 49 % (shallow) too high.
    k = math.pi / length
    true_depth = section.fill_height(fill)
    error = G * k * math.tanh(k * true_depth) / exact**2 - 1
    assert 0.24 < error < 0.50


def test_compartment_frequencies_box_closed_form():
    # Box L_x x L_y x h: ω² = g κ tanh(κ h), κ = π sqrt((m/L_x)² + (n/L_y)²).
    width, depth, length = 1.0, 0.5, 3.0
    section = Rectangle(width, 2 * depth)
    for m in (1, 2):
        omega = compartment_frequencies(section, 0.5, length, axial_order=m, n_modes=2)
        kappa = np.array([math.pi * math.hypot(m / length, n / width) for n in (0, 1)])
        np.testing.assert_allclose(omega, np.sqrt(G * kappa * np.tanh(kappa * depth)),
                                   rtol=1e-3)
    np.testing.assert_allclose(
        compartment_frequencies(section, 0.5, length, axial_order=0, n_modes=2),
        sloshing_frequencies(section, 0.5, 2),
    )


def test_3d_fem_box_matches_closed_form():
    # Genuine tetrahedral 3-D FEM (coarse, ~1 s): box 3 x 1 x 0.5 m, lowest three modes.
    omega = prism_sloshing_frequencies(Rectangle(1.0, 1.0), 0.5, 3.0, n_modes=3,
                                       resolution=8, layers=12)
    kappa = sorted(math.pi * math.hypot(m / 3.0, n / 1.0) for m in range(4) for n in range(3))
    exact = [math.sqrt(G * k * math.tanh(k * 0.5)) for k in kappa[1:4]]
    np.testing.assert_allclose(omega, exact, rtol=1e-3)


def test_3d_fem_coarse_circle_agrees_with_separated_prism_modes():
    # Independent check of compartment_frequencies (separation of variables) on the L = 8R
    # cylinder at half depth; the coarse 3-D mesh is within ~5e-4 of converged.
    section = Circle(2.0)
    (omega_3d,) = prism_sloshing_frequencies(section, 0.5, 8.0, resolution=8, layers=8)
    (omega_2d,) = compartment_frequencies(section, 0.5, 8.0)
    assert omega_3d == pytest.approx(omega_2d, rel=1e-3)


@pytest.mark.slow
@pytest.mark.parametrize('depth_ratio', [0.2, 0.5])
def test_mean_depth_rule_against_3d_fem(depth_ratio):
    # The finer 3-D FEM (~5 s each): mean depth within 0.4 %, true depth 25-45 % off in ω².
    section, length = Circle(2.0), 8.0
    fill = height_to_circle_fill(depth_ratio)
    (omega_3d,) = prism_sloshing_frequencies(section, fill, length, resolution=12, layers=16)
    assert longitudinal_frequency(section, fill, length) == pytest.approx(omega_3d, rel=4e-3)
    k = math.pi / length
    error = G * k * math.tanh(k * section.fill_height(fill)) / omega_3d**2 - 1
    assert 0.25 < error < 0.45
