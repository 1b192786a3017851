"""Every dumped cycle of a real run as a ParaView time series, read back with VTK's own readers."""
from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest
import pyvista as pv                      # VTK's own .pvd/.vtu readers (the [viz] extra the tests install)

from post import paraview
from post.readers import read_mesh
from srmgen.runfolder import MESHES_DIR, RunFolder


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
