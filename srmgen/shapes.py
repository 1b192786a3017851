"""Crushed-stone shape templates: generation, scanned-mesh import, rendering.

A *template* is a closed triangle mesh in a canonical pose: centre of mass
at the origin, principal axes of inertia along x, y, z (longest extent along
x, shortest along z) and an equivalent-volume diameter of exactly 1 (unit
size, so a template is scaled to a stone of diameter ``d`` by ``d``).

The ten shipped templates (``templates/stones/stone_XX.stl``) stand in for
the ten scanned crushed stones of the reference study: they are convex
hulls of a few randomly perturbed points on a triaxial ellipsoid, which
gives flat fracture-like faces and sharp edges, with axis ratios drawn
around the usual crushed-granite values (I/L ~ 0.7, S/L ~ 0.5).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from .extras import offscreen_pyvista
from .resources import TEMPLATES_DIR

STONES_DIR = TEMPLATES_DIR / "stones"

N_TEMPLATES = 10
BASE_SEED = 20251204
# Mean and spread of the intermediate and short axis as fractions of the
# long axis; crushed-granite aggregate typically has I/L ~ 0.6-0.8 and
# S/L ~ 0.4-0.6 (elongation and flakiness indices of a few tens of %).
AXIS_RATIO_MEAN = (0.64, 0.48)
AXIS_RATIO_SD = (0.07, 0.06)
# Few hull points give large flat faces (angular); many give a rounded pebble.
POINTS_RANGE = (14, 26)
RADIAL_JITTER = (0.72, 1.0)
# Relative volume below which a scan is refused as flat or empty.
MIN_RELATIVE_VOLUME = 1e-6


@dataclass(frozen=True)
class ShapeStats:
    """Morphology of one template (lengths in units of its equivalent diameter).

    Attributes
    ----------
    name : str
    volume : float
        Mesh volume, pi/6 for a unit template.
    area : float
        Surface area.
    long_axis, intermediate_axis, short_axis : float
        Extents along the principal axes, sorted L >= I >= S.
    sphericity : float
        Wadell sphericity, area of the equal-volume sphere over the area.
    n_faces : int
    """

    name: str
    volume: float
    area: float
    long_axis: float
    intermediate_axis: float
    short_axis: float
    sphericity: float
    n_faces: int

    @property
    def elongation(self) -> float:
        """I/L ratio."""
        return self.intermediate_axis / self.long_axis

    @property
    def flatness(self) -> float:
        """S/I ratio."""
        return self.short_axis / self.intermediate_axis


def equivalent_diameter(mesh: trimesh.Trimesh) -> float:
    """Diameter of the sphere of the same volume, in mesh units."""
    return float((6.0 * mesh.volume / np.pi) ** (1.0 / 3.0))


def normalise(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """Put a closed mesh into the canonical template pose at unit size.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        Watertight mesh in any pose and unit.

    Returns
    -------
    trimesh.Trimesh
        Copy with centre of mass at the origin, principal axes along x, y, z
        ordered by decreasing extent, and equivalent diameter 1.
    """
    out = mesh.copy()
    out.apply_translation(-out.center_mass)
    # Principal vectors are rows; project to find the extent along each.
    axes = np.asarray(out.principal_inertia_vectors, dtype=float)
    proj = out.vertices @ axes.T
    order = np.argsort(-(proj.max(axis=0) - proj.min(axis=0)), kind="stable")
    axes = axes[order]
    if np.linalg.det(axes) < 0:
        axes[2] = -axes[2]
    rotation = np.eye(4)
    rotation[:3, :3] = axes
    out.apply_transform(rotation)
    out.apply_scale(1.0 / equivalent_diameter(out))
    return out


def _stone(seed: int) -> trimesh.Trimesh:
    """One angular stone: convex hull of jittered points on an ellipsoid."""
    rng = np.random.default_rng(seed)
    ratio_i = np.clip(rng.normal(AXIS_RATIO_MEAN[0], AXIS_RATIO_SD[0]), 0.55, 0.9)
    ratio_s = np.clip(rng.normal(AXIS_RATIO_MEAN[1], AXIS_RATIO_SD[1]), 0.35, ratio_i - 0.05)
    n_points = int(rng.integers(*POINTS_RANGE, endpoint=True))
    directions = rng.normal(size=(n_points, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    radial = rng.uniform(*RADIAL_JITTER, size=(n_points, 1))
    points = directions * radial * (0.5 * np.array([1.0, ratio_i, ratio_s]))
    return normalise(trimesh.convex.convex_hull(points))


def stone_templates() -> list[trimesh.Trimesh]:
    """The ten crushed-stone templates, generated from fixed seeds.

    Returns
    -------
    list of trimesh.Trimesh
        Ten watertight convex meshes in the canonical pose, unit
        equivalent diameter. Identical on every call and machine with the
        same NumPy/qhull versions; :func:`write_stone_templates` stores them.
    """
    return [_stone(BASE_SEED + i) for i in range(N_TEMPLATES)]


def template_name(index: int) -> str:
    """File stem of template ``index`` (0-based), e.g. ``stone_01``."""
    return f"stone_{index + 1:02d}"


def stl_bytes(mesh: trimesh.Trimesh) -> bytes:
    """Binary STL encoding of a mesh (the format the templates are stored in)."""
    return trimesh.exchange.stl.export_stl(mesh)


def shape_stats(mesh: trimesh.Trimesh, name: str = "") -> ShapeStats:
    """Volume, principal extents and sphericity of a mesh.

    Extents are measured along the principal axes of inertia (in canonical
    pose these are x, y, z) and sorted decreasing.
    """
    centred = mesh.vertices - mesh.center_mass
    proj = centred @ np.asarray(mesh.principal_inertia_vectors, dtype=float).T
    extents = np.sort(proj.max(axis=0) - proj.min(axis=0))[::-1]
    volume = float(mesh.volume)
    area = float(mesh.area)
    sphericity = np.pi ** (1.0 / 3.0) * (6.0 * volume) ** (2.0 / 3.0) / area
    return ShapeStats(name, volume, area, *map(float, extents), float(sphericity), len(mesh.faces))


def stats_table(stats: list[ShapeStats]) -> str:
    """Markdown table of template morphology (the README's table)."""
    head = (
        "| template | faces | volume | L | I | S | I/L | S/I | sphericity |\n"
        "|---|---|---|---|---|---|---|---|---|\n"
    )
    rows = "".join(
        f"| {s.name} | {s.n_faces} | {s.volume:.4f} | {s.long_axis:.3f} | "
        f"{s.intermediate_axis:.3f} | {s.short_axis:.3f} | {s.elongation:.2f} | "
        f"{s.flatness:.2f} | {s.sphericity:.3f} |\n"
        for s in stats
    )
    return head + rows


def write_stone_templates(directory: str | Path = STONES_DIR) -> list[Path]:
    """Regenerate ``stone_01.stl`` ... ``stone_10.stl`` in ``directory``.

    Returns
    -------
    list of Path
        The files written, in template order.
    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    paths = []
    for i, mesh in enumerate(stone_templates()):
        path = directory / f"{template_name(i)}.stl"
        path.write_bytes(stl_bytes(mesh))
        paths.append(path)
    return paths


def template_paths(directory: str | Path = STONES_DIR) -> list[Path]:
    """Paths of the committed template STL files, in template order."""
    return [Path(directory) / f"{template_name(i)}.stl" for i in range(N_TEMPLATES)]


def load_templates(directory: str | Path = STONES_DIR) -> list[trimesh.Trimesh]:
    """Read the committed template STL files (float32 vertices)."""
    return [trimesh.load_mesh(p, file_type="stl") for p in template_paths(directory)]


def repair(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """Standard clean-up of a scanned mesh.

    Merges duplicate vertices, drops degenerate and duplicate faces, fills
    holes and makes the winding and normals consistent and outward.
    """
    out = mesh.copy()
    out.merge_vertices()
    out.update_faces(out.nondegenerate_faces())
    out.update_faces(out.unique_faces())
    out.remove_unreferenced_vertices()
    trimesh.repair.fill_holes(out)
    trimesh.repair.fix_normals(out)
    return out


def _refusal(mesh: trimesh.Trimesh) -> str | None:
    """Why a repaired mesh cannot be a stone template, or None if it can."""
    if len(mesh.faces) < 4:
        return f"degenerate mesh: {len(mesh.faces)} non-degenerate faces (need >= 4)"
    bodies = mesh.body_count
    if bodies != 1:
        return f"not a single body: {bodies} disconnected parts"
    if not mesh.is_watertight:
        return "not watertight after repair (holes could not be filled)"
    extent = float(np.max(mesh.extents))
    volume = float(mesh.volume)
    if not np.isfinite(volume) or volume <= MIN_RELATIVE_VOLUME * extent**3:
        return f"zero or negative volume ({volume:.3g} for extent {extent:.3g})"
    return None


def import_scan(path: str | Path, canonical: bool = True) -> trimesh.Trimesh:
    """Read a user's scanned stone, repair it and check it is usable.

    Parameters
    ----------
    path : str or Path
        STL (or any mesh format trimesh reads) of one stone, any unit.
    canonical : bool
        If True (default) return it in the template pose at unit equivalent
        diameter (see :func:`normalise`); otherwise in its own frame and unit.

    Returns
    -------
    trimesh.Trimesh
        Watertight single-body mesh with positive volume.

    Raises
    ------
    ValueError
        If the file holds no triangles, or the mesh is still not watertight
        after repair, is degenerate, has zero volume or is more than one body;
        the message names the reason.
    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"path: no such file {path}")
    try:
        loaded = trimesh.load(path, force="mesh", process=False)
    except Exception as exc:  # trimesh raises many types on malformed files
        raise ValueError(f"path: cannot read {path} as a mesh: {exc}") from exc
    if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
        raise ValueError(f"path: {path} contains no triangles")
    # trimesh divides by the volume for the centre of mass: a flat scan gives 0/0
    with np.errstate(invalid="ignore", divide="ignore"):
        mesh = repair(loaded)
        reason = _refusal(mesh)
    if reason:
        raise ValueError(f"path: scan {path.name} refused: {reason}")
    return normalise(mesh) if canonical else mesh


def _pv_mesh(pv, mesh: trimesh.Trimesh):
    faces = np.hstack([np.full((len(mesh.faces), 1), 3), mesh.faces]).ravel()
    return pv.PolyData(np.asarray(mesh.vertices, dtype=float), faces)


def _pv_spheres(pv, centres: np.ndarray, radii: np.ndarray):
    """All spheres of a fill as one glyph dataset (one draw call)."""
    cloud = pv.PolyData(np.asarray(centres, dtype=float))
    cloud["diameter"] = 2.0 * np.asarray(radii, dtype=float)
    return cloud.glyph(geom=pv.Sphere(radius=0.5, theta_resolution=24, phi_resolution=24),
                       scale="diameter", orient=False)


def render_templates(
    out_png: str | Path,
    meshes: list[trimesh.Trimesh] | None = None,
    fills: list | None = None,
    columns: int = 5,
    tile_px: int = 420,
) -> Path:
    """Draw stones and (optionally) their sphere fills side by side to a PNG.

    Parameters
    ----------
    out_png : str or Path
        Output file.
    meshes : list of trimesh.Trimesh, optional
        Stones to draw; default the committed templates.
    fills : list of SphereFill, optional
        One fill per mesh (see :mod:`srmgen.spherefill`), drawn to the right
        of its stone in the same tile; omitted if None.
    columns : int
        Tiles per row.
    tile_px : int
        Height of one tile in pixels (tiles are 2:1 wide with fills).

    Returns
    -------
    Path
        ``out_png``.
    """
    meshes = load_templates() if meshes is None else meshes
    if fills is not None and len(fills) != len(meshes):
        raise ValueError(f"fills: need one fill per mesh ({len(meshes)}), got {len(fills)}")
    if columns < 1:
        raise ValueError(f"columns must be >= 1, got {columns}")
    pv = offscreen_pyvista("shapes show", "rendering the stones")
    rows = -(-len(meshes) // columns)
    width = tile_px * (2 if fills is not None else 1)
    plotter = pv.Plotter(off_screen=True, shape=(rows, columns), border=False,
                         window_size=(width * columns, tile_px * rows))
    for k, mesh in enumerate(meshes):
        plotter.subplot(k // columns, k % columns)
        plotter.set_background("white")
        stone = _pv_mesh(pv, mesh)
        plotter.add_mesh(stone, color="#b8a48c", smooth_shading=False)
        # Facet outlines only, not the triangulation of each flat face.
        plotter.add_mesh(stone.extract_feature_edges(feature_angle=10.0, boundary_edges=False,
                                                     manifold_edges=False, non_manifold_edges=False),
                         color="#3b3128", line_width=1.5)
        label = f"#{k + 1}"
        if fills is not None:
            fill = fills[k]
            shift = np.array([1.15 * float(np.ptp(mesh.vertices[:, 0])), 0.0, 0.0])
            plotter.add_mesh(_pv_spheres(pv, fill.centres_m + shift, fill.radii_m),
                             color="#7f9fbf", smooth_shading=True, specular=0.3)
            label += (f"  {len(fill.radii_m)} spheres  dV {100 * fill.volume_error:+.1f}%"
                      f"  dI {100 * np.max(np.abs(fill.moment_error)):.1f}%")
        plotter.add_text(label, position="upper_left", font_size=max(8, tile_px // 40), color="black")
        plotter.view_vector((0.35, -1.0, 0.6), viewup=(0.0, 0.0, 1.0))
        plotter.reset_camera()
        plotter.camera.zoom(1.8 if fills is not None else 1.0)
    out_png = Path(out_png)
    out_png.parent.mkdir(parents=True, exist_ok=True)
    plotter.screenshot(str(out_png))
    plotter.close()
    return out_png
