"""Reading a finished (or dead) run: did it complete, and did the cell do its job?

A run is ``complete`` only if LIGGGHTS exited cleanly, printed no error,
finished every cycle with every particle, and the specimen carried the
load: the lateral servos held sigma3 and the axial stress followed its
sinusoid. Everything else is ``failed`` with the reason spelled out,
including a specimen that failed mechanically (its peak stress ratio is
reported, never a strain curve).
"""
from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pandas as pd

from . import runfolder

TOLERANCE = 0.05                 # sigma3 and axial amplitude must stay within 5 %
PANEL_TOLERANCE = 0.15           # and each lateral panel alone within 15 %
CARRY_FRACTION = 0.9             # a cycle whose axial peak stays below 90 % of target was not carried
# Cycle 1 is the axial servo's learning cycle: it is commanded from the stiffness probe's first-order
# model, which a dynamic loading (a specimen whose natural frequency is a few times the loading's)
# misses by several per cent; the cycle-by-cycle correction holds the later cycles within TOLERANCE.
FIRST_CYCLE_TOLERANCE = 0.15

LOOP_RE = re.compile(r"^Loop time of (\S+) on (\d+) procs for (\d+) steps with (\d+) atoms", re.MULTILINE)
POROSITY_RE = re.compile(r"^SRMGEN prepared porosity (\S+)", re.MULTILINE)
CYCLE_RE = re.compile(r"^SRMGEN cycle (\d+)/(\d+)", re.MULTILINE)
INSERTED_RE = re.compile(r"^SRMGEN inserted (\d+) of (\d+)", re.MULTILINE)


def harmonic_amplitudes(history: pd.DataFrame, column: str, frequency_hz: float) -> pd.Series:
    """Amplitude of the loading-frequency harmonic of ``column`` in each cycle.

    A least-squares fit of ``a + b cos(w t) + c sin(w t)``, ``w = 2 pi f``, to
    each cycle's samples; the amplitude is ``hypot(b, c)`` (the column's unit),
    indexed by cycle. The load a servo delivers is this harmonic: a grain
    rattling against the platen adds spikes of a few samples that move the
    sampled (max - min) / 2 by tens of percent in a 400-particle cell while the
    harmonic stays within a percent of the target.
    """
    w = 2.0 * math.pi * frequency_hz

    def amplitude(rows: pd.DataFrame) -> float:
        t = rows["time_s"].to_numpy()
        design = np.column_stack([np.ones_like(t), np.cos(w * t), np.sin(w * t)])
        if len(t) < 3:
            return float("nan")
        (_, b, c), *_ = np.linalg.lstsq(design, rows[column].to_numpy(), rcond=None)
        return float(math.hypot(b, c))

    return history.groupby("cycle")[["time_s", column]].apply(amplitude)


def loading_errors(history: pd.DataFrame, sigma3_pa: float, sigma1_min_pa: float, sigma1_max_pa: float,
                   frequency_hz: float, monotonic: bool = False) -> dict:
    """Largest relative errors of the confining and axial loading over the cycles.

    ``sigma3_error_max``: max over samples of the loading phase (cycle >= 1)
    of |sigma_lateral - sigma3| / sigma3, sigma_lateral the specimen's lateral
    stress (all panels' force over their area: what a membrane applies).
    ``panel_stress_error_max``: the same per panel; a stone knocking on one
    panel moves it far more than the mean.
    ``axial_amplitude_error_max``: max over cycles of |amplitude of the measured
    axial stress at the loading frequency - target amplitude| / target amplitude
    (:func:`harmonic_amplitudes`), over the cycles after the first when there are
    several; ``axial_amplitude_error_first_cycle``: the same of cycle 1 (the
    servo's learning cycle, judged against FIRST_CYCLE_TOLERANCE).
    ``axial_peak_error_max``: the same of the
    sampled (max - min) / 2, which includes the platen's rattle (reported, not judged).
    ``peak_stress_ratio``: the largest sigma1/sigma3 the specimen carried.
    A ``monotonic`` compression has no axial target (the platen moves at a set
    speed): its amplitude error is None and every stage counts as carried.
    """
    loading = history[history["cycle"] >= 1]
    if loading.empty:
        return {"sigma3_error_max": None, "panel_stress_error_max": None, "axial_amplitude_error_max": None,
                "axial_amplitude_error_first_cycle": None, "axial_peak_error_max": None, "peak_stress_ratio": None,
                "cycles_carried": 0}
    panels = [c for c in loading.columns if re.fullmatch(r"sig_p\d+_pa", c)] or ["sig_lateral_pa"]
    sigma3_error = float(np.max(np.abs(loading["sig_lateral_pa"].to_numpy() - sigma3_pa)) / sigma3_pa)
    panel_error = float(np.max(np.abs(loading[panels].to_numpy() - sigma3_pa)) / sigma3_pa)
    ratio = loading["sig_axial_pa"] / loading["sig_lateral_pa"].where(loading["sig_lateral_pa"] > 0)
    if monotonic:
        return {"sigma3_error_max": sigma3_error, "panel_stress_error_max": panel_error,
                "axial_amplitude_error_max": None, "axial_amplitude_error_first_cycle": None,
                "axial_peak_error_max": None, "peak_stress_ratio": float(np.nanmax(ratio.to_numpy())),
                "cycles_carried": int(loading["cycle"].nunique()), "first_cycle_not_carried": None}
    amplitude = 0.5 * (sigma1_max_pa - sigma1_min_pa)
    per_cycle = loading.groupby("cycle")["sig_axial_pa"].agg(["min", "max"])
    sampled = 0.5 * (per_cycle["max"] - per_cycle["min"])
    harmonic = harmonic_amplitudes(loading, "sig_axial_pa", frequency_hz)
    errors = np.abs(harmonic - amplitude) / amplitude
    later = errors.iloc[1:] if len(errors) > 1 else errors
    carried = per_cycle["max"] >= sigma1_min_pa + CARRY_FRACTION * (sigma1_max_pa - sigma1_min_pa)
    return {
        "sigma3_error_max": sigma3_error,
        "panel_stress_error_max": panel_error,
        "axial_amplitude_error_max": float(np.nanmax(later)),
        "axial_amplitude_error_first_cycle": float(errors.iloc[0]),
        "axial_peak_error_max": float(np.max(np.abs(sampled - amplitude)) / amplitude),
        "peak_stress_ratio": float(np.nanmax(ratio.to_numpy())),
        "target_stress_ratio": sigma1_max_pa / sigma3_pa,
        "cycles_carried": int(carried.sum()),
        "first_cycle_not_carried": None if carried.all() else int(carried.index[~carried.to_numpy()][0]),
    }


def screen_facts(text: str) -> dict:
    """Particle count, steps, loop time, porosity and cycles from the screen output."""
    loops = [(float(t), int(p), int(s), int(a)) for t, p, s, a in LOOP_RE.findall(text)]
    loop_time = sum(t for t, _, _, _ in loops)
    particle_steps = sum(s * a for _, _, s, a in loops)
    porosity = POROSITY_RE.findall(text)
    cycles = CYCLE_RE.findall(text)
    inserted = INSERTED_RE.findall(text)
    return {
        "loop_time_s": loop_time,
        "steps": sum(s for _, _, s, _ in loops),
        "particle_steps": particle_steps,
        "achieved_porosity": float(porosity[-1]) if porosity else None,
        "cycles_done": int(cycles[-1][0]) if cycles else 0,
        "particles": int(inserted[-1][0]) if inserted else None,
        "particles_expected": int(inserted[-1][1]) if inserted else None,
        "atoms_at_end": loops[-1][3] if loops else None,
    }


def rock_content_from_dump(path: Path | None, atom_types: list[dict]) -> float | None:
    """Mass percent of stone in a particle dump (one grain density).

    ``atom_types`` are the manifest's entries: each type's phase and the
    solid volume per sphere volume (below 1 for clumps of overlapping spheres).
    """
    if path is None or not path.is_file() or not atom_types:
        return None
    with path.open() as handle:
        for line in handle:
            if line.startswith("ITEM: ATOMS"):
                names = line.split()[2:]
                break
        else:
            return None
    table = pd.read_csv(path, sep=r"\s+", skiprows=9, names=names, usecols=["type", "radius"])
    stone_types = {t["atom_type"] for t in atom_types if t["phase"] == "stone"}
    volume = table["radius"].to_numpy() ** 3 * table["type"].map(runfolder.volume_factors(atom_types)).to_numpy()
    return float(100.0 * volume[table["type"].isin(stone_types).to_numpy()].sum() / volume.sum())


def throughput(folder: Path, executions: list[dict]) -> tuple[float, float | None]:
    """Wall time (s) over all of a run's executions (the first and each resume) and the
    particle-steps per second they achieved together.

    ``executions``: ``{"screen": file name, "wall_time_s": s}`` each, as the
    runner records them in the manifest; an execution's particle-steps are
    read from its own screen file, so a resume is not credited with the
    steps of the execution before it.
    """
    wall = sum(e["wall_time_s"] for e in executions)
    steps = sum(screen_facts((folder / e["screen"]).read_text(errors="replace"))["particle_steps"]
                for e in executions if (folder / e["screen"]).is_file())
    return wall, (steps / wall if wall > 0 else None)


def assess_run(folder: Path, cycles: int, returncode: int | None, errors: list[str], nan_lines: list[str],
               interrupted: str | None, executions: list[dict]) -> dict:
    """The ``summary.json`` of a run folder (``executions`` as for :func:`throughput`)."""
    folder = Path(folder)
    screen = "".join(p.read_text(errors="replace") for p in runfolder.screen_files(folder))
    facts = screen_facts(screen)
    wall_time_s, particle_steps_per_s = throughput(folder, executions)
    load = runfolder.read_spec(folder).loading
    manifest = _read_manifest(folder)
    summary = {
        "status": "failed",
        "particles": facts["particles"],
        "achieved_porosity": facts["achieved_porosity"],
        "achieved_rock_content": None,
        "timestep_s": manifest.get("timestep", {}).get("dt_s"),
        "timestep_margin": manifest.get("timestep", {}).get("margin"),
        "cycles": cycles,
        "cycles_done": facts["cycles_done"],
        "wall_time_s": wall_time_s,
        "loop_time_s": facts["loop_time_s"],
        "particle_steps_per_s": particle_steps_per_s,
        "returncode": returncode,
        "errors": errors,
        "sigma3_error_max": None,
        "panel_stress_error_max": None,
        "axial_amplitude_error_max": None,
    }
    prepared = runfolder.cycle_dumps(folder).get(0, {}).get("particles")     # the tag is padded past 9 cycles
    summary["achieved_rock_content"] = rock_content_from_dump(prepared,
                                                               sorted(manifest.get("atom_types", []),
                                                                      key=lambda t: t["atom_type"]))
    if (folder / runfolder.HISTORY_FILE).is_file():
        history = runfolder.read_history(folder / runfolder.HISTORY_FILE)
        summary.update(loading_errors(history, load.sigma3_kpa * 1e3, load.sigma1_min_kpa * 1e3,
                                      load.sigma1_max_kpa * 1e3, load.frequency_hz, monotonic=load.monotonic))
        vel_max = manifest.get("axial_servo", {}).get("vel_max_m_s")
        first_bad = summary.get("first_cycle_not_carried")
        if vel_max and first_bad is not None:
            summary.update(axial_servo_vel_max_m_s=vel_max, platen_at_speed_limit=platen_at_speed_limit(
                history, range(first_bad, int(history["cycle"].max()) + 1), vel_max))
        if not np.isfinite(history.select_dtypes("number").to_numpy()).all():
            nan_lines = nan_lines + ["history.txt holds NaN or inf"]
    summary["failure"] = _failure(summary, facts, cycles, returncode, errors, nan_lines, interrupted,
                                  load.monotonic)
    if not summary["failure"]:
        summary["status"] = "complete"
    return summary


#: Cycles not carried whose platen ran at its speed limit this share of the time, back and forth (net
#: travel under half the total), were limited by the servo, not by a failing specimen.
SPEED_LIMITED_FRACTION = 0.2


def platen_at_speed_limit(history, cycles, vel_max_m_s: float) -> float:
    """Mean over ``cycles`` of the share of a cycle's history intervals in which the top platen moved
    at its servo's speed limit (within 2 %), counted only in cycles where it moved back and forth (net
    travel under half the total): a platen chasing a collapsing specimen runs at the limit too, but
    one way."""
    shares = []
    for cycle in cycles:
        rows = history[history["cycle"] == cycle]
        z, t = rows["z_top_m"].to_numpy(), rows["time_s"].to_numpy()
        dz = np.diff(z)
        travel = float(np.abs(dz).sum())
        if len(z) < 3 or travel == 0.0 or abs(z[-1] - z[0]) >= 0.5 * travel:
            shares.append(0.0)
            continue
        speed = np.abs(dz) / np.maximum(np.diff(t), 1e-300)
        shares.append(float(np.mean(speed >= 0.98 * vel_max_m_s)))
    return float(np.mean(shares)) if shares else 0.0


def _failure(summary, facts, cycles, returncode, errors, nan_lines, interrupted, monotonic=False) -> str:
    """The first reason the run is not complete, in words; '' if it is (a ``monotonic`` run has
    no axial target to hold)."""
    # a run stopped before its specimen was prepared has no cycle 0 to speak of
    where = (f"after cycle {facts['cycles_done']} of {cycles}" if facts["achieved_porosity"] is not None
             else f"during the preparation (0 of {cycles} cycles)")
    if interrupted:
        return f"interrupted ({interrupted}) {where}"
    if errors:
        return f"LIGGGHTS error: {errors[0]}"
    if returncode != 0:
        return f"LIGGGHTS exited with code {returncode} {where} (see screen.txt)"
    if nan_lines:
        return f"NaN in the output: {nan_lines[0]}"
    if facts["particles"] is not None and facts["atoms_at_end"] is not None and facts["atoms_at_end"] < facts["particles"]:
        return f"lost atoms: {facts['particles'] - facts['atoms_at_end']} of {facts['particles']} left the cell"
    if facts["cycles_done"] < cycles:
        return f"stopped after cycle {facts['cycles_done']} of {cycles}"
    first_bad = summary.get("first_cycle_not_carried")
    limited = summary.get("platen_at_speed_limit")
    if first_bad is not None and limited is not None and limited >= SPEED_LIMITED_FRACTION:
        return (f"the platen could not follow its target from cycle {first_bad}: it ran at its servo's speed "
                f"limit ({summary['axial_servo_vel_max_m_s']:.3g} m/s) in {100 * limited:.0f} % of the time from "
                f"there, back and forth; peak sigma1/sigma3 reached {summary['peak_stress_ratio']:.2f} of "
                f"{summary['target_stress_ratio']:.2f} (the servo, not the specimen: its speed is bounded by the "
                f"damping limit at its smallest target, docs/ballast.md)")
    if first_bad is not None:
        return (f"specimen failed: the axial stress could not follow its target from cycle {first_bad}; peak "
                f"sigma1/sigma3 reached {summary['peak_stress_ratio']:.2f} of {summary['target_stress_ratio']:.2f}")
    targets = [("sigma3_error_max", TOLERANCE), ("panel_stress_error_max", PANEL_TOLERANCE)]
    if not monotonic:
        targets[1:1] = [("axial_amplitude_error_first_cycle", FIRST_CYCLE_TOLERANCE), ("axial_amplitude_error_max", TOLERANCE)]
    for key, limit in targets:
        value = summary.get(key)
        if value is None or not math.isfinite(value) or value > limit:
            shown = "missing" if value is None else f"{100 * value:.1f} %"
            return f"servo did not hold its target: {key} = {shown} (limit {100 * limit:g} %)"
    return ""


def _read_manifest(folder: Path) -> dict:
    path = folder / runfolder.MANIFEST_FILE
    return runfolder.read_json(path) if path.is_file() else {}
