"""ParaView files: particles as a point cloud, contacts as force-carrying lines, walls as meshes.

All are VTK XML unstructured grids (``.vtu``) written with meshio:
particles as vertex cells with point data, contacts as two-point line
cells and walls as triangles, both with cell data; :func:`write_collection`
writes a ParaView ``.pvd`` collection that puts a series of them on a time
axis. In ParaView, show particles with the *Point Gaussian* representation
scaled by ``radius`` (or a Glyph filter), contacts coloured (or tubed) by
``force``, walls coloured by ``normal_stress_pa``; colour integer codes
(``phase``, ``panel``) with *Interpret Values As Categories*.
"""
from __future__ import annotations

from pathlib import Path
from xml.sax.saxutils import quoteattr

import meshio
import numpy as np
import pandas as pd

from post.fabric import POSITION_1, branch_vectors, normal_force_magnitude

_VECTOR_FIELDS = {"velocity": ("vx", "vy", "vz"), "force": ("fx", "fy", "fz")}


def write_particles(particles: pd.DataFrame, path, displacement: pd.DataFrame | None = None,
                    phase_of_type: dict | None = None) -> Path:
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
    phase_of_type : dict of int to int, optional
        Atom type -> phase code (:data:`post.paraview.PHASE_LABELS`); types
        it lacks get -1.

    Point data: ``id``, ``radius``, ``type``, ``phase`` (with
    ``phase_of_type``), ``velocity`` and ``force`` (if dumped),
    ``displacement`` (vector) and ``displacement_magnitude``.
    """
    n = len(particles)
    data = {"id": particles["id"].to_numpy(), "radius": particles["radius"].to_numpy(dtype=float)}
    if "type" in particles:
        data["type"] = particles["type"].to_numpy()
        if phase_of_type is not None:
            data["phase"] = np.array([phase_of_type.get(int(t), -1) for t in data["type"]], dtype=np.int32)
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


def write_walls(mesh, path, panel, normal_stress_pa, extra_cell_data=None) -> Path:
    """Write wall triangles as a VTU surface.

    Parameters
    ----------
    mesh : post.readers.TriangleMesh
        The cell's walls (``dump mesh/stl``), in metres.
    path : str or Path
        Output ``.vtu`` file.
    panel : array_like of int, shape (m,)
        Wall code of each triangle.
    normal_stress_pa : array_like, shape (m,)
        Normal stress the deck measured on each triangle's wall, Pa.
    extra_cell_data : dict of str to array_like, shape (m,), optional
        More per-triangle fields, written under their names.

    Cell data: ``panel``, ``normal_stress_pa``, ``area_m2`` and ``extra_cell_data``.
    """
    cell_data = {"panel": [np.asarray(panel, dtype=np.int32)],
                 "normal_stress_pa": [np.asarray(normal_stress_pa, dtype=float)],
                 "area_m2": [mesh.areas]}
    cell_data |= {name: [np.asarray(values, dtype=float)] for name, values in (extra_cell_data or {}).items()}
    out = meshio.Mesh(mesh.points, [("triangle", mesh.triangles)], cell_data=cell_data)
    path = Path(path)
    out.write(path)
    return path


def write_collection(entries, path, legend: tuple | None = None) -> Path:
    """Write a ParaView ``.pvd`` collection of ``(time_s, file)`` entries.

    Parameters
    ----------
    entries : sequence of (float, path)
        Physical time in seconds and a data file; files are referenced
        relative to the collection's folder (the collection moves with them).
    path : str or Path
        Output ``.pvd`` file.
    legend : (str, sequence of str), optional
        An integer array's name and the label of each code, written as an
        XML comment (ParaView reads integer categories, not their names).
    """
    path = Path(path)
    lines = ['<?xml version="1.0"?>',
             '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">']
    if legend is not None:
        name, labels = legend
        lines.append(f"<!-- {name}: " + ", ".join(f"{k} = {label}" for k, label in enumerate(labels)) + " -->")
    lines.append("  <Collection>")
    for time_s, file in entries:
        relative = Path(file).resolve().relative_to(path.parent.resolve()).as_posix()
        lines.append(f'    <DataSet timestep="{float(time_s)!r}" group="" part="0" file={quoteattr(relative)}/>')
    lines += ["  </Collection>", "</VTKFile>", ""]
    path.write_text("\n".join(lines))
    return path
