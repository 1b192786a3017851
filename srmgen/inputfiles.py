"""Reading the text files srmgen is given: UTF-8 text, TOML and JSON, refused in one line.

Every file a user hands to srmgen (a case, a sieve curve, a campaign, a
measurement table) or that srmgen reads back from a run folder
(``status.json``, ``case.resolved.toml`` ...) goes through these readers,
so a missing file, a folder in its place, bytes that are not UTF-8, a
syntax error or a document of the wrong shape (a JSON list where an
object belongs) is an :class:`~srmgen.errors.InputError` naming the field,
never a traceback.
"""
from __future__ import annotations

import json
import tomllib
from pathlib import Path

from .errors import InputError

JSON_OBJECT = "a JSON object, as srmgen writes it"


def read_text(path: str | Path, field: str, allowed: str) -> str:
    """The text of ``path``, decoded as UTF-8 (a leading byte-order mark is dropped).

    Parameters
    ----------
    path : str or Path
    field : str
        What the file is, as the error names it (``case``, ``status.json``).
    allowed : str
        What the file must be, for the error's allowed part.

    Raises
    ------
    InputError
        The file is missing, a folder, unreadable, or not UTF-8 (the first
        bad byte is named with its line and column).
    """
    data = read_bytes(path, field, allowed)
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        column = exc.start - (data.rfind(b"\n", 0, exc.start) + 1) + 1
        raise InputError(field, f"{path} is not UTF-8 text: byte 0x{data[exc.start]:02x} at line {line}, "
                         f"column {column}", f"{allowed}, saved as UTF-8") from None


def read_bytes(path: str | Path, field: str, allowed: str) -> bytes:
    """The bytes of ``path``; a missing file, a folder or a read error is an :class:`InputError`."""
    path = Path(path)
    if path.is_dir():
        raise InputError(field, f"{str(path)!r} is a folder, not a file", allowed)
    if not path.is_file():
        raise InputError(field, f"{str(path)!r} does not exist", allowed)
    try:
        return path.read_bytes()
    except OSError as exc:
        raise InputError(field, f"cannot read {path}: {exc.strerror or exc}", allowed) from None


def read_toml(path: str | Path, field: str, allowed: str = "a TOML file") -> dict:
    """The TOML document in ``path`` (always a table); syntax errors name their line."""
    text = read_text(path, field, allowed)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(field, f"{path} is not valid TOML: {exc}", allowed) from None


def read_json(path: str | Path, field: str | None = None, allowed: str = JSON_OBJECT) -> dict:
    """The JSON object in ``path``; ``field`` defaults to the file name (``status.json``).

    Raises
    ------
    InputError
        Not readable, not UTF-8, not JSON, or JSON of another shape than
        an object (a list, a string, a number).
    """
    path = Path(path)
    field = field or path.name
    text = read_text(path, field, allowed)
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(field, f"{path} is not valid JSON: {exc}", allowed) from None
    if not isinstance(data, dict):
        raise InputError(field, f"{path} holds a JSON {_json_kind(data)}, not an object", allowed)
    return data


def _json_kind(value) -> str:
    return {list: "list", str: "string", bool: "boolean", type(None): "null"}.get(type(value), "number")
