"""Many runs of one case, each in its own run folder: the engine of ensembles and sweeps.

Diagnosis and calibration need many runs of one case that differ only in
the seed, the effects and their parameters; a campaign (:mod:`srmgen.sweep`)
runs a grid of overrides of one case. Both hand their runs to the same
engine here: a :class:`Job` is one case file to run into one run folder, an
executor (:func:`local_executor`, a thread pool on this machine, or
:func:`dask_executor`, a Dask cluster) runs a task on each job and reports
each result as it comes.

A :class:`Variant` names a departure from a base case; :func:`run_all`
writes each variant as a self-contained case file, runs it in its own run
folder and returns the folders. The folder name carries a hash of the
variant's full input, of the deck this version of srmgen writes for it and
of the MPI ranks, so asking again for a variant that already ran (complete
or failed) reuses its folder instead of running it twice, a changed
generator or another rank count runs anew, and a folder is never
overwritten.

Each run is a child interpreter (:func:`srmgen.run.run_in_child`), because
the runner traps SIGINT/SIGTERM to stop LIGGGHTS cleanly and Python lets
only an interpreter's main thread do that, while both executors (a thread
pool, Dask's worker threads) run their tasks on other threads.
"""
from __future__ import annotations

import hashlib
import json
import signal
import sys
import threading
from collections.abc import Callable, Iterator
from concurrent import futures
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import tomli_w

from . import runfolder
from .deck import deck_text, preparation_key
from .errors import InputError
from .extras import require
from .progress import Tally
from .resolve import resolve
from .run import default_workers, run_in_child
from .spec import CaseSpec, parse_spec, to_input_dict

CASES_DIR = "cases"
RUNS_DIR = "runs"


# ------------------------------------------------------------------ the engine
@dataclass(frozen=True)
class Job:
    """One run to make (plain data, so it pickles to a Dask worker).

    Attributes
    ----------
    label : str
        The run's name in reports and progress lines.
    case_file : Path
        The self-contained case spec to run.
    run_dir : Path
        The run folder to create.
    np : int
        MPI ranks of the run.
    values : dict
        What sets this run apart from its base case (dotted key to value), for tables.
    packing_from : Path, optional
        A run folder whose prepared specimen this run loads instead of preparing its own
        (:func:`srmgen.run.load_packing`).
    """

    label: str
    case_file: Path
    run_dir: Path
    np: int
    values: dict = field(default_factory=dict)
    packing_from: Path | None = None


def run_job(job: Job) -> str:
    """Generate and run ``job`` in a child interpreter; its last error line when the child failed, else ""."""
    return run_in_child(job.case_file, job.run_dir, job.np, job.packing_from)


#: ``run_jobs(task, jobs, failed, report)``: ``task(job)`` for every job on the executor's workers, each
#: result passed to ``report(result, done, total)`` as it comes; returns the results in the jobs' order. A job
#: cancelled, or whose task raised, gets ``failed(job, reason)`` instead: one bad run must not lose the others.
RunJobs = Callable[[Callable[[Job], Any], list[Job], Callable[[Job, str], Any], Callable[[Any, int, int], None]],
                   list]


def _gather(pending: dict, as_completed: Callable, failed: Callable[[Job, str], Any],
            report: Callable[[Any, int, int], None], batch: str) -> list:
    """Wait for every job, in finishing order; results in submission order."""
    done = {}
    for future in as_completed(list(pending)):
        job = pending[future]
        if future.cancelled():
            result = failed(job, f"not run: the {batch} was interrupted")
        else:
            try:
                result = future.result()
            except Exception as exc:   # a lost worker or a crash reading one run must not lose the others
                result = failed(job, f"{type(exc).__name__}: {exc}")
        done[job.label] = result
        report(result, len(done), len(pending))
    return [done[job.label] for job in pending.values()]


@contextmanager
def _interrupt_cancels(queued: list, batch: str) -> Iterator[None]:
    """Ctrl-C stops the runs, not the batch, so what ran is still gathered.

    The run processes share the terminal's process group: Ctrl-C reaches
    each running one, which stops its LIGGGHTS and marks its run failed.
    The batch cancels the ``queued`` futures not yet started and keeps
    collecting. A library caller on another thread cannot trap signals and
    keeps Python's default.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def cancel(signum, frame):
        for future in queued:
            future.cancel()   # a running case refuses: it has the SIGINT itself
        print(f"srmgen {batch}: interrupted; the running cases stop, the queued ones are cancelled",
              file=sys.stderr, flush=True)

    previous = signal.signal(signal.SIGINT, cancel)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


@contextmanager
def local_executor(workers: int, batch: str = "ensemble", cancel_on_interrupt: bool = False) -> Iterator[RunJobs]:
    """Jobs on this machine, ``workers`` at a time (threads that wait on the run processes).

    ``batch`` names the runs in messages (``sweep``). With ``cancel_on_interrupt``, Ctrl-C cancels the
    queued jobs and the running ones end failed (:func:`_interrupt_cancels`); without it, Ctrl-C is Python's
    KeyboardInterrupt, raised once the pool has shut down (as a plain ``ThreadPoolExecutor`` does).
    """
    queued = []
    with futures.ThreadPoolExecutor(max_workers=workers) as pool, ExitStack() as stack:
        if cancel_on_interrupt:
            stack.enter_context(_interrupt_cancels(queued, batch))

        def run_jobs(task, jobs, failed, report):
            pending = {pool.submit(task, job): job for job in jobs}
            queued.extend(pending)
            return _gather(pending, futures.as_completed, failed, report, batch)

        yield run_jobs


@contextmanager
def dask_executor(workers: int, scheduler: str | None, batch: str = "ensemble") -> Iterator[RunJobs]:
    """Jobs on a Dask cluster: the one at ``scheduler``, or a LocalCluster of ``workers`` processes."""
    distributed = require("distributed", "dask", "--executor", "--executor dask")
    Client, LocalCluster, as_completed = distributed.Client, distributed.LocalCluster, distributed.as_completed

    with ExitStack() as stack:
        if scheduler:
            try:
                client = stack.enter_context(Client(scheduler, timeout="20s"))
            except OSError as exc:
                raise InputError("--scheduler", f"cannot connect to {scheduler}: {exc}",
                                 "the address of a running Dask scheduler, e.g. tcp://host:8786") from None
        else:
            # one thread per worker: a run's parallelism is its MPI ranks, not Dask threads
            cluster = stack.enter_context(LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                                       dashboard_address=None))
            client = stack.enter_context(Client(cluster))
        yield lambda task, jobs, failed, report: _gather(
            {client.submit(task, job, pure=False): job for job in jobs}, as_completed, failed, report, batch)


# ------------------------------------------------------------------ variants of one case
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
    return _keys(data, np)[0]


def packing_key(data: dict, np: int) -> str:
    """Key of the specimen a run of ``data`` on ``np`` ranks prepares: runs with equal keys prepare the
    same packing (:func:`srmgen.deck.preparation_key`), so one's can start the others' loading."""
    return _keys(data, np)[1]


def _keys(data: dict, np: int) -> tuple[str, str]:
    """:func:`run_key` and :func:`packing_key` of ``data`` from one resolution of the spec."""
    inputs = resolve(parse_spec(data)).inputs
    return (case_key({"case": data, "deck": deck_text(inputs), "np": np}),
            case_key({"preparation": preparation_key(inputs), "np": np}))


def share_packings(jobs: list[Job], done: dict[str, Path], keys: dict[Path, str]) -> tuple[list[Job], list[Job]]:
    """Split ``jobs`` into those that prepare a specimen and those that load one prepared by another.

    Parameters
    ----------
    jobs : list of Job
        The runs to make.
    done : dict
        Preparation key -> a finished run folder of an earlier call that prepared it.
    keys : dict
        Run folder -> preparation key, for every job.

    Returns
    -------
    (first, then) : lists of Job
        ``first`` prepare their own specimens (one per key that has no finished run); ``then`` carry
        ``packing_from`` (the run that prepares their key) and can start once ``first`` has ended.
    """
    donors = dict(done)
    first, then = [], []
    for job in jobs:
        key = keys[job.run_dir]
        if key in donors:
            then.append(replace(job, packing_from=donors[key]))
        else:
            donors[key] = job.run_dir
            first.append(job)
    return first, then


def _packing_of(run_dir: Path) -> str | None:
    """The run folder whose prepared specimen ``run_dir`` loaded (its manifest's ``packing_from``), if any."""
    manifest = run_dir / runfolder.MANIFEST_FILE
    return runfolder.read_json(manifest).get("packing_from", {}).get("run") if manifest.is_file() else None


def _outcome(variant: Variant, case_file: Path, run_dir: Path, error: str = "") -> Outcome:
    state = runfolder.status(run_dir) if (run_dir / runfolder.STATUS_FILE).is_file() else {"status": "missing"}
    status = state.get("status")
    if status not in ("complete", "failed"):
        return Outcome(variant, case_file, run_dir, "failed", error or f"run folder is {status!r}")
    return Outcome(variant, case_file, run_dir, status, state.get("reason", ""))


def run_all(base: CaseSpec, variants, work_dir: str | Path, np: int = 1, workers: int | None = None,
            progress: str | None = None, share: bool = True) -> dict[str, Outcome]:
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
    progress : str, optional
        A command name: then a line on stderr as each run ends (runs done / to run, elapsed, ETA,
        :class:`srmgen.progress.Tally`); runs reused from an earlier call are not counted.
    share : bool
        Runs whose decks prepare the same specimen (:func:`packing_key`: same seed, particles, cell and
        contact-history model; effects that act from the loading on) prepare it once: the first prepares,
        the others load its cycle-0 restart (:func:`share_packings`; the run's manifest says
        ``packing_from``). The loading of a shared packing agrees with the run's own to the last digits
        that chaos lets through (porosity within 1e-5 after 3 cycles, far below the seed spread).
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
    keyed = [(v, data, *_keys(data, np)) for v, data in keyed]
    try:
        (work / CASES_DIR).mkdir(parents=True, exist_ok=True)
        (work / RUNS_DIR).mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise runfolder.Unwritable("--work-dir", work, exc) from None
    planned, keys = [], {}
    for v, data, key, packing in keyed:
        case_file = work / CASES_DIR / f"{v.label}-{key}.toml"
        if not case_file.exists():
            case_file.write_text(tomli_w.dumps(data))
        planned.append((v, case_file, work / RUNS_DIR / f"{v.label}-{key}"))
        keys[planned[-1][2]] = packing
    todo = [Job(v.label, c, d, np) for v, c, d in planned if not d.exists()]
    prepared = {keys[d]: d for _, _, d in planned if d.exists() and 0 in runfolder.restarts(d)}
    first, then = share_packings(todo, prepared, keys) if share else (todo, [])
    errors = {}
    if todo:
        tally = Tally(len(todo), "run", prefix=progress or "", show=progress is not None)

        def report(result, _done, _total):
            job, error = result
            made = (job.run_dir / runfolder.STATUS_FILE).is_file()
            tally.finished(f"{job.label}: {runfolder.status(job.run_dir)['status'] if made else 'not made'}"
                           + (" (shared packing)" if job.packing_from else "") + (f", {error}" if error else ""))

        with local_executor(min(len(todo), workers or default_workers(np))) as run_jobs:
            # the runs that load a shared packing start once the runs that prepare them have ended; a
            # preparation that failed leaves its runs to prepare their own
            for second, wave in enumerate((first, then)):
                if second:
                    wave = [j if 0 in runfolder.restarts(j.packing_from) else replace(j, packing_from=None)
                            for j in wave]
                for job, (_, error) in zip(wave, run_jobs(lambda job: (job, run_job(job)), wave,
                                                          lambda job, reason: (job, reason), report)):
                    errors[job.run_dir] = error
        saved = sum(1 for _, _, d in planned if d in errors and _packing_of(d))
        if progress is not None and saved:
            print(f"srmgen {progress}: {saved} of {len(todo)} runs loaded a specimen another run prepared "
                  f"({saved} preparations saved)", file=sys.stderr, flush=True)
    return {v.label: _outcome(v, c, d, errors.get(d, "")) for v, c, d in planned}
