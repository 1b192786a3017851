"""How far a simulation is from a measured series: errors per phase, the seed band, trends.

:func:`errors` compares one paired series (:class:`post.matching.Pairing`)
and quantity: the simulated per-cycle values are interpolated (linearly in
N) at the measured cycles the simulation reached, and summarised as RMSE,
relative errors and a pass/fail against a tolerance, overall and per phase
(:data:`PHASES`). :func:`trends` fits the residual against every condition
that varies across the compared series. Strains and porosities are
fractions, the resilient modulus MPa; the definitions are in :func:`errors`
and docs/compare.md.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from dataclasses import field as dataclass_field

import numpy as np
import pandas as pd
from scipy import stats

from post import accumulation, measurements
from post.matching import Pairing
from post.simulated import ALL_QUANTITIES, Simulation
from srmgen.errors import InputError, require_range

#: The early phase ends at this cycle, or at the middle of the common range if that comes first.
EARLY_CYCLES = 10.0
DEFAULT_TOLERANCE = 0.10
#: Relative errors divide by max(|measured|, this fraction of the series' largest |measured|), so a
#: value crossing zero (volumetric strain turning dilative) does not make them infinite.
RELATIVE_FLOOR = 0.01
PHASES = ("early", "late", "all")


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
    measured = measured_points(pairing, quantity)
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
                            relative_floor(measured), split)
    if pairing.run.spread is not None:
        points = with_seed_band(points, pairing.run, quantity)
    early, late = (phase_error(points[points["phase"] == p], p, tolerance) for p in ("early", "late"))
    overall = phase_error(points, "all", tolerance)
    verdict = overall.last_rel_error <= tolerance and (late.n_points == 0 or late.max_rel_error <= tolerance)
    overall = replace(overall, passed=bool(verdict))
    return SeriesError(pairing.series_id, pairing.run.name, quantity, tolerance, points, len(measured), float(split),
                       (float(lo), float(hi)), {"early": early, "late": late, "all": overall}, bool(verdict), pairing)


def errors_all(matching, tolerance: float = DEFAULT_TOLERANCE) -> tuple[list[SeriesError], dict]:
    """:func:`errors` for every pairing of ``matching`` (:class:`post.matching.Matching`) and quantity it measures.

    Returns
    -------
    (list of SeriesError, dict)
        The comparisons, and ``"series/run/quantity"`` -> why one was not made
        (no measured cycle in the simulated range).
    """
    results, skipped = [], {}
    for pairing in matching:
        for quantity in sorted(set(pairing.measured["quantity"])):
            try:
                results.append(errors(pairing, quantity, tolerance))
            except InputError as exc:
                if exc.field != "measurements.cycle":
                    raise
                skipped[f"{pairing.series_id}/{pairing.run.name}/{quantity}"] = exc.problem
    return results, skipped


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


def measured_points(pairing: Pairing, quantity: str) -> pd.DataFrame:
    """The series' rows of ``quantity``, by cycle.

    Raises
    ------
    InputError
        ``quantity`` unknown, or not measured in the series.
    """
    if quantity not in ALL_QUANTITIES:
        raise InputError("quantity", f"{quantity!r} is unknown", ", ".join(ALL_QUANTITIES))
    rows = pairing.measured[pairing.measured["quantity"] == quantity].sort_values("cycle")
    if rows.empty:
        have = sorted(set(pairing.measured["quantity"]))
        raise InputError("quantity", f"series {pairing.series_id} has no {quantity} points", ", ".join(have))
    return rows


def relative_floor(measured: pd.DataFrame) -> float:
    """Smallest denominator of the relative measures: :data:`RELATIVE_FLOOR` x the largest |value| of
    ``measured`` (rows of :func:`measured_points`, all of the series' points of one quantity)."""
    return RELATIVE_FLOOR * np.abs(measured["value"].to_numpy()).max()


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


def results_table(results: list[SeriesError]) -> pd.DataFrame:
    """One row per result and phase (columns: see :attr:`post.compare.Comparison.table`)."""
    rows = [{"series_id": r.series_id, "run": r.run, "quantity": r.quantity, **r.phases[phase].__dict__,
             "n_measured": r.n_measured, "n_usable": r.n_usable, "n_in_band": r.n_in_band,
             "split_cycle": r.split_cycle, "tolerance": r.tolerance}
            for r in results for phase in PHASES]
    return pd.DataFrame(rows)



def records(table: pd.DataFrame) -> list[dict]:
    """A table's rows as JSON records (NaN -> None)."""
    return table.astype(object).where(table.notna(), None).to_dict("records")
