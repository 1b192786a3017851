"""The clean-ballast case (decks/ballast_clean.toml, docs/ballast.md): the fouled-ballast data's test
as the spec states it, checked against the data file and against hand computations, before any run."""
from __future__ import annotations

import math

import numpy as np
import pytest

from post import matching, measurements, simulated
from srmgen import gradation, resolve, spec
from support import DECKS

CASE = DECKS / "ballast_clean.toml"
DATA = DECKS / "measurements" / "tennakoon2014_ballast.csv"


def log_interpolated(sizes, passing, percent):
    """The size at ``percent`` passing, linear in log(size), by hand."""
    k = int(np.searchsorted(passing, percent))
    f = (percent - passing[k - 1]) / (passing[k] - passing[k - 1])
    return math.exp(math.log(sizes[k - 1]) + f * (math.log(sizes[k]) - math.log(sizes[k - 1])))


def test_the_grading_has_the_fresh_ballast_descriptors():
    curve = gradation.load(DECKS / "gradation_ballast.toml")
    sizes, passing = curve.size_mm.tolist(), curve.percent_passing.tolist()
    d10, d30, d50, d60 = (log_interpolated(sizes, passing, p) for p in (10, 30, 50, 60))
    assert sizes[0] == 19.0 and sizes[-1] == 53.0 and passing[0] == 0.0     # stones of 19-53 mm
    assert 34.0 <= d50 <= 37.0 and 1.4 <= d60 / d10 <= 1.6                   # d50 about 35 mm, Cu about 1.5
    found = gradation.descriptors(curve)
    assert found.cu == pytest.approx(d60 / d10, rel=1e-9) and found.cc == pytest.approx(d30**2 / (d10 * d60), rel=1e-9)
    assert found.rock_content_percent == 100.0


def test_the_case_is_the_data_files_test():
    case = spec.load_spec(CASE)
    table = measurements.load(DATA)
    matched, unmatched = matching.series_for_conditions(table, simulated.spec_conditions(case))
    assert matched == ["VCI0", "VCI10", "VCI25", "VCI50", "VCI80"] and not unmatched
    assert (case.diameter_mm, case.height_mm) == (300.0, 600.0)
    assert case.loading.sigma1_max_kpa / case.loading.sigma3_kpa == pytest.approx(24.0)


def test_the_specimen_is_about_a_thousand_stones_at_full_size():
    resolved = resolve.resolve(spec.load_spec(CASE))
    design = resolved.design
    assert {c.phase for c in design.classes} == {"stone"} and design.rock_content_percent == pytest.approx(100.0)
    # by hand: the solid volume over a stone of the d50 (the median by mass: more stones are smaller)
    solid = math.pi * 0.15**2 * 0.6 * (1 - 0.40)
    d50 = log_interpolated([19.0, 26.5, 37.5, 53.0], [0.0, 10.0, 55.0, 100.0], 50) / 1e3
    assert 0.8 * solid / (math.pi * d50**3 / 6) <= design.particles <= 2.0 * solid / (math.pi * d50**3 / 6)
    assert resolved.inputs.contact_pair(1, 1).friction == 0.8


def test_generate_judges_the_ballast_case_by_its_model_measured_on_this_specimen(tmp_path):
    """The clean-ballast case asks 240/10 = 24; its model (real-shape clumps of 5 spheres, the basalt
    friction, rolling resistance 0.4 between the clumps) was measured on this specimen in the cylinder
    (srmgen/data/capacity.json, docs/ballast.md): generate refuses it with both numbers or says it
    carries, as the table says."""
    import subprocess
    import sys

    from srmgen import capacity
    case = resolve.resolve(spec.load_spec(CASE))
    found = capacity.capacity(case, capacity.read_table())
    assert found.model == "real_shape clumps n=5 + rolling_resistance mu_r=0.4; stone_stone friction=0.8"
    assert found.cell == "cylinder" and found.asked_stress_ratio == pytest.approx(24.0)
    entry = capacity.read_table()["models"][found.model]
    assert capacity.provenance(capacity.read_table(), found.model)["case"] == "decks/ballast_clean.toml"
    assert entry["sigma3_kpa"]["10"]["peak_stress_ratio"]["mean"] == pytest.approx(found.peak_stress_ratio)
    result = subprocess.run([sys.executable, "-m", "srmgen.cli", "generate", str(CASE), "--out", str(tmp_path / "out")],
                            capture_output=True, text=True, cwd=tmp_path)
    if found.carried:
        assert result.returncode == 0 and (tmp_path / "out" / "in.triaxial").is_file()
        assert f"carried sigma1/sigma3 {found.peak_stress_ratio:.2f}" in result.stderr and "asks 24.00" in result.stderr
        spread = found.peak_stress_ratio_sd or 0.1 * found.peak_stress_ratio
        close = found.peak_stress_ratio - 24.0 < spread
        assert ("another specimen may not carry it" in result.stderr) == close
    else:
        assert result.returncode == 2 and result.stdout == "" and not (tmp_path / "out").exists()
        line, = result.stderr.strip().splitlines()
        assert "24.00" in line and f"{found.peak_stress_ratio:.2f}" in line and found.model in line
