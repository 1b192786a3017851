"""Lumpy soil as the study builds it (the real_shape effect's ``lumpy_soil = 1``): the 2.5-5 mm soil
classes as rigid clumps of 2, 3 and 4 overlapping spheres (srmgen.lumpysoil), beside the stone
clumps, one fix multisphere for all; the report says which classes are clumps."""
from __future__ import annotations

import json
import tomllib

import pytest
import tomli_w

from srmgen import capacity, deck, multisphere, resolve, spec
from support import DECKS


def smoke_with_shapes(lumpy_soil: int | None) -> dict:
    data = tomllib.loads((DECKS / "smoke.toml").read_text())
    data["material"]["gradation"] = str(DECKS / data["material"]["gradation"])
    data["effects"] = ["real_shape"]
    data["effect_parameters"] = {"real_shape": {"spheres_per_stone": 5}}
    if lumpy_soil is not None:
        data["effect_parameters"]["real_shape"]["lumpy_soil"] = lumpy_soil
    return data


def resolved(lumpy_soil: int | None) -> resolve.ResolvedCase:
    return resolve.resolve(spec.parse_spec(smoke_with_shapes(lumpy_soil), DECKS))


def test_lumpy_classes_become_clumps_after_the_stones():
    case = resolved(1)
    lumpy = [c.kind == "lumpy" for c in case.design.classes]
    assert any(lumpy) and not all(lumpy)
    classes = case.inputs.particle_classes
    lumps = [multisphere.read_template(multisphere.CLUMPS_DIR / f"lump_{k}.txt")[1].size for k in (2, 3, 4)]
    assert lumps == [2, 3, 4]
    ms_types = []
    for pc, is_lumpy in zip(classes, lumpy):
        if is_lumpy:
            assert pc.kind == "multisphere" and pc.phase == "soil"
            assert [t["nspheres"] for t in pc.params["templates"]] == [2, 3, 4]
            assert [t["file"] for t in pc.params["templates"]] == [f"templates/lump_{k}.txt" for k in (2, 3, 4)]
        else:
            assert pc.kind == ("multisphere" if pc.phase == "stone" else "sphere")
        ms_types += [t["ms_type"] for t in pc.params.get("templates", [])]
    assert sorted(ms_types) == list(range(1, len(ms_types) + 1))       # consecutive over all clump classes
    assert sum(bool(pc.params.get("define_integrator")) for pc in classes) == 1
    assert capacity.case_model(case) == "real_shape clumps n=5 + lumpy soil clumps"


def test_without_lumpy_soil_the_deck_is_unchanged():
    assert deck.deck_text(resolved(0).inputs) == deck.deck_text(resolved(None).inputs)
    assert all(pc.kind == "sphere" for pc in resolved(0).inputs.particle_classes if pc.phase == "soil")


@pytest.mark.liggghts
def test_lumpy_soil_runs_and_the_report_says_which_classes_are_clumps(tmp_path):
    from post.report import write_report
    from post.rundir import write_metrics
    from srmgen.run import run
    data = smoke_with_shapes(1)
    data.update(name="smoke_lumpy", cycles=1)
    path = tmp_path / "case.toml"
    path.write_text(tomli_w.dumps(data))
    folder = run(path, np=1, out=tmp_path / "run", show_progress=False, timeout_s=900)
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["status"] == "complete", summary["failure"]
    assert abs(summary["achieved_porosity"] - data["material"]["n0"]) <= 0.02
    case = resolved(1)
    counts = [(c.count, c.kind) for c in case.design.classes]
    per_stone = 5
    fewest = sum(n * (per_stone if k == "stone" else 2 if k == "lumpy" else 1) for n, k in counts)
    most = sum(n * (per_stone if k == "stone" else 4 if k == "lumpy" else 1) for n, k in counts)
    assert fewest <= summary["particles"] <= most           # the spheres LIGGGHTS made (atoms)
    write_metrics(folder)
    page = write_report(folder).read_text()
    assert "clumps of 3 spheres" in page and "clumps of 5 spheres" in page and "<td class=\"text\">spheres</td>" in page
