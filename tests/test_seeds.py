"""srmgen run CASE --seeds N: replicate runs under one parent, their mean and spread, compare against the set."""
import json
import math
import subprocess
import sys
import tomllib

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from post import compare as cmp
from post import seedset
from post.simulated import simulation
from srmgen.runfolder import read_json
from srmgen.runfolder import BANDS_FILE, SEED_METRICS_FILE, SEEDSET_FILE, SeedSet

CLI = [sys.executable, "-m", "srmgen.cli"]


@pytest.fixture(scope="module")
def seed_set_run(tmp_path_factory, repo):
    """Two real runs of the diagnosis-scale case (3 cycles, 1 rank, side by side) through the CLI:
    the parent folder and what the command wrote on stderr."""
    parent = tmp_path_factory.mktemp("seeds") / "set"
    done = subprocess.run(CLI + ["run", str(repo / "decks" / "diagnose_smoke.toml"), "--seeds", "2", "--out",
                                 str(parent), "--workers", "2", "--json"], capture_output=True, text=True,
                          timeout=3600)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["seed_set"] == str(parent)
    return parent, done.stderr


@pytest.fixture(scope="module")
def seed_set(seed_set_run):
    return seed_set_run[0]


@pytest.mark.liggghts
def test_the_set_reports_each_run_as_it_ends(seed_set_run):
    parent, stderr = seed_set_run
    lines = [line for line in stderr.splitlines() if line.startswith("run --seeds: run ")]
    # one line per replicate as it ends (two workers: in either order), with its status and an ETA
    assert [line.split(" done")[0] for line in lines] == ["run --seeds: run 1/2", "run --seeds: run 2/2"]
    assert all(line.endswith(": complete)") and "ETA" in line for line in lines)
    labels = [line.split("(")[1].split(":")[0] for line in lines]
    assert sorted(labels) == sorted(f"seed{r.seed}" for r in SeedSet.open(parent).replicates)


@pytest.mark.liggghts
def test_each_seed_is_its_own_post_processed_run_folder(seed_set):
    found = SeedSet.open(seed_set)
    assert [r.seed for r in found.replicates] == [1, 1 + 7919]
    assert [r.status for r in found.replicates] == ["complete", "complete"]
    assert len({r.run_dir for r in found.replicates}) == 2
    for r in found.replicates:
        assert r.run_dir.parent.parent == seed_set and (r.run_dir / "metrics.json").is_file()
        assert tomllib.loads((r.run_dir / "case.resolved.toml").read_text())["seed"] == r.seed
    assert (seed_set / BANDS_FILE).stat().st_size > 20_000


@pytest.mark.liggghts
def test_the_set_summary_is_the_mean_and_spread_of_the_runs_rows(seed_set):
    found = SeedSet.open(seed_set)
    runs = [read_json(r.run_dir / "metrics.json")["cycles"] for r in found.replicates]
    summary = read_json(seed_set / SEED_METRICS_FILE)
    assert summary["seeds"] == [1, 7920] and [r["cycle"] for r in summary["cycles"]] == [0, 1, 2, 3]
    for row in summary["cycles"][1:]:
        k = row["cycle"]
        for key in ("plastic_axial_strain", "resilient_modulus_mpa", "damping_ratio", "coordination_number"):
            a, b = (run[k][key] for run in runs)
            assert row[key]["n"] == 2
            assert row[key]["mean"] == pytest.approx((a + b) / 2, rel=1e-12)
            assert row[key]["sd"] == pytest.approx(abs(a - b) / math.sqrt(2), rel=1e-9)
    # two seeds are two specimens: their plastic strains differ
    assert summary["cycles"][-1]["plastic_axial_strain"]["sd"] > 0


@pytest.mark.liggghts
def test_compare_against_the_set_uses_the_mean_with_the_spread_as_band(seed_set, tmp_path):
    found = SeedSet.open(seed_set)
    member = simulation(found.replicates[0].run_dir)
    sim = simulation(seed_set)
    assert len(sim.members) == 2 and sim.spread is not None
    # measured: the first seed's own plastic strain, and one point far outside the spread
    points = member.cycles[["cycle", "plastic_axial_strain"]].dropna()
    points = points[points["cycle"] >= 1]
    values = points["plastic_axial_strain"].to_numpy().copy()
    sd = sim.spread.set_index("cycle").loc[points["cycle"], "plastic_axial_strain"].to_numpy()
    values[-1] += 50 * sd[-1]
    rows = [{"series_id": "S", "quantity": "plastic_axial_strain", "cycle": n, "value": v, "unit": "fraction",
             **{k: sim.conditions[k] for k in ("frequency_hz", "sigma3_kpa", "sigma1_min_kpa", "sigma1_max_kpa")}}
            for n, v in zip(points["cycle"], values)]
    csv = tmp_path / "m.csv"
    pd.DataFrame(rows).to_csv(csv, index=False)
    result = cmp.compare(csv, [seed_set], out_dir=tmp_path / "out")
    (series,) = result.results
    mean = sim.cycles.set_index("cycle").loc[points["cycle"], "plastic_axial_strain"].to_numpy()
    np.testing.assert_allclose(series.points["simulated"], mean, rtol=1e-12)
    half = stats.t.ppf(0.95, 1) * sd * math.sqrt(1.5)
    np.testing.assert_allclose(series.points["band_upper"] - series.points["simulated"], half, rtol=1e-9)
    assert series.points["in_band"].tolist() == [True] * (len(values) - 1) + [False]
    assert series.n_in_band == len(values) - 1
    assert f"{len(values) - 1} of {len(values)} measured points lie in the 90 % band" in result.statement
    assert result.to_json()["series"][0]["n_in_band"] == len(values) - 1
    assert len(result.plots) == 1


def test_the_summary_of_two_runs_is_their_mean_and_sample_sd():
    runs = {"a": {"cycles": [{"cycle": 0, "snapshot": True, "porosity": 0.40},
                             {"cycle": 1, "snapshot": False, "damping_ratio": 0.02}]},
            "b": {"cycles": [{"cycle": 0, "snapshot": True, "porosity": 0.42},
                             {"cycle": 1, "snapshot": False, "damping_ratio": 0.04}]}}
    summary = seedset.summary(runs)
    first, second = summary["cycles"]
    assert first["porosity"] == {"n": 2, "mean": pytest.approx(0.41), "sd": pytest.approx(0.02 / math.sqrt(2)),
                                 "min": 0.40, "max": 0.42}
    assert second["damping_ratio"]["mean"] == pytest.approx(0.03) and "snapshot" not in second
    assert summary["accumulation"]["shakedown"] is None


@pytest.mark.parametrize("extra, field", [(["--seeds", "1"], "--seeds"), (["--seeds", "101"], "--seeds"),
                                          (["--seeds", "2", "--resume"], "--seeds"),
                                          (["--workers", "2"], "--workers")])
def test_a_bad_seed_count_is_refused_in_one_line_and_writes_nothing(tmp_path, repo, extra, field):
    out = tmp_path / "set"
    done = subprocess.run(CLI + ["run", str(repo / "decks" / "diagnose_smoke.toml"), "--out", str(out), *extra],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and field in lines[0] and "allowed" in lines[0]
    assert not out.exists() and not (tmp_path / SEEDSET_FILE).exists()
