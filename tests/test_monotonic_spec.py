"""The monotonic loading kind without LIGGGHTS: the spec (stages, round trip through the resolved
spec), its refusals, and the deck of both cells (strain control, byte-identical regeneration)."""
from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from srmgen import deck, resolve, spec
from srmgen.errors import InputError

REPO = Path(__file__).resolve().parent.parent


def monotonic(**loading) -> dict:
    data = tomllib.loads((REPO / "decks" / "smoke.toml").read_text())
    del data["cycles"]
    data["loading"] = {"kind": "monotonic", "confining_kpa": 50, **loading}
    return data


def test_stages_frequency_and_round_trip():
    case = spec.parse_spec(monotonic(axial_strain_percent=12.5, strain_rate_per_s=0.2), REPO / "decks")
    assert case.cycles == 13                                     # stages of at most 1 %
    stage = 0.125 / 13
    assert case.loading.frequency_hz == pytest.approx(0.2 / stage)
    assert case.loading.sigma1_min_kpa == case.loading.sigma1_max_kpa == 50
    again = spec.parse_spec(spec.to_input_dict(case), REPO / "decks")
    assert again.loading == case.loading and again.cycles == case.cycles
    assert spec.parse_spec(monotonic(), REPO / "decks").loading.axial_strain_percent == 12.0


def test_cyclic_spec_data_keep_their_keys():
    cyclic = spec.load_spec(REPO / "decks" / "smoke.toml")
    assert not cyclic.loading.monotonic
    assert "kind" not in cyclic.to_dict()["loading"] and "kind" not in spec.to_input_dict(cyclic)["loading"]


@pytest.mark.parametrize("sigma3_kpa, fast_enough", [(10, False), (200, True)])
def test_quasi_static_check_follows_the_inertial_number(sigma3_kpa, fast_enough):
    data = monotonic(strain_rate_per_s=0.3)
    data["loading"]["confining_kpa"] = sigma3_kpa
    case = spec.parse_spec(data, REPO / "decks")
    if fast_enough:
        assert resolve.inertial_number(resolve.resolve(case).inputs) < resolve.INERTIAL_NUMBER_MAX
        return
    with pytest.raises(InputError) as refused:
        resolve.resolve(case)
    assert refused.value.field == "loading.strain_rate_per_s" and "inertial number" in str(refused.value)


@pytest.mark.parametrize("cell", ["cylinder", "periodic"])
def test_both_cells_drive_the_platen_at_the_strain_rate(cell):
    data = monotonic(strain_rate_per_s=0.2)
    data["specimen"]["cell"] = cell
    inputs = resolve.resolve(spec.parse_spec(data, REPO / "decks")).inputs
    text = deck.deck_text(inputs)
    top = "top${ms}" if cell == "periodic" else "top"
    # 0.2 /s x the nominal 100 mm, after the cyclic command it replaces
    assert f"fix_modify {top} servo/vel_max 0.02\n" in text
    assert text.index(f"fix_modify {top} servo/vel_max 0.02") > text.index("variable sig1_cmd equal")
    assert "variable amp_meas equal 0" in text and "fix four" not in text     # no harmonic correction
    assert deck.deck_text(inputs) == text
