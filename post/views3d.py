"""3D pictures of a cycle, rendered off screen with pyvista (the ``viz`` extra): the specimen by
phase, and its strong force chains.

* :func:`specimen_view`: every particle as a sphere of its radius, coloured
  by phase (stone, lumpy soil, soil: :data:`post.paraview.PHASE_LABELS`).
* :func:`force_chain_view`: the strong contacts (normal force above the
  mean, the network that carries the deviator, Radjai et al. 1998) as tubes
  between the particle centres, thickness and colour by force; the weak
  network is left out so that the chains can be seen.

Both return the PNG path. Without pyvista, :func:`available` is False and
the report goes without them (everything else of ``srmgen post`` works).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from post.fabric import POSITION_1, branch_vectors, normal_force_magnitude
from srmgen.errors import InputError
from srmgen.extras import offscreen_pyvista

#: Phase colours (stone, lumpy soil, soil): grey stone, two earth tones.
PHASE_COLOURS = ("#8c8c8c", "#a0522d", "#d2b48c")
WINDOW_PX = (900, 900)


def _pyvista():
    return offscreen_pyvista("srmgen post", "the 3D views of the report")


def available() -> bool:
    """Whether pyvista (the ``viz`` extra) is installed, so the 3D views can be drawn."""
    try:
        _pyvista()
    except InputError:
        return False
    return True


def _spheres(pv, particles: pd.DataFrame):
    cloud = pv.PolyData(particles[["x", "y", "z"]].to_numpy(dtype=float))
    cloud["diameter"] = 2.0 * particles["radius"].to_numpy(dtype=float)
    return cloud


def specimen_view(particles: pd.DataFrame, phase_of_type: dict, path, title: str) -> Path:
    """The specimen's particles coloured by phase.

    Parameters
    ----------
    particles : pandas.DataFrame
        ``x y z radius type`` (m).
    phase_of_type : dict of int to int
        Atom type -> phase code (:func:`post.paraview.phase_codes`).
    path : path
        PNG to write.
    """
    pv = _pyvista()
    plotter = pv.Plotter(off_screen=True, window_size=WINDOW_PX)
    ball = pv.Sphere(radius=0.5, theta_resolution=16, phi_resolution=16)
    codes = np.array([phase_of_type.get(int(t), 2) for t in particles["type"]])
    labels = ("stone", "lumpy soil", "soil")
    for code, (label, colour) in enumerate(zip(labels, PHASE_COLOURS)):
        chosen = particles[codes == code]
        if len(chosen):
            glyphs = _spheres(pv, chosen).glyph(geom=ball, scale="diameter", orient=False)
            plotter.add_mesh(glyphs, color=colour, label=f"{label} ({len(chosen)})", smooth_shading=True)
    plotter.add_legend(bcolor="white", face="circle", size=(0.4, 0.16))
    return _shoot(plotter, title, path)


def strong_contacts(contacts: pd.DataFrame, period=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Start, end (m) and normal force (N) of the contacts above the mean normal force.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray, numpy.ndarray), shapes (s, 3), (s, 3), (s,)
    """
    force = normal_force_magnitude(contacts, period)
    strong = force > force.mean() if len(force) else np.zeros(0, dtype=bool)
    start = contacts[POSITION_1].to_numpy(dtype=float)[strong]
    return start, start + branch_vectors(contacts, period)[strong], force[strong]


def force_chain_view(particles: pd.DataFrame, contacts: pd.DataFrame, path, title: str, period=None) -> Path:
    """The strong force network as tubes, radius and colour by normal force; particles as faint points."""
    pv = _pyvista()
    start, end, force = strong_contacts(contacts, period)
    plotter = pv.Plotter(off_screen=True, window_size=WINDOW_PX)
    plotter.add_mesh(_spheres(pv, particles), color="#bfbfbf", point_size=3, opacity=0.35)
    if len(force):
        points = np.empty((2 * len(force), 3))
        points[0::2], points[1::2] = start, end
        lines = np.column_stack([np.full(len(force), 2), np.arange(0, 2 * len(force), 2),
                                 np.arange(1, 2 * len(force), 2)]).ravel()
        chains = pv.PolyData(points, lines=lines)
        chains.cell_data["force_n"] = force
        thickness = 0.25 * float(particles["radius"].median())
        tubes = chains.cell_data_to_point_data().tube(scalars="force_n", radius=0.3 * thickness,
                                                      radius_factor=4.0, n_sides=8)
        plotter.add_mesh(tubes, scalars="force_n", cmap="viridis",
                         scalar_bar_args={"title": "Normal force (N)", "fmt": "%.3g"})
    return _shoot(plotter, title, path)


def _shoot(plotter, title: str, path) -> Path:
    """Title, the one camera of both views (front, raised 20 degrees, turned 30), and the PNG."""
    plotter.add_text(title, font_size=11)
    plotter.view_xz()
    plotter.camera.elevation = 20
    plotter.camera.azimuth = 30
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    plotter.screenshot(str(path))
    plotter.close()
    return path
