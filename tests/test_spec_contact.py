"""A case's own contact rows ([contact.<pair>], overriding Table 8) and stones-only curves: what a
material other than the study's soil-rock mixture (railway ballast) needs from the spec."""
from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from srmgen import capacity, contact, gradation, resolve, spec
from srmgen.errors import InputError
from support import BASE, DECKS


def case_with(rows: dict) -> spec.CaseSpec:
    data = copy.deepcopy(BASE)
    data["contact"] = rows
    return spec.parse_spec(data, DECKS)


def pair_of(case: resolve.ResolvedCase, phase_1: str, phase_2: str):
    """The deck's contact of the first atom types of two phases (the wall type for "wall")."""
    types = {pc.phase: pc.atom_type for pc in reversed(case.inputs.particle_classes)}
    types["wall"] = case.inputs.wall_atom_type
    i, j = sorted((types[phase_1], types[phase_2]))
    return case.inputs.contact[(i, j)], [pc for pc in case.inputs.particle_classes if pc.atom_type in (i, j)]


def test_a_row_of_the_case_replaces_only_the_keys_it_sets():
    plain = resolve.resolve(spec.parse_spec(copy.deepcopy(BASE), DECKS))
    own = resolve.resolve(case_with({"stone_stone": {"friction": 0.8, "e_mpa": 40.0}}))
    stone, classes = pair_of(own, "stone", "stone")
    before, _ = pair_of(plain, "stone", "stone")
    assert stone.friction == 0.8 and before.friction == contact.TABLE8[("stone", "stone")].friction
    radius = classes[0].radii_m[0]
    # kn = pi r^2 E* / (R1 + R2) for two equal balls, by hand; k* kept from Table 8
    assert math.isclose(stone.kn_n_per_m, math.pi * radius**2 * 40e6 / (2 * radius), rel_tol=1e-12)
    assert math.isclose(stone.kn_n_per_m / stone.kt_n_per_m, contact.TABLE8[("stone", "stone")].k_ratio)
    assert math.isclose(stone.kn_n_per_m, 2 * before.kn_n_per_m, rel_tol=1e-12)
    # every other pair is Table 8's
    assert pair_of(own, "soil", "soil")[0] == pair_of(plain, "soil", "soil")[0]
    assert pair_of(own, "stone", "wall")[0] == pair_of(plain, "stone", "wall")[0]


def test_a_wall_row_damping_ratio_scales_the_wall_dashpots_and_so_the_servo_speed():
    from srmgen import deckplan
    plain = resolve.resolve(spec.parse_spec(copy.deepcopy(BASE), DECKS))
    light = resolve.resolve(case_with({"stone_wall": {"damping_ratio": 0.05}, "soil_wall": {"damping_ratio": 0.05}}))
    wall, _ = pair_of(light, "stone", "wall")
    before, _ = pair_of(plain, "stone", "wall")
    # gamma = 2 zeta sqrt(kn / m): the same spring, a sixth of the default zeta (0.3)
    assert wall.kn_n_per_m == before.kn_n_per_m
    assert math.isclose(wall.gamman, before.gamman * 0.05 / resolve.DAMPING_RATIO, rel_tol=1e-12)
    assert pair_of(light, "stone", "stone")[0] == pair_of(plain, "stone", "stone")[0]
    # the servo's speed limit is sigma / (damping per area): six times the speed
    fast, slow = (deckplan.auto_servo_gains(c.inputs, c.inputs.wall_atom_type, c.inputs.sigma3_pa)
                  for c in (light, plain))
    assert math.isclose(fast.vel_max_m_s, slow.vel_max_m_s * resolve.DAMPING_RATIO / 0.05, rel_tol=1e-9)


def test_own_rows_round_trip_and_a_table8_case_writes_none():
    case = case_with({"stone_wall": {"friction": 0.5}, "soil_soil": {"k_ratio": 2.0}})
    data = spec.to_input_dict(case)
    assert data["contact"] == {"soil_soil": {"k_ratio": 2.0}, "stone_wall": {"friction": 0.5}}
    assert spec.parse_spec(data).contact == case.contact
    plain = spec.parse_spec(copy.deepcopy(BASE), DECKS)
    assert "contact" not in spec.to_input_dict(plain) and "contact" not in plain.to_dict()


def test_the_rows_a_case_may_set_are_table8s():
    assert {tuple(row.split("_")) for row in spec.CONTACT_ROWS} == set(contact.TABLE8)


@pytest.mark.parametrize("rows, field", [
    ({"stone_rock": {"friction": 0.5}}, "contact.stone_rock"),
    ({"stone_stone": {"mu": 0.5}}, "contact.stone_stone.mu"),
    ({"stone_stone": {"friction": -0.1}}, "contact.stone_stone.friction"),
    ({"stone_stone": {"e_mpa": 0}}, "contact.stone_stone.e_mpa"),
    ({"stone_stone": {"k_ratio": 1000}}, "contact.stone_stone.k_ratio"),
    ({"stone_stone": 0.8}, "contact.stone_stone"),
])
def test_bad_rows_name_the_field_and_the_range(rows, field):
    with pytest.raises(InputError) as info:
        case_with(rows)
    assert info.value.field == field and info.value.allowed


def test_own_contact_rows_make_a_model_of_their_own_in_the_capacity_table():
    case = resolve.resolve(case_with({"stone_stone": {"friction": 0.8}}))
    assert capacity.case_model(case) == "spheres; stone_stone friction=0.8"
    line = capacity.describe(case, {"models": {"spheres": {}}})[0]      # Table 8's spheres do not stand in
    assert "not measured" in line and "stone_stone friction=0.8" in line


def test_a_stones_only_curve_keeps_its_shape_at_its_own_rock_content():
    ballast = gradation.load(DECKS / "gradation_ballast.toml")
    kept = gradation.with_rock_content(ballast, 100.0)
    assert np.array_equal(kept.size_mm, ballast.size_mm)
    assert np.array_equal(kept.percent_passing, ballast.percent_passing)
    with pytest.raises(InputError) as info:
        gradation.with_rock_content(ballast, 70.0)
    assert "rock_content_percent = 100" in info.value.allowed
