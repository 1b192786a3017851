"""``srmgen run CASE --seeds N``: one case at N seeds, each its own run folder under one parent.

The replicates are variants of the case that differ only in the seed, run by
:func:`srmgen.ensemble.run_all` (the runner of diagnose and calibrate: a
replicate already run is reused, ``workers`` at a time). The seeds are the
case's own, then the offsets diagnose uses for its baseline
(:data:`srmgen.diagnose.SEED_STRIDE`), so the first replicate is the case
itself. The parent folder holds::

    cases/<label>-<key>.toml    the replicates' case files (ensemble)
    runs/<label>-<key>/         their run folders, each post-processed (metrics.json)
    seedset.json                the case, the seeds and each replicate's folder and status
    seed_metrics.json           mean and spread per cycle of every per-cycle metric (post.seedset)
    seed_bands.png              the main ones with their band

``srmgen compare`` takes the parent folder as one simulation: the mean of
the replicates, their spread as its band.
"""
from __future__ import annotations

from pathlib import Path

from . import liggghts, runfolder
from .ensemble import Variant, run_all
from .errors import InputError
from .runfolder import BANDS_FILE, SEED_METRICS_FILE, SEEDSET_FILE, Replicate, SeedSet, is_seed_set
from .spec import load_spec

#: Each seed is a run; a hundred already take hours (the limit diagnose keeps for its replicates).
MAX_SEEDS = 100


def seed_values(case_seed: int, n: int) -> list[int]:
    """The ``n`` seeds of a set: the case's, then diagnose's baseline offsets (checked: [2, MAX_SEEDS])."""
    from .diagnose import SEED_STRIDE

    if isinstance(n, bool) or not isinstance(n, int) or not 2 <= n <= MAX_SEEDS:
        raise InputError("--seeds", f"{n} seeds", f"an integer in [2, {MAX_SEEDS}] (a spread needs two)")
    return [case_seed + k * SEED_STRIDE for k in range(n)]


def run_seeds(case, n: int, out=None, np: int = 1, workers: int | None = None,
              runs_root: Path = Path("runs")) -> SeedSet:
    """Run ``case`` at ``n`` seeds under one parent folder, post-process each, summarise the set.

    Parameters
    ----------
    case : path
        A case spec (.toml).
    n : int
        Seeds, [2, :data:`MAX_SEEDS`].
    out : path, optional
        The parent folder (default ``runs/<name>-seeds-<time>``); an existing
        seed set of the same case is continued (replicates already run are kept).
    np : int
        MPI ranks per run.
    workers : int, optional
        Runs at a time (default: cores // np).

    Raises
    ------
    InputError
        A bad case, ``--seeds`` out of range, ``--out`` an existing folder that is
        not a seed set of this case; nothing is written then.
    """
    if not Path(case).is_file():
        raise InputError("case", f"{case} is not a file", "a case spec (.toml); --seeds does not take a run folder")
    spec = load_spec(case)
    seeds = seed_values(spec.seed, n)
    parent = Path(out) if out is not None else runfolder.default_run_dir(runs_root, f"{spec.name}-seeds")
    if parent.exists() and any(parent.iterdir()):
        if not is_seed_set(parent) or SeedSet.open(parent).case_name != spec.name:
            raise InputError("--out", f"{parent} exists and is not a seed set of {spec.name!r}",
                             "a new or empty folder, or a seed set of the same case to continue")
    liggghts.check_ranks(np, False)
    liggghts.find_launcher(np)                  # no parent folder for a machine without LIGGGHTS
    outcomes = run_all(spec, [Variant(f"seed{s}", s) for s in seeds], parent, np=np, workers=workers,
                       progress="run --seeds")
    found = SeedSet(parent, spec.name, tuple(Replicate(o.variant.seed, o.run_dir, o.status, o.reason)
                                             for o in outcomes.values()))
    runfolder.write_json_atomic(parent / SEEDSET_FILE, found.to_json())
    summarise(found)
    return found


def summarise(found: SeedSet) -> Path:
    """Post-process every complete replicate (metrics.json) and write the set's mean and spread."""
    from post import seedset
    from post.rundir import write_metrics

    metrics = {}
    for replicate in found.complete:
        path = replicate.run_dir / runfolder.METRICS_FILE
        metrics[replicate.run_dir.name] = runfolder.read_json(path if path.is_file() else write_metrics(replicate.run_dir))
    summary = seedset.summary(metrics)
    summary["case"], summary["seeds"] = found.case_name, [r.seed for r in found.complete]
    runfolder.write_json_atomic(found.path / SEED_METRICS_FILE, summary)
    if metrics:
        seedset.band_figure(summary, found.path / BANDS_FILE, found.case_name)
    return found.path / SEED_METRICS_FILE
