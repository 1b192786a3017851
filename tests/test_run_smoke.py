"""The smoke case end to end on the real binary: generate, run on 2 ranks, assess."""
import json
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from srmgen import runfolder
from srmgen.errors import InputError
from srmgen.generate import generate
from srmgen.runfolder import RESOLVED_SPEC
from srmgen.run import run

pytestmark = pytest.mark.liggghts      # every test here runs the LIGGGHTS binary

SUMMARY_KEYS = {"status", "particles", "achieved_porosity", "achieved_rock_content", "timestep_s",
                "sigma3_error_max", "axial_amplitude_error_max", "cycles_done", "wall_time_s",
                "particle_steps_per_s"}
DECK_FILES = ("in.triaxial", "meshes")


def deck_bytes(folder: Path) -> dict[str, bytes]:
    files = [folder / "in.triaxial", *sorted((folder / "meshes").glob("*.stl"))]
    return {str(p.relative_to(folder)): p.read_bytes() for p in files}


def test_smoke_run_is_complete_and_on_target(smoke_run, repo):
    summary = json.loads((smoke_run / "summary.json").read_text())
    assert SUMMARY_KEYS <= set(summary)
    assert summary["status"] == "complete", summary["failure"]
    spec = tomllib.loads((repo / "decks" / "smoke.toml").read_text())
    assert abs(summary["achieved_porosity"] - spec["material"]["n0"]) <= 0.02
    assert abs(summary["achieved_rock_content"] - spec["material"]["rock_content_percent"]) <= 2.0
    assert summary["sigma3_error_max"] < 0.05
    assert summary["axial_amplitude_error_max"] < 0.05
    assert summary["cycles_done"] == spec["cycles"]
    assert 300 <= summary["particles"] <= 600
    assert summary["timestep_s"] > 0 and summary["particle_steps_per_s"] > 0
    assert runfolder.status(smoke_run)["status"] == "complete"


def test_manifest_records_what_a_rerun_needs(smoke_run):
    manifest = json.loads((smoke_run / "manifest.json").read_text())
    assert manifest["mpi_ranks"] == 2
    assert "3.8.0" in manifest["liggghts_version"]
    assert manifest["seeds"]["case"] == tomllib.loads((smoke_run / RESOLVED_SPEC).read_text())["seed"]
    for name, digest in manifest["input_hashes"].items():
        assert runfolder.sha256(smoke_run / name) == digest, name
    assert "in.triaxial" in manifest["input_hashes"]


def test_regenerating_the_deck_is_byte_identical(smoke_run, tmp_path, repo):
    again = generate(smoke_run / RESOLVED_SPEC, out=tmp_path / "again")
    assert deck_bytes(again) == deck_bytes(smoke_run)
    twice = generate(repo / "decks" / "smoke.toml", out=tmp_path / "twice")
    assert deck_bytes(twice) == deck_bytes(smoke_run)


def test_a_run_folder_is_never_overwritten(smoke_run):
    before = (smoke_run / "summary.json").read_bytes()
    with pytest.raises(InputError, match="never overwritten"):
        run(smoke_run)
    with pytest.raises(InputError, match="never overwritten"):
        generate(smoke_run / RESOLVED_SPEC, out=smoke_run)
    assert (smoke_run / "summary.json").read_bytes() == before


def test_metrics_cli_on_the_last_dump(smoke_run):
    dumps = smoke_run / "dumps"
    last = max(int(p.stem.split("_c")[1]) for p in dumps.glob("particles_c*.txt") if "_f" not in p.stem)
    particles, contacts = dumps / f"particles_c{last}.txt", dumps / f"contacts_c{last}.txt"
    out = subprocess.run([sys.executable, "-m", "srmgen.cli", "metrics", "--dump", str(particles),
                          "--contacts", str(contacts), "--json"], capture_output=True, text=True, check=True)
    data = json.loads(out.stdout)
    assert {"porosity", "coordination_number", "fabric", "vertical_force_share"} <= set(data)
    # independent count: the dump's own NUMBER OF ATOMS / ENTRIES headers
    def count(path):
        lines = path.read_text().splitlines()
        return int(lines[lines.index(next(l for l in lines if l.startswith("ITEM: NUMBER"))) + 1])
    assert data["coordination_number"] == pytest.approx(2 * count(contacts) / count(particles))
    trace = sum(data["fabric"][i][i] for i in range(3))
    assert trace == pytest.approx(1.0)
    assert 0 < data["vertical_force_share"] < 1
