"""Exit statuses scripts can use: 0 yes, 1 "ran, but the answer is no", 2 bad input (README, "Exit status")."""
from __future__ import annotations

import json
import subprocess
import sys

import pandas as pd
import pytest

from conftest import REPO
from post.rundir import compute

REFERENCE = REPO / "runs" / "reference"
#: the loading and material of decks/smoke.toml, as the measured series must state them to pair with its run
SMOKE = {"unit": "fraction", "frequency_hz": 10.0, "sigma3_kpa": 200.0, "sigma1_min_kpa": 200.0,
         "sigma1_max_kpa": 320.0, "rock_content_percent": 30.0, "n0": 0.40}


def _srmgen(args, cwd) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "srmgen.cli", *args], capture_output=True, text=True, cwd=cwd)


def _measured(path, run_dir, factor: float):
    """The run's own resilient strain of cycles 1 and 2, times ``factor``, as a measured series."""
    cycles = compute(run_dir)["cycles"]
    rows = [{"series_id": "S", "quantity": "resilient_axial_strain", "cycle": c["cycle"],
             "value": factor * c["resilient_axial_strain"], **SMOKE} for c in cycles if c["cycle"] > 0]
    pd.DataFrame(rows).to_csv(path, index=False)
    return path


@pytest.mark.liggghts          # compare wants a complete run with its contact dumps: the suite's smoke run
@pytest.mark.parametrize("factor, status", [(1.0, 0), (3.0, 1)])
def test_compare_exits_1_when_a_verdict_fails(tmp_path, smoke_run, factor, status):
    csv = _measured(tmp_path / "m.csv", smoke_run, factor)
    result = _srmgen(["compare", str(csv), str(smoke_run), "--out", "plots", "--json"], tmp_path)
    assert result.returncode == status, result.stderr
    verdicts = {row["passed"] for row in json.loads(result.stdout)["series"] if row["phase"] == "all"}
    assert verdicts == {status == 0}


def test_diff_exits_1_when_outputs_differ(tmp_path):
    same = _srmgen(["diff", str(REFERENCE / "smoke"), str(REFERENCE / "smoke")], tmp_path)
    assert same.returncode == 0, same.stderr
    assert "outputs (summary, metrics): identical" in same.stdout
    other = _srmgen(["diff", str(REFERENCE / "smoke"), str(REFERENCE / "diagnose_smoke"), "--json"], tmp_path)
    assert other.returncode == 1, other.stderr
    assert json.loads(other.stdout)["outputs"]
    missing = _srmgen(["diff", str(REFERENCE / "smoke"), "nowhere"], tmp_path)
    assert missing.returncode == 2
