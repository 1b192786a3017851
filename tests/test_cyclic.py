"""post.cyclic: resilient modulus and damping ratio against closed forms, on histories sampled like the deck's.

The deck samples its history every 561 of the 28082 steps of a cycle of the
diagnosis-scale case (``history_every``, ``steps_per_cycle`` in its deck):
50.06 samples per cycle, the first one part of an interval into cycle 1, the
phase creeping from cycle to cycle. The synthetic histories below are
sampled the same way.

Discretisation error allowed, from the sampling alone (n = 50.06 samples
per cycle, derivation in each test):

* a range (max - min) read from samples misses the peak by at most half an
  interval: relative error <= 1 - cos(pi / n) = 0.20 %; M_r is a ratio of two
  such ranges, so within 0.20 % of the truth either way;
* the polygon through n points of an ellipse has (n / 2 pi) sin(2 pi / n)
  = 1 - 0.26 % of its area, and the stored energy uses both ranges: D is
  within -0.26 % .. +0.14 % (relative);
* the drift removal interpolates the strain linearly at the cycle's ends:
  an error of at most eps_a w^2 dt^2 / 4 in the drift, which adds at most
  pi / (2 n^2) = 6.3e-4 to D (absolute).
"""
import math

import numpy as np
import pandas as pd
import pytest

from post import cyclic
from srmgen.runfolder import read_history

F_HZ = 10.0
PER_CYCLE = 28082 / 561             # samples per cycle, as the diagnosis-scale deck samples
FIRST = 0.94                        # the first sample, in sampling intervals after t = 0
H0, A0, SIG3 = 0.1, 0.0019, 200e3   # m, m^2, Pa
Q_AMP = 60e3                        # Pa: the deviator goes 0 .. 2 Q_AMP (haversine from sigma3)
RANGE_RTOL = 1 - math.cos(math.pi / PER_CYCLE)                           # 0.20 %
POLYGON = PER_CYCLE / (2 * math.pi) * math.sin(2 * math.pi / PER_CYCLE)   # 0.9974
DRIFT_ATOL = math.pi / (2 * PER_CYCLE ** 2)                               # 6.3e-4


def sample_times(cycles: int, per_cycle: float = PER_CYCLE) -> np.ndarray:
    interval = 1.0 / (F_HZ * per_cycle)
    # every sample before the end of the last cycle, as the deck prints them
    return (FIRST + np.arange(math.ceil(cycles * per_cycle - FIRST))) * interval


def history(t, q, axial, lateral) -> pd.DataFrame:
    """A history table of the deck's columns: deviator q (Pa), axial and lateral strain at times t.

    The strains are those of the first sample's state (the reference), so the
    table's heights and areas are exactly H0 (1 - eps_a), A0 (1 - eps_l)^2.
    """
    axial, lateral = axial - axial[0], lateral - lateral[0]
    height, area = H0 * (1 - axial), A0 * (1 - lateral) ** 2
    volume = height * area
    solid = 0.6 * volume[0]
    return pd.DataFrame({"step": np.arange(len(t)) * 561, "time_s": t,
                         "cycle": np.floor(t * F_HZ).astype(int) + 1, "height_m": height, "area_m2": area,
                         "volume_m3": volume, "porosity": 1 - solid / volume, "sig_axial_pa": SIG3 + q,
                         "sig_lateral_pa": np.full_like(t, SIG3), "sig1_target_pa": SIG3 + q})


def haversine(t) -> np.ndarray:
    return Q_AMP * (1 - np.cos(2 * np.pi * F_HZ * t))


def viscoelastic(cycles, modulus, delta, drift_per_cycle=0.0, per_cycle=PER_CYCLE) -> pd.DataFrame:
    """q = Q_AMP (1 - cos wt); eps = (Q_AMP / |E*|)(1 - cos(wt - delta)) + a ratchet linear in time."""
    t = sample_times(cycles, per_cycle)
    w = 2 * np.pi * F_HZ
    eps = Q_AMP / modulus * (1 - np.cos(w * t - delta)) + drift_per_cycle * F_HZ * t
    return history(t, haversine(t), eps, np.zeros_like(t))


def test_a_linear_elastic_column_has_its_young_modulus_and_no_damping():
    e, nu = 150e6, 0.3
    t = sample_times(6)
    q = haversine(t)
    # sigma3 is constant, so d eps_a = dq / E and d eps_l = -nu dq / E (Hooke in triaxial symmetry)
    table = cyclic.cycle_table(history(t, q, q / e, -nu * q / e), F_HZ)
    assert table["N"].tolist() == [1, 2, 3, 4, 5, 6]      # the last cycle ends past the last sample, and counts
    # both ranges come from the same samples of one line: exact whatever the sampling
    np.testing.assert_allclose(table["resilient_modulus_mpa"], e / 1e6, rtol=1e-9)
    # the loop has no area; the drift removal may add at most DRIFT_ATOL (module docstring)
    assert np.all(np.abs(table["damping_ratio"]) <= DRIFT_ATOL)
    # nothing permanent: the reference and each minimum sample lie within one interval of a stress minimum,
    # where the strain is within (Q_AMP / E)(1 - cos(w dt)) of zero
    assert np.all(np.abs(table["plastic_axial_strain"]) <= Q_AMP / e * (1 - math.cos(2 * math.pi / PER_CYCLE)))


def test_lateral_and_volumetric_strain_of_the_elastic_column():
    e, nu = 150e6, 0.25
    t = sample_times(2)
    q = haversine(t)
    sample = cyclic.strains(history(t, q, q / e, -nu * q / e))
    axial, lateral = sample["axial_strain"].to_numpy(), sample["lateral_strain"].to_numpy()
    np.testing.assert_allclose(lateral[1:], -nu * axial[1:], rtol=1e-9)
    np.testing.assert_allclose(1 - sample["volumetric_strain"], (1 - axial) * (1 - lateral) ** 2, rtol=1e-12)
    np.testing.assert_allclose(sample["q_kpa"], q / 1e3, rtol=1e-9)
    np.testing.assert_allclose(sample["p_kpa"], (SIG3 + q / 3) / 1e3, rtol=1e-12)


@pytest.mark.parametrize("delta", [0.05, 0.2, 0.5])
def test_a_viscoelastic_loop_has_modulus_e_star_and_damping_half_sin_delta(delta):
    modulus = 80e6
    table = cyclic.cycle_table(viscoelastic(5, modulus, delta), F_HZ)
    assert len(table) == 5
    m_r = table["resilient_modulus_mpa"].to_numpy() * 1e6
    # each range within RANGE_RTOL below the truth: their ratio within that either way
    assert np.all(np.abs(m_r / modulus - 1) <= RANGE_RTOL)
    exact = math.sin(delta) / 2
    d = table["damping_ratio"].to_numpy()
    low, high = exact * POLYGON - DRIFT_ATOL, exact * POLYGON / (1 - RANGE_RTOL) ** 2 + DRIFT_ATOL
    assert np.all((d >= low) & (d <= high)), (d, low, high)
    # the loop area over the cycle is pi q_a eps_a sin(delta), q_a = Q_AMP, eps_a = Q_AMP / |E*|
    np.testing.assert_allclose(table["dissipated_energy_j_m3"], math.pi * Q_AMP ** 2 / modulus * math.sin(delta),
                               rtol=1 - POLYGON + 2 * DRIFT_ATOL / exact)


def test_the_discretisation_error_falls_as_the_square_of_the_sampling():
    # the error is the sampling's, not a bias: 8x the samples, about 1/64 the error
    exact = math.sin(0.3) / 2
    coarse = cyclic.cycle_table(viscoelastic(3, 80e6, 0.3), F_HZ)["damping_ratio"]
    fine = cyclic.cycle_table(viscoelastic(3, 80e6, 0.3, per_cycle=8 * PER_CYCLE), F_HZ)["damping_ratio"]
    coarse_error, fine_error = np.abs(coarse - exact).max(), np.abs(fine - exact).max()
    assert coarse_error > 1e-5 and fine_error < coarse_error / 20


def test_ratcheting_is_plastic_strain_not_loop_area():
    delta, ratchet = 0.2, 2e-4           # 2e-4 per cycle: comparable to the loop's width
    table = cyclic.cycle_table(viscoelastic(6, 80e6, delta, drift_per_cycle=ratchet), F_HZ)
    exact = math.sin(delta) / 2
    # without the drift removal the loop would gain q_a * ratchet / (4 pi W_s) = 0.042 of D (a 40 % error)
    d = table["damping_ratio"].to_numpy()
    assert np.all(np.abs(d - exact) <= exact * (1 - POLYGON) + exact * 2 * RANGE_RTOL + DRIFT_ATOL)
    # the plastic strain grows by the ratchet per cycle (read at the minimum sample: +- one interval of it)
    steps = np.diff(table["plastic_axial_strain"].to_numpy())
    np.testing.assert_allclose(steps, ratchet, rtol=1.5 / PER_CYCLE)


def test_loop_and_pq_path_are_the_samples_of_the_cycle():
    frame = viscoelastic(3, 80e6, 0.2)
    second = cyclic.loop(frame, 2, F_HZ)
    inside = (frame["time_s"] >= 0.1) & (frame["time_s"] < 0.2)
    assert len(second) == inside.sum() and len(second) in (50, 51)
    np.testing.assert_allclose(second["q_kpa"], haversine(frame["time_s"][inside].to_numpy()) / 1e3, rtol=1e-12)
    path = cyclic.pq_path(frame)
    assert len(path) == len(frame)
    # sigma3 fixed: the path is the line q = 3 (p - sigma3)
    np.testing.assert_allclose(path["q_kpa"], 3 * (path["p_kpa"] - SIG3 / 1e3), atol=1e-9)


def test_an_unfinished_last_cycle_is_left_out():
    frame = viscoelastic(4, 80e6, 0.2)
    cut = frame[frame["time_s"] < 0.35]           # half of cycle 4
    assert cyclic.cycle_table(cut, F_HZ)["N"].tolist() == [1, 2, 3]


def test_the_reference_runs_cycles_agree_with_their_metrics(repo):
    # a real history: the deck's own samples; the plastic strain of metrics.json is measured from the
    # cycle-0 dump, this one from the first history sample, so they differ by the strain between the two
    folder = repo / "runs" / "reference" / "diagnose_smoke"
    table = cyclic.cycle_table(read_history(folder / "history.txt"), F_HZ)
    metrics = pd.read_json(folder / "metrics.json", typ="series")["cycles"]
    rows = {r["cycle"]: r for r in metrics}
    assert table["N"].tolist() == [1, 2, 3]
    for row in table.itertuples():
        assert row.resilient_axial_strain == pytest.approx(rows[row.N]["resilient_axial_strain"], rel=0.01)
    offset = table["plastic_axial_strain"].to_numpy() - [rows[n]["plastic_axial_strain"] for n in (1, 2, 3)]
    assert np.ptp(offset) < 2e-5               # one offset for all cycles
    assert np.all(table["resilient_modulus_mpa"].between(1, 100))      # a loose sphere packing at 200 kPa
    assert np.all(table["damping_ratio"].between(0.001, 0.2))
