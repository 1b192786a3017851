"""``srmgen doctor``: is this machine able to run srmgen's decks?

Each check returns what was found and, when something is missing, the
command that installs it. The style checks read the binary's own list of
compiled styles; the servo wall, which that list does not show, is
probed by running the smallest deck that uses it.
"""
from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path

import trimesh

from . import liggghts
from .templating import render

APT_HINT = "apt-get install -y --no-install-recommends liggghts openmpi-bin"
EXPECTED_VERSION = "3.8.0"

# (what the decks need, section of `liggghts -h`, style name)
STYLES = [
    ("multisphere clumps", "Fix styles", "multisphere"),
    ("linear contacts", "Normal models for pair gran", "hooke/stiffness"),
    ("contact dumps", "Compute styles", "pair/gran/local"),
    ("wall contact dumps", "Compute styles", "wall/gran/local"),
    ("STL walls", "Fix styles", "mesh/surface"),
    ("rolling resistance", "Rolling models for pair gran", "epsd2"),
    ("cohesion", "Cohesion models for pair gran", "sjkr"),
]


@dataclass(frozen=True)
class Check:
    name: str
    ok: bool
    found: str
    fix: str = ""


def compiled_styles(help_text: str) -> dict[str, set[str]]:
    """Parse ``liggghts -h`` into {section title: set of style names}."""
    sections: dict[str, set[str]] = {}
    current = None
    for line in help_text.splitlines():
        stripped = line.strip()
        if stripped.startswith("* "):
            current = stripped[2:].rstrip(":")
            sections[current] = set()
        elif current and stripped:
            sections[current].update(stripped.split())
    return sections


def run_checks() -> list[Check]:
    checks = []
    try:
        binary = liggghts.find_binary()
    except liggghts.LiggghtsNotFound as exc:
        return [Check("LIGGGHTS binary", False, "not found", str(exc))]
    checks.append(Check("LIGGGHTS binary", True, str(binary)))
    version = liggghts.version()
    checks.append(Check("LIGGGHTS version", EXPECTED_VERSION in version, version,
                        "" if EXPECTED_VERSION in version else
                        f"srmgen is tested with LIGGGHTS-PUBLIC {EXPECTED_VERSION}: {APT_HINT}"))
    try:
        checks.append(Check("mpirun", True, str(liggghts.find_mpirun())))
    except liggghts.LiggghtsNotFound as exc:
        checks.append(Check("mpirun", False, "not found", str(exc)))
    styles = compiled_styles(liggghts.help_text())
    for purpose, section, name in STYLES:
        present = name in styles.get(section, set())
        checks.append(Check(f"{section.lower()}: {name} ({purpose})", present,
                            "compiled in" if present else "missing",
                            "" if present else f"rebuild LIGGGHTS with this style or use the Debian build: {APT_HINT}"))
    checks.append(probe_servo())
    return checks


def probe_servo() -> Check:
    """Run a one-mesh deck with ``mesh/surface/stress/servo`` and friends for zero steps."""
    name = "fix mesh/surface/stress/servo, multisphere, hooke/stiffness (probe run)"
    with tempfile.TemporaryDirectory(prefix="srmgen-doctor-") as tmp:
        plate = trimesh.Trimesh(vertices=[[-0.04, -0.04, 0.0], [0.04, -0.04, 0.0], [0.04, 0.04, 0.0],
                                          [-0.04, 0.04, 0.0]], faces=[[0, 1, 2], [0, 2, 3]])
        plate.export(Path(tmp) / "plate.stl", file_type="stl_ascii")
        deck = Path(tmp) / "in.probe"
        deck.write_text(render("doctor/servo_probe.in.j2", stl="plate.stl"))
        try:
            result = liggghts.run(deck, cwd=tmp, np=1, timeout_s=120)
        except Exception as exc:  # a hung or unstartable binary is a finding, not a crash
            return Check(name, False, f"probe could not run: {exc}", APT_HINT)
    if result.ok:
        return Check(name, True, "probe deck ran")
    detail = result.error_lines[0] if result.error_lines else f"exit code {result.returncode}"
    return Check(name, False, detail, f"use the Debian build of LIGGGHTS-PUBLIC 3.8.0: {APT_HINT}")
