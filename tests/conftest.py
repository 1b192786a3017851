"""Shared fixtures: the study's numbers and the repository paths."""
from __future__ import annotations

import sys
import tomllib
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
PAPER_TOML = REPO.parent / "shared" / "reference" / "paper.toml"


@pytest.fixture(scope="session")
def paper() -> dict:
    """The study's tables (external reference; must exist beside the repository)."""
    assert PAPER_TOML.is_file(), f"reference numbers missing: {PAPER_TOML}"
    return tomllib.loads(PAPER_TOML.read_text())


@pytest.fixture(scope="session")
def repo() -> Path:
    return REPO


@pytest.fixture(scope="session")
def smoke_run(tmp_path_factory) -> Path:
    """One real end-to-end run of ``decks/smoke.toml`` on two ranks, shared by the suite."""
    from srmgen.run import run

    root = tmp_path_factory.mktemp("runs")
    return run(REPO / "decks" / "smoke.toml", np=2, runs_root=root, show_progress=False, timeout_s=1500)


def pytest_terminal_summary(terminalreporter):
    """The fuzz harness's counts (inputs, tracebacks, accepted-invalid), when it ran."""
    fuzz = sys.modules.get("fuzz_inputs")
    if fuzz is not None and fuzz.SUMMARY:
        terminalreporter.write_sep("-", "fuzz harness: malformed inputs (issue 17)")
        for line in fuzz.SUMMARY:
            terminalreporter.write_line(line)
