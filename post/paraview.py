"""A run folder as a ParaView time series: every dumped cycle, walls included, in physical time.

For each cycle with dumps, three VTK XML files (``.vtu``, written with
meshio through :mod:`post.vtk`):

* ``particles_cN.vtu``: the particles, with ``phase`` (an index into
  :data:`PHASE_LABELS`: stone, lumpy soil, soil), ``type``, radius,
  velocity, force and the displacement since cycle 0;
* ``contacts_cN.vtu``: the particle-particle contacts as lines, cell data
  ``force`` (normal force magnitude, N);
* ``walls_cN.vtu``: the cell's wall meshes at that step, cell data
  ``panel`` (an index into the ``walls.pvd`` legend),
  ``normal_stress_pa``, the stress the deck measured on that wall
  (history.txt, interpolated to the dump's step), and, from LIGGGHTS' own
  ``dump mesh/vtk``, ``contact_normal_stress_pa`` and
  ``contact_shear_stress_pa``: the particles' stress on each triangle.

and one ParaView collection per kind (``particles.pvd``, ``contacts.pvd``,
``walls.pvd``) whose ``timestep`` is the load clock in seconds (0 at the
start of cycle 1), so ParaView's time axis is physical time. Each
collection names its integer codes in an XML comment.

``dump mesh/vtk`` writes the meshes whole, in the order the deck defines
them (bottom, top, then the panels), on any number of ranks, so a triangle's
wall is its block. Runs made before the deck wrote it have only ``dump
mesh/stl``, one solid whose triangle order follows the ranks; there a
triangle is told to belong to a wall by geometry (:func:`panel_codes`),
which can give a triangle at the seam of two overlapping panels to the
neighbour.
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
        ``bottom``, ``top``, then the lateral panels (``panel_00`` ...) in azimuth order: the order
        the deck defines its meshes in.
    panel_azimuths_rad : numpy.ndarray, shape (p,)
        Azimuth of each lateral panel's centroid, radians.
    triangles : tuple of int
        Number of triangles of each wall's generated mesh, in ``names`` order.
    """

    names: tuple
    panel_azimuths_rad: np.ndarray
    triangles: tuple


def walls_of(run: RunFolder) -> Walls:
    """The wall legend of a run from its ``meshes/`` (platens always; panels when the cell has them)."""
    folder = run.path / runfolder.MESHES_DIR
    paths = sorted(folder.glob("panel_*.stl"))
    names = ("bottom", "top", *(p.stem for p in paths))
    meshes = [read_mesh(folder / f"{name}.stl") for name in names]
    azimuths = np.array([_azimuth(_centroids(m).mean(axis=0)) for m in meshes[2:]])
    return Walls(names, azimuths, tuple(len(m.triangles) for m in meshes))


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


def deck_order_codes(mesh: TriangleMesh, walls: Walls) -> np.ndarray:
    """Index into ``walls.names`` of each triangle of a ``dump mesh/vtk``, shape (m,), int.

    The dump holds the walls whole in the deck's order, so the codes are
    blocks of each wall's triangle count.

    Raises
    ------
    ValueError
        The dump's triangle count is not the walls', or a lateral block does
        not face its panel's azimuth (the dump is not in the deck's order).
    """
    if len(mesh.triangles) != sum(walls.triangles):
        raise ValueError(f"the wall dump has {len(mesh.triangles)} triangles, the run's meshes "
                         f"{sum(walls.triangles)}")
    codes = np.repeat(np.arange(len(walls.names)), walls.triangles)
    centre = _centroids(mesh)
    for k, azimuth in enumerate(walls.panel_azimuths_rad):
        block = centre[codes == 2 + k].mean(axis=0)
        if abs(np.angle(np.exp(1j * (_azimuth(block) - azimuth)))) > np.pi / max(len(walls.panel_azimuths_rad), 2):
            raise ValueError(f"the wall dump's block {walls.names[2 + k]} does not face that panel")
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
            "walls": _write_walls(run, walls, files, snapshot.timestep, out_dir / f"walls_c{cycle}.vtu"),
        }
        for kind, path in paths.items():
            series[kind].append((time_s, path))
            written.append(path)
    legends = {"particles": ("phase", PHASE_LABELS), "contacts": None, "walls": ("panel", walls.names)}
    collections = [vtk.write_collection(entries, out_dir / f"{kind}.pvd", legends[kind])
                   for kind, entries in series.items()]
    return collections + written


def _write_walls(run: RunFolder, walls: Walls, files: dict, step: int, path: Path) -> Path:
    if "wallstress" not in files:
        mesh = read_mesh(files["mesh"])
        codes = panel_codes(mesh, walls)
        return vtk.write_walls(mesh, path, codes, wall_stresses(run, walls, step)[codes])
    mesh = read_mesh(files["wallstress"])
    codes = deck_order_codes(mesh, walls)
    contact = {"contact_normal_stress_pa": mesh.cell_data["normal_stress_average"],
               "contact_shear_stress_pa": mesh.cell_data["shear_stress_average"]}
    return vtk.write_walls(mesh, path, codes, wall_stresses(run, walls, step)[codes], contact)
