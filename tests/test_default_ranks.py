"""The ranks a run gets when none is named follow the benchmarks (srmgen.liggghts.default_ranks)."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from srmgen import liggghts, run as run_module
from srmgen.resolve import resolve
from srmgen.spec import load_spec

DECKS = Path(__file__).resolve().parents[1] / "decks"


@pytest.mark.parametrize("particles, clumps, cores, expected", [
    (427, False, 2, 1),                                     # smoke size: 2 ranks measured slower
    (liggghts.TWO_RANKS_FROM_PARTICLES - 1, False, 2, 1),
    (liggghts.TWO_RANKS_FROM_PARTICLES, False, 2, 2),
    (11_542, False, 2, 2),                                  # measured 1.76x faster on 2 ranks
    (11_542, True, 2, 1),                                   # clumps: never faster on 2 ranks
    (11_542, False, 1, 1),                                  # never more ranks than cores
])
def test_two_ranks_only_where_the_benchmarks_measured_a_speed_up(monkeypatch, particles, clumps, cores, expected):
    monkeypatch.setattr(liggghts, "available_cores", lambda: cores)
    assert liggghts.default_ranks(particles, clumps) == expected


def test_a_case_and_its_generated_folder_get_the_same_default(tmp_path, monkeypatch):
    monkeypatch.setattr(liggghts, "available_cores", lambda: 2)
    case = resolve(load_spec(DECKS / "smoke.toml"))
    from_case = run_module._default_ranks(case, DECKS / "smoke.toml")
    folder = tmp_path / "generated"
    folder.mkdir()
    atom_types = [{"kind": pc.kind} for pc in case.inputs.particle_classes]
    (folder / "manifest.json").write_text(json.dumps({"particles": case.design.particles, "atom_types": atom_types}))
    assert from_case == run_module._default_ranks(None, folder) == liggghts.default_ranks(case.design.particles, False)
    (folder / "manifest.json").write_text(json.dumps({"particles": 20_000, "atom_types": atom_types}))
    assert run_module._default_ranks(None, folder) == 2
    (folder / "manifest.json").write_text(json.dumps({"particles": 20_000, "atom_types": [{"kind": "multisphere"}]}))
    assert run_module._default_ranks(None, folder) == 1
