"""The figures of ``srmgen compare``: measured against simulated per series, quantity and run.

Two figures of one layout, the values against N above and the residual
below: :func:`draw` for the simulated range (:class:`post.misfit.SeriesError`),
:func:`draw_extrapolated` for the points beyond it against the fitted
accumulation law (:class:`post.extrapolation.Extrapolated`). Strains and
porosity are drawn in %, the resilient modulus in MPa.
"""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pandas as pd

from post import accumulation, measurements
from post.extrapolation import Extrapolated
from post.matching import Pairing
from post.misfit import SeriesError, seed_band
from post.plots import plt, save
from post.simulated import ALL_QUANTITIES, Simulation
from post.statement import LABELS

#: Plotted as: factor from the stored unit, axis unit.
_SHOWN = {q: (1.0, "MPa") if measurements.STORED_UNIT[q] == "MPa" else (100.0, "%") for q in ALL_QUANTITIES}


def draw_all(results: list[SeriesError], extrapolated: list[Extrapolated], out_dir: Path,
             log_cycles: bool) -> list[Path]:
    """One PNG per result, named ``<series>__<run>__<quantity>.png`` in ``out_dir``, then one per
    extrapolated comparison (``...__extrapolated.png``)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    return ([draw(r, out_dir / _file_name(r.series_id, r.run, r.quantity), log_cycles) for r in results]
            + [draw_extrapolated(e, out_dir / _file_name(e.series_id, e.run, e.quantity, "extrapolated"), log_cycles)
               for e in extrapolated])


def _file_name(*parts: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", "__".join(parts)) + ".png"


def draw(result: SeriesError, path: Path, log_cycles: bool = True) -> Path:
    """Measured and simulated ``result.quantity`` (%) against N, residual (sim - meas, %) below.

    All measured points are drawn (hollow beyond the simulated range), the
    simulation per cycle, the interpolated values at the usable points, and
    the end of the early phase as a dotted line.
    """
    pairing = result.pairing
    measured = _measured(pairing, result.quantity)
    sim = _simulated(pairing.run, result.quantity, log_cycles)
    fig, top, bottom = _axes()
    usable = measured["cycle"].isin(result.points["cycle"])
    scale, _ = _SHOWN[result.quantity]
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
    bottom.plot(result.points["cycle"], scale * result.points["residual"], "s-", color="tab:red", ms=4)
    verdict = "pass" if result.passed else "FAIL"
    return _finish(fig, top, bottom, result.quantity, log_cycles, path,
                   title=f"{result.series_id}: {LABELS[result.quantity]} ({verdict}, "
                         f"{result.n_usable}/{result.n_measured} points usable)",
                   residual="sim - meas", mark=(result.split_cycle, "end of the early phase"))


def draw_extrapolated(e: Extrapolated, path: Path, log_cycles: bool = True) -> Path:
    """The runs, the fitted law with its band out to the last measured cycle, and all measured points (%)."""
    scale, _ = _SHOWN[e.quantity]
    measured = _measured(e.pairings[0], e.quantity)
    lo = max(e.fit.first_cycle, 1.0)
    cycles = np.geomspace(lo, max(float(measured["cycle"].max()), e.simulated_to), 200)
    band = e.fit.predict(cycles, e.level)
    fig, top, bottom = _axes()
    for pairing in e.pairings:
        sim = _simulated(pairing.run, e.quantity, log_cycles)
        top.plot(sim["cycle"], scale * sim[e.quantity], "-", color="tab:blue", lw=1.2, alpha=0.8)
    top.plot([], [], "-", color="tab:blue", label=f"simulated ({len(e.pairings)} run(s))")
    top.fill_between(cycles, scale * band.lower, scale * band.upper, color="tab:orange", alpha=0.25,
                     label=f"{100 * e.level:g} % band")
    top.plot(cycles, scale * band.value, "--", color="tab:orange", lw=1.5, label=f"{e.fit.law} law (extrapolated)")
    inside = measured["cycle"] <= e.simulated_to
    top.plot(measured["cycle"][inside], scale * measured["value"][inside], "o", mfc="none", color="0.4",
             label="measured, simulated range")
    top.plot(e.points["cycle"], scale * e.points["measured"], "o", color="k", label="measured, extrapolated range")
    bottom.fill_between(cycles, scale * (band.lower - band.value), scale * (band.upper - band.value),
                        color="tab:orange", alpha=0.25)
    bottom.plot(e.points["cycle"], scale * e.points["residual"], "s", color="tab:red", ms=4)
    return _finish(fig, top, bottom, e.quantity, log_cycles, path,
                   title=f"{e.series_id}: {LABELS[e.quantity]}, extrapolated ({e.in_band}/{len(e.points)} in band)",
                   residual="law - meas", mark=(e.simulated_to, "end of the simulation"))


def _measured(pairing: Pairing, quantity: str) -> pd.DataFrame:
    """Every measured point of ``quantity`` in the series, in the table's order."""
    return pairing.measured[pairing.measured["quantity"] == quantity]


def _simulated(run: Simulation, quantity: str, log_cycles: bool) -> pd.DataFrame:
    """The run's cycles with a value of ``quantity``."""
    sim = run.cycles[["cycle", quantity]].dropna()
    # log N has no place for the prepared specimen (N = 0)
    return sim[sim["cycle"] > 0] if log_cycles else sim


def _axes():
    """A figure with the values above and the residual below, on one N axis."""
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7, 6), sharex=True, gridspec_kw={"height_ratios": [3, 1.4]})
    bottom.axhline(0, color="0.5", lw=0.8)
    return fig, top, bottom


def _finish(fig, top, bottom, quantity: str, log_cycles: bool, path: Path, title: str, residual: str,
            mark: tuple[float, str]) -> Path:
    """Mark the cycle ``mark`` (N, its label) on both axes, label them, and write the figure to ``path``."""
    unit = _SHOWN[quantity][1]
    cycle, label = mark
    top.axvline(cycle, color="0.6", ls=":", lw=1, label=label)
    bottom.axvline(cycle, color="0.6", ls=":", lw=1)
    for ax in (top, bottom):
        ax.grid(alpha=0.3)
        if log_cycles:
            ax.set_xscale("log")
    top.set_title(title)
    top.set_ylabel(f"{LABELS[quantity].capitalize()} ({unit})")
    top.legend(frameon=False, fontsize=8)
    bottom.set_ylabel(f"{residual} ({unit})")
    bottom.set_xlabel("Number of load cycles N" + (" (log)" if log_cycles else ""))
    fig.tight_layout()
    return save(fig, path)
