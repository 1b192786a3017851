"""The case option ``[specimen] cell``: checked input, the periodic deck's shape, the cylinder untouched."""
from __future__ import annotations

import json
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
import tomli_w

from srmgen import deck, deckplan, example, periodic, spec, walls
from srmgen.errors import InputError
from srmgen.generate import generate
from srmgen.resolve import resolve
from srmgen.runfolder import RESOLVED_SPEC

REPO = Path(__file__).resolve().parent.parent
BASE = REPO / "decks" / "diagnose_smoke.toml"


def case(tmp_path: Path, name: str = "case", **specimen) -> Path:
    data = tomllib.loads(BASE.read_text())
    data["name"] = name
    data["material"]["gradation"] = str(REPO / "decks" / data["material"]["gradation"])
    data["specimen"].update(specimen)
    path = tmp_path / f"{name}.toml"
    path.write_text(tomli_w.dumps(data))
    return path


def cli(args, cwd):
    return subprocess.run([sys.executable, "-m", "srmgen.cli", *args], capture_output=True, text=True, cwd=cwd)


def one_error_line(result) -> str:
    assert result.returncode == 2, result.stderr
    assert "Traceback" not in result.stderr and result.stdout == ""
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("srmgen: error: ")
    return lines[0]


@pytest.mark.parametrize("value", ["box", "Periodic", "", 1, True, ["periodic"], 0.5])
def test_bad_cell_value_is_one_line_naming_the_field_and_the_choices(tmp_path, value):
    line = one_error_line(cli(["generate", str(case(tmp_path, cell=value)), "--out", str(tmp_path / "out")],
                              tmp_path))
    assert "specimen.cell" in line and "cylinder, periodic" in line
    assert not (tmp_path / "out").exists()


def test_periodic_cell_with_clumps_is_refused_in_one_line(tmp_path):
    data = tomllib.loads(case(tmp_path, cell="periodic").read_text())
    data["effects"] = ["real_shape"]
    path = tmp_path / "clumps.toml"
    path.write_text(tomli_w.dumps(data))
    line = one_error_line(cli(["generate", str(path), "--out", str(tmp_path / "out")], tmp_path))
    assert "specimen.cell" in line and "multisphere" in line and "'cylinder'" in line
    assert not (tmp_path / "out").exists()
    # the same case in the cylinder is fine
    data["specimen"]["cell"] = "cylinder"
    path.write_text(tomli_w.dumps(data))
    assert cli(["generate", str(path), "--out", str(tmp_path / "cyl")], tmp_path).returncode == 0


def test_check_refuses_any_multisphere_class():
    from srmgen import multisphere

    inputs = example.example_inputs("smoke")
    periodic.check(inputs)          # spheres only: fine
    clumped = multisphere.with_stone_clumps(inputs, 1)
    assert any(pc.kind == "multisphere" for pc in clumped.particle_classes)
    with pytest.raises(InputError) as err:
        periodic.configure(clumped)
    assert err.value.field == "specimen.cell"


def test_default_and_explicit_cylinder_give_the_same_folder(tmp_path):
    default = generate(case(tmp_path, "a"), out=tmp_path / "a")
    explicit = generate(case(tmp_path, "a2", cell="cylinder"), out=tmp_path / "b")
    a = (default / deck.DECK_NAME).read_text()
    b = (explicit / deck.DECK_NAME).read_text().replace("a2", "a")
    assert a == b
    # a cylinder folder's resolved spec does not mention the cell (as before the option existed)
    assert "cell" not in tomllib.loads((default / RESOLVED_SPEC).read_text())["specimen"]
    assert sorted(p.name for p in (default / "meshes").iterdir()) == sorted(
        ["bottom.stl", "top.stl"] + [f"{walls.panel_name(i)}.stl" for i in range(8)])


def test_periodic_folder_regenerates_byte_identical_from_its_resolved_spec(tmp_path):
    first = generate(case(tmp_path, cell="periodic"), out=tmp_path / "first")
    resolved = tomllib.loads((first / RESOLVED_SPEC).read_text())
    assert resolved["specimen"]["cell"] == "periodic"
    again = generate(first / RESOLVED_SPEC, out=tmp_path / "again")
    hashes = [json.loads((f / "manifest.json").read_text())["input_hashes"] for f in (first, again)]
    deck_files = sorted(set(hashes[0]) - {"case.toml"})
    assert {k: hashes[0][k] for k in deck_files} == {k: hashes[1][k] for k in deck_files}
    assert sorted(p.name for p in (first / "meshes").iterdir()) == ["bottom.stl", "top.stl"]


def test_periodic_deck_numbers(tmp_path):
    resolved = resolve(spec.load_spec(case(tmp_path, cell="periodic")))
    inputs = resolved.inputs
    assert inputs.cell == "periodic" and inputs.timestep_safety == periodic.TIMESTEP_SAFETY
    cylinder = resolve(spec.load_spec(case(tmp_path, "c"))).inputs
    p, pc = periodic.plan(inputs), deckplan.plan(cylinder)
    # same particles and cross-section area as the cylinder; its own time-step margin
    assert p.width_m ** 2 == pytest.approx(np.pi * (0.5 * inputs.diameter_m) ** 2, rel=1e-12)
    assert p.base.timestep.dt_crit_s == pytest.approx(pc.timestep.dt_crit_s, rel=1e-12)
    assert 1.0 / periodic.TIMESTEP_SAFETY <= p.base.timestep.margin < 1.0 / periodic.TIMESTEP_SAFETY * 1.01
    # samples of the lateral stress exist on every history and thermo step
    assert p.history_every % p.deform_every == 0 and p.thermo_every % p.deform_every == 0
    assert p.deform_every * p.base.dt_s == pytest.approx(periodic.DEFORM_INTERVAL_S, rel=0.2)
    # one box update corrects LATERAL_LOOP_GAIN of the error at the affine modulus
    assert p.lateral_gain_per_pa_s * p.affine_modulus_pa * p.deform_every * p.base.dt_s == pytest.approx(
        periodic.LATERAL_LOOP_GAIN)
    text, _ = periodic.render(inputs)
    assert "boundary        p p f" in text and "fix lat all deform" in text and "remap x" in text
    assert "panel" not in text.replace("panel type", "")
    assert "clear\n" in text                         # the platen is made anew from a restart
    names = [c for c, _ in periodic.history_columns()]
    for column in ("sig_axial_pa", "sig_lateral_pa", "height_m", "area_m2", "volume_m3", "porosity", "cycle",
                   "time_s", "step", "z_top_m", "z_bottom_m", "sig1_target_pa", "sig3_target_pa"):
        assert column in names
    assert not any(n.startswith("sig_p") for n in names)


def test_platen_mesh_tiles_the_box_exactly():
    width = 0.0443
    for up in (True, False):
        mesh = periodic.platen_mesh(width, 0.1, up)
        assert mesh.area == pytest.approx(width ** 2, rel=1e-12)
        assert np.allclose(mesh.vertices[:, :2].min(axis=0), -width / 2)
        assert np.allclose(mesh.vertices[:, :2].max(axis=0), width / 2)
        assert np.allclose(mesh.vertices[:, 2], 0.1)
        assert np.allclose(mesh.face_normals[:, 2], 1.0 if up else -1.0)
        # every triangle's centre inside the box: LIGGGHTS would wrap it otherwise
        assert (np.abs(mesh.triangles_center[:, :2]) < width / 2).all()


def test_parse_keeps_the_cell_through_the_input_dict():
    data = tomllib.loads(BASE.read_text())
    data["specimen"]["cell"] = "periodic"
    parsed = spec.parse_spec(data, base_dir=REPO / "decks")
    assert parsed.cell == "periodic"
    assert spec.parse_spec(spec.to_input_dict(parsed), base_dir=REPO / "decks").cell == "periodic"
    del data["specimen"]["cell"]
    assert spec.parse_spec(data, base_dir=REPO / "decks").cell == "cylinder"


def test_loading_errors_of_a_history_without_panels():
    import pandas as pd

    from srmgen.assess import loading_errors

    names = [c for c, _ in periodic.history_columns()]
    t = np.linspace(0.0, 0.2, 101)
    rows = {n: np.zeros_like(t) for n in names}
    rows.update(cycle=np.where(t > 0, np.ceil(t / 0.1), 0), time_s=t,
                sig_axial_pa=260e3 - 60e3 * np.cos(2 * np.pi * 10 * t),
                sig_lateral_pa=200e3 + 4e3 * np.sin(2 * np.pi * 10 * t))
    errors = loading_errors(pd.DataFrame(rows), 200e3, 200e3, 320e3, 10.0)
    assert errors["sigma3_error_max"] == pytest.approx(0.02, rel=0.01)
    assert errors["panel_stress_error_max"] == errors["sigma3_error_max"]
    assert errors["axial_amplitude_error_max"] < 1e-3 and errors["cycles_carried"] == 2


def test_the_axial_amplitude_is_the_loading_harmonic_not_the_rattle():
    """A sinusoid at the target with a few one-sample spikes (a grain knocking on the platen): the
    harmonic amplitude stays within the tolerance (a 50 kPa spike on one of 50 samples moves it by
    2 kPa of 60), the sampled (max - min) / 2 does not."""
    import pandas as pd

    from srmgen.assess import TOLERANCE, harmonic_amplitudes, loading_errors

    t = np.linspace(0.0, 0.3, 151)[1:]
    sigma = 260e3 - 60e3 * np.cos(2 * np.pi * 10 * t)
    spikes = np.zeros_like(t)
    spikes[[24, 60, 124]] = [45e3, -30e3, 50e3]     # two on a peak, one on the way up
    history = pd.DataFrame({"time_s": t, "cycle": np.ceil(t / 0.1 - 1e-9), "sig_axial_pa": sigma + spikes,
                            "sig_lateral_pa": np.full_like(t, 200e3)})
    harmonic = harmonic_amplitudes(history, "sig_axial_pa", 10.0)
    assert list(harmonic.index) == [1, 2, 3]
    assert np.all(np.abs(harmonic / 60e3 - 1) < 0.04)
    errors = loading_errors(history, 200e3, 200e3, 320e3, 10.0)
    assert errors["axial_amplitude_error_max"] < TOLERANCE
    assert errors["axial_peak_error_max"] > 0.3
