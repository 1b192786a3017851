"""The report's 3D views of the real smoke run: the phases in their colours, the strong network."""
from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from post import paraview, views3d
from post.fabric import normal_force_magnitude
from post.rundir import read_cycle
from srmgen.runfolder import RunFolder


@pytest.fixture(scope="module")
def last(smoke_run):
    run = RunFolder.open(smoke_run)
    return run, read_cycle(max(run.dumps), run.dumps[max(run.dumps)])


def _has_colour(image: Image.Image, hex_colour: str, tolerance: int = 60) -> bool:
    """Whether some pixels are within ``tolerance`` (per channel) of the colour, shading allowed for."""
    target = np.array([int(hex_colour[k:k + 2], 16) for k in (1, 3, 5)])
    pixels = np.asarray(image.convert("RGB")).reshape(-1, 3).astype(int)
    return int((np.abs(pixels - target).max(axis=1) < tolerance).sum()) > 200


@pytest.mark.liggghts
def test_the_specimen_view_shows_each_phase_it_has_in_its_colour(last, tmp_path):
    run, state = last
    codes = paraview.phase_codes(run.manifest)
    path = views3d.specimen_view(state.particles, codes, tmp_path / "specimen.png", "smoke")
    present = {codes[int(t)] for t in state.particles["type"]}
    with Image.open(path) as image:
        assert image.size == views3d.WINDOW_PX
        assert all(_has_colour(image, views3d.PHASE_COLOURS[code]) for code in present)


@pytest.mark.liggghts
def test_the_strong_network_is_the_contacts_above_the_mean_force(last, tmp_path):
    _, state = last
    start, end, force = views3d.strong_contacts(state.contacts, state.period)
    every = normal_force_magnitude(state.contacts, state.period)
    assert len(force) == int((every > every.mean()).sum()) and force.min() > every.mean()
    # in a loaded granular packing fewer than half the contacts carry more than the mean force
    assert 0.2 < len(force) / len(every) < 0.5
    # each chain segment joins two touching particles: no longer than the sum of the two largest radii
    assert np.linalg.norm(end - start, axis=1).max() <= 2 * state.particles["radius"].max() * (1 + 1e-9)
    path = views3d.force_chain_view(state.particles, state.contacts, tmp_path / "chains.png", "smoke", state.period)
    with Image.open(path) as image:
        assert image.size == views3d.WINDOW_PX
