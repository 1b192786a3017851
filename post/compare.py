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

from post import measurements
from post.plots import plt, save
from post.rundir import compute, to_json
from srmgen import runfolder
from srmgen.runfolder import RunFolder
from srmgen.errors import InputError, require_range

QUANTITIES = measurements.QUANTITIES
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
           "volumetric_strain": "volumetric strain", "porosity": "porosity"}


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
        One row per processed cycle: ``cycle`` and the :data:`QUANTITIES`
        (fractions, NaN where the metrics have none, e.g. resilient strain at N = 0).
    """

    path: Path
    name: str
    conditions: dict
    cycles: pd.DataFrame

    @property
    def last_cycle(self) -> int:
        return int(self.cycles["cycle"].max())


def simulation(run_dir) -> Simulation:
    """Read a complete run folder: its conditions and per-cycle quantities.

    The metrics come from ``metrics.json`` if the folder was post-processed,
    else from :func:`post.rundir.compute` (a few seconds per run, cached).

    Raises
    ------
    InputError
        ``run folder``: not a directory, not a run folder, or not complete
        (a failed run is refused: its last cycles are not a test result).
    """
    run = RunFolder.open(run_dir, states=("complete",))
    metrics = _metrics(str(run.path.resolve()), (run.path / runfolder.STATUS_FILE).stat().st_mtime_ns)
    rows = [{"cycle": row["cycle"], **{q: row.get(q) for q in QUANTITIES}} for row in _cycles(metrics, run.path)]
    if not rows:
        raise InputError(_RUN_FIELD, f"{run.path} has no processed cycle", _RUN_ALLOWED)
    return Simulation(run.path, run.path.name, run_conditions(run), pd.DataFrame(rows).astype(float))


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
        and all(row.get(q) is None or isinstance(row.get(q), number) for q in QUANTITIES) for row in rows)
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
                           quantities=QUANTITIES) -> pd.DataFrame:
    """A run's per-cycle quantities as a measurement table (tidy schema), with noise.

    For twin experiments: a model run stands in for a laboratory test. Each
    value gets Gaussian noise of ``noise_rel`` times its magnitude, which is
    also written as its ``uncertainty``. The run's conditions fill the
    condition columns, so the table matches runs of the same case.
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
                                  "value": values, "unit": "fraction", "uncertainty": sd}))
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
        One of :data:`QUANTITIES`.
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
    early, late = (phase_error(points[points["phase"] == p], p, tolerance) for p in ("early", "late"))
    overall = phase_error(points, "all", tolerance)
    verdict = overall.last_rel_error <= tolerance and (late.n_points == 0 or late.max_rel_error <= tolerance)
    overall = replace(overall, passed=bool(verdict))
    return SeriesError(pairing.series_id, pairing.run.name, quantity, tolerance, points, len(measured), float(split),
                       (float(lo), float(hi)), {"early": early, "late": late, "all": overall}, bool(verdict), pairing)


def _measured(pairing: Pairing, quantity: str) -> pd.DataFrame:
    if quantity not in QUANTITIES:
        raise InputError("quantity", f"{quantity!r} is unknown", ", ".join(QUANTITIES))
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
    """

    table: pd.DataFrame
    results: list
    statement: str
    trends: list
    plots: list
    matching: Matching
    skipped: dict
    tolerance: float

    @property
    def passed(self) -> bool:
        """True if at least one series was compared and every verdict passed."""
        return bool(self.results) and all(r.passed for r in self.results)

    def to_json(self) -> dict:
        """Plain JSON: ``tolerance series statement trends plots pairings unmatched_series
        unmatched_runs skipped`` (``series``: the table's records; NaN -> null)."""
        records = self.table.astype(object).where(self.table.notna(), None).to_dict("records")
        pairings = [{"series_id": p.series_id, "run": p.run.name, "run_dir": str(p.run.path), "how": p.how,
                     "compared": list(p.compared), "differences": {k: list(v) for k, v in p.differences.items()}}
                    for p in self.matching]
        return to_json({"tolerance": self.tolerance, "series": records, "statement": self.statement,
                        "trends": self.trends, "plots": [str(p) for p in self.plots], "pairings": pairings,
                        "unmatched_series": self.matching.unmatched_series,
                        "unmatched_runs": self.matching.unmatched_runs, "skipped": self.skipped})


def compare(meas_csv, run_dirs, tolerance: float = DEFAULT_TOLERANCE, out_dir=None,
            series_map: dict | None = None, log_cycles: bool = True) -> Comparison:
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

    Raises
    ------
    InputError
        Of :func:`match`; ``run_dirs`` when none is given or no series is
        paired (the reasons listed); ``measurements.cycle`` when no pairing
        has a measured cycle in its simulated range.
    """
    tolerance = require_range("tolerance", tolerance, 0.0, None, lo_open=True)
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
    if not results:
        raise InputError("measurements.cycle", "no paired series has a measured cycle within its simulated "
                         f"cycles ({'; '.join(skipped.values())})", "measured cycles the simulation reached")
    found = trends(results)
    plots = draw_all(results, Path(out_dir), log_cycles) if out_dir is not None else []
    return Comparison(results_table(results), results, statement(results, found, matching, skipped), found,
                      plots, matching, skipped, tolerance)


def results_table(results: list[SeriesError]) -> pd.DataFrame:
    """One row per result and phase (columns: see :attr:`Comparison.table`)."""
    rows = [{"series_id": r.series_id, "run": r.run, "quantity": r.quantity, **r.phases[phase].__dict__,
             "n_measured": r.n_measured, "n_usable": r.n_usable, "split_cycle": r.split_cycle,
             "tolerance": r.tolerance}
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
    lines = [f"{'series':<12} {'run':<34} {'quantity':<24} {'phase':<5} {'n':>3} {'rmse':>10} {'max rel':>8} "
             f"{'last rel':>8} {'mean res':>10}  verdict"]
    for row in table.itertuples():
        verdict = {True: "pass", False: "FAIL", None: "-"}[row.passed]
        lines.append(f"{row.series_id:<12} {row.run:<34} {row.quantity:<24} {row.phase:<5} {row.n_points:>3} "
                     f"{_num(row.rmse, '.3g'):>10} {_pct(row.max_rel_error):>8} {_pct(row.last_rel_error):>8} "
                     f"{_num(row.mean_residual, '+.3g'):>10}  {verdict}")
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
    top.plot(measured["cycle"][usable], 100 * measured["value"][usable], "o", color="k", label="measured")
    top.plot(measured["cycle"][~usable], 100 * measured["value"][~usable], "o", mfc="none", color="0.5",
             label="measured, beyond the simulation")
    top.plot(sim["cycle"], 100 * sim[result.quantity], "-", color="tab:blue", lw=1.6, label=f"simulated ({result.run})")
    top.plot(result.points["cycle"], 100 * result.points["simulated"], "x", color="tab:blue", ms=7,
             label="simulated at measured N")
    bottom.axhline(0, color="0.5", lw=0.8)
    bottom.plot(result.points["cycle"], 100 * result.points["residual"], "s-", color="tab:red", ms=4)
    top.axvline(result.split_cycle, color="0.6", ls=":", lw=1, label="end of the early phase")
    bottom.axvline(result.split_cycle, color="0.6", ls=":", lw=1)
    for ax in (top, bottom):
        ax.grid(alpha=0.3)
        if log_cycles:
            ax.set_xscale("log")
    verdict = "pass" if result.passed else "FAIL"
    top.set_title(f"{result.series_id}: {_LABELS[result.quantity]} ({verdict}, "
                  f"{result.n_usable}/{result.n_measured} points usable)")
    top.set_ylabel(f"{_LABELS[result.quantity].capitalize()} (%)")
    top.legend(frameon=False, fontsize=8)
    bottom.set_ylabel("sim - meas (%)")
    bottom.set_xlabel("Number of load cycles N" + (" (log)" if log_cycles else ""))
    fig.tight_layout()
    return save(fig, path)
