"""post.strength against closed forms: the friction angle of a stress ratio, the dilatancy
angle of a straight volumetric-strain line, and the peak/residual of a constructed path."""
from __future__ import annotations

import math

import numpy as np
import pytest

from post import strength


def test_friction_angle_of_the_classic_stress_ratios():
    # sigma1/sigma3 = 3 is phi = 30 deg (sin phi = 1/2); = 1 is 0; tan^2(45 + phi/2) in general
    assert strength.friction_angle_deg(300e3, 100e3) == pytest.approx(30.0, abs=1e-12)
    assert strength.friction_angle_deg(100e3, 100e3) == pytest.approx(0.0, abs=1e-12)
    for phi in (10.0, 25.0, 40.0):
        ratio = math.tan(math.radians(45.0 + phi / 2.0)) ** 2
        assert strength.stress_ratio(phi) == pytest.approx(ratio, rel=1e-12)
        assert strength.friction_angle_deg(ratio * 50e3, 50e3) == pytest.approx(phi, rel=1e-12)


def test_dilatancy_angle_of_a_straight_volumetric_line():
    ea = np.linspace(0.0, 0.05, 51)
    # d eps_v / d eps_a = -1/2: sin psi = 0.5 / 2.5 = 0.2; no volume change is psi = 0
    assert strength.dilatancy_angle_deg(ea, 1e-3 - 0.5 * ea) == pytest.approx(math.degrees(math.asin(0.2)))
    assert strength.dilatancy_angle_deg(ea, np.zeros_like(ea)) == pytest.approx(0.0, abs=1e-9)
    # contraction is a negative angle: slope +1/2 gives sin psi = -0.5 / 1.5
    assert strength.dilatancy_angle_deg(ea, 0.5 * ea) == pytest.approx(math.degrees(math.asin(-1.0 / 3.0)))


def test_peak_residual_and_dilatancy_of_a_constructed_path():
    # a hardening-softening path: ratio 1 -> 4 at 3 % strain, then down to 2.5 from 9 % on;
    # dilating at slope -0.6 around the peak, at constant volume over the residual window
    ea = np.linspace(0.0, 0.15, 1501)
    ratio = np.interp(ea, [0.0, 0.03, 0.09, 0.15], [1.0, 4.0, 2.5, 2.5])
    ev = np.interp(ea, [0.0, 0.01, 0.06, 0.15], [0.0, 0.002, 0.002 - 0.6 * 0.05, 0.002 - 0.6 * 0.05])
    s3 = np.full_like(ea, 50e3)
    result = strength.strength(ea, ev, ratio * s3, s3)
    # the running mean (0.5 % wide) blunts the sharp peak a little, never lifts it
    assert result.peak_stress_ratio == pytest.approx(4.0, rel=0.02) and result.peak_stress_ratio <= 4.0
    # ... and moves it by less than half its width (toward the flatter side)
    assert result.axial_strain_at_peak == pytest.approx(0.03, abs=0.5 * strength.SMOOTHING_WINDOW)
    assert result.residual_friction_angle_deg == pytest.approx(math.degrees(math.asin(1.5 / 3.5)), rel=1e-9)
    assert result.residual_stress_ratio == pytest.approx(2.5, rel=1e-9)
    assert result.dilatancy_angle_at_peak_deg == pytest.approx(math.degrees(math.asin(0.6 / 2.6)), rel=1e-6)
    assert result.residual_dilatancy_angle_deg == pytest.approx(0.0, abs=1e-9)
    assert result.critical_state_reached and result.peak_reached
    assert result.final_axial_strain == pytest.approx(0.15)


def test_a_short_compression_is_flagged_and_a_degenerate_one_refused():
    ea = np.linspace(0.0, 0.03, 31)
    short = strength.strength(ea, np.zeros_like(ea), 2e5 + 1e6 * ea, np.full_like(ea, 1e5))
    assert not short.critical_state_reached and not short.peak_reached      # still hardening at the end
    # long enough, but still dilating at the end: no critical state either
    long = np.linspace(0.0, 0.12, 121)
    dilating = strength.strength(long, -0.3 * long, np.full_like(long, 3e5), np.full_like(long, 1e5))
    assert dilating.residual_dilatancy_angle_deg > strength.CRITICAL_DILATANCY_DEG
    assert not dilating.critical_state_reached
    with pytest.raises(ValueError):
        strength.strength([0.0, 0.0, 0.0], [0.0] * 3, [1.0] * 3, [1.0] * 3)
