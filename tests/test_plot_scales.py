"""Scales of the figures: a rose's radial ticks are round, labelled and inside the bars' range."""
from __future__ import annotations

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from post.plots import rose_ticks


@given(st.floats(min_value=1e-9, max_value=1e9, allow_nan=False, allow_infinity=False))
def test_rose_ticks_are_two_to_five_round_multiples_up_to_the_longest_bar(top):
    ticks = rose_ticks(top)
    assert 2 <= len(ticks) <= 5
    assert ticks[-1] <= top * (1 + 1e-9) and ticks[-1] > top / 2.5 * (1 - 1e-9)
    step = ticks[0]
    np.testing.assert_allclose(ticks, step * np.arange(1, len(ticks) + 1), rtol=1e-12)
    mantissa = step / 10.0 ** math.floor(math.log10(step) + 1e-12)
    assert any(math.isclose(mantissa, m, rel_tol=1e-9) for m in (1, 2, 2.5, 5))


def test_the_model_curve_is_the_cumulative_mass_in_size_order():
    from post.plots import model_passing

    d, passing = model_passing([10.0, 2.0, 5.0], [30.0, 50.0, 20.0])
    np.testing.assert_array_equal(d, [2.0, 5.0, 10.0])
    np.testing.assert_allclose(passing, [50.0, 70.0, 100.0])
