"""Stone templates, scan import and the sphere-fill converter (no LIGGGHTS)."""
from __future__ import annotations

import numpy as np
import pytest
import trimesh
from PIL import Image
from scipy.spatial.distance import pdist, squareform

from srmgen import lumpysoil, multisphere, shapes, spherefill


@pytest.fixture(scope="module")
def templates():
    return shapes.load_templates()


@pytest.fixture(scope="module")
def stone_fill(templates):
    return spherefill.fill(templates[1], 20)


def test_templates_regenerate_byte_identically(tmp_path):
    written = shapes.write_stone_templates(tmp_path)
    for new, committed in zip(written, shapes.template_paths()):
        assert new.read_bytes() == committed.read_bytes(), committed.name


def test_templates_are_unit_angular_crushed_stone(templates):
    stats = [shapes.shape_stats(m, shapes.template_name(i)) for i, m in enumerate(templates)]
    assert len(templates) == 10
    for mesh, s in zip(templates, stats):
        assert mesh.is_watertight and mesh.is_convex
        assert s.volume == pytest.approx(np.pi / 6, rel=1e-5)  # equivalent diameter 1
        np.testing.assert_allclose(mesh.center_mass, 0.0, atol=1e-5)
        assert s.long_axis >= s.intermediate_axis >= s.short_axis
        assert 0.5 <= s.elongation <= 0.9 and 0.5 <= s.flatness <= 0.85
        assert 0.75 <= s.sphericity <= 0.92  # angular: well below a sphere's 1
        assert s.n_faces <= 60  # few large fracture faces
    mean = np.mean([[s.elongation, s.short_axis / s.long_axis] for s in stats], axis=0)
    np.testing.assert_allclose(mean, [0.7, 0.5], atol=0.05)


def test_readme_table_matches_templates(templates):
    readme = (shapes.STONES_DIR / "README.md").read_text()
    stats = [shapes.shape_stats(m, shapes.template_name(i)) for i, m in enumerate(templates)]
    assert shapes.stats_table(stats) in readme


def test_import_scan_fills_a_hole_and_normalises(tmp_path):
    box = trimesh.creation.box((30.0, 20.0, 10.0))  # a scan in mm
    holed = trimesh.Trimesh(box.vertices, box.faces[1:], process=False)
    assert not holed.is_watertight
    path = tmp_path / "scan.stl"
    holed.export(path)
    mesh = shapes.import_scan(path)
    assert mesh.is_watertight
    assert mesh.volume == pytest.approx(np.pi / 6, rel=1e-6)
    # canonical pose: long axis along x, ratios of the box kept
    np.testing.assert_allclose(mesh.extents / mesh.extents[0], [1.0, 2 / 3, 1 / 3], rtol=1e-6)
    raw = shapes.import_scan(path, canonical=False)
    assert raw.volume == pytest.approx(6000.0, rel=1e-9)


@pytest.mark.parametrize("make, reason", [
    (lambda: trimesh.util.concatenate([trimesh.creation.box(), trimesh.creation.box().apply_translation([3, 0, 0])]),
     "not a single body"),
    (lambda: trimesh.Trimesh(trimesh.creation.icosphere().vertices,
                             trimesh.creation.icosphere().faces[:200], process=False), "not watertight"),
    (lambda: trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]],  # flat tetrahedron
                             [[0, 1, 2], [0, 3, 1], [0, 2, 3], [1, 3, 2]], process=False), "zero or negative volume"),
    (lambda: trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [2, 0, 0]], [[0, 1, 2]], process=False), "degenerate"),
])
def test_import_scan_refuses_bad_meshes(tmp_path, make, reason):
    path = tmp_path / "bad.stl"
    path.write_bytes(trimesh.exchange.stl.export_stl(make()))
    with pytest.raises(ValueError, match=reason):
        shapes.import_scan(path)


def test_import_scan_refuses_missing_file(tmp_path):
    with pytest.raises(ValueError, match="path"):
        shapes.import_scan(tmp_path / "nope.stl")


def test_inside_mask_volume_of_a_sphere():
    sphere = trimesh.creation.icosphere(subdivisions=4, radius=1.0)
    grid = spherefill.Grid.around(sphere.bounds[0], sphere.bounds[1], 0.025)
    count = spherefill.inside_mask(sphere, grid).sum()
    assert count * 0.025**3 == pytest.approx(sphere.volume, rel=0.005)


def test_union_of_two_spheres_against_lens_formula():
    # Union volume = 2 spheres - lens (overlap counted once); the inertia is
    # checked against an independent Monte Carlo estimate.
    r, d = 1.0, 1.2
    lens = np.pi * (4 * r + d) * (2 * r - d) ** 2 / 12
    exact = 2 * 4 / 3 * np.pi * r**3 - lens
    props = spherefill.union_mass_properties(np.array([[-d / 2, 0, 0], [d / 2, 0, 0]]),
                                              np.array([r, r]), pitch_m=0.02)
    assert props.volume_m3 == pytest.approx(exact, rel=0.003)
    np.testing.assert_allclose(props.centre_m, 0.0, atol=1e-9)
    single = spherefill.union_mass_properties(np.zeros((1, 3)), np.array([r]), pitch_m=0.02)
    assert single.principal_m5 == pytest.approx([8 / 15 * np.pi * r**5] * 3, rel=0.003)
    rng = np.random.default_rng(1)
    p = rng.uniform([-d / 2 - r, -r, -r], [d / 2 + r, r, r], size=(400_000, 3))
    inside = (np.linalg.norm(p - [-d / 2, 0, 0], axis=1) < r) | (np.linalg.norm(p - [d / 2, 0, 0], axis=1) < r)
    box = (d + 2 * r) * 4 * r**2
    q = p[inside]
    mc = box / len(p) * np.array([(q[:, 1]**2 + q[:, 2]**2).sum(), (q[:, 0]**2 + q[:, 2]**2).sum()])
    np.testing.assert_allclose([props.inertia_m5[0, 0], props.inertia_m5[1, 1]], mc, rtol=0.01)


def test_fill_of_a_sphere_is_one_sphere():
    sphere = trimesh.creation.icosphere(subdivisions=4, radius=0.5)
    pitch = 1.0 / spherefill.FILL_RESOLUTION  # the icosphere's d_eq is ~1
    raw = spherefill.fill(sphere, 5, match_volume=False)
    assert raw.radii_m[0] == pytest.approx(0.5, abs=2 * pitch)
    np.testing.assert_allclose(raw.centres_m[0], 0.0, atol=pitch)
    assert raw.radii_m[1:].max(initial=0) < 0.1  # anything after the first is a sliver
    f = spherefill.fill(sphere, 1)
    assert abs(f.volume_error) < 0.005 and f.surface_max_dev_m < 1.5 * pitch
    assert f.moment_error == pytest.approx(np.zeros(3), abs=0.01)


def test_stone_fill_meets_targets(stone_fill):
    f = stone_fill
    assert f.n_spheres == 20 and f.overlapping
    assert abs(f.volume_error) <= 0.03
    assert np.all(np.abs(f.moment_error) <= 0.10)
    assert f.radius_scale > 1.0  # inscribed spheres alone are too small
    assert f.surface_mean_dev_m < 0.05 and f.surface_max_dev_m < 0.2  # in units of d_eq
    # independent check of the report: re-integrate the union on another grid
    again = spherefill.union_mass_properties(f.centres_m, f.radii_m, pitch_m=1 / 70)
    assert again.volume_m3 == pytest.approx(f.volume_m3, rel=0.005)


def test_committed_library_is_the_fill_of_the_committed_stone(stone_fill):
    path = multisphere.CLUMPS_DIR / f"{shapes.template_name(1)}_n{multisphere.LIBRARY_SPHERES}.txt"
    centres, radii = multisphere.read_template(path)
    # the fill is an optimisation whose last digits follow the NumPy/SciPy build (numpy 2.4 moved
    # them by 1e-5); 1e-4 d_eq (1 um on a 10 mm stone) is still 100x finer than the fill's voxel
    tol = 1e-4
    assert tol < 0.01 / spherefill.FILL_RESOLUTION
    np.testing.assert_allclose(centres, stone_fill.centres_m, atol=tol)
    np.testing.assert_allclose(radii, stone_fill.radii_m, atol=tol)
    assert "volume error" in path.read_text()


def test_disjoint_fill_has_no_overlaps_and_stays_inside(templates):
    mesh = templates[4]
    f = spherefill.fill(mesh, 30, overlapping=False)
    gap = squareform(pdist(f.centres_m)) - (f.radii_m[:, None] + f.radii_m[None, :])
    np.fill_diagonal(gap, np.inf)
    assert gap.min() >= -1e-9
    # convex stone: sphere inside iff its centre is at least r from every face plane
    planes = mesh.facets_normal if len(mesh.facets) else mesh.face_normals
    origins = np.array([mesh.vertices[mesh.faces[f[0]][0]] for f in mesh.facets])
    depth = ((origins[None] - f.centres_m[:, None]) * planes[None]).sum(-1).min(axis=1)
    assert np.all(depth >= f.radii_m - 1.5 / spherefill.FILL_RESOLUTION)
    assert f.volume_error < 0 and f.density_factor == pytest.approx(1 / (1 + f.volume_error))
    assert f.radius_scale == 1.0


def test_lumpy_soil_clumps():
    lumps = lumpysoil.lumpy_soil_clumps()
    assert [c.n_spheres for c in lumps] == [2, 3, 4]
    for c in lumps:
        props = spherefill.union_mass_properties(c.centres_m, c.radii_m, pitch_m=0.01)
        assert props.volume_m3 == pytest.approx(np.pi / 6, rel=0.01)
        np.testing.assert_allclose(props.centre_m, 0.0, atol=0.01)
        assert spherefill.overlap_factor(c) < 1.0  # the spheres do overlap


@pytest.mark.parametrize("budget", [0, -3, 1001, 2.5, True, "20"])
def test_fill_rejects_bad_budget(templates, budget):
    with pytest.raises(ValueError, match=r"n_spheres.*1\.\.1000"):
        spherefill.fill(templates[0], budget)


def test_fill_rejects_open_mesh():
    sphere = trimesh.creation.icosphere()
    open_mesh = trimesh.Trimesh(sphere.vertices, sphere.faces[:-10], process=False)
    with pytest.raises(ValueError, match="watertight"):
        spherefill.fill(open_mesh, 10)


def test_template_file_round_trip_and_scaling(tmp_path, stone_fill):
    path = multisphere.write_template(stone_fill, tmp_path / "t.txt")
    lines = [ln for ln in path.read_text().splitlines() if not ln.startswith("#")]
    assert len(lines) == stone_fill.n_spheres and all(len(ln.split()) == 4 for ln in lines)
    centres, radii = multisphere.read_template(path)
    np.testing.assert_allclose(radii, stone_fill.radii_m, rtol=1e-8)
    big = stone_fill.scaled(0.01)
    assert big.volume_m3 == pytest.approx(stone_fill.volume_m3 * 1e-6)
    np.testing.assert_allclose(big.principal_m5, stone_fill.principal_m5 * 1e-10)
    assert big.volume_error == stone_fill.volume_error


def test_class_params_numbering():
    lumps = lumpysoil.lumpy_soil_clumps()
    params = multisphere.class_params(lumps, ["a", "b", "c"], [0.003, 0.004, 0.005], first_ms_type=11)
    assert [t["ms_type"] for t in params["templates"]] == [11, 12, 13]
    assert params["bounding_radii_m"][2] == pytest.approx(spherefill.bounding_radius(lumps[2]) * 0.005)
    assert params["volumes_m3"][1] == pytest.approx(np.pi / 6 * 0.004**3, rel=0.01)  # unit clumps
    with pytest.raises(ValueError, match="first_ms_type"):
        multisphere.class_params(lumps, ["a", "b", "c"], [1, 1, 1], first_ms_type=0)


def test_render_templates_png(tmp_path, templates, stone_fill):
    out = shapes.render_templates(tmp_path / "stones.png", meshes=templates[:2],
                                  fills=[stone_fill, stone_fill], columns=2, tile_px=200)
    img = np.asarray(Image.open(out).convert("RGB")).astype(int)
    assert img.shape == (200, 800, 3)
    # each tile (stone | fill) has drawn, non-white pixels in both halves
    for x0 in (0, 200, 400, 600):
        assert (img[:, x0:x0 + 200].sum(axis=2) < 600).mean() > 0.02


def test_fill_errors_do_not_depend_on_pose_or_unit(templates, stone_fill):
    # the same stone in mm, rotated and moved: same relative errors
    mesh = templates[1].copy()
    mesh.apply_scale(12.0)
    mesh.apply_transform(trimesh.transformations.rotation_matrix(0.7, [1.0, 2.0, 3.0]))
    mesh.apply_translation([5.0, -3.0, 2.0])
    f = spherefill.fill(mesh, 20)
    assert abs(f.volume_error) <= 0.01
    np.testing.assert_allclose(f.moment_error, stone_fill.moment_error, atol=0.02)
    assert f.surface_mean_dev_m / 12.0 == pytest.approx(stone_fill.surface_mean_dev_m, rel=0.2)
