"""The one error type for bad user input.

Every validation failure names the offending field and the range it must
lie in, so the CLI can print one line and exit with status 2.
"""
from __future__ import annotations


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
    """

    def __init__(self, field: str, problem: str, allowed: str | None = None):
        self.field = field
        self.problem = problem
        self.allowed = allowed
        text = f"{field}: {problem}"
        if allowed:
            text += f" (allowed: {allowed})"
        super().__init__(text)


def require_range(field: str, value: float, lo: float | None = None, hi: float | None = None,
                  lo_open: bool = False, hi_open: bool = False) -> float:
    """Return ``value`` as float if it lies in the range, else raise :class:`InputError`.

    ``lo_open``/``hi_open`` make the bound strict. NaN is always rejected.
    """
    allowed = _describe_range(lo, hi, lo_open, hi_open)
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise InputError(field, f"{value!r} is not a number", allowed) from None
    if isinstance(value, bool) or number != number:
        raise InputError(field, f"{value!r} is not a number", allowed)
    too_low = lo is not None and (number <= lo if lo_open else number < lo)
    too_high = hi is not None and (number >= hi if hi_open else number > hi)
    if too_low or too_high:
        raise InputError(field, f"{value!r} is out of range", allowed)
    return number


def _describe_range(lo, hi, lo_open, hi_open) -> str:
    if lo is not None and hi is not None:
        return f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
    if lo is not None:
        return f"{'>' if lo_open else '>='} {lo:g}"
    if hi is not None:
        return f"{'<' if hi_open else '<='} {hi:g}"
    return "any number"
