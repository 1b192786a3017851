"""The one error type for bad user input.

Every validation failure names the offending field and the range it must
lie in, so the CLI can print one line and exit with status 2.
"""
from __future__ import annotations

import math
import numbers


class InputError(ValueError):
    """Bad user input: a field, what is wrong with it, and what is allowed.

    Parameters
    ----------
    field : str
        Dotted name of the field as the user wrote it (``loading.frequency_hz``).
    problem : str
        What is wrong, including the offending value.
    allowed : str, optional
        The allowed range or set of values.

    Notes
    -----
    The CLI prints the error as one line, so line breaks in ``problem`` and
    ``allowed`` (a parser's message quoted in full) are folded into spaces.
    """

    def __init__(self, field: str, problem: str, allowed: str | None = None):
        self.field = field
        self.problem = _one_line(problem)
        self.allowed = None if allowed is None else _one_line(allowed)
        text = f"{field}: {self.problem}"
        if self.allowed:
            text += f" (allowed: {self.allowed})"
        super().__init__(text)


def _one_line(text) -> str:
    return " ".join(str(text).split())


def plain(value) -> str:
    """A value as a user would write it: ``-1`` (not ``np.int64(-1)``), ``2147483647`` (not ``2.14748e+09``).

    Integers, and floats with an integral value below 1e16, print as integers;
    other floats in their shortest exact form (``0.1``, ``1e-300``, ``nan``);
    strings quoted; anything else as ``repr``.
    """
    if isinstance(value, bool):
        return str(value).lower()          # as TOML and JSON write it
    if isinstance(value, numbers.Integral):
        return str(int(value))
    if isinstance(value, numbers.Real):
        number = float(value)
        if math.isfinite(number) and number.is_integer() and abs(number) < 1e16:
            return str(int(number))
        return repr(number)
    return repr(value)


def require_range(field: str, value: float, lo: float | None = None, hi: float | None = None,
                  lo_open: bool = False, hi_open: bool = False) -> float:
    """Return ``value`` as float if it is a finite number in the range, else raise :class:`InputError`.

    ``lo_open``/``hi_open`` make the bound strict. Only real numbers are
    numbers: a string (``"0.1"`` from a TOML file), a bool, NaN and an
    infinity are refused, whatever the bounds.
    """
    allowed = describe_range(lo, hi, lo_open, hi_open)
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InputError(field, f"{plain(value)} is not a number", allowed)
    number = float(value)
    if not math.isfinite(number):
        raise InputError(field, f"{plain(value)} is not a finite number", allowed)
    too_low = lo is not None and (number <= lo if lo_open else number < lo)
    too_high = hi is not None and (number >= hi if hi_open else number > hi)
    if too_low or too_high:
        raise InputError(field, f"{plain(value)} is out of range", allowed)
    return number


def describe_range(lo, hi, lo_open: bool = False, hi_open: bool = False) -> str:
    """``[1, 2147483647]``, ``> 0``, ``<= 100`` or ``any finite number``, bounds printed plainly."""
    if lo is not None and hi is not None:
        return f"{'(' if lo_open else '['}{plain(lo)}, {plain(hi)}{')' if hi_open else ']'}"
    if lo is not None:
        return f"{'>' if lo_open else '>='} {plain(lo)}"
    if hi is not None:
        return f"{'<' if hi_open else '<='} {plain(hi)}"
    return "any finite number"
