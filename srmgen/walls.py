"""Triangle meshes of the dynamic triaxial cell (written as ASCII STL).

The cell is a cylinder of radius ``R`` along ``z``:

* ``bottom`` platen: a regular polygon disc in the plane ``z = 0``, normal +z.
* ``top`` platen: the same disc at ``z = z_top``, normal -z.
* ``panel_00`` .. ``panel_NN``: the lateral confinement, ``n_panels`` curved
  strips of the cylinder ``r = R``, panel ``i`` centred on the azimuth
  ``phi_i = 2*pi*i/n``.  Each strip is made of ``facets_per_panel`` flat
  segments around and ``rows`` segments up; its normals point to the axis.
  Each panel is moved by its own radial servo in the deck, so adjacent
  panels would open a gap when they move outwards; ``overlap`` widens every
  strip on both sides by that fraction of its nominal sector, so that the
  strips overlap and no particle escapes between them.

All normals point into the specimen.  With ``overlap = 0`` and a platen
radius equal to ``R`` the platens and panels share their rim vertices and
together bound a closed (watertight) prism: :func:`closed_cell` builds that
assembly and the tests check it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh


@dataclass(frozen=True)
class CellGeometry:
    """Sizes of the cell meshes (SI units)."""

    radius_m: float                # nominal specimen radius R
    panel_z_min_m: float           # lower edge of the lateral panels
    panel_z_max_m: float           # upper edge of the lateral panels
    top_z_m: float                 # initial height of the top platen
    n_panels: int = 8
    facets_per_panel: int = 3      # flat segments around, per panel
    rows: int = 4                  # segments up, per panel
    overlap: float = 0.15          # extra width each side, fraction of the 2*pi/n sector
    platen_radius_m: float | None = None   # default 1.25 R: covers panels moving out

    def __post_init__(self) -> None:
        if self.n_panels < 3:
            raise ValueError("n_panels must be >= 3")
        if self.facets_per_panel < 1 or self.rows < 1:
            raise ValueError("facets_per_panel and rows must be >= 1")
        if not 0.0 <= self.overlap < 0.5:
            raise ValueError("overlap must be in [0, 0.5)")
        if self.panel_z_max_m <= self.panel_z_min_m:
            raise ValueError("panel_z_max_m must exceed panel_z_min_m")

    @property
    def platen_radius(self) -> float:
        return self.platen_radius_m if self.platen_radius_m is not None else 1.25 * self.radius_m

    @property
    def sector_rad(self) -> float:
        return 2.0 * math.pi / self.n_panels

    def panel_azimuth(self, i: int) -> float:
        return i * self.sector_rad

    @property
    def panel_chord_m(self) -> float:
        """Chord of one nominal sector: the area per unit height on which a
        uniform lateral pressure gives the panel's force along its axis."""
        return 2.0 * self.radius_m * math.sin(math.pi / self.n_panels)

    @property
    def panel_z_mid_m(self) -> float:
        return 0.5 * (self.panel_z_min_m + self.panel_z_max_m)


def _mesh(vertices: np.ndarray, faces: np.ndarray) -> trimesh.Trimesh:
    return trimesh.Trimesh(vertices=vertices, faces=faces, process=False, validate=False)


def platen(radius: float, z: float, n_segments: int, normal_up: bool) -> trimesh.Trimesh:
    """Regular polygon disc (triangle fan around the centre) in plane ``z``,
    rim vertices at the azimuths ``2*pi*k/n_segments``."""
    angles = np.arange(n_segments) * 2.0 * math.pi / n_segments
    rim = np.column_stack([radius * np.cos(angles), radius * np.sin(angles), np.full(n_segments, z)])
    vertices = np.vstack([[0.0, 0.0, z], rim])
    faces = []
    for k in range(n_segments):
        a, b = 1 + k, 1 + (k + 1) % n_segments
        faces.append((0, a, b) if normal_up else (0, b, a))
    return _mesh(vertices, np.array(faces, dtype=np.int64))


def _panel_angles(geom: CellGeometry, i: int) -> np.ndarray:
    half = 0.5 * geom.sector_rad * (1.0 + 2.0 * geom.overlap)
    centre = geom.panel_azimuth(i)
    return centre + np.linspace(-half, half, geom.facets_per_panel + 1)


def panel(geom: CellGeometry, i: int) -> trimesh.Trimesh:
    """Curved strip ``i`` of the lateral wall, normals towards the axis."""
    angles = _panel_angles(geom, i)
    zs = np.linspace(geom.panel_z_min_m, geom.panel_z_max_m, geom.rows + 1)
    R = geom.radius_m
    na, nz = len(angles), len(zs)
    vertices = np.array([(R * math.cos(a), R * math.sin(a), z) for z in zs for a in angles])
    faces = []
    for r in range(nz - 1):
        for c in range(na - 1):
            v00 = r * na + c
            v01 = r * na + c + 1
            v10 = (r + 1) * na + c
            v11 = (r + 1) * na + c + 1
            # Counter-clockwise seen from the axis: normal points inwards.
            faces.append((v00, v10, v01))
            faces.append((v01, v10, v11))
    return _mesh(vertices, np.array(faces, dtype=np.int64))


def _platen_for(geom: CellGeometry, z: float, normal_up: bool) -> trimesh.Trimesh:
    n_seg = geom.n_panels * geom.facets_per_panel
    mesh = platen(geom.platen_radius, z, n_seg, normal_up)
    # Panel i spans phi_i -/+ sector/2 with facet edges every sector/fpp:
    # rotating by -sector/2 puts the rim vertices on those edges.
    shift = -0.5 * geom.sector_rad
    rot = trimesh.transformations.rotation_matrix(shift, [0, 0, 1])
    mesh.apply_transform(rot)
    return mesh


def cell_meshes(geom: CellGeometry) -> dict[str, trimesh.Trimesh]:
    """All meshes of the cell by name, in a stable order."""
    meshes = {
        "bottom": _platen_for(geom, 0.0, normal_up=True),
        "top": _platen_for(geom, geom.top_z_m, normal_up=False),
    }
    for i in range(geom.n_panels):
        meshes[panel_name(i)] = panel(geom, i)
    return meshes


def panel_name(i: int) -> str:
    return f"panel_{i:02d}"


def closed_cell(geom: CellGeometry) -> trimesh.Trimesh:
    """Platens at ``z = panel_z_min`` and ``z = panel_z_max`` plus panels,
    with no overlap and platen radius ``R``: a closed surface (test helper)."""
    g = CellGeometry(
        radius_m=geom.radius_m, panel_z_min_m=geom.panel_z_min_m, panel_z_max_m=geom.panel_z_max_m,
        top_z_m=geom.panel_z_max_m, n_panels=geom.n_panels, facets_per_panel=geom.facets_per_panel,
        rows=geom.rows, overlap=0.0, platen_radius_m=geom.radius_m,
    )
    parts = [_platen_for(g, g.panel_z_min_m, True), _platen_for(g, g.panel_z_max_m, False)]
    parts += [panel(g, i) for i in range(g.n_panels)]
    merged = trimesh.util.concatenate(parts)
    merged.merge_vertices(digits_vertex=9)
    return merged


def _fmt(x: float) -> str:
    # Stable, locale-free formatting; -0 printed as 0 so reruns match.
    s = f"{x:.9e}"
    return "0.000000000e+00" if s.startswith("-0.000000000e") else s


def stl_text(mesh: trimesh.Trimesh, name: str) -> str:
    """ASCII STL of ``mesh`` with a fixed float format (byte-stable)."""
    normals = mesh.face_normals
    lines = [f"solid {name}"]
    for f, n in zip(mesh.faces, normals):
        lines.append("  facet normal " + " ".join(_fmt(c) for c in n))
        lines.append("    outer loop")
        for v in mesh.vertices[f]:
            lines.append("      vertex " + " ".join(_fmt(c) for c in v))
        lines.append("    endloop")
        lines.append("  endfacet")
    lines.append(f"endsolid {name}")
    return "\n".join(lines) + "\n"


def write_cell(geom: CellGeometry, out_dir: str | Path) -> list[Path]:
    """Write every mesh of the cell as ``out_dir/<name>.stl``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, mesh in cell_meshes(geom).items():
        path = out / f"{name}.stl"
        path.write_text(stl_text(mesh, name), encoding="ascii")
        paths.append(path)
    return paths
