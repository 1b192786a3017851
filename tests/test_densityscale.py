"""Density scaling ([resolution] density_scale): the natural-frequency rule against a discretised column,
what the deck changes (mass, gravity, dashpots, time step), the refusal, and the report's check with
the measured modulus."""
from __future__ import annotations

import copy
import math
import subprocess
import sys

import numpy as np
import pytest
import tomli_w

from post import trust
from srmgen import densityscale, resolve, spec
from srmgen.errors import InputError


def _column_frequency_hz(modulus_pa, bulk_density, height_m, n=400):
    """Lowest frequency of a fixed-free column of n equal masses on n springs (finite elements, lumped)."""
    dz = height_m / n
    k, m = modulus_pa / dz, bulk_density * dz     # per unit area
    stiffness = np.diag(np.full(n, 2 * k)) - np.diag(np.full(n - 1, k), 1) - np.diag(np.full(n - 1, k), -1)
    stiffness[-1, -1] = k                         # the free (force-controlled) top
    mass = np.full(n, m)
    mass[-1] = m / 2
    omega2 = np.linalg.eigvalsh(stiffness / np.sqrt(np.outer(mass, mass)))
    return math.sqrt(omega2.min()) / (2 * math.pi)


@pytest.mark.parametrize("modulus_mpa,porosity,height_mm", [(4.0, 0.4, 100), (60.0, 0.3, 200)])
def test_the_natural_frequency_is_the_fixed_free_column_s(modulus_mpa, porosity, height_mm):
    got = densityscale.axial_natural_frequency_hz(modulus_mpa * 1e6, 2650, porosity, height_mm / 1e3)
    expected = _column_frequency_hz(modulus_mpa * 1e6, 2650 * (1 - porosity), height_mm / 1e3)
    assert got == pytest.approx(expected, rel=2e-3)


def _case(base_case, decks, scale=None, frequency_hz=2):
    """The base case (100 x 200 mm: f1 about 52 Hz unscaled, so the rule allows a scale only below
    about 5 Hz) at ``frequency_hz`` with ``density_scale = scale``."""
    data = copy.deepcopy(base_case)
    data["loading"]["frequency_hz"] = frequency_hz
    if scale is not None:
        data["resolution"]["density_scale"] = scale
    return spec.parse_spec(data, decks)


def test_the_largest_scale_puts_f1_at_ten_times_the_loading_frequency(base_case, decks):
    largest = {}
    for frequency_hz in (1, 2):
        k_max = largest[frequency_hz] = resolve.resolve(_case(base_case, decks, 1.0, frequency_hz)).inertia.largest_scale
        at_max = resolve.resolve(_case(base_case, decks, k_max * 0.999, frequency_hz)).inertia
        assert at_max.natural_frequency_hz == pytest.approx(10 * frequency_hz, rel=1e-3)
    # f1 ~ 1/sqrt(k): half the frequency allows four times the scale
    assert largest[1] == pytest.approx(4 * largest[2], rel=1e-9)


def test_a_scaled_deck_has_heavier_grains_the_same_weight_and_damping_ratio(base_case, decks, matrix_line):
    from srmgen.deck import deck_text

    scale = 1.1
    plain_case, scaled = (resolve.resolve(_case(base_case, decks, s)) for s in (None, scale))
    for a, b in zip(plain_case.inputs.particle_classes, scaled.inputs.particle_classes):
        assert b.density_kg_m3 == pytest.approx(scale * a.density_kg_m3)
    assert scaled.inputs.gravity_m_s2 * scale == pytest.approx(plain_case.inputs.gravity_m_s2)
    # dt ~ sqrt(m / k); the dashpots (1/s, times the effective mass) ~ 1/sqrt(m) keep zeta
    # (within 1e-4: the plan rounds dt to a whole number of steps per cycle)
    assert scaled.timestep.dt_s == pytest.approx(math.sqrt(scale) * plain_case.timestep.dt_s, rel=1e-4)
    assert scaled.timestep.zeta == pytest.approx(plain_case.timestep.zeta, rel=1e-9)
    decks_text = [deck_text(c.inputs) for c in (plain_case, scaled)]
    gamman = [np.array(matrix_line(text, "gamman")) for text in decks_text]
    np.testing.assert_allclose(gamman[1] * math.sqrt(scale), gamman[0], rtol=1e-6)
    assert plain_case.inertia.scale == 1.0 and scaled.inertia.scale == scale


def test_a_scale_beyond_the_rule_is_refused_in_one_line_and_nothing_is_written(base_case, decks, tmp_path):
    k_max = resolve.resolve(_case(base_case, decks, 1.0)).inertia.largest_scale
    with pytest.raises(InputError) as refused:
        resolve.resolve(_case(base_case, decks, 2 * k_max))
    assert refused.value.field == "resolution.density_scale"
    data = copy.deepcopy(base_case)
    data["resolution"]["density_scale"] = 2 * k_max
    data["loading"]["frequency_hz"] = 2
    case = tmp_path / "scaled.toml"
    case.write_text(tomli_w.dumps(data))
    result = subprocess.run([sys.executable, "-m", "srmgen.cli", "generate", str(case), "--out", str(tmp_path / "out")],
                            capture_output=True, text=True, cwd=tmp_path)
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2 and len(lines) == 1
    assert lines[0].startswith("srmgen: error: resolution.density_scale: ") and "Hz" in lines[0]
    assert f"[1, {math.floor(k_max * 100) / 100:g}]" in lines[0]
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("value", [0.5, 0, 2000, "x"])
def test_a_density_scale_outside_its_range_names_the_field(base_case, decks, value):
    with pytest.raises(InputError) as refused:
        _case(base_case, decks, value)
    assert refused.value.field == "resolution.density_scale"


def test_generate_says_when_the_test_is_dynamic_unscaled(base_case, decks):
    """The base case's 100 x 200 mm specimen with the Table 8 moduli: f1 about 52 Hz, so a 29 Hz loading
    (the study's strong roller mode) is dynamic in the model; it is said, not refused."""
    from srmgen import capacity

    fast = resolve.resolve(_case(base_case, decks, None, 29))
    assert fast.inertia.natural_frequency_hz == pytest.approx(
        densityscale.axial_natural_frequency_hz(3e6, 2650, 0.35, 0.2), rel=1e-9)
    assert "inertia is part of the response" in capacity.describe(fast, {})[-1]
    slow = resolve.resolve(_case(base_case, decks, None, 2))
    assert "density_scale up to" in capacity.describe(slow, {})[-1]


def test_the_resolved_spec_keeps_the_scale(base_case, decks):
    case = _case(base_case, decks, 1.05)
    again = spec.parse_spec(spec.to_input_dict(case), decks)
    assert again.resolution.density_scale == 1.05
    assert "density_scale" not in spec.to_input_dict(_case(base_case, decks))["resolution"]


def test_the_report_flags_a_scaled_run_whose_measured_modulus_is_too_soft():
    record = {"scale": 1.2, "modulus_estimate_pa": 3e6, "natural_frequency_hz": 105.0, "loading_frequency_hz": 10.0,
              "largest_scale": 1.3, "frequency_ratio_min": 10.0}
    stiffer = [{"resilient_modulus_mpa": 3.6}, {"resilient_modulus_mpa": 3.8}]
    assert trust.inertia(record, stiffer) is None
    softer = [{"resilient_modulus_mpa": 2.4}, {"resilient_modulus_mpa": 2.5}, {"resilient_modulus_mpa": 2.6}]
    found = trust.inertia(record, softer)
    # f1 ~ sqrt(M): 105 Hz x sqrt(2.5 / 3)
    assert found.key == "inertia" and found.value == pytest.approx(105.0 * math.sqrt(2.5 / 3.0))
    assert trust.inertia(None, softer) is None
    unscaled = dict(record, scale=1.0)
    assert "dynamic" in trust.inertia(unscaled, softer).text and "density_scale" not in trust.inertia(unscaled,
                                                                                                        softer).text
