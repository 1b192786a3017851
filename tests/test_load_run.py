"""``srmgen.load_run`` on the suite's real smoke run: metrics from metrics.json, history, per-cycle tables."""
from __future__ import annotations

import json
import shutil

import pytest

import srmgen
from post.pictures import post_process
from srmgen import runfolder
from srmgen.errors import InputError

pytestmark = pytest.mark.liggghts      # the smoke run is a real LIGGGHTS run


@pytest.fixture(scope="module")
def posted(smoke_run):
    if not (smoke_run / "metrics.json").is_file():
        post_process(smoke_run)
    return smoke_run


def test_tables_of_a_real_run(posted):
    run = srmgen.load_run(posted)
    written = json.loads((posted / "metrics.json").read_text())
    assert run.name == "smoke" and run.status == "complete"
    assert list(run.metrics.index) == [row["cycle"] for row in written["cycles"]] == [0, 1, 2]
    assert run.metrics.loc[2, "porosity"] == written["cycles"][2]["porosity"]
    assert run.final == written["final"]
    history = runfolder.read_history(posted / "history.txt")
    assert run.history.equals(history) and len(history) > 10
    assert run.cycles == [0, 1, 2]
    particles = run.particles(2)
    assert len(particles) == run.summary["particles"] == run.metrics.loc[2, "particles"]
    assert {"id", "x", "y", "z", "radius", "phase"} <= set(particles.columns)
    assert particles["phase"].notna().all() and set(particles["phase"]) <= set(run.phases.values())
    contacts = run.contacts(2)
    assert {"id1", "id2", "fx", "delta"} <= set(contacts.columns)
    assert len(contacts) == run.metrics.loc[2, "contacts"]
    walls = run.walls(2)
    assert {"mesh_id", "particle_id", "fx"} <= set(walls.columns)
    assert len(walls) == run.metrics.loc[2, "wall_contacts"]
    with pytest.raises(InputError, match="cycle: 7 has no dumps"):
        run.particles(7)


def test_metrics_are_read_not_recomputed(posted, tmp_path):
    copy = shutil.copytree(posted, tmp_path / "copy")
    metrics = json.loads((copy / "metrics.json").read_text())
    metrics["cycles"][1]["porosity"] = 0.123
    (copy / "metrics.json").write_text(json.dumps(metrics))
    assert srmgen.load_run(copy).metrics.loc[1, "porosity"] == 0.123
    (copy / "metrics.json").unlink()
    with pytest.raises(InputError, match="srmgen post"):
        srmgen.load_run(copy)
