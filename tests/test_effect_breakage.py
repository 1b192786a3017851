"""Particle breakage on the real binary: weak stones break in the cell, strong ones stay whole.

Two runs of the diagnose-scale cell (one cycle, one rank each, side by side) that differ only in
the crushing strength. A clump moves as one rigid body, so all its spheres share one spin: the
number of distinct spins among the stone spheres counts the bodies, and rises to the number of
spheres when every stone has broken.
"""
import numpy as np
import pandas as pd
import pytest

from post.readers import last_snapshot
from srmgen import ensemble, resolve
from srmgen.effects import breakage
from srmgen.spec import load_spec

WEAK, STRONG = 0.1, 1000.0      # MPa: a breaking force of about 10 N (net sphere forces reach 60 N) and 100 kN
SPHERES_PER_STONE = 20


@pytest.fixture(scope="module")
def runs(repo, tmp_path_factory):
    work = tmp_path_factory.mktemp("breakage")
    text = (repo / "decks" / "diagnose_smoke.toml").read_text()
    case = work / "breakage_cell.toml"
    case.write_text(text.replace("cycles = 3", "cycles = 1").replace(
        'gradation = "gradation_jinan.toml"', f'gradation = "{repo / "decks" / "gradation_jinan.toml"}"'))
    spec = load_spec(case)
    variants = [ensemble.Variant(f"breakage-{s:g}", spec.seed, ("breakage",), {"breakage": {"crushing_strength_mpa": s}})
                for s in (WEAK, STRONG)]
    outcomes = ensemble.run_all(spec, variants, work / "runs", np=1, workers=2)
    types = [t for pc in resolve.resolve(spec).inputs.particle_classes if pc.phase == "stone" for t in pc.atom_types]
    return {s: outcomes[v.label] for s, v in zip((WEAK, STRONG), variants)}, types


def bodies(run_dir, cycle, stone_types):
    """(stone spheres, distinct spins among them) in a cycle's particle dump."""
    data = last_snapshot(run_dir / "dumps" / f"particles_c{cycle}.txt").data
    stones = data[data["type"].isin(stone_types)]
    return len(stones), len(np.unique(stones[["omegax", "omegay", "omegaz"]].to_numpy(), axis=0))


def test_the_breaking_force_is_the_strength_times_the_stone_diameter_squared(repo):
    inputs = resolve.resolve(load_spec(repo / "decks" / "diagnose_smoke.toml")).inputs
    stones = [pc for pc in inputs.particle_classes if pc.phase == "stone"]
    d = np.average([2 * max(pc.radii_m) for pc in stones], weights=[pc.count for pc in stones])
    assert breakage.threshold_n(inputs, 2.0) == pytest.approx(2e6 * d ** 2)


@pytest.mark.liggghts
def test_strong_stones_stay_whole(runs):
    outcomes, types = runs
    run = outcomes[STRONG]
    assert run.ok, run.reason
    for cycle in (0, 1):
        spheres, spins = bodies(run.run_dir, cycle, types)
        assert spheres > 0 and spins == spheres // SPHERES_PER_STONE


@pytest.mark.liggghts
def test_weak_stones_break_under_the_load_and_the_specimen_settles(runs):
    outcomes, types = runs
    weak, strong = outcomes[WEAK].run_dir, outcomes[STRONG].run_dir
    spheres, spins = bodies(weak, 0, types)
    assert spins == spheres // SPHERES_PER_STONE          # whole through the preparation
    spheres, spins = bodies(weak, 1, types)
    assert spins > 0.9 * spheres                          # nearly every stone released its spheres
    h_weak = pd.read_csv(weak / "history.txt", sep=r"\s+")["height_m"]
    h_strong = pd.read_csv(strong / "history.txt", sep=r"\s+")["height_m"]
    # the same prepared specimen (the trigger is off until the loading), then a collapse
    assert h_weak.iloc[0] == pytest.approx(h_strong.iloc[0], rel=1e-9)
    assert h_strong.iloc[-1] - h_weak.iloc[-1] > 1e-3
