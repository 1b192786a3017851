"""A comparison in words: where the model fails, and the text table of ``srmgen compare``.

:func:`statement` says, per quantity, which series pass, where the others
fail and how the model is biased, then the trends with the conditions and
what stayed unpaired; :func:`extrapolation_statement` says the same of the
points beyond the simulated cycles. :func:`table_lines` and
:func:`extrapolated_lines` are the rows of the human output.
"""
from __future__ import annotations

import math

import numpy as np
import pandas as pd

from post import accumulation
from post.extrapolation import Extrapolated
from post.matching import Matching
from post.misfit import SeriesError

#: |correlation| from which a trend is called clear in the statement.
CLEAR_TREND = 0.7
#: Each quantity as the sentences and the plots name it.
LABELS = {"plastic_axial_strain": "plastic axial strain", "resilient_axial_strain": "resilient axial strain",
          "volumetric_strain": "volumetric strain", "porosity": "porosity",
          "resilient_modulus": "resilient modulus", "damping_ratio": "damping ratio"}


# ------------------------------------------------------------------ sentences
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
            sentences.append(f"{LABELS[quantity].capitalize()}: {inside} of {usable} measured points lie in the "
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
    label = LABELS[quantity]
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
    return (f"The {LABELS[quantity]} is under-predicted in {int((bias < 0).sum())} of {len(bias)} series and "
            f"over-predicted in {int((bias > 0).sum())} (median relative residual {100 * np.median(bias):+.0f} %).")


def _trend_sentence(t: dict) -> str:
    grows = "grows" if t["slope"] > 0 else "falls"
    strength = "clearly" if abs(t["correlation"]) >= CLEAR_TREND else "weakly"
    return (f"The relative residual (sim - meas) of the {LABELS[t['quantity']]} {strength} {grows} with "
            f"{t['condition']} (slope {t['slope']:.3g} per unit, r = {t['correlation']:.2f}, "
            f"{t['n_series']} series).")


def _names(ids: list[str]) -> str:
    ids = list(dict.fromkeys(ids))
    return ids[0] if len(ids) == 1 else ", ".join(ids[:-1]) + " and " + ids[-1]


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
            f"{e.fit.first_cycle:g} to {e.fit.last_cycle:g} of {e.fit.n_runs} run(s){shape}), the {LABELS[e.quantity]} "
            f"of {e.series_id} has {e.in_band} of {len(e.points)} measured points inside the "
            f"{100 * e.level:g} % band (N {e.points['cycle'].min():g} .. {e.points['cycle'].max():g}); relative error "
            f"at the last measured cycle {100 * e.errors.last_rel_error:.0f} %, "
            f"{'within' if e.passed else 'beyond'} the tolerance.")
    if settings["law"] == "auto":
        cells = sorted({cell for e in done for cell in e.cells})
        offered = {cell: [law for law, ok in accumulation.offered_for({cell}).items() if ok] for cell in cells}
        sentences.append("The law is the lowest AICc among those whose band held in the benchmark of the run's "
                         "cell (" + "; ".join(f"{cell}: {', '.join(laws) or 'none'}" for cell, laws in offered.items())
                         + ").")
    if why:
        sentences.append("Not extrapolated: " + "; ".join(f"{k} ({v})" for k, v in why.items()) + ".")
    return " ".join(sentences)


# ------------------------------------------------------------------ the text table
def table_lines(table: pd.DataFrame) -> list[str]:
    """The heading and one line per row of a comparison table (:attr:`post.compare.Comparison.table`,
    the simulated range's rows)."""
    lines = [_line("series", "run", "quantity", f"{'phase':<5} {'n':>3} {'rmse':>10}", "max rel", "last rel",
                   "mean res", "verdict")]
    for row in table.itertuples():
        verdict = {True: "pass", False: "FAIL", None: "-"}[row.passed]
        lines.append(_line(row.series_id, row.run, row.quantity,
                           f"{row.phase:<5} {row.n_points:>3} {_num(row.rmse, '.3g'):>10}", _pct(row.max_rel_error),
                           _pct(row.last_rel_error), _num(row.mean_residual, "+.3g"), verdict))
    return lines


def extrapolated_lines(done: list[Extrapolated], settings: dict) -> list[str]:
    """The extrapolated rows, under their own heading.

    ``settings``: ``law first_cycle level``, as :attr:`post.compare.Comparison.extrapolation`.
    """
    lines = [f"Extrapolated beyond the simulated cycles ({settings['law']}, fitted from cycle "
             f"{settings['first_cycle']:g}, {100 * settings['level']:g} % band):",
             _line("series", "runs", "quantity", f"{'law':<12} {'n':>3} {'in band':>7}", "max rel", "last rel",
                   "mean res", "verdict")]
    for e in done:
        verdict = "pass" if e.passed else "FAIL"
        lines.append(_line(e.series_id, e.run, e.quantity,
                           f"{e.fit.law:<12} {len(e.points):>3} {e.in_band:>3}/{len(e.points):<3}",
                           _pct(e.errors.max_rel_error), _pct(e.errors.last_rel_error),
                           _num(e.errors.mean_residual, "+.3g"), verdict))
    if not done:
        lines.append("  (none)")
    return lines


def _line(series, run, quantity, middle: str, max_rel, last_rel, mean_res, verdict) -> str:
    # one column layout for both tables: they differ only in the middle columns
    return (f"{series:<12} {run:<34} {quantity:<24} {middle} {max_rel:>8} {last_rel:>8} {mean_res:>10}  "
            f"{verdict}")


def _num(value: float, spec: str) -> str:
    return "-" if value is None or not math.isfinite(value) else format(value, spec)


def _pct(value: float) -> str:
    return _num(value, ".1%")
