"""Lumpy soil as the study builds it (the real_shape effect's ``lumpy_soil = 1``): the 2.5-5 mm soil
classes as rigid clumps of 2, 3 and 4 overlapping spheres (srmgen.lumpysoil), beside the stone
clumps, one fix multisphere for all. The real run (rigid, on target, the report saying what each
class is modelled as) is tests/test_shape_cell.py."""
from __future__ import annotations

import tomllib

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
