"""The accuracy benchmark's reliability table: binning, the hit rate's interval, the held-out check,
the scoring rule, the shipped table and the sentence a diagnosis quotes from it."""
import json

import numpy as np
import pytest

from post import reliability
from srmgen import diagnose

from test_diagnose_statement import diagnosis


def test_verdicts_are_binned_by_stated_confidence_with_one_closed_at_one():
    rows = [{"confidence": c, "right": r} for c, r in
            [(0.2, True), (0.75, False), (0.8, True), (0.89, True), (0.9, True), (0.97, False), (1.0, True),
             (0.999, True)]]
    bins = {b.label(): b for b in reliability.table(rows)}
    # by hand: [0, .5) one right; [.75, .9) three, two right; [.9, .97) one; [.97, 1] three, two right
    assert sorted(bins) == ["0-50 %", "75-90 %", "90-97 %", "97-100 %"]
    assert (bins["75-90 %"].verdicts, bins["75-90 %"].right) == (3, 2)
    assert bins["75-90 %"].stated == pytest.approx((0.75 + 0.8 + 0.89) / 3)
    assert (bins["97-100 %"].verdicts, bins["97-100 %"].right) == (3, 2)
    assert (bins["90-97 %"].verdicts, bins["0-50 %"].verdicts) == (1, 1)


def _beta_quantile(q, a, b):
    """Quantile of Beta(a, b) by integrating its density on a fine grid (independent of scipy.stats)."""
    x = np.linspace(0.0, 1.0, 400_001)[1:-1]
    log_pdf = (a - 1) * np.log(x) + (b - 1) * np.log1p(-x)
    pdf = np.exp(log_pdf - log_pdf.max())
    cdf = np.cumsum(pdf)
    cdf /= cdf[-1]
    return float(np.interp(q, cdf, x))


@pytest.mark.parametrize("right, verdicts", [(9, 15), (1, 4), (17, 18)])
def test_the_interval_is_the_jeffreys_one(right, verdicts):
    b = reliability.Bin(0.75, 0.9, verdicts, right, 0.85)
    lo, hi = b.interval(0.9)
    assert lo == pytest.approx(_beta_quantile(0.05, right + 0.5, verdicts - right + 0.5), abs=2e-4)
    assert hi == pytest.approx(_beta_quantile(0.95, right + 0.5, verdicts - right + 0.5), abs=2e-4)
    assert lo < b.hit_rate < hi
    assert reliability.Bin(0.9, 1.0, 5, 5, 0.99).interval()[1] == 1.0


def test_each_draw_is_given_the_hit_rate_the_others_measured():
    draws = {"a": [{"confidence": 0.8, "right": True}, {"confidence": 0.99, "right": True}],
             "b": [{"confidence": 0.85, "right": False}, {"confidence": 0.8, "right": False},
                   {"confidence": 0.6, "right": True}]}
    held = reliability.held_out(draws)
    by = {(r["stated"], r["right"]): r["confidence"] for r in held}
    assert by[(0.8, True)] == pytest.approx((0 + 0.5) / (2 + 1))       # b's 75-90 % bin: 0 of 2
    assert by[(0.99, True)] == 0.5                                      # b has no verdict at 97-100 %
    assert by[(0.85, False)] == pytest.approx((1 + 0.5) / (1 + 1))     # a's 75-90 % bin: 1 of 1
    assert by[(0.6, True)] == 0.5


@pytest.mark.parametrize("verdicts, truth, acting, right", [
    ([], [], [], True), (["cohesion"], [], [], False),
    ([], ["rolling_resistance"], [], True),                       # below its resolvable range: none is right
    (["rolling_resistance"], ["rolling_resistance"], [], True),   # ... and so is naming it
    (["cohesion"], ["cohesion", "soil_softening"], ["cohesion", "soil_softening"], False),
    (["cohesion", "soil_softening"], ["cohesion", "soil_softening"], ["cohesion", "soil_softening"], True),
    (["cohesion", "fouling_lubrication"], ["cohesion"], ["cohesion"], False),
])
def test_the_scoring_rule(verdicts, truth, acting, right):
    assert reliability.is_right(verdicts, truth, acting) is right


def test_the_shipped_table_holds_the_verdicts_its_provenance_counts():
    data = json.loads(diagnose.RELIABILITY_FILE.read_text())
    table = reliability.Measured.from_json(data)
    assert sum(b.verdicts for b in table.bins) == data["provenance"]["verdicts"]
    assert sum(d["cases"] for d in data["provenance"]["draws"]) == data["provenance"]["verdicts"]
    assert len(data["provenance"]["draws"]) >= 3 and data["provenance"]["commit"]
    for b in table.bins:
        assert 0 <= b.right <= b.verdicts and b.lo <= b.stated <= b.hi
    edges = [b.lo for b in table.bins] + [table.bins[-1].hi]
    assert edges == sorted(edges) and set(edges) <= set(reliability.BINS)


def test_a_diagnosis_quotes_the_bin_of_its_own_confidence():
    d = diagnosis(0.05, {"cohesion": 0.86, "soil_softening": 0.05})
    b = reliability.load(diagnose.RELIABILITY_FILE).bin_for(d.attribution.confidence)
    assert b.contains(0.86)
    text = d.statement()
    assert f"verdicts stated at {b.label()} were right in {b.right} of {b.verdicts}" in text
    assert d.to_json()["confidence_measured"]["right"] == b.right
