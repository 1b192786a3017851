"""The metrics of one snapshot: its contact network (:func:`contact_network`, also each cycle row of
``metrics.json``) and the one-call summary of the last snapshot of any LIGGGHTS dump (``srmgen metrics``)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from post.fabric import (contact_normals, coordination_number, find_contacts, force_weighted_fabric,
                         mechanical_coordination, normal_force_magnitude, principal, satake_fabric,
                         strong_weak_split, vertical_force_share)
from post.macro import box_porosity, cylinder_porosity
from post.readers import Snapshot, contact_table, last_snapshot
from srmgen import runfolder
from srmgen.errors import InputError, plain

REQUIRED_COLUMNS = ("id", "x", "y", "z", "radius")
DUMP_ALLOWED = "a LIGGGHTS dump custom file with id x y z radius, at least one atom"
CONTACTS_ALLOWED = "a LIGGGHTS dump local of compute pair/gran/local at the particle dump's last step"
BOX_ALLOWED = "six finite numbers XLO XHI YLO YHI ZLO ZHI with each LO < HI"
CYLINDER_ALLOWED = "five finite numbers XC YC RADIUS ZLO ZHI with RADIUS > 0 and ZLO < ZHI"


def _json_safe(value):
    """Arrays become lists; NaN (no contacts, no load-bearing network) becomes None, as strict JSON has no NaN."""
    if isinstance(value, np.ndarray):
        return _json_safe(value.tolist())
    if isinstance(value, list):
        return [_json_safe(v) for v in value]
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value


#: The keys of :func:`contact_network` a snapshot without contacts (fabric) or without contact forces
#: (the force network) leaves undefined.
_UNDEFINED = {"fabric": np.full((3, 3), np.nan), "fabric_eigenvalues": np.full(3, np.nan), "fabric_anisotropy": np.nan,
              "force_fabric": None, "force_fabric_eigenvalues": None, "vertical_force_share": None,
              "mean_normal_force": None, "strong_contact_share": None, "strong_force_share": None}


def contact_network(particles: pd.DataFrame, contacts: pd.DataFrame, period: np.ndarray | None = None) -> dict:
    """Coordination, fabric and force network of the pair contacts of one snapshot.

    The one computation of these quantities: ``srmgen metrics``
    (:func:`snapshot_metrics`) and every cycle row of ``metrics.json``
    (:func:`post.rundir.network_metrics`) take their keys from here.

    Parameters
    ----------
    particles : pandas.DataFrame
        Atoms of the snapshot, with ``id``.
    contacts : pandas.DataFrame
        Pair contacts (:func:`post.readers.contact_table`, or
        :func:`post.fabric.find_contacts` without forces); the force
        network needs ``fx fy fz``.
    period : numpy.ndarray, optional
        Box lengths along periodic axes (0 along the others), for
        minimum-image contact normals.

    Returns
    -------
    dict
        ``particles``, ``contacts`` (counts), ``coordination_number``
        (``2 Nc / Np``), ``mechanical_coordination_number`` and
        ``rattlers`` (:func:`post.fabric.mechanical_coordination`); with
        contacts, ``fabric`` (3x3 Satake fabric, trace 1),
        ``fabric_eigenvalues`` (descending) and ``fabric_anisotropy``
        (largest minus smallest eigenvalue); with contact forces as well,
        ``force_fabric`` and ``force_fabric_eigenvalues`` (normal-force
        weighted), ``vertical_force_share`` (zz of the force-weighted
        fabric, 1/3 isotropic), ``mean_normal_force`` (in the contact
        table's force unit: N for srmgen's decks), ``strong_contact_share``
        and ``strong_force_share`` (contacts above the mean normal force).
        Tensors as numpy arrays.

    Raises
    ------
    ValueError
        A contact names a particle that ``particles`` does not hold.
    """
    z_mech, rattlers = mechanical_coordination(particles["id"], contacts["id1"], contacts["id2"])
    out = {"particles": len(particles), "contacts": len(contacts),
           "coordination_number": coordination_number(len(contacts), len(particles)),
           "mechanical_coordination_number": z_mech, "rattlers": rattlers}
    if not len(contacts):
        return out
    normals = contact_normals(contacts, period)
    fabric = satake_fabric(normals)
    eigen = principal(fabric)[0]
    out.update({"fabric": fabric, "fabric_eigenvalues": eigen, "fabric_anisotropy": float(eigen[0] - eigen[-1])})
    if not {"fx", "fy", "fz"} <= set(contacts.columns):
        return out
    force = normal_force_magnitude(contacts, period)
    weighted = force_weighted_fabric(normals, force)
    split = strong_weak_split(normals, force)
    out.update({
        "force_fabric": weighted, "force_fabric_eigenvalues": principal(weighted)[0],
        "vertical_force_share": vertical_force_share(normals, force),
        "mean_normal_force": split["mean_force"],
        "strong_contact_share": split["strong"]["contact_share"],
        "strong_force_share": split["strong"]["force_share"],
    })
    return out


def snapshot_metrics(dump_path: str | Path, contacts_path: str | Path | None = None,
                     box=None, contact_keywords=None, cylinder=None) -> dict:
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
        units.
    contact_keywords : sequence of str, optional
        Keywords of the pair/gran/local compute if the column count does
        not identify them (see :func:`post.readers.contact_table`).
    cylinder : sequence of 5 floats, optional
        ``(xc, yc, radius, zlo, zhi)``: a vertical cylinder for the porosity
        instead of a box. Without ``box`` and ``cylinder`` the cell is the
        run's (:func:`run_cell`) when the dump is in an srmgen run folder's
        ``dumps/``, else the dump's box bounds.

    Returns
    -------
    dict
        JSON-serialisable (undefined values are None, not NaN): ``timestep``, ``particles``, ``contacts``,
        ``porosity``, the cell it is of (``box``, six bounds, or ``cylinder``, five numbers, the other
        None; ``cell_source``: "--box", "--cylinder", "run folder" or "dump box"), ``coordination_number``,
        ``mechanical_coordination_number``, ``rattlers``, ``fabric`` (3x3
        Satake fabric), ``fabric_eigenvalues`` (descending),
        ``fabric_anisotropy`` (largest minus smallest eigenvalue),
        ``contact_source`` ("dump" or "geometry"), and, only with a contact
        dump (None otherwise): ``force_fabric``, ``force_fabric_eigenvalues``, ``vertical_force_share``
        (zz of the force-weighted fabric, 1/3 isotropic, see
        :func:`post.fabric.vertical_force_share`), ``mean_normal_force``,
        ``strong_contact_share``, ``strong_force_share``.
    """
    snap = _read("--dump", dump_path, DUMP_ALLOWED)
    particles = _checked_particles(snap, dump_path)
    period = snap.period
    if box is not None and cylinder is not None:
        raise InputError("--cylinder", "cannot be combined with --box", "either --box or --cylinder")
    if box is not None:
        cell, cell_source = {"box": _checked_box(box)}, "--box"
    elif cylinder is not None:
        cell, cell_source = {"cylinder": _checked_cylinder(cylinder)}, "--cylinder"
    else:
        cell = run_cell(dump_path, snap)
        cell_source = "run folder" if cell is not None else "dump box"
        cell = cell or {"box": _checked_bounds(snap, dump_path)}
    if contacts_path is not None:
        contacts = _contacts(contacts_path, snap, contact_keywords, dump_path)
        source = "dump"
    else:
        contacts = find_contacts(particles, period=period, origin=snap.bounds[:, 0])
        source = "geometry"
    try:
        network = contact_network(particles, contacts, period)
    except ValueError as exc:          # a contact between particles the dump does not hold
        raise InputError("--contacts", f"{contacts_path}: {exc}", CONTACTS_ALLOWED) from None
    out = {
        "timestep": snap.timestep,
        "particles": network["particles"],
        "contacts": network["contacts"],
        "contact_source": source,
        "box": cell["box"].ravel() if "box" in cell else None,
        "cylinder": cell["cylinder"] if "cylinder" in cell else None,
        "cell_source": cell_source,
        "porosity": float(box_porosity(particles, cell["box"], contacts, period, snap.bounds[:, 0]) if "box" in cell
                          else cylinder_porosity(particles, *_cylinder_args(cell["cylinder"]), contacts, period,
                                                 snap.bounds[:, 0])),
        **network,
    }
    # every key in every answer: what the snapshot cannot define (no contacts, no forces) is None
    out.update({key: value for key, value in _UNDEFINED.items() if key not in out})
    return {key: _json_safe(value) for key, value in out.items()}


def run_cell(dump_path, snap: Snapshot) -> dict | None:
    """The cell of the srmgen run a dump belongs to, at the dump's step; None if it is in no run folder.

    A dump's box is LIGGGHTS' domain, which holds the cell with room to spare (a porosity
    of 0.96 for a specimen at 0.40); the cell is in the run's ``history.txt``: the platens
    ``z_bottom_m``, ``z_top_m`` and the cross-section ``area_m2``, interpolated to the step.
    The cylinder's axis is the domain's z axis (x = y = 0, srmgen.walls); a laterally
    periodic cell spans the dump's periodic box in x and y.

    Returns
    -------
    dict or None
        ``{"cylinder": array([xc, yc, radius, zlo, zhi])}`` or ``{"box": array of shape (3, 2)}``.
    """
    dumps = Path(dump_path).resolve().parent
    folder = dumps.parent
    history_path = folder / runfolder.HISTORY_FILE
    if dumps.name != runfolder.DUMPS_DIR or not (folder / runfolder.MANIFEST_FILE).is_file() \
            or not history_path.is_file():
        return None
    allowed = "a run folder's history.txt with step z_bottom_m z_top_m area_m2 rows"
    try:
        history = runfolder.read_history(history_path)
        steps = history["step"].to_numpy(dtype=float)
        at = {name: float(np.interp(snap.timestep, steps, history[name].to_numpy(dtype=float)))
              for name in ("z_bottom_m", "z_top_m", "area_m2")}
    except (OSError, ValueError, KeyError) as exc:
        raise InputError("run folder", f"{history_path}: {exc}", allowed) from None
    if not (np.isfinite(list(at.values())).all() and at["z_bottom_m"] < at["z_top_m"] and at["area_m2"] > 0):
        raise InputError("run folder", f"{history_path} at step {snap.timestep}: {at}", allowed)
    if snap.periodic.any():
        bounds = snap.bounds.copy()
        bounds[2] = at["z_bottom_m"], at["z_top_m"]
        return {"box": bounds}
    radius = float(np.sqrt(at["area_m2"] / np.pi))
    return {"cylinder": np.array([0.0, 0.0, radius, at["z_bottom_m"], at["z_top_m"]])}


def _cylinder_args(c: np.ndarray) -> tuple:
    """``(xc, yc, radius, zlo, zhi)`` as :func:`post.macro.cylinder_porosity` takes them."""
    return (c[0], c[1]), c[2], c[3], c[4]


def _checked_cylinder(cylinder) -> np.ndarray:
    """``--cylinder`` as five finite numbers, a positive radius and ZLO below ZHI."""
    values = np.asarray(cylinder, dtype=float).ravel()
    if values.size != 5 or not np.all(np.isfinite(values)):
        raise InputError("--cylinder", f"{' '.join(plain(v) for v in values)}", CYLINDER_ALLOWED)
    if not values[2] > 0:
        raise InputError("--cylinder", f"RADIUS {plain(values[2])} is not above 0", CYLINDER_ALLOWED)
    if not values[3] < values[4]:
        raise InputError("--cylinder", f"ZLO {plain(values[3])} is not below ZHI {plain(values[4])}",
                         CYLINDER_ALLOWED)
    return values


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
