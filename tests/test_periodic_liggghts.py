"""The periodic cell on the real binary: a diagnosis-scale run that completes with sigma3 held, its
folder post-processed and reported, and a resume from a cycle restart."""
from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from post.rundir import compute
from srmgen import periodic, runfolder
from srmgen.assess import TOLERANCE
from srmgen.runfolder import read_history
from srmgen.run import resume, run
from support import assert_platen_covers_the_box

CYCLES = 2

pytestmark = pytest.mark.liggghts


def periodic_edit(data: dict) -> None:
    data.update(cycles=CYCLES)


@pytest.fixture(scope="module")
def periodic_run(tmp_path_factory, periodic_run_from_deck) -> Path:
    """decks/diagnose_smoke.toml in the periodic cell, two cycles on one rank."""
    return periodic_run_from_deck(tmp_path_factory.mktemp("periodic"), "diagnose_smoke.toml", "periodic_smoke",
                                  periodic_edit)


def test_periodic_run_completes_with_sigma3_held(periodic_run):
    summary = json.loads((periodic_run / "summary.json").read_text())
    assert summary["status"] == "complete", summary["failure"]
    assert summary["cycles_done"] == CYCLES and summary["errors"] == []
    # the lateral servo holds well inside the runner's 5 % (measured 0.2-0.7 %)
    assert summary["sigma3_error_max"] < 0.4 * TOLERANCE
    assert summary["axial_amplitude_error_max"] < TOLERANCE
    # no panels: the per-panel figure falls back to the specimen's lateral stress
    assert summary["panel_stress_error_max"] == summary["sigma3_error_max"]
    history = read_history(periodic_run / "history.txt")
    loading = history[history["cycle"] >= 1]
    assert set(loading["cycle"]) == set(range(1, CYCLES + 1))
    # the box stays square (one servo for x and y) and its area is the history's
    assert np.allclose(loading["lx_m"], loading["ly_m"], rtol=1e-9)
    assert np.allclose(loading["area_m2"], loading["lx_m"] * loading["ly_m"], rtol=1e-9)
    assert_platen_covers_the_box(loading)
    # axial force balance: the bottom plane carries the top platen's force plus the weight
    weight = 9.81 * 2650 * json.loads((periodic_run / "manifest.json").read_text())["design"]["solid_volume_m3"]
    assert np.median(loading["F_bottom_n"] - loading["F_top_n"]) == pytest.approx(weight, rel=0.5)
    screen = (periodic_run / "screen.txt").read_text()
    assert "SRMGEN refit cycle 0" in screen        # the platen was made to the consolidated box
    for k in range(CYCLES + 1):
        for kind in ("particles", "contacts", "wallcontacts"):
            assert (periodic_run / "dumps" / f"{kind}_c{k}.txt").is_file()
        assert (periodic_run / "restart" / f"cycle_{k}.restart").is_file()


def test_lab_loading_keeps_every_grain_under_the_platen(tmp_path, periodic_run_from_deck):
    """The study's laboratory loading (sigma3 200 kPa, sigma1 200..600 kPa, 10 Hz) at seed 1 of the
    campaign: the box widens by 1.6-1.9 % in every cycle, and a platen made at the cycle end's side
    lost a grain through the seam in cycle 2 (runs/paper, case paper-16)."""
    def lab(data: dict) -> None:
        data.update(cycles=3, seed=1)
        data["loading"] = {"frequency_hz": 10, "confining_kpa": 200, "axial_amplitude_kpa": 200}

    folder = periodic_run_from_deck(tmp_path, "paper_scaled.toml", "lab_seam", lab)
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["status"] == "complete", summary["failure"]
    history = read_history(folder / "history.txt")
    loading = history[history["cycle"] >= 1]
    done = re.search(r"SRMGEN done cycles 3 atoms (\d+) of (\d+)", (folder / "screen.txt").read_text())
    assert done and done[1] == done[2]
    assert (loading["atoms"] == int(done[2])).all()
    swing = loading.groupby("cycle")["lx_m"].agg(lambda side: side.max() / side.min() - 1)
    assert (swing > 0.01).all()                          # the case the fix is for: a wide swing
    assert_platen_covers_the_box(loading)


def test_post_and_report_of_a_periodic_folder(periodic_run, tmp_path):
    metrics = compute(periodic_run)
    rows = metrics["cycles"]
    assert [r["cycle"] for r in rows] == list(range(CYCLES + 1))
    last = rows[-1]
    # the deck's lateral stress (contact virial over the box, scaled to the platen gap) is the
    # Love-Weber stress of the dumped contacts with minimum-image branch vectors
    assert last["lateral_stress_rel_diff"] == pytest.approx(0.0, abs=0.01)
    assert last["resilient_axial_strain"] > 0
    assert abs(last["plastic_axial_strain"]) < 0.01
    assert 0.3 < last["porosity"] < 0.45
    copy = tmp_path / "copy"
    shutil.copytree(periodic_run, copy)
    done = subprocess.run([sys.executable, "-m", "srmgen.cli", "report", str(copy)], capture_output=True,
                          text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert (copy / "report" / "index.html").is_file()
    # particles crossing the periodic sides are unwrapped: no displacement near a box side
    figures = json.loads((copy / "report" / "figures.json").read_text())["figures"]
    caption = next(f["caption"] for f in figures if f["title"].startswith("Displacement, cycles"))
    side = np.sqrt(last["area_m2"])
    assert float(caption.split("max ")[1].split(" mm")[0]) < 0.25 * 1e3 * side


def test_resume_of_a_periodic_run_from_a_cycle_restart(periodic_run, tmp_path):
    folder = tmp_path / "killed"
    shutil.copytree(periodic_run, folder)
    # as if the run had died in the last cycle
    for path in [*(folder / "restart").glob(f"cycle_{CYCLES}.*"), *(folder / "dumps").glob(f"*_c{CYCLES}*")]:
        path.unlink()
    runfolder.set_status(folder, "failed", reason="killed")
    resume(folder, np=1, show_progress=False, timeout_s=600)
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["status"] == "complete", summary["failure"]
    history = read_history(folder / "history.txt")
    assert history["step"].is_unique and history["step"].is_monotonic_increasing
    assert set(history["cycle"]) >= set(range(1, CYCLES + 1))
    screen = (folder / "screen.resume1.txt").read_text()
    assert f"SRMGEN cycle {CYCLES}/{CYCLES}" in screen and f"SRMGEN cycle {CYCLES - 1}/{CYCLES}" not in screen
    assert (folder / "restart" / f"cycle_{CYCLES}.restart").is_file()
    assert summary["sigma3_error_max"] < TOLERANCE


def test_a_periodic_run_loads_the_prepared_specimen_of_another(periodic_run, tmp_path):
    """The ensembles' shared packing in the periodic cell: the loader needs the donor's platen fit
    beside its cycle-0 restart (without it every loader stopped: "Cannot open input script")."""
    folder = run(periodic_run / runfolder.ORIGINAL_SPEC, np=1, out=tmp_path / "loader", show_progress=False,
                 timeout_s=600, packing_from=periodic_run)
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["status"] == "complete", summary["failure"]
    assert json.loads((folder / "manifest.json").read_text())["packing_from"]["run"] == str(periodic_run.resolve())
    assert "SRMGEN prepared" not in (folder / "screen.resume1.txt").read_text()     # loaded, not prepared
    # the same specimen under the same deck: the loading agrees to what chaos lets through
    theirs, ours = (read_history(f / "history.txt").groupby("cycle").last() for f in (periodic_run, folder))
    assert ours.loc[CYCLES, "porosity"] == pytest.approx(theirs.loc[CYCLES, "porosity"], abs=1e-4)


def test_platen_made_anew_after_a_cycle_keeps_the_run_going(tmp_path, monkeypatch, periodic_run_from_deck):
    """With no drift allowed the platen is made anew after cycle 1 as well (a restart within the run)."""
    monkeypatch.setattr(periodic, "REFIT_TOLERANCE", 0.0)
    folder = periodic_run_from_deck(tmp_path, "diagnose_smoke.toml", "refit", periodic_edit)
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["status"] == "complete", summary["failure"]
    screen = (folder / "screen.txt").read_text()
    assert "SRMGEN refit cycle 0" in screen and "SRMGEN refit cycle 1 " in screen
    assert f"SRMGEN refit cycle {CYCLES} " not in screen          # nothing follows the last cycle
    history = read_history(folder / "history.txt")
    assert history["step"].is_unique and history["step"].is_monotonic_increasing
    assert set(history["cycle"]) == set(range(1, CYCLES + 1))        # (no ramp: sigma1_min = sigma3)
    # the learned axial command went through the restart: cycle 2 follows its target
    assert summary["axial_amplitude_error_max"] < TOLERANCE
    lines = [line for line in screen.splitlines() if line.startswith("SRMGEN cycle")]
    assert [line.split()[2] for line in lines] == [f"{k}/{CYCLES}" for k in range(1, CYCLES + 1)]
