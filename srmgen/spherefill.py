"""Sphere fills (multisphere clumps) of stone meshes, and the mass properties of a clump.

The fill follows the Euclidean-distance-transform idea of CLUMP (Angelidakis
et al., 2021): the mesh is voxelised, the distance of every inside voxel to
the surface gives the radius of the largest sphere centred there, and
spheres are placed greedily. Written here rather than imported because the
two PyPI packages implementing it (``clump-python``, ``multisphere``) are
GPL-3.0, which an MIT project cannot depend on.

Overlapping fill: each new centre is the voxel deepest inside the part of
the stone not yet covered (the maximum of the distance transform of the
uncovered residual), and its radius is the full inscribed radius there, so
spheres overlap but each one covers the largest still-empty region. Then a
uniform radius factor (``radius_scale``) makes the union volume equal to
the mesh volume on the voxel grid, and a stretch of the centres along the
principal axes (``centre_stretch``) matches the principal moments; both are
reported (see :func:`_calibrate`).

Non-overlapping fill (for ``fix multisphere/break``): each new sphere is the
largest one that fits inside the stone without touching the spheres already
placed. No volume correction is possible; ``density_factor`` tells how much
denser the clump material must be for the clump to weigh what the stone does.

All properties of a clump (volume, centre of mass, inertia tensor) are
integrated over the *union* of its spheres on a fine voxel grid, never as a
sum over spheres, because overlapping volume must count once.

The LIGGGHTS side of a clump (sphere files, deck classes) is
:mod:`srmgen.multisphere`.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import trimesh
from scipy import ndimage
from scipy.spatial import cKDTree

MAX_SPHERES = 1000
# Voxels per equivalent diameter: fill grid and (finer) integration grid.
FILL_RESOLUTION = 60
INTEGRATION_RESOLUTION = 90
SURFACE_SAMPLES = 4000
CLUMP_SURFACE_SAMPLES = 30000
# Points per chunk when testing grid points against all spheres (memory bound).
CHUNK = 65536
# Tiny irrational shift of the ray columns so no column meets a mesh edge exactly.
RAY_JITTER = np.array([np.sqrt(2.0), np.sqrt(3.0)]) * 1e-6


@dataclass(frozen=True)
class Clump:
    """A rigid set of spheres in body coordinates.

    Attributes
    ----------
    centres_m : ndarray, shape (n, 3)
        Sphere centres, m (a unit template has equivalent diameter 1 m and
        is scaled at use).
    radii_m : ndarray, shape (n,)
        Sphere radii, m.
    overlapping : bool
        False if no two spheres intersect.
    """

    centres_m: np.ndarray
    radii_m: np.ndarray
    overlapping: bool

    @property
    def n_spheres(self) -> int:
        return len(self.radii_m)


@dataclass(frozen=True)
class MassProperties:
    """Volume, centre and inertia of a solid of unit density.

    Attributes
    ----------
    volume_m3 : float
    centre_m : ndarray, shape (3,)
    inertia_m5 : ndarray, shape (3, 3)
        Inertia tensor about ``centre_m`` per unit density (kg m^2 per kg/m^3).
    """

    volume_m3: float
    centre_m: np.ndarray
    inertia_m5: np.ndarray

    @property
    def principal_m5(self) -> np.ndarray:
        """Principal moments per unit density, ascending, shape (3,)."""
        return np.linalg.eigvalsh(self.inertia_m5)


@dataclass(frozen=True)
class SphereFill(Clump):
    """A clump fitted to a mesh, with its error report.

    Attributes
    ----------
    mesh_volume_m3 : float
        Exact volume of the mesh.
    volume_m3 : float
        Volume of the union of spheres.
    volume_error : float
        ``volume_m3 / mesh_volume_m3 - 1``.
    mesh_principal_m5, principal_m5 : ndarray, shape (3,)
        Principal moments of inertia per unit density (ascending) of the
        mesh and of the sphere union.
    moment_error : ndarray, shape (3,)
        Relative error of each principal moment.
    centre_offset_m : float
        Distance between the centres of mass of mesh and clump.
    surface_mean_dev_m, surface_max_dev_m : float
        Mean and max distance from points on the mesh surface to the clump
        surface.
    radius_scale : float
        Uniform factor applied to all radii to match the volume (1 if none).
    centre_stretch : ndarray, shape (3,)
        Factors applied to the centre coordinates along the mesh's principal
        axes (ascending moment order) to match the moments (1 if none).
    """

    mesh_volume_m3: float
    volume_m3: float
    volume_error: float
    mesh_principal_m5: np.ndarray
    principal_m5: np.ndarray
    moment_error: np.ndarray
    centre_offset_m: float
    surface_mean_dev_m: float
    surface_max_dev_m: float
    radius_scale: float
    centre_stretch: np.ndarray

    @property
    def density_factor(self) -> float:
        """Density multiplier that gives the clump the mesh's mass."""
        return self.mesh_volume_m3 / self.volume_m3

    def scaled(self, factor: float) -> "SphereFill":
        """The same fill for a stone ``factor`` times larger."""
        return replace(
            self,
            centres_m=self.centres_m * factor,
            radii_m=self.radii_m * factor,
            mesh_volume_m3=self.mesh_volume_m3 * factor**3,
            volume_m3=self.volume_m3 * factor**3,
            mesh_principal_m5=self.mesh_principal_m5 * factor**5,
            principal_m5=self.principal_m5 * factor**5,
            centre_offset_m=self.centre_offset_m * factor,
            surface_mean_dev_m=self.surface_mean_dev_m * factor,
            surface_max_dev_m=self.surface_max_dev_m * factor,
        )


@dataclass(frozen=True)
class Grid:
    """Regular grid of voxel centres ``origin + pitch * index``.

    Attributes
    ----------
    origin_m : ndarray, shape (3,)
    pitch_m : float
    shape : tuple of int
    """

    origin_m: np.ndarray
    pitch_m: float
    shape: tuple[int, int, int]

    @classmethod
    def around(cls, lo: np.ndarray, hi: np.ndarray, pitch_m: float, pad: int = 2) -> "Grid":
        """Grid covering the box ``lo``..``hi`` with ``pad`` empty voxels each side."""
        n = np.ceil((hi - lo) / pitch_m).astype(int) + 1 + 2 * pad
        origin = 0.5 * (lo + hi) - 0.5 * (n - 1) * pitch_m
        return cls(origin, float(pitch_m), tuple(int(v) for v in n))

    def axes(self) -> list[np.ndarray]:
        """Coordinates of the voxel centres along x, y, z."""
        return [self.origin_m[k] + self.pitch_m * np.arange(self.shape[k]) for k in range(3)]

    def points(self) -> np.ndarray:
        """All voxel centres, shape (prod(shape), 3), C order."""
        mesh = np.meshgrid(*self.axes(), indexing="ij")
        return np.stack([m.ravel() for m in mesh], axis=1)


def check_budget(n_spheres: int) -> int:
    """Validate a sphere budget, returning it as int."""
    if isinstance(n_spheres, bool) or not isinstance(n_spheres, (int, np.integer)):
        raise ValueError(f"n_spheres must be an integer in 1..{MAX_SPHERES}, got {n_spheres!r}")
    if not 1 <= n_spheres <= MAX_SPHERES:
        raise ValueError(f"n_spheres must be in 1..{MAX_SPHERES}, got {n_spheres}")
    return int(n_spheres)


def check_mesh(mesh: trimesh.Trimesh) -> None:
    """Refuse meshes that cannot be filled (open, flat, empty)."""
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) < 4:
        raise ValueError("mesh must be a trimesh.Trimesh with at least 4 faces")
    if not mesh.is_watertight:
        raise ValueError("mesh must be watertight (closed); repair it with srmgen.shapes.import_scan")
    extent = float(np.max(mesh.extents))
    if not mesh.volume > 1e-6 * extent**3:
        raise ValueError(f"mesh must have a positive volume, got {float(mesh.volume):.3g}")


def inside_mask(mesh: trimesh.Trimesh, grid: Grid) -> np.ndarray:
    """Voxels whose centre lies inside a closed mesh, by vertical ray parity.

    Every triangle is tested only against the grid columns inside its xy
    bounding box; a crossing at height z flips the inside/outside state of
    all voxels above it, so a cumulative sum along z gives the parity.

    Returns
    -------
    ndarray of bool, shape grid.shape
    """
    tri = np.asarray(mesh.triangles, dtype=float)
    h = grid.pitch_m
    oxy = grid.origin_m[:2] + RAY_JITTER * h
    lo = np.ceil((tri[:, :, :2].min(axis=1) - oxy) / h).astype(int)
    hi = np.floor((tri[:, :, :2].max(axis=1) - oxy) / h).astype(int)
    counts_xy = np.clip(hi - lo + 1, 0, None)
    counts = counts_xy[:, 0] * counts_xy[:, 1]
    owner = np.repeat(np.arange(len(tri)), counts)
    local = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
    ny = counts_xy[owner, 1]
    ix = lo[owner, 0] + local // ny
    iy = lo[owner, 1] + local % ny
    px = oxy[0] + ix * h
    py = oxy[1] + iy * h
    v0, v1, v2 = (tri[owner, k] for k in range(3))
    denom = (v1[:, 1] - v2[:, 1]) * (v0[:, 0] - v2[:, 0]) + (v2[:, 0] - v1[:, 0]) * (v0[:, 1] - v2[:, 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        a = ((v1[:, 1] - v2[:, 1]) * (px - v2[:, 0]) + (v2[:, 0] - v1[:, 0]) * (py - v2[:, 1])) / denom
        b = ((v2[:, 1] - v0[:, 1]) * (px - v2[:, 0]) + (v0[:, 0] - v2[:, 0]) * (py - v2[:, 1])) / denom
        c = 1.0 - a - b
    hit = (denom != 0) & (a >= 0) & (b >= 0) & (c >= 0)
    z = a[hit] * v0[hit, 2] + b[hit] * v1[hit, 2] + c[hit] * v2[hit, 2]
    nz = grid.shape[2]
    kz = np.clip(np.ceil((z - grid.origin_m[2]) / h).astype(int), 0, nz)
    toggles = np.zeros((grid.shape[0], grid.shape[1], nz + 1), dtype=np.int32)
    np.add.at(toggles, (ix[hit], iy[hit], kz), 1)
    return (np.cumsum(toggles, axis=2)[:, :, :nz] % 2).astype(bool)


def _sphere_sq_distance(grid: Grid, centre: np.ndarray) -> np.ndarray:
    """Squared distance of every voxel centre to ``centre``, shape grid.shape."""
    x, y, z = grid.axes()
    return ((x - centre[0])[:, None, None] ** 2 + (y - centre[1])[None, :, None] ** 2
            + (z - centre[2])[None, None, :] ** 2)


def _surface_distance(inside: np.ndarray, pitch_m: float) -> np.ndarray:
    """Distance of inside voxel centres to the surface, m (<= 0 outside).

    The EDT measures to the nearest outside voxel centre, on average half a
    voxel beyond the surface, hence the correction.
    """
    return (ndimage.distance_transform_edt(inside) - 0.5) * pitch_m * inside


def _greedy_overlapping(inside: np.ndarray, grid: Grid, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Up to ``n`` inscribed spheres centred deepest in the uncovered residual."""
    depth = _surface_distance(inside, grid.pitch_m)
    covered = np.zeros_like(inside)
    centres, radii = [], []
    points_of = grid.axes()
    for _ in range(n):
        residual = inside & ~covered
        if not residual.any():
            break
        idx = np.unravel_index(np.argmax(ndimage.distance_transform_edt(residual)), inside.shape)
        radius = depth[idx]
        if radius <= 0:
            break
        centre = np.array([points_of[k][idx[k]] for k in range(3)])
        covered |= _sphere_sq_distance(grid, centre) <= radius**2
        centres.append(centre)
        radii.append(radius)
    return np.array(centres), np.array(radii)


def _greedy_disjoint(inside: np.ndarray, grid: Grid, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Up to ``n`` largest spheres that fit in the stone without touching each other."""
    # Free room at each voxel: distance to the surface and to every placed sphere.
    room = np.where(inside, _surface_distance(inside, grid.pitch_m), -np.inf)
    centres, radii = [], []
    points_of = grid.axes()
    for _ in range(n):
        idx = np.unravel_index(np.argmax(room), inside.shape)
        radius = room[idx]
        if radius < 0.5 * grid.pitch_m:
            break
        centre = np.array([points_of[k][idx[k]] for k in range(3)])
        room = np.minimum(room, np.sqrt(_sphere_sq_distance(grid, centre)) - radius)
        centres.append(centre)
        radii.append(radius)
    return np.array(centres), np.array(radii)


def _min_scale(points: np.ndarray, centres: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """Smallest radius factor s at which each point is inside some sphere.

    A point p lies in the union of spheres (c_i, s r_i) iff s > min_i |p - c_i| / r_i,
    so one pass gives the union volume for every s at once.

    Returns
    -------
    ndarray, shape (len(points),)
    """
    out = np.empty(len(points))
    # float32 halves the cost; 1e-7 relative precision is ample for a factor near 1.
    c = centres.astype(np.float32)
    c2 = (c**2).sum(1)[None, :]
    inv_r2 = (1.0 / radii**2).astype(np.float32)
    for start in range(0, len(points), CHUNK):
        p = points[start:start + CHUNK].astype(np.float32)
        d2 = (p**2).sum(1)[:, None] - 2.0 * p @ c.T + c2
        out[start:start + CHUNK] = (d2 * inv_r2).min(axis=1)
    return np.sqrt(np.clip(out, 0.0, None))


def _volume_scale(points: np.ndarray, target: int, centres: np.ndarray,
                  radii: np.ndarray) -> tuple[float, np.ndarray]:
    """Radius factor making the union hold ``target`` of ``points``.

    Returns the factor and the points then inside, shape (m, 3).
    """
    s_min = _min_scale(points, centres, radii)
    order = np.argsort(s_min)
    scale = float(0.5 * (s_min[order[target - 1]] + s_min[order[target]]))
    return scale, points[order[:target]]


def _calibrate(inside: np.ndarray, grid: Grid, mesh: trimesh.Trimesh, centres: np.ndarray,
               radii: np.ndarray, iterations: int) -> tuple[np.ndarray, np.ndarray, float, np.ndarray]:
    """Match volume and the three principal second moments of the mesh.

    Greedy inscribed spheres miss the stone's corners and tips, so the
    clump is too small and too compact. Two corrections fix that: one
    uniform radius factor (volume) and a stretch of the centres along each
    principal axis of the mesh (second moments, hence principal moments of
    inertia), found by fixed-point iteration on the fill grid.

    Returns
    -------
    centres : ndarray, shape (n, 3)
    radii : ndarray, shape (n,)
    radius_scale : float
    stretch : ndarray, shape (3,)
        Factors applied to the centre coordinates along the principal axes.
    """
    ref = mesh_mass_properties(mesh)
    # Principal frame of the mesh: rows are the axes.
    _, vectors = np.linalg.eigh(ref.inertia_m5)
    axes = vectors.T
    target_second = np.diag(axes @ (0.5 * np.trace(ref.inertia_m5) * np.eye(3) - ref.inertia_m5) @ axes.T)
    local = (centres - ref.centre_m) @ axes.T
    # Inflated spheres stick out of the stone by a fraction of their radius.
    reach = 0.5 * radii.max()
    box = Grid.around(mesh.bounds[0] - reach, mesh.bounds[1] + reach, grid.pitch_m, pad=0)
    points = (box.points() - ref.centre_m) @ axes.T
    target = int(inside.sum())
    cell = grid.pitch_m**3
    stretch = np.ones(3)
    for _ in range(iterations):
        scale, hit = _volume_scale(points, target, local * stretch, radii)
        # Second moments about the mesh centre (the clump centre drifts little).
        second = (hit**2).sum(axis=0) * cell + target * cell * grid.pitch_m**2 / 12.0
        stretch *= np.sqrt(target_second / second)
    scale, _ = _volume_scale(points, target, local * stretch, radii)
    return ref.centre_m + (local * stretch) @ axes, radii * scale, scale, stretch


def union_mass_properties(centres_m: np.ndarray, radii_m: np.ndarray, pitch_m: float) -> MassProperties:
    """Volume, centre of mass and inertia of a union of spheres (unit density).

    Midpoint-rule integration over the voxels of a grid of pitch
    ``pitch_m`` whose centres lie inside at least one sphere.

    Parameters
    ----------
    centres_m : ndarray, shape (n, 3)
    radii_m : ndarray, shape (n,)
    pitch_m : float
    """
    centres_m = np.asarray(centres_m, dtype=float).reshape(-1, 3)
    radii_m = np.asarray(radii_m, dtype=float).ravel()
    grid = Grid.around((centres_m - radii_m[:, None]).min(0), (centres_m + radii_m[:, None]).max(0),
                       pitch_m, pad=1)
    points = grid.points()
    p = points[_min_scale(points, centres_m, radii_m) < 1.0]
    cell = pitch_m**3
    volume = len(p) * cell
    centre = p.mean(axis=0)
    r = p - centre
    second = r.T @ r * cell
    # Each voxel also carries its own inertia pitch^2/12 * cell per axis pair.
    inertia = np.trace(second) * np.eye(3) - second + np.eye(3) * volume * pitch_m**2 / 6.0
    return MassProperties(volume, centre, inertia)


def mesh_mass_properties(mesh: trimesh.Trimesh) -> MassProperties:
    """Exact volume, centre of mass and inertia (unit density) of a closed mesh."""
    return MassProperties(float(mesh.volume), np.asarray(mesh.center_mass, dtype=float),
                          np.asarray(mesh.moment_inertia, dtype=float))


def _clump_surface_points(centres: np.ndarray, radii: np.ndarray, n_total: int) -> np.ndarray:
    """Points on the outer surface of a union of spheres, shape (m, 3).

    Fibonacci lattices on each sphere (point count proportional to area),
    keeping the points that are not inside another sphere.
    """
    counts = np.maximum((n_total * radii**2 / (radii**2).sum()).astype(int), 16)
    owner = np.repeat(np.arange(len(radii)), counts)
    k = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts) + 0.5
    n = counts[owner]
    polar = np.arccos(1.0 - 2.0 * k / n)
    azimuth = np.pi * (1.0 + np.sqrt(5.0)) * k
    unit = np.stack([np.cos(azimuth) * np.sin(polar), np.sin(azimuth) * np.sin(polar), np.cos(polar)], 1)
    pts = centres[owner] + radii[owner, None] * unit
    d2 = (pts**2).sum(1)[:, None] - 2.0 * pts @ centres.T + (centres**2).sum(1)[None, :]
    buried = (d2 < (radii**2)[None, :] * (1.0 - 1e-9))
    buried[np.arange(len(pts)), owner] = False
    return pts[~buried.any(axis=1)]


def surface_deviation(mesh: trimesh.Trimesh, centres: np.ndarray, radii: np.ndarray,
                      seed: int = 0) -> tuple[float, float]:
    """Mean and max distance from mesh surface points to the clump surface, m."""
    samples, _ = trimesh.sample.sample_surface(mesh, SURFACE_SAMPLES, seed=seed)
    clump_pts = _clump_surface_points(centres, radii, CLUMP_SURFACE_SAMPLES)
    dist, _ = cKDTree(clump_pts).query(samples)
    return float(dist.mean()), float(dist.max())


def fill(mesh: trimesh.Trimesh, n_spheres: int, overlapping: bool = True,
         match_volume: bool = True, resolution: int = FILL_RESOLUTION,
         calibration_iterations: int = 4) -> SphereFill:
    """Fill a closed mesh with at most ``n_spheres`` spheres.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        Watertight stone, coordinates in m (a unit template: d_eq = 1 m).
    n_spheres : int
        Sphere budget, 1..1000. Fewer spheres are returned if the stone is
        covered (overlapping) or no room is left (non-overlapping).
    overlapping : bool
        Overlapping EDT fill (default) or disjoint spheres for
        ``fix multisphere/break``.
    match_volume : bool
        Overlapping only: scale all radii by one factor so the union volume
        equals the mesh volume (``radius_scale``) and stretch the centres
        along the principal axes to match the principal moments
        (``centre_stretch``); see :func:`_calibrate`.
    resolution : int
        Fill-grid voxels per equivalent diameter, 20..200.
    calibration_iterations : int
        Fixed-point steps of the moment calibration (0: volume only).

    Returns
    -------
    SphereFill
    """
    check_mesh(mesh)
    n_spheres = check_budget(n_spheres)
    if not 20 <= resolution <= 200:
        raise ValueError(f"resolution must be in 20..200 voxels per diameter, got {resolution}")
    d_eq = float((6.0 * mesh.volume / np.pi) ** (1.0 / 3.0))
    grid = Grid.around(mesh.bounds[0], mesh.bounds[1], d_eq / resolution)
    inside = inside_mask(mesh, grid)
    greedy = _greedy_overlapping if overlapping else _greedy_disjoint
    centres, radii = greedy(inside, grid, n_spheres)
    if overlapping and match_volume:
        centres, radii, scale, stretch = _calibrate(inside, grid, mesh, centres, radii, calibration_iterations)
    else:
        scale, stretch = 1.0, np.ones(3)
    return evaluate(mesh, centres, radii, overlapping, radius_scale=scale, centre_stretch=stretch)


def evaluate(mesh: trimesh.Trimesh, centres_m: np.ndarray, radii_m: np.ndarray,
             overlapping: bool, radius_scale: float = 1.0,
             centre_stretch: np.ndarray | None = None) -> SphereFill:
    """Error report of a given set of spheres against a mesh."""
    centres_m = np.asarray(centres_m, dtype=float).reshape(-1, 3)
    radii_m = np.asarray(radii_m, dtype=float).ravel()
    d_eq = float((6.0 * mesh.volume / np.pi) ** (1.0 / 3.0))
    ref = mesh_mass_properties(mesh)
    got = union_mass_properties(centres_m, radii_m, d_eq / INTEGRATION_RESOLUTION)
    mean_dev, max_dev = surface_deviation(mesh, centres_m, radii_m)
    return SphereFill(
        centres_m=centres_m,
        radii_m=radii_m,
        overlapping=overlapping,
        mesh_volume_m3=ref.volume_m3,
        volume_m3=got.volume_m3,
        volume_error=got.volume_m3 / ref.volume_m3 - 1.0,
        mesh_principal_m5=ref.principal_m5,
        principal_m5=got.principal_m5,
        moment_error=got.principal_m5 / ref.principal_m5 - 1.0,
        centre_offset_m=float(np.linalg.norm(got.centre_m - ref.centre_m)),
        surface_mean_dev_m=mean_dev,
        surface_max_dev_m=max_dev,
        radius_scale=float(radius_scale),
        centre_stretch=np.ones(3) if centre_stretch is None else np.asarray(centre_stretch, dtype=float),
    )



def bounding_radius(clump: Clump) -> float:
    """Radius of the smallest origin-centred sphere enclosing the clump, m."""
    return float(np.max(np.linalg.norm(clump.centres_m, axis=1) + clump.radii_m))


def overlap_factor(clump: Clump, pitch_m: float | None = None) -> float:
    """Union volume over the sum of the sphere volumes (1 for disjoint spheres)."""
    pitch_m = bounding_radius(clump) / 60.0 if pitch_m is None else pitch_m
    union = union_mass_properties(clump.centres_m, clump.radii_m, pitch_m).volume_m3
    return union / float(np.sum(4.0 / 3.0 * np.pi * clump.radii_m**3))

