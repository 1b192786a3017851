"""The spec tests' base case and the effect tests' deck helpers, for conftest's fixtures and for the
child interpreters the effect tests start (which cannot take a fixture). No tests live here."""
import copy
from pathlib import Path

from srmgen import periodic, resolve, spec

DECKS = Path(__file__).resolve().parent.parent / "decks"

#: A small valid case (smoke resolution), changed one key at a time by the spec and effect tests.
BASE = {
    "name": "t", "cycles": 3, "seed": 7,
    "material": {"rock_content_percent": 30, "n0": 0.35},
    "loading": {"frequency_hz": 10, "confining_kpa": 200, "axial_amplitude_kpa": 50},
    "resolution": {"preset": "smoke"},
}


def resolved(effect_names, parameters=None):
    """:data:`BASE` with ``effect_names`` (and their ``parameters``), resolved."""
    data = copy.deepcopy(BASE)
    data["effects"] = effect_names
    if parameters:
        data["effect_parameters"] = parameters
    return resolve.resolve(spec.parse_spec(data, DECKS))


def matrix_line(text, name, phase="loading"):
    """A per-type-pair property as set for the loading (or, phase="prep", for the preparation)."""
    lines = [l for l in text.splitlines() if f"property/global {name} peratomtypepair" in l]
    line = lines[-1] if phase == "loading" else lines[0]
    values = [float(v) for v in line.split("peratomtypepair")[1].split()[1:]]
    return values


def assert_platen_covers_the_box(loading) -> None:
    """A periodic run's top platen is never narrower than the box (a gap at the seam lets grains
    out), and at most the first cycle's 10 % cap wider (``loading``: its history's loading rows)."""
    ratio = loading["platen_side_m"] / loading["lx_m"]
    assert ratio.min() >= 1.0
    assert ratio.max() <= 1.1 * (1 + periodic.REFIT_TOLERANCE)
