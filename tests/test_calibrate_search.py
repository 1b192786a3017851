"""The calibration search's next step, on samples whose misfit is known in closed form.

The "model" is linear in the parameter, y(v) = v at every point, so the
interpolated misfit between samples is exact and its minimum is the
measured value.
"""
import math
from pathlib import Path

import numpy as np
import pytest

from srmgen.calibrate import Sample, propose

N_POINTS = 4
SIGMA = np.full(N_POINTS, 0.01)


def misfit(residuals):
    """Independent points of noise SIGMA: the squared residual in noise units, per column."""
    return np.sum((residuals / SIGMA[:, None]) ** 2, axis=0)


def sample(value, truth, ok=True):
    if not ok:
        return Sample(value, f"v{value}", Path("."), None, math.inf, math.inf)
    z = (np.full(N_POINTS, value) - truth) / SIGMA
    return Sample(value, f"v{value}", Path("."), np.full(N_POINTS, value), float(np.sqrt(np.mean(z ** 2))),
                  float(np.sum(z ** 2)))


def step(values, truth, failed=()):
    samples = [sample(v, truth) for v in values] + [sample(v, truth, ok=False) for v in failed]
    return propose(samples, np.full(N_POINTS, truth), misfit, 0.0, 0.8, False, 0.05)


def test_inside_the_sampled_range_it_goes_to_the_interpolated_minimum():
    assert step([0.15, 0.3, 0.55], truth=0.4) == pytest.approx(0.4, abs=1e-3)


def test_beyond_the_sampled_range_it_steps_halfway_to_the_bound():
    assert step([0.15, 0.3], truth=0.7) == pytest.approx(0.55)


def test_towards_a_failed_run_it_steps_halfway_from_the_best_run():
    # the bound step would land on the failed 0.55: nothing is known between 0.3 and it
    assert step([0.15, 0.3], truth=0.4, failed=[0.55]) == pytest.approx(0.425)


def test_it_stops_when_every_proposal_was_run():
    assert step([0.15, 0.3, 0.4, 0.35, 0.45], truth=0.4) is None
