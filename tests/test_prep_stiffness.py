"""A preparation at softer contacts than the loading's ([resolution] prep_stiffness_scale): the plan's
time step and servo gains for each phase, the deck's order of the switch, and the refusals."""
import copy
import math
from dataclasses import replace
import subprocess
import sys

import pytest
import tomli_w

from srmgen import deck, deckplan, resolve, spec
from srmgen.errors import InputError

SCALE = 0.25
#: The base case at half a kilopascal: its softest contacts (Table 8's soil, 6 MPa) at a quarter of
#: their stiffness keep the stiffness level pi E / (4 sigma3) = 2,356, above the allowed minimum
LOW_STRESS = {"frequency_hz": 10, "confining_kpa": 0.5, "axial_amplitude_kpa": 0.25}


def _case(base_case, decks, scale=None, loading=LOW_STRESS, **resolution):
    data = copy.deepcopy(base_case)
    data["loading"] = dict(loading)
    if scale is not None:
        data["resolution"]["prep_stiffness_scale"] = scale
    data["resolution"].update(resolution)
    return resolve.resolve(spec.parse_spec(data, decks))


def test_the_soft_preparation_runs_at_its_own_criterion_step_and_servo_limit(base_case, decks):
    """The criterion's step goes as sqrt(m / k) and the servos' damping limit as 1 / sqrt(k) (the dashpots
    keep their damping ratio): at a quarter of the stiffness both double."""
    stiff = _case(base_case, decks).inputs
    case = _case(base_case, decks, SCALE).inputs
    p, p_stiff = deckplan.plan(case), deckplan.plan(stiff)
    st = p.stiffening
    assert p_stiff.stiffening is None and st.scale == SCALE
    assert p.dt_s == p_stiff.dt_s     # the loading is the stiff case's
    assert st.prep_dt_s == pytest.approx(deckplan.timestep_choice(stiff).dt_s / math.sqrt(SCALE), rel=1e-12)
    assert st.prep_axial_servo.vel_max_m_s == pytest.approx(p.axial_servo.vel_max_m_s / math.sqrt(SCALE), rel=1e-12)
    assert st.prep_lateral_servo.vel_max_m_s == pytest.approx(p.lateral_servo.vel_max_m_s / math.sqrt(SCALE),
                                                              rel=1e-12)
    # the preparation's chunks last as long in time as the stiff case's would at the soft gains
    soft_time = deckplan.prep_stage_time_s(deckplan.preparation_inputs(case), st.prep_axial_servo,
                                           st.prep_lateral_servo)
    assert p.prep_chunk_steps * st.prep_dt_s == pytest.approx(soft_time / 4, rel=0.01)
    assert p.settle_steps * p.dt_s == pytest.approx(
        deckplan.prep_stage_time_s(case, p.axial_servo, p.lateral_servo), rel=0.01)


def test_the_deck_prepares_soft_and_switches_to_the_loading_contacts_before_the_probe(base_case, decks,
                                                                                      matrix_line):
    case = _case(base_case, decks, SCALE)
    text, p = deck.render(case.inputs)
    kn_lines = [l for l in text.splitlines() if "property/global kn peratomtypepair" in l]
    tables = [[float(v) for v in l.split("peratomtypepair")[1].split()[1:]] for l in kn_lines]
    assert len(tables) == 3     # the common set-up (a resume's), the preparation's, the switch's
    assert tables[0] == tables[2]
    assert tables[1] == pytest.approx([SCALE * k for k in tables[0]], rel=1e-9)
    gn = [[float(v) for v in l.split("peratomtypepair")[1].split()[1:]]
          for l in text.splitlines() if "property/global gamman peratomtypepair" in l]
    assert gn[1] == pytest.approx([math.sqrt(SCALE) * g for g in gn[0]], rel=1e-9)
    steps = [float(l.split()[1]) for l in text.splitlines() if l.startswith("timestep")]
    assert steps == pytest.approx([p.dt_s, p.stiffening.prep_dt_s, p.dt_s], rel=1e-9)
    # the stiffness probe and the cycle-0 output come after the switch; the loading needs no other
    lines = text.splitlines()
    switch = max(i for i, l in enumerate(lines) if l.startswith("timestep"))
    probe = next(i for i, l in enumerate(lines) if l.startswith("variable pz0"))
    assert lines.index("label compacted") < switch < probe
    assert matrix_line(text, "kn") == tables[0]


def test_at_scale_one_the_deck_is_the_unscaled_one(base_case, decks):
    assert deck.render(_case(base_case, decks, 1.0).inputs)[0] == deck.render(_case(base_case, decks).inputs)[0]


@pytest.mark.parametrize("value", [0, -0.5, 1.5, "x"])
def test_a_scale_outside_its_range_names_the_field(base_case, decks, value):
    with pytest.raises(InputError) as refused:
        _case(base_case, decks, value)
    assert refused.value.field == "resolution.prep_stiffness_scale" and "(0, 1]" in str(refused.value)


def test_the_periodic_cell_and_an_own_normal_model_are_refused(base_case, decks):
    data = copy.deepcopy(base_case)
    data["specimen"] = {"cell": "periodic"}
    data["resolution"]["prep_stiffness_scale"] = SCALE
    with pytest.raises(InputError, match="periodic cell") as refused:
        resolve.resolve(spec.parse_spec(data, decks))
    assert refused.value.field == "resolution.prep_stiffness_scale"
    data = copy.deepcopy(base_case)
    data["effects"] = ["contact_plasticity"]
    data["resolution"]["prep_stiffness_scale"] = SCALE
    with pytest.raises(InputError, match="normal model") as refused:
        resolve.resolve(spec.parse_spec(data, decks))
    assert refused.value.field == "resolution.prep_stiffness_scale"


def test_a_scale_below_the_stiffness_level_is_refused_in_one_line_with_the_smallest_allowed(
        base_case, decks, tmp_path):
    """The smallest scale keeps the softest contacts at PREP_STIFFNESS_LEVEL_MIN at sigma3; below it the
    refusal names it (rounded up), and that value is accepted. At the base case's 200 kPa no scale is."""
    lowest = resolve.PREP_STIFFNESS_LEVEL_MIN / resolve.stiffness_level(6.0, LOW_STRESS["confining_kpa"] * 1e3)
    with pytest.raises(InputError) as refused:
        _case(base_case, decks, 0.9 * lowest)
    message = str(refused.value)
    assert refused.value.field == "resolution.prep_stiffness_scale"
    stated = float(message.split("allowed: [")[1].split(",")[0])
    assert lowest <= stated <= 1.01 * lowest
    assert _case(base_case, decks, stated).inputs.prep_stiffness_scale == stated
    with pytest.raises(InputError, match=r"allowed: 1 for this case"):
        _case(base_case, decks, SCALE, loading=base_case["loading"])
    data = copy.deepcopy(base_case)
    data["resolution"]["prep_stiffness_scale"] = SCALE
    path = tmp_path / "soft.toml"
    path.write_text(tomli_w.dumps(data))
    result = subprocess.run([sys.executable, "-m", "srmgen.cli", "generate", str(path), "--out",
                             str(tmp_path / "out")], capture_output=True, text=True, cwd=tmp_path)
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2 and len(lines) == 1 and "resolution.prep_stiffness_scale" in lines[0]
    assert not (tmp_path / "out").exists()


def test_a_scale_whose_preparation_fails_the_skin_check_is_refused_with_the_smallest_that_passes(
        base_case, decks):
    """Softer contacts lengthen the preparation's step and speed its servos: below some scale a wall
    moves more than half the skin in a step (here far below the stiffness level's bound)."""
    case = _case(base_case, decks)
    soft = replace(case.inputs, prep_stiffness_scale=1e-6)
    with pytest.raises(InputError) as refused:
        resolve.check_deck_limits(case.spec, soft)
    assert refused.value.field == "resolution.prep_stiffness_scale" and "skin" in str(refused.value)
    lowest = float(str(refused.value).split("allowed: [")[1].split(",")[0])
    assert 1e-6 < lowest < 1
    resolve.check_deck_limits(case.spec, replace(case.inputs, prep_stiffness_scale=lowest))
    with pytest.raises(InputError):
        resolve.check_deck_limits(case.spec, replace(case.inputs, prep_stiffness_scale=0.9 * lowest))


def test_the_resolved_spec_keeps_the_scale(base_case, decks):
    case = _case(base_case, decks, SCALE).spec
    assert spec.parse_spec(spec.to_input_dict(case), decks).resolution.prep_stiffness_scale == SCALE


def test_generate_says_how_the_specimen_is_prepared(base_case, decks):
    from srmgen import capacity

    case = _case(base_case, decks, SCALE)
    line = capacity.describe(case, {})[-1]
    level = resolve.stiffness_level(SCALE * 6.0, LOW_STRESS["confining_kpa"] * 1e3)
    assert line.startswith(f"preparation at {SCALE:g} x the contact stiffness: time step 2 x and servo speed 2 x")
    assert f"stiffness level {level:.3g}" in line
    assert not any(l.startswith("preparation at") for l in capacity.describe(_case(base_case, decks), {}))
