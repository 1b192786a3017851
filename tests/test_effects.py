"""The effects library: built-ins change the deck as documented; an outside effect is picked up."""
import os
import subprocess
import sys
from pathlib import Path

import pytest

from srmgen import deck, deckplan, effects, multisphere, particlekinds
from srmgen.errors import InputError


def test_every_built_in_effect_documents_itself():
    library = effects.available()
    assert {"rolling_resistance", "cohesion", "rate_damping", "fouling_lubrication", "soil_softening",
            "real_shape"} <= set(library)
    for effect in library.values():
        assert len(effect.summary) > 200 and effect.parameters
        for p in effect.parameters:
            assert p.lo <= p.default <= p.hi and p.unit and p.doc


def test_rolling_resistance_enters_pair_and_wall_models(resolved, matrix_line):
    case = resolved(["rolling_resistance"], {"rolling_resistance": {"coefficient": 0.2}})
    text, _ = deck.render(case.inputs)
    pair_style = next(l for l in text.splitlines() if l.startswith("pair_style"))
    wall = next(l for l in text.splitlines() if "wall/gran" in l and l.startswith("fix"))
    assert "rolling_friction epsd2" in pair_style and "rolling_friction epsd2" in wall
    values = matrix_line(text, "coefficientRollingFriction")
    assert len(values) == case.inputs.n_types ** 2 and set(values) == {0.2}
    # the specimen is prepared without it, and the loading value comes after the loading label
    assert set(matrix_line(text, "coefficientRollingFriction", "prep")) == {0.0}
    assert text.index("coefficientRollingFriction", text.index("label loading")) > 0


def test_cohesion_acts_between_soil_grains_only(resolved, matrix_line):
    case = resolved(["cohesion"], {"cohesion": {"energy_density_j_m3": 5e5}})
    text, _ = deck.render(case.inputs)
    values = matrix_line(text, "cohesionEnergyDensity")
    n = case.inputs.n_types
    for i in range(1, n + 1):
        for j in range(1, n + 1):
            both_soil = effects.phase_of(case.inputs, i) == effects.phase_of(case.inputs, j) == "soil"
            assert values[(i - 1) * n + (j - 1)] == (5e5 if both_soil else 0.0)
    assert "cohesion sjkr" in next(l for l in text.splitlines() if l.startswith("pair_style"))


def test_rate_damping_scales_the_dashpots_from_the_loading_on(resolved):
    base, damped = resolved([]), resolved(["rate_damping"], {"rate_damping": {"factor": 1.5}})
    text, _ = deck.render(damped.inputs)
    loading = text[text.index("label loading"):]
    n = base.inputs.n_types
    gamman = [float(v) for v in next(l for l in loading.splitlines() if l.startswith("fix m_gn")).split()[7:]]
    walls = (base.inputs.wall_atom_type, base.inputs.panel_atom_type)
    for i in range(1, n + 1):
        for j in range(1, n + 1):
            factor = 1.0 if i in walls or j in walls else 1.5
            assert gamman[(i - 1) * n + j - 1] == pytest.approx(factor * base.inputs.contact_pair(i, j).gamman)
    # preparation keeps the baseline dashpots, and the step keeps its margin under the stronger ones
    assert damped.inputs.contact == base.inputs.contact
    assert deckplan.plan(damped.inputs).timestep.dt_s < deckplan.plan(base.inputs).timestep.dt_s


def test_fouling_lubrication_lowers_grain_friction_from_the_loading_on(resolved, matrix_line):
    base, fouled = resolved([]), resolved(["fouling_lubrication"], {"fouling_lubrication": {"friction_loss": 0.4}})
    text, _ = deck.render(fouled.inputs)
    loading = matrix_line(text, "coefficientFriction")
    n = base.inputs.n_types
    walls = (base.inputs.wall_atom_type, base.inputs.panel_atom_type)
    for i in range(1, n + 1):
        for j in range(1, n + 1):
            factor = 1.0 if i in walls or j in walls else 0.6
            assert loading[(i - 1) * n + j - 1] == pytest.approx(factor * base.inputs.contact_pair(i, j).friction)
    # the packing is built and consolidated with the dry friction: the fouled values come after the
    # full friction is restored at the end of the preparation, and after the loading label
    before = text[:text.index("label loading")].splitlines()
    dry = [l for l in before if l.startswith("fix m_fric") and "${" not in l][-1]
    assert [float(v) for v in dry.split()[7:]] == pytest.approx([base.inputs.contact_pair(i, j).friction
                                                                 for i in range(1, n + 1) for j in range(1, n + 1)])
    assert fouled.inputs.contact == base.inputs.contact


def test_soil_softening_softens_every_contact_a_soil_grain_takes_part_in_from_the_loading_on(resolved, matrix_line):
    base, soft = resolved([]), resolved(["soil_softening"], {"soil_softening": {"stiffness_loss": 0.36}})
    text, _ = deck.render(soft.inputs)
    loading = {name: matrix_line(text, name) for name in ("kn", "kt", "gamman")}
    n = base.inputs.n_types
    for i in range(1, n + 1):
        for j in range(1, n + 1):
            law = base.inputs.contact_pair(i, j)
            keep = 0.64 if "soil" in (effects.phase_of(base.inputs, i), effects.phase_of(base.inputs, j)) else 1.0
            k = (i - 1) * n + j - 1
            assert loading["kn"][k] == pytest.approx(keep * law.kn_n_per_m)
            assert loading["kt"][k] == pytest.approx(keep * law.kt_n_per_m)
            # damping ratio ~ gamma / sqrt(k) kept: the contact is as damped as before, only softer
            assert loading["gamman"][k] == pytest.approx(keep ** 0.5 * law.gamman)
    assert any(effects.phase_of(base.inputs, t) == "stone" for t in range(1, n + 1))
    # prepared with the baseline stiffness (the same packing as the baseline's)
    assert matrix_line(text, "kn", "prep") == pytest.approx([base.inputs.contact_pair(i, j).kn_n_per_m
                                                             for i in range(1, n + 1) for j in range(1, n + 1)])
    assert soft.inputs.contact == base.inputs.contact


@pytest.mark.parametrize("names, parameters, field", [
    (["rolling_resistance"], {"rolling_resistance": {"coefficient": 2.0}}, "effect_parameters.rolling_resistance.coefficient"),
    (["cohesion"], {"cohesion": {"strength": 1.0}}, "effect_parameters.cohesion.strength"),
    (["gravity_waves"], None, "effects"),
    ([], {"cohesion": {}}, "effect_parameters.cohesion"),
])
def test_bad_effect_input(names, parameters, field, resolved):
    with pytest.raises(InputError) as info:
        resolved(names, parameters)
    assert info.value.field == field


def test_an_effect_defined_outside_the_package_is_picked_up(repo, tmp_path):
    folder = repo / "docs" / "examples" / "effects"
    code = ("import copy, sys; sys.path.insert(0, 'tests');"
            "from support import resolved, matrix_line; from srmgen import deck;"
            "base = resolved([]); stiff = resolved(['stiffer_stones'], {'stiffer_stones': {'factor': 3.0}});"
            "print(matrix_line(deck.render(base.inputs)[0], 'kn')[0], matrix_line(deck.render(stiff.inputs)[0], 'kn')[0])")
    env = {**os.environ, "SRMGEN_EFFECT_PATH": str(folder)}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=repo, check=True)
    base_kn, stiff_kn = map(float, out.stdout.split())
    # atom type 1 is the stone class: its stone-stone kn is tripled, nothing else needed
    assert stiff_kn == pytest.approx(3.0 * base_kn)
    without = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=repo)
    assert without.returncode != 0 and "unknown effect 'stiffer_stones'" in without.stderr


def test_design_values_are_distinct_and_inside_the_bounds():
    for effect in effects.available().values():
        for p in effect.parameters:
            values = p.design_values()
            assert len(set(values)) == len(values) >= 2 and values[0] == p.default
            assert all(p.lo <= v <= p.hi for v in values)


@pytest.mark.parametrize("name", effects.built_in_names())
def test_every_effect_conforms(name, resolved):
    """Found by discovery under its module's name; at its defaults it resolves, renders and changes the
    deck; every fragment goes to a known hook; a neutral value lies inside its bounds."""
    effect = effects.available()[name]
    assert effect.name == name and effect.source == f"srmgen.effects.{name}"
    for p in effect.parameters:
        assert p.neutral is None or p.lo <= p.neutral <= p.hi
    base, on = resolved([]), resolved([name])
    assert all(f.hook in deck.HOOKS and f.text.strip() for f in on.inputs.effects)
    assert deck.render(on.inputs)[0] != deck.render(base.inputs)[0]


def test_real_shape_leaves_the_particle_kinds_as_they_were(resolved):
    """The clump kind is a fixed entry of the kinds table: applying real_shape registers nothing,
    so building one deck cannot change what another resolves."""
    before = dict(particlekinds.PARTICLE_KINDS)
    shaped = resolved(["real_shape"])
    assert {pc.kind for pc in shaped.inputs.particle_classes} == {"sphere", "multisphere"}
    assert particlekinds.PARTICLE_KINDS.keys() == before.keys()
    assert all(particlekinds.PARTICLE_KINDS[kind] is entry for kind, entry in before.items())


@pytest.mark.parametrize("asked, used", [(5, 5), (7, 5), (8, 10), (10, 10), (15, 20), (20, 20)])
def test_real_shape_fills_stones_with_the_nearest_committed_fill(resolved, asked, used):
    shaped = resolved(["real_shape"], {"real_shape": {"spheres_per_stone": asked}})
    stones = [pc for pc in shaped.inputs.particle_classes if pc.kind == "multisphere"]
    assert stones
    for pc in stones:
        templates = pc.params["templates"]
        assert len(templates) == 10
        assert {t["nspheres"] for t in templates} == {used}
        assert all(t["file"].endswith(f"_n{used}.txt") for t in templates)
        # each file holds that many spheres, one line each
        for t in templates:
            lines = (multisphere.CLUMPS_DIR / Path(t["file"]).name).read_text().splitlines()
            assert sum(1 for line in lines if line and not line.startswith("#")) == used


def test_an_outside_effect_brings_its_own_fragments(tmp_path, repo):
    """An effect module outside the package renders LIGGGHTS text from templates/ beside it."""
    (tmp_path / "templates" / "effects" / "marker").mkdir(parents=True)
    (tmp_path / "templates" / "effects" / "marker" / "before_loading.j2").write_text(
        "# marker effect: {{ tag }}\n")
    (tmp_path / "marker.py").write_text(
        "from srmgen import effects\n"
        "NAME = 'marker'\nSUMMARY = 'A comment in the deck, to show where an outside effect writes.'\n"
        "PARAMETERS = ()\n"
        "def apply(inputs, params):\n"
        "    return effects.with_fragments(inputs, effects.fragment(NAME, 'before_loading', tag='outside-42'))\n")
    code = ("import sys; sys.path.insert(0, 'tests'); from support import resolved; from srmgen import deck;"
            "print('# marker effect: outside-42' in deck.render(resolved(['marker']).inputs)[0])")
    env = {**os.environ, "SRMGEN_EFFECT_PATH": str(tmp_path)}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=repo)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "True"
