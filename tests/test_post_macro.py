"""Local porosity, strain histories and cyclic strains against exact values."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy.spatial import cKDTree

from post.fabric import find_contacts
from post.geometry import lens_volume, sphere_volume
from post.macro import axial_strain, box_porosity, cycle_strains, local_porosity, section_grid, volumetric_strain

RNG = np.random.default_rng(7)


def particles_frame(xyz, radius) -> pd.DataFrame:
    return pd.DataFrame({"id": np.arange(1, len(xyz) + 1), "x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2],
                         "radius": radius})


def jittered_lattice(n=8, spacing=0.004):
    """Non-overlapping spheres: jittered cubic lattice, radius + jitter < spacing / 2."""
    grid = np.stack(np.meshgrid(*[np.arange(n)] * 3, indexing="ij"), axis=-1).reshape(-1, 3) * spacing
    xyz = grid + RNG.uniform(-0.1, 0.1, grid.shape) * spacing
    radius = RNG.uniform(0.2, 0.38, len(grid)) * spacing
    return particles_frame(xyz, radius)


def test_local_porosity_against_monte_carlo():
    particles = jittered_lattice()
    assert len(find_contacts(particles)) == 0
    centre, probe = np.array([0.014, 0.015, 0.013]), 0.009
    porosity = local_porosity(particles, [centre], probe)[0]
    points = centre + probe * RNG.uniform(-1, 1, (600_000, 3))
    points = points[np.linalg.norm(points - centre, axis=1) < probe]
    xyz = particles[["x", "y", "z"]].to_numpy()
    # Points are solid if inside the nearest-centre sphere (spheres do not overlap).
    dist, idx = cKDTree(xyz).query(points)
    solid = dist < particles["radius"].to_numpy()[idx]
    se = np.sqrt(solid.mean() * (1 - solid.mean()) / len(points))
    assert abs((1 - solid.mean()) - porosity) < 4 * se


def test_local_porosity_subtracts_contact_lenses():
    xyz = np.array([[0.0, 0.0, 0.0], [0.003, 0.0, 0.0]])
    particles = particles_frame(xyz, np.array([0.002, 0.0015]))
    contacts = find_contacts(particles)
    assert len(contacts) == 1
    solid = sphere_volume(0.002) + sphere_volume(0.0015) - lens_volume(0.002, 0.0015, 0.003)
    probe = 0.009
    got = local_porosity(particles, [[0.001, 0.0, 0.0]], probe, contacts)[0]
    assert got == pytest.approx(1 - solid / sphere_volume(probe), abs=1e-14)
    box = [-0.005, 0.005, -0.005, 0.005, -0.005, 0.005]
    assert box_porosity(particles, box, contacts) == pytest.approx(1 - solid / 0.01**3, abs=1e-14)


def test_section_grid_stays_inside():
    bounds = [0, 0.1, 0, 0.05, 0, 0.2]
    centres, (h, v) = section_grid(bounds, probe_radius=0.009)
    assert len(centres) == len(h) * len(v) == 5 * 11
    assert np.all(centres[:, 0] - 0.009 >= 0) and np.all(centres[:, 0] + 0.009 <= 0.1)
    assert np.all(centres[:, 2] - 0.009 >= 0) and np.all(centres[:, 2] + 0.009 <= 0.2)
    np.testing.assert_allclose(centres[:, 1], 0.025)
    np.testing.assert_allclose(np.diff(h), 0.018)


def test_strain_histories():
    top = np.array([0.1, 0.099, 0.095])
    np.testing.assert_allclose(axial_strain(top, np.zeros(3)), [0, 0.01, 0.05])
    np.testing.assert_allclose(volumetric_strain([2.0, 1.9]), [0, 0.05])


def test_cycle_strains_recover_the_plastic_and_resilient_parts():
    f, per_cycle, cycles = 5.0, 200, 12
    t = np.arange(cycles * per_cycle + 1) / (per_cycle * f)
    stress = 50 - 50 * np.cos(2 * np.pi * f * t)  # the decks' waveform: each cycle starts at the minimum
    plastic = 0.02 * (1 - np.exp(-t / 0.5))
    amplitude = 1e-3
    strain = plastic + amplitude * (1 - np.cos(2 * np.pi * f * t)) / 2
    table = cycle_strains(t, strain, stress, f)
    assert table["N"].tolist() == list(range(1, cycles + 1))
    end = table["N"].to_numpy() / f
    np.testing.assert_allclose(table["plastic_strain"], 0.02 * (1 - np.exp(-end / 0.5)), rtol=1e-12)
    # within a cycle the plastic drift adds at most its growth over one period
    drift = 0.02 * np.exp(-(table["N"].to_numpy() - 1) / f / 0.5) * (1 - np.exp(-1 / f / 0.5))
    assert np.all(np.abs(table["resilient_strain"] - amplitude) <= drift + 1e-15)
    np.testing.assert_allclose(table["stress_min"], 0, atol=1e-9)
    np.testing.assert_allclose(table["stress_max"], 100)
    assert len(cycle_strains(t[:-50], strain[:-50], stress[:-50], f)) == cycles - 1


def test_the_plastic_strain_is_after_the_cycle_whichever_end_the_stress_minimum_falls_on():
    """A cycle's start and end are both load minima; noise that makes the start the lower one must not
    move the cycle's permanent strain into the next cycle."""
    f, per_cycle = 10.0, 50
    t = np.arange(3 * per_cycle + 1) / (per_cycle * f)
    strain = np.where(t < 0.1, 0.002 * t / 0.1, 0.002)     # all the permanent strain in cycle 1
    for tilt in (-1e-3, 1e-3):                                # start lower, end lower
        stress = 100 - 50 * np.cos(2 * np.pi * f * t) + tilt * np.sin(np.pi * f * t / 3)
        table = cycle_strains(t, strain, stress, f)
        np.testing.assert_allclose(table["plastic_strain"], [0.002, 0.002, 0.002], rtol=1e-12)
