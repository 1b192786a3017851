"""Campaigns: one base case, a grid of overrides, every grid point run in its own run folder.

A campaign file names a base case and a grid of dotted case keys, each
with a list of values; their cartesian product (times the optional seeds)
gives the cases::

    name = "smoke_frequency"          # default: the file's stem
    base = "../smoke.toml"            # relative to the campaign file
    seeds = [1, 2]                    # optional: every grid point once per seed
    [grid]
    "loading.frequency_hz" = [5, 10]
    "material.rock_content_percent" = [30, 50]

A campaign whose cases are not a product (the study's: two modes at one
rock content, one mode at three) lists them as ``points``, each a table
of dotted keys; the cases are then every point times the grid (if any)
times the seeds.

Every derived case is checked by :func:`srmgen.spec.parse_spec` and
resolved before anything is written, so a bad key or value is one
:class:`~srmgen.errors.InputError` naming it. The campaign folder holds
``campaign.toml`` (as given), ``cases/*.toml`` (the derived cases),
``runs/*`` (one run folder per case), and, once every case has ended,
``results.csv``, ``results.json`` and ``plastic_strain.png``. It is never
overwritten; ``resume=True`` continues one made from the same campaign file:
finished cases are kept, interrupted or crashed ones resumed from their last
restart, the ones never started run.

The cases are jobs of the engine of many runs (:mod:`srmgen.ensemble`):
each runs in a child interpreter on its executor, a thread pool on this
machine or a Dask cluster, which calls :func:`run_case` for each.
"""
from __future__ import annotations

import copy
import csv
import itertools
import json
import os
import sys
from dataclasses import dataclass
from pathlib import Path

import tomli_w

from . import inputfiles, runfolder
from .ensemble import CASES_DIR, RUNS_DIR, Job, dask_executor, local_executor, run_job
from .errors import InputError, plain
from .resolve import resolve
from .run import continue_in_child, default_workers
from .spec import NAME_MAX, SEED_RANGE, check_int, check_name, parse_spec

CAMPAIGNS_ROOT = Path("campaigns")
CAMPAIGN_FILE = "campaign.toml"
TABLE_CSV = "results.csv"
TABLE_JSON = runfolder.CAMPAIGN_RESULTS_FILE
PLOT_FILE = "plastic_strain.png"
EXECUTORS = ("local", "dask")
CAMPAIGN_KEYS = {"name", "base", "seeds", "grid", "points"}
GRID_ALLOWED = "a table of dotted case keys, each with a non-empty list of values"
POINTS_ALLOWED = "a non-empty list of tables of dotted case keys (one case each)"
# A run that ended for one of these reasons did not finish its own course: a resumed sweep continues it.
UNFINISHED = ("interrupted", "stopped after cycle", "LIGGGHTS exited with code")
RESULT_COLUMNS = ("status", "failure", "achieved_porosity", "achieved_rock_content_percent", "plastic_axial_strain",
                  "resilient_axial_strain", "wall_time_s", "run_dir")


# ------------------------------------------------------------------ the campaign
@dataclass(frozen=True)
class CasePoint:
    """One derived case: its grid values and its full case spec.

    Attributes
    ----------
    name : str
        Case name (``<campaign>-<index>``), also the file and run-folder name.
    values : dict
        Dotted key to value for every grid key (and ``seed`` with seeds).
    data : dict
        The derived case spec as written to ``cases/<name>.toml``.
    """

    name: str
    values: dict
    data: dict


@dataclass(frozen=True)
class Campaign:
    """A checked campaign: every point has passed the case parser and resolver."""

    name: str
    source: Path
    base_path: Path
    keys: tuple[str, ...]
    points: tuple[CasePoint, ...]


def load_campaign(path: str | Path) -> Campaign:
    """Read a campaign file and check every case it derives.

    Raises
    ------
    InputError
        A bad campaign field, or a derived case the case parser refuses
        (the error names the dotted key, with the case it came from).
    """
    path = Path(path)
    data = _read_toml(path, "campaign")
    unknown = sorted(set(data) - CAMPAIGN_KEYS)
    if unknown:
        raise InputError(unknown[0], "unknown campaign key", ", ".join(sorted(CAMPAIGN_KEYS)))
    # its cases are named <name>-NN, and a case name is at most NAME_MAX long
    name = check_name("name", data.get("name", path.stem), NAME_MAX - 10)
    base_path = _base_path(data.get("base"), path.parent)
    base = _read_toml(base_path, "base")
    points = _points(data.get("points"))
    grid = _grid(data.get("grid"), required=not points)
    point_keys = [key for point in points for key in point]
    seeds = _seeds(data.get("seeds"), {*grid, *point_keys})
    keys = tuple(dict.fromkeys(point_keys + list(grid))) + (("seed",) if seeds else ())
    values = [{**point, **dict(zip(grid, combo))} for point in (points or [{}])
              for combo in itertools.product(*grid.values())]
    if seeds:
        values = [{**v, "seed": seed} for v in values for seed in seeds]
    width = max(2, len(str(len(values))))
    points = tuple(derive_case(base, base_path.parent, f"{name}-{i:0{width}d}", v)
                   for i, v in enumerate(values, start=1))
    return Campaign(name, path, base_path, keys, points)


def _read_toml(path: Path, field_name: str) -> dict:
    return inputfiles.read_toml(path, field_name, "an existing .toml file")


def _base_path(value, campaign_dir: Path) -> Path:
    if not isinstance(value, str) or not value:
        raise InputError("base", f"{value!r} is not a file name" if value is not None else "missing",
                         "the base case file, relative to the campaign file")
    path = campaign_dir / value
    if not path.is_file():
        raise InputError("base", f"{value!r} not found next to the campaign file ({path})",
                         "an existing case .toml, relative to the campaign file")
    return path


def _grid(grid, required: bool = True) -> dict[str, list]:
    if grid is None and not required:
        return {}
    if not isinstance(grid, dict) or not grid:
        raise InputError("grid", "missing or empty" if not grid else f"{grid!r} is not a table", GRID_ALLOWED)
    for key, values in grid.items():
        _check_key("grid", key)
        if not isinstance(values, list) or not values:
            raise InputError(f"grid.{key}", f"{plain(values)} is not a non-empty list", GRID_ALLOWED)
    return grid


def _check_key(field_name: str, key: str) -> None:
    if not all(key.split(".")):
        raise InputError(field_name, f"key {key!r} is not a dotted case key", GRID_ALLOWED)
    if key == "name":
        raise InputError(f"{field_name}.name", "case names are given by the campaign", "any case key but name")


def _points(points) -> list[dict]:
    if points is None:
        return []
    if not isinstance(points, list) or not points or not all(isinstance(p, dict) and p for p in points):
        raise InputError("points", f"{plain(points)} is not a list of tables", POINTS_ALLOWED)
    for point in points:
        for key in point:
            _check_key("points", key)
    return points


def _seeds(seeds, keys: set) -> tuple:
    if seeds is None:
        return ()
    if "seed" in keys:
        raise InputError("seeds", "cannot be combined with a case key 'seed' of the grid or points",
                         "one of seeds, a grid or points key seed")
    allowed = f"a non-empty list of distinct integers in [{SEED_RANGE[0]}, {SEED_RANGE[1]}]"
    if not isinstance(seeds, list) or not seeds:
        raise InputError("seeds", f"{plain(seeds)} is not a non-empty list", allowed)
    for seed in seeds:
        check_int("seed", seed, *SEED_RANGE)      # each is a case's seed
    if len(set(seeds)) != len(seeds):
        raise InputError("seeds", f"{plain(seeds)} repeats a seed (the cases would be the same)", allowed)
    return tuple(seeds)


def derive_case(base: dict, base_dir: Path, name: str, values: dict) -> CasePoint:
    """The base case with ``values`` set at their dotted keys, checked like any case file.

    A relative gradation path that resolves next to the base case is made
    absolute, so the derived file reads the same curve from its own folder.
    """
    data = copy.deepcopy(base)
    data["name"] = name
    for key, value in values.items():
        _set_dotted(data, key, value)
    material = data.get("material")
    if isinstance(material, dict) and isinstance(material.get("gradation"), str):
        beside_base = base_dir / material["gradation"]
        if beside_base.is_file():
            material["gradation"] = str(beside_base.resolve())
    try:
        resolve(parse_spec(data, base_dir=base_dir))
    except InputError as exc:
        raise InputError(exc.field, f"{exc.problem} (campaign case {name}: {describe(values)})",
                         exc.allowed) from None
    return CasePoint(name, values, data)


def _set_dotted(data: dict, key: str, value) -> None:
    *tables, leaf = key.split(".")
    node = data
    for depth, part in enumerate(tables, start=1):
        node = node.setdefault(part, {})
        if not isinstance(node, dict):
            raise InputError(f"grid.{key}", f"{'.'.join(tables[:depth])} is not a table in the base case",
                             "a dotted key into the case spec")
    node[leaf] = value


def describe(values: dict) -> str:
    """``key=value, ...`` of a case's grid values."""
    return ", ".join(f"{k}={json.dumps(v, default=str)}" for k, v in values.items())


# ------------------------------------------------------------------ one case
@dataclass(frozen=True)
class CaseResult:
    """One row of the results table, plus the case's plastic strain per cycle for the plot.

    ``achieved_porosity`` and the strains are fractions; ``wall_time_s`` is
    the runner's LIGGGHTS wall time. Strains are given for complete runs only.
    """

    name: str
    values: dict
    status: str
    failure: str
    run_dir: Path
    achieved_porosity: float | None = None
    achieved_rock_content_percent: float | None = None
    plastic_axial_strain: float | None = None
    resilient_axial_strain: float | None = None
    wall_time_s: float | None = None
    plastic_strain_by_cycle: tuple[tuple[int, float], ...] = ()

    def row(self, campaign_dir: Path) -> dict:
        """Table row: case name, grid values, results; ``run_dir`` relative to the campaign folder."""
        row = {"case": self.name, **self.values}
        row.update({column: getattr(self, column) for column in RESULT_COLUMNS})
        row["run_dir"] = os.path.relpath(self.run_dir, campaign_dir)
        return row


def run_case(job: Job) -> CaseResult:
    """Generate and run one case in a child interpreter, then read its results.

    A case that fails (bad deck, LIGGGHTS error, a load not carried) is a
    ``failed`` result, never an exception.
    """
    return collect(job, run_job(job) or "the case left no summary")


def failed_case(job: Job, reason: str) -> CaseResult:
    """The row of a case that did not run to a result (cancelled, or its worker lost)."""
    return CaseResult(job.label, job.values, "failed", reason, job.run_dir)


def collect(job: Job, reason_if_missing: str) -> CaseResult:
    """A case's row from its run folder: ``summary.json``, and ``metrics.json`` (computed if absent)."""
    summary_path = job.run_dir / runfolder.SUMMARY_FILE
    if not summary_path.is_file():
        return failed_case(job, reason_if_missing)
    summary = runfolder.read_json(summary_path)
    curve = plastic_curve(job.run_dir) if summary["status"] == "complete" else ()
    last = curve[-1] if curve else None
    return CaseResult(
        job.label, job.values, summary["status"], summary.get("failure", ""), job.run_dir,
        achieved_porosity=summary.get("achieved_porosity"),
        achieved_rock_content_percent=summary.get("achieved_rock_content"),
        plastic_axial_strain=None if last is None else last[1],
        resilient_axial_strain=None if last is None else last[2],
        wall_time_s=summary.get("wall_time_s"),
        plastic_strain_by_cycle=tuple((cycle, plastic) for cycle, plastic, _ in curve),
    )


def plastic_curve(run_dir: Path) -> list[tuple[int, float, float | None]]:
    """(cycle, plastic, resilient axial strain) per cycle from metrics.json (written by post.rundir if absent)."""
    # imported here, as matplotlib below: the case processes import this module and need neither
    from post.rundir import write_metrics

    path = run_dir / runfolder.METRICS_FILE
    metrics = runfolder.read_json(path if path.is_file() else write_metrics(run_dir))
    return [(row["cycle"], row["plastic_axial_strain"], row.get("resilient_axial_strain"))
            for row in metrics["cycles"] if row.get("plastic_axial_strain") is not None]


# ------------------------------------------------------------------ the sweep
@dataclass(frozen=True)
class SweepResult:
    """A finished sweep: its folder, one result per case (campaign order) and the files written."""

    folder: Path
    cases: tuple[CaseResult, ...]
    table_csv: Path
    table_json: Path
    plot: Path

    @property
    def ok(self) -> bool:
        return all(case.status == "complete" for case in self.cases)

    def rows(self) -> list[dict]:
        return [case.row(self.folder) for case in self.cases]


def sweep(campaign_path: str | Path, executor: str = "local", workers: int | None = None, np: int = 1,
          scheduler: str | None = None, out: str | Path | None = None, show_progress: bool = True,
          resume: bool = False) -> SweepResult:
    """Run every case of a campaign and gather the results table and comparison plot.

    Parameters
    ----------
    campaign_path : path
        The campaign TOML file.
    executor : {"local", "dask"}
    workers : int, optional
        Cases at a time (local) or LocalCluster workers (dask without a
        scheduler); default ``max(1, cpu_count // np)``.
    np : int
        MPI ranks per case.
    scheduler : str, optional
        Address of a running Dask scheduler (dask only).
    out : path, optional
        Campaign folder to create (default ``campaigns/<name>-<time>``).
    resume : bool
        Continue the campaign folder ``out`` (made by an earlier sweep of the
        same campaign file): its finished cases are kept (:func:`finished`), the
        others run or resumed (:func:`continue_case`).

    Raises
    ------
    InputError
        Bad options or campaign, before any folder is made.
    """
    workers = _check_options(executor, workers, np, scheduler)
    campaign = load_campaign(campaign_path)
    destination = Path(out) if out else runfolder.default_run_dir(CAMPAIGNS_ROOT, campaign.name)
    if resume:
        _check_resumable(campaign, destination, out)
    if executor == "dask":
        context = dask_executor(workers, scheduler, "sweep")
    else:
        context = local_executor(workers, "sweep", cancel_on_interrupt=True)
    # Connecting to the executor first: an unreachable scheduler leaves no folder behind.
    with context as run_jobs:
        folder = (destination if resume else write_campaign(campaign, destination)).resolve()
        jobs = [Job(p.name, folder / CASES_DIR / f"{p.name}.toml", folder / RUNS_DIR / p.name, np, p.values)
                for p in campaign.points]
        kept = {job.label: collect(job, "") for job in jobs if finished(job.run_dir)}
        todo = [job for job in jobs if job.label not in kept]
        report = _progress if show_progress else lambda *_: None
        done = dict(zip((job.label for job in todo), run_jobs(continue_case, todo, failed_case, report)))
    return write_results(folder, campaign, [kept.get(job.label) or done[job.label] for job in jobs])


def _check_resumable(campaign: Campaign, folder: Path, out) -> None:
    if out is None:
        raise InputError("--resume", "needs --out, the campaign folder to continue", "--resume --out DIR")
    given = folder / CAMPAIGN_FILE
    if not given.is_file() or not (folder / CASES_DIR).is_dir():
        raise InputError("--out", f"{folder} is not a campaign folder (no {CAMPAIGN_FILE} and {CASES_DIR}/)",
                         "with --resume, a folder an earlier sweep of this campaign made")
    if given.read_text() != campaign.source.read_text():
        raise InputError("--out", f"{folder} was made by another campaign file ({given} differs from "
                         f"{campaign.source})", "with --resume, a folder made by this campaign file")


def finished(run_dir: Path) -> bool:
    """Whether a case's run folder ran its course: complete, or failed for a reason of its own
    (a run stopped from outside, or whose LIGGGHTS died, is not)."""
    path = run_dir / runfolder.SUMMARY_FILE
    if not path.is_file():
        return False
    summary = runfolder.read_json(path)
    return summary["status"] == "complete" or not summary.get("failure", "").startswith(UNFINISHED)


def continue_case(job: Job) -> CaseResult:
    """Run a case that has no run folder yet, or go on with the one it has (:func:`run_case`).

    A run stopped before its specimen was prepared has no restart to resume from: its folder is
    kept beside, as ``<case>.stopped-<k>`` with its log, and the case runs afresh.
    """
    if job.run_dir.exists() and runfolder.status(job.run_dir)["status"] != "generated" \
            and not runfolder.restarts(job.run_dir):
        k = 1 + sum(1 for _ in job.run_dir.parent.glob(f"{job.run_dir.name}.stopped-*"))
        job.run_dir.rename(job.run_dir.with_name(f"{job.run_dir.name}.stopped-{k}"))
    if not job.run_dir.exists():
        return run_case(job)
    return collect(job, continue_in_child(job.run_dir, job.np) or "the case left no summary")


def _check_options(executor: str, workers: int | None, np: int, scheduler: str | None) -> int:
    if executor not in EXECUTORS:
        raise InputError("--executor", f"unknown executor {executor!r}", ", ".join(EXECUTORS))
    if np < 1:
        raise InputError("--np", f"{np} ranks", ">= 1")
    if scheduler and executor != "dask":
        raise InputError("--scheduler", "needs --executor dask", "--executor dask --scheduler ADDRESS")
    if scheduler and workers is not None:
        raise InputError("--workers", "cannot be combined with --scheduler (the cluster has its own workers)",
                         "--workers without --scheduler")
    if workers is not None and workers < 1:
        raise InputError("--workers", f"{workers} workers", ">= 1")
    return workers or default_workers(np)


def _progress(result: CaseResult, done: int, total: int) -> None:
    wall = "" if result.wall_time_s is None else f" ({result.wall_time_s:.0f} s)"
    reason = f": {result.failure}" if result.failure else ""
    print(f"[{done}/{total}] {result.name}: {result.status}{wall}{reason}", file=sys.stderr, flush=True)


def write_campaign(campaign: Campaign, destination: Path) -> Path:
    """The campaign folder with ``campaign.toml`` and ``cases/``, made whole or not at all."""
    with runfolder.Staging(destination) as staging:
        (staging.path / CAMPAIGN_FILE).write_text(campaign.source.read_text())
        cases = staging.path / CASES_DIR
        cases.mkdir()
        for point in campaign.points:
            (cases / f"{point.name}.toml").write_text(tomli_w.dumps(point.data))
        (staging.path / RUNS_DIR).mkdir()
        return staging.commit()


# ------------------------------------------------------------------ outputs
def write_results(folder: Path, campaign: Campaign, results: list[CaseResult]) -> SweepResult:
    """``results.csv``, ``results.json`` and ``plastic_strain.png`` in the campaign folder."""
    result = SweepResult(folder, tuple(results), folder / TABLE_CSV, folder / TABLE_JSON, folder / PLOT_FILE)
    rows = result.rows()
    columns = ["case", *campaign.keys, *RESULT_COLUMNS]
    runfolder.replace_atomic(result.table_csv, lambda tmp: _write_csv(tmp, columns, rows), "--out")
    runfolder.replace_atomic(result.plot, lambda tmp: plot_plastic_strain(results, tmp, campaign.name), "--out")
    runfolder.write_json_atomic(result.table_json, {
        "campaign": campaign.name, "source": str(campaign.source), "base": str(campaign.base_path),
        "keys": list(campaign.keys), "columns": columns,
        "cases": [{**row, "plastic_axial_strain_by_cycle": [list(p) for p in case.plastic_strain_by_cycle]}
                  for row, case in zip(rows, results)],
    })
    return result


def _write_csv(path: Path, columns: list[str], rows: list[dict]) -> None:
    with path.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=columns)
        writer.writeheader()
        # tables (a whole [loading] override) as JSON; empty cells for absent values
        writer.writerows({k: json.dumps(v) if isinstance(v, (dict, list)) else ("" if v is None else v)
                          for k, v in row.items()} for row in rows)


def plot_plastic_strain(results: list[CaseResult], path: Path, title: str) -> Path:
    """Plastic axial strain (%) against the cycle, one line per complete case (negative = net extension)."""
    from matplotlib.ticker import MaxNLocator

    from post.plots import plt, save

    fig, ax = plt.subplots(figsize=(7, 4.5))
    plotted = [r for r in results if r.plastic_strain_by_cycle]
    for result in plotted:
        cycles, strains = zip(*result.plastic_strain_by_cycle)
        ax.plot(cycles, [100 * s for s in strains], "o-", ms=4, lw=1.5,
                label=f"{result.name}: {describe(result.values)}")
    missing = [r.name for r in results if not r.plastic_strain_by_cycle]
    ax.axhline(0, color="0.6", lw=0.8)
    ax.set_xlabel("Number of loading cycles N")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_ylabel("Plastic axial strain εp (%)")
    ax.set_title(title + (f"\nnot plotted (no strain curve): {', '.join(missing)}" if missing else ""), fontsize=10)
    ax.grid(alpha=0.3)
    if plotted:
        ax.legend(frameon=False, fontsize=8)
    return save(fig, path)

