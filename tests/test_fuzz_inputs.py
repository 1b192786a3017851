"""Issue 17's fuzz harness: generated malformed inputs to every command, each refused in one line.

For every input of :mod:`fuzz_inputs` (a case, sieve curve, campaign,
measurement table, LIGGGHTS dump, run-folder file, STL scan or flag,
broken in one place) the command must exit with status 2 and print exactly
one line on stderr, ``srmgen: error: FIELD: problem (allowed: RANGE)``,
naming the field that was broken; no traceback, and no file written or
changed. The counts are printed at the end of the test session (and kept
in the README). Nothing here runs LIGGGHTS: a refusal happens before.
"""
from __future__ import annotations

import collections
import os
import subprocess
import sys

import numpy as np
import pytest

import fuzz_inputs as fuzz
from srmgen import cli, deckplan, resolve, spec
from srmgen.errors import InputError, require_range

CASES = fuzz.all_cases()
KINDS = {"case TOML", "gradation CSV", "gradation TOML", "campaign TOML", "measurement CSV", "LIGGGHTS dump",
         "run-folder file", "STL scan", "CLI flag"}
VERDICTS = ("refused", "traceback", "accepted", "message", "wrote")


def _commands() -> set[str]:
    """Every command of the CLI, ``shapes`` as its two subcommands."""
    top = set(cli.build_parser().subcommands) - {"shapes"}
    return top | {"shapes show", "shapes import"}


@pytest.fixture(scope="module")
def outcomes(tmp_path_factory):
    root = tmp_path_factory.mktemp("fuzz")
    results = [fuzz.execute(case, root / f"{i:04d}") for i, case in enumerate(CASES)]
    fuzz.SUMMARY[:] = summary(results)
    return results


def summary(results) -> list[str]:
    """Counts per command and per input kind: inputs, tracebacks, accepted-invalid, badly worded, wrote."""
    def table(key) -> list[str]:
        groups = collections.defaultdict(collections.Counter)
        for o in results:
            groups[key(o.case)][o.verdict] += 1
        rows = [f"  {'':24s} {'inputs':>6s} {'tracebacks':>10s} {'accepted':>8s} {'message':>7s} {'wrote':>5s}"]
        for name, c in sorted(groups.items()):
            rows.append(f"  {name:24s} {sum(c.values()):6d} {c['traceback']:10d} {c['accepted']:8d} "
                        f"{c['message']:7d} {c['wrote']:5d}")
        return rows

    total = collections.Counter(o.verdict for o in results)
    return [f"{len(results)} generated malformed inputs: {total['refused']} refused as promised, "
            f"{total['traceback']} tracebacks, {total['accepted']} accepted-invalid, {total['message']} badly "
            f"worded, {total['wrote']} wrote files",
            "per command:", *table(lambda c: c.command), "per input kind:", *table(lambda c: c.kind)]


def _failures(outcomes, verdict: str) -> str:
    bad = [o for o in outcomes if o.verdict == verdict]
    return "\n".join(f"{o.case.label} (field {o.case.field}): exit {o.code}, stderr {o.stderr.strip()[:300]!r}"
                     + (f", escaped {o.escaped.strip().splitlines()[-1]}" if o.escaped else "")
                     + (f", changed {o.changed[:4]}" if o.changed else "") for o in bad)


def test_at_least_200_inputs_over_every_command_and_input_kind():
    assert len(CASES) >= 200
    assert _commands() <= {c.command for c in CASES}
    assert {c.kind for c in CASES} == KINDS
    assert len({c.label for c in CASES}) == len(CASES), "every input is named once"


def test_the_inputs_are_the_same_on_every_run():
    again = fuzz.all_cases()
    assert [(c.argv, c.files, c.field) for c in again] == [(c.argv, c.files, c.field) for c in CASES]


def test_non_utf8_and_structurally_wrong_files_are_among_them():
    names = [c.name for c in CASES]
    assert sum("non-UTF-8" in n or "UTF-16" in n or "Latin-1" in n for n in names) >= 25
    assert sum("random bytes" in n for n in names) >= 6
    assert sum(any(w in n for w in ("a list", "a string", "not a table", "= 3", "directory", "ragged"))
               for n in names) >= 20


def test_no_traceback(outcomes):
    assert not _failures(outcomes, "traceback"), _failures(outcomes, "traceback")


def test_no_malformed_input_is_accepted(outcomes):
    assert not _failures(outcomes, "accepted"), _failures(outcomes, "accepted")


def test_one_line_naming_the_field_and_the_allowed_range(outcomes):
    assert not _failures(outcomes, "message"), _failures(outcomes, "message")


def test_nothing_is_written(outcomes):
    assert not _failures(outcomes, "wrote"), _failures(outcomes, "wrote")
    assert all(o.stdout == "" for o in outcomes if o.verdict == "refused")


@pytest.mark.slow       # a subprocess per input kind: 11 s
def test_a_real_process_says_the_same(outcomes, tmp_path):
    """One input of each kind and command through ``python -m srmgen.cli``: the in-process harness is faithful."""
    sample = {}
    for o in outcomes:
        sample.setdefault((o.case.kind, o.case.command.split()[0]), o)
    env = dict(os.environ, SRMGEN_LIGGGHTS=fuzz.NO_LIGGGHTS)
    for i, (key, o) in enumerate(sorted(sample.items())[::3]):     # a third of them: imports cost 1 s each
        folder = tmp_path / str(i)
        folder.mkdir()
        fuzz.materialise(o.case, folder)
        result = subprocess.run([sys.executable, "-m", "srmgen.cli", *o.case.argv], cwd=folder, env=env,
                                capture_output=True, text=True, timeout=120)
        assert (result.returncode, result.stderr.strip()) == (o.code, o.stderr.strip()), o.case.label


# ------------------------------------------------------------------ the items, one by one
def test_numbers_in_messages_are_printed_plainly():
    with pytest.raises(InputError) as caught:
        require_range("seed", np.int64(-1), 1, 2**31 - 1)
    assert str(caught.value) == "seed: -1 is out of range (allowed: [1, 2147483647])"
    for value in ("0.1", True, float("inf"), float("nan"), [1]):
        with pytest.raises(InputError):
            require_range("x", value, 0, 1)


def _allowed(exc: InputError) -> tuple[float, float]:
    """The bounds of an allowed range such as ``[4.66e-11, 7.47e-06) s for this case``."""
    lo, hi = exc.allowed.split(")")[0].strip("[(").split(",")
    return float(lo), float(hi)


def test_the_derived_timestep_range_is_the_one_the_deck_can_run():
    with pytest.raises(InputError) as caught:
        resolve.resolve(spec.parse_spec(fuzz.with_key(fuzz.CASE, "resolution.timestep_s", 1e-2), fuzz.REPO / "decks"))
    assert caught.value.field == "resolution.timestep_s"
    lo, hi = _allowed(caught.value)
    for inside in (lo * 1.01, 0.99 * hi):     # inside the range the message gives: a deck is planned
        case = resolve.resolve(spec.parse_spec(fuzz.with_key(fuzz.CASE, "resolution.timestep_s", inside),
                                               fuzz.REPO / "decks"))
        plan = deckplan.plan(case.inputs)
        assert max(plan.steps_per_cycle, plan.settle_steps, plan.approach_chunk_steps) <= deckplan.MAX_RUN_STEPS


def test_the_lowest_frequency_allowed_fits_a_cycle_into_one_run():
    with pytest.raises(InputError) as caught:
        resolve.resolve(spec.parse_spec(fuzz.with_key(fuzz.CASE, "loading.frequency_hz", 1e-300), fuzz.REPO / "decks"))
    lowest = float(caught.value.allowed.split()[1])
    case = resolve.resolve(spec.parse_spec(fuzz.with_key(fuzz.CASE, "loading.frequency_hz", lowest),
                                           fuzz.REPO / "decks"))
    assert deckplan.plan(case.inputs).steps_per_cycle <= deckplan.MAX_RUN_STEPS


def test_an_all_rattler_packing_prints_n_a_not_none(tmp_path, capsys):
    """Two spheres far apart: no contacts, both rattlers; the metrics are undefined, not an error."""
    rows = [[1, 1, 0.5, 0.5, 0.5, 0.2], [2, 1, 2.5, 2.5, 2.5, 0.2]]
    (tmp_path / "d.txt").write_text(fuzz.dump_text(rows))
    assert cli.main(["metrics", "--dump", str(tmp_path / "d.txt")]) == 0
    out, err = capsys.readouterr()
    assert err == "" and "mechanical coordination n/a (2 rattlers)" in out and "None" not in out
