"""Every dumped cycle of a real run as a ParaView time series, read back with VTK's own readers."""
from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest
import pyvista as pv                      # VTK's own .pvd/.vtu readers (the [viz] extra the tests install)

from post import paraview
from post.readers import read_mesh
from post.rundir import history_at
from srmgen.runfolder import MESHES_DIR, RunFolder, mesh_step


@pytest.fixture(scope="module", params=["smoke_run", "gapped_run"])
def series(request, tmp_path_factory):
    run = RunFolder.open(request.getfixturevalue(request.param))
    out = tmp_path_factory.mktemp(f"paraview-{request.param}")
    return run, out, paraview.write_series(run, out)


@pytest.mark.liggghts
def test_each_collection_holds_every_dumped_cycle_at_its_physical_time(series):
    run, out, files = series
    dumped = sorted(run.dumps)
    dt = float(run.manifest["timestep"]["dt_s"])
    for kind in ("particles", "contacts", "walls"):
        reader = pv.get_reader(str(out / f"{kind}.pvd"))
        # the dumps are written at the end of each cycle: the load clock there is K / f
        np.testing.assert_allclose(reader.time_values, np.array(dumped) / run.spec.loading.frequency_hz,
                                   atol=3 * dt)
        files_named = [d.get("file") for d in ET.parse(out / f"{kind}.pvd").getroot().iter("DataSet")]
        assert files_named == [f"{kind}_c{k}.vtu" for k in dumped]
    assert len(files) == 3 + 3 * len(dumped)


@pytest.mark.liggghts
def test_walls_carry_their_panel_and_the_stress_the_servo_holds(series):
    run, out, _ = series
    walls = paraview.walls_of(run)
    triangles = {name: len(read_mesh(run.path / MESHES_DIR / f"{name}.stl").triangles) for name in walls.names}
    reader = pv.get_reader(str(out / "walls.pvd"))
    sigma3 = 1e3 * run.spec.loading.sigma3_kpa
    for time in reader.time_values:
        reader.set_active_time_value(time)
        mesh = reader.read()[0]
        panel, stress = mesh.cell_data["panel"], mesh.cell_data["normal_stress_pa"]
        # each wall of the dump is recognised whole: as many triangles as its generated STL
        assert {walls.names[k]: int((panel == k).sum()) for k in range(len(walls.names))} == triangles
        lateral = stress[panel >= 2]
        assert len(lateral) and np.all(np.abs(lateral - sigma3) < 0.25 * sigma3)
        top = stress[panel == 1]
        assert np.all((top > 0.5 * sigma3) & (top < 1.5 * 1e3 * run.spec.loading.sigma1_max_kpa))


@pytest.mark.liggghts
def test_liggghts_wall_stress_integrates_to_the_force_the_history_records(series):
    """LIGGGHTS' per-triangle contact stress (dump mesh/vtk) times area, projected on each wall's servo
    axis, is the force the deck's history records on that wall at the dump's step: so every triangle
    is on its own wall (the geometric assignment of the STL dump gave seam triangles to the neighbour
    panel, moving the panels' sums by 2-22 % on the smoke case)."""
    run, out, _ = series
    walls = paraview.walls_of(run)
    reader = pv.get_reader(str(out / "walls.pvd"))
    for time, cycle in zip(reader.time_values, sorted(run.dumps)):
        reader.set_active_time_value(time)
        mesh = reader.read()[0]
        corners = np.asarray(mesh.points)[np.asarray(mesh.cell_connectivity).reshape(-1, 3)]
        normal = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
        normal /= np.linalg.norm(normal, axis=1)[:, None]
        force = (mesh.cell_data["contact_normal_stress_pa"] * mesh.cell_data["area_m2"])[:, None] * normal
        columns = ["F_bottom_n", "F_top_n", *(f"F_p{name[-2:]}_n" for name in walls.names[2:])]
        recorded = history_at(run.history, mesh_step(run.dumps[cycle]["mesh"]), columns)
        panel = mesh.cell_data["panel"]
        for k, (name, column) in enumerate(zip(walls.names, columns)):
            azimuth = walls.panel_azimuths_rad[k - 2] if k >= 2 else None
            axis = np.array([0, 0, 1.0] if azimuth is None else [np.cos(azimuth), np.sin(azimuth), 0])
            assert np.abs(force[panel == k] @ axis).sum() == pytest.approx(recorded[column], rel=0.05), name


@pytest.mark.liggghts
def test_particles_are_named_by_phase_with_their_classes_sizes(series):
    run, out, _ = series
    reader = pv.get_reader(str(out / "particles.pvd"))
    reader.set_active_time_value(reader.time_values[0])
    cloud = reader.read()[0]
    phase, radius = cloud.point_data["phase"], cloud.point_data["radius"]
    classes = run.manifest["design"]["classes"]
    expected = {label: sum(c["count"] for c in classes if (c["phase"] == "stone") == (label == "stone")
                           and (c["kind"] == "lumpy") == (label == "lumpy soil"))
                for label in paraview.PHASE_LABELS}
    assert {label: int((phase == k).sum()) for k, label in enumerate(paraview.PHASE_LABELS)} == expected
    assert -1 not in set(phase.tolist())
    # each phase's particles have the diameters of that phase's size classes (to the dump's 6 digits), no other
    for k, label in enumerate(paraview.PHASE_LABELS):
        diameters = np.array([c["diameter_mm"] for c in classes if (c["phase"] == "stone") == (label == "stone")
                              and (c["kind"] == "lumpy") == (label == "lumpy soil")])
        mine = 2e3 * radius[phase == k]
        if len(mine):
            assert np.all(np.abs(mine[:, None] / diameters[None, :] - 1).min(axis=1) < 1e-5)
