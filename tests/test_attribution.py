"""post.attribution on vectors whose answer is known: Gaussian draws from a known covariance."""
import math
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from post import attribution
from post.attribution import NoiseModel, Points, Signature

CYCLES = np.arange(1, 21, dtype=float)
QUANTITIES = ("plastic_axial_strain", "resilient_axial_strain")


def points(cycles=CYCLES, quantities=QUANTITIES):
    q = np.repeat(quantities, len(cycles))
    cycle = np.tile(cycles, len(quantities))
    return Points(np.array(["s"] * len(q)), q, cycle, np.zeros(len(q)), np.zeros(len(q)))


def correlated(pts, sd, length, size, rng):
    """``size`` draws (size, n): per quantity exp(-|ln N_i - ln N_j| / length) correlation, sd per point."""
    out = np.zeros((size, len(pts)))
    for idx in pts.blocks():
        x = np.log(pts.cycle[idx])
        cov = np.outer(sd[idx], sd[idx]) * np.exp(-np.abs(x[:, None] - x[None, :]) / length)
        out[:, idx] = rng.multivariate_normal(np.zeros(len(idx)), cov, size=size)
    return out


def signature(effect, pts, shape, nodes=(0.1, 0.2, 0.4), neutral=0.0, seeds=2, noise=0.0, rng=None):
    """A signature linear in its parameter: value(theta) = theta * shape (per point)."""
    values = {t: np.array([t * shape + (noise * rng.normal(size=len(pts)) if noise else 0.0) for _ in range(seeds)])
              for t in nodes}
    paired = {t: np.zeros((seeds, len(pts))) for t in nodes}
    return Signature.from_runs(effect, "theta", pts, values, paired, neutral, np.full(len(pts), 1e-12))


def test_the_correlation_length_of_the_replicates_is_recovered():
    rng = np.random.default_rng(3)
    pts = points()
    for length in (0.3, 2.0, 10.0):
        replicates = correlated(pts, np.full(len(pts), 1.0), length, 40, rng)
        model = NoiseModel.from_replicates(pts, replicates)
        for fitted in model.length.values():
            assert length / 2 <= fitted <= 2 * length, (length, model.length)
        np.testing.assert_allclose(model.sd, 1.0, rtol=0.35)


def test_a_signature_is_linear_between_its_nodes_zero_at_neutral_and_never_extrapolated():
    pts = points()
    shape = np.linspace(1.0, 2.0, len(pts))
    sig = signature("a", pts, shape)
    np.testing.assert_allclose(sig.nodes, [0.0, 0.1, 0.2, 0.4])
    np.testing.assert_allclose(sig.at(0.0)[0], 0.0)
    np.testing.assert_allclose(sig.at(0.05)[0], 0.05 * shape)
    np.testing.assert_allclose(sig.at(0.3)[0], 0.3 * shape)
    np.testing.assert_allclose(sig.at(4.0)[0], 0.4 * shape)           # clipped at the outermost run
    grid = sig.grid(7)                                                 # two grid steps per segment
    np.testing.assert_allclose(grid, [0.0, 0.05, 0.1, 0.15, 0.2, 0.3, 0.4])


@pytest.mark.parametrize("seeds", [2, 4])
def test_a_signature_carries_the_variance_of_another_specimens_response(seeds):
    rng = np.random.default_rng(5)
    pts = points()
    sig = signature("a", pts, np.ones(len(pts)), seeds=seeds, noise=0.5, rng=rng)
    # a new specimen scatters about the mean of m by 0.25 (1 + 1/m); the smoothing along the curve
    # averages the per-point estimate over about three points
    expected = 0.25 * (1 + 1 / seeds)
    assert 0.4 * expected < float(np.median(sig.variance[1:])) < 2.0 * expected
    assert np.all(sig.variance[0] == 0)                                # the neutral node is exact
    # independently: each node's variance is the smoothed variance of its runs times (1 + 1/m)
    runs = {t: np.array([t * np.ones(len(pts)) + 0.5 * rng.normal(size=len(pts)) for _ in range(seeds)])
            for t in (0.1, 0.2, 0.4)}
    again = Signature.from_runs("a", "theta", pts, runs, {t: np.zeros((seeds, len(pts))) for t in runs}, 0.0,
                                np.full(len(pts), 1e-12))
    for j, t in enumerate((0.1, 0.2, 0.4), start=1):
        np.testing.assert_allclose(again.variance[j],
                                   attribution.smoothed_variance(pts, runs[t]) * (1 + 1 / seeds), rtol=1e-12)


def test_a_signatures_variance_shares_the_curves_correlation():
    """The extra variance enters each curve's covariance as sqrt(v_i v_j) R_ij: the Gaussian density
    then equals scipy's with that covariance, and a whole-curve offset costs less than on the diagonal."""
    rng = np.random.default_rng(11)
    pts = points()
    noise = replace(NoiseModel.from_replicates(pts, correlated(pts, np.full(len(pts), 1.0), 5.0, 6, rng)), dof=None)
    extra = np.full(len(pts), 4.0)
    x = np.full(len(pts), 3.0)                                        # one smooth offset of both curves
    expected = 0.0
    for idx, cov, corr in zip(noise.blocks, noise.covariances, noise.correlations):
        expected += stats.multivariate_normal(np.zeros(len(idx)), cov + 4.0 * corr).logpdf(x[idx])
    assert noise.log_likelihood(x, extra) == pytest.approx(expected, rel=1e-9)
    diagonal = sum(stats.multivariate_normal(np.zeros(len(idx)), cov + 4.0 * np.eye(len(idx))).logpdf(x[idx])
                   for idx, cov in zip(noise.blocks, noise.covariances))
    assert noise.log_likelihood(x, extra) > diagonal


# two effects of different shapes: one grows along both curves, one shifts the second curve only
SHAPES = {"a": np.tile(np.linspace(4.0, 12.0, len(CYCLES)), 2),
          "b": np.concatenate([np.zeros(len(CYCLES)), np.full(len(CYCLES), 15.0)])}


def _case(rng, pts, hidden, theta, k=4, sd=1.0, length=2.0):
    sigs = tuple(signature(e, pts, shape) for e, shape in SHAPES.items())
    sds = np.full(len(pts), sd)
    replicates = correlated(pts, sds, length, k, rng)
    truth = correlated(pts, sds, length, 1, rng)[0]
    if hidden:
        truth = truth + theta * SHAPES[hidden]
    return attribution.attribute(pts, truth, replicates, sigs)


@pytest.mark.slow  # 8-16 s: with the null-case check, the fast tier's largest
def test_a_hidden_effect_inside_its_range_is_named_with_its_parameter():
    """Eight draws (replicates, measured specimen) per hidden effect: nearly always named, its
    parameter near the truth, with a confidence that is not a guess."""
    rng = np.random.default_rng(11)
    pts = points()
    for hidden, theta in (("a", 0.3), ("b", 0.35)):
        results = [_case(rng, pts, hidden, theta) for _ in range(8)]
        right = [r for r in results if r.missing_effect == hidden]
        assert len(right) >= 7, [[(m.name, round(m.posterior, 2)) for m in r.models[:2]] for r in results]
        for r in right:
            top = next(c for c in r.ranking if c.effect == hidden)
            assert abs(top.value - theta) <= 0.15 and top.resolvable and top.significant
        assert np.mean([r.confidence for r in right]) > 0.7


@pytest.mark.slow  # 22 s idle: the fast tier's largest single test
def test_noise_alone_is_rarely_taken_for_an_effect():
    """Forty null cases drawn from the noise model itself: the baseline wins nearly always,
    and never with a confident wrong claim."""
    rng = np.random.default_rng(12)
    pts = points()
    claims = [_case(rng, pts, None, 0.0) for _ in range(40)]
    wrong = [r for r in claims if r.missing_effects]
    assert len(wrong) <= 4
    assert all(r.confidence < 0.9 for r in wrong)


def test_two_effects_together_are_found_as_a_pair():
    rng = np.random.default_rng(13)
    pts = points()
    sigs = tuple(signature(e, pts, shape) for e, shape in SHAPES.items())
    found = []
    for _ in range(6):
        replicates = correlated(pts, np.ones(len(pts)), 2.0, 4, rng)
        truth = correlated(pts, np.ones(len(pts)), 2.0, 1, rng)[0] + 0.3 * SHAPES["a"] + 0.3 * SHAPES["b"]
        result = attribution.attribute(pts, truth, replicates, sigs)
        found.append(set(result.missing_effects) == {"a", "b"} and result.missing_effect in ("a", "b"))
    assert sum(found) >= 4            # the bar for two effects: both found in 2 of 3


def test_points_of_one_curve_are_not_counted_as_independent():
    """A whole curve shifted by one specimen sd is one sd of evidence when the curve is one rigid
    mode (long correlation), twenty when its points are independent."""
    rng = np.random.default_rng(14)
    pts = points(quantities=("plastic_axial_strain",))
    shift = np.ones(len(pts))
    rigid = NoiseModel.from_replicates(pts, correlated(pts, np.ones(len(pts)), 50.0, 60, rng))
    loose = NoiseModel.from_replicates(pts, correlated(pts, np.ones(len(pts)), 0.05, 60, rng))
    assert rigid.whitened_norm2(shift) < 3.0
    assert loose.whitened_norm2(shift) > 10.0


def test_overconfidence_the_noise_model_misses_is_measured_by_leaving_replicates_out():
    """Replicates whose four quantities move together (a correlation the per-curve model ignores, so
    it counts one specimen's shift four times) along a candidate's signature make the leave-one-out
    ratios large: misspecification well above 1, and above that of honest replicates."""
    rng = np.random.default_rng(15)
    pts = points(quantities=("plastic_axial_strain", "resilient_axial_strain", "volumetric_strain", "porosity"))
    shape = np.ones(len(pts))
    sigs = (signature("a", pts, shape, nodes=(1.0, 2.0, 4.0, 8.0)),)
    common = 2.0 * np.where(np.arange(8) % 2, 1.0, -1.0)[:, None] * shape     # +-2 sd, all curves at once
    replicates = common + 0.05 * rng.normal(size=(8, len(pts)))
    temper = attribution.tempering(pts, replicates, sigs)
    assert len(temper.loo_statistics) == 8
    assert temper.misspecification > 1.5
    honest = correlated(pts, np.ones(len(pts)), 50.0, 8, rng)
    assert attribution.tempering(pts, honest, sigs).misspecification < temper.misspecification


def test_specimen_noise_smooths_the_replicate_variance_along_each_curve():
    pts = points(cycles=np.array([1.0, 1.0, 1.0, 1.0]))        # one cycle: the smoothing averages all
    replicates = np.array([[0, 0, 0, 0, 1, 1, 1, 1], [2, 2, 2, 2, 1, 3, 1, 3]], dtype=float)
    sigma = attribution.specimen_noise(pts, replicates)
    # plastic: every point varies by 2 (variance 2), resilient: half vary by 0, half by 2 (mean variance 1)
    np.testing.assert_allclose(sigma, [math.sqrt(2)] * 4 + [1.0] * 4)


def test_simulated_values_interpolate_in_n_and_stop_at_the_runs_range():
    pts = Points(np.array(["s"] * 3), np.array(["porosity"] * 3), np.array([0.5, 1.5, 9.0]), np.zeros(3),
                 np.zeros(3))
    cycles = pd.DataFrame({"cycle": [0.0, 1.0, 2.0], "porosity": [0.40, 0.38, 0.37]})
    values = attribution.simulated_at(pts, cycles)
    np.testing.assert_allclose(values[:2], [0.39, 0.375])
    assert np.isnan(values[2])


def test_a_signature_that_varies_between_specimens_is_claimable_over_less_of_its_range():
    """claimable_range draws specimens showing the effect, the signature's own variance in their
    response: the same mean response, scattering +-50 % between specimens, is claimable from a
    larger value on."""
    rng = np.random.default_rng(21)
    pts = points()
    noise = NoiseModel.from_replicates(pts, correlated(pts, np.full(len(pts), 1.0), 2.0, 4, rng))
    exact = signature("a", pts, SHAPES["a"])                            # no scatter between specimens
    spans = []
    for scatter in (0.0, 0.5):
        sig = replace(exact, variance=(scatter * exact.mean) ** 2)
        spans.append(attribution.claimable_range(noise, sig, 1.0, attribution._domain(noise, (sig,), 1.0, pairs=False)))
    assert spans[0] is not None and spans[1] is not None
    assert spans[1][0] > spans[0][0] and spans[1][1] <= spans[0][1]


def test_at_a_resolvable_value_five_specimens_in_six_get_the_effect_named():
    """The claim rate claimable_range measures (30 specimens a value, weighed all at once) is the
    one the diagnosis' own weighing gives, one specimen at a time, on 300 fresh specimens: at the
    smallest resolvable value at least 5 in 6 (less the draws' errors), at the checked value below
    it fewer."""
    rng = np.random.default_rng(5)
    pts = points()
    noise = NoiseModel.from_replicates(pts, correlated(pts, np.full(len(pts), 1.0), 2.0, 4, rng))
    plain = signature("a", pts, SHAPES["a"])
    sigs = (replace(plain, variance=(0.3 * plain.mean) ** 2), signature("b", pts, SHAPES["b"]))
    domain = attribution._domain(noise, sigs, 1.0, pairs=True)
    low, _ = attribution.claimable_range(noise, sigs[0], 1.0, domain)
    grid = domain.single_grids["a"]
    checked = attribution.claim_check_values(grid)
    below = checked[checked < low]
    assert len(below), "the smallest checked value is resolvable: nothing to compare with"

    def claim_rate(theta, draws=300):
        s, v = sigs[0].at(theta)
        named = 0
        for _ in range(draws):
            e = np.zeros(len(pts))
            for idx, cov in zip(noise.blocks, noise._covariances(v)):
                e[idx] = rng.multivariate_normal(np.zeros(len(idx)), cov)
            models, _ = attribution._weigh(noise, s + e, sigs, 1.0, domain, exact=False)
            named += sum(m.posterior for m in models if "a" in m.effects) >= attribution.CLAIM_LEVEL
        return named / draws

    # 2 sigma of 300 draws, and as much again for the 30 draws the range was judged on
    margin = 2 * math.sqrt(attribution.CLAIM_RATE * (1 - attribution.CLAIM_RATE) / 300)
    slack = 2 * math.sqrt(attribution.CLAIM_RATE * (1 - attribution.CLAIM_RATE) / attribution.CLAIM_CHECK_DRAWS)
    assert claim_rate(low) >= attribution.CLAIM_RATE - margin - slack
    assert claim_rate(below[-1]) < attribution.CLAIM_RATE + margin


def _interaction(pts, mean, seeds=2, at=(0.4, 0.4)):
    zero = np.zeros((seeds, len(pts)))
    return attribution.Interaction.from_runs(("a", "b"), at, pts, np.tile(mean, (seeds, 1)), zero, zero, zero,
                                             np.full(len(pts), 1e-12))


def test_an_interaction_is_the_joint_runs_departure_from_the_sum_exact_where_measured():
    """Interaction.from_runs: per specimen joint - first - second + baseline; in a pair's table the
    sum of the signatures plus the departure times the product of both sizes relative to theirs
    where it was measured: all of it at the top values, half with one effect at half its top,
    nothing with one absent."""
    rng = np.random.default_rng(2)
    pts = points()
    joint, first, second, base = (rng.normal(size=(3, len(pts))) for _ in range(4))
    inter = attribution.Interaction.from_runs(("a", "b"), (0.4, 0.4), pts, joint, first, second, base,
                                              np.ones(len(pts)))
    departures = joint - first - second + base
    np.testing.assert_allclose(inter.mean, departures.mean(axis=0))
    np.testing.assert_allclose(inter.variance, attribution.smoothed_variance(pts, departures) * (1 + 1 / 3))
    sigs = tuple(signature(e, pts, shape) for e, shape in SHAPES.items())
    noise = NoiseModel.from_replicates(pts, correlated(pts, np.full(len(pts), 1.0), 2.0, 4, rng))
    extra = np.linspace(-3.0, 5.0, len(pts))
    departure = _interaction(pts, extra)
    _, means, variances = attribution._grid_table(sigs, [np.array([0.4, 0.2, 0.0]), np.array([0.4])], noise,
                                                  departure)
    sum_at = lambda ta, tb: ta * SHAPES["a"] + tb * SHAPES["b"]  # noqa: E731
    np.testing.assert_allclose(means[0], sum_at(0.4, 0.4) + extra)
    np.testing.assert_allclose(means[1], sum_at(0.2, 0.4) + 0.5 * extra)
    np.testing.assert_allclose(means[2], sum_at(0.0, 0.4))
    np.testing.assert_allclose(variances[0] - variances[2], departure.variance, atol=1e-9)


def test_an_effect_masked_by_another_is_not_resolvable_beside_it():
    """b alone is resolvable at its top value; measured together with a, the joint runs show a's
    response only (the interaction cancels b's): claim_rates says b is not resolvable beside a.
    On specimens of that pair the diagnosis with the interaction is undecided about b (a and a+b
    look the same), where the sum of the signatures would say b is absent though it acts."""
    rng = np.random.default_rng(8)
    pts = points()
    sigs = tuple(signature(e, pts, shape) for e, shape in SHAPES.items())
    replicates = correlated(pts, np.full(len(pts), 1.0), 2.0, 4, rng)
    masking = (_interaction(pts, -0.4 * SHAPES["b"]),)
    temper = attribution.tempering(pts, replicates, sigs)
    both = {"a": 0.4, "b": 0.4}
    summed = attribution.claim_rates(pts, replicates, sigs, both, temper=temper)
    assert min(summed.values()) >= attribution.CLAIM_RATE, summed
    masked = attribution.claim_rates(pts, replicates, sigs, both, masking, temper=temper)
    assert masked["a"] >= attribution.CLAIM_RATE and masked["b"] < 1 - attribution.CLAIM_RATE, masked
    alone = attribution.claim_rates(pts, replicates, sigs, {"b": 0.4}, masking, temper=temper)
    assert alone["b"] >= attribution.CLAIM_RATE, alone
    assert len(attribution.weighed_pairs(pts, replicates, sigs, temper.phi)) == 1

    noise = NoiseModel.from_replicates(pts, replicates)

    def presence_of_b(interactions):
        """attribute's weighing of every model (its ranking's confidence), without its range checks"""
        residual = 0.4 * SHAPES["a"] + correlated(pts, np.full(len(pts), 1.0), 2.0, 1, rng)[0]
        domain = attribution._domain(noise, sigs, temper.phi, True, interactions)
        models, _ = attribution._weigh(noise, residual, sigs, temper.phi, domain)
        assert attribution._presence(models, "a") >= attribution.CLAIM_LEVEL
        return attribution._presence(models, "b")

    measured = np.median([presence_of_b(masking) for _ in range(20)])
    assumed = np.median([presence_of_b(()) for _ in range(20)])
    assert 0.2 < measured < 0.8 and assumed < 0.1, (measured, assumed)
