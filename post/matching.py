"""Which run folder simulates which measured series (:func:`match`).

A measured series (:mod:`post.measurements`) and a simulation
(:mod:`post.simulated`) are paired by the test conditions both report
(:data:`MATCH_CONDITIONS`, numbers within :data:`MATCH_RTOL`), or as a
``series_map`` says; what stays unpaired is kept with the reason.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from post import measurements
from post.simulated import Simulation, simulation
from srmgen.errors import InputError

#: Conditions that decide a default match (the specimen size is not one: DEM specimens are scaled down).
MATCH_CONDITIONS = ("frequency_hz", "sigma3_kpa", "sigma1_min_kpa", "sigma1_max_kpa", "mode",
                    "rock_content_percent", "n0")
#: Relative tolerance within which a numeric condition of a series and a run agree.
MATCH_RTOL = 0.02


def series_for_conditions(measured: pd.DataFrame, conditions: dict) -> tuple[list[str], dict[str, str]]:
    """The series whose conditions agree with ``conditions`` (as :func:`match` pairs them with a run),
    and for the others why not; before any run exists."""
    matched, unmatched = [], {}
    for sid, group in measured.groupby("series_id", sort=True):
        compared, differ = condition_differences(_series_conditions(group), conditions)
        if compared and not differ:
            matched.append(str(sid))
        else:
            unmatched[str(sid)] = _why(compared, differ)
    return matched, unmatched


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


def _series_conditions(group: pd.DataFrame) -> dict:
    """A series' conditions: those of its first row (the schema repeats them on every row)."""
    return group[list(measurements.CONDITIONS)].iloc[0].to_dict()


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
        conditions = _series_conditions(group)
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
