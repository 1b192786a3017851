"""Deck rendering without running LIGGGHTS: stability, files, hooks, inputs, time step."""
from __future__ import annotations

import dataclasses
import math
import re

import pytest

from srmgen import deck, deckplan, example, particlekinds, timestep
from srmgen.deckinputs import ContactPair, DeckInputs, ParticleClass
from srmgen.effects import Fragment
from srmgen.templating import fmt


@pytest.fixture()
def inputs() -> DeckInputs:
    return example.example_inputs("smoke")


def files(folder):
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def test_rendering_twice_is_byte_identical(inputs, tmp_path):
    a = deck.write_deck(inputs, tmp_path / "a")
    b = deck.write_deck(example.example_inputs("smoke"), tmp_path / "b")
    assert files(tmp_path / "a") == files(tmp_path / "b")
    assert [p.relative_to(tmp_path / "a").as_posix() for p in a] == \
        [p.relative_to(tmp_path / "b").as_posix() for p in b]


def test_write_deck_writes_the_deck_and_meshes_only(inputs, tmp_path):
    out = tmp_path / "run"
    written = deck.write_deck(inputs, out)
    names = sorted(files(out))
    assert names == sorted(p.relative_to(out).as_posix() for p in written)
    assert names[0] == "in.triaxial"
    assert all(n == "in.triaxial" or re.fullmatch(r"meshes/[a-z0-9_]+\.stl", n) for n in names)
    assert len(names) == 1 + 2 + inputs.n_panels
    assert list(tmp_path.iterdir()) == [out]


def test_deck_references_every_mesh_and_class(inputs):
    text, plan = deck.render(inputs)
    for i in range(inputs.n_panels):
        assert f"file meshes/panel_{i:02d}.stl" in text
    assert "file meshes/top.stl" in text and "file meshes/bottom.stl" in text
    for pc in inputs.particle_classes:
        assert f"group g_{pc.name} type {pc.atom_type}" in text
        assert f"fix ins_{pc.name} g_{pc.name} insert/pack" in text
    # stones are inserted first; particles_in_region is the running total
    stone, soil = (next(pc for pc in inputs.particle_classes if pc.phase == ph) for ph in ("stone", "soil"))
    assert text.index("fix ins_stone") < text.index("fix ins_soil")
    assert f"particles_in_region {stone.count} " in text
    assert f"particles_in_region {stone.count + soil.count} " in text
    assert f"timestep        {fmt(plan.dt_s)}" in text
    assert f"{plan.steps_per_cycle} steps per cycle" in text
    # no template syntax leaks into the deck
    assert "{{" not in text and "{%" not in text


def test_contact_tables_are_per_type_pair_with_a_frictionless_membrane(inputs):
    text, _ = deck.render(inputs)
    n = inputs.n_types
    assert n == 4 and inputs.panel_atom_type == 4
    line = next(l for l in text.splitlines() if l.startswith("fix m_kn "))
    values = [float(v) for v in line.split()[7:]]
    assert len(values) == n * n
    for i in range(1, n + 1):
        for j in range(1, n + 1):
            assert values[(i - 1) * n + j - 1] == pytest.approx(inputs.contact_pair(i, j).kn_n_per_m, rel=1e-9)
    fric = [float(v) for v in next(l for l in text.splitlines() if l.startswith("fix m_fric ")).split()[7:]]
    assert fric[(1 - 1) * n + 4 - 1] == 0.0          # soil-panel
    assert fric[(1 - 1) * n + 3 - 1] == inputs.pair(1, 3).friction   # soil-platen
    shared = dataclasses.replace(inputs, panel_friction=None)
    assert shared.n_types == 3 and shared.panel_atom_type == 3


def test_effect_hooks_are_rendered_in_place(inputs):
    fx = (
        Fragment("pair_model", "rolling_friction cdt"),
        Fragment("materials", "fix m_roll all property/global coefficientRollingFriction peratomtypepair 4 "
               + " ".join(["0.1"] * 16)),
        Fragment("before_loading", "# loading hook here"),
    )
    text, _ = deck.render(dataclasses.replace(inputs, effects=fx))
    pair_line = next(l for l in text.splitlines() if l.startswith("pair_style"))
    wall_line = next(l for l in text.splitlines() if l.startswith("fix walls all wall/gran"))
    assert "tangential history rolling_friction cdt" in pair_line
    assert "tangential history rolling_friction cdt" in wall_line
    assert text.index("fix m_fric") < text.index("fix m_roll") < text.index("pair_style")
    # after the loading label, where a resumed run enters too
    assert text.index("label after_prep_output") < text.index("label loading") < text.index("# loading hook here")
    with pytest.raises(ValueError, match="unknown hook"):
        Fragment("nowhere", "x")


def test_inputs_are_checked(inputs):
    with pytest.raises(ValueError, match="own atom type"):
        dataclasses.replace(inputs, particle_classes=tuple(
            dataclasses.replace(pc, atom_type=1) for pc in inputs.particle_classes))
    missing = {k: v for k, v in inputs.contact.items() if k != (1, 2)}
    with pytest.raises(ValueError, match=r"misses the pair \(1, 2\)"):
        dataclasses.replace(inputs, contact=missing)
    with pytest.raises(ValueError, match="unknown kind"):
        dataclasses.replace(inputs, particle_classes=(
            dataclasses.replace(inputs.particle_classes[0], kind="cube"), inputs.particle_classes[1]))
    with pytest.raises(ValueError, match="dump_cycles"):
        dataclasses.replace(inputs, dump_cycles=(inputs.cycles + 1,))
    with pytest.raises(ValueError, match="exactly one"):
        ParticleClass("x", "sphere", 1, (0.001,), 2650.0, "soil", 10)


def test_solid_volume_fills_the_specimen_at_the_target_porosity(inputs):
    vs = deckplan.solid_volume_m3(inputs)
    assert vs / deckplan.specimen_volume_m3(inputs) == pytest.approx(1 - inputs.target_porosity, rel=0.01)
    stone = next(pc for pc in inputs.particle_classes if pc.phase == "stone")
    v_stone = stone.count * particlekinds.PARTICLE_KINDS["sphere"].particle_volume_m3(stone)
    assert v_stone / vs == pytest.approx(0.30, rel=0.02)


def test_fractions_convert_between_number_and_mass():
    pc = ParticleClass("s", "sphere", 1, (0.001, 0.002), 2650.0, "soil", 10, number_fractions=(0.8, 0.2))
    mf = pc.mass_fraction_list()
    assert mf[1] / mf[0] == pytest.approx(0.2 * 8 / 0.8)
    back = dataclasses.replace(pc, number_fractions=None, mass_fractions=mf)
    assert back.number_fraction_list() == pytest.approx((0.8, 0.2))


def test_timestep_criterion_matches_the_measured_onsets():
    # docs/liggghts-notes.md: r = 3 mm, kn = 3e5 N/m, zeta 0.1 on this build
    m = timestep.sphere_mass(0.003, 2650.0)
    c = 8944.0 * m / 2
    dt_kt_kn, *_ = timestep.critical_timestep(m, 3e5, 3e5, c, c)
    dt_kt_third, *_ = timestep.critical_timestep(m, 3e5, 1e5, c, c)
    assert 1.0e-5 <= dt_kt_kn <= 1.2e-5        # quiet at 1.0e-5, energy grows at 1.2e-5
    assert 1.4e-5 <= dt_kt_third <= 1.6e-5     # quiet at 1.4e-5, energy grows at 1.6e-5
    assert 2 * math.sqrt(m / 3e5) > 3e-5       # the plain bound would call 3e-5 s (blew up) safe
    choice = timestep.choose_timestep(m, 3e5, 3e5, cn_max=c, ct_max=c)
    assert choice.margin == pytest.approx(2.0)
    assert timestep.choose_timestep(m, 3e5, 3e5, override_s=2e-6).overridden


def test_plan_has_whole_cycles_and_stable_servos(inputs):
    plan = deckplan.plan(inputs)
    assert plan.steps_per_cycle * plan.dt_s * inputs.frequency_hz == pytest.approx(1.0, rel=1e-12)
    assert plan.timestep.margin >= 2.0 - 1e-9
    for sg in (plan.axial_servo, plan.lateral_servo):
        # g = kp vel_max below the damping limit sigma / c_area
        g_limit = inputs.sigma3_pa / deckplan.wall_damping_per_area(inputs, inputs.wall_atom_type)
        assert sg.kp * sg.vel_max_m_s <= deckplan.SERVO_SAFETY * g_limit * 1.000001
        assert sg.vel_max_m_s < plan.skin_m / (2 * plan.dt_s)
    cols = deck.history_columns(inputs.n_panels)
    assert len(cols) == 19 + 3 * inputs.n_panels
    assert len({c for c, _ in cols}) == len(cols)


def test_a_second_kind_plugs_in_without_changing_the_generator(inputs, tmp_path, monkeypatch):
    # a kind is a registry entry plus a template fragment; here the sphere
    # fragment stands in for it
    spec = dataclasses.replace(particlekinds.PARTICLE_KINDS["sphere"],
                               extra_files=lambda pc: {f"particles/{pc.name}.txt": "data\n"})
    monkeypatch.setitem(particlekinds.PARTICLE_KINDS, "lumpy", spec)
    stone = next(pc for pc in inputs.particle_classes if pc.phase == "stone")
    other = dataclasses.replace(inputs, particle_classes=tuple(
        dataclasses.replace(pc, kind="lumpy") if pc is stone else pc for pc in inputs.particle_classes))
    written = deck.write_deck(other, tmp_path)
    assert (tmp_path / "particles" / "stone.txt").read_text() == "data\n"
    assert written[-1] == tmp_path / "particles" / "stone.txt"
    assert "# class stone (lumpy, stone" in (tmp_path / "in.triaxial").read_text()


def test_contact_pair_for_the_panel_type_copies_the_wall_rows(inputs):
    for i in (1, 2):
        p = inputs.contact_pair(i, 4)
        w = inputs.pair(i, 3)
        assert (p.kn_n_per_m, p.kt_n_per_m, p.gamman, p.gammat) == (w.kn_n_per_m, w.kt_n_per_m, w.gamman, w.gammat)
        assert p.friction == 0.0
    assert inputs.contact_pair(4, 4) == dataclasses.replace(inputs.pair(3, 3), friction=0.0)
    assert isinstance(inputs.contact_pair(1, 1), ContactPair)
