"""Figures and ParaView files from a LIGGGHTS lattice run, read back."""
from __future__ import annotations

import matplotlib.image as mpimg
import numpy as np
import pytest
import pyvista as pv

from post import plots
from post.fabric import contact_normals, displacements, normal_force_magnitude, orientation_rose
from post.macro import cycle_strains, local_porosity, section_grid
from post.readers import contact_table, iter_snapshots
from post.vtk import write_contacts, write_particles

pytestmark = pytest.mark.liggghts      # every test here runs the LIGGGHTS binary


@pytest.fixture(scope="module")
def run(tmp_path_factory, run_deck):
    """FCC block with 2 % overlaps that push the particles apart over 50 steps."""
    work = tmp_path_factory.mktemp("output")
    run_deck("post_lattice.in.j2", work, boundary="f f f", box=[0, 0.07] * 3, lattice="fcc", spacing=0.01,
             fill=[0.0049, 0.0651] * 3, diameter=0.0072, skin=0.001, every=25, steps=50, timestep=1e-5)
    snaps = list(iter_snapshots(work / "particles.dump"))
    contacts = contact_table(list(iter_snapshots(work / "contacts.dump"))[-1])
    moved = displacements(snaps[0].data, snaps[-1].data)
    moved["radius"] = snaps[-1].data["radius"].to_numpy()
    return dict(work=work, first=snaps[0], last=snaps[-1], contacts=contacts, moved=moved)


def test_vtk_particles_round_trip(run, tmp_path):
    path = write_particles(run["last"].data, tmp_path / "particles.vtu", displacement=run["moved"])
    back = pv.read(path)  # a second library reads what meshio wrote
    p = run["last"].data
    assert back.n_cells == len(p)
    np.testing.assert_allclose(back.points, p[["x", "y", "z"]].to_numpy())
    np.testing.assert_allclose(back.point_data["radius"], p["radius"])
    np.testing.assert_array_equal(back.point_data["id"], p["id"])
    np.testing.assert_allclose(back.point_data["displacement_magnitude"], run["moved"]["displacement"])
    np.testing.assert_allclose(back.point_data["displacement"], run["moved"][["dx", "dy", "dz"]].to_numpy())
    assert (run["moved"]["displacement"] > 0).any()


def test_vtk_contacts_round_trip(run, tmp_path):
    path = write_contacts(run["contacts"], tmp_path / "contacts.vtu")
    back = pv.read(path)
    c = run["contacts"]
    assert back.n_cells == len(c)
    lines = back.cells.reshape(-1, 3)[:, 1:]
    np.testing.assert_allclose(back.points[lines[:, 0]], c[["x1", "y1", "z1"]].to_numpy())
    np.testing.assert_allclose(back.points[lines[:, 1]], c[["x2", "y2", "z2"]].to_numpy())
    force = back.cell_data["force"]
    np.testing.assert_allclose(force, np.linalg.norm(c[["fnx", "fny", "fnz"]].to_numpy(), axis=1))
    assert force.min() > 0


def png_shape(path):
    image = mpimg.imread(path)
    assert image.ndim == 3 and image.shape[0] > 300 and image.shape[1] > 300
    # Not a blank canvas: many distinct colours.
    assert len(np.unique(image[::4, ::4, :3].reshape(-1, 3), axis=0)) > 50
    return image.shape


def test_figures(run, tmp_path):
    p, c = run["last"].data, run["contacts"]
    centres, (h, v) = section_grid([0.01, 0.06, 0.01, 0.06, 0.01, 0.06], probe_radius=0.006)
    porosity = local_porosity(p, centres, 0.006, c)
    assert np.all((porosity > 0.1) & (porosity < 0.5))
    png_shape(plots.porosity_map(h, v, porosity, tmp_path / "porosity.png", probe_radius_m=0.006, title="N = 0"))
    png_shape(plots.displacement_map(run["moved"], tmp_path / "displacement.png", title="50 steps"))
    edges, mean_force = orientation_rose(contact_normals(c), weights=normal_force_magnitude(c), statistic="mean")
    png_shape(plots.contact_rose(edges, mean_force, tmp_path / "rose.png"))
    t = np.linspace(0, 2, 801)
    strain = 0.01 * (1 - np.exp(-t)) + 1e-4 * np.cos(10 * np.pi * t)
    table = cycle_strains(t, strain, -np.cos(10 * np.pi * t), 5.0)
    png_shape(plots.cumulative_strain({"a": table, "b": table.assign(plastic_strain=table.plastic_strain / 2)},
                                      tmp_path / "strain.png"))


def test_rose_statistics(run):
    n = contact_normals(run["contacts"])
    edges, count = orientation_rose(n, bins=8)
    assert count.sum() == pytest.approx(1)
    # Each contact counts along n and -n: the rose is point symmetric.
    np.testing.assert_allclose(count[:4], count[4:])
    _, share = orientation_rose(n, bins=8, weights=np.ones(len(n)), statistic="sum")
    np.testing.assert_allclose(share, count)
