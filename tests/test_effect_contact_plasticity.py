"""Contact plasticity (hooke/hysteresis): its loading stiffness k1 is matched to
the baseline kn, checked on single contacts run by the real binary."""
from __future__ import annotations

import math
import re
from dataclasses import replace

import pytest

from srmgen import contactcheck, deck, deckplan, effects, example, liggghts, timestep
from srmgen.contactcheck import ContactProbe
from srmgen.effects import contact_plasticity as cp

PROBE_RE = re.compile(r"^SRMGEN probe (\d+) x (\S+) z (\S+)(?: z_anchor (\S+))?$", re.MULTILINE)


def plastic_inputs(overdamped=False, **params):
    base = example.example_inputs("smoke")
    if overdamped:
        # the strongest damping hooke allows: the probe barely overshoots
        m_eff = min(cp._mean_grain(pc)[1] for pc in base.particle_classes) / 2
        base = replace(base, contact={k: replace(v, gamman=1.4 * math.sqrt(v.kn_n_per_m / m_eff))
                                      for k, v in base.contact.items()})
    effect = effects.available()["contact_plasticity"]
    return base, effect.apply(base, effect.resolve_parameters(params))


def test_only_grain_contacts_become_hysteretic_and_the_step_shrinks():
    base, inputs = plastic_inputs(stiffness_ratio=4.0)
    text, _ = deck.render(inputs)
    pair_style = next(line for line in text.splitlines() if line.startswith("pair_style"))
    wall = next(line for line in text.splitlines() if line.startswith("fix walls"))
    assert "hooke/hysteresis" in pair_style and "hooke/stiffness" in wall
    assert "coefficientMaxElasticStiffness peratomtypepair" in text
    # unloading at 4 k1 halves the critical step
    assert deckplan.plan(inputs).timestep.dt_s == pytest.approx(deckplan.plan(base).timestep.dt_s / 2, rel=0.01)


def test_matched_moduli_invert_the_hooke_stiffness():
    base, _ = plastic_inputs()
    moduli = cp.matched_moduli(base)
    for pc in base.particle_classes:
        r, m = cp._mean_grain(pc)
        t = pc.atom_types[0]
        e_star = moduli[t] / (2 * (1 - cp.POISSON ** 2))
        assert cp.hooke_kn(e_star, r / 2, m / 2, cp.CHARACTERISTIC_VELOCITY_M_S) == pytest.approx(
            base.contact_pair(t, t).kn_n_per_m, rel=1e-9)


def run_probes(out, overdamped, **params):
    base, inputs = plastic_inputs(overdamped=overdamped, **params)
    soil = next(pc for pc in base.particle_classes if pc.phase == "soil")
    stone = next(pc for pc in base.particle_classes if pc.phase == "stone")
    (rs, _), (rt, _) = cp._mean_grain(soil), cp._mean_grain(stone)
    probes = [
        ContactProbe("pair", soil.atom_type, soil.atom_type, rs, rs, 4.0, density_kg_m3=soil.density_kg_m3),
        ContactProbe("pair", stone.atom_type, stone.atom_type, rt, rt, 8.0, density_kg_m3=stone.density_kg_m3),
        ContactProbe("pair", stone.atom_type, soil.atom_type, rt, rs, 4.0, density_kg_m3=soil.density_kg_m3),
    ]
    path = contactcheck.write_contact_check(inputs, probes, out)
    done = liggghts.run(path.name, cwd=out, np=1, timeout_s=300)
    assert done.ok, done.output[-3000:]
    rows = {int(m.group(1)): m.groups()[1:] for m in PROBE_RE.finditer(done.output)}
    return base, probes, rows


@pytest.fixture(scope="module")
def plastic_contacts(tmp_path_factory):
    # and unloads almost elastically (k2max = 1.05 k1): the rest overlap is F / k1
    return run_probes(tmp_path_factory.mktemp("overdamped"), overdamped=True, stiffness_ratio=1.05)


def measured_stiffness(probe, row):
    _, z, z_anchor = row
    return probe.force_n / (probe.radius_i_m + probe.radius_j_m - (float(z) - float(z_anchor)))


@pytest.mark.liggghts
def test_like_pairs_load_with_the_baseline_stiffness(plastic_contacts):
    base, probes, rows = plastic_contacts
    for k, p in enumerate(probes[:2], start=1):
        assert measured_stiffness(p, rows[k]) == pytest.approx(base.contact_pair(p.i, p.j).kn_n_per_m, rel=0.01)


@pytest.mark.liggghts
def test_unlike_pairs_follow_the_hooke_formula(plastic_contacts):
    """Stone-soil k1 is whatever LIGGGHTS' Hooke law gives the two matched moduli:
    the binary agrees with the formula srmgen uses."""
    base, probes, rows = plastic_contacts
    p = probes[2]
    moduli = cp.matched_moduli(base)
    y = [moduli[p.i], moduli[p.j]]
    e_star = 1.0 / sum((1 - cp.POISSON ** 2) / e for e in y)
    mi = timestep.sphere_mass(p.radius_i_m, p.density_kg_m3)
    mj = timestep.sphere_mass(p.radius_j_m, p.density_kg_m3)
    r_eff = p.radius_i_m * p.radius_j_m / (p.radius_i_m + p.radius_j_m)
    expected = cp.hooke_kn(e_star, r_eff, mi * mj / (mi + mj), cp.CHARACTERISTIC_VELOCITY_M_S)
    assert measured_stiffness(p, rows[3]) == pytest.approx(expected, rel=0.01)
    # and it stays near the baseline's stone-soil kn
    assert 0.5 < expected / base.contact_pair(p.i, p.j).kn_n_per_m < 2.0


@pytest.mark.liggghts
def test_a_bouncing_contact_keeps_a_plastic_overlap(tmp_path):
    """Damped at 0.3 of critical the probe overshoots and comes to rest on the
    stiffer unloading branch: deeper than F / k1, as plasticity demands."""
    base, probes, rows = run_probes(tmp_path, overdamped=False)
    for k, p in enumerate(probes[:2], start=1):
        assert measured_stiffness(p, rows[k]) < 0.97 * base.contact_pair(p.i, p.j).kn_n_per_m
