"""One prepared specimen for the runs that prepare the same one: the preparation key, srmgen run
--packing-from, and the ensemble engine sharing preparations (issue: long horizons, many runs at once)."""
from __future__ import annotations

import copy
import json
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
import tomli_w

from post.rundir import compute
from srmgen import deck, ensemble, runfolder
from srmgen.ensemble import Job, Variant
from srmgen.resolve import resolve
from srmgen.spec import load_spec, parse_spec

REPO = Path(__file__).resolve().parent.parent


def _data(**changes) -> dict:
    data = tomllib.loads((REPO / "decks" / "diagnose_smoke.toml").read_text())
    data["material"]["gradation"] = str(REPO / "decks" / data["material"]["gradation"])
    data["cycles"] = 2
    data.update(changes)
    return data


def _key(data: dict) -> str:
    return deck.preparation_key(resolve(parse_spec(data)).inputs)


def test_both_cells_decks_end_their_preparation_at_the_marker_once():
    for cell in ("cylinder", "periodic"):
        text = deck.deck_text(resolve(parse_spec(_data(specimen={"diameter_mm": 50, "height_mm": 100,
                                                                 "cell": cell}))).inputs)
        assert text.count(deck.PREPARATION_END) == 1
        assert "label loading" in text.partition(deck.PREPARATION_END)[2]


def test_the_key_changes_with_what_prepares_the_specimen_only():
    base = _key(_data())
    rolling = [_key(_data(effects=["rolling_resistance"],
                          effect_parameters={"rolling_resistance": {"coefficient": mu}})) for mu in (0.1, 0.3)]
    # the name, and effects that act from the loading on, do not change the prepared specimen
    assert _key(_data(name="another")) == base
    assert _key(_data(effects=["fouling_lubrication"])) == base
    assert rolling[0] == rolling[1] != base               # its contact model (history) differs from the start
    assert _key(_data(seed=12)) != base
    assert _key(_data(effects=["soil_softening"])) != base   # softens the soil before the settling
    assert _key(_data(cycles=3)) != base                     # the files' cycle tags


def test_share_packings_prepares_each_key_once(tmp_path):
    jobs = [Job(name, tmp_path / f"{name}.toml", tmp_path / name, 1) for name in "abcde"]
    keys = {tmp_path / "a": "k1", tmp_path / "b": "k2", tmp_path / "c": "k1", tmp_path / "d": "k3",
            tmp_path / "e": "k3"}
    first, then = ensemble.share_packings(jobs, {"k3": tmp_path / "earlier"}, keys)
    assert [j.label for j in first] == ["a", "b"]
    assert {j.label: j.packing_from for j in then} == {"c": tmp_path / "a", "d": tmp_path / "earlier",
                                                        "e": tmp_path / "earlier"}


def _cli(args, cwd):
    return subprocess.run([sys.executable, "-m", "srmgen.cli", *args], capture_output=True, text=True, cwd=cwd)


@pytest.mark.liggghts
def test_variants_share_preparations_and_load_the_same_specimen(tmp_path):
    """Four variants, two specimens: the fouling run loads the baseline's packing, the second rolling
    resistance the first's; a run of the baseline case itself through --packing-from agrees with the
    baseline far inside the seed spread (porosity sd about 0.002, docs/periodic.md)."""
    base = parse_spec(_data(name="share"))
    variants = [Variant("baseline", 1), Variant("fouling", 1, ("fouling_lubrication",)),
                Variant("rr1", 1, ("rolling_resistance",), {"rolling_resistance": {"coefficient": 0.1}}),
                Variant("rr3", 1, ("rolling_resistance",), {"rolling_resistance": {"coefficient": 0.3}})]
    outcomes = ensemble.run_all(base, variants, tmp_path / "work", np=1, workers=2)
    assert all(o.ok for o in outcomes.values()), {k: o.reason for k, o in outcomes.items()}
    manifests = {k: json.loads((o.run_dir / runfolder.MANIFEST_FILE).read_text()) for k, o in outcomes.items()}
    assert "packing_from" not in manifests["baseline"] and "packing_from" not in manifests["rr1"]
    for run, donor in (("fouling", "baseline"), ("rr3", "rr1")):
        assert manifests[run]["packing_from"]["run"] == str(outcomes[donor].run_dir.resolve())
        assert manifests[run]["packing_from"]["restart_sha256"] == runfolder.sha256(
            runfolder.restarts(outcomes[donor].run_dir)[0])
        # the prepared specimen is the donor's, particle for particle
        first = sorted((outcomes[run].run_dir / "dumps").glob("particles_c0.txt"))[0]
        assert first.read_bytes() == (outcomes[donor].run_dir / "dumps" / first.name).read_bytes()

    # the baseline case loaded from the baseline's own packing: the same specimen, loaded again
    case = tmp_path / "same.toml"
    case.write_text(tomli_w.dumps(ensemble.case_data(base, variants[0])))
    again = _cli(["run", str(case), "--out", str(tmp_path / "again"), "--np", "1", "--quiet",
                  "--packing-from", str(outcomes["baseline"].run_dir)], tmp_path)
    assert again.returncode == 0, again.stderr
    ours, theirs = (compute(p)["cycles"][-1] for p in (tmp_path / "again", outcomes["baseline"].run_dir))
    assert abs(ours["porosity"] - theirs["porosity"]) < 2e-4
    assert ours["resilient_axial_strain"] == pytest.approx(theirs["resilient_axial_strain"], rel=0.02)
    assert abs(ours["plastic_axial_strain"] - theirs["plastic_axial_strain"]) < 1e-4

    # a donor that prepares another specimen is refused before anything is written
    other = tmp_path / "other.toml"
    other.write_text(tomli_w.dumps(dict(copy.deepcopy(ensemble.case_data(base, variants[0])), seed=99)))
    refused = _cli(["run", str(other), "--out", str(tmp_path / "refused"), "--np", "1",
                    "--packing-from", str(outcomes["baseline"].run_dir)], tmp_path)
    lines = refused.stderr.strip().splitlines()
    assert refused.returncode == 2 and len(lines) == 1 and lines[0].startswith("srmgen: error: --packing-from: ")
    assert not (tmp_path / "refused").exists()
