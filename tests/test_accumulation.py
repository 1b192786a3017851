"""post.accumulation on synthetic strain histories of known law, parameters and noise.

Every data set is drawn from a seeded generator, so each number asserted is
fixed; the bounds are what the statistics allow (stated at each test), not
fitted to the draws.
"""
import math

import numpy as np
import pytest

from post import accumulation as acc
from srmgen.errors import InputError

N = np.arange(1, 151, dtype=float)
NOISE = 2e-5
#: (law, parameters) with strains of a DEM run's size: 1e-3 .. 5e-3 over 150 cycles
TRUE = {"logarithmic": (1e-3, 4e-4), "power": (1e-3, 0.3), "shakedown": (2e-3, 1e-3, 0.8)}


def law_value(law, theta, cycles, first_cycle=acc.DEFAULT_FIRST_CYCLE):
    return acc._value(acc.LAW[law], np.asarray(cycles, dtype=float), np.array(theta, dtype=float), first_cycle)


def run(law, theta, rng, noise=NOISE, cycles=N):
    return cycles, law_value(law, theta, cycles) + rng.normal(0.0, noise, len(cycles))


@pytest.mark.parametrize("law", acc.LAWS)
def test_a_fit_recovers_the_parameters_that_made_the_data(law):
    rng = np.random.default_rng(11)
    fitted = acc.fit([run(law, TRUE[law], rng)], law)
    sd = np.sqrt(np.diag(fitted.covariance))
    for (name, value), truth, s in zip(fitted.parameters.items(), TRUE[law], sd):
        assert abs(value - truth) <= 4 * s, (name, value, truth, s)         # within the stated uncertainty
        assert value == pytest.approx(truth, rel=0.05)                        # which is small at this noise
    assert fitted.noise_sd == pytest.approx(NOISE, rel=0.15)                  # 150 points: sd known to ~6 %
    assert fitted.first_cycle == 2 and fitted.n_points == 149 and fitted.n_runs == 1
    assert not fitted.at_bound


def test_the_bedding_in_cycle_is_left_out():
    rng = np.random.default_rng(3)
    cycles, strain = run("power", TRUE["power"], rng)
    strain = strain.copy()
    strain[0] += 2e-3                    # cycle 1 seats the platens: a jump no law of the later cycles has
    from_two = acc.fit([(cycles, strain)], "power", first_cycle=2)
    from_one = acc.fit([(cycles, strain)], "power", first_cycle=1)
    assert from_two.parameters["b"] == pytest.approx(0.3, rel=0.02)
    assert abs(from_one.parameters["b"] - 0.3) > abs(from_two.parameters["b"] - 0.3)
    # the jump is the fit's largest residual from cycle 1: the scatter claimed grows eightfold
    assert from_two.noise_sd == pytest.approx(NOISE, rel=0.15) and from_one.noise_sd > 8 * NOISE


def test_replicates_give_the_mean_and_spread_of_the_seeds():
    rng = np.random.default_rng(5)
    spread = np.array([1e-4, 0.02])
    thetas = [np.array(TRUE["power"]) + spread * rng.normal(size=2) for _ in range(8)]
    runs = [run("power", theta, rng) for theta in thetas]
    fitted = acc.fit(runs, "power")
    assert fitted.n_runs == 8 and len(fitted.replicates) == 8 and fitted.n_points == 8 * 149
    drawn = np.array(thetas)
    for k, name in enumerate(("A", "b")):
        # each seed's fit error (NOISE over 149 cycles) is far below the spread: the fits' spread is the seeds'
        assert fitted.parameter_mean[name] == pytest.approx(drawn[:, k].mean(), rel=0.01)
        assert fitted.parameter_spread[name] == pytest.approx(drawn[:, k].std(ddof=1), rel=0.1)
        # and the sample sd of 8 draws lies within the chi-square(7) 99 % range of the generating one
        assert 0.38 * spread[k] <= fitted.parameter_spread[name] <= 1.7 * spread[k]
    assert fitted.parameters["b"] == pytest.approx(drawn[:, 1].mean(), abs=0.01)       # pooled fit
    assert fitted.to_json()["replicate_parameters"][0] == fitted.replicates[0].parameters


@pytest.mark.parametrize("law", acc.LAWS)
def test_aicc_picks_the_law_that_made_the_data(law):
    rng = np.random.default_rng(17)
    every = dict.fromkeys(acc.LAWS, True)
    chosen = [acc.fit([run(law, TRUE[law], rng)], "auto", offered=every).law for _ in range(20)]
    # the laws differ by far more than the noise over 150 cycles: the generating law wins nearly always
    assert chosen.count(law) >= 18, chosen
    fitted = acc.fit([run(law, TRUE[law], rng)], "auto", offered=every)
    assert set(fitted.candidates) == set(acc.LAWS) and fitted.aicc == min(fitted.candidates.values())


def test_auto_chooses_only_among_the_offered_laws():
    rng = np.random.default_rng(2)
    runs = [run("shakedown", TRUE["shakedown"], rng)]
    assert acc.fit(runs, "auto", offered=dict.fromkeys(acc.LAWS, True)).law == "shakedown"
    fitted = acc.fit(runs, "auto", offered={"logarithmic": True, "power": True, "shakedown": False})
    assert fitted.law in ("logarithmic", "power") and "shakedown" in fitted.candidates
    with pytest.raises(InputError) as none:
        acc.fit(runs, "auto", offered={})
    assert none.value.field == "law"


def test_auto_offers_only_the_laws_whose_band_held_in_the_benchmark():
    """OFFERED follows bench_accumulation's verdict per cell (docs/post.md): the cylinder's 200-cycle
    benchmark held no law's band, the periodic cell's 500-cycle one held logarithmic and shakedown."""
    assert not any(acc.offered_for({"cylinder"}).values())
    assert acc.offered_for({"periodic"}) == {"logarithmic": True, "power": False, "shakedown": True}
    assert not any(acc.offered_for({"cylinder", "periodic"}).values())     # runs of both: offered in both
    assert not any(acc.offered_for(set()).values()) and not any(acc.offered_for({"box"}).values())
    runs = [run("shakedown", TRUE["shakedown"], np.random.default_rng(3))]
    with pytest.raises(InputError) as refused:
        acc.fit(runs, "auto", offered=acc.offered_for({"cylinder"}))
    assert "benchmark" in refused.value.problem and all(law in refused.value.allowed for law in acc.LAWS)
    with pytest.raises(InputError):
        acc.fit(runs, "auto")                        # default: the laws offered in every cell (none)


def test_auto_never_picks_a_law_the_cell_does_not_offer():
    # power-law data: power has the lowest AICc, yet the periodic cell does not offer it
    runs = [run("power", TRUE["power"], np.random.default_rng(5))]
    every = acc.fit_all(runs)
    assert min(every, key=lambda law: every[law].aicc) == "power"
    chosen = acc.fit(runs, "auto", offered=acc.offered_for({"periodic"}))
    assert chosen.law in ("logarithmic", "shakedown")
    assert chosen.law == min(("logarithmic", "shakedown"), key=lambda law: every[law].aicc)


def coverage(law, replicates, reps, seed):
    """Fraction of new runs' strains at N = 50, 500, 5000 inside the 90 % band of a fit to ``replicates`` runs."""
    rng = np.random.default_rng(seed)
    spread = 0.1 * np.abs(np.array(TRUE[law]))                      # seeds differ by 10 % in each parameter
    targets = np.array([50.0, 500.0, 5000.0])
    hits = []
    for _ in range(reps):
        thetas = [np.array(TRUE[law]) + spread * rng.normal(size=len(spread)) for _ in range(replicates + 1)]
        fitted = acc.fit([run(law, theta, rng, cycles=N[:100]) for theta in thetas[:-1]], law)
        new_run = law_value(law, thetas[-1], targets) + rng.normal(0.0, NOISE, len(targets))
        hits.append(fitted.predict(targets).inside(new_run))
    return np.mean(hits)


@pytest.mark.slow  # 7-13 s of Monte Carlo: the full suite runs it, the fast tier need not
def test_the_band_holds_a_new_seed_nine_times_in_ten():
    # 200 draws x 3 cycles: binomial sd of the coverage about 1.2-2 % (the three cycles of a draw correlate);
    # the band is exact (Student t) only in the seed term, so 0.85 .. 0.95 is near 90 % (0.915 here)
    assert 0.85 <= coverage("power", 4, 200, 23) <= 0.95


def test_the_band_of_one_run_holds_its_own_later_cycles():
    rng = np.random.default_rng(29)
    targets = np.array([20.0, 300.0, 3000.0])
    hits = []
    for _ in range(300):
        cycles, strain = run("logarithmic", TRUE["logarithmic"], rng, cycles=N[:100])
        band = acc.fit([(cycles, strain)], "logarithmic").predict(targets)
        hits.append(band.inside(law_value("logarithmic", TRUE["logarithmic"], targets)
                                + rng.normal(0.0, NOISE, len(targets))))
        assert np.all(band.seed_sd == 0)                      # one run: no seed spread claimed
    # 900 values (binomial sd 1 %); the random-walk term, clamped at >= 0, finds a little walk in
    # white noise too, so the band errs slightly wide: 0.937 here
    assert 0.87 <= np.mean(hits) <= 0.96


def test_the_band_widens_with_extrapolation_and_with_the_level():
    rng = np.random.default_rng(31)
    fitted = acc.fit([run("power", TRUE["power"], rng) for _ in range(3)], "power")
    band = fitted.predict([100.0, 1e3, 1e4, 1e5])
    assert np.all(np.diff(band.upper - band.lower) > 0)
    assert np.all(fitted.predict([1e4], level=0.99).upper > fitted.predict([1e4], level=0.9).upper)
    np.testing.assert_allclose(band.sd ** 2, band.fit_sd ** 2 + band.seed_sd ** 2 + band.noise_sd ** 2
                               + band.walk_sd ** 2, rtol=1e-12)


# ------------------------------------------------------------------ response classes
def test_the_slope_of_the_increments_names_the_response():
    rng = np.random.default_rng(37)
    cycles = np.arange(1, 301, dtype=float)
    series = {  # increment rate c N^s: s = -1.8 (A), -0.7 (B), +0.4 (C)
        "A": 3e-3 - 2e-3 * cycles ** -0.8,
        "B": 1e-3 * cycles ** 0.3,
        "C": 1e-4 * cycles ** 1.4,
    }
    for expected, strain in series.items():
        runs = [(cycles, strain + rng.normal(0.0, 2e-7, len(cycles))) for _ in range(3)]
        found = acc.classify(runs)
        slope = {"A": -1.8, "B": -0.7, "C": 0.4}[expected]
        assert found.range == expected and found.response == acc.RESPONSES[expected]
        # the rate is a difference over one cycle, read at sqrt(N (N+1)): off the derivative by O(1/N^2),
        # which biases s by about 0.002 at this noise, beyond the narrow interval; 0.01 allows for it
        assert abs(found.slope - slope) < 0.01 and found.slope_low < found.slope < found.slope_high
        assert found.certain and found.n_increments == 3 * 298
        assert found.werkmeister_increment is None           # 300 cycles do not reach 5000


def test_a_slope_near_a_boundary_is_not_certain():
    rng = np.random.default_rng(41)
    cycles = np.arange(1, 101, dtype=float)
    strain = 1e-3 + 4e-4 * np.log(cycles)                   # increments ~ 1/N: s = -1, the A/B boundary
    found = acc.classify([(cycles, strain + rng.normal(0.0, 2e-6, len(cycles)))])
    assert found.slope_low < -1 < found.slope_high and not found.certain


@pytest.mark.parametrize("rate, expected", [(1e-8, "A"), (1e-7, "B"), (1e-6, "C")])
def test_werkmeisters_criterion_on_the_strain_between_3000_and_5000_cycles(rate, expected):
    # eps(5000) - eps(3000) = 2000 x rate: 2e-5 (< 4.5e-5: A), 2e-4 (B), 2e-3 (> 4e-4: C)
    cycles = np.r_[np.arange(1, 100), np.geomspace(100, 6000, 60)]
    found = acc.classify([(cycles, 1e-3 + rate * cycles)])
    assert found.werkmeister_increment == pytest.approx(2000 * rate, rel=1e-9)
    assert found.werkmeister_range == expected


def test_bad_input_names_the_field():
    rng = np.random.default_rng(43)
    short = run("power", TRUE["power"], rng, cycles=N[:4])
    cases = [(lambda: acc.fit([short], "power"), "cycles"),            # 3 cycles from N = 2: too few
             (lambda: acc.fit([short], "gompertz"), "law"),
             (lambda: acc.fit([short], "power", first_cycle=0), "first_cycle"),
             (lambda: acc.fit([], "power"), "runs"),
             (lambda: acc.classify([short]), "cycles")]
    for call, field in cases:
        with pytest.raises(InputError) as caught:
            call()
        assert caught.value.field == field


def test_the_shakedown_limit_and_the_json():
    rng = np.random.default_rng(47)
    fitted = acc.fit([run("shakedown", TRUE["shakedown"], rng)], "shakedown")
    assert fitted.limit == pytest.approx(3e-3, rel=0.02)
    assert acc.fit([run("power", TRUE["power"], rng)], "power").limit is None
    plain = fitted.to_json()
    assert plain["law"] == "shakedown" and plain["limit"] == fitted.limit and plain["parameter_spread"]["A"] is None
    assert math.isfinite(plain["aicc"])
