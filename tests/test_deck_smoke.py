"""The smoke deck end to end on the real binary, 2 MPI ranks.

Preparation reaches the target porosity; over the cyclic loading every
lateral panel holds sigma3 and the axial stress follows the sinusoid; no
particle is lost; every cycle end leaves its dumps and restart; a rerun on the
same ranks writes the identical history.
"""
from __future__ import annotations

import math
import numpy as np
import pandas as pd
import pytest

from srmgen import deck, example, liggghts

pytestmark = pytest.mark.liggghts      # every test here runs the LIGGGHTS binary

NP = 2


def run_smoke(folder):
    inputs = example.example_inputs("smoke")
    deck.write_deck(inputs, folder)
    done = liggghts.run(deck.DECK_NAME, cwd=folder, np=NP, timeout_s=900)
    assert done.ok, done.output[-4000:]
    return inputs, done


@pytest.fixture(scope="module")
def smoke(tmp_path_factory):
    folder = tmp_path_factory.mktemp("smoke")
    inputs, done = run_smoke(folder)
    history = pd.read_csv(folder / "history.txt", sep=r"\s+")
    return inputs, done, folder, history


def srmgen_line(output: str, head: str) -> dict[str, str]:
    line = next(l for l in output.splitlines() if l.startswith("SRMGEN " + head))
    words = line.split()[1 + len(head.split()):]
    return dict(zip(words[::2], words[1::2]))


def loading(history: pd.DataFrame) -> pd.DataFrame:
    return history[history.cycle >= 1]


def test_history_has_the_documented_columns(smoke):
    inputs, _, _, history = smoke
    assert list(history.columns) == [name for name, _ in deck.history_columns(inputs.n_panels)]
    assert history.cycle.max() == inputs.cycles
    assert np.all(np.diff(history.step) > 0)


def test_prepared_porosity_within_tolerance(smoke):
    inputs, done, _, history = smoke
    n_particles = sum(pc.count for pc in inputs.particle_classes)
    assert f"SRMGEN inserted {n_particles} of {n_particles}" in done.output
    got = srmgen_line(done.output, "prepared")
    n = float(got["porosity"])
    assert abs(n - inputs.target_porosity) <= 0.02
    assert float(got["target"]) == inputs.target_porosity
    # the history's porosity (solid volume / cell volume from wall positions) agrees
    assert abs(history.porosity.iloc[0] - n) < 0.005
    # and the specimen kept about its shape (not a thin tall column)
    assert float(got["height_m"]) == pytest.approx(inputs.height_m, rel=0.15)
    assert 2 * float(got["radius_m"]) == pytest.approx(inputs.diameter_m, rel=0.1)


def test_every_panel_holds_sigma3(smoke):
    inputs, _, _, history = smoke
    load = loading(history)
    s3 = inputs.sigma3_pa
    assert np.allclose(load.sig3_target_pa, s3)
    for i in range(inputs.n_panels):
        sig = load[f"sig_p{i:02d}_pa"]
        assert abs(sig.mean() / s3 - 1) < 0.05, i
        assert math.sqrt(((sig - s3) ** 2).mean()) / s3 < 0.05, i
    assert abs(load.sig_lateral_pa.mean() / s3 - 1) < 0.05


def test_axial_stress_follows_the_sinusoid(smoke):
    inputs, done, _, history = smoke
    load = loading(history)
    w = 2 * math.pi * inputs.frequency_hz
    amp = 0.5 * (inputs.sigma1_max_pa - inputs.sigma1_min_pa)
    mid = 0.5 * (inputs.sigma1_max_pa + inputs.sigma1_min_pa)
    for cycle, rows in load.groupby("cycle"):
        t = rows.time_s.to_numpy()
        design = np.column_stack([np.ones_like(t), np.cos(w * t), np.sin(w * t)])
        (m, a, b), *_ = np.linalg.lstsq(design, rows.sig_axial_pa.to_numpy(), rcond=None)
        assert abs(math.hypot(a, b) / amp - 1) < 0.05, (cycle, math.hypot(a, b))
        assert abs(m / mid - 1) < 0.05, cycle
        # the desired signal itself starts at sigma1_min: mid - amp cos(w t)
        assert np.allclose(rows.sig1_target_pa, mid - amp * np.cos(w * t), rtol=1e-6)
    # the peak the specimen carried
    assert load.sig_axial_pa.max() / inputs.sigma3_pa > 0.95 * inputs.sigma1_max_pa / inputs.sigma3_pa
    for k in range(1, inputs.cycles + 1):
        assert f"SRMGEN cycle {k}/{inputs.cycles} time " in done.output


def test_no_particle_is_lost(smoke):
    inputs, done, _, history = smoke
    n = sum(pc.count for pc in inputs.particle_classes)
    assert (history.atoms == n).all()
    assert f"SRMGEN done cycles {inputs.cycles} atoms {n} of {n}" in done.output


def test_dumps_and_restarts_at_every_cycle_end(smoke):
    inputs, _, folder, _ = smoke
    n = sum(pc.count for pc in inputs.particle_classes)
    width = len(str(inputs.cycles))
    for c in range(inputs.cycles + 1):
        tag = f"{c:0{width}d}"
        particles = (folder / "dumps" / f"particles_c{tag}.txt").read_text().splitlines()
        assert int(particles[3]) == n
        assert particles[8].split()[2:] == ["id", "type", "v_mol", "x", "y", "z", "radius", "vx", "vy", "vz",
                                            "fx", "fy", "fz", "omegax", "omegay", "omegaz"]
        assert len(particles) == 9 + n
        contacts = (folder / "dumps" / f"contacts_c{tag}.txt").read_text().splitlines()
        assert int(contacts[3]) > n          # a packed specimen: more contacts than particles
        assert len(contacts[9].split()) == 22
        assert int((folder / "dumps" / f"wallcontacts_c{tag}.txt").read_text().splitlines()[3]) > 0
        meshes = list((folder / "dumps").glob(f"mesh_c{tag}_*.stl"))
        assert len(meshes) == 1 and meshes[0].read_text().count("facet normal") > 0
        assert (folder / "restart" / f"cycle_{tag}.restart").stat().st_size > 0
    for c in inputs.dump_cycles:
        frames = sorted((folder / "dumps").glob(f"particles_c{c:0{width}d}_f*.txt"))
        assert len(frames) == inputs.frames_per_dump_cycle - 1


def test_rerun_on_the_same_ranks_gives_the_identical_history(smoke, tmp_path):
    _, _, folder, _ = smoke
    _, again = run_smoke(tmp_path)
    assert (tmp_path / "history.txt").read_bytes() == (folder / "history.txt").read_bytes()
    assert (tmp_path / "prep.txt").read_bytes() == (folder / "prep.txt").read_bytes()
