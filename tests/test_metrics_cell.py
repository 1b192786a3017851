"""``srmgen metrics`` takes the cell from the run folder a dump is in; --cylinder; an inverted --box is refused.

The dumps are those of the committed smoke run (runs/reference/smoke, real LIGGGHTS output).
"""
from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from conftest import REPO
from post.macro import cylinder_porosity
from srmgen import runfolder

RUN = REPO / "runs" / "reference" / "smoke"
DUMP = RUN / "dumps" / "particles_c2.txt"


def _metrics(args, cwd) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "srmgen.cli", "metrics", *args], capture_output=True, text=True,
                          cwd=cwd)


def _json(args, cwd) -> dict:
    result = _metrics([*args, "--json"], cwd)
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout)


def test_a_run_folders_dump_is_measured_in_the_runs_cell(tmp_path):
    data = _json(["--dump", str(DUMP)], tmp_path)
    assert data["cell_source"] == "run folder" and data["box"] is None
    history = runfolder.read_history(RUN / "history.txt")
    at = history.iloc[(history["step"] - data["timestep"]).abs().argmin()]
    xc, yc, radius, zlo, zhi = data["cylinder"]
    assert (xc, yc) == (0.0, 0.0)
    assert radius == pytest.approx(math.sqrt(at["area_m2"] / math.pi), rel=1e-3)
    assert (zlo, zhi) == pytest.approx((at["z_bottom_m"], at["z_top_m"]), abs=1e-5)
    # the run's own porosity of that cycle (post.rundir, wall caps subtracted), not the domain box's 0.96
    cycle_2 = json.loads((RUN / "metrics.json").read_text())["cycles"][-1]
    assert cycle_2["cycle"] == 2
    assert data["porosity"] == pytest.approx(cycle_2["porosity"], abs=0.005)


def test_a_dump_outside_a_run_folder_keeps_the_dump_box_and_takes_cylinder(tmp_path):
    shutil.copy(DUMP, tmp_path / "loose.txt")
    loose = _json(["--dump", "loose.txt"], tmp_path)
    assert loose["cell_source"] == "dump box" and loose["cylinder"] is None
    assert loose["box"] == [-0.0475, 0.0475, -0.0475, 0.0475, -0.04, 0.275758]
    assert loose["porosity"] > 0.9
    in_run = _json(["--dump", str(DUMP)], tmp_path)
    given = _json(["--dump", "loose.txt", "--cylinder", *map(repr, in_run["cylinder"])], tmp_path)
    assert given["cell_source"] == "--cylinder"
    assert given["porosity"] == pytest.approx(in_run["porosity"], rel=1e-12)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["loose.txt"]


def test_cylinder_porosity_of_one_sphere_by_hand():
    sphere = pd.DataFrame({"id": [1], "x": [0.1], "y": [-0.2], "z": [0.5], "radius": [0.05]})
    expected = 1 - (4 / 3 * np.pi * 0.05 ** 3) / (np.pi * 0.3 ** 2 * 1.0)
    assert cylinder_porosity(sphere, (0.0, 0.0), 0.3, 0.0, 1.0) == pytest.approx(expected, rel=1e-12)
    # half of it above the top plane
    half = 1 - (2 / 3 * np.pi * 0.05 ** 3) / (np.pi * 0.3 ** 2 * 0.5)
    assert cylinder_porosity(sphere, (0.0, 0.0), 0.3, 0.0, 0.5) == pytest.approx(half, rel=1e-9)


@pytest.mark.parametrize("args, field, words", [
    (["--box", "1", "0", "0", "1", "0", "1"], "--box", "LO 1 is not below HI 0"),
    (["--box", "0", "1", "0", "1", "1", "1"], "--box", "z: LO 1"),
    (["--cylinder", "0", "0", "-0.01", "0", "1"], "--cylinder", "RADIUS -0.01"),
    (["--cylinder", "0", "0", "0.02", "0.1", "0"], "--cylinder", "ZLO 0.1 is not below ZHI 0"),
    (["--cylinder", "0", "0", "0.02", "0", "nan"], "--cylinder", "nan"),
    (["--box", "0", "1", "0", "1", "0", "1", "--cylinder", "0", "0", "1", "0", "1"], "--cylinder", "--box"),
])
def test_bad_cells_are_refused(tmp_path, args, field, words):
    result = _metrics(["--dump", str(DUMP), *args], tmp_path)
    assert result.returncode == 2 and result.stdout == ""
    line, = result.stderr.splitlines()
    assert line.startswith(f"srmgen: error: {field}: ") and words in line, line
    assert list(tmp_path.iterdir()) == []
