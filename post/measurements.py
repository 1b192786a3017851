"""Measured cyclic triaxial data in one tidy CSV schema.

One row per measured point::

    series_id, quantity, cycle, value, unit, uncertainty,
    frequency_hz, sigma3_kpa, sigma1_min_kpa, sigma1_max_kpa, mode,
    rock_content_percent, n0, diameter_mm, height_mm

``quantity`` is one of :data:`QUANTITIES`; ``unit`` is ``fraction`` or
``percent`` for strains, porosity and the damping ratio (values are stored
as fractions once loaded), ``MPa`` (or ``kPa``, ``GPa``; stored in MPa) for
the resilient modulus; ``uncertainty`` (same unit, one standard deviation)
may be empty.
The condition columns describe the test; each series must have one value
per condition (``mode`` may be empty when the stresses are given, and the
stresses may be empty when ``mode`` is given). Empty condition cells mean
"not reported".
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from srmgen.errors import InputError

#: What the dumps and the platens give per cycle.
DEFORMATION_QUANTITIES = ("plastic_axial_strain", "resilient_axial_strain", "volumetric_strain", "porosity")
#: What the cycle's stress-strain loop gives (:mod:`post.cyclic`).
CYCLIC_QUANTITIES = ("resilient_modulus", "damping_ratio")
QUANTITIES = DEFORMATION_QUANTITIES + CYCLIC_QUANTITIES
UNITS = {"fraction": 1.0, "percent": 0.01}
MODULUS_UNITS = {"MPa": 1.0, "kPa": 1e-3, "GPa": 1e3}
#: The units each quantity may be given in (factor to the stored unit) and the stored unit.
QUANTITY_UNITS = {**{q: UNITS for q in QUANTITIES if q != "resilient_modulus"}, "resilient_modulus": MODULUS_UNITS}
STORED_UNIT = {q: "MPa" if q == "resilient_modulus" else "fraction" for q in QUANTITIES}
REQUIRED = ("series_id", "quantity", "cycle", "value", "unit")
CONDITIONS = ("frequency_hz", "sigma3_kpa", "sigma1_min_kpa", "sigma1_max_kpa", "mode", "rock_content_percent",
              "n0", "diameter_mm", "height_mm")
OPTIONAL = ("uncertainty", *CONDITIONS)
NUMERIC_CONDITIONS = tuple(c for c in CONDITIONS if c != "mode")


def load(path: str | Path) -> pd.DataFrame:
    """Read and check a measurement CSV; values and uncertainties come back as fractions.

    Raises
    ------
    InputError
        Naming the column (and the first bad row) of any problem.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError("measurements", f"{str(path)!r} does not exist", "an existing CSV file")
    try:
        table = pd.read_csv(path, comment="#", dtype={"series_id": str, "quantity": str, "unit": str, "mode": str})
    except (pd.errors.ParserError, UnicodeDecodeError, pd.errors.EmptyDataError) as exc:
        raise InputError("measurements", f"{path} is not a readable CSV: {exc}", "CSV with a header row") from None
    return validate(table)


def validate(table: pd.DataFrame) -> pd.DataFrame:
    """Check a measurement table (schema above) and convert it to fractions."""
    missing = [c for c in REQUIRED if c not in table.columns]
    if missing:
        raise InputError(f"measurements.{missing[0]}", "column missing", "columns " + ", ".join(REQUIRED))
    unknown = sorted(set(table.columns) - set(REQUIRED) - set(OPTIONAL))
    if unknown:
        raise InputError(f"measurements.{unknown[0]}", "unknown column", ", ".join(REQUIRED + OPTIONAL))
    if table.empty:
        raise InputError("measurements", "no rows", ">= 1 measured point")
    out = table.copy()
    for column in OPTIONAL:
        if column not in out.columns:
            out[column] = np.nan if column != "mode" else None
    _check_category(out, "quantity", QUANTITIES)
    _check_units(out)
    for column in ("cycle", "value", "uncertainty", *NUMERIC_CONDITIONS):
        out[column] = _numeric(out, column)
    _check_positive(out, "cycle", allow_nan=False)
    if out["value"].isna().any():
        raise InputError("measurements.value", f"row {_first(out['value'].isna())} has no value", "a number")
    scale = [QUANTITY_UNITS[q][u] for q, u in zip(out["quantity"], out["unit"])]
    out["value"] = out["value"] * scale
    out["uncertainty"] = out["uncertainty"] * scale
    out["unit"] = out["quantity"].map(STORED_UNIT)
    if (out["uncertainty"] < 0).any():
        raise InputError("measurements.uncertainty", f"row {_first(out['uncertainty'] < 0)} is negative", ">= 0")
    for column in ("frequency_hz", "sigma3_kpa", "diameter_mm", "height_mm"):
        _check_positive(out, column, allow_nan=True)
    bad_rock = ~out["rock_content_percent"].between(0, 100) & out["rock_content_percent"].notna()
    if bad_rock.any():
        raise InputError("measurements.rock_content_percent", f"row {_first(bad_rock)} is outside 0..100", "0..100")
    bad_n0 = ~out["n0"].between(0, 1, inclusive="neither") & out["n0"].notna()
    if bad_n0.any():
        raise InputError("measurements.n0", f"row {_first(bad_n0)} is outside (0, 1)", "(0, 1)")
    for column in CONDITIONS:
        per_series = out.groupby("series_id")[column].nunique(dropna=True)
        if (per_series > 1).any():
            raise InputError(f"measurements.{column}", f"series {per_series.idxmax()!r} has several values",
                             "one value per series")
    duplicated = out.duplicated(["series_id", "quantity", "cycle"])
    if duplicated.any():
        raise InputError("measurements.cycle", f"row {_first(duplicated)} repeats a (series, quantity, cycle)",
                         "one value per series, quantity and cycle")
    return out.sort_values(["series_id", "quantity", "cycle"]).reset_index(drop=True)


def conditions(table: pd.DataFrame) -> pd.DataFrame:
    """One row per series with its test conditions."""
    return table.groupby("series_id")[list(CONDITIONS)].first()


def _first(mask: pd.Series) -> int:
    # +2: one for the header line, one for 1-based numbering as an editor shows it
    return int(np.flatnonzero(mask.to_numpy())[0]) + 2


def _check_category(table: pd.DataFrame, column: str, allowed: tuple[str, ...]) -> None:
    bad = ~table[column].isin(allowed)
    if bad.any():
        raise InputError(f"measurements.{column}", f"row {_first(bad)} has {table[column][bad].iloc[0]!r}",
                         ", ".join(allowed))


def _check_units(table: pd.DataFrame) -> None:
    bad = pd.Series([u not in QUANTITY_UNITS[q] for q, u in zip(table["quantity"], table["unit"])], index=table.index)
    if bad.any():
        quantity = table["quantity"][bad].iloc[0]
        raise InputError("measurements.unit", f"row {_first(bad)} has {table['unit'][bad].iloc[0]!r} for {quantity}",
                         ", ".join(QUANTITY_UNITS[quantity]))


def _numeric(table: pd.DataFrame, column: str) -> pd.Series:
    values = pd.to_numeric(table[column], errors="coerce")
    bad = values.isna() & table[column].notna()
    if bad.any():
        raise InputError(f"measurements.{column}", f"row {_first(bad)} is not a number: {table[column][bad].iloc[0]!r}",
                         "a number")
    return values


def _check_positive(table: pd.DataFrame, column: str, allow_nan: bool) -> None:
    values = table[column]
    bad = (values <= 0) | (values.isna() & (not allow_nan))
    if bad.any():
        raise InputError(f"measurements.{column}", f"row {_first(bad)} is {values[bad].iloc[0]!r}", "> 0")
