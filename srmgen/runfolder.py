"""The run folder: its layout, how it is written, and a typed reader.

This module is the one owner of the folder's contract; every other module
asks it for file names and contents. A run folder is first assembled under
a hidden temporary name next to its final place and renamed into place in
one step, so a reader never sees a half-written folder; it is never
overwritten. Its status lives in ``status.json``, replaced atomically; a
folder is ``complete`` only once every output is in place. Layout (see
docs/run-folder.md):

=====================  =====================================================
``case.toml``          the case as the user gave it
``case.resolved.toml`` the same case, self-contained (read back as CaseSpec)
``manifest.json``      versions, hashes, design, executions
``status.json``        generated / running / complete / failed
``summary.json``       the runner's verdict
``history.txt``        the deck's per-sample history of the loading
``screen*.txt``        LIGGGHTS' screen output (first run, then resumes)
``dumps/``             per-cycle particle, contact, wall-contact, mesh dumps (and wall stress)
``restart/``           per-cycle restarts
``metrics.json``       post-processed metrics; ``report/`` pictures and page
=====================  =====================================================
"""
from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import os
import re
import shutil
import tempfile
import time
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import TYPE_CHECKING

from . import inputfiles
from .errors import InputError

if TYPE_CHECKING:
    from .spec import CaseSpec

ORIGINAL_SPEC = "case.toml"
RESOLVED_SPEC = "case.resolved.toml"
STATUS_FILE = "status.json"
MANIFEST_FILE = "manifest.json"
SUMMARY_FILE = "summary.json"
HISTORY_FILE = "history.txt"
METRICS_FILE = "metrics.json"
#: A campaign folder's table of its runs (written by srmgen.sweep, read by post.trends).
CAMPAIGN_RESULTS_FILE = "results.json"
SCREEN_FILE = "screen.txt"
PREP_FILE = "prep.txt"                   # the deck's preparation record
LOG_FILE = "log.liggghts"
LOCK_FILE = ".lock"
DUMPS_DIR = "dumps"
MESHES_DIR = "meshes"                   # the cell's wall meshes (STL), as generated
RESTART_DIR = "restart"
REPORT_DIR = "report"
FIGURES_FILE = "figures.json"          # inside REPORT_DIR
FINISHED = ("complete", "failed")
DUMP_KINDS = ("particles", "contacts", "wallcontacts", "mesh")
#: Per-cycle dump kinds a run may lack (runs made before the deck wrote them): ``wallstress``, the
#: walls with LIGGGHTS' per-triangle contact stress (``dump mesh/vtk``).
OPTIONAL_DUMP_KINDS = ("wallstress",)
STATUSES = ("generated", "running", "complete", "failed")


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


#: mkstemp and mkdtemp create private files (0600, 0700); what srmgen writes
#: gets the modes the user's umask gives any other file, so others on a
#: shared machine can read the results when the umask says so.
FILE_MODE = 0o666 & ~_umask()
DIR_MODE = 0o777 & ~_umask()


class Unwritable(InputError):
    """A write into an output folder failed (read-only directory, full disk): one line naming the path."""

    def __init__(self, field: str, path: Path, exc: OSError):
        self.strerror = exc.strerror or str(exc)
        super().__init__(field, f"cannot write {path}: {self.strerror}", "a writable directory with free space")


def replace_atomic(path: Path, write, field: str = "run folder") -> None:
    """Write ``path`` through ``write(tmp)`` on a temporary file beside it, then rename it into
    place: readers see the old file or the new one, never a mix.

    Raises
    ------
    Unwritable
        The folder cannot be written (read-only, full); the old file is kept.
    """
    path = Path(path)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=path.suffix, dir=path.parent)
    except OSError as exc:
        raise Unwritable(field, path, exc) from None
    os.close(fd)
    try:
        os.chmod(tmp, FILE_MODE)
        write(Path(tmp))
        os.replace(tmp, path)
    except BaseException as exc:
        Path(tmp).unlink(missing_ok=True)
        if isinstance(exc, OSError):
            raise Unwritable(field, path, exc) from None
        raise


@contextlib.contextmanager
def replacing_dir(destination: Path, field: str = "run folder"):
    """Build a folder's new content in a staged folder beside it, then swap it in.

    Yields the staged folder's path. On success the old folder (if any) is
    replaced; on any error (a full disk while writing, a bug) the staged
    folder is removed and the old one is left as it was.
    """
    destination = Path(destination)
    try:
        staged = Path(tempfile.mkdtemp(prefix=f".{destination.name}.partial-", dir=destination.parent))
        os.chmod(staged, DIR_MODE)
    except OSError as exc:
        raise Unwritable(field, destination, exc) from None
    try:
        yield staged
        old = destination.with_name(f".{destination.name}.old-{os.getpid()}-{time.monotonic_ns()}")
        had_old = destination.exists()
        if had_old:
            os.rename(destination, old)
        try:
            os.rename(staged, destination)
        except OSError:
            if had_old:
                os.rename(old, destination)
            raise
        shutil.rmtree(old, ignore_errors=True)
    except BaseException as exc:
        shutil.rmtree(staged, ignore_errors=True)
        if isinstance(exc, OSError):
            raise Unwritable(field, destination, exc) from None
        raise


def write_json_atomic(path: Path, data) -> None:
    """JSON through :func:`replace_atomic`, synced to disk before the rename."""
    def dump(tmp: Path) -> None:
        with tmp.open("w") as handle:
            json.dump(data, handle, indent=2, sort_keys=True)
            handle.write("\n")
            handle.flush()
            os.fsync(handle.fileno())

    replace_atomic(path, dump)


def volume_factors(atom_types: list[dict]) -> dict[int, float]:
    """Solid volume per sphere volume of each atom type, from the manifest's ``atom_types``.

    Below 1 for the spheres of clumps: they overlap each other, and their union
    is that fraction of their sum (the deck's own porosity uses the same factor).
    """
    return {int(t["atom_type"]): float(t["volume_factor"]) for t in atom_types}


def read_json(path: Path, field: str = "run folder") -> dict:
    """A JSON object from ``path``; InputError naming ``field`` if it is not one (missing, a folder, not
    UTF-8, not JSON, not an object), through :func:`srmgen.inputfiles.read_json`."""
    return inputfiles.read_json(path, field, "a file written by srmgen")


def set_status(run_dir: Path, status: str, **details) -> None:
    if status not in STATUSES:
        raise ValueError(f"unknown status {status!r}")
    write_json_atomic(Path(run_dir) / STATUS_FILE, {"status": status, "time": now_iso(), **details})


def status(run_dir: Path) -> dict:
    path = Path(run_dir) / STATUS_FILE
    if not path.exists():
        raise InputError("run folder", f"{run_dir} has no {STATUS_FILE}: not an srmgen run folder",
                         "a folder made by srmgen generate or srmgen run")
    data = read_json(path)
    if data.get("status") not in STATUSES:
        raise InputError("run folder", f"{path} has status {data.get('status', 'missing')!r}", ", ".join(STATUSES))
    return data


@dataclass(frozen=True)
class Lock:
    """An exclusive lock on a run folder, held through the open descriptor ``fd``."""

    path: Path
    fd: int


@contextlib.contextmanager
def locked(run_dir: Path):
    """Hold the run folder's lock, or raise InputError if another process holds it.

    An OS lock (``flock``) on the folder's ``.lock`` file, made empty at
    generation: it dies with the last process holding the descriptor, so a
    killed run never leaves a stale lock, and LIGGGHTS ranks that inherit the
    descriptor keep it while they live. The file is opened read-only, so
    taking the lock writes nothing (a read-only folder fails later, naming
    the file it could not write).
    """
    path = Path(run_dir) / LOCK_FILE
    try:
        if not path.exists():                 # a folder made before folders had a lock file
            path.touch(mode=FILE_MODE)
        fd = os.open(path, os.O_RDONLY)
    except OSError as exc:
        raise Unwritable("run folder", path, exc) from None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        holder = status(run_dir).get("pid", "another process")
        raise InputError("run folder", f"{run_dir} is being run (by srmgen pid {holder} or its LIGGGHTS ranks)",
                         "a folder no srmgen or LIGGGHTS process is running") from None
    try:
        yield Lock(path, fd)
    finally:
        os.close(fd)


def now_iso() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with Path(path).open("rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def file_hashes(root: Path, names) -> dict[str, str]:
    return {str(name): sha256(Path(root) / name) for name in sorted(map(str, names))}


def default_run_dir(runs_root: Path, name: str) -> Path:
    """A fresh, unique folder name under ``runs_root`` (not yet created)."""
    stamp = datetime.now(timezone.utc).strftime("%Y%m%d-%H%M%S")
    return Path(runs_root) / f"{name}-{stamp}-{os.getpid()}-{time.monotonic_ns() % 100000:05d}"


class Staging:
    """Build a folder under a temporary name; ``commit`` renames it into place.

    On an exception the partial folder is removed, so nothing half-written
    is ever left at the destination.
    """

    def __init__(self, destination: Path):
        self.destination = Path(destination)
        if self.destination.exists() and (not self.destination.is_dir() or any(self.destination.iterdir())):
            raise InputError("--out", f"{self.destination} already exists and is not empty; run folders are "
                             "never overwritten", "a new or empty folder")
        parent = self.destination.parent
        try:
            parent.mkdir(parents=True, exist_ok=True)
            self.path = Path(tempfile.mkdtemp(prefix=f".{self.destination.name}.partial-", dir=parent))
            os.chmod(self.path, DIR_MODE)
        except OSError as exc:
            raise InputError("--out", f"cannot create a folder in {parent}: {exc.strerror}",
                             "a writable directory") from None

    def __enter__(self) -> "Staging":
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is not None:
            shutil.rmtree(self.path, ignore_errors=True)
        # A full or read-only disk met while writing is the destination's fault, not a bug;
        # it is named by the destination, not by the hidden staging name.
        if isinstance(exc, (OSError, Unwritable)):
            raise Unwritable("--out", self.destination, exc) from None
        return False

    def commit(self) -> Path:
        if self.destination.is_dir() and not any(self.destination.iterdir()):
            self.destination.rmdir()
        try:
            os.rename(self.path, self.destination)
        except OSError as exc:
            shutil.rmtree(self.path, ignore_errors=True)
            raise InputError("--out", f"{self.destination} appeared while generating ({exc.strerror}); "
                             "it was left untouched", "a new folder") from None
        return self.destination


# ---------------------------------------------------------------------- reading
def screen_files(folder: Path) -> list[Path]:
    """The screen outputs of a run folder in the order they were written (first run, then resumes)."""
    folder = Path(folder)
    first = [folder / SCREEN_FILE] if (folder / SCREEN_FILE).is_file() else []
    resumes = sorted(folder.glob("screen.resume*.txt"), key=lambda p: int(p.name[len("screen.resume"):-4]))
    return first + resumes


def read_history(path: Path):
    """The deck's history file (whitespace separated, one title line) as a pandas DataFrame."""
    import pandas as pd          # only readers of histories pay for pandas

    with Path(path).open() as handle:
        names = handle.readline().lstrip("#").split()
    # '#' lines: fix print writes its own header again when a resumed run appends
    return pd.read_csv(path, sep=r"\s+", skiprows=1, names=names, engine="c", comment="#")


_DUMP_RE = re.compile(r"^(particles|contacts|wallcontacts)_c(\d+)\.txt$")
_MESH_RE = re.compile(r"^mesh_c(\d+)_(\d+)\.stl$")
_WALLSTRESS_RE = re.compile(r"^wallstress_c(\d+)_(\d+)\.vtk$")
_FOLDER_ALLOWED = "a folder made by srmgen run whose status is complete or failed"


_RESTART_RE = re.compile(r"^cycle_(\d+)\.restart$")


def restarts(run_dir: Path) -> dict[int, Path]:
    """The finished restart files of a run folder by cycle (0: the prepared specimen)."""
    folder = Path(run_dir) / RESTART_DIR
    found = ((_RESTART_RE.match(p.name), p) for p in (folder.iterdir() if folder.is_dir() else ()))
    return {int(m.group(1)): p for m, p in found if m}


def prune_restarts(run_dir: Path, before_cycle: int) -> None:
    """Delete the restarts of cycles 1 .. before_cycle - 1: a long run keeps the prepared specimen's
    and its last two, enough to resume from (the newest may be cut short by a kill)."""
    for cycle, path in restarts(run_dir).items():
        if 0 < cycle < before_cycle:
            path.unlink(missing_ok=True)


def mesh_step(path: Path) -> int:
    """The timestep in a mesh dump's name (``mesh_c<cycle>_<step>.stl``)."""
    return int(_MESH_RE.match(Path(path).name).group(2))


def cycle_dumps(folder: Path, cycles_required=None) -> dict[int, dict[str, Path]]:
    """Dump paths per cycle of ``folder``'s ``dumps/``, found by pattern (the tag may be zero-padded).

    Only cycles with all four dumps (:data:`DUMP_KINDS`) are returned, in order, with any of
    :data:`OPTIONAL_DUMP_KINDS` they have. With
    ``cycles_required`` (a complete run: its snapshot cycles) each of those must have them all,
    else InputError names the first missing file.
    """
    folder = Path(folder) / DUMPS_DIR
    found: dict[int, dict[str, Path]] = {}
    for file in (folder.iterdir() if folder.is_dir() else ()):
        dump, mesh, stress = (pattern.match(file.name) for pattern in (_DUMP_RE, _MESH_RE, _WALLSTRESS_RE))
        if dump:
            found.setdefault(int(dump.group(2)), {})[dump.group(1)] = file
        elif mesh:
            found.setdefault(int(mesh.group(1)), {})["mesh"] = file
        elif stress:
            found.setdefault(int(stress.group(1)), {})["wallstress"] = file
    for k in sorted(cycles_required or ()):
        missing = [kind for kind in DUMP_KINDS if kind not in found.get(k, {})]
        if missing:
            name = f"mesh_c{k}_<step>.stl" if missing[0] == "mesh" else f"{missing[0]}_c{k}.txt"
            raise InputError("run folder", f"{folder / name} is missing from a complete run", _FOLDER_ALLOWED)
    return {k: found[k] for k in sorted(found) if all(kind in found[k] for kind in DUMP_KINDS)}


@dataclass(frozen=True)
class RunFolder:
    """A run folder as typed data: what every reader of a run needs.

    Attributes
    ----------
    path : Path
    status : dict
        ``status.json`` (``status``, ``reason``, ...).
    spec : srmgen.spec.CaseSpec
        ``case.resolved.toml``, parsed and checked as any case is.
    manifest : dict
        ``manifest.json`` ({} if absent).
    summary : dict
        ``summary.json`` written by the runner ({} if absent).
    history : pandas.DataFrame or None
        ``history.txt`` (columns of :func:`srmgen.deck.history_columns`).
    dumps : dict of int to dict of str to Path
        Per snapshot cycle K (:meth:`srmgen.spec.CaseSpec.snapshot_cycles`), the paths of its
        :data:`DUMP_KINDS` dumps; only cycles that have all four, in order.
    roller_mode : str or None
        The roller mode the user named in ``case.toml`` (the resolved spec
        holds its stresses instead).
    """

    path: Path
    status: dict
    spec: "CaseSpec"
    manifest: dict
    summary: dict
    history: object
    dumps: dict
    roller_mode: str | None = None

    @classmethod
    def open(cls, run_dir, states: tuple[str, ...] = FINISHED) -> "RunFolder":
        """Read and check a run folder whose status is one of ``states``.

        Raises
        ------
        srmgen.errors.InputError
            Not a run folder, in another state, or a complete run lacking a
            file it must have (named).
        """
        from .spec import read_toml

        path = Path(run_dir)
        if not path.is_dir():
            raise InputError("run folder", f"{path} is not a directory", _FOLDER_ALLOWED)
        state = status(path)
        if state.get("status") not in states:
            wanted = "finished" if set(states) == set(FINISHED) else " or ".join(states)
            reason = f" ({state['reason']})" if state.get("reason") else ""
            raise InputError("run folder", f"{path} is {state.get('status')!r}, not {wanted}{reason}",
                             f"a run folder whose status is {' or '.join(states)}")
        spec = read_spec(path)
        complete = state["status"] == "complete"
        history_path = path / HISTORY_FILE
        if complete and not history_path.is_file():
            raise InputError("run folder", f"{history_path} is missing from a complete run", _FOLDER_ALLOWED)
        original = path / ORIGINAL_SPEC
        loading = read_toml(original, "run folder").get("loading", {}) if original.is_file() else {}
        mode = loading.get("mode") if isinstance(loading, dict) and isinstance(loading.get("mode"), str) else None
        return cls(path=path, status=state, spec=spec, manifest=_optional_json(path / MANIFEST_FILE),
                   summary=_optional_json(path / SUMMARY_FILE),
                   history=read_history(history_path) if history_path.is_file() else None,
                   dumps=cycle_dumps(path, spec.snapshot_cycles() if complete else None), roller_mode=mode)

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def specimen_radius_m(self) -> float:
        return 0.5e-3 * self.spec.diameter_mm

    @property
    def metrics(self) -> dict | None:
        """``metrics.json`` if the run was post-processed, else None."""
        path = self.path / METRICS_FILE
        return read_json(path) if path.is_file() else None


def read_spec(run_dir: Path) -> "CaseSpec":
    """The run folder's case (``case.resolved.toml``), checked as any case is."""
    from .spec import parse_spec, read_toml

    path = Path(run_dir) / RESOLVED_SPEC
    if not path.is_file():
        raise InputError("run folder", f"{path} is missing", _FOLDER_ALLOWED)
    try:
        return parse_spec(read_toml(path, "run folder"), base_dir=path.parent)
    except InputError as exc:
        if exc.field == "run folder":
            raise
        # a case field alone would not say that the run folder's copy is at fault
        raise InputError("run folder", f"{path}: {exc.field}: {exc.problem}", exc.allowed) from None


def _optional_json(path: Path) -> dict:
    return read_json(path) if path.is_file() else {}


# ------------------------------------------------------------------ seed sets
SEEDSET_FILE = "seedset.json"
SEED_METRICS_FILE = "seed_metrics.json"
BANDS_FILE = "seed_bands.png"
_SEED_SET_FIELD = "seed set"
_SEED_SET_ALLOWED = "a folder made by srmgen run CASE --seeds N"


@dataclass(frozen=True)
class Replicate:
    """One seed of a set: its folder (absolute) and how its run ended."""

    seed: int
    run_dir: Path
    status: str
    reason: str = ""


@dataclass(frozen=True)
class SeedSet:
    """A case run at several seeds.

    Attributes
    ----------
    path : Path
        The parent folder.
    case_name : str
    replicates : tuple of Replicate
    """

    path: Path
    case_name: str
    replicates: tuple

    @property
    def complete(self) -> tuple:
        return tuple(r for r in self.replicates if r.status == "complete")

    @classmethod
    def open(cls, path) -> "SeedSet":
        """Read ``seedset.json`` of a parent folder.

        Raises
        ------
        InputError
            ``seed set``: no seedset.json, or one not as :func:`srmgen.seeds.run_seeds` writes it.
        """
        path = Path(path)
        data = read_json(path / SEEDSET_FILE, _SEED_SET_FIELD) if (path / SEEDSET_FILE).is_file() else None
        try:
            replicates = tuple(Replicate(int(r["seed"]), path / r["run_dir"], str(r["status"]),
                                         str(r.get("reason", ""))) for r in data["replicates"])
            return cls(path, str(data["case"]), replicates)
        except (TypeError, KeyError, ValueError):
            raise InputError(_SEED_SET_FIELD, f"{path / SEEDSET_FILE} is missing or not a seed set",
                             _SEED_SET_ALLOWED) from None

    def to_json(self) -> dict:
        return {"case": self.case_name, "seeds": [r.seed for r in self.replicates],
                "replicates": [{"seed": r.seed, "run_dir": r.run_dir.relative_to(self.path).as_posix(),
                                "status": r.status, "reason": r.reason} for r in self.replicates]}


def is_seed_set(path) -> bool:
    return (Path(path) / SEEDSET_FILE).is_file()
