"""Shared fixtures: the study's numbers and the repository paths, the spec tests' base case and deck
helpers (kept in support.py, which child interpreters import too), decks rendered from tests/decks and
run, the suite's real runs; the fast tier's guard."""
from __future__ import annotations

import os
import sys
import tomllib
from pathlib import Path

import pytest

import support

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
def base_case() -> dict:
    """A small valid case spec (:data:`support.BASE`); a test changes a copy of it."""
    return support.BASE


@pytest.fixture(scope="session")
def decks() -> Path:
    """``decks/``: the folder the base case's relative paths are read from."""
    return support.DECKS


@pytest.fixture(scope="session")
def resolved():
    """``resolved(effect_names, parameters=None)``: the base case with those effects, resolved."""
    return support.resolved


@pytest.fixture(scope="session")
def matrix_line():
    """``matrix_line(text, name, phase="loading")``: a per-type-pair property's values in a deck."""
    return support.matrix_line


#: compute pair/gran/local keywords used by srmgen's decks (22 columns).
STANDARD_KEYWORDS = ["pos", "id", "force", "force_normal", "force_tangential", "contactPoint", "delta"]


@pytest.fixture(scope="session")
def run_deck():
    """``run_deck(template, workdir, np_ranks=2, **params)``: render ``tests/decks/<template>`` into
    ``workdir/in.deck`` and run it with the real LIGGGHTS binary; fails the test on a LIGGGHTS error."""
    import jinja2

    from post.readers import local_column_names
    from srmgen import liggghts

    env = jinja2.Environment(loader=jinja2.FileSystemLoader(REPO / "tests" / "decks"),
                             undefined=jinja2.StrictUndefined, keep_trailing_newline=True)

    def run(template: str, workdir: Path, np_ranks: int = 2, **params) -> liggghts.Completed:
        params.setdefault("keywords", STANDARD_KEYWORDS)
        params.setdefault("ncols", len(local_column_names(params["keywords"])))
        deck = workdir / "in.deck"
        deck.write_text(env.get_template(template).render(**params))
        done = liggghts.run(deck, workdir, np=np_ranks, timeout_s=120)
        assert done.ok, "\n".join(done.error_lines) or done.output[-2000:]
        return done

    return run


@pytest.fixture(scope="session")
def write_plate():
    """``write_plate(path, z, lo, hi, normal_up)``: a square two-triangle ASCII STL plate at height ``z`` (m)."""
    import numpy as np
    import trimesh

    def write(path: Path, z: float, lo: float, hi: float, normal_up: bool) -> None:
        vertices = np.array([[lo, lo, z], [hi, lo, z], [hi, hi, z], [lo, hi, z]])
        faces = np.array([[0, 1, 2], [0, 2, 3]]) if normal_up else np.array([[0, 2, 1], [0, 3, 2]])
        trimesh.Trimesh(vertices, faces, process=False).export(path, file_type="stl_ascii")

    return write


@pytest.fixture(scope="session")
def periodic_run_from_deck():
    """``periodic_run_from_deck(root, deck, name, edit)``: ``decks/<deck>`` in the periodic cell, renamed
    ``name``, its gradation made absolute, changed in place by ``edit(data)``, written as
    ``root/<name>.toml`` and run in this process on one rank into ``root/run`` (at most 10 minutes);
    returns the run folder."""
    import tomli_w

    from srmgen.run import run

    def make(root: Path, deck: str, name: str, edit) -> Path:
        data = tomllib.loads((REPO / "decks" / deck).read_text())
        data["name"] = name
        data["material"]["gradation"] = str(REPO / "decks" / data["material"]["gradation"])
        data["specimen"]["cell"] = "periodic"
        edit(data)
        case = root / f"{name}.toml"
        case.write_text(tomli_w.dumps(data))
        return run(case, np=1, out=root / "run", show_progress=False, timeout_s=600)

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
