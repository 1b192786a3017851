"""The analysis of an srmgen run folder: its ``metrics.json``.

A finished run folder holds, for each cycle K = 0..N (0 = the prepared
specimen before loading, K = the end of load cycle K), a particle dump, a
pair-contact dump, a wall-contact dump and a mesh dump, plus the deck's
``history.txt`` sampled through the loading. :func:`analyse` turns them
into ``metrics.json``: per cycle, strains (from the platen positions),
porosity (from the dumps, overlaps subtracted, next to the deck's own
value), coordination, fabric, force network (:func:`post.metrics.contact_network`)
and the Love-Weber stress against the wall stresses. The pictures of
``srmgen post`` are drawn from the same pass by :mod:`post.pictures`.

Each dump is read once. Lengths in m, forces in N, stresses in Pa, time in
s (the deck's SI units); strains and porosities are dimensionless,
compression positive.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from post import cyclic, strength
from post.fabric import displacements, index_of
from post.geometry import cap_volume, sphere_volume
from post.macro import at_times, axial_strain, cycle_strains, love_weber_stress, overlap_lenses
from post.metrics import contact_network
from post.readers import contact_table, last_snapshot, read_mesh
from srmgen import runfolder
from srmgen.errors import InputError
from srmgen.runfolder import METRICS_FILE, RunFolder

#: The study's measurement spheres: 9 mm radius in a 50 mm-radius specimen.
STUDY_PROBE_RADIUS_M = 0.009
PROBE_RADIUS_FRACTION = 0.18
#: At most this many consecutive-cycle displacement maps (evenly spread, last included).
STEP_MAPS = 4

_FOLDER_FIELD = "run folder"


# ------------------------------------------------------------------ one cycle
@dataclass(frozen=True)
class CycleState:
    """The dumps of one cycle, read once.

    Attributes
    ----------
    cycle : int
    step : int
        Timestep of the dumps.
    particles : pandas.DataFrame
        ``id type x y z radius vx ... fx ...`` (force includes gravity).
    contacts : pandas.DataFrame
        Pair contacts (:func:`post.readers.contact_table`).
    walls : pandas.DataFrame
        Particle-wall contacts (``wall=True`` table).
    z_bottom_m, z_top_m : float
        Platen planes from the mesh dump.
    period, origin : numpy.ndarray or None
        Box lengths along periodic axes (0 along the others) and the box's
        lower corner of a periodic cell, for minimum-image branch vectors,
        unwrapped displacements and periodic images; None for the cylinder.
    """

    cycle: int
    step: int
    particles: pd.DataFrame
    contacts: pd.DataFrame
    walls: pd.DataFrame
    z_bottom_m: float
    z_top_m: float
    period: np.ndarray | None = None
    origin: np.ndarray | None = None      # the periodic cell's lower corner


def read_cycle(cycle: int, files: dict) -> CycleState:
    """Read the four dumps of a cycle and check they are of one timestep."""
    particles = last_snapshot(files["particles"])
    pairs = last_snapshot(files["contacts"])
    walls = last_snapshot(files["wallcontacts"])
    steps = {files["particles"].name: particles.timestep, files["contacts"].name: pairs.timestep,
             files["wallcontacts"].name: walls.timestep, files["mesh"].name: runfolder.mesh_step(files["mesh"])}
    if len(set(steps.values())) != 1:
        raise InputError(_FOLDER_FIELD, f"the dumps of cycle {cycle} are of different timesteps: {steps}",
                         "dumps of one cycle written at the same step")
    z_bottom, z_top = platen_planes(files["mesh"])
    return CycleState(cycle, particles.timestep, particles.data, contact_table(pairs),
                      contact_table(walls, wall=True), z_bottom, z_top,
                      *((particles.period, particles.bounds[:, 0]) if particles.periodic.any() else (None, None)))


def platen_planes(mesh_path) -> tuple[float, float]:
    """Heights (m) of the bottom and top platens in a ``dump mesh/stl`` of the cell.

    The platens are the horizontal triangles (the lateral panels are
    vertical); the lowest is the bottom platen, the highest the top one.
    """
    mesh = read_mesh(mesh_path)
    corners = mesh.points[mesh.triangles]                          # (m, 3, 3)
    normal = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    horizontal = np.abs(normal[:, 2]) > 0.999 * np.linalg.norm(normal, axis=1)
    if not horizontal.any():
        raise InputError(_FOLDER_FIELD, f"{mesh_path} has no horizontal (platen) triangles",
                         "the cell's mesh dump with both platens")
    z = corners[horizontal, :, 2].mean(axis=1)
    return float(z.min()), float(z.max())


def history_at(history: pd.DataFrame, step: int, columns) -> dict:
    """History columns linearly interpolated in step to ``step`` (clamped at the ends)."""
    steps = history["step"].to_numpy(dtype=float)
    return {name: float(np.interp(step, steps, history[name].to_numpy(dtype=float))) for name in columns}


def solid_volume(state: CycleState, factors: dict[int, float] | None = None) -> tuple[float, float]:
    """Solid volume inside the cell and the overlap volume removed from it (m^3).

    Sum of the sphere volumes, each times its atom type's factor in ``factors``
    (:func:`srmgen.runfolder.volume_factors`; 1 for a type not in it: the spheres of one clump are
    never in contact with each other, so the contact lenses below do not remove
    their overlap), minus the lens of every overlapping pair and the cap of each
    sphere beyond a wall it touches (one cap per particle and wall mesh: a
    particle on the edge between two triangles of one mesh is listed twice).
    """
    ids = state.particles["id"].to_numpy()
    radius = state.particles["radius"].to_numpy(dtype=float)
    types = state.particles["type"].to_numpy()
    factor = pd.Series(types).map(factors or {}).fillna(1.0).to_numpy(dtype=float)
    lenses, _ = (overlap_lenses(state.contacts, ids, radius, state.period) if len(state.contacts)
                 else (np.zeros(0), None))
    deepest = state.walls.groupby(["mesh_id", "particle_id"], sort=False)["delta"].max()
    particle = deepest.index.get_level_values("particle_id").to_numpy()
    caps = cap_volume(radius[index_of(ids, particle)], np.clip(deepest.to_numpy(), 0.0, None))
    overlap = float(lenses.sum() + caps.sum())
    return float((factor * sphere_volume(radius)).sum()) - overlap, overlap


def network_metrics(state: CycleState) -> dict:
    """Coordination, fabric and force network of the pair contacts of one cycle, and its wall contacts.

    The keys of :func:`post.metrics.contact_network`, with ``wall_contacts`` and the mean normal
    force as ``mean_normal_force_n`` (the deck's forces are in N).
    """
    network = contact_network(state.particles, state.contacts, state.period)
    out = {"particles": network.pop("particles"), "contacts": network.pop("contacts"),
           "wall_contacts": len(state.walls)}
    out.update({"mean_normal_force_n" if key == "mean_normal_force" else key: value for key, value in network.items()})
    return out


def stress_metrics(state: CycleState, volume_m3: float, wall: dict) -> dict:
    """Love-Weber stress over the cell (pair + wall contacts) against the wall sensors.

    ``wall`` holds the deck's ``sig_axial_pa`` (top platen force / area) and
    ``sig_lateral_pa`` (panel forces / panel areas) at the dump step. The
    lateral Love-Weber stress is the mean of its xx and yy components.
    """
    sigma = love_weber_stress(state.contacts, volume_m3, state.walls, state.period)
    axial, lateral = float(sigma[2, 2]), float(0.5 * (sigma[0, 0] + sigma[1, 1]))
    return {
        "love_weber_stress_pa": sigma, "love_weber_axial_pa": axial, "love_weber_lateral_pa": lateral,
        "mean_stress_pa": float(np.trace(sigma) / 3), "deviatoric_stress_pa": axial - lateral,
        "wall_axial_stress_pa": wall["sig_axial_pa"], "wall_lateral_stress_pa": wall["sig_lateral_pa"],
        "axial_stress_rel_diff": _relative(axial, wall["sig_axial_pa"]),
        "lateral_stress_rel_diff": _relative(lateral, wall["sig_lateral_pa"]),
    }


def platen_stress(state: CycleState, area_m2: float) -> float:
    """Axial stress (Pa) from the wall-contact dump: the top platen's force on the particles over the area.

    The top platen's contacts are those whose contact point lies in its
    plane (within 1 % of the smallest particle radius; a panel contact
    point is at least one radius below it).
    """
    tolerance = 0.01 * state.particles["radius"].min()
    on_top = np.abs(state.walls["cpz"].to_numpy() - state.z_top_m) <= tolerance
    return float(-state.walls["fz"].to_numpy()[on_top].sum() / area_m2)


def _relative(value: float, reference: float) -> float:
    return (value - reference) / reference if reference else math.nan


def cell_state(state: CycleState, history: pd.DataFrame, factors: dict[int, float] | None = None) -> tuple[dict, dict]:
    """The cell at a dump: geometry and porosity, and the deck's wall stresses.

    Returns
    -------
    (dict, dict)
        Height (platens of the mesh dump), cross-section area (the deck's,
        from the panel positions, interpolated to the dump step), volumes,
        solid volume and porosity (from the dumps, each atom type's spheres
        counted with its ``factors`` as in :func:`solid_volume`, next to the
        deck's value); and the deck's ``sig_axial_pa`` and ``sig_lateral_pa`` at
        the dump step.
    """
    at = history_at(history, state.step, ("area_m2", "volume_m3", "porosity", "sig_axial_pa", "sig_lateral_pa"))
    height = state.z_top_m - state.z_bottom_m
    volume = height * at["area_m2"]
    solid, overlap = solid_volume(state, factors)
    cell = {"z_bottom_m": state.z_bottom_m, "z_top_m": state.z_top_m, "height_m": height,
            "area_m2": at["area_m2"], "volume_m3": volume,
            "volume_history_m3": at["volume_m3"], "solid_volume_m3": solid, "overlap_volume_m3": overlap,
            "porosity": 1.0 - solid / volume, "porosity_history": at["porosity"]}
    return cell, {"sig_axial_pa": at["sig_axial_pa"], "sig_lateral_pa": at["sig_lateral_pa"]}


# ------------------------------------------------------------------ strains
def load_clock(history: pd.DataFrame, steps) -> np.ndarray:
    """Load-clock time (s, 0 at the start of cycle 1) of timesteps, from the history's linear step-time relation."""
    fit = np.polyfit(history["step"].to_numpy(dtype=float), history["time_s"].to_numpy(dtype=float), 1)
    return np.polyval(fit, np.asarray(steps, dtype=float))


def strain_series(history: pd.DataFrame, first: dict, last: dict) -> pd.DataFrame:
    """Axial strain through the loading, relative to the prepared specimen.

    The history neither starts at the cycle-0 dump nor (sampled every few
    hundred steps) reaches the end of the last cycle, so two dump states
    are added: the first, the reference height; the last, if it is past
    the history, which closes the last cycle. Both lie exactly on cycle
    boundaries; they are placed half a step outside, before the first and
    after the last cycle, so that they are never counted as samples of a
    cycle, whatever the rounding of their times.

    Parameters
    ----------
    history : pandas.DataFrame
        ``step time_s z_top_m z_bottom_m sig_axial_pa``.
    first, last : dict
        Dump states: ``step``, ``z_top_m``, ``z_bottom_m`` (mesh) and
        ``sig_axial_pa`` (:func:`platen_stress`).

    Returns
    -------
    pandas.DataFrame
        ``step time_s axial_strain sig_axial_pa``, by step.
    """
    columns = ["step", "time_s", "z_top_m", "z_bottom_m", "sig_axial_pa"]
    half_step = 0.5 * float(np.diff(load_clock(history, [0, 1]))[0])
    ends = [dict(first, time_s=float(load_clock(history, [first["step"]])[0]) - half_step)]
    if last["step"] > history["step"].iloc[-1]:
        ends.append(dict(last, time_s=float(load_clock(history, [last["step"]])[0]) + half_step))
    inside = history[(history["step"] > first["step"]) & (history["step"] != last["step"])]
    merged = pd.concat([pd.DataFrame(ends)[columns], inside[columns]]).sort_values("step")
    return pd.DataFrame({"step": merged["step"].to_numpy(), "time_s": merged["time_s"].to_numpy(),
                         "axial_strain": axial_strain(merged["z_top_m"], merged["z_bottom_m"]),
                         "sig_axial_pa": merged["sig_axial_pa"].to_numpy()})


def load_cycles(series: pd.DataFrame, frequency_hz: float, cycles: int) -> pd.DataFrame:
    """Plastic (at the cycle's end) and resilient axial strain of the cycles 1..``cycles`` recorded."""
    if len(series) < 2:
        return pd.DataFrame(columns=["N", "plastic_strain", "resilient_strain", "stress_min", "stress_max"])
    table = cycle_strains(series["time_s"], series["axial_strain"], series["sig_axial_pa"], frequency_hz)
    return table[table["N"] <= cycles]


# ------------------------------------------------------------------ all cycles
@dataclass
class Analysis:
    """What one pass over the dumps yields: the metrics and the states kept for pictures."""

    metrics: dict
    series: pd.DataFrame | None
    first: CycleState | None
    last: CycleState | None
    step_displacements: dict      # cycle K -> displacements from K-1 to K (selected K)


def step_map_cycles(cycles) -> set[int]:
    """Dumped cycles K whose displacement from cycle K - 1 (dumped too) is drawn: at most STEP_MAPS,
    spread evenly, the last such one included."""
    dumped = sorted(set(cycles))
    pairs = [k for k in dumped if k >= 1 and k - 1 in set(dumped)]
    if not pairs or dumped[-1] < 2:
        return set()
    picks = np.unique(np.linspace(0, len(pairs) - 1, min(len(pairs), STEP_MAPS)).round().astype(int))
    return {pairs[i] for i in picks}


def analyse(run: RunFolder) -> Analysis:
    """Per-cycle metrics of every cycle the history holds; the dumps' micro metrics at their cycles.

    A long run dumps only at its snapshot cycles (``[output] snapshot_cycles``)
    but samples its history through every cycle, so there is a row per
    cycle 0..C: the history's quantities (strains, resilient modulus,
    damping ratio, the deck's porosity) in every row, the dumps' (porosity
    with overlaps removed, coordination, fabric, Love-Weber stress) in
    the rows of the snapshot cycles (``snapshot`` true).
    """
    cycles = sorted(run.dumps)
    snapshots, states, first, previous, step_maps = {}, [], None, None, {}
    wanted = step_map_cycles(cycles)
    factors = runfolder.volume_factors(run.manifest.get("atom_types", []))
    # Strains, volumes and wall stresses need the history (two samples at least for the load clock).
    usable_history = run.history is not None and len(run.history) >= 2
    state = None
    for k in cycles:
        state = read_cycle(k, run.dumps[k])
        row = {"cycle": k, "snapshot": True, "step": state.step, **network_metrics(state)}
        if usable_history:
            cell, wall = cell_state(state, run.history, factors)
            row.update(cell)
            row.update(stress_metrics(state, cell["volume_m3"], wall))
            row["platen_axial_stress_pa"] = platen_stress(state, cell["area_m2"])
            states.append({"step": state.step, "z_top_m": state.z_top_m, "z_bottom_m": state.z_bottom_m,
                           "sig_axial_pa": row["platen_axial_stress_pa"]})
        if k in wanted:
            step_maps[k] = displacements(previous.particles, state.particles, state.period)
        first = state if first is None else first
        previous = state
        snapshots[k] = row
    series = strain_series(run.history, states[0], states[-1]) if states else None
    # A monotonic compression's stages are no load cycles: no loops, no accumulation, rows at its dumps.
    monotonic = run.spec.loading.monotonic
    loops = None
    if series is not None and 0 in snapshots and not monotonic:
        loops = history_cycles(run.history, run.spec.loading.frequency_hz, reference(snapshots[0]),
                               last_cycle=run.spec.cycles)
    between = [] if loops is None else [int(n) for n in loops["N"] if int(n) not in snapshots]
    rows = [snapshots[k] if k in snapshots else {"cycle": k, "snapshot": False}
            for k in sorted(set(snapshots) | set(between))]
    _add_strains(rows, series, run.history, run.spec.loading.frequency_hz)
    metrics = {"run": _run_facts(run, cycles, rows), "cycles": rows, "final": _final(rows)}
    if monotonic:
        if usable_history:
            metrics["strength"] = strength.from_history(run.history).to_dict()
    else:
        _add_cyclic(rows, loops)
        metrics["accumulation"] = accumulation_class(rows)
    return Analysis(metrics, series, first, state, step_maps)


def reference(row0: dict) -> dict:
    """The prepared specimen (the cycle-0 dump's row) as the reference of the history's strains.

    The same state the plastic strain is measured from (the cycle-0 platens), so
    every per-cycle strain of metrics.json has one origin.
    """
    return {"height_m": row0["height_m"], "area_m2": row0["area_m2"], "volume_m3": row0["volume_m3"]}


def history_cycles(history: pd.DataFrame, frequency_hz: float, ref: dict, last_cycle: int) -> pd.DataFrame:
    """:func:`post.cyclic.cycle_table` of the history from ``ref``, cycles 1..``last_cycle``."""
    table = cyclic.cycle_table(history, frequency_hz, reference=ref)
    return table[table["N"] <= last_cycle]


#: Per-cycle columns of :func:`post.cyclic.cycle_table` carried into every row of metrics.json.
CYCLIC_KEYS = ("resilient_modulus_mpa", "damping_ratio", "dissipated_energy_j_m3", "stored_energy_j_m3",
               "deviator_min_kpa", "deviator_max_kpa", "volumetric_strain", "lateral_strain")


def _add_strains(rows: list[dict], series: pd.DataFrame | None, history: pd.DataFrame, frequency_hz: float) -> None:
    """Load time, axial, plastic and resilient strain per cycle row (in place).

    A snapshot row has its dump's time and platen strain; a row between
    snapshots the cycle's end ``K / f`` and the history's strain there.
    """
    if series is None or not rows or "height_m" not in rows[0]:
        return
    table = load_cycles(series, frequency_hz, rows[-1]["cycle"]).set_index("N")
    height0 = rows[0]["height_m"]
    for row in rows:
        k = row["cycle"]
        if row["snapshot"]:
            row["time_s"] = float(load_clock(history, [row["step"]])[0])
            row["axial_strain"] = (height0 - row["height_m"]) / height0
            # replaced by the history's (_add_cyclic) where the history has the cycle
            row["volumetric_strain"] = (rows[0]["volume_m3"] - row["volume_m3"]) / rows[0]["volume_m3"]
        else:
            row["time_s"] = k / frequency_hz
            row["axial_strain"] = float(at_times([row["time_s"]], series["time_s"], series["axial_strain"])[0])
        row["plastic_axial_strain"] = 0.0 if k == 0 else _get(table, k, "plastic_strain")
        row["resilient_axial_strain"] = None if k == 0 else _get(table, k, "resilient_strain")
        row["axial_stress_min_pa"] = None if k == 0 else _get(table, k, "stress_min")
        row["axial_stress_max_pa"] = None if k == 0 else _get(table, k, "stress_max")


def _add_cyclic(rows: list[dict], loops: pd.DataFrame | None) -> None:
    """The loop quantities of every cycle from the history (in place); cycle 0 has none, its strains 0.

    The volumetric strain comes from the history in every row, snapshot or not: one source for
    the whole series (the dumps' platen heights, 6 significant digits, would put steps of about
    1e-5 into it at the snapshot cycles).
    """
    if loops is None:
        return
    by_cycle = loops.set_index("N")
    for row in rows:
        k = row["cycle"]
        if k == 0:
            row.update({key: None for key in CYCLIC_KEYS})
            row["volumetric_strain"] = row["lateral_strain"] = 0.0
            continue
        for key in CYCLIC_KEYS:
            row[key] = float(by_cycle.at[k, key]) if k in by_cycle.index else None
        if not row["snapshot"] and k in by_cycle.index:
            row["porosity_history"] = float(by_cycle.at[k, "porosity"])


def accumulation_class(rows: list[dict], first_cycle: float | None = None) -> dict:
    """The response class of the plastic axial strain (:func:`post.accumulation.classify`), or why none.

    Returns
    -------
    dict
        ``quantity``, ``first_cycle`` and ``shakedown`` (the class as JSON, or
        None with ``reason`` when the run has too few cycles for one).
    """
    from post import accumulation          # post.accumulation imports this module (to_json)

    first = accumulation.DEFAULT_FIRST_CYCLE if first_cycle is None else first_cycle
    points = [(r["cycle"], r["plastic_axial_strain"]) for r in rows
              if r["cycle"] >= 1 and r.get("plastic_axial_strain") is not None]
    out = {"quantity": "plastic_axial_strain", "first_cycle": first, "shakedown": None}
    try:
        n, eps = (np.array(v, dtype=float) for v in zip(*points)) if points else (np.zeros(0), np.zeros(0))
        out["shakedown"] = accumulation.classify([(n, eps)], first).to_json()
    except InputError as exc:
        out["reason"] = f"{exc.problem} ({exc.allowed})"
    return out


def _get(table: pd.DataFrame, k: int, column: str) -> float | None:
    return float(table.at[k, column]) if k in table.index else None


def _run_facts(run: RunFolder, cycles: list[int], rows: list[dict]) -> dict:
    load, radius = run.spec.loading, run.specimen_radius_m
    return {
        "name": run.name, "status": run.status.get("status"),
        "reason": run.status.get("reason") or run.summary.get("failure", ""),
        "cycles_planned": run.spec.cycles, "cycles_processed": cycles[-1] if cycles else None,
        "snapshot_cycles": cycles, "cycles_in_history": max((r["cycle"] for r in rows), default=None),
        "frequency_hz": load.frequency_hz, "sigma3_pa": 1e3 * load.sigma3_kpa,
        "sigma1_min_pa": 1e3 * load.sigma1_min_kpa, "sigma1_max_pa": 1e3 * load.sigma1_max_kpa,
        "specimen_radius_m": radius, "probe_radius_m": probe_radius(radius),
    }


def _final(rows: list[dict]) -> dict:
    """The last cycle's row over the last snapshot's micro metrics, plus the changes of porosity and
    coordination since cycle 0 (``snapshot_cycle``: the cycle those are of)."""
    if not rows:
        return {}
    snapshots = [r for r in rows if r.get("snapshot")]
    last_snapshot = snapshots[-1] if snapshots else {}
    final = {**last_snapshot, **rows[-1], "snapshot_cycle": last_snapshot.get("cycle")}
    for key in ("porosity", "coordination_number", "vertical_force_share"):
        if snapshots and last_snapshot.get(key) is not None and snapshots[0].get(key) is not None:
            final[key] = last_snapshot[key]
            final[f"{key}_change"] = last_snapshot[key] - snapshots[0][key]
    return final


def probe_radius(specimen_radius_m: float) -> float:
    """Measurement-sphere radius (m): the study's 9 mm, scaled down for a small specimen.

    The study used 9 mm spheres in a 50 mm-radius specimen (0.18 R); a
    smaller specimen gets ``min(9 mm, 0.18 R)`` so the section still holds
    several spheres across.
    """
    return min(STUDY_PROBE_RADIUS_M, PROBE_RADIUS_FRACTION * specimen_radius_m)


def compute(run_dir) -> dict:
    """Per-cycle metrics of a finished run folder (see the module docstring and docs/report.md)."""
    return to_json(analyse(RunFolder.open(run_dir)).metrics)


def write_metrics(run_dir) -> Path:
    """Compute the metrics and write ``metrics.json`` atomically; returns its path."""
    path = Path(run_dir) / METRICS_FILE
    runfolder.write_json_atomic(path, compute(run_dir))
    return path


def to_json(value):
    """Plain JSON types: arrays to lists, numpy scalars to Python, NaN/inf to None (strict JSON has no NaN)."""
    if isinstance(value, dict):
        return {str(k): to_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [to_json(v) for v in (value.tolist() if isinstance(value, np.ndarray) else value)]
    if isinstance(value, (np.integer, np.bool_)):
        return value.item()
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    return value
