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

import io
import re
from pathlib import Path

import numpy as np
import pandas as pd

from srmgen import inputfiles
from srmgen.errors import InputError, plain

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
MODES = ("strong", "weak")
#: What a value can be, in its stored unit, per quantity: (lo, hi, lo_open, hi_open). Plastic and
#: volumetric strain may be negative (extension, dilation); a resilient strain is an amplitude;
#: no strain reaches 100 % and a porosity lies strictly between 0 and 1; a modulus is positive;
#: a damping ratio is a fraction of the stored energy (a measured loop has a non-negative area).
VALUE_RANGES = {"plastic_axial_strain": (-1.0, 1.0, True, True), "volumetric_strain": (-1.0, 1.0, True, True),
                "resilient_axial_strain": (0.0, 1.0, False, True), "porosity": (0.0, 1.0, True, True),
                "resilient_modulus": (0.0, np.inf, True, True), "damping_ratio": (0.0, 1.0, False, True)}
_TOKENIZING = re.compile(r"Expected (\d+) fields in line (\d+), saw (\d+)")


def load(path: str | Path) -> pd.DataFrame:
    """Read and check a measurement CSV; values and uncertainties come back as fractions.

    Raises
    ------
    InputError
        Naming the column (and the first bad row) of any problem.
    """
    path = Path(path)
    text = inputfiles.read_text(path, "measurements", "an existing CSV file")
    try:
        table = pd.read_csv(io.StringIO(text), comment="#",
                            dtype={"series_id": str, "quantity": str, "unit": str, "mode": str})
    except (pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        raise InputError("measurements", f"{path} is not a readable CSV: {_parser_problem(exc)}",
                         "CSV with a header row, every row as many fields as the header") from None
    return validate(table)


def _parser_problem(exc: Exception) -> str:
    """pandas' tokenizer message, said as an editor would (lines count comments too)."""
    found = _TOKENIZING.search(str(exc))
    if found:
        want, line, saw = found.groups()
        return f"line {line} has {saw} fields, the header {want}"
    return str(exc)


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
    if out["series_id"].isna().any():
        raise InputError("measurements.series_id", f"row {_first(out['series_id'].isna())} has no series id",
                         "a name per row")
    _check_category(out, "quantity", QUANTITIES)
    _check_units(out)
    _check_category(out, "mode", MODES, allow_empty=True)
    for column in ("cycle", "value", "uncertainty", *NUMERIC_CONDITIONS):
        out[column] = _numeric(out, column)
    _check_positive(out, "cycle", allow_nan=False)
    if out["value"].isna().any():
        raise InputError("measurements.value", f"row {_first(out['value'].isna())} has no value", "a number")
    scale = [QUANTITY_UNITS[q][u] for q, u in zip(out["quantity"], out["unit"])]
    out["value"] = out["value"] * scale
    out["uncertainty"] = out["uncertainty"] * scale
    out["unit"] = out["quantity"].map(STORED_UNIT)
    _check_values(out)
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


def _check_category(table: pd.DataFrame, column: str, allowed: tuple[str, ...], allow_empty: bool = False) -> None:
    bad = ~table[column].isin(allowed)
    if allow_empty:
        bad &= table[column].notna()
    if bad.any():
        raise InputError(f"measurements.{column}", f"row {_first(bad)} has {plain(table[column][bad].iloc[0])}",
                         ", ".join(allowed) + (", or empty" if allow_empty else ""))


def _check_units(table: pd.DataFrame) -> None:
    bad = pd.Series([u not in QUANTITY_UNITS[q] for q, u in zip(table["quantity"], table["unit"])], index=table.index)
    if bad.any():
        quantity = table["quantity"][bad].iloc[0]
        raise InputError("measurements.unit", f"row {_first(bad)} has {plain(table['unit'][bad].iloc[0])} for {quantity}",
                         ", ".join(QUANTITY_UNITS[quantity]))


def _numeric(table: pd.DataFrame, column: str) -> pd.Series:
    """A column as numbers: empty cells are NaN ("not reported"); text and infinities are refused."""
    values = pd.to_numeric(table[column], errors="coerce")
    bad = values.isna() & table[column].notna()
    if bad.any():
        raise InputError(f"measurements.{column}", f"row {_first(bad)} is not a number: "
                         f"{plain(table[column][bad].iloc[0])}", "a finite number")
    infinite = np.isinf(values.to_numpy(dtype=float))
    if infinite.any():
        row = int(np.flatnonzero(infinite)[0])
        raise InputError(f"measurements.{column}", f"row {row + 2} is {plain(values.iloc[row])}", "a finite number")
    return values


def _check_positive(table: pd.DataFrame, column: str, allow_nan: bool) -> None:
    values = table[column]
    bad = (values <= 0) | (values.isna() & (not allow_nan))
    if bad.any():
        raise InputError(f"measurements.{column}", f"row {_first(bad)} is {plain(values[bad].iloc[0])}", "> 0")


def _check_values(table: pd.DataFrame) -> None:
    """Each value (in its stored unit by now) within what its quantity can be (:data:`VALUE_RANGES`)."""
    for quantity, (lo, hi, lo_open, hi_open) in VALUE_RANGES.items():
        rows = table["quantity"] == quantity
        value = table["value"]
        outside = rows & ((value <= lo if lo_open else value < lo) | (value >= hi if hi_open else value > hi))
        if outside.any():
            row = _first(outside)
            unit = "as a fraction" if STORED_UNIT[quantity] == "fraction" else f"in {STORED_UNIT[quantity]}"
            allowed = (f"{quantity} in {'(' if lo_open else '['}{plain(lo)}, {plain(hi)}{')' if hi_open else ']'}"
                       if np.isfinite(hi) else f"{quantity} {'>' if lo_open else '>='} {plain(lo)}")
            raise InputError("measurements.value", f"row {row} gives {quantity} {plain(value[outside].iloc[0])} "
                             f"({unit})", f"{allowed} {unit}")
