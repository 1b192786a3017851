"""``srmgen diff A B``: what differs between two run folders.

Inputs are compared through the resolved specs (flattened to dotted keys)
and the hashes of every input file; outputs through ``summary.json`` and,
when present, ``metrics.json``: numbers side by side with their difference.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from . import runfolder
from .errors import InputError

OUTPUT_FILES = (runfolder.SUMMARY_FILE, runfolder.METRICS_FILE)


def flatten(data, prefix: str = "") -> dict[str, object]:
    """Nested mappings to ``{"a.b.c": value}``; lists stay values."""
    flat = {}
    for key, value in data.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            flat.update(flatten(value, name + "."))
        else:
            flat[name] = value
    return flat


@dataclass(frozen=True)
class Difference:
    key: str
    a: object
    b: object

    @property
    def delta(self):
        numbers = (int, float)
        if isinstance(self.a, numbers) and isinstance(self.b, numbers) and not isinstance(self.a, bool):
            return self.b - self.a
        return None


def _differences(a: dict, b: dict) -> list[Difference]:
    keys = sorted(set(a) | set(b))
    return [Difference(k, a.get(k), b.get(k)) for k in keys if a.get(k) != b.get(k)]


def _outputs(folder: Path) -> dict:
    values = {}
    for name in OUTPUT_FILES:
        path = folder / name
        if path.exists():      # a folder in its place is refused, not skipped
            values.update(flatten(runfolder.read_json(path), f"{Path(name).stem}."))
    return values


def _inputs(folder: Path) -> tuple[dict, dict]:
    """The flattened resolved spec and the input hashes of a run folder."""
    spec = flatten(runfolder.read_spec(folder).to_dict())
    hashes = runfolder.read_json(folder / runfolder.MANIFEST_FILE).get("input_hashes", {})
    if not isinstance(hashes, dict) or not all(isinstance(v, str) for v in hashes.values()):
        raise InputError("run folder", f"{folder / runfolder.MANIFEST_FILE}: input_hashes is not a table of file "
                         "hashes", "input_hashes = {file: sha256}, as srmgen generate writes it")
    return spec, hashes


def diff(a: str | Path, b: str | Path) -> dict[str, list[Difference]]:
    """Input and output differences between run folders ``a`` and ``b``."""
    a, b = Path(a), Path(b)
    for folder in (a, b):
        runfolder.status(folder)   # raises a clear error for a non-run folder
    (spec_a, hashes_a), (spec_b, hashes_b) = _inputs(a), _inputs(b)
    return {
        "inputs": _differences(spec_a, spec_b),
        "files": _differences(hashes_a, hashes_b),
        "outputs": _differences(_outputs(a), _outputs(b)),
    }
