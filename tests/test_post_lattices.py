"""Porosity, coordination and fabric on lattices that LIGGGHTS itself builds.

Simple cubic and FCC lattices of spheres whose diameter slightly exceeds
the neighbour distance, so every neighbour pair is a (tiny) contact, and a
vertical column of spheres. Expected values are closed forms.
"""
from __future__ import annotations

import json

import numpy as np
import pytest

from post.fabric import (contact_normals, contacts_per_particle, coordination_number, find_contacts,
                         force_weighted_fabric, mechanical_coordination, normal_force_magnitude,
                         satake_fabric, strong_weak_split, vertical_force_share)
from post.geometry import lens_volume, sphere_volume
from post.macro import box_porosity
from post.metrics import snapshot_metrics
from post.readers import contact_table, iter_snapshots, last_snapshot

pytestmark = pytest.mark.liggghts      # every test here runs the LIGGGHTS binary

SPACING = 0.01
# Three whole lattice cells, offset so that every face of the box cuts spheres.
INTERIOR = [0.0213, 0.0513, 0.0213, 0.0513, 0.0213, 0.0513]
LATTICES = {
    # name: (lattice style, neighbour distance, diameter, atoms per cell, contacts per atom);
    # diameters exceed the neighbour distance by ~1e-4 and are exact in the dump's %g format.
    "sc": ("sc", SPACING, 0.01001, 1, 6),
    "fcc": ("fcc", SPACING / np.sqrt(2), 0.007072, 4, 12),
}


@pytest.fixture(scope="module", params=sorted(LATTICES))
def lattice(request, tmp_path_factory, run_deck):
    style, neighbour, diameter, per_cell, z = LATTICES[request.param]
    work = tmp_path_factory.mktemp(request.param)
    run_deck("post_lattice.in.j2", work, boundary="f f f", box=[0, 0.07] * 3, lattice=style,
             spacing=SPACING, fill=[0.0049, 0.0651] * 3, diameter=diameter, skin=0.001, every=1, steps=0)
    particles = next(iter_snapshots(work / "particles.dump"))
    contacts = contact_table(next(iter_snapshots(work / "contacts.dump")))
    return dict(name=request.param, work=work, particles=particles, contacts=contacts, diameter=diameter,
                neighbour=neighbour, per_cell=per_cell, z=z)


def test_contact_columns_match_particle_dump(lattice):
    """The 22 columns are mapped right: ids, positions, overlap, contact point agree."""
    p = lattice["particles"].data.set_index("id")
    c = lattice["contacts"]
    assert c["id1"].dtype.kind == "i" and (c["periodic"] == 0).all()
    np.testing.assert_allclose(c[["x1", "y1", "z1"]].to_numpy(), p.loc[c["id1"], ["x", "y", "z"]].to_numpy())
    np.testing.assert_allclose(c[["x2", "y2", "z2"]].to_numpy(), p.loc[c["id2"], ["x", "y", "z"]].to_numpy())
    branch = c[["x2", "y2", "z2"]].to_numpy() - c[["x1", "y1", "z1"]].to_numpy()
    np.testing.assert_allclose(c["delta"], lattice["diameter"] - np.linalg.norm(branch, axis=1), rtol=1e-3)
    np.testing.assert_allclose(c[["cpx", "cpy", "cpz"]].to_numpy(),
                               c[["x1", "y1", "z1"]].to_numpy() + branch / 2, atol=1e-12)
    # Normal force is the projection of the force on the branch; F = Fn + Ft.
    fn = c[["fnx", "fny", "fnz"]].to_numpy()
    np.testing.assert_allclose(np.cross(fn, branch), 0, atol=1e-12)
    np.testing.assert_allclose(fn + c[["ftx", "fty", "ftz"]].to_numpy(), c[["fx", "fy", "fz"]].to_numpy(),
                               atol=1e-9)


def test_interior_porosity_is_closed_form(lattice):
    n_cells = 3
    a = SPACING
    lens = lens_volume(lattice["diameter"] / 2, lattice["diameter"] / 2, lattice["neighbour"])
    per_cell = lattice["per_cell"]
    solid = per_cell * sphere_volume(lattice["diameter"] / 2) - per_cell * lattice["z"] / 2 * lens
    expected = 1 - solid / a**3
    porosity = box_porosity(lattice["particles"].data, INTERIOR, lattice["contacts"])
    assert porosity == pytest.approx(expected, abs=1e-9)
    # And the touching-sphere value the tiny overlap perturbs.
    touching = {"sc": 1 - np.pi / 6, "fcc": 1 - np.pi / (3 * np.sqrt(2))}[lattice["name"]]
    assert porosity == pytest.approx(touching, abs=2e-3)
    assert n_cells**3 * a**3 == pytest.approx(np.prod(np.diff(np.reshape(INTERIOR, (3, 2)))))


def test_interior_coordination(lattice):
    p, c = lattice["particles"].data, lattice["contacts"]
    counts = contacts_per_particle(p["id"], c["id1"], c["id2"])
    xyz = p[["x", "y", "z"]].to_numpy()
    interior = np.all((xyz > 0.0149) & (xyz < 0.0551), axis=1)
    assert interior.sum() > 0 and (counts[interior] == lattice["z"]).all()
    # No lattice particle is a rattler, so the mechanical value equals the plain one.
    z_mech, rattlers = mechanical_coordination(p["id"], c["id1"], c["id2"])
    assert rattlers == 0
    assert z_mech == pytest.approx(coordination_number(len(c), len(p)))


def test_fabric_is_isotropic(lattice):
    n = contact_normals(lattice["contacts"])
    np.testing.assert_allclose(satake_fabric(n), np.eye(3) / 3, atol=1e-12)
    f = normal_force_magnitude(lattice["contacts"])
    assert vertical_force_share(n, f) == pytest.approx(1 / 3, abs=1e-6)


def test_geometric_contacts_match_dump(lattice):
    found = find_contacts(lattice["particles"].data)
    dumped = lattice["contacts"]
    pairs = lambda a, b: set(zip(np.minimum(a, b), np.maximum(a, b)))  # noqa: E731
    assert pairs(found["id1"], found["id2"]) == pairs(dumped["id1"], dumped["id2"])


def test_snapshot_metrics_on_lattice(lattice):
    work = lattice["work"]
    with_contacts = snapshot_metrics(work / "particles.dump", work / "contacts.dump", box=INTERIOR)
    geometric = snapshot_metrics(work / "particles.dump", box=INTERIOR)
    expected_z = 2 * len(lattice["contacts"]) / len(lattice["particles"].data)
    for m in (with_contacts, geometric):
        assert m["coordination_number"] == pytest.approx(expected_z)
        assert m["porosity"] == pytest.approx(box_porosity(lattice["particles"].data, INTERIOR,
                                                           lattice["contacts"]), abs=1e-9)
        np.testing.assert_allclose(m["fabric"], np.eye(3) / 3, atol=1e-12)
        np.testing.assert_allclose(m["fabric_eigenvalues"], [1 / 3] * 3, atol=1e-12)
    assert with_contacts["vertical_force_share"] == pytest.approx(1 / 3, abs=1e-6)
    assert geometric["vertical_force_share"] is None
    # Default box = the dump's box bounds.
    whole = snapshot_metrics(work / "particles.dump")
    assert whole["box"] == [0, 0.07] * 3


@pytest.fixture(scope="module")
def column(tmp_path_factory, run_deck):
    """Six spheres stacked along z, dumped with LIGGGHTS' default pair/gran/local columns."""
    work = tmp_path_factory.mktemp("column")
    run_deck("post_lattice.in.j2", work, boundary="f f f", box=[0, 0.07] * 3, lattice="sc", spacing=SPACING,
             fill=[0.0295, 0.0305, 0.0295, 0.0305, 0.005, 0.065], diameter=0.01001, skin=0.001,
             keywords=[], ncols=25, every=1, steps=2)
    return work


def test_vertical_column_fabric(column):
    snaps = list(iter_snapshots(column / "contacts.dump"))
    assert [s.timestep for s in snaps] == [0, 1, 2]
    # 25 columns: inferred as LIGGGHTS' default keyword set.
    c = contact_table(snaps[-1])
    assert {"vx1", "tx", "history1", "contact_area"} <= set(c.columns)
    r = 0.01001 / 2
    half_gap = np.linalg.norm(c[["x2", "y2", "z2"]].to_numpy() - c[["x1", "y1", "z1"]].to_numpy(), axis=1) / 2
    np.testing.assert_allclose(c["contact_area"], np.pi * (r**2 - half_gap**2), rtol=1e-4)
    n = contact_normals(c)
    f = np.linalg.norm(c[["fx", "fy", "fz"]].to_numpy(), axis=1)
    np.testing.assert_allclose(satake_fabric(n), np.diag([0, 0, 1]), atol=1e-12)
    np.testing.assert_allclose(force_weighted_fabric(n, f), np.diag([0, 0, 1]), atol=1e-12)
    assert vertical_force_share(n, f) == pytest.approx(1.0)
    split = strong_weak_split(n, f)
    assert split["strong"]["contact_share"] + split["weak"]["contact_share"] == pytest.approx(1)
    # A chain has end particles with one contact: removing them repeatedly removes all.
    p = last_snapshot(column / "particles.dump").data
    assert len(p) == 6 and len(c) == 5
    z_mech, rattlers = mechanical_coordination(p["id"], c["id1"], c["id2"])
    assert rattlers == 6 and np.isnan(z_mech)


def test_metrics_of_a_chain_are_strict_json(column):
    m = snapshot_metrics(column / "particles.dump", column / "contacts.dump")
    assert m["mechanical_coordination_number"] is None and m["rattlers"] == 6
    assert m["vertical_force_share"] == pytest.approx(1.0)
    json.dumps(m, allow_nan=False)
