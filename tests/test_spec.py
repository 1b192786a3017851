import math
import subprocess
import sys

import pytest
import tomli_w

from srmgen import spec, specimen
from srmgen.errors import InputError
from support import BASE, DECKS


def with_change(path: str, value):
    data = {k: (dict(v) if isinstance(v, dict) else v) for k, v in BASE.items()}
    *parents, key = path.split(".")
    table = data
    for p in parents:
        table = table.setdefault(p, {})
    if value is DELETE:
        table.pop(key, None)
    else:
        table[key] = value
    return data


DELETE = object()

BAD = [
    ("colour", "red", "colour"),
    ("material.rock_content_percent", 130, "material.rock_content_percent"),
    ("material.rock_content_percent", -5, "material.rock_content_percent"),
    ("material.n0", 0.9, "material.n0"),
    ("material.n0", "loose", "material.n0"),
    ("material.density_kg_m3", 0, "material.density_kg_m3"),
    ("material.gradation", "nope.csv", "material.gradation"),
    ("material.gradation", {"size_mm": [1, 2], "percent_passing": [50, 40]}, "percent_passing"),
    ("material.grain", 1, "material.grain"),
    ("loading.frequency_hz", -1, "loading.frequency_hz"),
    ("loading.frequency_hz", DELETE, "loading.frequency_hz"),
    ("loading.confining_kpa", 0, "loading.confining_kpa"),
    ("loading.axial_amplitude_kpa", DELETE, "loading.axial_amplitude_kpa"),
    ("loading.sigma1_kpa", 300, "loading.axial_amplitude_kpa"),  # mixes the two styles
    ("loading.mode", "medium", "loading.mode"),
    ("loading.sigma1_min_kpa", 100, "loading.sigma1_min_kpa"),
    ("specimen.diameter_mm", 5, "specimen.diameter_mm"),
    ("specimen.height_mm", -200, "specimen.height_mm"),
    ("specimen.shape", "cube", "specimen.shape"),
    ("resolution.preset", "huge", "resolution.preset"),
    ("resolution.target_particles", 2, "resolution.target_particles"),
    ("resolution.coarse_graining", 0.5, "resolution.coarse_graining"),
    ("resolution.timestep_s", 1.0, "resolution.timestep_s"),
    ("cycles", 0, "cycles"),
    ("cycles", 2.5, "cycles"),
    ("seed", -3, "seed"),
    ("name", "has space", "name"),
    ("effects", "rolling", "effects"),
    ("output.dump_cycles", [99], "output.dump_cycles"),
    ("output.every", 3, "output.every"),
]


@pytest.mark.parametrize("path, value, field", BAD)
def test_bad_fields_name_the_key(path, value, field):
    data = with_change(path, value)
    if path == "loading.mode":
        data["loading"] = {"mode": value}
    with pytest.raises(InputError) as info:
        spec.parse_spec(data, DECKS)
    assert field in info.value.field
    assert info.value.allowed


def test_study_cases_parse_and_match_paper(paper):
    strong = spec.load_spec(DECKS / "strong_r30_n035.toml")
    assert strong.loading.frequency_hz == paper["loading_modes"]["strong"]["frequency_hz"]
    assert abs(strong.loading.sigma1_max_kpa - paper["loading_modes"]["strong"]["principal_stress_kpa"]) < 1
    assert abs(strong.loading.sigma3_kpa - paper["loading_modes"]["strong"]["confining_kpa"]) < 1
    names = {p.stem for p in DECKS.glob("*.toml")} - {"gradation_jinan"}
    assert {"lab_1hz", "lab_5hz", "lab_10hz", "strong_r30_n035", "weak_r30_n035",
            "weak_r30_n025", "weak_r50_n025", "weak_r70_n025", "smoke"} <= names
    for hz in paper["lab_tests"]["frequencies_hz"]:
        lab = spec.load_spec(DECKS / f"lab_{hz}hz.toml")
        assert lab.loading.sigma3_kpa == paper["lab_tests"]["confining_kpa"]
        assert lab.rock_content_percent == paper["lab_tests"]["rock_content_percent"]
        assert lab.cycles == paper["lab_tests"]["cycles"]


def test_round_trip_of_resolved_spec():
    original = spec.load_spec(DECKS / "strong_r30_n035.toml")
    again = spec.parse_spec(spec.to_input_dict(original))
    assert again.loading.sigma1_max_kpa == original.loading.sigma1_max_kpa
    assert again.gradation.percent_passing.tolist() == original.gradation.percent_passing.tolist()
    assert specimen.design(again) == specimen.design(original)


@pytest.mark.parametrize("rock", [0.0, 30.0, 50.0, 70.0])
def test_design_keeps_rock_content_and_volume(rock):
    case = spec.parse_spec(with_change("material.rock_content_percent", rock), DECKS)
    design = specimen.design(case)
    assert abs(design.rock_content_percent - rock) <= 2.0
    solid = sum(c.count * math.pi / 6 * (c.diameter_mm / 1e3) ** 3 for c in design.classes)
    # counts are rounded per class: the solid volume matches within half a particle per class
    largest = max(math.pi / 6 * (c.diameter_mm / 1e3) ** 3 for c in design.classes)
    assert abs(solid - design.solid_volume_m3) <= 0.5 * largest * len(design.classes)
    assert abs(design.particles - 400) <= 0.1 * 400


def test_coarse_graining_reduces_count():
    counts = []
    for k in (1.5, 3.0, 6.0):
        data = with_change("resolution", {"coarse_graining": k})
        counts.append(specimen.design(spec.parse_spec(data, DECKS)).particles)
    assert counts[0] > counts[1] > counts[2]


def test_generate_cli_rejects_bad_spec(tmp_path):
    bad = with_change("material.n0", 1.5)
    path = tmp_path / "bad.toml"
    path.write_text(tomli_w.dumps(bad))
    result = subprocess.run([sys.executable, "-m", "srmgen.cli", "generate", str(path), "--out",
                             str(tmp_path / "run")], capture_output=True, text=True)
    assert result.returncode == 2 and "material.n0" in result.stderr and "Traceback" not in result.stderr
    assert not (tmp_path / "run").exists()
