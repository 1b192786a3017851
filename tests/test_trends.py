"""The trend table's statistics, the fabric rose and the compaction advice, against closed forms."""
import math
import statistics

import numpy as np
import pytest

from post.recommend import advise, cycles_to, verdict
from post.trend_plots import fabric_density
from post.trends import Run, Stat, order_verdict, point_label
from srmgen.errors import InputError


def test_stat_is_the_sample_mean_and_sd():
    values = {1: 0.31, 2: 0.35, 3: 0.29}
    s = Stat(values)
    assert s.n == 3
    assert s.mean == pytest.approx(statistics.mean(values.values()))
    assert s.sd == pytest.approx(statistics.stdev(values.values()))
    assert math.isnan(Stat({1: 0.3}).sd)


@pytest.mark.parametrize("means, sds, expected", [
    ((3.0, 2.0, 1.0), (0.1, 0.1, 0.1), "holds"),
    ((1.0, 2.0, 3.0), (0.1, 0.1, 0.1), "does not hold"),
    ((3.0, 2.95, 1.0), (0.1, 0.1, 0.1), "not resolvable"),     # one pair within the spread
    ((3.0, 1.0, 2.0), (0.1, 0.1, 0.1), "does not hold"),      # one pair resolved the wrong way
])
def test_order_verdict(means, sds, expected):
    # three seeds each, exactly the given mean and sd: m - sd, m, m + sd
    stats = [Stat({1: m - sd, 2: m, 3: m + sd}) for m, sd in zip(means, sds)]
    assert order_verdict(stats) == expected


def test_order_verdict_threshold_is_two_standard_errors():
    a, b = Stat({1: 0.9, 2: 1.0, 3: 1.1}), Stat({1: 0.9, 2: 1.0, 3: 1.1})
    se = math.sqrt(2 * 0.1 ** 2 / 3)
    shifted = lambda d: Stat({k: v + d for k, v in a.values.items()})  # noqa: E731
    assert order_verdict([shifted(2.01 * se), b]) == "holds"
    assert order_verdict([shifted(1.99 * se), b]) == "not resolvable"
    assert order_verdict([Stat({1: 5.0}), b]) == "not resolvable"          # one seed: no spread


def test_fabric_density_integrates_to_one_and_gives_the_fabric_back():
    fabric = np.array([[0.30, 0.02, 0.0], [0.02, 0.28, 0.01], [0.0, 0.01, 0.42]])
    # midpoint rule on a fine (theta, phi) grid of the unit sphere
    t = (np.arange(400) + 0.5) * np.pi / 400
    p = (np.arange(800) + 0.5) * 2 * np.pi / 800
    T, P = np.meshgrid(t, p, indexing="ij")
    n = np.stack([np.sin(T) * np.cos(P), np.sin(T) * np.sin(P), np.cos(T)], axis=-1).reshape(-1, 3)
    dA = (np.sin(T) * (np.pi / 400) * (2 * np.pi / 800)).ravel()
    density = fabric_density(fabric, n)
    assert np.sum(density * dA) == pytest.approx(1.0, abs=2e-5)
    moment = np.einsum("k,ki,kj->ij", density * dA, n, n)
    assert np.allclose(moment, fabric, atol=2e-5)


def run(mode, rock, n0, seed, porosity, cycles=None):
    cycles = np.arange(len(porosity)) if cycles is None else cycles
    return Run(case=f"{mode}-{rock}-{n0}-{seed}", point=point_label(mode, rock, n0, math.nan), seed=seed,
               status="complete", failure="", rock_content_percent=rock, n0=n0, mode=mode, frequency_hz=math.nan,
               cell="cylinder", achieved_porosity=porosity[0], cycles=cycles, porosity=np.asarray(porosity, float),
               plastic_axial_strain=np.zeros(len(porosity)))


def test_cycles_to_interpolates_linearly_between_cycles():
    r = run("strong", 30, 0.35, 1, [0.35, 0.34, 0.32, 0.31])
    assert cycles_to(r, 0.33) == pytest.approx(1.5)
    assert cycles_to(r, 0.35) == 0.0
    assert cycles_to(r, 0.30) is None


def linear_campaign():
    """Porosity falling linearly with N at a rate that is linear in R and n0 (strong twice weak's):
    bilinear interpolation must be exact."""
    runs = []
    for mode, speed in (("strong", 2.0), ("weak", 1.0)):
        for rock in (30, 70):
            for n0 in (0.25, 0.35):
                rate = speed * (1e-4 * rock + 0.01 * n0)
                for seed, noise in ((1, -1e-4), (2, 0.0), (3, 1e-4)):
                    runs.append(run(mode, rock, n0, seed, n0 + noise - rate * np.arange(51)))
    return runs


def test_advice_is_bilinear_between_campaign_points_and_picks_the_faster_mode():
    runs = linear_campaign()
    advice = {a.mode: a for a in advise(runs, 40.0, 0.30, target_porosity=0.28)}
    for mode, speed in (("strong", 2.0), ("weak", 1.0)):
        rate = speed * (1e-4 * 40 + 0.01 * 0.30)
        a = advice[mode]
        assert a.cycles == 50
        assert a.final_porosity_mean == pytest.approx(0.30 - 50 * rate, abs=1e-9)
        assert a.final_porosity_sd == pytest.approx(1e-4, rel=1e-6)
    # cycles to 0.28: (n0 - 0.28) / rate at each corner (0 where it starts below), blended bilinearly
    expected = sum(wr * wn * max(0.0, n - 0.28) / (2.0 * (1e-4 * r + 0.01 * n)) for r, wr in ((30, 0.75), (70, 0.25))
                   for n, wn in ((0.25, 0.5), (0.35, 0.5)))
    assert advice["strong"].cycles_to_target_mean == pytest.approx(expected, rel=1e-3)
    assert verdict(list(advice.values()), 0.28).startswith("strong reaches porosity 0.28")


def test_advice_refuses_outside_the_campaign_points():
    runs = linear_campaign()
    with pytest.raises(InputError) as info:
        advise(runs, 80.0, 0.30)
    assert info.value.field == "--rock-content" and "[30, 70]" in str(info.value)
    with pytest.raises(InputError) as info:
        advise(runs, 40.0, 0.20)
    assert info.value.field == "--n0"


def test_no_advice_where_no_mode_compacts():
    runs = [run(mode, rock, n0, seed, n0 + 1e-4 * seed + 1e-5 * np.arange(51))     # slight dilation
            for mode in ("strong", "weak") for rock in (30, 70) for n0 in (0.25, 0.35) for seed in (1, 2, 3)]
    advice = advise(runs, 50.0, 0.30)
    assert all(a.reduction_mean == pytest.approx(-5e-4) for a in advice)
    assert "gives no advice" in verdict(advice, None)


def test_without_a_target_the_mode_that_compacts_more_is_advised():
    advice = advise(linear_campaign(), 40.0, 0.30)
    reductions = {a.mode: a.reduction_mean for a in advice}
    assert reductions["strong"] == pytest.approx(2 * reductions["weak"])
    assert "use strong" in verdict(advice, None)
