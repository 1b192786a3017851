"""Post-processing of an srmgen run folder (``srmgen post DIR``).

A finished run folder holds, for each cycle K = 0..N (0 = the prepared
specimen before loading, K = the end of load cycle K), a particle dump, a
pair-contact dump, a wall-contact dump and a mesh dump, plus the deck's
``history.txt`` sampled through the loading. This module turns them into

* ``metrics.json``: per cycle, strains (from the platen positions),
  porosity (from the dumps, overlaps subtracted, next to the deck's own
  value), coordination, fabric, force network and the Love-Weber stress
  against the wall stresses;
* pictures in ``report/`` (PNG) and ParaView files in ``report/vtk/``,
  listed with captions in ``report/figures.json`` for :mod:`post.report`.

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

from post import cyclic, plots, strength, vtk
from post.plots import plt
from post.fabric import (contact_normals, coordination_number, displacements, force_weighted_fabric,
                         index_of, mechanical_coordination, normal_force_magnitude, orientation_rose, principal,
                         satake_fabric, strong_weak_split, vertical_force_share)
from post.geometry import cap_volume, sphere_volume
from post.macro import (axial_strain, cycle_strains, local_porosity, love_weber_stress, overlap_lenses,
                        section_grid, volumetric_strain)
from post.readers import contact_table, last_snapshot, read_mesh
from srmgen import runfolder
from srmgen.errors import InputError
from srmgen.runfolder import FIGURES_FILE, METRICS_FILE, REPORT_DIR, RunFolder

VTK_DIR = "vtk"

#: The study's measurement spheres: 9 mm radius in a 50 mm-radius specimen.
STUDY_PROBE_RADIUS_M = 0.009
PROBE_RADIUS_FRACTION = 0.18
#: At most this many consecutive-cycle displacement maps (evenly spread, last included).
STEP_MAPS = 4
ROSE_BINS = 36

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


def solid_volume(state: CycleState) -> tuple[float, float]:
    """Solid volume inside the cell and the overlap volume removed from it (m^3).

    Sum of the sphere volumes, minus the lens of every overlapping pair and
    the cap of each sphere beyond a wall it touches (one cap per particle
    and wall mesh: a particle on the edge between two triangles of one
    mesh is listed twice).
    """
    ids = state.particles["id"].to_numpy()
    radius = state.particles["radius"].to_numpy(dtype=float)
    lenses, _ = (overlap_lenses(state.contacts, ids, radius, state.period) if len(state.contacts)
                 else (np.zeros(0), None))
    deepest = state.walls.groupby(["mesh_id", "particle_id"], sort=False)["delta"].max()
    particle = deepest.index.get_level_values("particle_id").to_numpy()
    caps = cap_volume(radius[index_of(ids, particle)], np.clip(deepest.to_numpy(), 0.0, None))
    overlap = float(lenses.sum() + caps.sum())
    return float(sphere_volume(radius).sum()) - overlap, overlap


def network_metrics(state: CycleState) -> dict:
    """Coordination, fabric and force network of the pair contacts of one cycle."""
    particles, contacts = state.particles, state.contacts
    z_mech, rattlers = mechanical_coordination(particles["id"], contacts["id1"], contacts["id2"])
    out = {"particles": len(particles), "contacts": len(contacts), "wall_contacts": len(state.walls),
           "coordination_number": coordination_number(len(contacts), len(particles)),
           "mechanical_coordination_number": z_mech, "rattlers": rattlers}
    if not len(contacts):
        return out
    normals = contact_normals(contacts, state.period)
    force = normal_force_magnitude(contacts, state.period)
    fabric, weighted = satake_fabric(normals), force_weighted_fabric(normals, force)
    eigen, weighted_eigen = principal(fabric)[0], principal(weighted)[0]
    split = strong_weak_split(normals, force)
    out.update({
        "fabric": fabric, "fabric_eigenvalues": eigen, "fabric_anisotropy": float(eigen[0] - eigen[-1]),
        "force_fabric": weighted, "force_fabric_eigenvalues": weighted_eigen,
        "vertical_force_share": vertical_force_share(normals, force),
        "mean_normal_force_n": split["mean_force"],
        "strong_contact_share": split["strong"]["contact_share"],
        "strong_force_share": split["strong"]["force_share"],
    })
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


def cell_state(state: CycleState, history: pd.DataFrame) -> tuple[dict, dict]:
    """The cell at a dump: geometry and porosity, and the deck's wall stresses.

    Returns
    -------
    (dict, dict)
        Height (platens of the mesh dump), cross-section area (the deck's,
        from the panel positions, interpolated to the dump step), volumes,
        solid volume and porosity (from the dumps, next to the deck's
        value); and the deck's ``sig_axial_pa`` and ``sig_lateral_pa`` at
        the dump step.
    """
    at = history_at(history, state.step, ("area_m2", "volume_m3", "porosity", "sig_axial_pa", "sig_lateral_pa"))
    height = state.z_top_m - state.z_bottom_m
    volume = height * at["area_m2"]
    solid, overlap = solid_volume(state)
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
    """Plastic (at the stress minimum) and resilient axial strain of the cycles 1..``cycles`` recorded."""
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
    # Strains, volumes and wall stresses need the history (two samples at least for the load clock).
    usable_history = run.history is not None and len(run.history) >= 2
    state = None
    for k in cycles:
        state = read_cycle(k, run.dumps[k])
        row = {"cycle": k, "snapshot": True, "step": state.step, **network_metrics(state)}
        if usable_history:
            cell, wall = cell_state(state, run.history)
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
            row["axial_strain"] = float(cyclic.at_times([row["time_s"]], series["time_s"], series["axial_strain"])[0])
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


# ------------------------------------------------------------------ pictures
def post_process(run_dir) -> dict:
    """``srmgen post``: metrics.json, the pictures and the ParaView files of a run folder.

    Returns
    -------
    dict
        ``metrics`` (as written to metrics.json), ``metrics_path``,
        ``figures`` and ``vtk`` (lists of ``{"file", "title", "caption"}``
        relative to ``report/``), also written to ``report/figures.json``.
    """
    run = RunFolder.open(run_dir)
    analysis = analyse(run)
    metrics = to_json(analysis.metrics)
    metrics_path = run.path / METRICS_FILE
    # staged: a full disk half way through the pictures leaves the old report/ as it was
    with runfolder.replacing_dir(run.path / REPORT_DIR) as out_dir:
        figures = pictures(run, analysis, out_dir)
        files = vtk_files(analysis, out_dir / VTK_DIR)
        listing = {"figures": figures, "vtk": files}
        runfolder.write_json_atomic(out_dir / FIGURES_FILE, listing)
        runfolder.write_json_atomic(metrics_path, metrics)
    return {"metrics": metrics, "metrics_path": metrics_path, **listing}


def _entry(path: Path, root: Path, title: str, caption: str) -> dict:
    return {"file": path.relative_to(root).as_posix(), "title": title, "caption": caption}


def pictures(run: RunFolder, analysis: Analysis, out_dir: Path) -> list[dict]:
    """Every PNG of the report that the run's data allow; list of ``{"file", "title", "caption"}``."""
    rows, first, last = analysis.metrics["cycles"], analysis.first, analysis.last
    name = analysis.metrics["run"]["name"]
    figures = []
    if analysis.series is not None:
        figures.append(_entry(stress_history(run.history, analysis.series, rows, out_dir / "stress_history.png",
                                             f"{name}: wall stresses and axial strain"),
                              out_dir, "Stress and strain history",
                              "Axial stress on the top platen and mean lateral stress on the panels (the deck's "
                              "wall sensors, history.txt) with their targets, and the axial strain from the platen "
                              "positions; dots mark the plastic strain at each cycle's stress minimum."))
        if len(rows) > 1:
            path = strain_per_cycle(rows, out_dir / "plastic_strain.png", name)
            figures.append(_entry(path, out_dir, "Plastic and resilient strain per cycle",
                                  "Cumulative plastic axial strain (the axial strain at each cycle's axial-stress "
                                  "minimum, relative to the prepared specimen, from the platen positions) and "
                                  "resilient strain (maximum minus minimum axial strain within the cycle) against "
                                  "the number of load cycles N; negative plastic strain is a net extension."))
    if analysis.series is not None and any(r.get("resilient_modulus_mpa") is not None for r in rows):
        figures += cyclic_figures(run, analysis.metrics, out_dir)
    if first is not None and "height_m" in rows[0]:
        areas = {r["cycle"]: r["area_m2"] for r in rows if r.get("snapshot")}
        figures += porosity_maps(run, first, last, areas, out_dir)
    if first is not None and last is not None and last.cycle > first.cycle:
        figures += displacement_maps(first, last, analysis.step_displacements, out_dir)
        figures += contact_roses(first, last, out_dir)
    return figures


def porosity_maps(run: RunFolder, first: CycleState, last: CycleState, areas_m2: dict,
                  out_dir: Path) -> list[dict]:
    """Local porosity in measurement spheres on the vertical xz section through the axis, first and last cycle.

    The spheres fill the section of the cell's equivalent cylinder (radius
    from the deck's cross-section area at that cycle), inset by their radius.
    """
    radius = probe_radius(run.specimen_radius_m)
    maps = []
    for state in (first, last) if last.cycle != first.cycle else (first,):
        # the equivalent cylinder's radius; a periodic cell's square half side
        cell_r = math.sqrt(areas_m2[state.cycle] / math.pi) if state.period is None else 0.5 * state.period[0]
        bounds = (-cell_r, cell_r, -cell_r, cell_r, state.z_bottom_m, state.z_top_m)
        centres, (h, v) = section_grid(bounds, probe_radius=radius, plane="xz", offset=0.0)
        maps.append((state, h, v, local_porosity(state.particles, centres, radius, state.contacts, state.period,
                                                    state.origin)))
    low = min(float(np.nanmin(m[3])) for m in maps)
    high = max(float(np.nanmax(m[3])) for m in maps)
    scaled = (f"the study's 9 mm scaled to {PROBE_RADIUS_FRACTION:g} of the {1e3 * run.specimen_radius_m:g} mm "
              "specimen radius" if radius < STUDY_PROBE_RADIUS_M else "as in the study")
    out = []
    for state, h, v, porosity in maps:
        path = plots.porosity_map(h, v, porosity, out_dir / f"porosity_c{state.cycle}.png", probe_radius_m=radius,
                                  title=f"Porosity, section y = 0, N = {state.cycle}", vmin=low, vmax=high)
        out.append(_entry(path, out_dir, f"Porosity map, N = {state.cycle}",
                          f"Porosity in {len(porosity)} measurement spheres of radius {1e3 * radius:.2g} mm "
                          f"({scaled}) centred on the vertical xz section through the axis, at the end of cycle "
                          f"{state.cycle}; mean {np.mean(porosity):.3f}, range {porosity.min():.3f} to "
                          f"{porosity.max():.3f}. Same colour scale on every map."))
    return out


def _with_radius(moved: pd.DataFrame, particles: pd.DataFrame) -> pd.DataFrame:
    return moved.merge(particles[["id", "radius"]], on="id")


def displacement_maps(first: CycleState, last: CycleState, steps: dict, out_dir: Path) -> list[dict]:
    """Displacement maps on the xz section: cycle 0 to the last cycle, then selected single cycles."""
    out = []
    total = _with_radius(displacements(first.particles, last.particles, last.period), last.particles)
    path = plots.displacement_map(total, out_dir / f"displacement_c{first.cycle}_c{last.cycle}.png", plane="xz",
                                  offset_m=0.0, title=f"Displacement, N = {first.cycle} to {last.cycle}")
    out.append(_entry(path, out_dir, f"Displacement, cycles {first.cycle} to {last.cycle}",
                      _displacement_caption(total, first.cycle, last.cycle)))
    for k, moved in sorted(steps.items()):
        moved = _with_radius(moved, last.particles)
        path = plots.displacement_map(moved, out_dir / f"displacement_c{k - 1}_c{k}.png", plane="xz", offset_m=0.0,
                                      title=f"Displacement during cycle {k}")
        out.append(_entry(path, out_dir, f"Displacement during cycle {k}", _displacement_caption(moved, k - 1, k)))
    return out


def _displacement_caption(moved: pd.DataFrame, k0: int, k1: int) -> str:
    mm = 1e3 * moved["displacement"].to_numpy()
    return (f"Particles whose centres lie within one mean diameter of the xz section through the axis, coloured by "
            f"the magnitude of their displacement from the end of cycle {k0} to the end of cycle {k1} (colour "
            f"scale capped at the 99th percentile); arrows show the in-plane direction. Over all particles: "
            f"median {np.median(mm):.3g} mm, max {mm.max():.3g} mm.")


def contact_roses(first: CycleState, last: CycleState, out_dir: Path) -> list[dict]:
    """Mean normal contact force per orientation sector in the xz plane, first and last cycle."""
    out = []
    for state in (first, last):
        if not len(state.contacts):
            continue
        normals = contact_normals(state.contacts, state.period)
        force = normal_force_magnitude(state.contacts, state.period)
        edges, mean = orientation_rose(normals, "xz", ROSE_BINS, weights=force, statistic="mean")
        path = plots.contact_rose(edges, mean, out_dir / f"rose_c{state.cycle}.png",
                                  title=f"Mean normal contact force, N = {state.cycle}")
        out.append(_entry(path, out_dir, f"Contact-force rose, N = {state.cycle}",
                          f"Mean normal force of the {len(force)} particle-particle contacts whose normals, "
                          f"projected on the xz plane, fall in each of {ROSE_BINS} sectors (n and -n both "
                          f"counted), at the end of cycle {state.cycle}; vertical share of the normal force "
                          f"{vertical_force_share(normals, force):.3f} (1/3 isotropic)."))
    return out


def loop_cycles(last: int) -> list[int]:
    """The cycles whose q-eps_a loop is drawn: the first, one in the middle (on a log scale) and the last."""
    return sorted({1, max(1, round(math.sqrt(last))), last})


def cyclic_figures(run: RunFolder, metrics: dict, out_dir: Path) -> list[dict]:
    """The q-eps_a loops, M_r and D per cycle, and the plastic strain against log N with its class."""
    rows, name = metrics["cycles"], metrics["run"]["name"]
    frequency = run.spec.loading.frequency_hz
    with_loops = [r["cycle"] for r in rows if r.get("resilient_modulus_mpa") is not None]
    shown = loop_cycles(max(with_loops))
    loops = {k: cyclic.loop(run.history, k, frequency, reference(rows[0])) for k in shown}
    out = [_entry(loop_figure(loops, out_dir / "loops.png", name), out_dir, "Stress-strain loops",
                  "Deviator stress q = σ1 − σ3 (the deck's platen and panel sensors) against the axial strain "
                  "(relative to N = 0, from the platen positions in history.txt) through load cycles "
                  f"{', '.join(map(str, shown))}: every history sample of the cycle, in time order. The loop's "
                  "area is the energy dissipated per unit volume; its slope the resilient modulus.")]
    out.append(_entry(moduli_figure(rows, out_dir / "resilient_modulus.png", name), out_dir,
                      "Resilient modulus and damping ratio per cycle",
                      "Resilient modulus M_r = (q_max − q_min) / resilient axial strain and damping ratio D = "
                      "W_d / (4π W_s) (loop area over 4π times the energy stored at the single amplitudes, the "
                      "cycle's net strain drift removed first) of every cycle, from the history "
                      "(post.cyclic.cycle_table); hollow markers: cycles without full dumps."))
    shakedown = metrics.get("accumulation", {}).get("shakedown")
    out.append(_entry(log_strain_figure(rows, shakedown, out_dir / "plastic_strain_log.png", name), out_dir,
                      "Plastic strain against log N", _class_caption(metrics.get("accumulation", {}))))
    return out


def _class_caption(accumulation: dict) -> str:
    text = ("Cumulative plastic axial strain of every cycle against the number of load cycles on a log axis "
            "(linear growth here is the logarithmic accumulation law). ")
    found = accumulation.get("shakedown")
    if found is None:
        return text + f"No response class: {accumulation.get('reason', 'no cycles')}."
    certainty = "" if found["certain"] else ", not certain: the interval spans more than one range"
    return text + (f"Response from cycle {found['first_cycle']:g} on: range {found['range']} ({found['response']}; "
                   f"Werkmeister, Dawson & Wellner 2001), from the slope s = {found['slope']:.2f} of the "
                   f"increment rate dε/dN ~ N^s ({100 * found['level']:.0f} % interval {found['slope_low']:.2f} "
                   f"to {found['slope_high']:.2f}{certainty}); s < −1 shakedown, −1 ≤ s ≤ 0 creep, s > 0 collapse.")


def loop_figure(loops: dict, path: Path, name: str) -> Path:
    """q (kPa) against eps_a (%) of a few cycles, one line each."""
    fig, ax = plt.subplots(figsize=(6.5, 5))
    for k, frame in loops.items():
        if len(frame):
            # closed: the last sample joined to the first, as the loop area is measured
            x, y = np.r_[frame["axial_strain"], frame["axial_strain"][:1]], np.r_[frame["q_kpa"], frame["q_kpa"][:1]]
            ax.plot(100 * x, y, "-", lw=1.3, label=f"N = {k}")
    ax.set_xlabel("Axial strain εa (%)")
    ax.set_ylabel("Deviator stress q (kPa)")
    ax.set_title(f"{name}: q-εa loops")
    ax.grid(alpha=0.3)
    ax.legend(frameon=False)
    fig.tight_layout()
    return plots.save(fig, path)


def _series(rows: list[dict], key: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    kept = [r for r in rows if r["cycle"] >= 1 and r.get(key) is not None]
    return (np.array([r["cycle"] for r in kept], dtype=float), np.array([r[key] for r in kept], dtype=float),
            np.array([bool(r.get("snapshot")) for r in kept]))


def _log_axis(ax, n) -> None:
    if len(n) and n.max() >= 20:      # a few cycles read better on a linear axis
        ax.set_xscale("log")


def moduli_figure(rows: list[dict], path: Path, name: str) -> Path:
    """M_r (MPa) and D (%) per cycle, two panels; filled markers at the snapshot cycles."""
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(6.5, 6), sharex=True)
    for ax, key, scale, label, color in ((top, "resilient_modulus_mpa", 1.0, "Resilient modulus M_r (MPa)",
                                          "tab:blue"),
                                         (bottom, "damping_ratio", 100.0, "Damping ratio D (%)", "tab:red")):
        n, value, snap = _series(rows, key)
        ax.plot(n, scale * value, "-", color=color, lw=1)
        ax.plot(n[snap], scale * value[snap], "o", color=color, ms=4)
        ax.plot(n[~snap], scale * value[~snap], "o", mfc="none", color=color, ms=3)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        _log_axis(ax, n)
    top.set_title(f"{name}: resilient modulus and damping ratio per cycle")
    bottom.set_xlabel("Number of load cycles N")
    fig.tight_layout()
    return plots.save(fig, path)


def log_strain_figure(rows: list[dict], shakedown: dict | None, path: Path, name: str) -> Path:
    """Plastic axial strain (%) against N on a log axis, titled with the response class."""
    n, value, snap = _series(rows, "plastic_axial_strain")
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    ax.plot(n, 100 * value, "-", color="tab:blue", lw=1.2)
    ax.plot(n[snap], 100 * value[snap], "o", color="tab:blue", ms=4)
    ax.set_xscale("log")
    ax.axhline(0, color="0.5", lw=0.8)
    ax.set_xlabel("Number of load cycles N (log)")
    ax.set_ylabel("Cumulative plastic strain εp (%)")
    verdict = ("no response class" if shakedown is None else
               f"range {shakedown['range']}: {shakedown['response']}{'' if shakedown['certain'] else ' (uncertain)'}")
    ax.set_title(f"{name}: {verdict}")
    ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    return plots.save(fig, path)


def strain_per_cycle(rows: list[dict], path: Path, name: str) -> Path:
    """Plastic and resilient axial strain (%) against the cycle number, two panels.

    Unlike :func:`post.plots.cumulative_strain` the strain axis is not cut
    at zero, since a specimen may end a cycle taller than it started.
    """
    n = np.array([r["cycle"] for r in rows])
    plastic = np.array([np.nan if r.get("plastic_axial_strain") is None else r["plastic_axial_strain"] for r in rows])
    resilient = np.array([np.nan if r.get("resilient_axial_strain") is None else r["resilient_axial_strain"]
                          for r in rows])
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(6.5, 6), sharex=True)
    top.plot(n, 100 * plastic, "o-", color="tab:blue", ms=4, lw=1.5, label=name)
    top.axhline(0, color="0.5", lw=0.8)
    top.set_ylabel("Cumulative plastic strain εp (%)")
    top.set_title(f"{name}: axial strain per load cycle")
    top.legend(frameon=False)
    bottom.plot(n, 100 * resilient, "s-", color="tab:green", ms=4, lw=1.5)
    bottom.set_ylabel("Resilient strain εr (%)")
    bottom.set_xlabel("Number of load cycles N")
    bottom.xaxis.get_major_locator().set_params(integer=True)
    for ax in (top, bottom):
        ax.grid(alpha=0.3)
        ax.set_xlim(left=0)
    fig.tight_layout()
    return plots.save(fig, path)


def stress_history(history: pd.DataFrame, series: pd.DataFrame, rows: list[dict], path: Path, title: str) -> Path:
    """Two panels against the load clock: wall stresses with targets (kPa), and axial strain (%)."""
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True, gridspec_kw={"height_ratios": [3, 2]})
    t = history["time_s"].to_numpy()
    top.plot(t, history["sig_axial_pa"] / 1e3, color="tab:blue", lw=1.4, label="axial σ1 (top platen)")
    top.plot(t, history["sig1_target_pa"] / 1e3, color="tab:blue", lw=1, ls="--", label="axial target")
    top.plot(t, history["sig_lateral_pa"] / 1e3, color="tab:red", lw=1.4, label="lateral σ3 (panels)")
    top.plot(t, history["sig3_target_pa"] / 1e3, color="tab:red", lw=1, ls="--", label="lateral target")
    top.set_ylabel("Stress (kPa)")
    top.legend(frameon=False, ncol=2, fontsize=8, loc="upper right")
    top.grid(alpha=0.3)
    top.set_title(title)
    bottom.plot(series["time_s"], 100 * series["axial_strain"], color="k", lw=1.2, label="axial strain")
    plastic = [(r["time_s"], r["plastic_axial_strain"]) for r in rows
               if r.get("plastic_axial_strain") is not None and r["cycle"] > 0]
    if plastic:
        # The plastic strain is read at the cycle's stress minimum; mark it at the cycle's end.
        when, value = np.array(plastic).T
        bottom.plot(when, 100 * value, "o", color="tab:orange", ms=5, label="plastic strain (cycle end)")
    bottom.set_xlabel("Load time t (s, from the start of cycle 1)")
    bottom.set_ylabel("Axial strain εa (%)")
    bottom.grid(alpha=0.3)
    bottom.legend(frameon=False, fontsize=8, loc="upper left")
    fig.tight_layout()
    return plots.save(fig, path)


def vtk_files(analysis: Analysis, out_dir: Path) -> list[dict]:
    """Particles (with displacement since cycle 0) and contact lines of the first and last cycle as VTU."""
    first, last = analysis.first, analysis.last
    if first is None:
        return []
    out_dir.mkdir(parents=True, exist_ok=True)
    root = out_dir.parent
    files = []
    for state in (first, last) if last.cycle != first.cycle else (first,):
        moved = displacements(first.particles, state.particles, state.period)
        path = vtk.write_particles(state.particles, out_dir / f"particles_c{state.cycle}.vtu", displacement=moved)
        files.append(_entry(path, root, f"Particles, N = {state.cycle}",
                            f"{len(state.particles)} particles at the end of cycle {state.cycle}: radius, type, "
                            "velocity, force, displacement since cycle 0 (Point Gaussian, scale by radius)."))
        path = vtk.write_contacts(state.contacts, out_dir / f"contacts_c{state.cycle}.vtu")
        files.append(_entry(path, root, f"Contacts, N = {state.cycle}",
                            f"{len(state.contacts)} particle-particle contacts as lines between centres, cell "
                            "data force = normal force magnitude (N)."))
    return files


def read_figures(run_dir) -> dict | None:
    """``report/figures.json`` of a post-processed folder, or None."""
    path = Path(run_dir) / REPORT_DIR / FIGURES_FILE
    return runfolder.read_json(path) if path.exists() else None
