"""srmgen generate against the measured capacity (srmgen/data/capacity.json, docs/capacity.md):
a cyclic case asking more sigma1/sigma3 than its particle model carried is refused in one line
with both numbers, --force generates it, and the cost estimate is printed."""
from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
import tomli_w

from srmgen import capacity
from srmgen.errors import InputError
from srmgen.resolve import resolve
from srmgen.spec import load_spec

REPO = Path(__file__).resolve().parent.parent
TABLE = capacity.read_table()
SPHERES_AT_200 = capacity._interpolated(
    {float(k): v["peak_stress_ratio"]["mean"] for k, v in TABLE["models"]["spheres"]["sigma3_kpa"].items()}, 200.0)


def smoke_case(tmp_path: Path, ratio: float, effects: dict | None = None) -> Path:
    """decks/smoke.toml (sigma3 200 kPa) cycling up to sigma1/sigma3 = ``ratio``."""
    data = tomllib.loads((REPO / "decks" / "smoke.toml").read_text())
    data["material"]["gradation"] = str(REPO / "decks" / data["material"]["gradation"])
    data["loading"]["axial_amplitude_kpa"] = 0.5 * (ratio - 1.0) * data["loading"]["confining_kpa"]
    if effects:
        data["effects"] = list(effects)
        data["effect_parameters"] = effects
    path = tmp_path / f"ratio_{ratio:g}.toml"
    path.write_text(tomli_w.dumps(data))
    return path


def cli(args, cwd):
    return subprocess.run([sys.executable, "-m", "srmgen.cli", *args], capture_output=True, text=True, cwd=cwd)


def test_the_table_has_provenance_and_a_cost_per_model():
    assert len(TABLE["provenance"]["commit"]) == 40 and TABLE["provenance"]["seeds"]
    for entry in TABLE["models"].values():
        assert entry["cost_us_per_particle_step"]["mean"] > 0
        for cell in entry["sigma3_kpa"].values():
            assert cell["peak_stress_ratio"]["mean"] >= cell["residual_stress_ratio"]["mean"] > 1.0


def test_a_case_beyond_the_spheres_capacity_is_refused_with_both_numbers(tmp_path):
    asked = SPHERES_AT_200 + 0.5
    result = cli(["generate", str(smoke_case(tmp_path, asked)), "--out", str(tmp_path / "out")], tmp_path)
    assert result.returncode == 2 and result.stdout == ""
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("srmgen: error: loading: ")
    assert f"{asked:.2f}" in lines[0] and f"{SPHERES_AT_200:.2f}" in lines[0] and "--force" in lines[0]
    assert not (tmp_path / "out").exists()
    forced = cli(["generate", str(smoke_case(tmp_path, asked)), "--out", str(tmp_path / "out"), "--force"], tmp_path)
    assert forced.returncode == 0 and (tmp_path / "out" / "in.triaxial").is_file()


def test_a_carried_case_is_generated_with_its_cost_and_resolution(tmp_path):
    result = cli(["generate", str(REPO / "decks" / "smoke.toml"), "--out", str(tmp_path / "out")], tmp_path)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == str(tmp_path / "out")          # stdout stays the folder alone
    assert f"spheres carried sigma1/sigma3 {SPHERES_AT_200:.2f}" in result.stderr and "asks 1.60" in result.stderr
    case = resolve(load_spec(REPO / "decks" / "smoke.toml"))
    hours = capacity.estimated_hours(case, TABLE["models"]["spheres"]["cost_us_per_particle_step"]["mean"])
    assert f"= {hours:.3g} h on one rank" in result.stderr
    assert "specimen-to-largest-particle ratio" in result.stderr


def test_rolling_resistance_is_judged_by_its_own_row_and_other_effects_not_at_all(tmp_path):
    strongest = max((e for e in TABLE["models"].values() if e["mu_r"] > 0), key=lambda e: e["mu_r"])
    mu_r = strongest["mu_r"]
    found = capacity.capacity(resolve(load_spec(smoke_case(
        tmp_path, 1.2, {"rolling_resistance": {"coefficient": mu_r}}))), TABLE)
    assert found.model == capacity.model_name(mu_r) and found.peak_stress_ratio > SPHERES_AT_200
    with pytest.raises(InputError) as refused:
        capacity.check_case(resolve(load_spec(smoke_case(
            tmp_path, found.peak_stress_ratio + 0.5, {"rolling_resistance": {"coefficient": mu_r}}))), TABLE)
    assert refused.value.field == "loading"
    cohesive = resolve(load_spec(smoke_case(tmp_path, 10.0, {"cohesion": {}})))
    assert capacity.check_case(cohesive, TABLE) is None            # a model the table has not measured


@pytest.mark.parametrize("parameters, model", [
    ({"spheres_per_stone": 20}, "real_shape clumps n=20"),
    ({"spheres_per_stone": 8}, "real_shape clumps n=10"),      # the fill the deck uses
    ({"spheres_per_stone": 5, "templates": 10}, "real_shape clumps n=5"),
    ({"templates": 4}, None),                                  # fewer shapes: a model not measured
])
def test_clump_models_are_named_by_the_fill_they_use(tmp_path, parameters, model):
    case = resolve(load_spec(smoke_case(tmp_path, 1.6, {"real_shape": parameters})))
    assert capacity.case_model(case) == model


def test_clumps_with_rolling_resistance_are_a_model_of_their_own(tmp_path):
    both = {"real_shape": {"spheres_per_stone": 5}, "rolling_resistance": {"coefficient": 0.4}}
    case = resolve(load_spec(smoke_case(tmp_path, 1.6, both)))
    assert capacity.case_model(case) == "real_shape clumps n=5 + rolling_resistance mu_r=0.4"
    assert capacity.capacity(case, TABLE) is None         # neither the clumps' nor the spheres' row stands in
    cohesive = resolve(load_spec(smoke_case(tmp_path, 1.6, {**both, "cohesion": {}})))
    assert capacity.case_model(cohesive) is None


def test_a_campaign_keeps_the_models_it_does_not_measure_with_their_provenance():
    import importlib.util
    spec = importlib.util.spec_from_file_location("bench_capacity", REPO / "benchmarks" / "bench_capacity.py")
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    ballast_row = {**TABLE["runs"][0], "model": "real_shape clumps n=5; stone_stone friction=0.8", "mu_r": 0.0,
                   "clumps": 5, "sigma3_kpa": 10.0, "status": "complete"}
    merged = bench.table([ballast_row], {"case": "decks/ballast_clean.toml", "cell": "cylinder"}, TABLE)
    assert set(merged["models"]) == set(TABLE["models"]) | {ballast_row["model"]}
    for name, entry in TABLE["models"].items():
        assert merged["models"][name]["sigma3_kpa"] == entry["sigma3_kpa"]
        assert capacity.provenance(merged, name) == capacity.provenance(TABLE, name)
    assert capacity.provenance(merged, ballast_row["model"])["cell"] == "cylinder"
    assert len(merged["runs"]) == len(TABLE["runs"]) + 1
