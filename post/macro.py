"""Macroscopic quantities: porosity (global and in measurement spheres),
strain histories, cyclic plastic/resilient strain and the Love-Weber
average stress.

Lengths are in the dump's units (SI for srmgen decks: m, N, Pa). Strains
and porosities are dimensionless, compression positive.
"""
from __future__ import annotations

import numpy as np
import pandas as pd
from scipy.spatial import cKDTree

from post.fabric import POSITION_1, branch_vectors, index_of
from post.geometry import lens_volume, sphere_box_volume, sphere_cylinder_volume, sphere_volume


def overlap_lenses(contacts: pd.DataFrame, particle_ids, radii, period=None) -> tuple[np.ndarray, np.ndarray]:
    """Lens volumes of overlapping pairs and the point each lens is attributed to.

    Parameters
    ----------
    contacts : pandas.DataFrame
        ``x1 y1 z1 x2 y2 z2 id1 id2`` (a contact dump or
        :func:`post.fabric.find_contacts`).
    particle_ids, radii : array_like, shape (n,)
        Radii by particle id.
    period : array_like, shape (3,), optional
        Periodic box lengths (0 = not periodic).

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        Lens volume per contact (m,) and the contact point
        ``(r2 x1 + r1 x2) / (r1 + r2)`` (m, 3), the point LIGGGHTS reports.
    """
    radii = np.asarray(radii, dtype=float)
    r1 = radii[index_of(particle_ids, contacts["id1"].to_numpy())]
    r2 = radii[index_of(particle_ids, contacts["id2"].to_numpy())]
    branch = branch_vectors(contacts, period)
    volume = lens_volume(r1, r2, np.linalg.norm(branch, axis=1))
    point = contacts[POSITION_1].to_numpy() + branch * (r1 / (r1 + r2))[:, None]
    return volume, point


def periodic_images(centres, radii, period=None, origin=None) -> tuple[np.ndarray, np.ndarray]:
    """Add the periodic images of spheres that cross a periodic face of the cell.

    Parameters
    ----------
    centres : numpy.ndarray, shape (n, 3)
        Sphere centres inside the periodic cell.
    radii : numpy.ndarray, shape (n,)
    period : array_like, shape (3,), optional
        Cell length along periodic axes, 0 along the others.
    origin : array_like, shape (3,), optional
        Lower corner of the cell (required with a periodic axis).

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        Centres (m, 3) with the images appended, and for each row the index
        of the original sphere (m,). Corner images arise because the axes
        are processed in turn.
    """
    xyz = np.asarray(centres, dtype=float)
    index = np.arange(len(xyz))
    if period is None:
        return xyz, index
    period = np.asarray(period, dtype=float)
    r = np.asarray(radii, dtype=float)
    for k in np.flatnonzero(period > 0):
        lo, hi = origin[k], origin[k] + period[k]
        low = xyz[:, k] - r[index] < lo
        high = xyz[:, k] + r[index] > hi
        shifted = [xyz[low] + np.eye(3)[k] * period[k], xyz[high] - np.eye(3)[k] * period[k]]
        xyz = np.concatenate([xyz, *shifted])
        index = np.concatenate([index, index[low], index[high]])
    return xyz, index


def _wrap(points, period=None, origin=None) -> np.ndarray:
    """Map points into the periodic cell along periodic axes."""
    if period is None:
        return points
    period = np.asarray(period, dtype=float)
    safe = np.where(period > 0, period, 1.0)
    wrapped = np.asarray(origin) + np.mod(points - np.asarray(origin), safe)
    return np.where(period > 0, wrapped, points)


def _solid_inputs(particles, contacts, period, origin):
    """Sphere centres (with periodic images), their radii, and contact lenses with wrapped points."""
    xyz = particles[["x", "y", "z"]].to_numpy(dtype=float)
    radius = particles["radius"].to_numpy(dtype=float)
    if period is not None and np.any(np.asarray(period) > 0) and origin is None:
        raise ValueError("origin (the lower corner of the periodic cell) is needed with period")
    xyz, index = periodic_images(xyz, radius, period, origin)
    lens, point = np.zeros(0), np.zeros((0, 3))
    if contacts is not None and len(contacts):
        lens, point = overlap_lenses(contacts, particles["id"].to_numpy(), radius, period)
        point = _wrap(point, period, origin)
    return xyz, radius[index], lens, point


def box_porosity(particles: pd.DataFrame, bounds, contacts: pd.DataFrame | None = None,
                 period=None, origin=None) -> float:
    """Porosity of an axis-aligned box.

    Solid volume = sum of the exact sphere volumes clipped to the box,
    minus the lens volumes of overlapping pairs whose contact point lies
    in the box (a lens straddling the box face is counted whole or not at
    all; lenses are tiny next to the clipped spheres). Along periodic
    axes the images of spheres crossing the cell faces are clipped too.

    Parameters
    ----------
    particles : pandas.DataFrame
        ``id x y z radius``.
    bounds : array_like, shape (6,)
        ``(xlo, xhi, ylo, yhi, zlo, zhi)``.
    contacts : pandas.DataFrame, optional
        Overlapping pairs; without them overlaps are ignored.
    period : array_like, shape (3,), optional
        Periodic cell lengths (0 = not periodic), e.g. ``Snapshot.period``.
    origin : array_like, shape (3,), optional
        Lower corner of the periodic cell, e.g. ``Snapshot.bounds[:, 0]``.

    Returns
    -------
    float
        1 - solid volume / box volume.
    """
    b = np.asarray(bounds, dtype=float).reshape(3, 2)
    xyz, radius, lens, point = _solid_inputs(particles, contacts, period, origin)
    solid = sphere_box_volume(xyz, radius, b).sum()
    inside = np.all((point >= b[:, 0]) & (point <= b[:, 1]), axis=1)
    solid -= lens[inside].sum()
    return 1.0 - solid / np.prod(b[:, 1] - b[:, 0])


def cylinder_porosity(particles: pd.DataFrame, axis_xy, radius: float, zlo: float, zhi: float,
                      contacts: pd.DataFrame | None = None, period=None, origin=None) -> float:
    """Porosity of a vertical cylinder, as :func:`box_porosity` of a box.

    Parameters
    ----------
    particles : pandas.DataFrame
        ``id x y z radius``.
    axis_xy : (float, float)
        x, y of the cylinder's axis.
    radius : float
        Cylinder radius.
    zlo, zhi : float
        End planes.
    contacts, period, origin
        As for :func:`box_porosity`.

    Returns
    -------
    float
        1 - solid volume / cylinder volume.
    """
    xyz, r, lens, point = _solid_inputs(particles, contacts, period, origin)
    solid = sphere_cylinder_volume(xyz, r, axis_xy, radius, zlo, zhi).sum()
    inside = ((np.hypot(point[:, 0] - axis_xy[0], point[:, 1] - axis_xy[1]) <= radius)
              & (point[:, 2] >= zlo) & (point[:, 2] <= zhi))
    solid -= lens[inside].sum()
    return 1.0 - solid / (np.pi * radius ** 2 * (zhi - zlo))


def section_grid(bounds, probe_radius: float = 0.009, plane: str = "xz", offset: float | None = None,
                 spacing: float | None = None) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray]]:
    """Centres of measurement spheres on a regular grid in a vertical section.

    The grid fills the section with spheres that stay inside the box
    (inset by the probe radius), like the study's arrangement (Figure 17).

    Parameters
    ----------
    bounds : array_like, shape (6,)
        Box ``(xlo, xhi, ylo, yhi, zlo, zhi)``.
    probe_radius : float
        Measurement sphere radius (default 9 mm, in metres).
    plane : {"xz", "yz"}
        Section plane.
    offset : float, optional
        Coordinate of the section along the normal axis; default mid-box.
    spacing : float, optional
        Grid spacing; default one probe diameter (touching spheres).

    Returns
    -------
    (numpy.ndarray, (numpy.ndarray, numpy.ndarray))
        Centres (rows * cols, 3), row-major with the vertical axis slowest,
        and the 1-D horizontal and vertical grid coordinates.
    """
    b = np.asarray(bounds, dtype=float).reshape(3, 2)
    horizontal, normal = {"xz": (0, 1), "yz": (1, 0)}[plane]
    step = spacing or 2 * probe_radius

    def axis(k):
        lo, hi = b[k, 0] + probe_radius, b[k, 1] - probe_radius
        n = int(np.floor((hi - lo) / step + 1e-9)) + 1
        return lo + (hi - lo - (n - 1) * step) / 2 + step * np.arange(max(n, 0))

    h, v = axis(horizontal), axis(2)
    hh, vv = np.meshgrid(h, v)
    centres = np.zeros((hh.size, 3))
    centres[:, horizontal] = hh.ravel()
    centres[:, 2] = vv.ravel()
    centres[:, normal] = b[normal].mean() if offset is None else offset
    return centres, (h, v)


def local_porosity(particles: pd.DataFrame, probe_centres, probe_radius: float = 0.009,
                   contacts: pd.DataFrame | None = None, period=None, origin=None) -> np.ndarray:
    """Porosity inside measurement spheres.

    The solid volume in each probe is the sum of exact sphere-sphere
    intersection volumes of the probe with every particle, minus the
    contact lenses whose contact point lies in the probe.

    Parameters
    ----------
    particles : pandas.DataFrame
        ``id x y z radius``.
    probe_centres : array_like, shape (m, 3)
    probe_radius : float
        Default 9 mm (metres).
    contacts : pandas.DataFrame, optional
        Overlapping pairs (contact dump or :func:`post.fabric.find_contacts`).
    period, origin : array_like, shape (3,), optional
        Periodic cell, as for :func:`box_porosity`.

    Returns
    -------
    numpy.ndarray, shape (m,)
    """
    probes = np.atleast_2d(np.asarray(probe_centres, dtype=float))
    xyz, radius, lens, point = _solid_inputs(particles, contacts, period, origin)
    probe_tree = cKDTree(probes)
    near = probe_tree.sparse_distance_matrix(cKDTree(xyz), probe_radius + radius.max(), output_type="ndarray")
    solid = np.bincount(near["i"], weights=lens_volume(probe_radius, radius[near["j"]], near["v"]),
                        minlength=len(probes))
    if len(lens):
        hits = probe_tree.sparse_distance_matrix(cKDTree(point), probe_radius, output_type="ndarray")
        solid -= np.bincount(hits["i"], weights=lens[hits["j"]], minlength=len(probes))
    return 1.0 - solid / sphere_volume(probe_radius)


def axial_strain(top_z, bottom_z) -> np.ndarray:
    """Axial strain history from platen positions, compression positive.

    ``(H0 - H) / H0`` with ``H = top_z - bottom_z`` and ``H0`` its first value.
    """
    h = np.asarray(top_z, dtype=float) - np.asarray(bottom_z, dtype=float)
    return (h[0] - h) / h[0]


def volumetric_strain(volume) -> np.ndarray:
    """Volumetric strain history ``(V0 - V) / V0``, compression positive."""
    v = np.asarray(volume, dtype=float)
    return (v[0] - v) / v[0]


def cycle_index(time_s, frequency_hz: float, t0_s: float = 0.0) -> np.ndarray:
    """Load cycle (1-based) of each sample: cycle k spans ``t0 + (k-1)/f <= t < t0 + k/f``.

    Samples before ``t0`` get 0 or less.
    """
    t = np.asarray(time_s, dtype=float)
    return np.floor((t - t0_s) * frequency_hz).astype(np.int64) + 1


def complete_cycles(t_end_s: float, frequency_hz: float, t0_s: float = 0.0) -> int:
    """How many cycles a record that reaches ``t_end_s`` holds completely."""
    # 1e-9: a record ending exactly on a cycle boundary (up to rounding) holds that cycle
    return int(np.floor((t_end_s - t0_s) * frequency_hz + 1e-9))


def at_times(times, t, y) -> np.ndarray:
    """``y(t)`` at ``times``: linear between samples; beyond the ends, the parabola through the three end samples.

    (``np.interp`` would hold the end values, and a straight line through the
    last two samples misses the curvature: at a cycle boundary the strain is
    near its turning point, so either errs by a good part of a sampling
    interval's change at the first cycle's start and the last one's end.)
    """
    times, t, y = (np.asarray(a, dtype=float) for a in (times, t, y))
    out = np.interp(times, t, y)
    if len(t) < 3:
        return out
    for outside, ends in ((times < t[0], slice(0, 3)), (times > t[-1], slice(-3, None))):
        if outside.any():
            origin = t[ends][0]       # centred, so the fit is well conditioned
            out[outside] = np.polyval(np.polyfit(t[ends] - origin, y[ends], 2), times[outside] - origin)
    return out


def cycle_strains(time_s, strain, stress, frequency_hz: float, t0_s: float = 0.0,
                  t_end_s: float | None = None) -> pd.DataFrame:
    """Cumulative plastic and resilient strain per load cycle.

    Cycle k (1-based) spans ``t0 + (k-1)/f <= t < t0 + k/f``, and the decks
    load every cycle from its minimum (sigma1 = mid - amp cos(w t)), so the
    unloaded state *after* cycle k is its end ``t0 + k/f``. Its plastic
    (permanent) strain is the strain there (:func:`at_times`); its resilient
    strain is max - min of the strain within the cycle (the loop's full
    range, which a lagging viscoelastic loop needs; it holds the cycle's
    permanent increment too, small after the first cycles). (Not the
    strain at the cycle's stress minimum: a cycle's start and end are both
    minima, and servo noise picks either, so the first cycle's large
    permanent strain would land in cycle 1 for one specimen and cycle 2 for
    the next.) Only complete cycles (the record reaches the cycle's end)
    are returned.

    Parameters
    ----------
    time_s, strain, stress : array_like, shape (n,)
        Time in seconds, axial strain, axial stress (any unit), in time order.
    frequency_hz : float
        Loading frequency.
    t0_s : float
        Start of the first cycle.
    t_end_s : float, optional
        Time the record reaches (default: its last sample). A record sampled
        at intervals ends up to one interval before the end of its last
        cycle; passing the true end keeps that cycle.

    Returns
    -------
    pandas.DataFrame
        ``N``, ``plastic_strain``, ``resilient_strain``, ``stress_min``, ``stress_max``.
    """
    t = np.asarray(time_s, dtype=float)
    eps = np.asarray(strain, dtype=float)
    frame = pd.DataFrame({"cycle": cycle_index(t, frequency_hz, t0_s), "strain": eps,
                          "stress": np.asarray(stress, dtype=float)})
    frame = frame[frame["cycle"] >= 1]
    complete = complete_cycles(t[-1] if t_end_s is None else t_end_s, frequency_hz, t0_s)
    groups = frame[frame["cycle"] <= complete].groupby("cycle", sort=True)
    n = np.asarray(list(groups.groups), dtype=np.int64)
    after = at_times(t0_s + n / frequency_hz, t, eps)
    return pd.DataFrame({
        "N": n,
        "plastic_strain": after,
        "resilient_strain": (groups["strain"].max() - groups["strain"].min()).to_numpy(),
        "stress_min": groups["stress"].min().to_numpy(),
        "stress_max": groups["stress"].max().to_numpy(),
    })


def love_weber_stress(contacts: pd.DataFrame, volume: float, wall_contacts: pd.DataFrame | None = None,
                      period=None) -> np.ndarray:
    """Average (Love-Weber) stress tensor of a granular volume, compression positive.

    ``sigma_ij = -(1/V) [ sum_pairs f_i l_j + sum_walls f_i b_j ]`` with
    ``f`` the force on particle 1 (LIGGGHTS' ``force`` columns), ``l =
    pos2 - pos1`` the branch vector, and for particle-wall contacts ``f``
    the force on the particle and ``b`` = contact point - particle centre.
    The sign makes compressive stress positive (soil-mechanics convention).

    Parameters
    ----------
    contacts : pandas.DataFrame
        Pair contacts with ``x1 .. z2`` and ``fx fy fz``.
    volume : float
        Volume the stress is averaged over (e.g. box or specimen volume).
    wall_contacts : pandas.DataFrame, optional
        ``compute wall/gran/local`` table (``cpx cpy cpz x y z fx fy fz``).
    period : array_like, shape (3,), optional
        Periodic box lengths for the minimum-image branch vectors.

    Returns
    -------
    numpy.ndarray, shape (3, 3)
        In force / length^2 (Pa for SI dumps).
    """
    force = contacts[["fx", "fy", "fz"]].to_numpy(dtype=float)
    moment = force.T @ branch_vectors(contacts, period)
    if wall_contacts is not None and len(wall_contacts):
        wall_force = wall_contacts[["fx", "fy", "fz"]].to_numpy(dtype=float)
        arm = wall_contacts[["cpx", "cpy", "cpz"]].to_numpy() - wall_contacts[["x", "y", "z"]].to_numpy()
        moment += wall_force.T @ arm
    return -moment / volume

