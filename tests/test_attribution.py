"""post.attribution on vectors whose answer is known in closed form."""
import numpy as np
import pandas as pd
import pytest

from post import attribution
from post.attribution import Points


def points(n_per_quantity=4, quantities=("plastic_axial_strain", "resilient_axial_strain")):
    q = np.repeat(quantities, n_per_quantity)
    cycle = np.tile(np.arange(1, n_per_quantity + 1, dtype=float), len(quantities))
    return Points(np.array(["s"] * len(q)), q, cycle, np.zeros(len(q)), np.zeros(len(q)))


def test_one_signature_explains_its_own_multiple_exactly():
    rng = np.random.default_rng(1)
    s = rng.normal(size=12)
    result = attribution.attribute(2.5 * s, {"a": s, "b": rng.normal(size=12)}, np.full(12, 0.2), replicates=3)
    top = result.ranking[0]
    assert top.effect == "a"
    assert top.scale == pytest.approx(2.5)
    assert top.explained_fraction == pytest.approx(1.0)
    assert result.missing_effect == "a"


def test_best_scale_minimises_the_t_deviance_like_a_brute_force_search():
    rng = np.random.default_rng(2)
    s = rng.normal(size=20)
    r = 1.7 * s + rng.standard_t(2, size=20)
    a = attribution.best_scale(r, s, dof=2.0)
    grid = np.linspace(0, 5, 50001)
    brute = grid[np.argmin([attribution.deviance(r - g * s, 2.0) for g in grid])]
    assert a == pytest.approx(brute, abs=2e-4)
    c = attribution.attribute(r, {"x": s}, np.ones(20), replicates=3).ranking[0]
    scale = np.sqrt(1 + 1 / 3)      # one specimen against the mean of three
    a_w = attribution.best_scale(r / scale, s / scale, dof=2.0)
    d0 = attribution.deviance(r / scale, 2.0)
    assert c.scale == pytest.approx(a_w)
    assert c.explained_fraction == pytest.approx((d0 - attribution.deviance((r - a_w * s) / scale, 2.0)) / d0)


def test_one_collapsed_point_does_not_outweigh_a_consistent_signal():
    """A specimen event 40 noise units off at one point, on top of an effect that shifts
    eight points by 6 units: the effect that explains the eight points ranks first, the one that
    only chases the outlier does not (a normal law would rank them the other way)."""
    n = 12
    r = np.zeros(n)
    r[:8] = -6.0
    r[10] = 40.0
    steady = np.zeros(n)
    steady[:8] = -6.0
    chaser = np.zeros(n)
    chaser[10] = 40.0
    result = attribution.attribute(r * np.sqrt(1 + 1 / 3), {"steady": steady * np.sqrt(1 + 1 / 3),
                                                            "chaser": chaser * np.sqrt(1 + 1 / 3)},
                                   np.ones(n), replicates=3)
    assert result.ranking[0].effect == "steady"
    assert (r[:8] ** 2).sum() < r[10] ** 2      # by chi-square the chaser would win


def test_an_effect_pointing_the_wrong_way_explains_nothing():
    s = np.ones(8)
    c = attribution.attribute(-3 * s, {"x": s}, np.ones(8), replicates=3).ranking[0]
    assert c.scale == 0.0 and c.explained_fraction == 0.0 and not c.significant


def test_pure_noise_is_not_above_the_noise_floor():
    rng = np.random.default_rng(3)
    n, k = 30, 3
    sigma = np.full(n, 2e-4)
    # one specimen against the mean of k others: variance sigma^2 (1 + 1/k)
    residual = rng.normal(size=n) * sigma * np.sqrt(1 + 1 / k)
    result = attribution.attribute(residual, {"x": rng.normal(size=n) * sigma * 10}, sigma, replicates=k)
    assert not result.above_noise and result.missing_effect is None
    assert result.chi2 == pytest.approx(float(((residual / (sigma * np.sqrt(1 + 1 / k))) ** 2).sum()))


def test_specimen_noise_pools_the_replicate_variance_per_quantity():
    pts = points()
    replicates = np.array([[0, 0, 0, 0, 1, 1, 1, 1], [2, 2, 2, 2, 1, 3, 1, 3]], dtype=float)
    sigma = attribution.specimen_noise(pts, replicates)
    # plastic: every point varies by 2 (variance 2), resilient: half vary by 0, half by 2 (mean variance 1)
    np.testing.assert_allclose(sigma, [np.sqrt(2)] * 4 + [1.0] * 4)


def test_simulated_values_interpolate_in_n_and_stop_at_the_runs_range():
    pts = Points(np.array(["s"] * 3), np.array(["porosity"] * 3), np.array([0.5, 1.5, 9.0]), np.zeros(3),
                 np.zeros(3))
    cycles = pd.DataFrame({"cycle": [0.0, 1.0, 2.0], "porosity": [0.40, 0.38, 0.37]})
    values = attribution.simulated_at(pts, cycles)
    np.testing.assert_allclose(values[:2], [0.39, 0.375])
    assert np.isnan(values[2])
