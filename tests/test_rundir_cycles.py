"""metrics.json has a row per cycle from the history, micro metrics at the snapshot cycles only.

The closed-form checks of M_r and D (a linear viscoelastic loop of known
area, sampled like the deck) are in tests/test_cyclic.py; here the real
run's rows are checked to carry exactly those per-cycle quantities, between
snapshot cycles too, and the report to show them.
"""
import math

import numpy as np
import pytest

from post import cyclic
from post.pictures import post_process
from post.report import write_report
from post.rundir import accumulation_class, reference
from srmgen.runfolder import RunFolder

#: Dump quantities: present in a snapshot row, absent from the others.
MICRO = ("coordination_number", "fabric", "love_weber_stress_pa", "porosity", "height_m")
#: History quantities: in every row from cycle 1 on.
EVERY_CYCLE = ("plastic_axial_strain", "resilient_axial_strain", "resilient_modulus_mpa", "damping_ratio",
               "volumetric_strain", "lateral_strain", "porosity_history", "axial_strain", "time_s")


@pytest.fixture(scope="module")
def posted(gapped_run):
    return post_process(gapped_run)


@pytest.mark.liggghts
def test_every_cycle_has_a_row_and_only_snapshot_rows_have_dump_metrics(gapped_run, posted):
    rows = posted["metrics"]["cycles"]
    assert [r["cycle"] for r in rows] == list(range(7))
    assert [r["snapshot"] for r in rows] == [k in (0, 3, 6) for k in range(7)]
    assert sorted(RunFolder.open(gapped_run).dumps) == [0, 3, 6]
    for r in rows:
        assert all((r.get(key) is not None) == r["snapshot"] for key in MICRO), r["cycle"]
        if r["cycle"] >= 1:
            assert all(isinstance(r.get(key), float) and math.isfinite(r[key]) for key in EVERY_CYCLE), r["cycle"]
    assert posted["metrics"]["run"]["snapshot_cycles"] == [0, 3, 6]
    assert posted["metrics"]["run"]["cycles_in_history"] == 6


@pytest.mark.liggghts
def test_the_rows_carry_the_history_loops_of_post_cyclic(gapped_run, posted):
    rows = posted["metrics"]["cycles"]
    run = RunFolder.open(gapped_run)
    table = cyclic.cycle_table(run.history, run.spec.loading.frequency_hz, reference(rows[0])).set_index("N")
    for r in rows[1:]:
        for key in ("resilient_modulus_mpa", "damping_ratio", "volumetric_strain", "lateral_strain"):
            assert r[key] == pytest.approx(table.at[r["cycle"], key], rel=1e-12), (r["cycle"], key)
        # M_r is the deviator range over the resilient strain of the same loop
        q_range = 1e3 * (table.at[r["cycle"], "deviator_max_kpa"] - table.at[r["cycle"], "deviator_min_kpa"])
        assert r["resilient_modulus_mpa"] == pytest.approx(
            1e-6 * q_range / table.at[r["cycle"], "resilient_axial_strain"], rel=1e-12)
        assert 0 < r["damping_ratio"] < 0.2 and 0.5 < r["resilient_modulus_mpa"] < 500
    # a row between snapshots lies between its neighbours' plastic strain scale, not at zero or a placeholder
    plastic = np.array([r["plastic_axial_strain"] for r in rows])
    assert np.all(np.abs(np.diff(plastic)) < 0.01)


@pytest.mark.liggghts
def test_the_history_volumetric_strain_agrees_with_the_dumps_at_the_snapshots(posted):
    # at a snapshot cycle the dump's own (mesh height x area) volume gives nearly the same strain:
    # the mesh prints 6 significant digits (1e-6 m of 0.1 m: 1e-5 of strain)
    rows = posted["metrics"]["cycles"]
    v0 = rows[0]["volume_m3"]
    for r in rows[1:]:
        if r["snapshot"]:
            assert r["volumetric_strain"] == pytest.approx((v0 - r["volume_m3"]) / v0, abs=3e-5)


@pytest.mark.liggghts
def test_the_report_shows_the_loops_moduli_and_the_response_class(gapped_run, posted):
    files = {f["file"]: f for f in posted["figures"]}
    assert {"loops.png", "resilient_modulus.png", "plastic_strain_log.png"} <= set(files)
    accumulation = posted["metrics"]["accumulation"]
    assert accumulation["quantity"] == "plastic_axial_strain" and accumulation["first_cycle"] == 2
    # cycles 2..6: four increments, the fewest a class is given from
    assert accumulation["shakedown"]["range"] in ("A", "B", "C")
    assert f"range {accumulation['shakedown']['range']}" in files["plastic_strain_log.png"]["caption"]
    page = write_report(gapped_run).read_text()
    assert "M<sub>r</sub> (MPa)" in page and "Response of the plastic strain" in page
    last = posted["metrics"]["cycles"][-1]
    assert f"{last['resilient_modulus_mpa']:.3f}" in page


def test_a_run_too_short_for_a_class_says_why():
    rows = [{"cycle": k, "plastic_axial_strain": 1e-4 * k} for k in range(4)]
    found = accumulation_class(rows)
    assert found["shakedown"] is None and "increment" in found["reason"]


def test_a_decelerating_power_law_is_plastic_creep():
    # eps = 1e-3 N^0.3: increments ~ N^-0.7, slope in [-1, 0]: range B
    rows = [{"cycle": k, "plastic_axial_strain": 0.0 if k == 0 else 1e-3 * k ** 0.3} for k in range(60)]
    found = accumulation_class(rows)["shakedown"]
    assert found["range"] == "B" and found["slope"] == pytest.approx(-0.7, abs=0.05)
