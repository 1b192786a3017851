"""Variants of one case (other seeds, other effects) run side by side, each once.

Diagnosis and calibration need many runs of one case that differ only in
the seed, the effects and their parameters. A :class:`Variant` names such a
difference; :func:`run_all` writes each variant as a self-contained case
file, runs it in its own run folder and returns the folders. The folder name
carries a hash of the variant's full input, of the deck this version of
srmgen writes for it and of the MPI ranks, so asking again for a variant
that already ran (complete or failed) reuses its folder instead of running
it twice, a changed generator or another rank count runs anew, and a folder
is never overwritten.

Each run is a child interpreter (:func:`srmgen.run.run_in_child`),
``workers`` at a time.
"""
from __future__ import annotations

import hashlib
import json
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import tomli_w

from . import runfolder
from .deck import deck_text
from .errors import InputError
from .resolve import resolve
from .run import default_workers, run_in_child
from .spec import CaseSpec, parse_spec, to_input_dict

CASES_DIR = "cases"
RUNS_DIR = "runs"


@dataclass(frozen=True)
class Variant:
    """One departure from a base case.

    ``label`` names the variant in reports (``baseline-s2``,
    ``rolling_resistance``); ``effects`` are added to the base case's,
    ``effect_parameters`` override per effect.
    """

    label: str
    seed: int
    effects: tuple[str, ...] = ()
    effect_parameters: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Outcome:
    variant: Variant
    case_file: Path
    run_dir: Path
    status: str          # complete | failed
    reason: str = ""

    @property
    def ok(self) -> bool:
        return self.status == "complete"


def case_data(base: CaseSpec, variant: Variant) -> dict:
    """The self-contained input spec of ``variant`` of ``base``."""
    data = to_input_dict(base)
    data["name"] = f"{base.name}-{variant.label}"
    data["seed"] = variant.seed
    data["effects"] = list(base.effects) + [e for e in variant.effects if e not in base.effects]
    params = {name: dict(values) for name, values in base.effect_parameters.items()}
    for name, values in variant.effect_parameters.items():
        params.setdefault(name, {}).update(values)
    data["effect_parameters"] = params
    return data


def case_key(data: dict) -> str:
    """Short content hash of an input spec (stable across runs and machines)."""
    text = json.dumps(data, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def run_key(data: dict, np: int) -> str:
    """Key of a run of the input spec ``data`` on ``np`` ranks: the spec, the deck this version of
    srmgen writes for it (a run made by another generator is not reused) and the ranks (np = 1 and
    np = 2 are different realisations). Raises InputError for a bad spec."""
    return case_key({"case": data, "deck": deck_text(resolve(parse_spec(data)).inputs), "np": np})


def _outcome(variant: Variant, case_file: Path, run_dir: Path, error: str = "") -> Outcome:
    state = runfolder.status(run_dir) if (run_dir / runfolder.STATUS_FILE).is_file() else {"status": "missing"}
    status = state.get("status")
    if status not in ("complete", "failed"):
        return Outcome(variant, case_file, run_dir, "failed", error or f"run folder is {status!r}")
    return Outcome(variant, case_file, run_dir, status, state.get("reason", ""))


def run_all(base: CaseSpec, variants, work_dir: str | Path, np: int = 1, workers: int | None = None
            ) -> dict[str, Outcome]:
    """Run every variant not run before; returns {label: Outcome} in the given order.

    Parameters
    ----------
    base : CaseSpec
        The checked base case.
    variants : sequence of Variant
        Labels must be unique.
    work_dir : path
        Holds ``cases/`` (the variant case files) and ``runs/`` (their run folders).
    np : int
        MPI ranks per run.
    workers : int, optional
        Runs at a time; default ``cpu_count // np``.
    """
    variants = list(variants)
    labels = [v.label for v in variants]
    if len(set(labels)) != len(labels):
        raise ValueError(f"variant labels must be unique: {labels}")
    if np < 1:
        raise InputError("--np", f"{np} ranks", ">= 1")
    if workers is not None and workers < 1:
        raise InputError("--workers", f"{workers} runs at a time", ">= 1")
    work = Path(work_dir)
    # every variant is checked (a bad one refused) before the work folder is touched
    keyed = [(v, case_data(base, v)) for v in variants]
    keyed = [(v, data, run_key(data, np)) for v, data in keyed]
    try:
        (work / CASES_DIR).mkdir(parents=True, exist_ok=True)
        (work / RUNS_DIR).mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise runfolder.Unwritable("--work-dir", work, exc) from None
    planned = []
    for v, data, key in keyed:
        case_file = work / CASES_DIR / f"{v.label}-{key}.toml"
        if not case_file.exists():
            case_file.write_text(tomli_w.dumps(data))
        planned.append((v, case_file, work / RUNS_DIR / f"{v.label}-{key}"))
    todo = [(c, d) for _, c, d in planned if not d.exists()]
    errors = {}
    if todo:
        with ThreadPoolExecutor(max_workers=min(len(todo), workers or default_workers(np))) as pool:
            for (_, d), error in zip(todo, pool.map(lambda job: run_in_child(*job, np), todo)):
                errors[d] = error
    return {v.label: _outcome(v, c, d, errors.get(d, "")) for v, c, d in planned}
