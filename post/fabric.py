"""Contact network and fabric: coordination, Satake fabric, strong/weak
network, orientation roses and particle displacements.

Contacts are pandas DataFrames with the column names of
:func:`post.readers.contact_table` for ``compute pair/gran/local``:
``x1 y1 z1 x2 y2 z2`` (centres), ``id1 id2``, optionally ``fx fy fz``
(force on particle 1) and ``fnx fny fnz`` (its normal part).
:func:`find_contacts` builds the same table from particle positions when
no contact dump exists. Lengths are in the dump's units, forces in its
force units.
"""
from __future__ import annotations

import numpy as np
import pandas as pd
from scipy.spatial import cKDTree

POSITION_1 = ["x1", "y1", "z1"]
POSITION_2 = ["x2", "y2", "z2"]


def minimum_image(vectors, period=None):
    """Apply the minimum-image convention along periodic axes.

    Parameters
    ----------
    vectors : numpy.ndarray, shape (n, 3)
    period : array_like, shape (3,), optional
        Box length along periodic axes, 0 along the others
        (:attr:`post.readers.Snapshot.period`).
    """
    v = np.asarray(vectors, dtype=float)
    if period is None:
        return v
    period = np.asarray(period, dtype=float)
    safe = np.where(period > 0, period, 1.0)
    return v - np.where(period > 0, safe * np.round(v / safe), 0.0)


def branch_vectors(contacts: pd.DataFrame, period=None) -> np.ndarray:
    """Centre-to-centre vectors ``pos2 - pos1``, shape (n, 3)."""
    return minimum_image(contacts[POSITION_2].to_numpy() - contacts[POSITION_1].to_numpy(), period)


def contact_normals(contacts: pd.DataFrame, period=None) -> np.ndarray:
    """Unit contact normals from particle 1 to particle 2, shape (n, 3)."""
    b = branch_vectors(contacts, period)
    return b / np.linalg.norm(b, axis=1, keepdims=True)


def normal_force_magnitude(contacts: pd.DataFrame, period=None) -> np.ndarray:
    """Normal contact force magnitude, shape (n,).

    Uses ``fnx fny fnz`` when dumped, else the projection of ``fx fy fz``
    on the contact normal.
    """
    if {"fnx", "fny", "fnz"} <= set(contacts.columns):
        return np.linalg.norm(contacts[["fnx", "fny", "fnz"]].to_numpy(), axis=1)
    force = contacts[["fx", "fy", "fz"]].to_numpy()
    return np.abs(np.einsum("ij,ij->i", force, contact_normals(contacts, period)))


def find_contacts(particles: pd.DataFrame, period=None, origin=None) -> pd.DataFrame:
    """Overlapping particle pairs found geometrically (centre distance < r1 + r2).

    Parameters
    ----------
    particles : pandas.DataFrame
        Columns ``id x y z radius``.
    period : array_like, shape (3,), optional
        Periodic box lengths (0 = not periodic).
    origin : array_like, shape (3,), optional
        Lower box corner; needed with ``period``.

    Returns
    -------
    pandas.DataFrame
        ``x1 y1 z1 x2 y2 z2 id1 id2 delta`` with ``delta = r1 + r2 - d``.
    """
    xyz = particles[["x", "y", "z"]].to_numpy(dtype=float)
    radius = particles["radius"].to_numpy(dtype=float)
    if len(xyz) < 2:
        return pd.DataFrame({name: np.empty(0) for name in POSITION_1 + POSITION_2 + ["id1", "id2", "delta"]})
    if period is not None and np.any(np.asarray(period) > 0):
        period = np.asarray(period, dtype=float)
        shifted = xyz - np.asarray(origin, dtype=float)
        # cKDTree needs a size per axis: non-periodic axes get one too large to wrap.
        span = np.ptp(shifted, axis=0) + 4 * radius.max() + 1.0
        boxsize = np.where(period > 0, period, 10 * (span + np.abs(shifted).max()))
        tree = cKDTree(np.mod(shifted, boxsize), boxsize=boxsize)
    else:
        tree = cKDTree(xyz)
    pairs = tree.query_pairs(2 * radius.max(), output_type="ndarray")
    i, j = pairs[:, 0], pairs[:, 1]
    d = np.linalg.norm(minimum_image(xyz[j] - xyz[i], period), axis=1)
    keep = d < radius[i] + radius[j]
    i, j, d = i[keep], j[keep], d[keep]
    out = pd.DataFrame(np.hstack([xyz[i], xyz[j]]), columns=POSITION_1 + POSITION_2)
    out["id1"] = particles["id"].to_numpy()[i]
    out["id2"] = particles["id"].to_numpy()[j]
    out["delta"] = radius[i] + radius[j] - d
    return out


def index_of(ids, query) -> np.ndarray:
    """Positions in ``ids`` of each id in ``query``; ValueError if one is missing."""
    ids, query = np.asarray(ids), np.asarray(query)
    order = np.argsort(ids)
    pos = np.clip(np.searchsorted(ids[order], query), 0, max(len(ids) - 1, 0))
    found = order[pos] if len(ids) else pos
    if len(query) and (not len(ids) or np.any(ids[found] != query)):
        missing = np.setdiff1d(query, ids)
        raise ValueError(f"{len(missing)} contact ids are not in the particle table (e.g. {missing[:3]}); "
                         "are the dumps from the same timestep?")
    return found


def contacts_per_particle(ids, id1, id2) -> np.ndarray:
    """Number of contacts of each particle in ``ids`` (same order)."""
    return np.bincount(index_of(ids, np.concatenate([id1, id2])), minlength=len(ids))


def coordination_number(n_contacts: int, n_particles: int) -> float:
    """Mean coordination number Z = 2 Nc / Np."""
    return 2.0 * n_contacts / n_particles if n_particles else float("nan")


def mechanical_coordination(ids, id1, id2) -> tuple[float, int]:
    """Mechanical coordination number without rattlers.

    Particles with fewer than 2 contacts carry no load (Thornton's
    rattlers). They are removed with their contacts, which can leave new
    particles below 2 contacts, so removal repeats until none is left.

    Returns
    -------
    (float, int)
        Z_m = 2 Nc' / Np' over the remaining network, and the number of
        rattlers removed. NaN if nothing remains.
    """
    ids = np.asarray(ids)
    a, b = index_of(ids, id1), index_of(ids, id2)
    alive = np.ones(len(ids), dtype=bool)
    live_contact = np.ones(len(a), dtype=bool)
    while True:
        counts = np.bincount(np.concatenate([a[live_contact], b[live_contact]]), minlength=len(ids))
        rattlers = alive & (counts < 2)
        if not rattlers.any():
            break
        alive &= ~rattlers
        live_contact &= alive[a] & alive[b]
    n_alive = int(alive.sum())
    z = 2.0 * live_contact.sum() / n_alive if n_alive else float("nan")
    return z, len(ids) - n_alive


def satake_fabric(normals) -> np.ndarray:
    """Satake fabric tensor phi_ij = (1/Nc) sum n_i n_j, shape (3, 3), trace 1."""
    n = np.asarray(normals, dtype=float)
    return n.T @ n / len(n)


def force_weighted_fabric(normals, force) -> np.ndarray:
    """Force-weighted fabric sum |fn| n_i n_j / sum |fn|, shape (3, 3), trace 1."""
    n = np.asarray(normals, dtype=float)
    w = np.abs(np.asarray(force, dtype=float))
    return (n * w[:, None]).T @ n / w.sum()


def principal(tensor) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues (descending, shape (3,)) and eigenvectors (columns) of a symmetric tensor."""
    values, vectors = np.linalg.eigh(np.asarray(tensor, dtype=float))
    return values[::-1], vectors[:, ::-1]


def vertical_force_share(normals, force) -> float:
    """Share of the normal contact force carried in the vertical direction.

    Defined as the zz component of the force-weighted fabric,
    ``sum |fn| n_z^2 / sum |fn|``: the fraction of the total normal force
    magnitude that points along z once each contact force is resolved on
    the axes by its squared direction cosines. It is 1/3 for an isotropic
    network, 1 when every force is vertical, 0 when all are horizontal.
    """
    return float(force_weighted_fabric(normals, force)[2, 2])


def strong_weak_split(normals, force) -> dict:
    """Split the network at the mean normal force (Radjai's strong/weak networks).

    Returns
    -------
    dict
        ``strong`` and ``weak`` each with ``contact_share`` (fraction of
        contacts), ``force_share`` (fraction of the sum of |fn|) and
        ``fabric`` (Satake fabric of that subnetwork, 3x3); plus
        ``mean_force``. A contact exactly at the mean counts as weak.
    """
    n = np.asarray(normals, dtype=float)
    f = np.abs(np.asarray(force, dtype=float))
    mean = f.mean()
    strong = f > mean
    out = {"mean_force": float(mean)}
    for name, mask in (("strong", strong), ("weak", ~strong)):
        out[name] = {
            "contact_share": float(mask.mean()),
            "force_share": float(f[mask].sum() / f.sum()),
            "fabric": satake_fabric(n[mask]) if mask.any() else np.full((3, 3), np.nan),
        }
    return out


def orientation_rose(normals, plane: str = "xz", bins: int = 36, weights=None,
                     statistic: str = "count") -> tuple[np.ndarray, np.ndarray]:
    """Histogram of contact-normal angles in a vertical plane.

    Each normal is projected on the plane and counted in both directions
    (n and -n), so the rose is point-symmetric like the contact it
    represents. The angle is measured from the plane's first axis towards
    its second (for ``"xz"``: 0 = +x, pi/2 = +z).

    Parameters
    ----------
    normals : array_like, shape (n, 3)
    plane : {"xz", "yz", "xy"}
    bins : int
        Number of sectors over [0, 2 pi), even.
    weights : array_like, shape (n,), optional
        E.g. normal force magnitudes.
    statistic : {"count", "sum", "mean"}
        "count": fraction of contacts per sector (sums to 1 over the
        rose); "sum": weights per sector over their total; "mean": mean
        weight per sector (the study's "average contact force" roses).

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        Bin edges (bins + 1,) in radians and the value per sector (bins,).
    """
    if bins % 2:
        raise ValueError(f"bins must be even for a point-symmetric rose, got {bins}")
    axes = {"xz": (0, 2), "yz": (1, 2), "xy": (0, 1)}[plane]
    n = np.asarray(normals, dtype=float)
    # Bin the orientation on [0, pi) once and mirror it, so n and -n land
    # in opposite sectors exactly.
    theta = np.mod(np.arctan2(n[:, axes[1]], n[:, axes[0]]), np.pi)
    half = np.linspace(0, np.pi, bins // 2 + 1)
    edges = np.linspace(0, 2 * np.pi, bins + 1)
    counts = np.tile(np.histogram(theta, half)[0], 2)
    if statistic == "count":
        return edges, counts / counts.sum()
    sums = np.tile(np.histogram(theta, half, weights=np.asarray(weights, dtype=float))[0], 2)
    if statistic == "sum":
        return edges, sums / sums.sum()
    if statistic == "mean":
        return edges, np.divide(sums, counts, out=np.zeros(bins), where=counts > 0)
    raise ValueError(f"unknown statistic {statistic!r}")


def displacements(before: pd.DataFrame, after: pd.DataFrame, period=None) -> pd.DataFrame:
    """Particle displacements between two snapshots, matched by atom id.

    Parameters
    ----------
    before, after : pandas.DataFrame
        Columns ``id x y z`` (and ``ix iy iz`` image flags if dumped,
        which are used to unwrap periodic jumps).
    period : array_like, shape (3,), optional
        Periodic box lengths; without image flags the minimum image is
        used along periodic axes.

    Returns
    -------
    pandas.DataFrame
        Particles present in both: ``id x y z`` (from ``after``),
        ``dx dy dz`` and ``displacement`` (magnitude).
    """
    cols = ["id", "x", "y", "z"]
    images = {"ix", "iy", "iz"} <= set(before.columns) & set(after.columns)
    take = cols + (["ix", "iy", "iz"] if images else [])
    merged = before[take].merge(after[take], on="id", suffixes=("_0", "_1"))
    start = merged[["x_0", "y_0", "z_0"]].to_numpy()
    end = merged[["x_1", "y_1", "z_1"]].to_numpy()
    delta = end - start
    if images and period is not None:
        jumps = merged[["ix_1", "iy_1", "iz_1"]].to_numpy() - merged[["ix_0", "iy_0", "iz_0"]].to_numpy()
        delta = delta + jumps * np.asarray(period, dtype=float)
    elif period is not None:
        delta = minimum_image(delta, period)
    out = pd.DataFrame({"id": merged["id"].to_numpy(), "x": end[:, 0], "y": end[:, 1], "z": end[:, 2],
                        "dx": delta[:, 0], "dy": delta[:, 1], "dz": delta[:, 2]})
    out["displacement"] = np.linalg.norm(delta, axis=1)
    return out
