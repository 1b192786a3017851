"""A run folder as a ParaView time series: every dumped cycle, walls included, in physical time.

For each cycle with dumps, three VTK XML files (``.vtu``, written with
meshio through :mod:`post.vtk`):

* ``particles_cN.vtu``: the particles, with ``phase`` (an index into
  :data:`PHASE_LABELS`: stone, lumpy soil, soil), ``type``, radius,
  velocity, force and the displacement since cycle 0;
* ``contacts_cN.vtu``: the particle-particle contacts as lines, cell data
  ``force`` (normal force magnitude, N);
* ``walls_cN.vtu``: the cell's wall meshes at that step, cell data
  ``panel`` (an index into the ``walls.pvd`` legend) and
  ``normal_stress_pa``, the stress the deck measured on that wall
  (history.txt, interpolated to the dump's step).

and one ParaView collection per kind (``particles.pvd``, ``contacts.pvd``,
``walls.pvd``) whose ``timestep`` is the load clock in seconds (0 at the
start of cycle 1), so ParaView's time axis is physical time. Each
collection names its integer codes in an XML comment.

A wall triangle is told to belong to a panel by geometry, since ``dump
mesh/stl`` writes every mesh as one solid: horizontal triangles are the
platens (below or above mid-height), the others the lateral panel of the
nearest azimuth among the run's ``meshes/panel_NN.stl`` (lateral panels move
radially only, so their azimuth is kept).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from post import vtk
from post.fabric import displacements
from post.readers import TriangleMesh, contact_table, last_snapshot, read_mesh
from post.rundir import history_at, load_clock
from srmgen import runfolder
from srmgen.runfolder import RunFolder

#: What a particle's ``phase`` code means.
PHASE_LABELS = ("stone", "lumpy soil", "soil")
#: History column of the normal stress each wall mesh measures (the deck's history columns).
PLATEN_STRESS = {"bottom": "sig_axial_bottom_pa", "top": "sig_axial_pa"}
#: A triangle is a platen's when its normal is this close to vertical (|n_z|).
_HORIZONTAL = 0.999


@dataclass(frozen=True)
class Walls:
    """The cell's wall meshes as a legend: names in code order, and the lateral panels' azimuths.

    Attributes
    ----------
    names : tuple of str
        ``bottom``, ``top``, then the lateral panels (``panel_00`` ...) in azimuth order.
    panel_azimuths_rad : numpy.ndarray, shape (p,)
        Azimuth of each lateral panel's centroid, radians.
    """

    names: tuple
    panel_azimuths_rad: np.ndarray


def walls_of(run: RunFolder) -> Walls:
    """The wall legend of a run from its ``meshes/`` (platens always; panels when the cell has them)."""
    panels = sorted((run.path / runfolder.MESHES_DIR).glob("panel_*.stl"))
    azimuths = np.array([_azimuth(_centroids(read_mesh(p)).mean(axis=0)) for p in panels])
    return Walls(("bottom", "top", *(p.stem for p in panels)), azimuths)


def _centroids(mesh: TriangleMesh) -> np.ndarray:
    return mesh.points[mesh.triangles].mean(axis=1)


def _azimuth(xyz: np.ndarray) -> np.ndarray:
    return np.arctan2(xyz[..., 1], xyz[..., 0])


def panel_codes(mesh: TriangleMesh, walls: Walls) -> np.ndarray:
    """Index into ``walls.names`` of each triangle of a cell mesh dump, shape (m,), int.

    Horizontal triangles below the mesh's mid-height are the bottom platen
    (0), above it the top platen (1); every other triangle goes to the
    lateral panel of the nearest azimuth (2 ...). Azimuths are compared on
    the circle.
    """
    corners = mesh.points[mesh.triangles]
    normal = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    horizontal = np.abs(normal[:, 2]) > _HORIZONTAL * np.linalg.norm(normal, axis=1)
    centre = corners.mean(axis=1)
    middle = 0.5 * (centre[:, 2].min() + centre[:, 2].max())
    codes = np.where(centre[:, 2] > middle, 1, 0)
    lateral = ~horizontal
    if lateral.any():
        if not len(walls.panel_azimuths_rad):
            raise ValueError("the mesh dump has lateral triangles but the run has no panel meshes")
        gap = np.angle(np.exp(1j * (_azimuth(centre[lateral])[:, None] - walls.panel_azimuths_rad[None, :])))
        codes[lateral] = 2 + np.abs(gap).argmin(axis=1)
    return codes


def wall_stresses(run: RunFolder, walls: Walls, step: int) -> np.ndarray:
    """Normal stress (Pa) on each wall of the legend at ``step``, shape (len(walls.names),); NaN where the
    history has no column for it."""
    columns = [PLATEN_STRESS.get(name, f"sig_{name.replace('panel_', 'p')}_pa") for name in walls.names]
    known = history_at(run.history, step, [c for c in columns if c in run.history])
    return np.array([known.get(c, np.nan) for c in columns])


def phase_codes(manifest: dict) -> dict[int, int]:
    """Atom type -> index into :data:`PHASE_LABELS`, from the run's manifest.

    The atom types are the design's size classes in order (type ``k`` is class
    ``k - 1``); a soil class whose shape is ``lumpy`` is lumpy soil.
    """
    classes = manifest.get("design", {}).get("classes", [])
    codes = {}
    for entry in manifest.get("atom_types", []):
        k = int(entry["atom_type"])
        shape = classes[k - 1].get("kind") if k - 1 < len(classes) else None
        label = "stone" if entry["phase"] == "stone" else ("lumpy soil" if shape == "lumpy" else "soil")
        codes[k] = PHASE_LABELS.index(label)
    return codes


def write_series(run: RunFolder, out_dir) -> list[Path]:
    """Every dumped cycle of ``run`` as particles, contacts and walls ``.vtu`` and their three ``.pvd``.

    Parameters
    ----------
    run : RunFolder
        A finished run with a history (for the time and the wall stresses).
    out_dir : path
        Folder for the files (made if missing).

    Returns
    -------
    list of Path
        The three collections first, then every ``.vtu``.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    walls, phases = walls_of(run), phase_codes(run.manifest)
    written, series = [], {"particles": [], "contacts": [], "walls": []}
    first = None
    for cycle in sorted(run.dumps):
        files = run.dumps[cycle]
        snapshot = last_snapshot(files["particles"])
        particles = snapshot.data
        first = particles if first is None else first
        time_s = float(load_clock(run.history, [snapshot.timestep])[0])
        period = snapshot.period if snapshot.periodic.any() else None
        paths = {
            "particles": vtk.write_particles(particles, out_dir / f"particles_c{cycle}.vtu",
                                             displacement=displacements(first, particles, period),
                                             phase_of_type=phases),
            "contacts": vtk.write_contacts(contact_table(last_snapshot(files["contacts"])),
                                           out_dir / f"contacts_c{cycle}.vtu", period),
            "walls": _write_walls(run, walls, files["mesh"], snapshot.timestep, out_dir / f"walls_c{cycle}.vtu"),
        }
        for kind, path in paths.items():
            series[kind].append((time_s, path))
            written.append(path)
    legends = {"particles": ("phase", PHASE_LABELS), "contacts": None, "walls": ("panel", walls.names)}
    collections = [vtk.write_collection(entries, out_dir / f"{kind}.pvd", legends[kind])
                   for kind, entries in series.items()]
    return collections + written


def _write_walls(run: RunFolder, walls: Walls, mesh_path: Path, step: int, path: Path) -> Path:
    mesh = read_mesh(mesh_path)
    codes = panel_codes(mesh, walls)
    return vtk.write_walls(mesh, path, codes, wall_stresses(run, walls, step)[codes])
