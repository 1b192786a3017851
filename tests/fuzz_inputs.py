"""Malformed inputs for every srmgen command and input file kind, made by code.

Each generator starts from a valid input (a case, a sieve curve, a campaign,
measurements, a LIGGGHTS dump, a run folder, an STL scan, command-line flags)
and breaks it in one place, so it knows the field the refusal must name.
Random choices (positions of bad bytes, magnitudes of out-of-range numbers)
come from generators seeded by the kind's name, so the same inputs are made
on every machine and every run.

:func:`execute` runs one input through :func:`srmgen.cli.main` in a fresh
folder and records what a user would see: the exit status, stdout, stderr,
an escaped exception (a traceback) and whether any file changed.
"""
from __future__ import annotations

import contextlib
import io
import math
import os
import random
import shutil
import traceback
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import tomli_w

REPO = Path(__file__).resolve().parent.parent
#: ``SRMGEN_LIGGGHTS`` (the documented override of the binary) points at a program that does nothing
#: and fails while an input runs: srmgen finds a binary (so it checks the input, which the runner does
#: after looking for one), and an input that gets as far as starting it was not refused; its run
#: fails at once and is reported as accepted (exit 1, files written), without a simulation.
NO_LIGGGHTS = "/bin/false"
REACHED_LIGGGHTS = "LIGGGHTS binary not found"
REFERENCE_RUN = REPO / "runs" / "reference" / "smoke"
ERROR_PREFIX = "srmgen: error: "
#: Lines of the last harness run's counts, printed at the end of the test session (tests/conftest.py).
SUMMARY: list[str] = []

#: Bytes that are never valid UTF-8 where they are put: a lone 0xff, a lead byte with a
#: bad continuation, Latin-1 "é" (what a Windows editor saves), a lone continuation byte,
#: a truncated 4-byte sequence.
BAD_UTF8 = (b"\xff", b"\xc3\x28", b"\xe9", b"\x80", b"\xf0\x9f\x98")


@dataclass(frozen=True)
class Case:
    """One malformed input.

    Attributes
    ----------
    command : str
        The srmgen subcommand it exercises.
    kind : str
        The input kind that is broken ("case TOML", "CLI flag", ...).
    name : str
        What was broken, for the report.
    argv : tuple of str
        The command line (without ``srmgen``).
    files : dict
        Relative path to bytes, written into the empty folder first; a value
        of None makes a directory; ``"@run"`` copies the reference run folder.
    field : str
        The field the one-line error must name.
    mentions : str
        Text the problem must contain as well (the broken file, where the
        field is a whole run folder), so that an error about something else
        of the same field does not pass for this one.
    """

    command: str
    kind: str
    name: str
    argv: tuple[str, ...]
    files: dict = field(default_factory=dict)
    field: str = ""
    mentions: str = ""

    @property
    def label(self) -> str:
        return f"{self.command} / {self.kind} / {self.name}"


# ------------------------------------------------------------------ valid seeds
CASE = {
    "name": "fz", "seed": 1, "cycles": 2,
    "material": {"gradation": "gradation_jinan.toml", "rock_content_percent": 30, "n0": 0.40, "max_size_mm": 10},
    "loading": {"frequency_hz": 10, "confining_kpa": 200, "axial_amplitude_kpa": 60},
    "specimen": {"diameter_mm": 50, "height_mm": 100},
    "resolution": {"target_particles": 400, "min_particle_mm": 1.0},
}
GRADATION_CSV = "size_mm,percent_passing\n0.075,4\n0.25,30\n1,45\n5,70\n10,85\n20,100\n"
GRADATION_TOML = "size_mm = [0.075, 0.25, 1, 5, 10, 20]\npercent_passing = [4, 30, 45, 70, 85, 100]\n"
CAMPAIGN = {"name": "fzc", "base": "case.toml", "grid": {"loading.frequency_hz": [5, 10]}}
MEAS_HEADER = ("series_id", "quantity", "cycle", "value", "unit", "uncertainty", "frequency_hz", "sigma3_kpa")
MEAS_ROWS = (
    ("A", "plastic_axial_strain", "1", "0.5", "percent", "0.1", "10", "200"),
    ("A", "plastic_axial_strain", "2", "0.7", "percent", "", "10", "200"),
    ("A", "resilient_axial_strain", "2", "0.1", "percent", "", "10", "200"),
    ("B", "porosity", "1", "0.35", "fraction", "", "10", "200"),
)
#: (dotted key, lo, hi, lo_open, hi_open, integer) of the case's numeric fields, as spec.py documents them.
CASE_NUMBERS = (
    ("cycles", 1, 100000, False, False, True),
    ("seed", 1, 2**31 - 1, False, False, True),
    ("material.rock_content_percent", 0, 100, False, False, False),
    ("material.n0", 0.1, 0.7, False, False, False),
    ("material.density_kg_m3", 500, 10000, False, False, False),
    ("material.max_size_mm", 5, 25, True, False, False),          # <= half the 50 mm diameter
    ("specimen.diameter_mm", 20, 1000, False, False, False),       # >= twice the 10 mm max size
    ("specimen.height_mm", 10, 2000, False, False, False),
    ("loading.frequency_hz", 0, 1000, True, False, False),
    ("loading.confining_kpa", 0, 1e5, True, False, False),
    ("loading.axial_amplitude_kpa", 0, 1e5, True, False, False),
    ("resolution.target_particles", 10, 10_000_000, False, False, True),
    ("resolution.min_particle_mm", 0.05, 50, True, True, False),
    ("resolution.timestep_s", 0, 1e-2, True, False, False),
    ("resolution.timestep_margin", 1, 100, False, False, False),
    ("contact.stone_stone.friction", 0, 10, False, False, False),
    ("contact.soil_wall.e_mpa", 0, 1e6, True, False, False),
    ("contact.soil_stone.k_ratio", 0, 100, True, False, False),
    ("contact.stone_wall.damping_ratio", 0, 1, True, False, False),
)


def toml_bytes(data: dict) -> bytes:
    return tomli_w.dumps(data).encode()


def with_key(data: dict, dotted: str, value) -> dict:
    """A deep copy of ``data`` with ``value`` at ``dotted`` (tables made as needed)."""
    import copy

    out = copy.deepcopy(data)
    *parents, leaf = dotted.split(".")
    node = out
    for part in parents:
        node = node.setdefault(part, {})
    node[leaf] = value
    return out


def without_key(data: dict, dotted: str) -> dict:
    import copy

    out = copy.deepcopy(data)
    *parents, leaf = dotted.split(".")
    node = out
    for part in parents:
        node = node[part]
    node.pop(leaf)
    return out


def csv_bytes(header, rows) -> bytes:
    return ("\n".join(",".join(r) for r in [header, *rows]) + "\n").encode()


def inject(rng: random.Random, data: bytes) -> bytes:
    """``data`` with one sequence of :data:`BAD_UTF8` inserted at a random line start or inside a line."""
    bad = rng.choice(BAD_UTF8)
    starts = [0] + [i + 1 for i, b in enumerate(data) if b == 0x0A and i + 1 < len(data)]
    pos = rng.choice(starts) if rng.random() < 0.5 else rng.randrange(len(data))
    # never split a multi-byte character of the valid text: it is all ASCII here
    return data[:pos] + bad + data[pos:]


def garbage(rng: random.Random, size: int = 200) -> bytes:
    """Random bytes with at least one 0xff, so they are never valid UTF-8 (nor TOML, CSV, JSON)."""
    body = bytes(rng.randrange(256) for _ in range(size))
    return body[: size // 2] + b"\xff" + body[size // 2:]


def out_of_range(rng: random.Random, lo, hi, lo_open: bool, hi_open: bool, integer: bool) -> list:
    """Values just outside and far outside ``[lo, hi]`` (or on an open bound)."""
    span = max(abs(hi - lo), 1.0)
    values = [lo if lo_open else lo - (1 if integer else span * rng.uniform(1e-3, 0.5)),
              hi if hi_open else hi + (1 if integer else span * rng.uniform(1e-3, 0.5)),
              -abs(hi) * 10 ** rng.randint(1, 6)]
    if integer:
        values = [int(round(v)) for v in values]
        values.append(2**62)
    else:
        values += [math.nan, math.inf]
    return values


def wrong_types(rng: random.Random, valid) -> list:
    """Values of the wrong TOML type for a numeric field: its string, a bool, a list, a table."""
    return [str(valid), rng.choice([True, False]), [valid], {"value": valid}]


# ------------------------------------------------------------------ generators
def case_toml() -> list[Case]:
    """Case files for ``generate`` (and, for a sample, ``run``, ``diagnose`` and ``calibrate``)."""
    rng = random.Random("case TOML")
    cases = []

    def add(name, data_or_bytes, field_name, command="generate"):
        content = data_or_bytes if isinstance(data_or_bytes, bytes) else toml_bytes(data_or_bytes)
        argv = {"generate": ("generate", "case.toml", "--out", "out"),
                "run": ("run", "case.toml", "--out", "out", "--quiet"),
                "diagnose": ("diagnose", "meas.csv", "case.toml", "--work-dir", "work"),
                "calibrate": ("calibrate", "meas.csv", "case.toml", "--effect", "cohesion", "--work-dir", "work")
                }[command]
        files = {"case.toml": content}
        if command in ("diagnose", "calibrate"):
            files["meas.csv"] = csv_bytes(MEAS_HEADER, MEAS_ROWS)
        cases.append(Case(command, "case TOML", name, argv, files, field_name))

    for key, lo, hi, lo_open, hi_open, integer in CASE_NUMBERS:
        valid = _get(CASE, key, 1 if integer else 0.5 * (lo + hi))
        for value in out_of_range(rng, lo, hi, lo_open, hi_open, integer):
            add(f"{key} = {value!r}", with_key(CASE, key, value), key)
        for value in wrong_types(rng, valid):
            add(f"{key} = {value!r}", with_key(CASE, key, value), key)
    # inside the documented ranges, but no deck can be made of them
    add("timestep_s = 1e-2 (unstable)", with_key(CASE, "resolution.timestep_s", 1e-2), "resolution.timestep_s")
    add("timestep_s = 1e-300 (steps overflow)", with_key(CASE, "resolution.timestep_s", 1e-300),
        "resolution.timestep_s")
    add("frequency_hz = 1e-300 (run 6.69e310)", with_key(CASE, "loading.frequency_hz", 1e-300),
        "loading.frequency_hz")
    add("frequency_hz = 1e-6 (steps per run overflow)", with_key(CASE, "loading.frequency_hz", 1e-6),
        "loading.frequency_hz")
    add("min_particle_mm 30 above max_size_mm 10", with_key(CASE, "resolution.min_particle_mm", 30.0),
        "resolution.min_particle_mm")
    add("min_particle_mm 10 = max_size_mm", with_key(CASE, "resolution.min_particle_mm", 10.0),
        "resolution.min_particle_mm")
    # names: the deck and folder names are ASCII
    for name in ("smöke", "名前", "has space", "", "a/b", "x" * 200, "tab\tname"):
        add(f"name = {name!r}", with_key(CASE, "name", name), "name")
    add("name = 3", with_key(CASE, "name", 3), "name")
    # effects
    for value, what in ((["cohesion", "cohesion"], "listed twice"), (["no_such_effect"], "unknown"),
                        ("cohesion", "a string"), ([1], "not names"), ([["cohesion"]], "nested")):
        add(f"effects {what}", with_key(CASE, "effects", value), "effects")
    with_cohesion = with_key(CASE, "effects", ["cohesion"])
    add("effect_parameters = 5", with_key(with_cohesion, "effect_parameters", 5), "effect_parameters")
    add("effect_parameters.cohesion = 5 (not a table)", with_key(with_cohesion, "effect_parameters.cohesion", 5),
        "effect_parameters.cohesion")
    with_rr = with_key(CASE, "effects", ["rolling_resistance"])
    add("effect_parameters.rolling_resistance = 5",
        with_key(with_rr, "effect_parameters.rolling_resistance", 5), "effect_parameters.rolling_resistance")
    for value in ("0.1", True, [0.1], math.nan, math.inf, -1.0, 1e6):
        add(f"rolling_resistance.coefficient = {value!r}",
            with_key(with_rr, "effect_parameters.rolling_resistance.coefficient", value),
            "effect_parameters.rolling_resistance.coefficient")
    add("unknown effect parameter", with_key(with_rr, "effect_parameters.rolling_resistance.colour", 1.0),
        "effect_parameters.rolling_resistance.colour")
    add("parameters of an effect not used", with_key(CASE, "effect_parameters.cohesion", {}),
        "effect_parameters.cohesion")
    # a case's own contact rows
    add("contact = 5", with_key(CASE, "contact", 5), "contact")
    add("unknown contact row", with_key(CASE, "contact.stone_rock", {"friction": 0.5}), "contact.stone_rock")
    add("contact row not a table", with_key(CASE, "contact.stone_stone", 0.8), "contact.stone_stone")
    add("unknown contact key", with_key(CASE, "contact.stone_stone.mu", 0.8), "contact.stone_stone.mu")
    # output
    for value in ([0], [3], "1", [1.5], [True], 1):
        add(f"output.dump_cycles = {value!r}", with_key(CASE, "output.dump_cycles", value), "output.dump_cycles")
    # loading styles
    lab = CASE["loading"]
    add("loading.mode = 'medium'", with_key(CASE, "loading", {"mode": "medium"}), "loading.mode")
    add("loading.mode = 1", with_key(CASE, "loading", {"mode": 1}), "loading.mode")
    add("mode with frequency", with_key(CASE, "loading", {"mode": "strong", "frequency_hz": 5}),
        "loading.frequency_hz")
    add("loading missing", without_key(CASE, "loading"), "loading")
    add("frequency missing", with_key(CASE, "loading", {k: v for k, v in lab.items() if k != "frequency_hz"}),
        "loading.frequency_hz")
    add("sigma1 without sigma3", with_key(CASE, "loading", {"frequency_hz": 5, "sigma1_kpa": 300}),
        "loading.sigma3_kpa")
    add("lab and roller style mixed", with_key(CASE, "loading.sigma1_kpa", 300), "loading.axial_amplitude_kpa")
    add("sigma1 below sigma3", with_key(CASE, "loading", {"frequency_hz": 5, "sigma1_kpa": 100, "sigma3_kpa": 200}),
        "loading.sigma1_kpa")
    add("sigma1_min above the peak", with_key(CASE, "loading", {"frequency_hz": 5, "sigma1_kpa": 300, "sigma3_kpa": 200,
                                                           "sigma1_min_kpa": 400}), "loading.sigma1_min_kpa")
    add("no stresses", with_key(CASE, "loading", {"frequency_hz": 5}), "loading")
    # the monotonic loading kind (issue 14)
    mono = with_key(without_key(CASE, "cycles"), "loading", {"kind": "monotonic", "confining_kpa": 50})
    mono_rng = random.Random("monotonic case TOML")     # its own: the other inputs stay as they were
    for key, lo, hi, lo_open in (("loading.axial_strain_percent", 1, 30, False),
                                 ("loading.strain_rate_per_s", 0, 10, True)):
        for value in out_of_range(mono_rng, lo, hi, lo_open, False, False):
            add(f"monotonic {key} = {value!r}", with_key(mono, key, value), key)
        for value in wrong_types(mono_rng, 1.0):
            add(f"monotonic {key} = {value!r}", with_key(mono, key, value), key)
    for value in ("static", 1, ["monotonic"]):
        add(f"loading.kind = {value!r}", with_key(CASE, "loading.kind", value), "loading.kind")
    add("monotonic with cycles", with_key(mono, "cycles", 2), "cycles")
    add("monotonic with frequency_hz", with_key(mono, "loading.frequency_hz", 5), "loading.frequency_hz")
    add("monotonic without sigma3", without_key(mono, "loading.confining_kpa"), "loading.confining_kpa")
    add("monotonic with sigma3 twice", with_key(mono, "loading.sigma3_kpa", 50), "loading.confining_kpa")
    add("cyclic with axial_strain_percent", with_key(CASE, "loading.axial_strain_percent", 12),
        "loading.axial_strain_percent")
    # inside its range, but the compression would not be quasi-static (inertial number >= 1e-3)
    add("monotonic strain_rate_per_s = 5 (inertial)", with_key(mono, "loading.strain_rate_per_s", 5.0),
        "loading.strain_rate_per_s")
    # resolution
    add("preset 'huge'", with_key(CASE, "resolution", {"preset": "huge"}), "resolution.preset")
    add("preset with explicit settings", with_key(CASE, "resolution.preset", "smoke"), "resolution.min_particle_mm")
    add("custom without a setting", with_key(CASE, "resolution", {"preset": "custom"}), "resolution")
    add("target_particles with coarse_graining", with_key(CASE, "resolution.coarse_graining", 2.0),
        "resolution.coarse_graining")
    add("too few particles to fill", with_key(CASE, "resolution.target_particles", 10), "resolution.target_particles")
    # gradation reference
    add("gradation file missing", with_key(CASE, "material.gradation", "nope.csv"), "material.gradation")
    add("gradation = 3", with_key(CASE, "material.gradation", 3), "material.gradation")
    add("inline gradation without percent_passing", with_key(CASE, "material.gradation", {"size_mm": [1, 2]}),
        "material.gradation.percent_passing")
    add("inline gradation of strings", with_key(CASE, "material.gradation",
                                                {"size_mm": ["a", "b"], "percent_passing": [1, 100]}),
        "material.gradation")
    add("inline gradation of booleans", with_key(CASE, "material.gradation",
                                                 {"size_mm": [1, 2], "percent_passing": [False, True]}),
        "material.gradation")
    # tables that are not tables; unknown keys
    for section, value in (("material", 3), ("loading", "strong"), ("specimen", [1, 2]), ("resolution", 2),
                           ("output", True)):
        add(f"{section} = {value!r}", with_key(CASE, section, value), section)
    for section in ("", "material", "loading", "specimen", "resolution", "output"):
        key = f"{section}.colour" if section else "colour"
        add(f"unknown key {key}", with_key(CASE, key, "red"), key)
    # the file itself
    valid = toml_bytes(CASE)
    for i in range(6):
        add(f"non-UTF-8 byte #{i}", inject(rng, valid), "case")
    add("UTF-16 file", tomli_w.dumps(CASE).encode("utf-16"), "case")
    add("Latin-1 comment", b"# r\xe9sum\xe9 of the case\n" + valid, "case")
    add("random bytes", garbage(rng), "case")
    add("NUL byte", valid.replace(b"[loading]", b"[loading]\x00", 1), "case")
    add("unclosed table header", valid.replace(b"[loading]", b"[loading", 1), "case")
    add("duplicate key", b"cycles = 3\n" + valid, "case")
    add("value missing", valid.replace(b"cycles = 2", b"cycles =", 1), "case")
    add("array of tables for material", valid.replace(b"[material]", b"[[material]]", 1), "material")
    add("empty file", b"", "loading")
    cases.append(Case("generate", "case TOML", "case is a directory", ("generate", "case.toml", "--out", "out"),
                      {"case.toml": None}, "case"))
    cases.append(Case("generate", "case TOML", "case missing", ("generate", "absent.toml", "--out", "out"), {},
                      "case"))
    # the same refusals through the other commands that read a case
    add("run: timestep_s = 1e-2", with_key(CASE, "resolution.timestep_s", 1e-2), "resolution.timestep_s", "run")
    add("run: non-UTF-8", inject(rng, valid), "case", "run")
    add("run: effect twice", with_key(CASE, "effects", ["cohesion", "cohesion"]), "effects", "run")
    add("diagnose: non-UTF-8", inject(rng, valid), "case", "diagnose")
    add("diagnose: min_particle_mm above max size", with_key(CASE, "resolution.min_particle_mm", 30.0),
        "resolution.min_particle_mm", "diagnose")
    add("calibrate: frequency 1e-300", with_key(CASE, "loading.frequency_hz", 1e-300), "loading.frequency_hz",
        "calibrate")
    add("calibrate: name non-ASCII", with_key(CASE, "name", "smöke"), "name", "calibrate")
    return cases


def _get(data: dict, dotted: str, default):
    node = data
    for part in dotted.split("."):
        if not isinstance(node, dict) or part not in node:
            return default
        node = node[part]
    return node


def gradation_files() -> list[Case]:
    """Sieve curves for ``gradation FILE`` and, through a case, for ``generate``."""
    rng = random.Random("gradation")
    cases = []

    def csv(name, text: bytes | str, field_name, via_case=False):
        content = text.encode() if isinstance(text, str) else text
        if via_case:
            files = {"g.csv": content, "case.toml": toml_bytes(with_key(CASE, "material.gradation", "g.csv"))}
            cases.append(Case("generate", "gradation CSV", name, ("generate", "case.toml", "--out", "out"), files,
                              field_name))
        else:
            cases.append(Case("gradation", "gradation CSV", name, ("gradation", "g.csv"), {"g.csv": content},
                              field_name))

    header, *rows = GRADATION_CSV.splitlines()
    def edit(row: int, col: int, value: str) -> str:
        cells = [r.split(",") for r in rows]
        cells[row][col] = value
        return "\n".join([header, *(",".join(c) for c in cells)]) + "\n"

    csv("one column", "size_mm\n1\n2\n20\n", "gradation file")
    csv("one column with values", "size_mm,percent_passing\n1\n2\n20\n", "gradation file")
    csv("ragged row (1 value)", GRADATION_CSV.replace("5,70", "5"), "gradation file")
    csv("ragged row (3 values)", GRADATION_CSV.replace("5,70", "5,70,3"), "gradation file")
    csv("header only", header + "\n", "gradation")
    csv("one point", header + "\n20,100\n", "gradation")
    csv("empty file", "", "gradation file")
    csv("wrong header", GRADATION_CSV.replace("size_mm", "size"), "gradation file")
    for row in rng.sample(range(len(rows)), 3):
        csv(f"row {row + 2} size not a number", edit(row, 0, "abc"), "gradation file")
        csv(f"row {row + 2} passing not a number", edit(row, 1, "lots"), "gradation file")
    for value in ("nan", "inf", "-1", "0"):
        csv(f"size {value}", edit(1, 0, value), "size_mm")
    for value in ("nan", "-inf", "-5", "101", "1e300"):
        csv(f"passing {value}", edit(2, 1, value), "percent_passing")
    csv("sizes repeat", edit(2, 0, "0.25"), "size_mm")
    csv("passing decreases", edit(2, 1, "10"), "percent_passing")
    csv("last point not 100", edit(len(rows) - 1, 1, "99"), "percent_passing")
    for i in range(4):
        csv(f"non-UTF-8 byte #{i}", inject(rng, GRADATION_CSV.encode()), "gradation file")
    csv("random bytes", garbage(rng), "gradation file")
    csv("D10 undefined (first point passes 20 %)", edit(0, 1, "20"), "gradation")
    csv("via case: one column", "size_mm\n1\n2\n20\n", "gradation file", via_case=True)
    csv("via case: non-UTF-8", inject(rng, GRADATION_CSV.encode()), "gradation file", via_case=True)
    csv("via case: passing decreases", edit(2, 1, "10"), "percent_passing", via_case=True)
    csv("via case: size nan", edit(1, 0, "nan"), "size_mm", via_case=True)

    def toml(name, content: bytes, field_name):
        cases.append(Case("gradation", "gradation TOML", name, ("gradation", "g.toml"), {"g.toml": content},
                          field_name))

    valid = GRADATION_TOML.encode()
    toml("non-UTF-8", inject(rng, valid), "gradation file")
    toml("invalid TOML", valid.replace(b"]", b"", 1), "gradation file")
    toml("gradation = 3", b"gradation = 3\n", "gradation")
    toml("gradation = 'x'", b'gradation = "x"\n', "gradation")
    toml("lists of strings", b'size_mm = ["a", "b"]\npercent_passing = ["1", "100"]\n', "gradation")
    toml("lists of booleans", b"size_mm = [1, 2]\npercent_passing = [false, true]\n", "gradation")
    toml("unequal lengths", b"size_mm = [1, 2, 3]\npercent_passing = [50, 100]\n", "gradation")
    toml("nested lists", b"size_mm = [[1, 2]]\npercent_passing = [[50, 100]]\n", "gradation")
    toml("scalars", b"size_mm = 1\npercent_passing = 100\n", "gradation")
    toml("percent_passing missing", b"size_mm = [1, 2]\n", "gradation.percent_passing")
    toml("empty file", b"", "gradation.size_mm")
    toml("size nan", b"size_mm = [1, nan]\npercent_passing = [50, 100]\n", "size_mm")
    cases.append(Case("gradation", "gradation TOML", "a directory", ("gradation", "g.toml"), {"g.toml": None},
                      "gradation file"))
    cases.append(Case("gradation", "gradation CSV", "unknown extension", ("gradation", "g.txt"),
                      {"g.txt": GRADATION_CSV.encode()}, "gradation file"))
    return cases


def campaign_toml() -> list[Case]:
    """Campaign files for ``sweep`` (a valid base case beside each)."""
    rng = random.Random("campaign")
    cases = []
    base = toml_bytes(CASE)

    def add(name, campaign, field_name, extra=(), base_bytes=base):
        content = campaign if isinstance(campaign, bytes) else toml_bytes(campaign)
        cases.append(Case("sweep", "campaign TOML", name, ("sweep", "c.toml", "--out", "camp", *extra),
                          {"c.toml": content, "case.toml": base_bytes}, field_name))

    add("unknown key", with_key(CAMPAIGN, "colour", "red"), "colour")
    for value in ("has space", "smöke", 3, "", "c" * 95):
        add(f"name = {value!r}", with_key(CAMPAIGN, "name", value), "name")
    add("base missing", without_key(CAMPAIGN, "base"), "base")
    add("base = 3", with_key(CAMPAIGN, "base", 3), "base")
    add("base not found", with_key(CAMPAIGN, "base", "nope.toml"), "base")
    add("base non-UTF-8", CAMPAIGN and toml_bytes(CAMPAIGN), "base", base_bytes=inject(rng, base))
    add("base invalid TOML", toml_bytes(CAMPAIGN), "base", base_bytes=base.replace(b"[loading]", b"[loading", 1))
    add("base holds a bad value", toml_bytes(CAMPAIGN), "material.n0",
        base_bytes=toml_bytes(with_key(CASE, "material.n0", 5)))
    add("grid missing", without_key(CAMPAIGN, "grid"), "grid")
    add("grid = 3", with_key(CAMPAIGN, "grid", 3), "grid")
    add("grid empty", with_key(CAMPAIGN, "grid", {}), "grid")
    add("grid value not a list", with_key(CAMPAIGN, "grid", {"cycles": 3}), "grid.cycles")
    add("grid value empty list", with_key(CAMPAIGN, "grid", {"cycles": []}), "grid.cycles")
    add("grid sets name", with_key(CAMPAIGN, "grid", {"name": ["a"]}), "grid.name")
    add("grid key empty", with_key(CAMPAIGN, "grid", {"": [1]}), "grid")
    add("grid key with empty part", with_key(CAMPAIGN, "grid", {"material..n0": [0.3]}), "grid")
    add("grid key into a number", with_key(CAMPAIGN, "grid", {"loading.frequency_hz.x": [1]}),
        "grid.loading.frequency_hz.x")
    add("grid key unknown", with_key(CAMPAIGN, "grid", {"material.colour": ["red"]}), "material.colour")
    for key, lo, hi, lo_open, hi_open, integer in rng.sample(CASE_NUMBERS, 6):
        value = out_of_range(rng, lo, hi, lo_open, hi_open, integer)[rng.randrange(2)]
        add(f"grid {key} = [{value!r}]", with_key(CAMPAIGN, "grid", {key: [value]}), key)
    add("grid frequency 1e-300", with_key(CAMPAIGN, "grid", {"loading.frequency_hz": [10, 1e-300]}),
        "loading.frequency_hz")
    add("grid effects twice", with_key(CAMPAIGN, "grid", {"effects": [["cohesion", "cohesion"]]}), "effects")
    add("grid loading = [3]", with_key(CAMPAIGN, "grid", {"loading": [3]}), "loading")
    add("seeds = 3", with_key(CAMPAIGN, "seeds", 3), "seeds")
    add("seeds empty", with_key(CAMPAIGN, "seeds", []), "seeds")
    add("seeds of strings", with_key(CAMPAIGN, "seeds", ["a"]), "seed")
    add("seeds negative", with_key(CAMPAIGN, "seeds", [-1]), "seed")
    add("seeds repeat", with_key(CAMPAIGN, "seeds", [1, 1]), "seeds")
    add("seeds with grid seed", with_key(with_key(CAMPAIGN, "seeds", [1]), "grid.seed", [2]), "seeds")
    for i in range(3):
        add(f"non-UTF-8 byte #{i}", inject(rng, toml_bytes(CAMPAIGN)), "campaign")
    add("invalid TOML", toml_bytes(CAMPAIGN).replace(b"]", b"", 1), "campaign")
    add("random bytes", garbage(rng), "campaign")
    cases.append(Case("sweep", "campaign TOML", "campaign missing", ("sweep", "absent.toml", "--out", "camp"), {},
                      "campaign"))
    # the flags of sweep
    good = toml_bytes(CAMPAIGN)
    for extra, field_name in ((("--workers", "0"), "--workers"), (("--workers", "x"), "--workers"),
                              (("--executor", "slurm"), "--executor"), (("--scheduler", "tcp://h:1"), "--scheduler"),
                              (("--np", "0"), "--np"), (("--np", "two"), "--np")):
        add(f"flag {' '.join(extra)}", good, field_name, extra)
    cases.append(Case("sweep", "campaign TOML", "--out not empty", ("sweep", "c.toml", "--out", "camp"),
                      {"c.toml": good, "case.toml": base, "camp/x": b"keep\n"}, "--out"))
    return cases


def measurement_csv() -> list[Case]:
    """Measurement files for ``compare`` (and a sample for ``diagnose``/``calibrate``)."""
    rng = random.Random("measurements")
    cases = []

    def add(name, content: bytes, field_name, command="compare"):
        argv = {"compare": ("compare", "meas.csv", "run", "--out", "plots"),
                "diagnose": ("diagnose", "meas.csv", "case.toml", "--work-dir", "work"),
                "calibrate": ("calibrate", "meas.csv", "case.toml", "--effect", "cohesion", "--work-dir", "work")
                }[command]
        files = {"meas.csv": content}
        files.update({"run": "@run"} if command == "compare" else {"case.toml": toml_bytes(CASE)})
        cases.append(Case(command, "measurement CSV", name, argv, files, field_name))

    def edit(row: int, column: str, value: str, header=MEAS_HEADER) -> bytes:
        rows = [list(r) for r in MEAS_ROWS]
        rows[row][list(header).index(column)] = value
        return csv_bytes(header, rows)

    for column in MEAS_HEADER[:5]:
        keep = [i for i, c in enumerate(MEAS_HEADER) if c != column]
        add(f"column {column} missing", csv_bytes([MEAS_HEADER[i] for i in keep],
                                                  [[r[i] for i in keep] for r in MEAS_ROWS]), f"measurements.{column}")
    add("unknown column", csv_bytes((*MEAS_HEADER, "colour"), [(*r, "red") for r in MEAS_ROWS]),
        "measurements.colour")
    add("ragged row (extra field)", csv_bytes(MEAS_HEADER, [*MEAS_ROWS[:2], (*MEAS_ROWS[2], "9", "9")]),
        "measurements")
    add("empty file", b"", "measurements")
    add("header only", csv_bytes(MEAS_HEADER, []), "measurements")
    for i in range(3):
        add(f"non-UTF-8 byte #{i}", inject(rng, csv_bytes(MEAS_HEADER, MEAS_ROWS)), "measurements")
    add("random bytes", garbage(rng), "measurements")
    add("quantity unknown", edit(0, "quantity", "density"), "measurements.quantity")
    add("unit unknown", edit(0, "unit", "inch"), "measurements.unit")
    add("series_id empty", edit(1, "series_id", ""), "measurements.series_id")
    for value in ("abc", "-1", "0", "inf", "nan", ""):
        add(f"cycle {value!r}", edit(1, "cycle", value), "measurements.cycle")
    for value in ("inf", "-inf", "nan", "", "abc", "1e400"):
        add(f"value {value!r}", edit(0, "value", value), "measurements.value")
    add("resilient strain negative", edit(2, "value", "-0.1"), "measurements.value")
    add("plastic strain 500 %", edit(0, "value", "500"), "measurements.value")
    add("porosity 1.5", edit(3, "value", "1.5"), "measurements.value")
    add("porosity negative", edit(3, "value", "-0.2"), "measurements.value")
    for value in ("-0.1", "inf", "abc"):
        add(f"uncertainty {value!r}", edit(0, "uncertainty", value), "measurements.uncertainty")
    for column in ("frequency_hz", "sigma3_kpa"):
        for value in ("0", "-5", "inf", "abc"):
            add(f"{column} {value!r}", edit(3, column, value), f"measurements.{column}")
    add("frequency differs within a series", edit(1, "frequency_hz", "5"), "measurements.frequency_hz")
    header = (*MEAS_HEADER, "rock_content_percent", "n0", "mode")
    rows = [(*r, "30", "0.4", "") for r in MEAS_ROWS]
    add("rock content 150", csv_bytes(header, [rows[0][:-3] + ("150", "0.4", ""), *rows[1:]]),
        "measurements.rock_content_percent")
    add("n0 1.5", csv_bytes(header, [rows[0][:-3] + ("30", "1.5", ""), *rows[1:]]), "measurements.n0")
    add("n0 inf", csv_bytes(header, [rows[0][:-3] + ("30", "inf", ""), *rows[1:]]), "measurements.n0")
    add("mode unknown", csv_bytes(header, [rows[0][:-3] + ("30", "0.4", "medium"), *rows[1:]]), "measurements.mode")
    add("point repeated", csv_bytes(MEAS_HEADER, [*MEAS_ROWS, MEAS_ROWS[0]]), "measurements.cycle")
    cases.append(Case("compare", "measurement CSV", "a directory", ("compare", "meas.csv", "run"),
                      {"meas.csv": None, "run": "@run"}, "measurements"))
    add("diagnose: value inf", edit(0, "value", "inf"), "measurements.value", "diagnose")
    add("diagnose: non-UTF-8", inject(rng, csv_bytes(MEAS_HEADER, MEAS_ROWS)), "measurements", "diagnose")
    add("calibrate: cycle inf", edit(1, "cycle", "inf"), "measurements.cycle", "calibrate")
    add("calibrate: ragged row", csv_bytes(MEAS_HEADER, [*MEAS_ROWS[:2], (*MEAS_ROWS[2], "9", "9")]),
        "measurements", "calibrate")
    # compare's own flags, with a valid file
    good = csv_bytes(MEAS_HEADER, MEAS_ROWS)
    for flag, value, field_name in (("--tolerance", "0", "tolerance"), ("--tolerance", "-1", "tolerance"),
                                    ("--tolerance", "nan", "tolerance"), ("--tolerance", "inf", "tolerance"),
                                    ("--tolerance", "abc", "--tolerance"), ("--map", "nothing", "--map"),
                                    ("--map", "=run", "--map"), ("--map", "ZZ=run", "series_map")):
        cases.append(Case("compare", "CLI flag", f"{flag} {value}", ("compare", "meas.csv", "run", flag, value),
                          {"meas.csv": good, "run": "@run", **PLACEHOLDER_DUMPS}, field_name))
    return cases


# ------------------------------------------------------------------ LIGGGHTS dumps
def _lattice(n: int = 3, radius: float = 0.51):
    """A cubic lattice of slightly overlapping spheres: (rows of id type x y z radius, box)."""
    rows = []
    for k in range(n ** 3):
        i, j, m = k % n, (k // n) % n, k // n ** 2
        rows.append([k + 1, 1, i + 0.5, j + 0.5, m + 0.5, radius])
    return rows, (0.0, float(n))


def dump_text(rows, box=(0.0, 3.0), step: int = 1000, columns="id type x y z radius", count=None,
              bounds_lines=None, boundary="ff ff ff") -> str:
    lo, hi = box
    bounds = bounds_lines if bounds_lines is not None else [f"{lo} {hi}"] * 3
    body = "".join(" ".join(str(v) for v in r) + "\n" for r in rows)
    return (f"ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ATOMS\n{len(rows) if count is None else count}\n"
            f"ITEM: BOX BOUNDS {boundary}\n" + "\n".join(bounds) + f"\nITEM: ATOMS {columns}\n" + body)


def contacts_text(rows, step: int = 1000, count=None) -> str:
    """A 12-column dump local (pos id force) of the lattice's face neighbours."""
    pos = {r[0]: r[2:5] for r in rows}
    entries = []
    for a in pos:
        for b in pos:
            if a < b and abs(sum((pa - pb) ** 2 for pa, pb in zip(pos[a], pos[b])) - 1.0) < 1e-9:
                entries.append([*pos[a], *pos[b], a, b, 0, 0.0, 0.0, 1.0])
    cols = " ".join(f"c_cpl[{k}]" for k in range(1, 13))
    body = "".join(" ".join(str(v) for v in e) + "\n" for e in entries)
    return (f"ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ENTRIES\n{len(entries) if count is None else count}\n"
            f"ITEM: BOX BOUNDS ff ff ff\n0 3\n0 3\n0 3\nITEM: ENTRIES {cols}\n" + body)


def dump_files() -> list[Case]:
    """Particle and contact dumps, and the flags, of ``metrics``."""
    rng = random.Random("dump")
    rows, box = _lattice()
    valid = dump_text(rows, box)
    cases = []

    def add(name, dump: str | bytes, field_name, extra=(), contacts=None):
        files = {"d.txt": dump.encode() if isinstance(dump, str) else dump}
        argv = ["metrics", "--dump", "d.txt"]
        if contacts is not None:
            files["c.txt"] = contacts.encode() if isinstance(contacts, str) else contacts
            argv += ["--contacts", "c.txt"]
        cases.append(Case("metrics", "LIGGGHTS dump" if not extra else "CLI flag", name, (*argv, *extra), files,
                          field_name))

    def changed(index: int, column: int, value):
        copy = [list(r) for r in rows]
        copy[index][column] = value
        return copy

    add("0 atoms", dump_text([], box), "--dump")
    for value in (-0.5, 0.0, "nan", "-inf"):
        add(f"radius {value}", dump_text(changed(rng.randrange(len(rows)), 5, value), box), "--dump")
    for value in ("nan", "inf"):
        add(f"coordinate {value}", dump_text(changed(rng.randrange(len(rows)), 2 + rng.randrange(3), value), box),
            "--dump")
    add("value not a number", dump_text(changed(3, 3, "abc"), box), "--dump")
    add("fewer rows than the header says", dump_text(rows, box, count=len(rows) + 5), "--dump")
    add("more rows than the header says", dump_text(rows, box, count=len(rows) - 5), "--dump")
    add("negative atom count", dump_text(rows, box, count=-5), "--dump")
    add("atom count far beyond the file", dump_text(rows[:2], box, count=10 ** 12), "--dump")
    add("atom count not a number", dump_text(rows, box, count="many"), "--dump")
    add("no radius column", dump_text([r[:5] for r in rows], box, columns="id type x y z"), "--dump")
    add("duplicate ids", dump_text(changed(4, 0, 1), box), "--dump")
    add("row with too few values", dump_text(changed(2, 5, ""), box), "--dump")
    add("timestep not a number", valid.replace("ITEM: TIMESTEP\n1000", "ITEM: TIMESTEP\nabc"), "--dump")
    add("box bounds not numbers", dump_text(rows, box, bounds_lines=["0 3", "a b", "0 3"]), "--dump")
    add("box bounds one value", dump_text(rows, box, bounds_lines=["0 3", "0", "0 3"]), "--dump")
    add("box bounds inverted", dump_text(rows, box, bounds_lines=["3 0", "0 3", "0 3"]), "--dump")
    add("box bounds nan", dump_text(rows, box, bounds_lines=["0 3", "nan 3", "0 3"]), "--dump")
    add("ITEM lines out of order", valid.replace("ITEM: NUMBER OF ATOMS", "ITEM: BOX BOUNDS", 1), "--dump")
    add("empty file", "", "--dump")
    add("only a timestep", "ITEM: TIMESTEP\n5\n", "--dump")
    for i in range(3):
        add(f"non-UTF-8 byte #{i}", inject(rng, valid.encode()), "--dump")
    add("non-UTF-8 in the ATOMS header", valid.replace("ITEM: ATOMS id", "ITEM: ATOMS \xe9id").encode("latin-1"),
        "--dump")
    add("non-UTF-8 in the BOX header", valid.replace("ff ff ff", "f\xe9 ff ff").encode("latin-1"), "--dump")
    add("random bytes", garbage(rng, 400), "--dump")
    cases.append(Case("metrics", "LIGGGHTS dump", "dump missing", ("metrics", "--dump", "absent.txt"), {}, "--dump"))
    cases.append(Case("metrics", "LIGGGHTS dump", "dump is a directory", ("metrics", "--dump", "d.txt"),
                      {"d.txt": None}, "--dump"))
    # contact dumps: errors must name --contacts, not --dump
    good_contacts = contacts_text(rows)
    add("contacts at another step", valid, "--contacts", contacts=contacts_text(rows, step=999))
    add("contacts empty", valid, "--contacts", contacts="")
    add("contacts non-UTF-8", valid, "--contacts", contacts=inject(rng, good_contacts.encode()))
    add("contacts of 7 columns", valid, "--contacts",
        contacts=good_contacts.replace(" ".join(f"c_cpl[{k}]" for k in range(1, 13)),
                                       " ".join(f"c_cpl[{k}]" for k in range(1, 8))))
    add("contacts name unknown particles", valid, "--contacts",
        contacts=good_contacts.replace(" 1 2 0 ", " 1 999 0 ", 1))
    add("contacts with nan force", valid, "--contacts", contacts=good_contacts.replace(" 0.0 0.0 1.0", " nan 0 1", 1))
    add("contacts count beyond the file", valid, "--contacts", contacts=contacts_text(rows, count=10 ** 12))
    add("contacts random bytes", valid, "--contacts", contacts=garbage(rng))
    cases.append(Case("metrics", "LIGGGHTS dump", "contacts missing",
                      ("metrics", "--dump", "d.txt", "--contacts", "absent.txt"), {"d.txt": valid.encode()},
                      "--contacts"))
    # --box
    for values in (["nan", "3", "0", "3", "0", "3"], ["3", "0", "0", "3", "0", "3"], ["0", "3", "0", "3", "1", "1"],
                   ["0", "inf", "0", "3", "0", "3"], ["0", "3", "0", "3", "-inf", "3"]):
        add(f"--box {' '.join(values)}", valid, "--box", extra=("--box", *values))
    add("--box with 3 values", valid, "--box", extra=("--box", "0", "1", "2"))
    add("--box not a number", valid, "--box", extra=("--box", "0", "3", "0", "three", "0", "3"))
    return cases


# ------------------------------------------------------------------ run folders
#: Run-folder files are srmgen's own: a broken one is named by the folder (the problem names the file).
RUN_FOLDER = "run folder"
#: The dumps a complete run folder must have and the reference folder leaves out (it keeps two particle
#: dumps): empty placeholders let compare open the folder and go on to read the file that is broken.
PLACEHOLDER_DUMPS = {f"run/dumps/{kind}_c{k}.txt": b"" for kind in ("particles", "contacts", "wallcontacts")
                     for k in (1,)} | {f"run/dumps/{kind}_c{k}.txt": b"" for kind in ("contacts", "wallcontacts")
                                        for k in (0, 2)} | {f"run/dumps/mesh_c{k}_{k}.stl": b"" for k in (0, 1, 2)}
RUN_FILES = ("status.json", "manifest.json", "summary.json", "metrics.json", "case.resolved.toml", "case.toml")


def run_folder_files() -> list[Case]:
    """Broken files of a run folder for the commands that read one: diff, post, report, compare, run."""
    rng = random.Random("run folder")
    cases = []
    status = (REFERENCE_RUN / "status.json").read_bytes()

    def add(command, name, path, content):
        argv = {"diff": ("diff", "run", "run2"), "post": ("post", "run"), "report": ("report", "run"),
                "compare": ("compare", "meas.csv", "run"), "run": ("run", "run", "--quiet")}[command]
        files = {"run": "@run", path: content}
        if command == "compare":
            files = {"run": "@run", **PLACEHOLDER_DUMPS, path: content}
        if command == "report":
            # with report/figures.json present, report reads metrics.json instead of post-processing first
            # and a failed run is reported without the dumps a complete one must have (the reference keeps few)
            files = {"run": "@run", "run/report/figures.json": b"{}\n",
                     "run/status.json": b'{"status": "failed", "reason": "fuzz"}\n', path: content}
        if command == "diff":
            files["run2"] = "@run"
        if command == "compare":
            files["meas.csv"] = csv_bytes(MEAS_HEADER, MEAS_ROWS)
        cases.append(Case(command, "run-folder file", f"{path.split('/', 1)[1]}: {name}", argv, files, RUN_FOLDER,
                          path.rsplit("/", 1)[1]))

    json_breaks = (
        ("non-UTF-8", lambda b: inject(rng, b)), ("invalid JSON", lambda b: b[:len(b) // 2]),
        ("a list", lambda b: b"[1, 2]\n"), ("a string", lambda b: b'"complete"\n'), ("empty", lambda b: b""),
    )
    for command in ("diff", "post", "report", "compare", "run"):
        for what, brk in json_breaks:
            add(command, what, "run/status.json", brk(status))
    for command in ("diff", "post", "report", "compare"):
        add(command, "no status key", "run/status.json", b'{"time": "now"}\n')
        add(command, "unknown status", "run/status.json", b'{"status": "weird"}\n')
        add(command, "status a number", "run/status.json", b'{"status": 3}\n')
    add("run", "status is a directory", "run/status.json", None)
    for what, brk in json_breaks:
        add("diff", what, "run/manifest.json", brk((REFERENCE_RUN / "manifest.json").read_bytes()))
        add("diff", what, "run/summary.json", brk((REFERENCE_RUN / "summary.json").read_bytes()))
        add("diff", what, "run/metrics.json", brk((REFERENCE_RUN / "metrics.json").read_bytes()))
        add("report", what, "run/metrics.json", brk((REFERENCE_RUN / "metrics.json").read_bytes()))
        add("compare", what, "run/metrics.json", brk((REFERENCE_RUN / "metrics.json").read_bytes()))
    for what, brk in json_breaks[:3]:
        add("report", what, "run/report/figures.json", brk(b'{"figures": []}\n'))
    add("diff", "input_hashes a list", "run/manifest.json", b'{"input_hashes": [1, 2]}\n')
    add("compare", "cycles not a list", "run/metrics.json", b'{"cycles": 3}\n')
    add("compare", "a cycle without its number", "run/metrics.json", b'{"cycles": [{"porosity": 0.4}]}\n')
    resolved = (REFERENCE_RUN / "case.resolved.toml").read_bytes()
    toml_breaks = (("non-UTF-8", lambda b: inject(rng, b)), ("invalid TOML", lambda b: b.replace(b"]", b"", 1)),
                   ("loading = 3", lambda b: b"loading = 3\n"))
    for command in ("diff", "post", "compare"):
        for what, brk in toml_breaks:
            add(command, what, "run/case.resolved.toml", brk(resolved))
        add(command, "missing", "run/case.resolved.toml", "@delete")
    for what, brk in toml_breaks[:2]:
        add("compare", what, "run/case.toml", brk((REFERENCE_RUN / "case.toml").read_bytes()))
    cases.append(Case("diff", "run-folder file", "not a run folder", ("diff", "run", "empty"),
                      {"run": "@run", "empty": None}, RUN_FOLDER, "status.json"))
    cases.append(Case("post", "run-folder file", "no such folder", ("post", "absent"), {}, RUN_FOLDER))
    cases.append(Case("report", "run-folder file", "a file, not a folder", ("report", "f.txt"), {"f.txt": b"x\n"},
                      RUN_FOLDER))
    return cases


# ------------------------------------------------------------------ STL scans
def stl_files() -> list[Case]:
    rng = random.Random("stl")
    tri = b"solid s\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\n" \
          b"endsolid s\n"
    cases = []
    for name, content in (("empty", b""), ("not a mesh", b"hello\n"), ("random bytes", garbage(rng)),
                          ("one open triangle", tri), ("non-UTF-8 in an ASCII STL", inject(rng, tri))):
        cases.append(Case("shapes import", "STL scan", name, ("shapes", "import", "s.stl", "--out", "out"),
                          {"s.stl": content}, "scan s.stl"))
    cases.append(Case("shapes import", "STL scan", "missing", ("shapes", "import", "absent.stl", "--out", "out"), {},
                      "scan absent.stl"))
    for value in ("0", "5000", "-1"):
        cases.append(Case("shapes import", "CLI flag", f"--spheres {value}",
                          ("shapes", "import", "s.stl", "--out", "out", "--spheres", value), {"s.stl": tri},
                          "--spheres"))
        cases.append(Case("shapes show", "CLI flag", f"--spheres {value}",
                          ("shapes", "show", "--out", "s.png", "--spheres", value), {}, "--spheres"))
    cases.append(Case("shapes show", "CLI flag", "--spheres x", ("shapes", "show", "--spheres", "x"), {}, "--spheres"))
    return cases


# ------------------------------------------------------------------ command-line flags
def cli_flags() -> list[Case]:
    """Usage errors (argparse) of every command, and values out of range of the calculator commands."""
    rng = random.Random("flags")
    cases = []
    case_files = {"case.toml": toml_bytes(CASE), "meas.csv": csv_bytes(MEAS_HEADER, MEAS_ROWS),
                  "g.csv": GRADATION_CSV.encode()}

    def add(command, name, argv, field_name, files=None):
        cases.append(Case(command, "CLI flag", name, tuple(argv), dict(files or {}), field_name))

    add("srmgen", "no command", [], "command")
    add("srmgen", "unknown command", ["frobnicate"], "command")
    add("srmgen", "unknown top-level option", ["--colour"], "command")   # argparse asks for the command first
    for command in ("doctor", "effects", "demo", "generate", "run", "post", "report", "diff", "sweep", "gradation",
                    "stress", "porosity", "contact", "metrics", "compare", "diagnose", "calibrate", "reproduce",
                    "recommend"):
        add(command, "unknown option", [command, *_required(command), "--colour", "red"], "--colour", case_files)
    for command, missing_field in (("generate", "case"), ("run", "target"), ("post", "run_dir"),
                                   ("report", "run_dir"), ("diff", "b"), ("sweep", "CAMPAIGN.toml"),
                                   ("gradation", "file"), ("porosity", "--n0"), ("contact", "phase_1"),
                                   ("metrics", "--dump"), ("compare", "RUN_DIR"), ("diagnose", "CASE.toml"),
                                   ("calibrate", "--effect"), ("recommend", "--rock-content")):
        argv = {"diff": ["diff", "a"], "porosity": ["porosity", "--rock-content", "30"],
                "calibrate": ["calibrate", "meas.csv", "case.toml"], "compare": ["compare", "meas.csv"],
                "diagnose": ["diagnose", "meas.csv"]}.get(command, [command])
        add(command, "required argument missing", argv, missing_field, case_files)
    add("shapes", "no shapes command", ["shapes"], "shapes_command")
    add("shapes", "unknown shapes command", ["shapes", "paint"], "shapes_command")
    add("stress", "mode unknown", ["stress", "--mode", "medium"], "--mode")
    add("stress", "mode and force", ["stress", "--mode", "strong", "--force-kn", "3"], "--mode")
    add("stress", "force without frequency", ["stress", "--force-kn", "300"], "stress")
    add("contact", "phase unknown", ["contact", "soil", "lava", "--radius-1-mm", "1"], "phase_2")
    add("contact", "wall-wall", ["contact", "wall", "wall", "--radius-1-mm", "1"], "phase_1")
    # numbers: out of range and not numbers, the library names the field
    numeric = {
        "stress": (["stress", "--force-kn", "300", "--frequency-hz", "30"],
                   {"--force-kn": ("force_kn", ["0", "-1", "nan", "inf"]),
                    "--frequency-hz": ("frequency_hz", ["0", "-5", "1001", "nan", "inf"]),
                    "--drum-mass-kg": ("drum_mass_kg", ["-1", "nan", "inf"]),
                    "--drum-width-m": ("drum_width_m", ["0", "nan", "inf"]),
                    "--contact-width-m": ("contact_width_m", ["0", "-0.1", "nan"]),
                    "--k0": ("k0", ["0", "1.5", "nan"])}),
        "porosity": (["porosity", "--n0", "0.3", "--rock-content", "30"],
                     {"--n0": ("n0", ["0", "1", "1.2", "nan", "inf"]),
                      "--rock-content": ("rock_content", ["-1", "130", "nan", "inf"])}),
        "contact": (["contact", "soil", "stone", "--radius-1-mm", "1", "--radius-2-mm", "6"],
                    {"--radius-1-mm": ("radius_m", ["0", "-2", "nan", "inf"]),
                     "--radius-2-mm": ("radius_m", ["0", "nan"]),
                     "--density-kg-m3": ("density_kg_m3", ["-1", "0", "nan", "inf"]),
                     "--damping-ratio": ("damping_ratio", ["-0.1", "1.5", "nan"])}),
        "gradation": (["gradation", "g.csv"],
                      {"--rock-content": ("rock_content", ["101", "-3", "nan"]),
                       "--max-size-mm": ("max_size_mm", ["5", "-1", "nan", "inf"])}),
    }
    for command, (base, flags) in numeric.items():
        for flag, (field_name, values) in flags.items():
            for value in values:
                add(command, f"{flag} {value}", _set_flag(base, flag, value), field_name, case_files)
            add(command, f"{flag} not a number", _set_flag(base, flag, rng.choice(["abc", "1,5", "--", "0x1g"])),
                flag, case_files)
    # diagnose and calibrate: checked before anything runs
    diag = ["diagnose", "meas.csv", "case.toml", "--work-dir", "work"]
    add("diagnose", "--replicates 1", [*diag, "--replicates", "1"], "--replicates", case_files)
    add("diagnose", "--effects unknown", [*diag, "--effects", "magic"], "--effects", case_files)
    add("diagnose", "--quantities unknown", [*diag, "--quantities", "colour"], "--quantities", case_files)
    add("diagnose", "--series unknown", [*diag, "--series", "ZZ"], "--series", case_files)
    add("diagnose", "--workers 0", [*diag, "--workers", "0"], "--workers", case_files)
    add("diagnose", "--replicates x", [*diag, "--replicates", "x"], "--replicates", case_files)
    add("diagnose", "--replicates 10**12", [*diag, "--replicates", str(10 ** 12)], "--replicates", case_files)
    cal = ["calibrate", "meas.csv", "case.toml", "--work-dir", "work"]
    add("calibrate", "--effect unknown", [*cal, "--effect", "magic"], "--effect", case_files)
    add("calibrate", "--parameter unknown", [*cal, "--effect", "cohesion", "--parameter", "colour"], "--parameter",
        case_files)
    add("calibrate", "--max-runs 2", [*cal, "--effect", "cohesion", "--max-runs", "2"], "--max-runs", case_files)
    add("calibrate", "--replicates 1", [*cal, "--effect", "cohesion", "--replicates", "1"], "--replicates",
        case_files)
    add("calibrate", "--workers 0", [*cal, "--effect", "cohesion", "--workers", "0"], "--workers", case_files)
    add("calibrate", "--out exists", [*cal, "--effect", "cohesion", "--out", "g.csv"], "--out", case_files)
    add("run", "--out with a run folder", ["run", "run", "--out", "x", "--quiet"], "--out", {"run": "@run"})
    add("run", "target neither file nor folder", ["run", "absent", "--quiet"], "target")
    add("run", "a complete run folder again", ["run", "run", "--quiet"], "target", {"run": "@run"})
    add("generate", "--out not empty", ["generate", "case.toml", "--out", "full"], "--out",
        {**case_files, "full/x": b"keep\n"})
    add("demo", "--out not empty", ["demo", "--out", "full"], "--out", {"full/x": b"keep\n"})
    # reproduce and recommend: a campaign record is read before anything else
    add("reproduce", "campaign missing", ["reproduce", "absent.toml", "--work", "w", "--out", "r"], "CAMPAIGN")
    add("reproduce", "--table-only without a record", ["reproduce", "--table-only", "--out", "r"], "--out")
    add("reproduce", "--np 0", ["reproduce", "c.toml", "--work", "w", "--out", "r", "--np", "0"], "--np",
        {"c.toml": toml_bytes(CAMPAIGN), "case.toml": toml_bytes(CASE)})
    add("recommend", "no campaign record", ["recommend", "--rock-content", "30", "--n0", "0.3"], "--campaign")
    add("recommend", "--campaign a file", ["recommend", "--rock-content", "30", "--n0", "0.3", "--campaign",
                                           "g.csv"], "--campaign", case_files)
    for flag, value in (("--rock-content", "abc"), ("--n0", "x"), ("--target-porosity", "1,5")):
        add("recommend", f"{flag} not a number", _set_flag(["recommend", "--rock-content", "30", "--n0", "0.3"],
                                                             flag, value), flag)
    return cases


def _required(command: str) -> list[str]:
    """Valid required arguments of ``command``, so that only the unknown option is wrong."""
    return {"generate": ["case.toml"], "run": ["case.toml"], "post": ["run"], "report": ["run"],
            "diff": ["run", "run"], "sweep": ["c.toml"], "gradation": ["g.csv"],
            "stress": ["--mode", "strong"], "porosity": ["--n0", "0.3", "--rock-content", "30"],
            "contact": ["soil", "wall", "--radius-1-mm", "1"], "metrics": ["--dump", "d.txt"],
            "compare": ["meas.csv", "run"], "diagnose": ["meas.csv", "case.toml"],
            "calibrate": ["meas.csv", "case.toml", "--effect", "cohesion"],
            "recommend": ["--rock-content", "30", "--n0", "0.3"]}.get(command, [])


def _set_flag(base: list[str], flag: str, value: str) -> list[str]:
    argv = list(base)
    if flag in argv:
        argv[argv.index(flag) + 1] = value
    else:
        argv += [flag, value]
    # argparse takes "--" and "-x" as options; "=" keeps such a value a value
    if value.startswith("-") and not _is_number(value):
        i = argv.index(flag)
        argv[i:i + 2] = [f"{flag}={value}"]
    return argv


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def random_cells() -> list[Case]:
    """Random draws: a random cell of a table or file set to a random bad token, its field known by construction.

    Every token is bad wherever it lands: text where a number belongs, an
    infinity, NaN where a value must be finite; a JSON object cut anywhere
    before its closing brace is never valid JSON.
    """
    rng = random.Random("random cells")
    cases = []
    numeric = ("cycle", "value", "uncertainty", "frequency_hz", "sigma3_kpa")
    for i in range(12):
        row, column = rng.randrange(len(MEAS_ROWS)), rng.choice(numeric)
        token = rng.choice(["inf", "-inf", "1e999", "abc", "0x10", "1,5", "NaNx"])
        rows = [list(r) for r in MEAS_ROWS]
        rows[row][MEAS_HEADER.index(column)] = token
        content = csv_bytes(MEAS_HEADER, rows) if token != "1,5" else csv_bytes(MEAS_HEADER, rows).replace(
            b"1,5", b'"1,5"')
        cases.append(Case("compare", "measurement CSV", f"random #{i}: row {row + 2} {column} = {token}",
                          ("compare", "meas.csv", "run"), {"meas.csv": content, "run": "@run"},
                          f"measurements.{column}"))
    atoms, box = _lattice()
    for i in range(12):
        row, column = rng.randrange(len(atoms)), rng.choice(["x", "y", "z", "radius"])
        tokens = ["nan", "inf", "-inf", "1e999", "abc"] + (["-1", "0", "-0.0"] if column == "radius" else [])
        token = rng.choice(tokens)
        copy = [list(r) for r in atoms]
        copy[row][2 + ["x", "y", "z", "radius"].index(column)] = token
        cases.append(Case("metrics", "LIGGGHTS dump", f"random #{i}: atom {row + 1} {column} = {token}",
                          ("metrics", "--dump", "d.txt"), {"d.txt": dump_text(copy, box).encode()}, "--dump"))
    header, *rows = GRADATION_CSV.splitlines()
    for i in range(10):
        row, column = rng.randrange(len(rows)), rng.randrange(2)
        token = rng.choice(["nan", "inf", "abc", "", "1.2.3"])
        cells = [r.split(",") for r in rows]
        cells[row][column] = token
        field_name = {"nan": ("size_mm", "percent_passing"), "inf": ("size_mm", "percent_passing")}.get(
            token, ("gradation file", "gradation file"))[column]
        text = "\n".join([header, *(",".join(c) for c in cells)]) + "\n"
        cases.append(Case("gradation", "gradation CSV", f"random #{i}: line {row + 2} column {column + 1} = {token!r}",
                          ("gradation", "g.csv"), {"g.csv": text.encode()}, field_name))
    readers = {"status.json": ("diff", "post", "report", "compare", "run"), "summary.json": ("diff",),
               "manifest.json": ("diff",), "metrics.json": ("diff", "compare")}
    argv = {"diff": ("diff", "run", "run2"), "post": ("post", "run"), "report": ("report", "run"),
            "compare": ("compare", "meas.csv", "run"), "run": ("run", "run", "--quiet")}
    for i in range(12):
        name = rng.choice(sorted(readers))
        command = rng.choice(readers[name])
        data = (REFERENCE_RUN / name).read_bytes()
        cut = rng.randrange(1, data.rindex(b"}"))
        files = {"run": "@run", "run2": "@run", "meas.csv": csv_bytes(MEAS_HEADER, MEAS_ROWS),
                 f"run/{name}": data[:cut]}
        if command == "compare":
            files.update(PLACEHOLDER_DUMPS)
        cases.append(Case(command, "run-folder file", f"random #{i}: {name} cut at byte {cut}", argv[command], files,
                          RUN_FOLDER, name))
    return cases


GENERATORS = (case_toml, gradation_files, campaign_toml, measurement_csv, dump_files, run_folder_files, stl_files,
              cli_flags, random_cells)


def all_cases() -> list[Case]:
    return [case for generate in GENERATORS for case in generate()]


# ------------------------------------------------------------------ running one
@dataclass
class Outcome:
    case: Case
    code: int | None
    stdout: str
    stderr: str
    escaped: str | None            # formatted exception that left main(): a traceback
    changed: list[str]             # files added, removed or modified

    @property
    def lines(self) -> list[str]:
        return self.stderr.strip("\n").splitlines()

    def parsed(self) -> tuple[str, str, str] | None:
        """(field, problem, allowed) of a well-formed one-line error, else None."""
        if len(self.lines) != 1 or not self.lines[0].startswith(ERROR_PREFIX):
            return None
        rest = self.lines[0][len(ERROR_PREFIX):]
        cut = rest.rfind(" (allowed: ")
        if cut < 0 or not rest.endswith(")"):
            return None
        field_name, sep, problem = rest[:cut].partition(": ")
        allowed = rest[cut + len(" (allowed: "):-1]
        if not sep or not field_name or not problem.strip() or not allowed.strip():
            return None
        return field_name, problem, allowed

    @property
    def verdict(self) -> str:
        """"refused" (as promised), "traceback", "accepted" (not refused), "message" (badly worded), "wrote"."""
        if self.escaped or "Traceback" in self.stderr:
            return "traceback"
        if self.code != 2 or REACHED_LIGGGHTS in self.stderr:
            return "accepted"
        parsed = self.parsed()
        if parsed is None or parsed[0] != self.case.field or self.case.mentions not in parsed[1] \
                or _formatting_leak(self.stderr):
            return "message"
        if self.changed:
            return "wrote"
        return "refused"


def _formatting_leak(text: str) -> bool:
    """Numbers printed as Python reprs (np.int64(-1)) or truncated by %g (2.14748e+09)."""
    import re

    return bool(re.search(r"np\.\w+\(|numpy\.\w+\(|\d\.\d{5}e\+0\d\b|\bNone\b", text))


def materialise(case: Case, root: Path) -> None:
    """Write ``case.files`` into the empty folder ``root``."""
    for rel, content in case.files.items():
        if content == "@run":
            shutil.copytree(REFERENCE_RUN, root / rel)
    for rel, content in case.files.items():
        path = root / rel
        if content == "@run":
            continue
        if content == "@delete":
            path.unlink()
        elif content is None:
            if path.is_file():
                path.unlink()
            path.mkdir(parents=True, exist_ok=True)
        else:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(content)


def snapshot(root: Path) -> dict[str, bytes | None]:
    """Every file and folder under ``root`` with its bytes (None for a folder)."""
    out = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for d in dirnames:
            out[os.path.relpath(os.path.join(dirpath, d), root)] = None
        for f in filenames:
            p = os.path.join(dirpath, f)
            out[os.path.relpath(p, root)] = Path(p).read_bytes()
    return out


def execute(case: Case, root: Path) -> Outcome:
    """Run ``case`` through ``srmgen.cli.main`` with ``root`` (empty) as the working folder."""
    from srmgen import cli

    root.mkdir(parents=True, exist_ok=True)
    materialise(case, root)
    before = snapshot(root)
    out, err = io.StringIO(), io.StringIO()
    escaped, code = None, None
    cwd = os.getcwd()
    saved = os.environ.get("SRMGEN_LIGGGHTS")
    os.environ["SRMGEN_LIGGGHTS"] = NO_LIGGGHTS
    os.chdir(root)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err), warnings.catch_warnings():
            warnings.simplefilter("always")      # a warning is a second line on stderr, every time
            try:
                code = cli.main(list(case.argv))
            except SystemExit as exc:
                code = exc.code if isinstance(exc.code, int) else 1
            except BaseException:                # what a user would see as a traceback
                escaped = traceback.format_exc()
    finally:
        os.chdir(cwd)
        if saved is None:
            os.environ.pop("SRMGEN_LIGGGHTS", None)
        else:
            os.environ["SRMGEN_LIGGGHTS"] = saved
    after = snapshot(root)
    changed = sorted(k for k in before.keys() | after.keys() if before.get(k, 0) != after.get(k, 0))
    return Outcome(case, code, out.getvalue(), err.getvalue(), escaped, changed)
