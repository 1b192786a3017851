"""Exact sphere volumes against closed forms, additivity and Monte Carlo."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from post.geometry import (cap_volume, circle_circle_area, circle_rectangle_area, lens_volume,
                           sphere_box_volume, sphere_cylinder_volume, sphere_volume)

RNG = np.random.default_rng(20251213)
MC_POINTS = 400_000


def monte_carlo(centre, radius, inside, n=MC_POINTS):
    """Volume of {|p - centre| < radius and inside(p)} and its standard error."""
    p = centre + radius * RNG.uniform(-1, 1, (n, 3))
    hit = (np.linalg.norm(p - centre, axis=1) < radius) & inside(p)
    cube = (2 * radius) ** 3
    frac = hit.mean()
    return frac * cube, np.sqrt(frac * (1 - frac) / n) * cube


def test_lens_limits_and_symmetry():
    assert lens_volume(1.0, 0.5, 1.6) == 0.0
    assert lens_volume(1.0, 0.3, 0.5) == pytest.approx(sphere_volume(0.3))
    assert lens_volume(1.0, 1.0, 1e-12) == pytest.approx(sphere_volume(1.0), rel=1e-9)
    d = RNG.uniform(0.1, 1.4, 50)
    np.testing.assert_allclose(lens_volume(0.7, 0.9, d), lens_volume(0.9, 0.7, d))
    # Equal spheres: twice a cap of height r - d/2.
    np.testing.assert_allclose(lens_volume(1.0, 1.0, d), 2 * cap_volume(1.0, 1.0 - d / 2))


def test_lens_derivative_is_minus_the_contact_disc_area():
    r1, r2, d, h = 0.8, 0.5, 1.0, 1e-6
    a2 = r1**2 - ((d**2 + r1**2 - r2**2) / (2 * d)) ** 2
    slope = (lens_volume(r1, r2, d + h) - lens_volume(r1, r2, d - h)) / (2 * h)
    assert slope == pytest.approx(-np.pi * a2, rel=1e-6)


@pytest.mark.parametrize("case", range(4))
def test_lens_against_monte_carlo(case):
    r1, r2 = RNG.uniform(0.3, 1.0, 2)
    d = RNG.uniform(abs(r1 - r2), r1 + r2)
    c2 = np.array([d, 0, 0])
    estimate, se = monte_carlo(np.zeros(3), r1, lambda p: np.linalg.norm(p - c2, axis=1) < r2)
    assert abs(lens_volume(r1, r2, d) - estimate) < 4 * se


def test_circle_rectangle_closed_forms():
    assert circle_rectangle_area(1.0, -2, 2, -2, 2) == pytest.approx(np.pi)
    assert circle_rectangle_area(1.0, 0, 2, -2, 2) == pytest.approx(np.pi / 2)
    assert circle_rectangle_area(1.0, 0, 2, 0, 2) == pytest.approx(np.pi / 4)
    # Segment beyond x = 0.5.
    seg = np.arccos(0.5) - 0.5 * np.sqrt(0.75)
    assert circle_rectangle_area(1.0, 0.5, 3, -3, 3) == pytest.approx(seg)
    assert circle_rectangle_area(1.0, -0.3, 0.3, -0.3, 0.3) == pytest.approx(0.36)
    assert circle_circle_area(1.0, 2.0, 0.5) == pytest.approx(np.pi)
    assert circle_circle_area(1.0, 1.0, 2.5) == 0.0


def test_sphere_box_closed_forms():
    v = sphere_volume(1.0)
    big = 5.0
    assert sphere_box_volume([[0, 0, 0]], [1], [0, big, 0, big, 0, big])[0] == pytest.approx(v / 8, rel=1e-13)
    assert sphere_box_volume([[0, 0, 0.2]], [1], [0, big, 0, big, -big, big])[0] == pytest.approx(v / 4, rel=1e-13)
    assert sphere_box_volume([[0, 0, 0]], [1], [-big, big, -big, big, 0.3, big])[0] == pytest.approx(
        cap_volume(1, 0.7), rel=1e-13)
    assert sphere_box_volume([[0, 0, 0]], [1], [-big, big, -big, big, -big, big])[0] == v
    assert sphere_box_volume([[0, 0, 3]], [1], [-big, big, -big, big, -1, 1.5])[0] == 0.0


@settings(max_examples=40, deadline=None)
@given(st.tuples(*[st.floats(-0.9, 0.9) for _ in range(3)]), st.floats(0.2, 1.0))
def test_sphere_box_is_additive(cut, radius):
    """Splitting a box containing the sphere into 8 boxes at any point conserves volume."""
    centre = np.array([[0.05, -0.03, 0.02]])
    edges = [(-2.0, cut[k], 2.0) for k in range(3)]
    total = 0.0
    for i in range(2):
        for j in range(2):
            for k in range(2):
                box = [edges[0][i], edges[0][i + 1], edges[1][j], edges[1][j + 1], edges[2][k], edges[2][k + 1]]
                total += sphere_box_volume(centre, [radius], box)[0]
    assert total == pytest.approx(sphere_volume(radius), rel=1e-12)


def test_sphere_box_against_monte_carlo():
    box = np.array([-0.4, 0.3, -0.2, 0.5, -0.3, 0.2])
    centres = RNG.uniform(-0.5, 0.5, (6, 3))
    radii = RNG.uniform(0.3, 0.8, 6)
    exact = sphere_box_volume(centres, radii, box)
    inside = lambda p: np.all((p >= box[::2]) & (p <= box[1::2]), axis=1)  # noqa: E731
    for c, r, v in zip(centres, radii, exact):
        estimate, se = monte_carlo(c, r, inside)
        assert abs(v - estimate) < 4 * se + 1e-12


def test_sphere_cylinder_closed_form_and_monte_carlo():
    # Coaxial sphere in an infinite-ish cylinder of radius a < r: (4 pi / 3)(r^3 - (r^2 - a^2)^1.5).
    r, a = 1.0, 0.6
    exact = 4 * np.pi / 3 * (r**3 - (r**2 - a**2) ** 1.5)
    assert sphere_cylinder_volume([[0, 0, 0]], [r], (0, 0), a, -5, 5)[0] == pytest.approx(exact, rel=1e-10)
    assert sphere_cylinder_volume([[0, 0, 0]], [r], (0, 0), 3, 0, 5)[0] == pytest.approx(sphere_volume(r) / 2)
    axis, radius, zlo, zhi = (0.05, -0.02), 0.45, -0.3, 0.25
    centres = RNG.uniform(-0.5, 0.5, (6, 3))
    radii = RNG.uniform(0.2, 0.7, 6)
    volumes = sphere_cylinder_volume(centres, radii, axis, radius, zlo, zhi)

    def inside(p):
        return (np.hypot(p[:, 0] - axis[0], p[:, 1] - axis[1]) < radius) & (p[:, 2] > zlo) & (p[:, 2] < zhi)

    for c, rr, v in zip(centres, radii, volumes):
        estimate, se = monte_carlo(c, rr, inside)
        assert abs(v - estimate) < 4 * se + 1e-12
