"""Stones as multisphere clumps in the triaxial cell, on two ranks (the real_shape effect), with the
lumpy soil as clumps of 2-4 spheres too (``lumpy_soil = 1``; tests/test_lumpy_soil.py)."""
import json
import tomllib

import numpy as np
import pytest
import tomli_w

from post.readers import last_snapshot
from post.report import write_report
from post.rundir import read_cycle, solid_volume, write_metrics
from srmgen import liggghts
from srmgen.run import run
from srmgen.runfolder import RunFolder, volume_factors

pytestmark = pytest.mark.liggghts      # every test here runs the LIGGGHTS binary


def test_stone_bearing_smoke_case_runs_rigid_and_on_target(repo, tmp_path):
    case = tomllib.loads((repo / "decks" / "smoke.toml").read_text())
    case.update(name="smoke_shape", cycles=1, effects=["real_shape"],
                effect_parameters={"real_shape": {"lumpy_soil": 1}})
    case["material"]["gradation"] = str(repo / "decks" / "gradation_jinan.toml")
    path = tmp_path / "smoke_shape.toml"
    path.write_text(tomli_w.dumps(case))
    folder = run(path, np=2, runs_root=tmp_path / "runs", show_progress=False, timeout_s=1500)
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["status"] == "complete", summary["failure"]      # includes: no atom lost
    assert abs(summary["achieved_porosity"] - case["material"]["n0"]) <= 0.02
    assert abs(summary["achieved_rock_content"] - case["material"]["rock_content_percent"]) <= 2.0
    manifest = json.loads((folder / "manifest.json").read_text())
    stone_types = [t["atom_type"] for t in manifest["atom_types"] if t["kind"] == "multisphere" and t["phase"] == "stone"]
    assert stone_types, "no clump class in the deck"
    lumpy = [k for k, c in enumerate(manifest["design"]["classes"]) if c["kind"] == "lumpy"]
    assert lumpy and all(manifest["atom_types"][k]["kind"] == "multisphere" for k in lumpy)
    # every clump rigid: its 20 spheres (inserted with consecutive ids) keep their distances
    before, after = (last_snapshot(folder / "dumps" / f"particles_c{k}.txt").data for k in (0, 1))
    spheres = before[before["type"].isin(stone_types)].sort_values("id")
    moved = after.set_index("id").loc[spheres["id"]]
    body = (spheres["id"].to_numpy() - spheres["id"].min()) // 20
    assert np.bincount(body).min() == np.bincount(body).max() == 20
    xyz0 = spheres[["x", "y", "z"]].to_numpy().reshape(-1, 20, 3)
    xyz1 = moved[["x", "y", "z"]].to_numpy().reshape(-1, 20, 3)
    d0 = np.linalg.norm(xyz0[:, :, None] - xyz0[:, None], axis=-1)
    d1 = np.linalg.norm(xyz1[:, :, None] - xyz1[:, None], axis=-1)
    # dump custom prints 6 significant digits: the largest rounding a distance can carry
    largest = np.abs(np.concatenate([xyz0, xyz1])).max()
    resolution_m = 2 * np.sqrt(3) * 0.5 * 10.0 ** (np.floor(np.log10(largest)) - 5)
    assert np.abs(d1 - d0).max() <= resolution_m
    # a deformable body would change by its contact overlaps (percents of a radius), far above that
    assert resolution_m < 0.01 * spheres["radius"].min()
    # and the bodies did move: the check is not on a frozen packing
    assert np.abs(xyz1 - xyz0).max() > 1e-6
    # each lumpy-soil clump is 2, 3 or 4 spheres: its class's atoms lie between those bounds
    for k in lumpy:
        atoms = int((before["type"] == manifest["atom_types"][k]["atom_type"]).sum())
        count = manifest["design"]["classes"][k]["count"]
        assert 2 * count <= atoms <= 4 * count
    # its restarts are readable, so a killed clump run resumes (the read probe once took the
    # multisphere data's complaint at exit, and the crash after it, for a bad file)
    assert all(liggghts.restart_readable(path) for path in (folder / "restart").glob("cycle_*.restart"))
    write_metrics(folder)
    # the dumps' solid counts a clump's overlapping spheres by their union, as the deck's porosity
    # does: with the contact lenses and wall caps put back, the two are the same number; without
    # the union factor the solid was overstated by the clumps' own overlaps (0.05 in porosity here)
    prepared = json.loads((folder / "metrics.json").read_text())["cycles"][0]
    state = read_cycle(0, RunFolder.open(folder).dumps[0])
    unions, lenses_and_caps = solid_volume(state, volume_factors(manifest["atom_types"]))
    sums, _ = solid_volume(state)
    volume = prepared["volume_history_m3"]
    assert 1 - (unions + lenses_and_caps) / volume == pytest.approx(prepared["porosity_history"], abs=1e-6)
    assert prepared["porosity"] == pytest.approx(1 - unions / prepared["volume_m3"], rel=1e-12)
    assert (sums - unions) / volume > 0.01
    page = write_report(folder).read_text()
    assert "clumps of 20 spheres" in page and "clumps of 3 spheres" in page     # what each class is modelled as
