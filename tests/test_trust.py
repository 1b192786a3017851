"""The report's trust warnings: each check against its limit, and on the suite's real smoke run."""
from __future__ import annotations

import pytest

from post import trust

STONE, SOIL = {"phase": "stone", "diameter_mm": 20.0}, {"phase": "soil", "diameter_mm": 4.0}


def test_the_specimen_ratio_is_flagged_below_the_standards_six():
    assert trust.specimen_ratio(6 * 20.0, [STONE, SOIL]) is None
    flagged = trust.specimen_ratio(5.9 * 20.0, [STONE, SOIL])
    assert flagged.key == "specimen_to_particle_ratio" and flagged.value == pytest.approx(5.9)


def test_few_particles_are_flagged_and_enough_are_not():
    assert trust.particle_count(trust.PARTICLES_MIN) is None
    assert trust.particle_count(trust.PARTICLES_MIN - 1).value == trust.PARTICLES_MIN - 1


def test_coarse_graining_is_flagged_only_when_soil_grains_reach_the_stones():
    assert trust.grain_overlap([STONE, SOIL], 1.0) is None
    assert trust.grain_overlap([STONE, {"phase": "soil", "diameter_mm": 20.0}], 4.0).value == 4.0
    assert trust.grain_overlap([SOIL], 4.0) is None            # no stones: nothing to lose


def test_the_stiffness_check_uses_the_median_over_cycles():
    rows = [{"resilient_modulus_mpa": m} for m in (None, 100.0, 150.0, 1.0)]
    assert trust.stiffness(rows) is None                        # median 100 MPa: plausible
    low = trust.stiffness([{"resilient_modulus_mpa": m} for m in (3.0, 4.0, 1e4)])
    assert low.key == "resilient_modulus" and low.value == 4.0
    assert trust.stiffness([{"cycle": 0}]) is None              # a run without moduli: not judged


@pytest.mark.liggghts
def test_the_smoke_run_is_flagged_for_what_the_issue_found(smoke_run):
    from post.rundir import compute
    from srmgen.runfolder import RunFolder

    run = RunFolder.open(smoke_run)
    found = {c.key: c for c in trust.concerns(run, compute(smoke_run))}
    classes = run.manifest["design"]["classes"]
    assert "particles" in found and found["particles"].value == run.manifest["particles"]
    # at its coarse-graining factor the smoke case's soil grains are as large as its stones
    soil = max(c["diameter_mm"] for c in classes if c["phase"] == "soil")
    assert ("coarse_graining" in found) == (soil >= min(c["diameter_mm"] for c in classes if c["phase"] == "stone"))
    # its resilient modulus (a few MPa) is an order below compacted soil-rock mixtures
    assert found["resilient_modulus"].value < trust.RESILIENT_MODULUS_PLAUSIBLE_MPA[0]
