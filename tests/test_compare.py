"""post.compare on a real smoke run folder: matching, error values, verdicts, trends, plots, bad input.

The measured CSVs are written here; the simulated side is always the real
run of the ``smoke_run`` fixture (and one real failed run), and every
expected number is computed in the test from that run's own metrics.
"""
import math

import numpy as np
import pandas as pd
import pytest

from post import compare as cmp
from post import measurements
from post.matching import match
from post.misfit import PHASES, errors
from post.simulated import QUANTITIES, simulation
from srmgen import runfolder
from post.rundir import compute
from srmgen.errors import InputError
from srmgen.generate import generate
from srmgen.run import run

pytestmark = pytest.mark.liggghts      # every test here runs the LIGGGHTS binary

COLUMNS = ["series_id", "quantity", "cycle", "value", "unit", "frequency_hz", "sigma3_kpa", "sigma1_min_kpa",
           "sigma1_max_kpa", "rock_content_percent", "n0"]
#: The loading and material of decks/smoke.toml as its resolved case states them.
SMOKE = {"frequency_hz": 10.0, "sigma3_kpa": 200.0, "sigma1_min_kpa": 200.0, "sigma1_max_kpa": 320.0,
         "rock_content_percent": 30.0, "n0": 0.40}


@pytest.fixture(scope="module")
def sim(smoke_run) -> pd.DataFrame:
    """The run's per-cycle quantities straight from post.rundir (cycle-indexed)."""
    rows = compute(smoke_run)["cycles"]
    table = pd.DataFrame([{k: r.get(k) for k in ("cycle", *QUANTITIES)} for r in rows]).astype(float)
    assert list(table["cycle"]) == [0, 1, 2]
    return table.set_index("cycle")


@pytest.fixture(scope="module")
def failed_run(tmp_path_factory, repo):
    """A real failed run: LIGGGHTS cannot open a wall mesh (a few seconds)."""
    folder = generate(repo / "decks" / "smoke.toml", out=tmp_path_factory.mktemp("failed") / "broken")
    (folder / "meshes" / "top.stl").unlink()
    run(folder, np=2, show_progress=False, timeout_s=300)
    return folder


def write_csv(path, points, **conditions):
    """Measured points [(series, quantity, cycle, value)] as a CSV in fractions, with the smoke's conditions."""
    rows = [{"series_id": s, "quantity": q, "cycle": n, "value": v, "unit": "fraction",
             **{**SMOKE, **conditions.get(s, {})}} for s, q, n, v in points]
    pd.DataFrame(rows, columns=COLUMNS).to_csv(path, index=False)
    return path


def at(sim, quantity, cycle):
    return float(np.interp(cycle, sim.index, sim[quantity]))


def row(comparison, series, quantity, phase):
    table = comparison.table
    hit = table[(table.series_id == series) & (table.quantity == quantity) & (table.phase == phase)]
    assert len(hit) == 1
    return hit.iloc[0]


# ------------------------------------------------------------------ error values
def test_error_values_are_those_computed_from_the_runs_metrics(tmp_path, smoke_run, sim):
    cycles = np.array([1.0, 1.5, 2.0])
    measured = np.array([1.0e-3, 5.0e-4, -1.0e-3])
    csv = write_csv(tmp_path / "m.csv", [("S", "plastic_axial_strain", n, v) for n, v in zip(cycles, measured)]
                    + [("S", "plastic_axial_strain", 40.0, 2.0e-3)])        # beyond the 2 simulated cycles
    result = cmp.compare(csv, [smoke_run])
    simulated = np.array([at(sim, "plastic_axial_strain", n) for n in cycles])
    residual = simulated - measured
    rel = np.abs(residual) / np.abs(measured)     # the floor (1 % of 2e-3) is below every |measured| here

    everything = row(result, "S", "plastic_axial_strain", "all")
    assert everything.n_measured == 4 and everything.n_usable == 3 and everything.n_points == 3
    assert everything.rmse == pytest.approx(np.sqrt(np.mean(residual ** 2)), rel=1e-12)
    assert everything.max_rel_error == pytest.approx(rel.max(), rel=1e-12)
    assert everything.last_rel_error == pytest.approx(rel[-1], rel=1e-12)
    assert everything.mean_residual == pytest.approx(residual.mean(), rel=1e-12)
    # common range 1..2 -> the early phase ends at its middle, 1.5 (< 10 cycles)
    assert everything.split_cycle == pytest.approx(1.5)
    early, late = row(result, "S", "plastic_axial_strain", "early"), row(result, "S", "plastic_axial_strain", "late")
    assert early.n_points == 2 and late.n_points == 1
    assert early.rmse == pytest.approx(np.sqrt(np.mean(residual[:2] ** 2)), rel=1e-12)
    assert early.last_rel_error == pytest.approx(rel[1], rel=1e-12)
    assert late.max_rel_error == pytest.approx(rel[2], rel=1e-12)
    assert everything.passed == (rel[-1] <= 0.10 and rel[2] <= 0.10)


def test_a_series_equal_to_the_simulation_passes_with_no_error(tmp_path, smoke_run, sim):
    points = [("S", q, n, sim.at[n, q]) for q in QUANTITIES for n in (1.0, 2.0)]
    result = cmp.compare(write_csv(tmp_path / "m.csv", points), [smoke_run], out_dir=tmp_path / "out")
    assert set(result.table.quantity) == set(QUANTITIES)
    assert all(r.passed for r in result.results)
    assert result.table["max_rel_error"].max() < 1e-12
    assert "passes for all 1 series" in result.statement
    record = [s for s in result.to_json()["series"] if s["phase"] == "all"][0]
    assert {"rmse", "max_rel_error", "last_rel_error", "passed"} <= set(record) and record["passed"] is True
    assert len(result.plots) == 4 and all(p.read_bytes()[:4] == b"\x89PNG" for p in result.plots)
    assert "pass" in cmp.main_text(result) and "FAIL" not in cmp.main_text(result)


def test_a_series_half_again_the_simulation_fails_with_one_third_relative_error(tmp_path, smoke_run, sim):
    # relative error = |sim - meas| / |meas| = 0.5 sim / 1.5 sim = 1/3 (relative to the measurement, not 0.5)
    points = [("S", "resilient_axial_strain", n, 1.5 * at(sim, "resilient_axial_strain", n)) for n in (1, 1.5, 2)]
    csv = write_csv(tmp_path / "m.csv", points)
    strict = cmp.compare(csv, [smoke_run])
    everything = row(strict, "S", "resilient_axial_strain", "all")
    assert everything.max_rel_error == pytest.approx(1 / 3, rel=1e-9)
    assert everything.last_rel_error == pytest.approx(1 / 3, rel=1e-9)
    assert everything.mean_rel_residual == pytest.approx(-1 / 3, rel=1e-9)
    assert not everything.passed
    assert "resilient axial strain fails" in strict.statement and "under-predicted in 1 of 1 series" in strict.statement
    assert "median relative residual -33 %" in strict.statement
    assert row(cmp.compare(csv, [smoke_run], tolerance=0.34), "S", "resilient_axial_strain", "all").passed


# ------------------------------------------------------------------ matching
def test_match_by_conditions_reports_the_unmatched_and_the_map_overrides(tmp_path, smoke_run):
    points = [(s, "porosity", 1.0, 0.4) for s in ("same", "silent", "other")]
    csv = write_csv(tmp_path / "m.csv", points, silent={"rock_content_percent": None, "n0": None},
                    other={"frequency_hz": 5.0})
    table = measurements.load(csv)
    matching = match(table, [smoke_run])
    assert [p.series_id for p in matching] == ["same", "silent"]     # missing conditions do not block
    assert "frequency_hz 5 vs 10" in matching.unmatched_series["other"]
    assert matching.unmatched_runs == {}
    forced = match(table, [smoke_run], series_map={"other": smoke_run})
    other = [p for p in forced if p.series_id == "other"][0]
    assert other.how == "series_map" and other.differences == {"frequency_hz": (5.0, 10.0)}
    nobody = match(write_csv(tmp_path / "n.csv", points, same={"frequency_hz": 5.0},
                                 silent={"frequency_hz": 5.0}, other={"frequency_hz": 5.0}), [smoke_run])
    assert list(nobody) == [] and smoke_run.name in nobody.unmatched_runs
    with pytest.raises(InputError) as bad:
        match(table, [smoke_run], series_map={"VCI99": smoke_run})
    assert bad.value.field == "series_map"


def test_a_residual_growing_with_rock_content_is_found(tmp_path, smoke_run, sim):
    # meas = sim / (1 + b x) makes the relative residual (sim - meas) / meas exactly b x
    b, rock = 0.004, (10.0, 30.0, 50.0, 70.0)
    points = [(f"R{x:g}", "porosity", n, sim.at[n, "porosity"] / (1 + b * x)) for x in rock for n in (1.0, 2.0)]
    conditions = {f"R{x:g}": {"rock_content_percent": x} for x in rock}
    csv = write_csv(tmp_path / "m.csv", points, **conditions)
    # by conditions only R30 is the smoke run's test ...
    by_conditions = cmp.compare(csv, [smoke_run])
    assert [p.series_id for p in by_conditions.matching] == ["R30"] and by_conditions.trends == []
    mapped = cmp.compare(csv, [smoke_run], series_map={s: smoke_run for s in conditions})   # ... the map pairs all
    assert [(t["quantity"], t["condition"]) for t in mapped.trends] == [("porosity", "rock_content_percent")]
    trend = mapped.trends[0]
    assert trend["slope"] == pytest.approx(b, rel=1e-9) and trend["correlation"] == pytest.approx(1.0, abs=1e-12)
    assert trend["n_series"] == 4
    assert "clearly grows with rock_content_percent" in mapped.statement
    assert "fails" in mapped.statement and "R10" in mapped.statement   # R10 (4 %) passes, R30..R70 fail
    assert row(mapped, "R10", "porosity", "all").passed and not row(mapped, "R70", "porosity", "all").passed


# ------------------------------------------------------------------ bad input
def test_bad_input_names_the_field(tmp_path, smoke_run, failed_run):
    csv = write_csv(tmp_path / "m.csv", [("S", "porosity", 1.0, 0.4)])
    cases = [
        (lambda: cmp.compare(tmp_path / "absent.csv", [smoke_run]), "measurements", "does not exist"),
        (lambda: cmp.compare(csv, [tmp_path]), "run folder", "status.json"),
        (lambda: cmp.compare(csv, [tmp_path / "nowhere"]), "run folder", "not a directory"),
        (lambda: cmp.compare(csv, [failed_run]), "run folder", "'failed'"),
        (lambda: cmp.compare(csv, []), "run_dirs", "no run folder"),
        (lambda: cmp.compare(csv, [smoke_run], tolerance=0), "tolerance", "out of range"),
        (lambda: cmp.compare(write_csv(tmp_path / "late.csv", [("S", "porosity", 100.0, 0.4)]), [smoke_run]),
         "measurements.cycle", "no paired series"),
    ]
    for call, field, words in cases:
        with pytest.raises(InputError) as caught:
            call()
        assert caught.value.field == field and words in caught.value.problem, (field, str(caught.value))
    pairing = match(write_csv(tmp_path / "late.csv", [("S", "porosity", 100.0, 0.4)]), [smoke_run])[0]
    with pytest.raises(InputError) as caught:
        errors(pairing, "porosity")
    assert caught.value.field == "measurements.cycle" and "0 .. 2" in caught.value.problem
    with pytest.raises(InputError) as caught:
        errors(pairing, "volumetric_strain")
    assert caught.value.field == "quantity"


def test_a_series_beyond_the_simulation_is_skipped_not_dropped(tmp_path, smoke_run, sim):
    points = [("S", "porosity", 1.0, sim.at[1.0, "porosity"]), ("S", "volumetric_strain", 50.0, 0.01)]
    result = cmp.compare(write_csv(tmp_path / "m.csv", points), [smoke_run])
    assert set(result.table.quantity) == {"porosity"}
    assert list(result.skipped) == [f"S/{smoke_run.name}/volumetric_strain"]
    assert "Skipped" in result.statement and result.to_json()["skipped"]
    assert math.isnan(row(result, "S", "porosity", "late").rmse)


# ------------------------------------------------------------------ the cyclic quantities
@pytest.mark.liggghts
def test_the_resilient_modulus_and_damping_ratio_pair_with_the_runs_loops(tmp_path, smoke_run):
    from post.cyclic import cycle_table
    from srmgen.runfolder import read_history

    from post.rundir import reference

    # the loops as metrics.json measures them: strains from the cycle-0 dump's state
    origin = reference(compute(smoke_run)["cycles"][0])
    loops = cycle_table(read_history(smoke_run / "history.txt"), SMOKE["frequency_hz"], origin).set_index("N")
    # measured in other units than stored: kPa and percent, converted on reading
    points = [("S", "resilient_modulus", n, 1e3 * loops.at[n, "resilient_modulus_mpa"]) for n in (1, 2)]
    points += [("S", "damping_ratio", n, 100 * loops.at[n, "damping_ratio"]) for n in (1, 2)]
    rows = [{"series_id": s, "quantity": q, "cycle": n, "value": v, "unit": "kPa" if q == "resilient_modulus"
             else "percent", **SMOKE} for s, q, n, v in points]
    csv = tmp_path / "m.csv"
    pd.DataFrame(rows).to_csv(csv, index=False)
    result = cmp.compare(csv, [smoke_run], out_dir=tmp_path / "out")
    assert set(result.table.quantity) == {"resilient_modulus", "damping_ratio"}
    assert all(r.passed for r in result.results) and result.table["max_rel_error"].max() < 1e-9
    modulus = [r for r in result.results if r.quantity == "resilient_modulus"][0]
    np.testing.assert_allclose(modulus.points["simulated"], loops["resilient_modulus_mpa"].loc[[1, 2]], rtol=1e-12)
    assert 0.5 < modulus.points["simulated"].min() < 500          # MPa, not Pa or a fraction
    assert "resilient modulus passes" in result.statement and len(result.plots) == 2


def test_a_modulus_in_a_fraction_is_refused(tmp_path):
    csv = tmp_path / "m.csv"
    pd.DataFrame([{"series_id": "S", "quantity": "resilient_modulus", "cycle": 1, "value": 0.3,
                   "unit": "fraction"}]).to_csv(csv, index=False)
    with pytest.raises(InputError) as caught:
        measurements.load(csv)
    assert caught.value.field == "measurements.unit" and "MPa" in caught.value.allowed


# ------------------------------------------------------------------ extrapolation
@pytest.fixture(scope="module")
def long_run(gapped_run):
    """A real run of the diagnosis-scale case with 6 cycles, dumps at 0, 3 and 6 only: enough to fit a law,
    and every cycle's plastic strain comes from the history."""
    assert runfolder.status(gapped_run)["status"] == "complete"
    return gapped_run


def long_csv(path, run_dir, beyond):
    """Plastic strain of the run at cycles 2 and 4 (in range) and the given (cycle, value) points beyond it."""
    conditions = simulation(run_dir).conditions
    sim = simulation(run_dir).cycles.set_index("cycle")["plastic_axial_strain"]
    points = [(n, sim[n]) for n in (2.0, 4.0)] + list(beyond)
    rows = [{"series_id": "S", "quantity": "plastic_axial_strain", "cycle": n, "value": v, "unit": "fraction",
             **{k: conditions[k] for k in ("frequency_hz", "sigma3_kpa", "sigma1_min_kpa", "sigma1_max_kpa")}}
            for n, v in points]
    pd.DataFrame(rows).to_csv(path, index=False)
    return path


@pytest.mark.liggghts
def test_points_beyond_the_run_are_compared_with_the_fitted_law_and_its_band(tmp_path, long_run):
    from post import accumulation

    sim = simulation(long_run).cycles
    law = accumulation.fit([(sim["cycle"].to_numpy(), sim["plastic_axial_strain"].to_numpy())], "power")
    far = np.array([10.0, 100.0, 1000.0])
    band = law.predict(far)
    width = band.upper - band.lower
    # on the law at N = 10 and 100; at 1000 twenty band widths off it
    measured = band.value + np.array([0.0, 0.0, 20.0]) * width
    csv = long_csv(tmp_path / "m.csv", long_run, zip(far, measured))
    result = cmp.compare(csv, [long_run], out_dir=tmp_path / "out", extrapolate="power")

    table = result.table
    standard, beyond = table[~table["extrapolated"]], table[table["extrapolated"]]
    assert len(beyond) == 1 and beyond.iloc[0]["phase"] == "extrapolated" and beyond.iloc[0]["law"] == "power"
    assert set(standard["phase"]) == set(PHASES) and standard.iloc[0]["n_usable"] == 2   # N 2, 4 only
    done = result.extrapolated[0]
    np.testing.assert_allclose(done.points["predicted"], band.value, rtol=1e-9)
    np.testing.assert_allclose(done.points["lower"], band.lower, rtol=1e-9)
    assert done.points["inside"].tolist() == [True, True, False] and done.in_band == 2
    assert done.errors.last_rel_error == pytest.approx(20 * width[-1] / abs(measured[-1]), rel=1e-9)
    assert done.errors.max_rel_error == done.errors.last_rel_error and not done.passed
    assert done.simulated_to == 6 and done.fit.first_cycle == 2 and done.fit.n_points == 5

    data = result.to_json()
    assert all(r["extrapolated"] is False for r in data["series"])                 # apart: the simulated range
    assert [r["phase"] for r in data["extrapolation"]["series"]] == ["extrapolated"]
    assert data["extrapolation"]["law"] == "power" and data["extrapolation"]["level"] == 0.9
    assert len(data["extrapolation"]["points"][0]["points"]) == 3
    assert data["extrapolation"]["fits"][0]["parameters"] == pytest.approx(law.parameters, rel=1e-9)
    text = cmp.main_text(result)
    assert "Extrapolated beyond the simulated cycles" in text and "2/3" in text
    assert "2 of 3 measured points inside the 90 % band" in result.statement
    extrapolated_plot = [p for p in result.plots if p.name.endswith("__extrapolated.png")]
    assert len(extrapolated_plot) == 1 and extrapolated_plot[0].read_bytes()[:4] == b"\x89PNG"

    # without the flag: the same standard rows, and nothing beyond
    plain = cmp.compare(csv, [long_run])
    assert "extrapolated" not in plain.table and "extrapolation" not in plain.to_json()
    pd.testing.assert_frame_equal(plain.table, standard.drop(columns=["extrapolated", "law", "in_band", "band_level"])
                                  .reset_index(drop=True), check_dtype=False)
    assert plain.statement in result.statement


@pytest.mark.liggghts
def test_auto_takes_the_lowest_aicc_of_the_offered_laws(tmp_path, long_run, monkeypatch):
    from post import accumulation

    csv = long_csv(tmp_path / "m.csv", long_run, [(100.0, 1e-3)])
    with pytest.raises(InputError):         # as measured, the benchmark offers no law (docs/post.md)
        cmp.compare(csv, [long_run], extrapolate="auto")
    monkeypatch.setitem(accumulation.OFFERED, "cylinder", {"logarithmic": True, "power": True, "shakedown": False})
    result = cmp.compare(csv, [long_run], extrapolate="auto")
    fit = result.extrapolated[0].fit
    offered = {law: aicc for law, aicc in fit.candidates.items() if accumulation.OFFERED["cylinder"][law]}
    assert set(fit.candidates) == set(accumulation.LAWS) and fit.law == min(offered, key=offered.get)
    assert "lowest AICc" in result.statement


@pytest.fixture(scope="module")
def periodic_long_run(tmp_path_factory, periodic_run_from_deck):
    """decks/diagnose_periodic.toml, 6 cycles: the periodic cell, whose benchmark offers laws to auto."""
    return periodic_run_from_deck(tmp_path_factory.mktemp("periodic_long"), "diagnose_periodic.toml",
                                  "periodic_long", lambda data: data.update(cycles=6))


@pytest.mark.liggghts
def test_auto_chooses_among_the_laws_of_the_runs_cell(tmp_path, periodic_long_run, long_run):
    from post import accumulation

    csv = long_csv(tmp_path / "m.csv", periodic_long_run, [(100.0, 1e-3)])
    result = cmp.compare(csv, [periodic_long_run], extrapolate="auto")
    fit = result.extrapolated[0].fit
    offered = {law for law, ok in accumulation.offered_for({"periodic"}).items() if ok}
    assert offered and fit.law in offered and fit.law == min(offered, key=fit.candidates.get)
    assert "periodic: " + ", ".join(sorted(offered)) in result.statement
    # a series whose runs come from both cells gets only the laws both offer (none): not extrapolated,
    # and the comparison says why instead of failing
    both = cmp.compare(csv, [periodic_long_run, long_run], extrapolate="auto")
    assert not both.extrapolated
    assert any("cylinder and periodic" in why for why in both.not_extrapolated.values())


@pytest.mark.liggghts
def test_the_cli_reports_the_extrapolation_apart(tmp_path, long_run):
    import json
    import subprocess
    import sys

    csv = long_csv(tmp_path / "m.csv", long_run, [(100.0, 1e-3)])
    args = [sys.executable, "-m", "srmgen.cli", "compare", str(csv), str(long_run), "--out", str(tmp_path / "o")]
    done = subprocess.run(args + ["--extrapolate", "logarithmic", "--fit-from", "3", "--json"], capture_output=True,
                          text=True, check=True)
    data = json.loads(done.stdout)
    assert data["extrapolation"]["law"] == "logarithmic" and data["extrapolation"]["first_cycle"] == 3
    assert data["extrapolation"]["fits"][0]["first_cycle"] == 3 and data["extrapolation"]["fits"][0]["n_points"] == 4
    bad = subprocess.run(args + ["--extrapolate", "gompertz"], capture_output=True, text=True)
    assert bad.returncode == 2 and "extrapolate" in bad.stderr and "shakedown" in bad.stderr
    # --extrapolate alone means auto, which the benchmark left with no law to offer: one line, exit 2
    alone = subprocess.run(args + ["--extrapolate"], capture_output=True, text=True)
    assert alone.returncode == 2 and "auto offers no law" in alone.stderr and len(alone.stderr.splitlines()) == 1


@pytest.mark.liggghts
def test_a_run_too_short_to_fit_says_so_and_changes_nothing_else(tmp_path, smoke_run, sim):
    points = [("S", "plastic_axial_strain", n, sim.at[n, "plastic_axial_strain"]) for n in (1.0, 2.0)]
    csv = write_csv(tmp_path / "m.csv", points + [("S", "plastic_axial_strain", 1000.0, 0.01)])
    result = cmp.compare(csv, [smoke_run], extrapolate="power")
    assert result.extrapolated == [] and not result.table["extrapolated"].any()
    reason = result.not_extrapolated[f"S/{smoke_run.name}/plastic_axial_strain"]
    assert "1 point(s) from cycle 2 on" in reason                          # the 2-cycle smoke run: cycle 2 only
    assert "Nothing was extrapolated" in result.statement
    plain = cmp.compare(csv, [smoke_run])
    assert result.statement.startswith(plain.statement)
    with pytest.raises(InputError) as caught:
        cmp.compare(csv, [smoke_run], extrapolate="gompertz")
    assert caught.value.field == "extrapolate"
