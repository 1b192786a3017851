"""Single contacts rendered from the triaxial deck's contact templates, run on
the real binary: the resting overlap under a known force gives kn (and the
tangential stretch gives kt) back within 1 %."""
from __future__ import annotations

import re

import pytest

from srmgen import contactcheck, example, liggghts
from srmgen.contactcheck import ContactProbe

pytestmark = pytest.mark.liggghts      # every test here runs the LIGGGHTS binary

PROBE_RE = re.compile(r"^SRMGEN probe (\d+) x (\S+) z (\S+)(?: z_anchor (\S+))?$", re.MULTILINE)


@pytest.fixture(scope="module")
def contact_run(tmp_path_factory):
    inputs = example.example_inputs("smoke")
    soil = next(pc for pc in inputs.particle_classes if pc.phase == "soil")
    stone = next(pc for pc in inputs.particle_classes if pc.phase == "stone")
    rs, rt = min(soil.radii_m), max(stone.radii_m)
    probes = [
        ContactProbe("pair", soil.atom_type, soil.atom_type, rs, rs, 4.0),
        ContactProbe("pair", soil.atom_type, stone.atom_type, rs, rt, 4.0),
        ContactProbe("pair", stone.atom_type, stone.atom_type, rt, rt, 8.0),
        ContactProbe("wall", soil.atom_type, inputs.wall_atom_type, rs, rs, 4.0),
        ContactProbe("wall", stone.atom_type, inputs.wall_atom_type, rt, rt, 8.0),
        # mu_soil_wall * 4 N = 1.8 N > 1 N: the tangential spring holds
        ContactProbe("tangential", soil.atom_type, inputs.wall_atom_type, rs, rs, 4.0, 1.0),
    ]
    out = tmp_path_factory.mktemp("contact")
    deck_path = contactcheck.write_contact_check(inputs, probes, out)
    done = liggghts.run(deck_path.name, cwd=out, np=1, timeout_s=300)
    assert done.ok, done.output[-3000:]
    rows = {int(m.group(1)): m.groups()[1:] for m in PROBE_RE.finditer(done.output)}
    assert len(rows) == len(probes)
    return inputs, probes, rows


def test_normal_stiffness_of_every_probe_within_one_percent(contact_run):
    inputs, probes, rows = contact_run
    spacing = 4 * max(max(p.radius_i_m, p.radius_j_m) for p in probes)
    for k, p in enumerate(probes, start=1):
        x, z, z_anchor = rows[k]
        if p.kind == "pair":
            overlap = p.radius_i_m + p.radius_j_m - (float(z) - float(z_anchor))
        else:
            overlap = p.radius_i_m - float(z)
        kn = inputs.contact_pair(p.i, p.j).kn_n_per_m
        assert p.force_n / overlap == pytest.approx(kn, rel=0.01), (k, p)
        if p.kind != "tangential":
            assert float(x) == pytest.approx((k - 0.5) * spacing, abs=1e-12)


def test_tangential_stiffness_within_one_percent(contact_run):
    inputs, probes, rows = contact_run
    spacing = 4 * max(max(p.radius_i_m, p.radius_j_m) for p in probes)
    k = next(i for i, p in enumerate(probes, start=1) if p.kind == "tangential")
    p = probes[k - 1]
    stretch = float(rows[k][0]) - (k - 0.5) * spacing
    kt = inputs.contact_pair(p.i, p.j).kt_n_per_m
    assert p.tangential_n / stretch == pytest.approx(kt, rel=0.01)


def test_rolling_resistance_and_cohesion_together_run(resolved, tmp_path):
    """Effects add their pair-model words in the order they are named; LIGGGHTS reads them in its own
    (cohesion before rolling_friction) and stops at the first step otherwise: the pair runs of a
    diagnosis named rolling resistance first and failed so."""
    inputs = resolved(["rolling_resistance", "cohesion"]).inputs
    soil = next(pc for pc in inputs.particle_classes if pc.phase == "soil")
    rs = min(soil.radii_m)
    deck_path = contactcheck.write_contact_check(
        inputs, [ContactProbe("pair", soil.atom_type, soil.atom_type, rs, rs, 4.0)], tmp_path)
    pair_style = next(line for line in deck_path.read_text().splitlines() if line.startswith("pair_style"))
    assert pair_style.index("cohesion sjkr") < pair_style.index("rolling_friction epsd2")
    done = liggghts.run(deck_path.name, cwd=tmp_path, np=1, timeout_s=300)
    assert done.ok, done.output[-3000:]
    assert len(PROBE_RE.findall(done.output)) == 1
