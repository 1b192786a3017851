"""Shared fixtures: the study's numbers and the repository paths; the fast tier's guard."""
from __future__ import annotations

import os
import sys
import tomllib
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
PAPER_TOML = REPO / "tests" / "data" / "paper.toml"   # a copy of shared/reference/paper.toml (tests/data/README.md)


def pytest_configure(config):
    # The fast tier (-m "not liggghts") must not start LIGGGHTS: with the binary hidden, a test
    # that needs it and lacks the mark fails at once instead of quietly taking minutes.
    if "not liggghts" in (config.getoption("markexpr") or ""):
        os.environ["SRMGEN_LIGGGHTS"] = "/nonexistent/liggghts-is-not-run-in-the-fast-tier"


@pytest.fixture(scope="session")
def paper() -> dict:
    """The study's tables (external reference, kept in tests/data with its provenance)."""
    assert PAPER_TOML.is_file(), f"reference numbers missing: {PAPER_TOML}"
    return tomllib.loads(PAPER_TOML.read_text())


@pytest.fixture(scope="session")
def repo() -> Path:
    return REPO


@pytest.fixture(scope="session")
def case_from_deck():
    """``make(root, deck, name, edit)``: ``decks/<deck>`` renamed, its gradation made absolute, changed in
    place by ``edit(data)``, written as ``root/<name>.toml``; returns that path."""
    import tomli_w

    def make(root: Path, deck: str, name: str, edit) -> Path:
        data = tomllib.loads((REPO / "decks" / deck).read_text())
        data["name"] = name
        data["material"]["gradation"] = str(REPO / "decks" / data["material"]["gradation"])
        edit(data)
        case = root / f"{name}.toml"
        case.write_text(tomli_w.dumps(data))
        return case

    return make


@pytest.fixture(scope="session")
def smoke_run(tmp_path_factory) -> Path:
    """One real end-to-end run of ``decks/smoke.toml`` on two ranks, shared by the suite."""
    from srmgen.run import run

    root = tmp_path_factory.mktemp("runs")
    return run(REPO / "decks" / "smoke.toml", np=2, runs_root=root, show_progress=False, timeout_s=1500)


@pytest.fixture(scope="session")
def gapped_run(tmp_path_factory) -> Path:
    """A real run of the diagnosis-scale case, 6 cycles, full dumps only at cycles 0, 3 and 6 (1 rank, ~1 min).

    Its history samples every cycle: the run whose metrics have rows between snapshot cycles, and
    enough cycles to fit an accumulation law.
    """
    from srmgen.run import run

    case = (REPO / "decks" / "diagnose_smoke.toml").read_text().replace("cycles = 3", "cycles = 6")
    assert "cycles = 6" in case and "[output]" not in case
    path = tmp_path_factory.mktemp("gapped") / "diagnose_gapped.toml"
    path.write_text(case + "\n[output]\nsnapshot_cycles = [3]\n")
    return run(path, np=1, runs_root=path.parent, show_progress=False, timeout_s=1800)


def pytest_terminal_summary(terminalreporter):
    """The fuzz harness's counts (inputs, tracebacks, accepted-invalid), when it ran."""
    fuzz = sys.modules.get("fuzz_inputs")
    if fuzz is not None and fuzz.SUMMARY:
        terminalreporter.write_sep("-", "fuzz harness: malformed inputs (issue 17)")
        for line in fuzz.SUMMARY:
            terminalreporter.write_line(line)
