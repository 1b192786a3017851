"""Measured points beyond the simulated cycles against an accumulation law fitted to the runs.

A DEM run reaches tens of cycles, a laboratory test thousands: the permanent
strains (:data:`EXTRAPOLATED_QUANTITIES`) measured beyond the last simulated
cycle are compared with the law of :mod:`post.accumulation` fitted to the
runs paired with the series (its seed replicates fitted together), and with
the law's band, apart from the simulated range (:mod:`post.misfit`).
Strains are fractions, cycles load-cycle numbers N.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from dataclasses import field as dataclass_field

import numpy as np
import pandas as pd

from post import accumulation
from post.misfit import (DEFAULT_TOLERANCE, PhaseError, measured_points, phase_error, records, relative_floor,
                         residual_table)
from srmgen.errors import InputError, require_range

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
        :func:`post.misfit.errors`, ``lower upper`` the law's band at ``level``.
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
    def cells(self) -> set:
        """The cell types of the runs behind the fit."""
        return cells_of(self.pairings)

    @property
    def in_band(self) -> int:
        return int(self.points["inside"].sum())

    @property
    def passed(self) -> bool:
        return bool(self.errors.passed)

    def points_json(self) -> dict:
        return {"series_id": self.series_id, "run": self.run, "quantity": self.quantity,
                "points": records(self.points)}

    def fit_json(self) -> dict:
        return {"series_id": self.series_id, "run": self.run, "quantity": self.quantity, "runs": list(self.runs),
                **self.fit.to_json(), "shakedown": None if self.shakedown is None else self.shakedown.to_json()}


def cells_of(pairings) -> set:
    """The cell types (``[specimen] cell``) of the runs behind ``pairings``."""
    return {m.cell for p in pairings for m in p.run.replicates}


def _no_law(cells, field: str = "extrapolate") -> InputError:
    return InputError(field, f"auto offers no law for the {' and '.join(sorted(cells))} cell: none held its "
                      f"90 % band in >= {accumulation.ADEQUATE_COVERAGE:.0%} of the later cycles in "
                      "benchmarks/bench_accumulation.py", "a law named explicitly: " + ", ".join(accumulation.LAWS))


def check(law, first_cycle, level) -> None:
    """Refuse an unknown ``law`` (:data:`EXTRAPOLATE_CHOICES`), ``first_cycle`` < 1 or ``level``
    outside (0, 1); whether ``auto`` has a law to choose depends on the runs (:func:`check_offered`)."""
    if law not in EXTRAPOLATE_CHOICES:
        raise InputError("extrapolate", f"{law!r} is unknown", ", ".join(EXTRAPOLATE_CHOICES))
    require_range("first_cycle", first_cycle, 1.0, None)
    require_range("level", level, 0.0, 1.0, lo_open=True, hi_open=True)


def check_offered(law, pairings) -> None:
    """Refuse ``auto`` when none of the paired runs' cells offers a law (before any series is fitted,
    so that a comparison of cylinder runs only is refused in one line, as before per-cell offers)."""
    if law != "auto":
        return
    cells = cells_of(pairings)
    if not any(any(accumulation.offered_for({cell}).values()) for cell in cells):
        raise _no_law(cells)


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
        As for :func:`post.compare.compare`.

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
    measured = measured_points(pairings[0], quantity)
    # a seed set's runs are replicates of their own: the law is fitted to each of them, not to their mean
    runs = [m.cycles[["cycle", quantity]].dropna() for pairing in pairings for m in pairing.run.replicates]
    last = max(float(r["cycle"].max()) for r in runs)
    beyond = measured[measured["cycle"] > last]
    if beyond.empty:
        raise InputError("measurements.cycle", f"series {pairings[0].series_id} {quantity}: no measured cycle beyond "
                         f"the simulated {last:g}", "measured cycles beyond the runs")
    data = [(r["cycle"].to_numpy(), r[quantity].to_numpy()) for r in runs]
    cells = cells_of(pairings)
    offered = accumulation.offered_for(cells)
    if law == "auto" and not any(offered.values()):
        raise _no_law(cells, "law")
    fitted = accumulation.fit(data, law, first_cycle, offered=offered)
    cycles, values = beyond["cycle"].to_numpy(), beyond["value"].to_numpy()
    band = fitted.predict(cycles, level)
    points = residual_table(cycles, values, band.value, relative_floor(measured), -np.inf)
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
