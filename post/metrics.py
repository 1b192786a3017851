"""One-call summary of the last snapshot of any LIGGGHTS dump (``srmgen metrics``)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from post.fabric import (contact_normals, coordination_number, find_contacts, force_weighted_fabric,
                         mechanical_coordination, normal_force_magnitude, principal, satake_fabric,
                         strong_weak_split, vertical_force_share)
from post.macro import box_porosity
from post.readers import Snapshot, contact_table, last_snapshot
from srmgen.errors import InputError, plain

REQUIRED_COLUMNS = ("id", "x", "y", "z", "radius")
DUMP_ALLOWED = "a LIGGGHTS dump custom file with id x y z radius, at least one atom"
CONTACTS_ALLOWED = "a LIGGGHTS dump local of compute pair/gran/local at the particle dump's last step"
BOX_ALLOWED = "six finite numbers XLO XHI YLO YHI ZLO ZHI with each LO < HI"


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
    snap = _read("--dump", dump_path, DUMP_ALLOWED)
    particles = _checked_particles(snap, dump_path)
    period = snap.period
    bounds = _checked_box(box) if box is not None else _checked_bounds(snap, dump_path)
    if contacts_path is not None:
        contacts = _contacts(contacts_path, snap, contact_keywords, dump_path)
        source = "dump"
    else:
        contacts = find_contacts(particles, period=period, origin=snap.bounds[:, 0])
        source = "geometry"
    normals = contact_normals(contacts, period) if len(contacts) else np.zeros((0, 3))
    fabric = satake_fabric(normals) if len(contacts) else np.full((3, 3), np.nan)
    eigenvalues, _ = principal(fabric) if len(contacts) else (np.full(3, np.nan), None)
    try:
        z_mech, rattlers = mechanical_coordination(particles["id"], contacts["id1"], contacts["id2"])
    except ValueError as exc:          # a contact between particles the dump does not hold
        raise InputError("--contacts", f"{contacts_path}: {exc}", CONTACTS_ALLOWED) from None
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


def _read(flag: str, path, allowed: str) -> Snapshot:
    """The last snapshot of a dump; an unreadable one is an InputError naming ``flag``."""
    try:
        return last_snapshot(path)
    except (OSError, ValueError) as exc:
        raise InputError(flag, str(exc), allowed) from None


def _checked_particles(snap: Snapshot, path):
    """The atoms of the last snapshot: the columns needed, one at least, finite, radii > 0, ids unique."""
    data = snap.data
    missing = [c for c in REQUIRED_COLUMNS if c not in data.columns]
    where = f"{path} (step {snap.timestep})"
    if missing:
        raise InputError("--dump", f"{where} lacks the column(s) {' '.join(missing)}", DUMP_ALLOWED)
    if len(data) == 0:
        raise InputError("--dump", f"{where} holds no atoms", DUMP_ALLOWED)
    for column in ("x", "y", "z", "radius"):
        values = data[column].to_numpy(dtype=float)
        bad = ~np.isfinite(values) | ((values <= 0) if column == "radius" else False)
        if bad.any():
            row = int(np.flatnonzero(bad)[0])
            raise InputError("--dump", f"{where}, atom row {row + 1}: {column} {plain(values[row])}",
                             DUMP_ALLOWED + ", finite coordinates and radii > 0")
    ids = data["id"].to_numpy()
    if len(np.unique(ids)) != len(ids):
        ordered = np.sort(ids)
        twice = ordered[np.flatnonzero(np.diff(ordered) == 0)[0]]
        raise InputError("--dump", f"{where}: atom id {plain(twice)} appears twice", DUMP_ALLOWED + ", ids unique")
    return data


def _checked_bounds(snap: Snapshot, path) -> np.ndarray:
    """The dump's own box bounds, finite and not inverted."""
    if not np.all(np.isfinite(snap.bounds)) or np.any(snap.bounds[:, 1] <= snap.bounds[:, 0]):
        raise InputError("--dump", f"{path} (step {snap.timestep}): box bounds "
                         f"{' '.join(plain(v) for v in snap.bounds.ravel())}", DUMP_ALLOWED + ", box LO < HI")
    return snap.bounds


def _checked_box(box) -> np.ndarray:
    """``--box`` as a (3, 2) array: six finite numbers, each LO below its HI."""
    values = np.asarray(box, dtype=float).ravel()
    if values.size != 6 or not np.all(np.isfinite(values)):
        raise InputError("--box", f"{' '.join(plain(v) for v in values)}", BOX_ALLOWED)
    bounds = values.reshape(3, 2)
    for axis, (lo, hi) in zip("xyz", bounds):
        if not lo < hi:
            raise InputError("--box", f"{axis}: LO {plain(lo)} is not below HI {plain(hi)}", BOX_ALLOWED)
    return bounds


def _contacts(path, snap: Snapshot, keywords, dump_path):
    """The contact table of a dump local at the particle dump's last step, with finite numbers."""
    contact_snap = _read("--contacts", path, CONTACTS_ALLOWED)
    if contact_snap.timestep != snap.timestep:
        raise InputError("--contacts", f"last snapshots differ: {dump_path} is at step {snap.timestep}, {path} at "
                         f"step {contact_snap.timestep}; dump both at the same interval", CONTACTS_ALLOWED)
    try:
        contacts = contact_table(contact_snap, keywords=keywords)
    except ValueError as exc:
        raise InputError("--contacts", f"{path}: {exc}", CONTACTS_ALLOWED) from None
    numbers = contacts.select_dtypes("number").to_numpy(dtype=float)
    if not np.all(np.isfinite(numbers)):
        row = int(np.flatnonzero(~np.all(np.isfinite(numbers), axis=1))[0])
        raise InputError("--contacts", f"{path}, entry row {row + 1} holds a value that is not finite",
                         CONTACTS_ALLOWED + ", finite numbers")
    return contacts
