"""A specimen prepared at half its contact stiffness and loaded at the full one, run by LIGGGHTS: its
prepared contacts carry the loading's springs, and the switch does not move the packing."""
import json
import re

import numpy as np
import pytest
import tomli_w

from post import readers
from srmgen.run import run

pytestmark = pytest.mark.liggghts      # every test here runs the LIGGGHTS binary


@pytest.fixture(scope="module")
def stiffened_run(tmp_path_factory, repo):
    """The smoke specimen at 240 particles and 4 kPa (its soil contacts at half stiffness keep the
    stiffness level 589, above the allowed 500), one cycle, one rank (~1.5 min)."""
    root = tmp_path_factory.mktemp("stiffened")
    case = {
        "name": "stiffened", "seed": 1, "cycles": 1,
        "material": {"gradation": str(repo / "decks" / "gradation_jinan.toml"), "rock_content_percent": 30,
                     "n0": 0.40, "max_size_mm": 10},
        "loading": {"frequency_hz": 10, "confining_kpa": 4, "axial_amplitude_kpa": 1.2},
        "specimen": {"diameter_mm": 50, "height_mm": 100},
        "resolution": {"target_particles": 240, "min_particle_mm": 1.0, "prep_stiffness_scale": 0.5},
    }
    path = root / "stiffened.toml"
    path.write_text(tomli_w.dumps(case))
    return run(path, np=1, runs_root=root, show_progress=False, timeout_s=1200)


def _pair_table(deck: str, name: str, phase: str) -> np.ndarray:
    """A per-type-pair table of the deck as an (n, n) array: the loading's (the common set-up's, its
    first line) or the preparation's (its second)."""
    lines = [l for l in deck.splitlines() if f"property/global {name} peratomtypepair" in l]
    values = lines[0 if phase == "loading" else 1].split("peratomtypepair")[1].split()
    n = int(values[0])
    return np.array([float(v) for v in values[1:]]).reshape(n, n)


def test_the_prepared_contacts_carry_the_loading_springs(stiffened_run):
    """At cycle 0 (after the switch, the settling and the probe) every grain contact's normal force is
    the loading's kn times its overlap, not the preparation's (half of it)."""
    summary = json.loads((stiffened_run / "summary.json").read_text())
    # LIGGGHTS ran the deck to its end (the servo's precision at 1.2 kPa of amplitude is judged apart)
    assert summary["returncode"] == 0 and summary["cycles_done"] == 1
    deck = (stiffened_run / "in.triaxial").read_text()
    kn, kn_prep = _pair_table(deck, "kn", "loading"), _pair_table(deck, "kn", "prep")
    assert np.allclose(kn_prep, 0.5 * kn)
    contacts = readers.contact_table(readers.last_snapshot(stiffened_run / "dumps" / "contacts_c0.txt"))
    grains = readers.last_snapshot(stiffened_run / "dumps" / "particles_c0.txt").data
    type_of = dict(zip(grains["id"].astype(int), grains["type"].astype(int)))
    t1 = np.array([type_of[i] for i in contacts["id1"]]) - 1
    t2 = np.array([type_of[i] for i in contacts["id2"]]) - 1
    fn = np.linalg.norm(contacts[["fnx", "fny", "fnz"]].to_numpy(), axis=1)
    ratio = fn / (kn[t1, t2] * contacts["delta"].to_numpy())
    assert len(ratio) > 200
    # the dashpots add a little where grains still move
    assert np.median(ratio) == pytest.approx(1.0, abs=1e-3)
    assert np.mean(np.abs(ratio - 1.0) < 0.05) > 0.95


def test_the_switch_to_the_loading_contacts_does_not_move_the_packing(stiffened_run):
    """Above the stiffness level the guard asks, the overlaps' shrinking leaves the porosity where the
    soft preparation put it (within 0.005; at the level 118, 20 kPa, it rose 0.009-0.014), and the
    servos hold sigma3 and the axial stress through the switch."""
    log = (stiffened_run / "log.liggghts").read_text()
    soft = float(re.findall(r"^SRMGEN prep friction_scale \S+ porosity (\S+)", log, re.M)[-1])
    stiffened = re.search(r"^SRMGEN prep stiffened porosity (\S+) height_m \S+ sig_ax_pa (\S+) sig_lat_pa (\S+)",
                          log, re.M)
    assert abs(float(stiffened.group(1)) - soft) < 0.005
    assert float(stiffened.group(3)) == pytest.approx(4e3, rel=0.1)
    prepared = re.search(r"^SRMGEN prepared porosity (\S+) .* sig_ax_pa (\S+) sig_lat_pa (\S+)", log, re.M)
    assert float(prepared.group(2)) == pytest.approx(4e3, rel=0.02)
    assert float(prepared.group(3)) == pytest.approx(4e3, rel=0.02)
