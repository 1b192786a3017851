"""Shared fixtures: the study's numbers and the repository paths."""
from __future__ import annotations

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
