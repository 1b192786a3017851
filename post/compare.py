"""Measured cyclic triaxial data against simulated run folders (``srmgen compare``).

:func:`compare` takes a measurement CSV and a list of run folders (or seed
sets) through every step, each usable alone:

* :func:`post.matching.match` pairs each measured series
  (:mod:`post.measurements`) with the run folders that simulate it
  (:mod:`post.simulated`), by the test conditions both sides report, or as
  a ``series_map`` says;
* :func:`post.misfit.errors` compares one paired series and quantity: the
  simulated per-cycle values are interpolated (linearly in N) at the
  measured cycles the simulation reached, and summarised as RMSE, relative
  errors and a pass/fail against a tolerance, overall and per phase;
  :func:`post.misfit.trends` fits the residual's trend against every
  condition that varies across the matched series;
* with ``extrapolate``, :mod:`post.extrapolation` compares the points
  beyond the simulated cycles with an accumulation law fitted to the runs;
* :mod:`post.statement` states in plain words where the model fails, and
  :mod:`post.comparison_plots` draws each comparison.

The result is a :class:`Comparison`; :func:`main_text` is its human output.
Strains and porosities are fractions (compression positive), cycles are
load-cycle numbers N; the error definitions are in :func:`post.misfit.errors`
and docs/compare.md.
"""
from __future__ import annotations

from dataclasses import dataclass
from dataclasses import field as dataclass_field
from pathlib import Path

import pandas as pd

from post import accumulation, extrapolation, measurements
from post.comparison_plots import draw_all
from post.matching import Matching, match
from post.misfit import DEFAULT_TOLERANCE, errors_all, records, results_table, trends
from post.rundir import to_json
from post.statement import extrapolated_lines, extrapolation_statement, statement, table_lines
from srmgen.errors import InputError, require_range


@dataclass
class Comparison:
    """The result of :func:`compare`.

    Attributes
    ----------
    table : pandas.DataFrame
        One row per series x run x quantity x phase (:data:`post.misfit.PHASES`), the
        fields of :class:`post.misfit.PhaseError` plus ``series_id run quantity
        n_measured n_usable split_cycle tolerance``.
    results : list of post.misfit.SeriesError
    statement : str
        Where the model fails, in words.
    trends : list of dict
        See :func:`post.misfit.trends`.
    plots : list of str
        PNG paths written.
    matching : post.matching.Matching
    skipped : dict
        ``"series/run/quantity"`` -> why it was not compared (no cycle overlap).
    tolerance : float
    extrapolation : dict or None
        With ``extrapolate``: ``law`` (as asked), ``first_cycle``, ``level``;
        the table then has a column ``extrapolated`` (True on the rows of
        :attr:`extrapolated`, phase ``extrapolated``). None without.
    extrapolated : list of post.extrapolation.Extrapolated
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
        out = {"tolerance": self.tolerance, "series": records(simulated), "statement": self.statement,
               "trends": self.trends, "plots": [str(p) for p in self.plots], "pairings": pairings,
               "unmatched_series": self.matching.unmatched_series,
               "unmatched_runs": self.matching.unmatched_runs, "skipped": self.skipped}
        if self.extrapolation is not None:
            out["extrapolation"] = {**self.extrapolation,
                                    "series": records(self.table[self.table["extrapolated"]]),
                                    "points": [e.points_json() for e in self.extrapolated],
                                    "fits": [e.fit_json() for e in self.extrapolated],
                                    "not_extrapolated": self.not_extrapolated}
        return to_json(out)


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
        Relative error allowed (0.10 = 10 %), see :func:`post.misfit.errors`.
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
        the law fitted to the runs, with its band
        (:func:`post.extrapolation.extrapolated_errors`), apart from the
        simulated range. None (default): nothing beyond.
    first_cycle : float
        First cycle the law is fitted from (the bedding-in before it is left out).
    level : float
        Coverage of the law's band.

    Raises
    ------
    InputError
        Of :func:`post.matching.match`; ``run_dirs`` when none is given or
        no series is paired (the reasons listed); ``measurements.cycle`` when no pairing
        has a measured cycle in its simulated range (nor, with
        ``extrapolate``, beyond it); ``extrapolate``, ``first_cycle``,
        ``level`` out of their ranges.
    """
    tolerance = require_range("tolerance", tolerance, 0.0, None, lo_open=True)
    if extrapolate is not None:
        extrapolation.check(extrapolate, first_cycle, level)
    table = measurements.load(meas_csv)
    run_dirs = list(run_dirs)
    if not run_dirs and not series_map:
        raise InputError("run_dirs", "no run folder given", ">= 1 complete run folder")
    matching = match(table, run_dirs, series_map)
    if not matching:
        why = "; ".join(f"{sid}: {reason}" for sid, reason in matching.unmatched_series.items())
        raise InputError("run_dirs", f"no run matches any measured series ({why})",
                         "runs whose loading and material agree with a series, or a series map")
    if extrapolate is not None:
        extrapolation.check_offered(extrapolate, matching)
    results, skipped = errors_all(matching, tolerance)
    beyond, not_beyond = ([], {}) if extrapolate is None else extrapolation.extrapolate_all(
        matching, extrapolate, tolerance, first_cycle, level)
    if not results and not beyond:
        raise InputError("measurements.cycle", "no paired series has a measured cycle within its simulated "
                         f"cycles ({'; '.join(skipped.values())})", "measured cycles the simulation reached")
    found = trends(results)
    plots = draw_all(results, beyond, Path(out_dir), log_cycles) if out_dir is not None else []
    text = statement(results, found, matching, skipped)
    if extrapolate is None:
        return Comparison(results_table(results), results, text, found, plots, matching, skipped, tolerance)
    table = pd.concat([results_table(results).assign(extrapolated=False),
                       extrapolation.extrapolated_table(beyond)], ignore_index=True)
    settings = {"law": extrapolate, "first_cycle": float(first_cycle), "level": float(level)}
    return Comparison(table, results, f"{text} {extrapolation_statement(beyond, not_beyond, settings)}", found,
                      plots, matching, skipped, tolerance, settings, beyond, not_beyond)


def main_text(comparison: Comparison) -> str:
    """The human output of ``srmgen compare``: one line per table row, then the statement and the plot paths."""
    table = comparison.table
    if comparison.extrapolation is not None:
        table = table[~table["extrapolated"]]
    lines = table_lines(table)
    if comparison.extrapolation is not None:
        lines += ["", *extrapolated_lines(comparison.extrapolated, comparison.extrapolation)]
    lines += ["", comparison.statement]
    if comparison.plots:
        lines += ["", "Plots:"] + [f"  {p}" for p in comparison.plots]
    return "\n".join(lines)
