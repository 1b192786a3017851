"""One-call summary of the last snapshot of any LIGGGHTS dump (``srmgen metrics``)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from post.fabric import (contact_normals, coordination_number, find_contacts, force_weighted_fabric,
                         mechanical_coordination, normal_force_magnitude, principal, satake_fabric,
                         strong_weak_split, vertical_force_share)
from post.macro import box_porosity
from post.readers import contact_table, last_snapshot

REQUIRED_COLUMNS = ("id", "x", "y", "z", "radius")


def _json_safe(value):
    """NaN (no contacts, no load-bearing network) becomes None, as strict JSON has no NaN."""
    if isinstance(value, list):
        return [_json_safe(v) for v in value]
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value


def snapshot_metrics(dump_path: str | Path, contacts_path: str | Path | None = None,
                     box=None, contact_keywords=None) -> dict:
    """Porosity, coordination and fabric of the last snapshot of a dump.

    Parameters
    ----------
    dump_path : str or Path
        ``dump custom`` text file with at least ``id x y z radius``.
    contacts_path : str or Path, optional
        ``dump local`` of ``compute pair/gran/local`` (all its columns in
        order), whose last snapshot must be at the particle dump's last
        timestep. Without it, contacts are the geometrically overlapping
        pairs of the particle dump, which carry no forces.
    box : sequence of 6 floats, optional
        ``(xlo, xhi, ylo, yhi, zlo, zhi)`` for the porosity, in the dump's
        units; default the dump's box bounds.
    contact_keywords : sequence of str, optional
        Keywords of the pair/gran/local compute if the column count does
        not identify them (see :func:`post.readers.contact_table`).

    Returns
    -------
    dict
        JSON-serialisable (undefined values are None, not NaN): ``timestep``, ``particles``, ``contacts``,
        ``porosity``, ``box``, ``coordination_number``,
        ``mechanical_coordination_number``, ``rattlers``, ``fabric`` (3x3
        Satake fabric), ``fabric_eigenvalues`` (descending),
        ``fabric_anisotropy`` (largest minus smallest eigenvalue),
        ``contact_source`` ("dump" or "geometry"), and, only with a contact
        dump (None otherwise): ``force_fabric``, ``vertical_force_share``
        (zz of the force-weighted fabric, 1/3 isotropic, see
        :func:`post.fabric.vertical_force_share`), ``mean_normal_force``,
        ``strong_contact_share``, ``strong_force_share``.
    """
    snap = last_snapshot(dump_path)
    missing = [c for c in REQUIRED_COLUMNS if c not in snap.data.columns]
    if missing:
        raise ValueError(f"{dump_path}: dump lacks columns {missing}; dump custom needs id x y z radius")
    particles = snap.data
    period = snap.period
    if contacts_path is not None:
        contact_snap = last_snapshot(contacts_path)
        if contact_snap.timestep != snap.timestep:
            raise ValueError(f"last snapshots differ: {dump_path} is at step {snap.timestep}, "
                             f"{contacts_path} at step {contact_snap.timestep}; dump both at the same interval")
        contacts = contact_table(contact_snap, keywords=contact_keywords)
        source = "dump"
    else:
        contacts = find_contacts(particles, period=period, origin=snap.bounds[:, 0])
        source = "geometry"
    bounds = np.asarray(box, dtype=float).reshape(3, 2) if box is not None else snap.bounds
    normals = contact_normals(contacts, period) if len(contacts) else np.zeros((0, 3))
    fabric = satake_fabric(normals) if len(contacts) else np.full((3, 3), np.nan)
    eigenvalues, _ = principal(fabric) if len(contacts) else (np.full(3, np.nan), None)
    z_mech, rattlers = mechanical_coordination(particles["id"], contacts["id1"], contacts["id2"])
    out = {
        "timestep": snap.timestep,
        "particles": len(particles),
        "contacts": len(contacts),
        "contact_source": source,
        "box": bounds.ravel().tolist(),
        "porosity": float(box_porosity(particles, bounds, contacts, period, snap.bounds[:, 0])),
        "coordination_number": coordination_number(len(contacts), len(particles)),
        "mechanical_coordination_number": z_mech,
        "rattlers": rattlers,
        "fabric": fabric.tolist(),
        "fabric_eigenvalues": eigenvalues.tolist(),
        "fabric_anisotropy": float(eigenvalues[0] - eigenvalues[-1]),
        "force_fabric": None,
        "vertical_force_share": None,
        "mean_normal_force": None,
        "strong_contact_share": None,
        "strong_force_share": None,
    }
    has_forces = {"fx", "fy", "fz"} <= set(contacts.columns) and len(contacts)
    if has_forces:
        force = normal_force_magnitude(contacts, period)
        split = strong_weak_split(normals, force)
        out.update({
            "force_fabric": force_weighted_fabric(normals, force).tolist(),
            "vertical_force_share": vertical_force_share(normals, force),
            "mean_normal_force": split["mean_force"],
            "strong_contact_share": split["strong"]["contact_share"],
            "strong_force_share": split["strong"]["force_share"],
        })
    return {key: _json_safe(value) for key, value in out.items()}
