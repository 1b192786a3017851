"""A packing pressed between two STL platens by LIGGGHTS: wall contacts,
mesh dumps, log blocks and the Love-Weber stress against the platen force."""
from __future__ import annotations

import numpy as np
import pytest

from post.macro import box_porosity, love_weber_stress
from post.metrics import snapshot_metrics
from post.readers import contact_table, iter_snapshots, last_snapshot, read_log, read_mesh

pytestmark = pytest.mark.liggghts      # every test here runs the LIGGGHTS binary

WIDTH, HEIGHT = 0.03, 0.05
SPEED, PRESS_STEPS, RELAX_STEPS, DT = 0.5, 5000, 5000, 1e-5
TOP_Z = HEIGHT - SPEED * PRESS_STEPS * DT


@pytest.fixture(scope="module")
def platens(tmp_path_factory, run_deck, write_plate):
    work = tmp_path_factory.mktemp("platens")
    write_plate(work / "top.stl", HEIGHT, -0.0005, WIDTH + 0.0005, normal_up=False)
    write_plate(work / "bottom.stl", 0.0, -0.0005, WIDTH + 0.0005, normal_up=True)
    run_deck("post_platens.in.j2", work, box=[-0.001, WIDTH + 0.001, -0.001, WIDTH + 0.001, -0.001, HEIGHT + 0.001],
             width=WIDTH, height=HEIGHT, top_stl="top.stl", bottom_stl="bottom.stl", speed=SPEED,
             press_steps=PRESS_STEPS, relax_steps=RELAX_STEPS, thermo_every=500)
    return work


def test_log_blocks(platens):
    blocks = read_log(platens / "log.liggghts")
    assert len(blocks) == 4  # run 1, press, relax, run 0
    assert list(blocks[1].columns) == ["Step", "Atoms", "KinEng", "top[1]", "top[2]", "top[3]", "bot[3]"]
    assert blocks[1]["Step"].iloc[0] == 1 and blocks[1]["Step"].iloc[-1] == 1 + PRESS_STEPS
    assert blocks[2]["Step"].iloc[-1] == 1 + PRESS_STEPS + RELAX_STEPS
    # The INFO lines of the insertion are skipped, the rows are kept.
    assert blocks[0]["Step"].tolist() == [0, 1]
    relaxed = blocks[2].iloc[-1]
    assert relaxed["top[3]"] > 1.0 and relaxed["top[3]"] == pytest.approx(-relaxed["bot[3]"], rel=1e-3)


def test_wall_contacts_columns(platens):
    walls = contact_table(last_snapshot(platens / "walls.dump"), wall=True)
    particles = last_snapshot(platens / "particles.dump").data.set_index("id")
    assert set(walls["mesh_id"]) == {0, 1}
    # Contact points lie on the platens, centres are the particles', overlap = r - gap.
    top = walls["mesh_id"] == 0
    np.testing.assert_allclose(walls.loc[top, "cpz"], TOP_Z, atol=1e-9)
    np.testing.assert_allclose(walls.loc[~top, "cpz"], 0.0, atol=1e-9)
    centres = particles.loc[walls["particle_id"], ["x", "y", "z"]].to_numpy()
    np.testing.assert_allclose(walls[["x", "y", "z"]].to_numpy(), centres)
    gap = np.abs(walls["z"] - walls["cpz"]).to_numpy()
    # %g keeps 6 digits: centres are good to ~5e-8 m.
    np.testing.assert_allclose(walls["delta"], particles.loc[walls["particle_id"], "radius"].to_numpy() - gap,
                               atol=1e-7)
    # Platens push particles inwards.
    assert (walls.loc[top, "fz"] < 0).all() and (walls.loc[~top, "fz"] > 0).all()


def test_love_weber_matches_platen_force(platens):
    """sigma_zz from the contact dump equals the LIGGGHTS platen force / area."""
    pairs = contact_table(last_snapshot(platens / "pairs.dump"))
    walls = contact_table(last_snapshot(platens / "walls.dump"), wall=True)
    platen_force = read_log(platens / "log.liggghts")[2]["top[3]"].iloc[-1]
    area = WIDTH * WIDTH
    sigma = love_weber_stress(pairs, area * TOP_Z, walls)
    assert sigma[2, 2] == pytest.approx(platen_force / area, rel=0.05)
    np.testing.assert_allclose(sigma, sigma.T, atol=0.02 * sigma[2, 2])
    # The side walls confine: horizontal stresses are compressive but smaller.
    assert 0 < sigma[0, 0] < sigma[2, 2] and 0 < sigma[1, 1] < sigma[2, 2]


def test_mesh_dumps(platens):
    stl = read_mesh(platens / f"platens{1 + PRESS_STEPS + RELAX_STEPS}.stl")
    vtk = read_mesh(platens / f"platens{1 + PRESS_STEPS + RELAX_STEPS}.vtk")
    for mesh in (stl, vtk):
        assert mesh.triangles.shape == (4, 3)
        assert sorted(set(np.round(mesh.points[:, 2], 9))) == [0.0, pytest.approx(TOP_Z)]
        assert mesh.areas.sum() == pytest.approx(2 * (WIDTH + 0.001) ** 2)
    np.testing.assert_allclose(vtk.cell_data["area"], vtk.areas)
    assert sorted(vtk.cell_data["meshid"]) == [0, 0, 1, 1]
    assert (vtk.cell_data["normal_stress_average"] > 0).all()


def test_history_snapshots_and_metrics(platens):
    history = list(iter_snapshots(platens / "history.dump"))
    # dump custom writes on multiples of its interval only.
    assert [s.timestep for s in history] == [6250, 7500, 8750, 10000]
    assert all(len(s.data) == len(history[0].data) for s in history)
    box = [0, WIDTH, 0, WIDTH, 0, TOP_Z]
    m = snapshot_metrics(platens / "particles.dump", platens / "pairs.dump", box=box)
    particles = last_snapshot(platens / "particles.dump").data
    pairs = contact_table(last_snapshot(platens / "pairs.dump"))
    assert m["porosity"] == pytest.approx(box_porosity(particles, box, pairs))
    assert 0.3 < m["porosity"] < 0.5
    assert 3.5 < m["coordination_number"] < 7
    assert m["mechanical_coordination_number"] >= m["coordination_number"] - 0.5
    assert np.trace(m["fabric"]) == pytest.approx(1)
    assert np.trace(m["force_fabric"]) == pytest.approx(1)
    # Uniaxial pressing loads the vertical direction most.
    assert m["vertical_force_share"] > 1 / 3
    # Contacts from another timestep than the particles are refused.
    with pytest.raises(ValueError, match="last snapshots differ"):
        snapshot_metrics(platens / "history.dump", platens / "pairs.dump", box=box)
