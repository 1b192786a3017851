import numpy as np
import pytest

from srmgen import gradation as g
from srmgen.errors import InputError


@pytest.fixture(scope="module")
def default(repo):
    return g.load(repo / "decks" / "gradation_jinan.toml")


def test_default_matches_study_descriptors(default, paper):
    soil = paper["soil"]
    d = g.descriptors(default)
    assert d.dmax_mm < soil["max_size_mm"]
    assert d.cu == pytest.approx(soil["cu"], rel=0.01)
    assert d.cc == pytest.approx(soil["cc"], rel=0.01)
    lo, hi = soil["fines_dominant_range_mm"]
    fines = g.passing(default, hi) - g.passing(default, lo)
    # the 0.075..0.25 mm band carries more mass than any other sieve interval
    edges = default.size_mm
    bands = np.diff(default.percent_passing)
    assert fines >= bands.max() - 1e-9 and fines > 25


def test_descriptors_by_hand():
    # two-point log-linear curve: D_p = 10 ** (p / 100 * log10(100)) * 0.1 ... between 0.1 mm (0 %) and 10 mm (100 %)
    curve = g.Gradation([0.1, 10.0], [0.0, 100.0])
    for p in (10, 30, 60):
        assert g.diameter(curve, p) == pytest.approx(0.1 * 10 ** (2 * p / 100))
    d = g.descriptors(curve)
    assert d.cu == pytest.approx(10 ** (2 * 0.5))
    assert d.cc == pytest.approx((10 ** 0.6) ** 2 / (10 ** 0.2 * 10 ** 1.2))


def test_csv_and_toml_agree(tmp_path, default):
    path = tmp_path / "curve.csv"
    rows = "\n".join(f"{s},{p}" for s, p in zip(default.size_mm, default.percent_passing))
    path.write_text("size_mm,percent_passing\n" + rows + "\n")
    from_csv = g.load(path)
    np.testing.assert_array_equal(from_csv.size_mm, default.size_mm)
    np.testing.assert_array_equal(from_csv.percent_passing, default.percent_passing)


def test_substitution_formula(default, paper):
    max_mm = paper["lab_tests"]["max_particle_mm"]
    sub = g.substitute_oversize(default, max_mm=max_mm)
    assert sub.size_mm[-1] == max_mm and sub.percent_passing[-1] == 100
    p5, pm = g.passing(default, 5.0), g.passing(default, max_mm)
    # below 5 mm nothing changes
    for s in sub.size_mm[sub.size_mm <= 5]:
        assert g.passing(sub, s) == pytest.approx(g.passing(default, s))
    # in 5..20 mm each sieve's share grows in proportion to its own mass
    for s in (10.0,):
        expected = (100 - pm) / (pm - p5) * (g.passing(default, s) - p5) + g.passing(default, s)
        assert g.passing(sub, s) == pytest.approx(expected)
    # the oversize mass went entirely to 5..20 mm
    assert (100 - g.passing(sub, 5.0)) == pytest.approx(100 - p5)


def test_substitution_noop_when_small_enough():
    curve = g.Gradation([0.1, 1.0, 10.0], [10.0, 50.0, 100.0])
    assert g.substitute_oversize(curve) is curve


def test_rock_content_rescale(default):
    for target in (30.0, 50.0, 70.0):
        scaled = g.with_rock_content(default, target)
        assert g.rock_content(scaled) == pytest.approx(target)
        # the shape within the soil phase is kept: ratios of passing below 5 mm
        ratio = g.passing(scaled, 1.0) / g.passing(scaled, 0.25)
        assert ratio == pytest.approx(g.passing(default, 1.0) / g.passing(default, 0.25))


def test_model_fractions(default):
    model = g.with_rock_content(g.substitute_oversize(default), 30.0)
    fractions = g.model_fractions(model)
    assert sum(f.mass_percent for f in fractions) == pytest.approx(100.0)
    assert all(f.lower_mm >= 0.5 - 1e-12 for f in fractions)
    phases = g.phase_mass_percent(fractions)
    assert phases["stone"] == pytest.approx(30.0)
    # the < 0.5 mm mass is given to the 1..5 mm group, proportionally
    fine = g.passing(model, 0.5)
    group_before = g.passing(model, 5.0) - g.passing(model, 1.0)
    group_after = sum(f.mass_percent for f in fractions if f.lower_mm >= 1.0 and f.upper_mm <= 5.0)
    assert group_after == pytest.approx(group_before + fine)
    between = sum(f.mass_percent for f in fractions if f.upper_mm <= 1.0)
    assert between == pytest.approx(g.passing(model, 1.0) - g.passing(model, 0.5))
    for f in fractions:
        assert f.phase == ("stone" if f.lower_mm >= 5 else "lumpy" if f.lower_mm >= 2.5 else "sphere")


@pytest.mark.parametrize("size, passing, field", [
    ([1.0, 1.0, 2.0], [10, 50, 100], "size_mm"),
    ([-1.0, 1.0], [10, 100], "size_mm"),
    ([1.0, 2.0], [60, 50], "percent_passing"),
    ([1.0, 2.0], [10, 120], "percent_passing"),
    ([1.0, 2.0], [10, 90], "percent_passing"),
    ([1.0], [100], "gradation"),
])
def test_bad_curves(size, passing, field):
    with pytest.raises(InputError) as info:
        g.Gradation(size, passing)
    assert info.value.field == field and info.value.allowed


def test_d10_undefined_is_explained():
    with pytest.raises(InputError, match="D10 is undefined"):
        g.diameter(g.Gradation([1.0, 2.0], [40, 100]), 10)
