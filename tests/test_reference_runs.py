"""Committed reference run folders: their decks regenerate byte for byte, and a rerun reproduces them."""
import json
from pathlib import Path

import pytest

from post.rundir import compute
from srmgen.generate import generate
from srmgen.runfolder import ORIGINAL_SPEC, RESOLVED_SPEC
from srmgen.run import run

REFERENCE = Path(__file__).resolve().parent.parent / "runs" / "reference"
FOLDERS = sorted(p for p in REFERENCE.iterdir() if (p / "manifest.json").is_file())
TOLERANCES = {"porosity": 0.005, "coordination_number": 0.2, "vertical_force_share": 0.02,
              "plastic_axial_strain": 1e-4}


def test_there_are_reference_runs():
    assert FOLDERS


@pytest.mark.parametrize("folder", FOLDERS, ids=lambda p: p.name)
def test_reference_deck_regenerates_byte_identical(folder, tmp_path):
    expected = json.loads((folder / "manifest.json").read_text())["input_hashes"]
    again = generate(folder / RESOLVED_SPEC, out=tmp_path / "again")
    got = json.loads((again / "manifest.json").read_text())["input_hashes"]
    deck_files = sorted(set(expected) - {ORIGINAL_SPEC})
    assert len(deck_files) >= 3
    assert {k: got[k] for k in deck_files} == {k: expected[k] for k in deck_files}


def assert_reproduces(reference: Path, rerun: Path) -> None:
    ref_manifest = json.loads((reference / "manifest.json").read_text())
    run_manifest = json.loads((rerun / "manifest.json").read_text())
    assert run_manifest["input_hashes"]["in.triaxial"] == ref_manifest["input_hashes"]["in.triaxial"]
    expected = json.loads((reference / "metrics.json").read_text())["cycles"][-1]
    got = compute(rerun)["cycles"][-1]
    assert got["cycle"] == expected["cycle"]
    for key, tolerance in TOLERANCES.items():
        assert abs(got[key] - expected[key]) <= tolerance, key
    assert got["resilient_axial_strain"] == pytest.approx(expected["resilient_axial_strain"], rel=0.05)


@pytest.mark.liggghts
def test_a_rerun_reproduces_the_smoke_reference(smoke_run):
    assert_reproduces(REFERENCE / "smoke", smoke_run)


@pytest.mark.liggghts
@pytest.mark.parametrize("folder", [p for p in FOLDERS if p.name != "smoke"], ids=lambda p: p.name)
def test_a_rerun_reproduces_the_reference(folder, tmp_path):
    """The other references rerun here, on the ranks they were made with."""
    ranks = json.loads((folder / "manifest.json").read_text())["mpi_ranks"]
    again = run(generate(folder / RESOLVED_SPEC, out=tmp_path / "again"), np=ranks, show_progress=False,
                timeout_s=900)
    assert json.loads((again / "summary.json").read_text())["status"] == "complete"
    assert_reproduces(folder, again)
