"""Measured cyclic triaxial data against simulated run folders (``srmgen compare``).

Three steps, each usable alone:

* :func:`match` pairs each measured series (:mod:`post.measurements`) with
  the run folders that simulate it, by the test conditions both sides
  report, or as a ``series_map`` says;
* :func:`errors` compares one paired series and quantity: the simulated
  per-cycle values are interpolated (linearly in N) at the measured cycles
  the simulation reached, and summarised as RMSE, relative errors and a
  pass/fail against a tolerance, overall and per phase;
* :func:`compare` does both for a measurement CSV and a list of run
  folders, fits the residual's trend against every condition that varies
  across the matched series, writes plots and states in plain words where
  the model fails.

Strains and porosities are fractions (compression positive), cycles are
load-cycle numbers N; the error definitions are in :func:`errors` and
docs/compare.md.
"""
from __future__ import annotations

import functools
import math
import re
from dataclasses import dataclass, replace
from dataclasses import field as dataclass_field
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats

from post import accumulation, cyclic, measurements
from post.plots import plt, save
from post.rundir import compute, to_json
from srmgen import runfolder
from srmgen.runfolder import RunFolder
from srmgen.errors import InputError, require_range

#: The quantities of metrics.json's cycle rows (strains and porosity).
QUANTITIES = measurements.DEFORMATION_QUANTITIES
#: Every quantity a run is compared in: those and the cyclic ones (:data:`CYCLIC_COLUMNS`).
ALL_QUANTITIES = measurements.QUANTITIES
#: Conditions that decide a default match (the specimen size is not one: DEM specimens are scaled down).
MATCH_CONDITIONS = ("frequency_hz", "sigma3_kpa", "sigma1_min_kpa", "sigma1_max_kpa", "mode",
                    "rock_content_percent", "n0")
#: Relative tolerance within which a numeric condition of a series and a run agree.
MATCH_RTOL = 0.02
#: The early phase ends at this cycle, or at the middle of the common range if that comes first.
EARLY_CYCLES = 10.0
DEFAULT_TOLERANCE = 0.10
#: Relative errors divide by max(|measured|, this fraction of the series' largest |measured|), so a
#: value crossing zero (volumetric strain turning dilative) does not make them infinite.
RELATIVE_FLOOR = 0.01
PHASES = ("early", "late", "all")
#: |correlation| from which a trend is called clear in the statement.
CLEAR_TREND = 0.7
_RUN_FIELD = "run folder"
_RUN_ALLOWED = "a complete run folder made by srmgen run"
_LABELS = {"plastic_axial_strain": "plastic axial strain", "resilient_axial_strain": "resilient axial strain",
           "volumetric_strain": "volumetric strain", "porosity": "porosity",
           "resilient_modulus": "resilient modulus", "damping_ratio": "damping ratio"}
#: Plotted as: factor from the stored unit, axis unit.
_SHOWN = {q: (1.0, "MPa") if measurements.STORED_UNIT[q] == "MPa" else (100.0, "%") for q in ALL_QUANTITIES}
#: The per-cycle columns of :func:`post.cyclic.cycle_table` (and of metrics.json rows that carry them)
#: behind the cyclic quantities, in the measurement schema's units.
CYCLIC_COLUMNS = {"resilient_modulus": "resilient_modulus_mpa", "damping_ratio": "damping_ratio"}


# ------------------------------------------------------------------ the simulated side
@dataclass(frozen=True)
class Simulation:
    """What a comparison needs of one complete run folder.

    Attributes
    ----------
    path : Path
    name : str
        The folder's name (unique per run, unlike the case name).
    conditions : dict
        The test conditions in the measurement schema's names
        (:data:`post.measurements.CONDITIONS`); None where the run does not say.
    cycles : pandas.DataFrame
        One row per processed cycle: ``cycle`` and the :data:`ALL_QUANTITIES`
        (fractions, the resilient modulus in MPa; NaN where the run has none,
        e.g. resilient strain at N = 0). For a seed set, the mean over its runs.
    spread : pandas.DataFrame or None
        For a seed set (:func:`seed_simulation`): per cycle, the standard
        deviation over the runs (columns as ``cycles``, plus ``runs``, how many
        have the cycle); None for one run.
    members : tuple of Simulation
        For a seed set, its complete runs; empty for one run.
    """

    path: Path
    name: str
    conditions: dict
    cycles: pd.DataFrame
    spread: pd.DataFrame | None = None
    members: tuple = ()

    @property
    def last_cycle(self) -> int:
        return int(self.cycles["cycle"].max())

    @property
    def replicates(self) -> tuple:
        """The runs behind the values: the seed set's members, or this run alone."""
        return self.members or (self,)


def simulation(run_dir) -> Simulation:
    """Read a complete run folder: its conditions and per-cycle quantities.

    The metrics come from ``metrics.json`` if the folder was post-processed,
    else from :func:`post.rundir.compute` (a few seconds per run, cached).
    The resilient modulus and damping ratio come from the metrics' rows
    where they carry them (:data:`CYCLIC_COLUMNS`), else from the run's
    ``history.txt`` (:func:`post.cyclic.cycle_table`).

    Raises
    ------
    InputError
        ``run folder``: not a directory, not a run folder, or not complete
        (a failed run is refused: its last cycles are not a test result).
    """
    if runfolder.is_seed_set(run_dir):
        return seed_simulation(run_dir)
    run = RunFolder.open(run_dir, states=("complete",))
    metrics = _metrics(str(run.path.resolve()), (run.path / runfolder.STATUS_FILE).stat().st_mtime_ns)
    rows = [{"cycle": row["cycle"], **{q: row.get(CYCLIC_COLUMNS.get(q, q)) for q in ALL_QUANTITIES}}
            for row in _cycles(metrics, run.path)]
    if not rows:
        raise InputError(_RUN_FIELD, f"{run.path} has no processed cycle", _RUN_ALLOWED)
    cycles = pd.DataFrame(rows).astype(float)
    if cycles[list(CYCLIC_COLUMNS)].isna().all().all():
        cycles = _with_cyclic(cycles, run)
    return Simulation(run.path, run.path.name, run_conditions(run), cycles)


def seed_simulation(set_dir) -> Simulation:
    """A seed set (``srmgen run CASE --seeds N``) as one simulation: the mean over its complete runs per
    cycle, their standard deviation as :attr:`Simulation.spread`.

    Raises
    ------
    InputError
        ``seed set``: not one, or fewer than two complete runs (no spread).
    """
    found = runfolder.SeedSet.open(set_dir)
    members = tuple(simulation(r.run_dir) for r in found.complete)
    if len(members) < 2:
        raise InputError("seed set", f"{found.path} has {len(members)} complete run(s)",
                         ">= 2 complete runs (a spread needs two)")
    stacked = pd.concat([m.cycles for m in members], ignore_index=True)
    grouped = stacked.groupby("cycle")
    mean = grouped.mean().reset_index()
    spread = grouped.std(ddof=1).reset_index().assign(runs=grouped.size().to_numpy())
    return Simulation(found.path, found.path.name, members[0].conditions, mean, spread, members)


def _with_cyclic(cycles: pd.DataFrame, run: RunFolder) -> pd.DataFrame:
    """``cycles`` with the cyclic quantities from the run's history (NaN for cycles it lacks).

    For metrics.json written before it carried them: the loops are read from the history.
    """
    frequency = run.spec.loading.frequency_hz
    if run.history is None or frequency is None:
        return cycles                                  # nothing to read the loops from: NaN, as before
    table = cyclic.cycle_table(run.history, frequency).set_index("N")
    out = cycles.copy()
    for quantity, column in CYCLIC_COLUMNS.items():
        out[quantity] = out["cycle"].map(table[column]).astype(float)
    return out


@functools.lru_cache(maxsize=64)
def _metrics(path: str, status_mtime_ns: int) -> dict:
    # Keyed on the status file's time too, so a resumed (rewritten) folder is read afresh.
    metrics_path = Path(path) / runfolder.METRICS_FILE
    return runfolder.read_json(metrics_path) if metrics_path.exists() else compute(path)


def _cycles(metrics: dict, path: Path) -> list[dict]:
    """``metrics.json``'s per-cycle rows, each with its cycle number and numbers (or null) for the quantities."""
    rows = metrics.get("cycles")
    number = (int, float)
    good = isinstance(rows, list) and all(
        isinstance(row, dict) and isinstance(row.get("cycle"), number) and not isinstance(row.get("cycle"), bool)
        and all(row.get(c) is None or isinstance(row.get(c), number)
                for c in (CYCLIC_COLUMNS.get(q, q) for q in ALL_QUANTITIES)) for row in rows)
    if not good:
        raise InputError(_RUN_FIELD, f"{path / runfolder.METRICS_FILE}: cycles is not a list of rows with a cycle "
                         "number", "cycles = [{cycle: N, porosity: ..., ...}], as srmgen post writes it")
    return rows


def run_conditions(run: RunFolder) -> dict:
    """A run's test conditions, named as in the measurement schema (the roller mode as the user named it)."""
    return spec_conditions(run.spec, run.roller_mode)


def spec_conditions(spec, mode: str | None = None) -> dict:
    """The test conditions of a case (:class:`srmgen.spec.CaseSpec`), as :func:`run_conditions` gives a run's.

    ``mode``: the roller mode as named (default: the case's own, if it names one).
    """
    load = spec.loading
    if mode is None and load.style.startswith("mode:"):
        mode = load.style.removeprefix("mode:")
    return {"frequency_hz": load.frequency_hz, "sigma3_kpa": load.sigma3_kpa, "sigma1_min_kpa": load.sigma1_min_kpa,
            "sigma1_max_kpa": load.sigma1_max_kpa, "mode": mode,
            "rock_content_percent": spec.rock_content_percent, "n0": spec.n0, "diameter_mm": spec.diameter_mm,
            "height_mm": spec.height_mm}


def series_for_conditions(measured: pd.DataFrame, conditions: dict) -> tuple[list[str], dict[str, str]]:
    """The series whose conditions agree with ``conditions`` (as :func:`match` pairs them with a run),
    and for the others why not; before any run exists."""
    matched, unmatched = [], {}
    for sid, group in measured.groupby("series_id", sort=True):
        compared, differ = condition_differences(group[list(measurements.CONDITIONS)].iloc[0].to_dict(), conditions)
        if compared and not differ:
            matched.append(str(sid))
        else:
            unmatched[str(sid)] = _why(compared, differ)
    return matched, unmatched


def synthetic_measurements(run_dir, series_id: str, noise_rel: float = 0.0, seed: int = 0,
                           quantities=measurements.DEFORMATION_QUANTITIES) -> pd.DataFrame:
    """A run's per-cycle quantities as a measurement table (tidy schema), with noise.

    For twin experiments: a model run stands in for a laboratory test. Each
    value gets Gaussian noise of ``noise_rel`` times its magnitude, which is
    also written as its ``uncertainty``. The run's conditions fill the
    condition columns, so the table matches runs of the same case. By
    default the strains and porosity (the twin experiments' evidence); pass
    :data:`ALL_QUANTITIES` for the cyclic moduli too.
    """
    require_range("noise_rel", noise_rel, 0.0, 1.0)
    sim = simulation(run_dir)
    rng = np.random.default_rng(seed)
    rows = []
    for q in quantities:
        known = sim.cycles[["cycle", q]].dropna()
        known = known[known["cycle"] > 0]          # the schema's cycles start at N > 0
        sd = noise_rel * known[q].abs().to_numpy()
        values = known[q].to_numpy() + rng.normal(0.0, 1.0, len(known)) * sd
        rows.append(pd.DataFrame({"series_id": series_id, "quantity": q, "cycle": known["cycle"].to_numpy(),
                                  "value": values, "unit": measurements.STORED_UNIT[q], "uncertainty": sd}))
    table = pd.concat(rows, ignore_index=True)
    for name in measurements.CONDITIONS:
        table[name] = sim.conditions.get(name)
    return table


# ------------------------------------------------------------------ matching
@dataclass(frozen=True)
class Pairing:
    """One measured series and the run that simulates it.

    Attributes
    ----------
    series_id : str
    run : Simulation
    measured : pandas.DataFrame
        The series' rows of the measurement table (all its quantities).
    conditions : dict
        The series' conditions (NaN/None where not reported).
    compared : tuple of str
        The match conditions both sides report.
    differences : dict
        Condition -> (measured, simulated) where they disagree; empty for a
        match by conditions, possibly not for one forced by ``series_map``.
    how : str
        ``"conditions"`` or ``"series_map"``.
    """

    series_id: str
    run: Simulation
    measured: pd.DataFrame
    conditions: dict
    compared: tuple
    differences: dict
    how: str

    def condition(self, name: str) -> float | None:
        """A numeric condition of the test: the series' value, else the run's."""
        value = self.conditions.get(name)
        if value is None or (isinstance(value, float) and math.isnan(value)):
            value = self.run.conditions.get(name)
        return None if value is None else float(value)


class Matching(list):
    """The list of :class:`Pairing` returned by :func:`match`, with what stayed unpaired.

    Attributes
    ----------
    unmatched_series : dict of str to str
        Series id -> why no run matched (the closest run's differences).
    unmatched_runs : dict of str to str
        Run folder name -> why no series matched it.
    """

    def __init__(self, pairings=(), unmatched_series=None, unmatched_runs=None):
        super().__init__(pairings)
        self.unmatched_series = dict(unmatched_series or {})
        self.unmatched_runs = dict(unmatched_runs or {})


def _reported(value) -> bool:
    return value is not None and not (isinstance(value, float) and math.isnan(value))


def condition_differences(series: dict, run: dict) -> tuple[tuple, dict]:
    """The match conditions both report, and those of them that disagree.

    Numbers agree within :data:`MATCH_RTOL` (relative); ``mode`` by name,
    ignoring case.

    Returns
    -------
    (tuple of str, dict of str to (measured, simulated))
    """
    compared = tuple(c for c in MATCH_CONDITIONS if _reported(series.get(c)) and _reported(run.get(c)))
    differ = {}
    for name in compared:
        a, b = series[name], run[name]
        same = (str(a).lower() == str(b).lower() if name == "mode"
                else bool(np.isclose(float(a), float(b), rtol=MATCH_RTOL, atol=0.0)))
        if not same:
            differ[name] = (a, b)
    return compared, differ


def match(measured, run_dirs, series_map: dict | None = None) -> Matching:
    """Which run folder simulates which measured series.

    By default a series is paired with every run whose match conditions
    (:data:`MATCH_CONDITIONS`) agree with its own wherever both report one
    (within :data:`MATCH_RTOL`); a condition missing on either side does
    not block a match, but at least one must be compared. Replicate runs
    (other seeds) of one test are each paired. ``series_map`` {series_id:
    run_dir} overrides this for the series it names, whatever their
    conditions (the disagreements are kept in :attr:`Pairing.differences`).

    Parameters
    ----------
    measured : pandas.DataFrame or path
        A table of :func:`post.measurements.load`, or the CSV to load.
    run_dirs : sequence of path or Simulation
    series_map : dict of str to path, optional

    Returns
    -------
    Matching
        The pairings (series order, then run order), with the unmatched
        series and runs and why.

    Raises
    ------
    InputError
        ``series_map`` naming an unknown series; ``run folder`` for a
        folder :func:`simulation` refuses.
    """
    table = measured if isinstance(measured, pd.DataFrame) else measurements.load(measured)
    runs = {}
    for run in (r if isinstance(r, Simulation) else simulation(r) for r in run_dirs):
        runs.setdefault(run.path.resolve(), run)
    series_map = dict(series_map or {})
    known = set(table["series_id"])
    for sid in series_map:
        if sid not in known:
            raise InputError("series_map", f"series {sid!r} is not in the measurements", ", ".join(sorted(known)))
    forced = {sid: _lookup(runs, rd) for sid, rd in series_map.items()}
    pairings, unmatched_series = [], {}
    for sid, group in table.groupby("series_id", sort=True):
        conditions = group[list(measurements.CONDITIONS)].iloc[0].to_dict()
        candidates = [forced[sid]] if sid in forced else list(runs.values())
        found, reasons = [], []
        for run in candidates:
            compared, differ = condition_differences(conditions, run.conditions)
            if sid in forced or (compared and not differ):
                found.append(Pairing(sid, run, group, conditions, compared, differ,
                                     "series_map" if sid in forced else "conditions"))
            else:
                reasons.append((len(differ), run.name, _why(compared, differ)))
        pairings += found
        if not found:
            unmatched_series[sid] = (f"closest {min(reasons)[1]}: {min(reasons)[2]}" if reasons
                                     else "no run folder given")
    used = {p.run.path.resolve() for p in pairings}
    unmatched_runs = {run.name: "no series agrees with its conditions" for key, run in runs.items() if key not in used}
    return Matching(pairings, unmatched_series, unmatched_runs)


def _lookup(runs: dict, run_dir) -> Simulation:
    run = run_dir if isinstance(run_dir, Simulation) else None
    key = (run.path if run else Path(run_dir)).resolve()
    if key not in runs:
        runs[key] = run or simulation(run_dir)
    return runs[key]


def _why(compared: tuple, differ: dict) -> str:
    if not compared:
        return "no match condition reported by both"
    return "; ".join(f"{name} {a:g} vs {b:g}" if not isinstance(a, str) else f"{name} {a} vs {b}"
                     for name, (a, b) in differ.items())


# ------------------------------------------------------------------ errors of one series
@dataclass(frozen=True)
class PhaseError:
    """Error measures over the usable points of one phase (fractions; NaN without points).

    Attributes
    ----------
    phase : str
        ``early``, ``late`` or ``all``.
    n_points : int
    cycle_from, cycle_to : float
        First and last measured cycle of the phase.
    rmse : float
        sqrt(mean((sim - meas)^2)), in the quantity's unit (fraction).
    max_rel_error : float
        max |sim - meas| / d (d: see :func:`errors`).
    last_rel_error : float
        |sim - meas| / d at the phase's last point.
    mean_residual : float
        mean(sim - meas): negative = under-predicted.
    mean_rel_residual : float
        mean((sim - meas) / d).
    passed : bool or None
        See :func:`errors`; None for a phase without points.
    """

    phase: str
    n_points: int
    cycle_from: float
    cycle_to: float
    rmse: float
    max_rel_error: float
    last_rel_error: float
    mean_residual: float
    mean_rel_residual: float
    passed: bool | None


@dataclass(frozen=True)
class SeriesError:
    """The comparison of one paired series and quantity.

    Attributes
    ----------
    series_id, run, quantity : str
    tolerance : float
    points : pandas.DataFrame
        The usable measured points: ``cycle measured simulated residual
        rel_residual rel_error phase`` (residual = sim - meas, fractions).
    n_measured : int
        Measured points of the series for this quantity.
    split_cycle : float
        Last cycle of the early phase.
    common_range : (float, float)
        The cycles both sides cover.
    phases : dict of str to PhaseError
        ``early``, ``late``, ``all``.
    passed : bool
        The verdict (``phases["all"].passed``).
    pairing : Pairing
    """

    series_id: str
    run: str
    quantity: str
    tolerance: float
    points: pd.DataFrame
    n_measured: int
    split_cycle: float
    common_range: tuple
    phases: dict
    passed: bool
    pairing: Pairing = dataclass_field(repr=False)

    @property
    def n_usable(self) -> int:
        return len(self.points)

    @property
    def n_in_band(self) -> int | None:
        """Usable points inside the seed set's band (:func:`seed_band`); None against a single run."""
        return int(self.points["in_band"].sum()) if "in_band" in self.points else None


def errors(pairing: Pairing, quantity: str, tolerance: float = DEFAULT_TOLERANCE) -> SeriesError:
    """Errors of the simulated ``quantity`` at the measured cycles of a paired series.

    Definitions (all on the usable points, see docs/compare.md):

    * usable points: the measured cycles within the simulated range
      [first, last cycle with a value]; the simulation is interpolated
      linearly in N between its cycles, never extrapolated;
    * residual r = sim - meas; denominator d = max(|meas|,
      :data:`RELATIVE_FLOOR` x the largest |meas| of the series for this
      quantity, all its points); relative error |r| / d;
    * phases: common range [lo, hi] = the overlap of the measured and the
      simulated cycle ranges; split = min(:data:`EARLY_CYCLES`, (lo + hi) / 2);
      early = points with N <= split, late = N > split, all = both;
    * last common cycle: the last usable measured cycle;
    * verdict (phase ``all``, :attr:`SeriesError.passed`): the relative
      error at the last common cycle <= tolerance AND the maximum relative
      error of the late phase <= tolerance (a late phase without points
      leaves the first test alone); the ``early`` and ``late`` phases
      pass when their own maximum relative error <= tolerance.

    Parameters
    ----------
    pairing : Pairing
    quantity : str
        One of :data:`ALL_QUANTITIES`.
    tolerance : float
        Relative error allowed (0.10 = 10 %).

    Raises
    ------
    InputError
        ``tolerance`` not > 0; ``quantity`` unknown or not measured in the
        series; ``metrics.<quantity>`` absent from the run;
        ``measurements.cycle`` when no measured cycle lies in the
        simulated range.
    """
    tolerance = require_range("tolerance", tolerance, 0.0, None, lo_open=True)
    measured = _measured(pairing, quantity)
    sim = pairing.run.cycles[["cycle", quantity]].dropna()
    if sim.empty:
        raise InputError(f"metrics.{quantity}", f"run {pairing.run.name} has no {quantity} in any cycle",
                         "a run whose metrics hold the quantity")
    sim_n, sim_value = sim["cycle"].to_numpy(), sim[quantity].to_numpy()
    meas_n, meas_value = measured["cycle"].to_numpy(), measured["value"].to_numpy()
    usable = (meas_n >= sim_n[0]) & (meas_n <= sim_n[-1])
    if not usable.any():
        raise InputError("measurements.cycle",
                         f"series {pairing.series_id} {quantity}: no measured cycle ({meas_n.min():g} .. "
                         f"{meas_n.max():g}) within the cycles {sim_n[0]:g} .. {sim_n[-1]:g} of {pairing.run.name}",
                         f"measured cycles within {sim_n[0]:g} .. {sim_n[-1]:g}")
    lo, hi = max(meas_n.min(), sim_n[0]), min(meas_n.max(), sim_n[-1])
    split = min(EARLY_CYCLES, 0.5 * (lo + hi))
    points = residual_table(meas_n[usable], meas_value[usable], np.interp(meas_n[usable], sim_n, sim_value),
                            RELATIVE_FLOOR * np.abs(meas_value).max(), split)
    if pairing.run.spread is not None:
        points = with_seed_band(points, pairing.run, quantity)
    early, late = (phase_error(points[points["phase"] == p], p, tolerance) for p in ("early", "late"))
    overall = phase_error(points, "all", tolerance)
    verdict = overall.last_rel_error <= tolerance and (late.n_points == 0 or late.max_rel_error <= tolerance)
    overall = replace(overall, passed=bool(verdict))
    return SeriesError(pairing.series_id, pairing.run.name, quantity, tolerance, points, len(measured), float(split),
                       (float(lo), float(hi)), {"early": early, "late": late, "all": overall}, bool(verdict), pairing)


def seed_band(run: Simulation, quantity: str, cycles, level: float = accumulation.LEVEL):
    """Half-width of the ``level`` band about a seed set's mean at ``cycles`` (NaN where it has no spread).

    A laboratory specimen is one more draw of the specimen the seeds draw, so
    the band is the prediction interval of one new replicate from m runs:
    t(m - 1) x sd x sqrt(1 + 1/m), with the runs' standard deviation sd per
    cycle interpolated linearly in N like the mean.
    """
    spread = run.spread[["cycle", quantity, "runs"]].dropna()
    spread = spread[spread["runs"] >= 2]
    cycles = np.asarray(cycles, dtype=float)
    if spread.empty:
        return np.full(cycles.shape, np.nan)
    sd = np.interp(cycles, spread["cycle"], spread[quantity])
    m = np.interp(cycles, spread["cycle"], spread["runs"]).round()
    return stats.t.ppf(0.5 + level / 2, m - 1) * sd * np.sqrt(1 + 1 / m)


def with_seed_band(points: pd.DataFrame, run: Simulation, quantity: str) -> pd.DataFrame:
    """``points`` with the seed set's band at each: ``band_lower band_upper in_band``."""
    half = seed_band(run, quantity, points["cycle"])
    return points.assign(band_lower=points["simulated"] - half, band_upper=points["simulated"] + half,
                         in_band=np.abs(points["residual"].to_numpy()) <= half)


def _measured(pairing: Pairing, quantity: str) -> pd.DataFrame:
    if quantity not in ALL_QUANTITIES:
        raise InputError("quantity", f"{quantity!r} is unknown", ", ".join(ALL_QUANTITIES))
    rows = pairing.measured[pairing.measured["quantity"] == quantity].sort_values("cycle")
    if rows.empty:
        have = sorted(set(pairing.measured["quantity"]))
        raise InputError("quantity", f"series {pairing.series_id} has no {quantity} points", ", ".join(have))
    return rows


def residual_table(cycle, measured, simulated, floor: float, split_cycle: float) -> pd.DataFrame:
    """Residuals at the usable points.

    Parameters
    ----------
    cycle, measured, simulated : array (n,)
        Cycles N and the two values (fractions).
    floor : float
        Smallest denominator of the relative measures (fraction).
    split_cycle : float
        Last cycle of the early phase.

    Returns
    -------
    pandas.DataFrame
        ``cycle measured simulated residual rel_residual rel_error phase``.
    """
    residual = simulated - measured
    scale = np.maximum(np.abs(measured), floor)
    # a series measured as zero throughout has no relative error, only an absolute one
    scale = np.where(scale > 0, scale, np.nan)
    return pd.DataFrame({"cycle": cycle, "measured": measured, "simulated": simulated, "residual": residual,
                         "rel_residual": residual / scale, "rel_error": np.abs(residual) / scale,
                         "phase": np.where(cycle <= split_cycle, "early", "late")})


def phase_error(points: pd.DataFrame, phase: str, tolerance: float) -> PhaseError:
    """The measures of :class:`PhaseError` over ``points`` (rows of :func:`residual_table`)."""
    if points.empty:
        return PhaseError(phase, 0, *(math.nan,) * 7, None)
    rel = points["rel_error"].to_numpy()
    return PhaseError(phase, len(points), float(points["cycle"].iloc[0]), float(points["cycle"].iloc[-1]),
                      float(np.sqrt(np.mean(points["residual"].to_numpy() ** 2))), float(rel.max()),
                      float(rel[-1]), float(points["residual"].mean()), float(points["rel_residual"].mean()),
                      bool(rel.max() <= tolerance))


# ------------------------------------------------------------------ trends
def trends(results: list[SeriesError]) -> list[dict]:
    """Linear trend of each series' mean relative residual against each condition that varies.

    For each quantity and each numeric condition
    (:data:`post.measurements.NUMERIC_CONDITIONS`; the series' value, else
    its run's) that takes at least two values over at least three compared
    series, a least-squares line through (condition, ``mean_rel_residual``
    of phase ``all``).

    Returns
    -------
    list of dict
        ``quantity condition n_series slope`` (relative residual per unit of
        the condition) ``intercept correlation`` (Pearson r).
    """
    out = []
    for quantity in sorted({r.quantity for r in results}):
        chosen = [r for r in results if r.quantity == quantity]
        y = np.array([r.phases["all"].mean_rel_residual for r in chosen])
        for name in measurements.NUMERIC_CONDITIONS:
            x = np.array([r.pairing.condition(name) for r in chosen], dtype=float)
            keep = np.isfinite(x) & np.isfinite(y)
            if keep.sum() < 3 or np.unique(x[keep]).size < 2:
                continue
            slope, intercept = np.polyfit(x[keep], y[keep], 1)
            r = np.corrcoef(x[keep], y[keep])[0, 1] if np.ptp(y[keep]) > 0 else 0.0
            out.append({"quantity": quantity, "condition": name, "n_series": int(keep.sum()),
                        "slope": float(slope), "intercept": float(intercept), "correlation": float(r)})
    return out


# ------------------------------------------------------------------ beyond the simulated cycles
#: The quantities an accumulation law describes: permanent strains.
EXTRAPOLATED_QUANTITIES = ("plastic_axial_strain", "volumetric_strain")
EXTRAPOLATE_CHOICES = accumulation.LAWS + ("auto",)
EXTRAPOLATED_PHASE = "extrapolated"


@dataclass(frozen=True)
class Extrapolated:
    """Measured points beyond the simulated cycles against the accumulation law fitted to the runs.

    Attributes
    ----------
    series_id, quantity : str
    runs : tuple of str
        The run folders fitted: every run paired with the series (seed
        replicates of one test), fitted together (:func:`post.accumulation.fit`).
    fit : post.accumulation.AccumulationFit
    shakedown : post.accumulation.Shakedown or None
        The runs' response class (None when they have too few cycles for it).
    points : pandas.DataFrame
        ``cycle measured predicted lower upper inside residual rel_residual
        rel_error phase``: residual = law - meas, relative measures as in
        :func:`errors`, ``lower upper`` the law's band at ``level``.
    errors : PhaseError
        Over the points (phase ``extrapolated``); passed as a late phase
        passes: max relative error <= tolerance.
    n_measured : int
        Measured points of the series for this quantity (in the simulated range too).
    simulated_to : float
        The last simulated cycle (the points lie beyond it).
    level, tolerance : float
    """

    series_id: str
    quantity: str
    runs: tuple
    fit: accumulation.AccumulationFit
    shakedown: accumulation.Shakedown | None
    points: pd.DataFrame
    errors: PhaseError
    n_measured: int
    simulated_to: float
    level: float
    tolerance: float
    pairings: tuple = dataclass_field(repr=False, default=())

    @property
    def run(self) -> str:
        return "+".join(self.runs)

    @property
    def in_band(self) -> int:
        return int(self.points["inside"].sum())

    @property
    def passed(self) -> bool:
        return bool(self.errors.passed)

    def points_json(self) -> dict:
        return {"series_id": self.series_id, "run": self.run, "quantity": self.quantity,
                "points": _records(self.points)}

    def fit_json(self) -> dict:
        return {"series_id": self.series_id, "run": self.run, "quantity": self.quantity, "runs": list(self.runs),
                **self.fit.to_json(), "shakedown": None if self.shakedown is None else self.shakedown.to_json()}


def _check_extrapolation(law, first_cycle, level) -> None:
    if law not in EXTRAPOLATE_CHOICES:
        raise InputError("extrapolate", f"{law!r} is unknown", ", ".join(EXTRAPOLATE_CHOICES))
    require_range("first_cycle", first_cycle, 1.0, None)
    require_range("level", level, 0.0, 1.0, lo_open=True, hi_open=True)


def extrapolated_errors(pairings, quantity: str, law: str = "auto", tolerance: float = DEFAULT_TOLERANCE,
                        first_cycle: float = accumulation.DEFAULT_FIRST_CYCLE,
                        level: float = accumulation.LEVEL) -> Extrapolated:
    """The measured ``quantity`` of one series beyond its runs' last cycle against the fitted law.

    Parameters
    ----------
    pairings : sequence of Pairing
        The series' pairings, one per run: the runs are its seed replicates.
    quantity : str
        One of :data:`EXTRAPOLATED_QUANTITIES`.
    law : str
        One of :data:`EXTRAPOLATE_CHOICES`.
    tolerance, first_cycle, level : float
        As for :func:`compare`.

    Raises
    ------
    InputError
        ``quantity`` not extrapolated or not measured; ``measurements.cycle``
        when no measured cycle lies beyond the runs; ``cycles`` when the
        runs have too few cycles from ``first_cycle`` on to fit the law.
    """
    if quantity not in EXTRAPOLATED_QUANTITIES:
        raise InputError("quantity", f"{quantity!r} has no accumulation law", ", ".join(EXTRAPOLATED_QUANTITIES))
    pairings = tuple(pairings)
    measured = _measured(pairings[0], quantity)
    # a seed set's runs are replicates of their own: the law is fitted to each of them, not to their mean
    runs = [m.cycles[["cycle", quantity]].dropna() for pairing in pairings for m in pairing.run.replicates]
    last = max(float(r["cycle"].max()) for r in runs)
    beyond = measured[measured["cycle"] > last]
    if beyond.empty:
        raise InputError("measurements.cycle", f"series {pairings[0].series_id} {quantity}: no measured cycle beyond "
                         f"the simulated {last:g}", "measured cycles beyond the runs")
    data = [(r["cycle"].to_numpy(), r[quantity].to_numpy()) for r in runs]
    fitted = accumulation.fit(data, law, first_cycle)
    cycles, values = beyond["cycle"].to_numpy(), beyond["value"].to_numpy()
    band = fitted.predict(cycles, level)
    points = residual_table(cycles, values, band.value, RELATIVE_FLOOR * np.abs(measured["value"]).max(), -np.inf)
    points = points.rename(columns={"simulated": "predicted"}).assign(
        lower=band.lower, upper=band.upper, inside=band.inside(values), phase=EXTRAPOLATED_PHASE)
    errors = phase_error(points, EXTRAPOLATED_PHASE, tolerance)
    return Extrapolated(pairings[0].series_id, quantity, tuple(p.run.name for p in pairings), fitted,
                        _shakedown(data, first_cycle), points, errors, len(measured), last, level, tolerance,
                        pairings)


def _shakedown(data, first_cycle) -> accumulation.Shakedown | None:
    try:
        return accumulation.classify(data, first_cycle)
    except InputError:
        return None                   # too few cycles for a slope: the fit alone is reported


def extrapolate_all(matching, law: str, tolerance: float, first_cycle: float, level: float):
    """:func:`extrapolated_errors` for every series (its runs together) and extrapolated quantity it measures.

    Returns
    -------
    (list of Extrapolated, dict)
        The comparisons, and ``"series/runs/quantity"`` -> why one was not made.
    """
    series = {}
    for pairing in matching:
        series.setdefault(pairing.series_id, []).append(pairing)
    done, why = [], {}
    for sid, pairings in series.items():
        runs = "+".join(p.run.name for p in pairings)
        for quantity in sorted(set(pairings[0].measured["quantity"]) & set(EXTRAPOLATED_QUANTITIES)):
            try:
                done.append(extrapolated_errors(pairings, quantity, law, tolerance, first_cycle, level))
            except InputError as exc:
                if exc.field not in ("measurements.cycle", "cycles", "law"):
                    raise
                why[f"{sid}/{runs}/{quantity}"] = exc.problem
    return done, why


def extrapolated_table(done: list[Extrapolated]) -> pd.DataFrame:
    """One row per extrapolated comparison (the table's columns, ``extrapolated`` True, and the law's)."""
    return pd.DataFrame([{"series_id": e.series_id, "run": e.run, "quantity": e.quantity, **e.errors.__dict__,
                          "n_measured": e.n_measured, "n_usable": len(e.points), "split_cycle": math.nan,
                          "tolerance": e.tolerance, "extrapolated": True, "law": e.fit.law,
                          "in_band": e.in_band, "band_level": e.level} for e in done])


def extrapolation_statement(done: list[Extrapolated], why: dict, settings: dict) -> str:
    """The extrapolation in words, apart from the simulated range's verdict."""
    if not done:
        reasons = "; ".join(f"{k}: {v}" for k, v in why.items()) or "no series measures a permanent strain"
        return f"Nothing was extrapolated ({reasons})."
    sentences = []
    for e in done:
        shape = f", {e.shakedown.response} (range {e.shakedown.range})" if e.shakedown else ""
        sentences.append(
            f"Beyond the simulated {e.simulated_to:g} cycles (extrapolated, {e.fit.law} law fitted from cycle "
            f"{e.fit.first_cycle:g} to {e.fit.last_cycle:g} of {e.fit.n_runs} run(s){shape}), the {_LABELS[e.quantity]} "
            f"of {e.series_id} has {e.in_band} of {len(e.points)} measured points inside the "
            f"{100 * e.level:g} % band (N {e.points['cycle'].min():g} .. {e.points['cycle'].max():g}); relative error "
            f"at the last measured cycle {100 * e.errors.last_rel_error:.0f} %, "
            f"{'within' if e.passed else 'beyond'} the tolerance.")
    if settings["law"] == "auto":
        offered = [law for law in accumulation.LAWS if accumulation.OFFERED.get(law)]
        sentences.append(f"The law is the lowest AICc among those whose band held in the benchmark "
                         f"({', '.join(offered)}).")
    if why:
        sentences.append("Not extrapolated: " + "; ".join(f"{k} ({v})" for k, v in why.items()) + ".")
    return " ".join(sentences)


def extrapolated_lines(comparison: Comparison) -> list[str]:
    """The extrapolated rows of ``srmgen compare``'s text, under their own heading."""
    settings = comparison.extrapolation
    lines = [f"Extrapolated beyond the simulated cycles ({settings['law']}, fitted from cycle "
             f"{settings['first_cycle']:g}, {100 * settings['level']:g} % band):",
             f"{'series':<12} {'runs':<34} {'quantity':<24} {'law':<12} {'n':>3} {'in band':>7} {'max rel':>8} "
             f"{'last rel':>8} {'mean res':>10}  verdict"]
    for e in comparison.extrapolated:
        verdict = "pass" if e.passed else "FAIL"
        lines.append(f"{e.series_id:<12} {e.run:<34} {e.quantity:<24} {e.fit.law:<12} {len(e.points):>3} "
                     f"{e.in_band:>3}/{len(e.points):<3} {_pct(e.errors.max_rel_error):>8} "
                     f"{_pct(e.errors.last_rel_error):>8} {_num(e.errors.mean_residual, '+.3g'):>10}  {verdict}")
    if not comparison.extrapolated:
        lines.append("  (none)")
    return lines


def _extrapolated_file_name(e: Extrapolated) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", f"{e.series_id}__{e.run}__{e.quantity}__extrapolated") + ".png"


def draw_extrapolated(e: Extrapolated, path: Path, log_cycles: bool = True) -> Path:
    """The runs, the fitted law with its band out to the last measured cycle, and all measured points (%)."""
    scale, unit = _SHOWN[e.quantity]
    measured = e.pairings[0].measured[e.pairings[0].measured["quantity"] == e.quantity]
    lo = max(e.fit.first_cycle, 1.0)
    cycles = np.geomspace(lo, max(float(measured["cycle"].max()), e.simulated_to), 200)
    band = e.fit.predict(cycles, e.level)
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7, 6), sharex=True, gridspec_kw={"height_ratios": [3, 1.4]})
    for pairing in e.pairings:
        sim = pairing.run.cycles[["cycle", e.quantity]].dropna()
        sim = sim[sim["cycle"] > 0] if log_cycles else sim
        top.plot(sim["cycle"], scale * sim[e.quantity], "-", color="tab:blue", lw=1.2, alpha=0.8)
    top.plot([], [], "-", color="tab:blue", label=f"simulated ({len(e.pairings)} run(s))")
    top.fill_between(cycles, scale * band.lower, scale * band.upper, color="tab:orange", alpha=0.25,
                     label=f"{100 * e.level:g} % band")
    top.plot(cycles, scale * band.value, "--", color="tab:orange", lw=1.5, label=f"{e.fit.law} law (extrapolated)")
    inside = measured["cycle"] <= e.simulated_to
    top.plot(measured["cycle"][inside], scale * measured["value"][inside], "o", mfc="none", color="0.4",
             label="measured, simulated range")
    top.plot(e.points["cycle"], scale * e.points["measured"], "o", color="k", label="measured, extrapolated range")
    top.axvline(e.simulated_to, color="0.6", ls=":", lw=1, label="end of the simulation")
    bottom.axhline(0, color="0.5", lw=0.8)
    bottom.fill_between(cycles, scale * (band.lower - band.value), scale * (band.upper - band.value),
                        color="tab:orange", alpha=0.25)
    bottom.plot(e.points["cycle"], scale * e.points["residual"], "s", color="tab:red", ms=4)
    bottom.axvline(e.simulated_to, color="0.6", ls=":", lw=1)
    for ax in (top, bottom):
        ax.grid(alpha=0.3)
        if log_cycles:
            ax.set_xscale("log")
    top.set_title(f"{e.series_id}: {_LABELS[e.quantity]}, extrapolated ({e.in_band}/{len(e.points)} in band)")
    top.set_ylabel(f"{_LABELS[e.quantity].capitalize()} ({unit})")
    top.legend(frameon=False, fontsize=8)
    bottom.set_ylabel(f"law - meas ({unit})")
    bottom.set_xlabel("Number of load cycles N" + (" (log)" if log_cycles else ""))
    fig.tight_layout()
    return save(fig, path)


# ------------------------------------------------------------------ the whole comparison
@dataclass
class Comparison:
    """The result of :func:`compare`.

    Attributes
    ----------
    table : pandas.DataFrame
        One row per series x run x quantity x phase (:data:`PHASES`), the
        fields of :class:`PhaseError` plus ``series_id run quantity
        n_measured n_usable split_cycle tolerance``.
    results : list of SeriesError
    statement : str
        Where the model fails, in words.
    trends : list of dict
        See :func:`trends`.
    plots : list of str
        PNG paths written.
    matching : Matching
    skipped : dict
        ``"series/run/quantity"`` -> why it was not compared (no cycle overlap).
    tolerance : float
    extrapolation : dict or None
        With ``extrapolate``: ``law`` (as asked), ``first_cycle``, ``level``;
        the table then has a column ``extrapolated`` (True on the rows of
        :attr:`extrapolated`, phase ``extrapolated``). None without.
    extrapolated : list of Extrapolated
        The measured points beyond the simulated cycles against the fitted law.
    not_extrapolated : dict
        ``"series/runs/quantity"`` -> why no law was compared (too few cycles
        to fit, no measured point beyond the runs).
    """

    table: pd.DataFrame
    results: list
    statement: str
    trends: list
    plots: list
    matching: Matching
    skipped: dict
    tolerance: float
    extrapolation: dict | None = None
    extrapolated: list = dataclass_field(default_factory=list)
    not_extrapolated: dict = dataclass_field(default_factory=dict)

    @property
    def passed(self) -> bool:
        """True if at least one series was compared and every verdict passed."""
        return bool(self.results) and all(r.passed for r in self.results)

    def to_json(self) -> dict:
        """Plain JSON: ``tolerance series statement trends plots pairings unmatched_series
        unmatched_runs skipped`` (``series``: the table's records; NaN -> null), and with
        extrapolation ``extrapolation``: its settings, ``series`` (the extrapolated rows, apart
        from the simulated range's), ``points``, ``fits`` and ``not_extrapolated``."""
        simulated = self.table if self.extrapolation is None else self.table[~self.table["extrapolated"]]
        pairings = [{"series_id": p.series_id, "run": p.run.name, "run_dir": str(p.run.path), "how": p.how,
                     "compared": list(p.compared), "differences": {k: list(v) for k, v in p.differences.items()}}
                    for p in self.matching]
        out = {"tolerance": self.tolerance, "series": _records(simulated), "statement": self.statement,
               "trends": self.trends, "plots": [str(p) for p in self.plots], "pairings": pairings,
               "unmatched_series": self.matching.unmatched_series,
               "unmatched_runs": self.matching.unmatched_runs, "skipped": self.skipped}
        if self.extrapolation is not None:
            out["extrapolation"] = {**self.extrapolation,
                                    "series": _records(self.table[self.table["extrapolated"]]),
                                    "points": [e.points_json() for e in self.extrapolated],
                                    "fits": [e.fit_json() for e in self.extrapolated],
                                    "not_extrapolated": self.not_extrapolated}
        return to_json(out)


def _records(table: pd.DataFrame) -> list[dict]:
    return table.astype(object).where(table.notna(), None).to_dict("records")


def compare(meas_csv, run_dirs, tolerance: float = DEFAULT_TOLERANCE, out_dir=None,
            series_map: dict | None = None, log_cycles: bool = True, extrapolate: str | None = None,
            first_cycle: float = accumulation.DEFAULT_FIRST_CYCLE, level: float = accumulation.LEVEL) -> Comparison:
    """Compare a measurement CSV with run folders (``srmgen compare``).

    Every paired series is compared for each quantity it measures; a
    series/quantity without a measured cycle in the simulated range is
    skipped and listed in :attr:`Comparison.skipped`.

    Parameters
    ----------
    meas_csv : path
        A CSV in the schema of :mod:`post.measurements`.
    run_dirs : sequence of path
        Complete run folders.
    tolerance : float
        Relative error allowed (0.10 = 10 %), see :func:`errors`.
    out_dir : path, optional
        Folder for the plots (one PNG per series x run x quantity); none
        are drawn without it.
    series_map : dict of str to path, optional
        {series_id: run_dir}, overriding the match by conditions.
    log_cycles : bool
        Draw N on a log axis (cycle 0 is then left out).
    extrapolate : str, optional
        An accumulation law (:data:`post.accumulation.LAWS`) or ``auto``:
        the measured points beyond the simulated cycles are compared with
        the law fitted to the runs, with its band (:func:`extrapolated_errors`),
        apart from the simulated range. None (default): nothing beyond.
    first_cycle : float
        First cycle the law is fitted from (the bedding-in before it is left out).
    level : float
        Coverage of the law's band.

    Raises
    ------
    InputError
        Of :func:`match`; ``run_dirs`` when none is given or no series is
        paired (the reasons listed); ``measurements.cycle`` when no pairing
        has a measured cycle in its simulated range (nor, with
        ``extrapolate``, beyond it); ``extrapolate``, ``first_cycle``,
        ``level`` out of their ranges.
    """
    tolerance = require_range("tolerance", tolerance, 0.0, None, lo_open=True)
    if extrapolate is not None:
        _check_extrapolation(extrapolate, first_cycle, level)
    table = measurements.load(meas_csv)
    run_dirs = list(run_dirs)
    if not run_dirs and not series_map:
        raise InputError("run_dirs", "no run folder given", ">= 1 complete run folder")
    matching = match(table, run_dirs, series_map)
    if not matching:
        why = "; ".join(f"{sid}: {reason}" for sid, reason in matching.unmatched_series.items())
        raise InputError("run_dirs", f"no run matches any measured series ({why})",
                         "runs whose loading and material agree with a series, or a series map")
    results, skipped = [], {}
    for pairing in matching:
        for quantity in sorted(set(pairing.measured["quantity"])):
            try:
                results.append(errors(pairing, quantity, tolerance))
            except InputError as exc:
                if exc.field != "measurements.cycle":
                    raise
                skipped[f"{pairing.series_id}/{pairing.run.name}/{quantity}"] = exc.problem
    beyond, not_beyond = ([], {}) if extrapolate is None else extrapolate_all(matching, extrapolate, tolerance,
                                                                              first_cycle, level)
    if not results and not beyond:
        raise InputError("measurements.cycle", "no paired series has a measured cycle within its simulated "
                         f"cycles ({'; '.join(skipped.values())})", "measured cycles the simulation reached")
    found = trends(results)
    plots = draw_all(results, Path(out_dir), log_cycles) if out_dir is not None else []
    text = statement(results, found, matching, skipped)
    if extrapolate is None:
        return Comparison(results_table(results), results, text, found, plots, matching, skipped, tolerance)
    if out_dir is not None:
        plots += [draw_extrapolated(e, Path(out_dir) / _extrapolated_file_name(e), log_cycles) for e in beyond]
    table = pd.concat([results_table(results).assign(extrapolated=False), extrapolated_table(beyond)],
                      ignore_index=True)
    settings = {"law": extrapolate, "first_cycle": float(first_cycle), "level": float(level)}
    return Comparison(table, results, f"{text} {extrapolation_statement(beyond, not_beyond, settings)}", found,
                      plots, matching, skipped, tolerance, settings, beyond, not_beyond)


def results_table(results: list[SeriesError]) -> pd.DataFrame:
    """One row per result and phase (columns: see :attr:`Comparison.table`)."""
    rows = [{"series_id": r.series_id, "run": r.run, "quantity": r.quantity, **r.phases[phase].__dict__,
             "n_measured": r.n_measured, "n_usable": r.n_usable, "n_in_band": r.n_in_band,
             "split_cycle": r.split_cycle, "tolerance": r.tolerance}
            for r in results for phase in PHASES]
    return pd.DataFrame(rows)


# ------------------------------------------------------------------ words
def statement(results: list[SeriesError], found: list[dict], matching: Matching, skipped: dict) -> str:
    """Where the model fails, its bias per quantity and the trends with the conditions, in sentences."""
    sentences = [_coverage(results, matching)]
    for quantity in sorted({r.quantity for r in results}):
        chosen = [r for r in results if r.quantity == quantity]
        sentences.append(_verdict(quantity, chosen))
        sentences.append(_bias(quantity, chosen))
        banded = [r for r in chosen if r.n_in_band is not None]
        if banded:
            inside, usable = sum(r.n_in_band for r in banded), sum(r.n_usable for r in banded)
            sentences.append(f"{_LABELS[quantity].capitalize()}: {inside} of {usable} measured points lie in the "
                             f"{100 * accumulation.LEVEL:.0f} % band of a new seed about the seed sets' mean.")
    sentences += [_trend_sentence(t) for t in found]
    if not found:
        sentences.append("No condition varies across three or more compared series, so no trend is fitted.")
    if matching.unmatched_series:
        sentences.append("Not paired: " + "; ".join(f"{k} ({v})" for k, v in matching.unmatched_series.items()) + ".")
    if matching.unmatched_runs:
        sentences.append("Runs not used: " + ", ".join(matching.unmatched_runs) + ".")
    if skipped:
        sentences.append("Skipped (no measured cycle in the simulated range): " + ", ".join(skipped) + ".")
    forced = sorted({p.series_id for p in matching if p.differences})
    if forced:
        sentences.append("Paired by the series map despite different conditions: " + ", ".join(forced) + ".")
    return " ".join(sentences)


def _coverage(results: list[SeriesError], matching: Matching) -> str:
    usable = sum(r.n_usable for r in results)
    total = sum(r.n_measured for r in results)
    last = max(p.run.last_cycle for p in matching)
    measured_to = max(float(p.measured["cycle"].max()) for p in matching)
    return (f"{len(results)} series/quantity comparisons over {len({r.run for r in results})} run(s); "
            f"{usable} of {total} measured points usable (the simulations reach cycle {last}, the measurements "
            f"cycle {measured_to:g}).")


def _verdict(quantity: str, chosen: list[SeriesError]) -> str:
    label = _LABELS[quantity]
    failed = [r for r in chosen if not r.passed]
    if not failed:
        return f"The {label} passes for all {len(chosen)} series (tolerance {100 * chosen[0].tolerance:g} %)."
    late = [r.series_id for r in failed if r.phases["late"].passed is False]
    last = [r.series_id for r in failed if r.phases["all"].last_rel_error > r.tolerance]
    parts = []
    if late:
        parts.append(f"in the late phase for {_names(late)}")
    if last:
        parts.append(f"at the last common cycle for {_names(last)}")
    passed = [r.series_id for r in chosen if r.passed]
    worst = max(failed, key=lambda r: r.phases["all"].max_rel_error)
    tail = f"; passes for {_names(passed)}" if passed else ""
    return (f"The {label} fails {' and '.join(parts)} (worst {worst.series_id}: max relative error "
            f"{100 * worst.phases['all'].max_rel_error:.0f} %){tail}.")


def _bias(quantity: str, chosen: list[SeriesError]) -> str:
    # the median, since one series with a near-zero measurement can swamp a mean
    bias = np.array([r.phases["all"].mean_rel_residual for r in chosen])
    return (f"The {_LABELS[quantity]} is under-predicted in {int((bias < 0).sum())} of {len(bias)} series and "
            f"over-predicted in {int((bias > 0).sum())} (median relative residual {100 * np.median(bias):+.0f} %).")


def _trend_sentence(t: dict) -> str:
    grows = "grows" if t["slope"] > 0 else "falls"
    strength = "clearly" if abs(t["correlation"]) >= CLEAR_TREND else "weakly"
    return (f"The relative residual (sim - meas) of the {_LABELS[t['quantity']]} {strength} {grows} with "
            f"{t['condition']} (slope {t['slope']:.3g} per unit, r = {t['correlation']:.2f}, "
            f"{t['n_series']} series).")


def _names(ids: list[str]) -> str:
    ids = list(dict.fromkeys(ids))
    return ids[0] if len(ids) == 1 else ", ".join(ids[:-1]) + " and " + ids[-1]


def main_text(comparison: Comparison) -> str:
    """The human output of ``srmgen compare``: one line per table row, then the statement and the plot paths."""
    table = comparison.table
    if comparison.extrapolation is not None:
        table = table[~table["extrapolated"]]
    lines = [f"{'series':<12} {'run':<34} {'quantity':<24} {'phase':<5} {'n':>3} {'rmse':>10} {'max rel':>8} "
             f"{'last rel':>8} {'mean res':>10}  verdict"]
    for row in table.itertuples():
        verdict = {True: "pass", False: "FAIL", None: "-"}[row.passed]
        lines.append(f"{row.series_id:<12} {row.run:<34} {row.quantity:<24} {row.phase:<5} {row.n_points:>3} "
                     f"{_num(row.rmse, '.3g'):>10} {_pct(row.max_rel_error):>8} {_pct(row.last_rel_error):>8} "
                     f"{_num(row.mean_residual, '+.3g'):>10}  {verdict}")
    if comparison.extrapolation is not None:
        lines += ["", *extrapolated_lines(comparison)]
    lines += ["", comparison.statement]
    if comparison.plots:
        lines += ["", "Plots:"] + [f"  {p}" for p in comparison.plots]
    return "\n".join(lines)


def _num(value: float, spec: str) -> str:
    return "-" if value is None or not math.isfinite(value) else format(value, spec)


def _pct(value: float) -> str:
    return "-" if value is None or not math.isfinite(value) else f"{100 * value:.1f}%"


# ------------------------------------------------------------------ plots
def draw_all(results: list[SeriesError], out_dir: Path, log_cycles: bool) -> list[Path]:
    """One PNG per result, named ``<series>__<run>__<quantity>.png`` in ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    return [draw(r, out_dir / _file_name(r), log_cycles) for r in results]


def _file_name(result: SeriesError) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", f"{result.series_id}__{result.run}__{result.quantity}") + ".png"


def draw(result: SeriesError, path: Path, log_cycles: bool = True) -> Path:
    """Measured and simulated ``result.quantity`` (%) against N, residual (sim - meas, %) below.

    All measured points are drawn (hollow beyond the simulated range), the
    simulation per cycle, the interpolated values at the usable points, and
    the end of the early phase as a dotted line.
    """
    pairing = result.pairing
    measured = pairing.measured[pairing.measured["quantity"] == result.quantity]
    sim = pairing.run.cycles[["cycle", result.quantity]].dropna()
    if log_cycles:
        # log N has no place for the prepared specimen (N = 0)
        sim = sim[sim["cycle"] > 0]
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7, 6), sharex=True, gridspec_kw={"height_ratios": [3, 1.4]})
    usable = measured["cycle"].isin(result.points["cycle"])
    scale, unit = _SHOWN[result.quantity]
    top.plot(measured["cycle"][usable], scale * measured["value"][usable], "o", color="k", label="measured")
    top.plot(measured["cycle"][~usable], scale * measured["value"][~usable], "o", mfc="none", color="0.5",
             label="measured, beyond the simulation")
    top.plot(sim["cycle"], scale * sim[result.quantity], "-", color="tab:blue", lw=1.6,
             label=f"simulated ({result.run})" if pairing.run.spread is None else
             f"simulated, mean of {len(pairing.run.members)} seeds ({result.run})")
    if pairing.run.spread is not None:
        half = seed_band(pairing.run, result.quantity, sim["cycle"])
        top.fill_between(sim["cycle"], scale * (sim[result.quantity] - half), scale * (sim[result.quantity] + half),
                         color="tab:blue", alpha=0.2, label=f"{100 * accumulation.LEVEL:.0f} % band of a new seed")
    top.plot(result.points["cycle"], scale * result.points["simulated"], "x", color="tab:blue", ms=7,
             label="simulated at measured N")
    bottom.axhline(0, color="0.5", lw=0.8)
    bottom.plot(result.points["cycle"], scale * result.points["residual"], "s-", color="tab:red", ms=4)
    top.axvline(result.split_cycle, color="0.6", ls=":", lw=1, label="end of the early phase")
    bottom.axvline(result.split_cycle, color="0.6", ls=":", lw=1)
    for ax in (top, bottom):
        ax.grid(alpha=0.3)
        if log_cycles:
            ax.set_xscale("log")
    verdict = "pass" if result.passed else "FAIL"
    top.set_title(f"{result.series_id}: {_LABELS[result.quantity]} ({verdict}, "
                  f"{result.n_usable}/{result.n_measured} points usable)")
    top.set_ylabel(f"{_LABELS[result.quantity].capitalize()} ({unit})")
    top.legend(frameon=False, fontsize=8)
    bottom.set_ylabel(f"sim - meas ({unit})")
    bottom.set_xlabel("Number of load cycles N" + (" (log)" if log_cycles else ""))
    fig.tight_layout()
    return save(fig, path)
