"""The compiled row parser of post.fastparse gives exactly the doubles Python's float() gives.

These tests feed rows of text straight to the reader's internals (no dump
is needed for that); dumps written by LIGGGHTS itself are read in
test_post_readers.py.
"""
from __future__ import annotations

import io
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import post.fastparse as fastparse
import post.readers as readers


def parse(text: bytes, columns: list[str], rows: int):
    """Parse ``rows`` rows of ``text`` with the reader's stream and kernel; return (table, rows read, stopped)."""
    stream = readers._Stream(io.BytesIO(text))
    table = fastparse.Table(columns, rows, readers.INTEGER_COLUMNS)
    got, stopped = stream.read_rows(table)
    return table, got, stopped


def column(table, name: str) -> np.ndarray:
    return table.frame()[name].to_numpy()


def same_double(a: float, b: float) -> bool:
    return (math.isnan(a) and math.isnan(b)) or (a == b and math.copysign(1, a) == math.copysign(1, b))


def check_floats(words: list[bytes]) -> None:
    table, got, _ = parse(b"".join(w + b" \n" for w in words), ["x"], len(words))
    assert got == len(words)
    for word, value in zip(words, column(table, "x").tolist()):
        assert same_double(value, float(word)), (word, value, float(word))


finite = st.floats(allow_nan=False, allow_infinity=False)


@settings(max_examples=300, deadline=None)
@given(st.lists(finite, min_size=1, max_size=50),
       st.sampled_from(["%g", "%.6g", "%.17g", "%.16e", "%.3f", "%r", "%.20g", "%.12e"]))
def test_formatted_doubles_read_back_as_float_reads_them(values, fmt):
    words = [(repr(v) if fmt == "%r" else fmt % v).encode() for v in values]
    check_floats(words)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 10**19), st.integers(-345, 320), st.booleans()), min_size=1, max_size=50))
def test_decimal_strings_round_like_float(parts):
    """Mantissas of up to 20 digits over the whole exponent range, subnormals, overflow to inf."""
    check_floats([b"%s%de%d" % (b"-" if neg else b"", m, e) for m, e, neg in parts])


def test_hard_cases_and_specials():
    words = [b"0", b"-0", b"0.0", b"-0.000", b"1", b"+1", b".5", b"5.", b"1e0", b"1E+2", b"8.67362e-19",
             b"-4.33681e-19", b"4.9e-324", b"2.4703282292062327e-324", b"2.4703282292062328e-324",
             b"2.2250738585072011e-308", b"2.2250738585072014e-308", b"1.7976931348623157e308",
             b"1.7976931348623159e308", b"1e400", b"-1e-400", b"9007199254740993", b"9007199254740995",
             b"123456789012345678901234567890", b"0.000000000000000000000000000001", b"nan", b"-nan",
             b"inf", b"-inf", b"1e22", b"1e23", b"3.0e-22", b"3.0e-23"]
    check_floats(words)


def test_integer_columns_keep_int64():
    text = b"1 2 0.5 \n-3 4 1.5 \n7 1e3 2 \n9223372036854775807 5.6 3 \n"
    table, got, _ = parse(text, ["id", "type", "x"], 4)
    assert got == 4
    frame = table.frame()
    assert frame["id"].dtype == np.int64 and frame["type"].dtype == np.int64 and frame["x"].dtype == np.float64
    assert frame["id"].tolist() == [1, -3, 7, 2**63 - 1]
    assert frame["type"].tolist() == [2, 4, 1000, 6]  # written as floats: rounded, as before
    assert frame["x"].tolist() == [0.5, 1.5, 2.0, 3.0]


def test_whitespace_layouts_and_extra_fields():
    """Padded columns, tabs, CR-LF, missing trailing space and extra columns all read alike."""
    rows = [b"1 2.5 -3 \n", b"   2\t 0.25    7\r\n", b"3 1e-3 8 99 100\n", b"4 5 6\n"]
    table, got, stopped = parse(b"".join(rows), ["id", "x", "y"], 4)
    assert (got, stopped) == (4, False)
    assert column(table, "x").tolist() == [2.5, 0.25, 1e-3, 5.0]
    assert column(table, "y").tolist() == [-3.0, 7.0, 8.0, 6.0]


def test_a_line_that_is_not_a_row_stops_the_parser():
    table, got, stopped = parse(b"1 2 \n2 3 \nITEM: TIMESTEP\n5\n", ["id", "x"], 4)
    assert (got, stopped) == (2, True)
    table, got, stopped = parse(b"1 2 \n2\n3 4 \n", ["id", "x"], 3)
    assert (got, stopped) == (1, True)


def test_unreadable_field_names_its_column_and_row():
    with pytest.raises(ValueError, match=r"'1\.5x'.*column 'x', row 2"):
        parse(b"1 2 \n2 1.5x \n", ["id", "x"], 2)
    with pytest.raises(ValueError, match="0x10"):
        parse(b"1 0x10 \n", ["id", "x"], 1)  # C's strtod would take hex; float() does not


def test_rows_across_tiny_buffers_and_many_slow_fields(monkeypatch):
    """Buffers smaller than a line grow; a full list of slow fields is emptied and parsing resumes."""
    monkeypatch.setattr(fastparse, "_SLOW_FIELDS", 3)
    rng = np.random.default_rng(5)
    values = rng.standard_normal((200, 4)) * 10.0 ** rng.integers(-40, 40, (200, 4))
    words = [[b"%.25g" % v if k % 3 else b"%.17g" % v for k, v in enumerate(row)] for row in values]
    words[7][2] = b"nan"
    text = b"".join(b"%d " % (r + 1) + b" ".join(row) + b" \n" for r, row in enumerate(words))
    for chunk in (7, 97, 1 << 16):
        monkeypatch.setattr(readers, "_CHUNK_BYTES", chunk)
        table, got, stopped = parse(text, ["id", "a", "b", "c", "d"], len(words))
        assert (got, stopped) == (200, False)
        assert column(table, "id").tolist() == list(range(1, 201))
        for k, name in enumerate("abcd"):
            for word, value in zip((row[k] for row in words), column(table, name).tolist()):
                assert same_double(value, float(word))
