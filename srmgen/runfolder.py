"""Run folders: created whole or not at all, never overwritten.

A run folder is first assembled under a hidden temporary name next to its
final place and renamed into place in one step, so a reader never sees a
half-written folder. Its status lives in ``status.json``, replaced
atomically; a folder is ``complete`` only once every output is in place.
"""
from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
import time
from datetime import datetime, timezone
from pathlib import Path

from . import inputfiles
from .errors import InputError

STATUS_FILE = "status.json"
MANIFEST_FILE = "manifest.json"
STATUSES = ("generated", "running", "complete", "failed")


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
        write(Path(tmp))
        os.replace(tmp, path)
    except BaseException as exc:
        Path(tmp).unlink(missing_ok=True)
        if isinstance(exc, OSError):
            raise Unwritable(field, path, exc) from None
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


def read_json(path: Path) -> dict:
    """A run folder's JSON object; a broken one is an InputError naming the file (see srmgen.inputfiles)."""
    return inputfiles.read_json(path)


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
        raise InputError(STATUS_FILE, f"{path} has status {data.get('status', 'missing')!r}", ", ".join(STATUSES))
    return data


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
