"""A monotonic (strain-controlled) compression on the real binary: the smoke specimen in the
periodic cell compressed 3 % at constant sigma3, its history in the cyclic columns, its strength
in metrics.json and the report (post.strength)."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from post.report import write_report
from post.rundir import write_metrics
from post.strength import friction_angle_deg
from srmgen import periodic
from srmgen.assess import TOLERANCE
from srmgen.runfolder import read_history
from support import assert_platen_covers_the_box

STRAIN_PERCENT = 3.0
RATE_PER_S = 0.2
SIGMA3_KPA = 50.0

pytestmark = pytest.mark.liggghts


def monotonic_edit(data: dict) -> None:
    """decks/smoke.toml as a monotonic compression (no cycles key: the stages follow from the strain)."""
    del data["cycles"]
    data["loading"] = {"kind": "monotonic", "confining_kpa": SIGMA3_KPA, "axial_strain_percent": STRAIN_PERCENT,
                       "strain_rate_per_s": RATE_PER_S}


@pytest.fixture(scope="module")
def monotonic_run(tmp_path_factory, periodic_run_from_deck) -> Path:
    """3 % strain at 0.2 /s in three 1 % stages, one rank (about 20 s of LIGGGHTS)."""
    return periodic_run_from_deck(tmp_path_factory.mktemp("monotonic"), "smoke.toml", "monotonic_periodic",
                                  monotonic_edit)


def test_monotonic_run_completes_at_constant_sigma3_and_speed(monotonic_run):
    summary = json.loads((monotonic_run / "summary.json").read_text())
    assert summary["status"] == "complete", summary["failure"]
    assert summary["cycles_done"] == 3 and summary["axial_amplitude_error_max"] is None
    assert summary["sigma3_error_max"] < TOLERANCE
    history = read_history(monotonic_run / "history.txt")
    # the cyclic periodic run's columns, in its order: every history reader works unchanged
    assert list(history.columns) == [name for name, _ in periodic.history_columns()]
    loading = history[history["cycle"] >= 1]
    assert set(loading["cycle"]) == {1, 2, 3}
    assert_platen_covers_the_box(loading)      # the box widens as the specimen dilates
    # strain control: the platen comes down at rate x nominal height (0.1 m) throughout
    speed = -np.polyfit(loading["time_s"], loading["height_m"], 1)[0]
    assert speed == pytest.approx(RATE_PER_S * 0.1, rel=0.01)
    h0 = history["height_m"].iloc[0]
    assert (h0 - loading["height_m"].iloc[-1]) / h0 == pytest.approx(STRAIN_PERCENT / 100, rel=0.05)
    # sigma3 held while the axial stress rises well above it (the specimen is sheared)
    assert np.median(np.abs(loading["sig_lateral_pa"] / (SIGMA3_KPA * 1e3) - 1.0)) < 0.01
    assert loading["sig_axial_pa"].max() > 1.5 * SIGMA3_KPA * 1e3


def test_strength_in_metrics_and_report(monotonic_run):
    metrics = json.loads(write_metrics(monotonic_run).read_text())
    figures = metrics["strength"]
    history = read_history(monotonic_run / "history.txt")
    loading = history[history["cycle"] >= 1]
    raw_peak = float(np.max(friction_angle_deg(loading["sig_axial_pa"], loading["sig_lateral_pa"])))
    # the peak is the smoothed curve's: at most the raw maximum, and near it
    assert raw_peak - 3.0 < figures["peak_friction_angle_deg"] <= raw_peak
    assert 1.5 < figures["peak_stress_ratio"] < 6.0
    assert 0 < figures["axial_strain_at_peak"] <= figures["final_axial_strain"]
    assert figures["critical_state_reached"] is False          # 3 % is short of a critical state
    assert -90 < figures["dilatancy_angle_at_peak_deg"] < 90
    page = write_report(monotonic_run).read_text()
    assert "Strength (monotonic compression)" in page and f"{figures['peak_friction_angle_deg']:.2f}" in page
