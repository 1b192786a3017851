"""A compiled parser of whitespace-separated numeric rows: the body of a LIGGGHTS text dump.

:func:`parse_lines` parses whole lines of a byte buffer in place, straight
into the int64 and float64 columns of a :class:`Table`, with one loop
compiled by numba; Python converts only the rare fields the loop cannot
convert exactly itself (over 18 digits, ``nan``, ``inf``). Every value is
the double Python's ``float()`` gives.

Kept rather than pandas' C parser because it wins on the same bodies
(issue 18: ``benchmarks/bench_readers.py``, 200 MB dump of a real LIGGGHTS
snapshot, two runs on a shared 2-core machine at load 11-15): 177 and 129
MB/s against 54 and 36 MB/s for ``pd.read_csv(sep=" ", engine="c")``
(3.3x, 3.6x) and 33 and 24 MB/s with ``sep=r"\\s+"`` (5.4x), 1.6-1.8x and
2.6-2.7x counting numba's one-off load (1.2-1.6 s per process).
Reading the file into a buffer, and what a row of a dump is, are left to
:mod:`post.readers`.
"""
from __future__ import annotations

from collections.abc import Callable, Collection, Sequence
from typing import NamedTuple

import numpy as np
import pandas as pd


class Table:
    """Output arrays of one block of rows, filled by the row kernel.

    Parameters
    ----------
    columns : sequence of str
        Name of each field of a row, in order.
    rows : int
        Number of rows the table holds.
    integer_columns : collection of str
        Names of the columns read as int64 (the others are float64).
    """

    def __init__(self, columns: Sequence[str], rows: int, integer_columns: Collection[str]):
        self.names = list(columns)
        self.rows = rows
        is_int = [name in integer_columns for name in self.names]
        self.kinds = np.array(is_int, dtype=np.int64)
        self.slots = np.zeros(len(self.names), dtype=np.int64)
        counts = [0, 0]
        for k, flag in enumerate(is_int):
            self.slots[k] = counts[flag]
            counts[flag] += 1
        self.floats = np.empty((counts[0], rows), dtype=np.float64)
        self.ints = np.empty((counts[1], rows), dtype=np.int64)
        #: Scratch list of the fields the kernel hands back: (start, length, column, row).
        self.slow = np.empty((max(_SLOW_FIELDS, len(self.names)), 4), dtype=np.int64)

    def convert_slow(self, data: np.ndarray, slow: np.ndarray, count: int) -> None:
        """Convert the fields the kernel left to Python (over 18 digits, nan, inf)."""
        for start, length, column, row in slow[:count].tolist():
            text = data[start:start + length].tobytes()
            slot = self.slots[column]
            try:
                if self.kinds[column]:
                    try:
                        self.ints[slot, row] = int(text)
                    except ValueError:
                        self.ints[slot, row] = np.rint(float(text))
                else:
                    self.floats[slot, row] = float(text)
            except (ValueError, OverflowError):
                raise ValueError(f"cannot read {text!r} in column {self.names[column]!r}, "
                                 f"row {row + 1}") from None

    def frame(self) -> pd.DataFrame:
        source = {0: self.floats, 1: self.ints}
        return pd.DataFrame({name: source[kind][slot]
                             for name, kind, slot in zip(self.names, self.kinds.tolist(), self.slots.tolist())},
                            copy=False)


def parse_lines(data: np.ndarray, pos: int, limit: int, row: int, table: Table) -> tuple[int, int, int]:
    """Run the kernel over the whole lines ``data[pos:limit]`` as rows ``row, row + 1, ...`` of ``table``.

    Returns the kernel's ``(row, pos, status)`` once it stops for another
    reason than a full list of slow fields.
    """
    compiled = _compiled()
    slow = table.slow
    while True:
        row, pos, count, status = compiled.rows(data, pos, limit, table.kinds, table.slots, table.floats,
                                                table.ints, row, slow, compiled.powers)
        table.convert_slow(data, slow, count)
        if status != FULL:
            return row, pos, status


#: Status codes of the row kernel: all rows read, more text needed, the list of slow fields full, and
#: a line that is not a row (too few fields, or ``ITEM:``).
DONE, NEED_DATA, FULL, NOT_A_ROW = 0, 1, 2, 3
#: Fields per call that the kernel may hand back to Python (see Table.convert_slow).
_SLOW_FIELDS = 4096
#: Exact powers of ten: every 10**k with k <= 22 is a double, so m * 10**k (m <= 2**53) rounds once.
_POW10 = np.array([float(10 ** k) for k in range(23)])
#: Decimal exponents covered by the 128-bit powers of five (beyond them a double is 0 or inf).
_Q_MIN, _Q_MAX = -342, 308


def _powers_of_five() -> np.ndarray:
    """128-bit approximations of 5**q, q in [_Q_MIN, _Q_MAX], as rows (high word, low word).

    Each is normalised so that its top bit is bit 127: 5**q itself truncated
    for q >= 0, and a reciprocal rounded up for q < 0, as the Eisel-Lemire
    algorithm (Lemire, "Number parsing at a gigabyte per second", 2021)
    requires.
    """
    words = np.empty((_Q_MAX - _Q_MIN + 1, 2), dtype=np.uint64)
    for q in range(_Q_MIN, _Q_MAX + 1):
        if q >= 0:
            value = 5 ** q
        else:
            divisor = 5 ** -q
            bits = divisor.bit_length()
            value = (1 << (bits + 127 if q >= -17 else 2 * bits + 64)) // divisor + 1
        shift = value.bit_length() - 128
        value = value >> shift if shift >= 0 else value << -shift
        words[q - _Q_MIN] = value >> 64, value & 0xFFFFFFFFFFFFFFFF
    return words


def _multiply_64x64(a, b):  # pragma: no cover (compiled)
    """Full 128-bit product of two uint64 values, as (high word, low word)."""
    half = np.uint64(32)
    mask = np.uint64(0xFFFFFFFF)
    a_lo, a_hi = a & mask, a >> half
    b_lo, b_hi = b & mask, b >> half
    lo_lo = a_lo * b_lo
    hi_lo = a_hi * b_lo
    lo_hi = a_lo * b_hi
    middle = (lo_lo >> half) + (hi_lo & mask) + (lo_hi & mask)
    return (a_hi * b_hi + (hi_lo >> half) + (lo_hi >> half) + (middle >> half),
            (middle << half) | (lo_lo & mask))


def _leading_zeros(w):  # pragma: no cover (compiled)
    """Number of leading zero bits of a non-zero uint64."""
    count = 0
    for width in (32, 16, 8, 4, 2, 1):
        if w >> np.uint64(64 - width) == np.uint64(0):
            count += width
            w = w << np.uint64(width)
    return count


def _decimal_to_bits(w, q, powers):  # pragma: no cover (compiled)
    """IEEE bits of the double nearest to ``w * 10**q`` (``0 < w < 10**19``, uint64).

    The Eisel-Lemire algorithm: multiply the normalised mantissa by a
    128-bit power of five and keep the top 54 bits; with at most 19 digits
    the 128-bit product always decides the rounding (Mushtak and Lemire,
    "Fast number parsing without fallback", 2023).
    """
    if q < _Q_MIN:
        return np.uint64(0)
    if q > _Q_MAX:
        return np.uint64(0x7FF) << np.uint64(52)
    lz = _leading_zeros(w)
    w = w << np.uint64(lz)
    hi, lo = _multiply_64x64(w, powers[q - _Q_MIN, 0])
    if hi & np.uint64(0x1FF) == np.uint64(0x1FF):  # the low 9 bits might carry: refine with the next word
        carry_hi, _ = _multiply_64x64(w, powers[q - _Q_MIN, 1])
        lo = lo + carry_hi
        if carry_hi > lo:
            hi = hi + np.uint64(1)
    upper = np.int64(hi >> np.uint64(63))
    shift = np.uint64(upper + 9)
    mantissa = hi >> shift
    power2 = (((152170 + 65536) * q) >> 16) + 63 + upper - lz + 1023
    one = np.uint64(1)
    if power2 <= 0:  # subnormal
        if 1 - power2 >= 64:
            return np.uint64(0)
        mantissa = mantissa >> np.uint64(1 - power2)
        mantissa = (mantissa + (mantissa & one)) >> one
        return mantissa | (np.uint64(0 if mantissa < (one << np.uint64(52)) else 1) << np.uint64(52))
    if (lo <= one and -4 <= q <= 23 and mantissa & np.uint64(3) == one
            and mantissa << shift == hi):  # exactly halfway: round to even
        mantissa = mantissa & ~one
    mantissa = (mantissa + (mantissa & one)) >> one
    if mantissa >= np.uint64(2) << np.uint64(52):
        mantissa = one << np.uint64(52)
        power2 += 1
    if power2 >= 0x7FF:
        return np.uint64(0x7FF) << np.uint64(52)
    return (mantissa & ~(one << np.uint64(52))) | (np.uint64(power2) << np.uint64(52))


def _parse_rows(data, pos, limit, kinds, slots, floats, ints, row, slow, powers):  # pragma: no cover (compiled)
    """Parse whitespace-separated rows of ``data[pos:limit]`` (whole lines) into ``floats``/``ints``.

    Compiled with numba (see :func:`_compiled`). A number is read as an
    integer mantissa ``m`` of at most 18 digits and a decimal exponent
    ``e``. For ``m <= 2**53`` and ``|e| <= 22``, ``m * 10**e`` is one
    correctly rounded operation (Clinger's fast path); other exponents go
    through :func:`_decimal_to_bits`. Either way the double is the one
    ``float()`` gives. Fields the loop cannot read (more digits, nan, inf,
    anything else) are recorded in ``slow`` as (start, length, column,
    row) for Python to convert. Integer columns take the mantissa directly
    when the field has no fraction or exponent, else the rounded value.

    Returns ``(row, pos, slow_count, status)``; status is DONE when all rows
    are read, NEED_DATA at ``limit``, FULL when ``slow`` is full, and
    NOT_A_ROW when the line at ``pos`` has too few fields or starts with
    ``ITEM:``.
    """
    ncols = kinds.shape[0]
    nrows = floats.shape[1]
    nslow = 0
    bits = np.zeros(1, dtype=np.uint64)
    as_float = bits.view(np.float64)
    while row < nrows:
        if pos >= limit:
            return row, pos, nslow, 1
        if nslow + ncols > slow.shape[0]:
            return row, pos, nslow, 2
        i = pos
        line_slow = nslow
        for k in range(ncols):
            c = data[i]
            while c == 32 or c == 9 or c == 13:
                i += 1
                c = data[i]
            if c == 10 or (c == 73 and data[i + 1] == 84):  # end of line, or "IT" of ITEM:
                return row, pos, line_slow, 3
            start = i
            neg = c == 45
            if c == 45 or c == 43:
                i += 1
                c = data[i]
            m = 0
            first_digit = i
            while c >= 48 and c <= 57:
                m = m * 10 + (c - 48)
                i += 1
                c = data[i]
            digits = i - first_digit
            e10 = 0
            if c == 46:
                i += 1
                c = data[i]
                first_decimal = i
                while c >= 48 and c <= 57:
                    m = m * 10 + (c - 48)
                    i += 1
                    c = data[i]
                e10 = first_decimal - i
                digits -= e10
            fast = 0 < digits <= 18
            if fast and (c == 101 or c == 69):  # exponent: sign, then at most 6 digits
                i += 1
                exp_sign = -1 if data[i] == 45 else 1
                i += data[i] == 45 or data[i] == 43
                first_digit = i
                ex = 0
                c = data[i]
                while c >= 48 and c <= 57:
                    ex = ex * 10 + (c - 48)
                    i += 1
                    c = data[i]
                fast = 0 < i - first_digit <= 6
                e10 += exp_sign * ex
            if c > 32:  # not a separator: something the fast path does not know
                fast = False
                while c > 32:
                    i += 1
                    c = data[i]
            if fast and kinds[k] == 1 and e10 == 0:
                ints[slots[k], row] = -m if neg else m
                continue
            if fast:
                if m == 0:
                    value = 0.0
                elif m <= 9007199254740992 and 0 <= e10 <= 22:
                    value = m * _POW10[e10]
                elif m <= 9007199254740992 and -22 <= e10 < 0:
                    value = m / _POW10[-e10]
                else:
                    bits[0] = _decimal_to_bits(np.uint64(m), e10, powers)
                    value = as_float[0]
                if neg:
                    value = -value
                if kinds[k] == 1:
                    ints[slots[k], row] = np.int64(np.rint(value))
                else:
                    floats[slots[k], row] = value
            else:
                slow[nslow, 0] = start
                slow[nslow, 1] = i - start
                slow[nslow, 2] = k
                slow[nslow, 3] = row
                nslow += 1
        c = data[i]
        while c != 10:  # fields past the named columns (LIGGGHTS' trailing space) are ignored
            i += 1
            c = data[i]
        pos = i + 1
        row += 1
    return row, pos, nslow, 0


class _Compiled(NamedTuple):
    rows: Callable  # _parse_rows
    powers: np.ndarray  # _powers_of_five()


_COMPILED: _Compiled | None = None


def _compiled() -> _Compiled:
    """The row kernel and its helpers compiled with numba, with the table of powers of five.

    Compiled on first use (numba is imported only then) and cached on disk,
    so later processes load the machine code instead of compiling. The
    module's names of the helpers that the kernel calls are rebound to
    their compiled versions, since numba resolves those calls through the
    module's globals.
    """
    global _COMPILED, _multiply_64x64, _leading_zeros, _decimal_to_bits
    if _COMPILED is None:
        import numba

        jit = numba.njit(cache=True, nogil=True, boundscheck=False)
        _multiply_64x64 = jit(_multiply_64x64)
        _leading_zeros = jit(_leading_zeros)
        _decimal_to_bits = jit(_decimal_to_bits)
        _COMPILED = _Compiled(jit(_parse_rows), _powers_of_five())
    return _COMPILED
