import json
import subprocess
import sys

import numpy as np
import pytest

from srmgen import porosity


def _rows(entry):
    n = max((len(v) for v in entry.values() if isinstance(v, list)), default=1)
    return [{k: (v[i] if isinstance(v, list) else v) for k, v in entry.items() if k != "note"} for i in range(n)]


def test_tables_5_to_7(paper):
    checked = 0
    for table in paper["porosity_split"]:
        for row in _rows(table):
            result = porosity.split(row["n0"], row["rock_percent"])
            expected = {k: row[k] for k in ("b", "a", "n_stone", "n_soil")}
            misprint = "note" in table and row["rock_percent"] == 30 and row["n0"] == 0.25
            if misprint:
                # paper.toml: the printed 0.25 for R = 30 % is a typo; the formula gives 0.225.
                expected = {"b": 0.225, "a": 0.525, "n_stone": 0.775, "n_soil": 0.475}
                assert result.b != pytest.approx(row["b"], abs=1e-3)
            for key, value in expected.items():
                assert getattr(result, key) == pytest.approx(value, abs=6e-4), (row, key)
            checked += 1
    assert checked == 4 + 3 + 1


def test_volume_balance():
    for n0 in np.linspace(0.05, 0.95, 7):
        for rock in (0, 30, 100):
            s = porosity.split(n0, rock)
            assert s.a + s.b + s.n0 == pytest.approx(1.0)
            assert s.b / (s.a + s.b) == pytest.approx(rock / 100)


def test_cli_json_keys():
    out = subprocess.run([sys.executable, "-m", "srmgen.cli", "porosity", "--n0", "0.35", "--rock-content", "30",
                          "--json"], capture_output=True, text=True, check=True).stdout
    data = json.loads(out)
    assert data["b"] == pytest.approx(0.195) and data["a"] == pytest.approx(0.455)
    assert data["n_stone"] == pytest.approx(0.805) and data["n_soil"] == pytest.approx(0.545)
