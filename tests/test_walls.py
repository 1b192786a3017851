"""Cell meshes: closed where expected, areas, inward normals, coverage, stable STL."""
from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh

from srmgen import walls

R, H = 0.05, 0.2


def geometry(**kw) -> walls.CellGeometry:
    base = dict(radius_m=R, panel_z_min_m=0.0, panel_z_max_m=H, top_z_m=H, n_panels=8,
                facets_per_panel=3, rows=2, overlap=0.15)
    base.update(kw)
    return walls.CellGeometry(**base)


@pytest.mark.parametrize("n_panels", [8, 10, 12])
def test_closed_cell_is_watertight_with_inward_normals(n_panels):
    g = geometry(n_panels=n_panels)
    cell = walls.closed_cell(g)
    assert cell.is_watertight
    assert cell.is_winding_consistent
    # inward normals: the signed volume is negative, its size the faceted prism's
    n_seg = n_panels * g.facets_per_panel
    prism = H * 0.5 * n_seg * R * R * math.sin(2 * math.pi / n_seg)
    assert cell.volume == pytest.approx(-prism, rel=1e-9)


def test_nominal_panels_tile_the_lateral_area():
    g = geometry(overlap=0.0)
    meshes = walls.cell_meshes(g)
    panels = [m for name, m in meshes.items() if name.startswith("panel_")]
    assert len(panels) == 8
    n_seg = g.n_panels * g.facets_per_panel
    faceted = n_seg * 2 * R * math.sin(math.pi / n_seg) * H
    assert sum(p.area for p in panels) == pytest.approx(faceted, rel=1e-9)
    assert faceted == pytest.approx(2 * math.pi * R * H, rel=0.005)   # 24 facets
    # the force a uniform pressure puts on a panel along its axis acts on its chord
    chord_total = g.n_panels * g.panel_chord_m * H
    projected = 0.0
    for i, p in enumerate(panels):
        axis = np.array([math.cos(g.panel_azimuth(i)), math.sin(g.panel_azimuth(i)), 0.0])
        projected += float(np.sum(p.area_faces * -(p.face_normals @ axis)))
    assert projected == pytest.approx(chord_total, rel=1e-9)


def test_deck_panels_overlap_and_point_inwards():
    g = geometry()
    meshes = walls.cell_meshes(g)
    half = 0.5 * g.sector_rad * (1 + 2 * g.overlap)
    for i in range(g.n_panels):
        p = meshes[walls.panel_name(i)]
        centroids = p.triangles_center
        radial = centroids[:, :2] / np.linalg.norm(centroids[:, :2], axis=1)[:, None]
        assert np.all(np.einsum("ij,ij->i", p.face_normals[:, :2], radial) < -0.98)
        ang = np.angle(np.exp(1j * (np.arctan2(p.vertices[:, 1], p.vertices[:, 0]) - g.panel_azimuth(i))))
        assert ang.min() == pytest.approx(-half) and ang.max() == pytest.approx(half)
    # every azimuth is covered by at least one panel, seams by two
    for phi in np.linspace(0, 2 * math.pi, 721):
        covering = [i for i in range(g.n_panels)
                    if abs(np.angle(np.exp(1j * (phi - g.panel_azimuth(i))))) <= half + 1e-12]
        assert covering
    seam = 0.5 * g.sector_rad
    assert sum(abs(np.angle(np.exp(1j * (seam - g.panel_azimuth(i))))) <= half for i in range(g.n_panels)) == 2
    assert np.allclose(meshes["bottom"].face_normals, [0, 0, 1])
    assert np.allclose(meshes["top"].face_normals, [0, 0, -1])
    assert meshes["bottom"].area == pytest.approx(meshes["top"].area)
    assert meshes["bottom"].area > math.pi * (R + 0.1 * R) ** 2 * 0.98   # covers panels moving out


def test_stl_round_trip_and_is_byte_stable(tmp_path):
    g = geometry()
    a = walls.write_cell(g, tmp_path / "a")
    b = walls.write_cell(g, tmp_path / "b")
    assert [p.name for p in a] == ["bottom.stl", "top.stl"] + [f"panel_{i:02d}.stl" for i in range(8)]
    for pa, pb in zip(a, b):
        assert pa.read_bytes() == pb.read_bytes()
        assert pa.read_bytes().startswith(b"solid ")
        loaded = trimesh.load(pa, file_type="stl", process=False)
        ref = walls.cell_meshes(g)[pa.stem]
        assert len(loaded.faces) == len(ref.faces)
        assert loaded.area == pytest.approx(ref.area, rel=1e-7)


def test_geometry_validation():
    with pytest.raises(ValueError):
        geometry(n_panels=2)
    with pytest.raises(ValueError):
        geometry(overlap=0.6)
    with pytest.raises(ValueError):
        geometry(panel_z_max_m=-1.0)
