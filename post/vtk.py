"""ParaView files: particles as a point cloud, contacts as force-carrying lines.

Both are VTK XML unstructured grids (``.vtu``) written with meshio:
particles as vertex cells with point data, contacts as two-point line
cells with cell data. In ParaView, show particles with the *Point
Gaussian* representation scaled by ``radius`` (or a Glyph filter), and
contacts coloured (or tubed) by ``force``.
"""
from __future__ import annotations

from pathlib import Path

import meshio
import numpy as np
import pandas as pd

from post.fabric import POSITION_1, branch_vectors, normal_force_magnitude

_VECTOR_FIELDS = {"velocity": ("vx", "vy", "vz"), "force": ("fx", "fy", "fz")}


def write_particles(particles: pd.DataFrame, path, displacement: pd.DataFrame | None = None) -> Path:
    """Write particles as a VTU point cloud.

    Parameters
    ----------
    particles : pandas.DataFrame
        ``id x y z radius`` and optionally ``type vx vy vz fx fy fz``.
    path : str or Path
        Output ``.vtu`` file.
    displacement : pandas.DataFrame, optional
        From :func:`post.fabric.displacements`; matched by ``id`` (particles
        it lacks get NaN).

    Point data: ``id``, ``radius``, ``type``, ``velocity`` and ``force``
    (if dumped), ``displacement`` (vector) and ``displacement_magnitude``.
    """
    n = len(particles)
    data = {"id": particles["id"].to_numpy(), "radius": particles["radius"].to_numpy(dtype=float)}
    if "type" in particles:
        data["type"] = particles["type"].to_numpy()
    for name, cols in _VECTOR_FIELDS.items():
        if set(cols) <= set(particles.columns):
            data[name] = particles[list(cols)].to_numpy(dtype=float)
    if displacement is not None:
        moved = particles[["id"]].merge(displacement[["id", "dx", "dy", "dz", "displacement"]], on="id", how="left")
        data["displacement"] = moved[["dx", "dy", "dz"]].to_numpy(dtype=float)
        data["displacement_magnitude"] = moved["displacement"].to_numpy(dtype=float)
    mesh = meshio.Mesh(particles[["x", "y", "z"]].to_numpy(dtype=float),
                       [("vertex", np.arange(n).reshape(-1, 1))], point_data=data)
    path = Path(path)
    mesh.write(path)
    return path


def write_contacts(contacts: pd.DataFrame, path, period=None) -> Path:
    """Write contacts as VTU line segments from centre 1 to centre 2.

    Cell data: ``force`` (normal force magnitude, see
    :func:`post.fabric.normal_force_magnitude`; 0 for geometric contacts),
    ``id1``, ``id2``. Periodic contacts are drawn from particle 1 along
    the minimum-image branch, so they stick out of the box instead of
    spanning it.
    """
    start = contacts[POSITION_1].to_numpy(dtype=float)
    end = start + branch_vectors(contacts, period)
    n = len(contacts)
    points = np.empty((2 * n, 3))
    points[0::2], points[1::2] = start, end
    has_force = {"fx", "fy", "fz"} <= set(contacts.columns)
    cell_data = {"force": [normal_force_magnitude(contacts, period) if has_force else np.zeros(n)],
                 "id1": [contacts["id1"].to_numpy()], "id2": [contacts["id2"].to_numpy()]}
    mesh = meshio.Mesh(points, [("line", np.arange(2 * n).reshape(n, 2))], cell_data=cell_data)
    path = Path(path)
    mesh.write(path)
    return path
