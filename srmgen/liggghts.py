"""Locating and launching the LIGGGHTS binary.

The one place that knows how LIGGGHTS and MPI are started, so that the
runner, ``srmgen doctor`` and the tests launch it the same way.
"""
from __future__ import annotations

import functools
import os
import re
import shutil
import signal
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

from .errors import InputError

BINARY_NAMES = ("liggghts", "lmp_auto", "lmp")
UNBUFFER = shutil.which("stdbuf")


class LiggghtsNotFound(RuntimeError):
    """Raised when no LIGGGHTS binary (or no mpirun) is on the PATH."""


def find_binary() -> Path:
    """Return the path of the LIGGGHTS executable.

    ``SRMGEN_LIGGGHTS`` overrides the search, which is how a user points
    srmgen at a self-built binary.
    """
    override = os.environ.get("SRMGEN_LIGGGHTS")
    candidates = [override] if override else list(BINARY_NAMES)
    for name in candidates:
        path = shutil.which(name)
        if path:
            return Path(path)
    raise LiggghtsNotFound(
        "LIGGGHTS binary not found (looked for "
        + ", ".join(candidates)
        + "); install it with: apt-get install -y --no-install-recommends liggghts openmpi-bin"
    )


def find_mpirun() -> Path:
    path = shutil.which("mpirun")
    if not path:
        raise LiggghtsNotFound(
            "mpirun not found; install it with: apt-get install -y --no-install-recommends openmpi-bin"
        )
    return Path(path)


def available_cores() -> int:
    """Cores this process may run on (its CPU affinity, not the machine's total)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:        # not on Linux
        return os.cpu_count() or 1


#: Particles from which a sphere-only run is faster on 2 ranks than on 1 (benchmarks/bench_cell.py,
#: README: 2 ranks 1.76x faster at 11,542 particles, no faster at 427, where the ten servo meshes cost
#: more than the physics; between the two it was not measured, so the threshold sits between them).
TWO_RANKS_FROM_PARTICLES = 5000


def default_ranks(particles: int, clumps: bool) -> int:
    """The MPI ranks a single run gets when the user names none.

    Two where the benchmarks measured a speed-up (sphere-only specimens of
    :data:`TWO_RANKS_FROM_PARTICLES` particles or more, on a machine with two
    cores or more), else one: below that size the mesh walls dominate and 2
    ranks are slower (0.72x at 427 particles), and multisphere clumps were
    never faster on 2 ranks (bench_shapes.py).

    Parameters
    ----------
    particles : int
        Particles (clumps counted once) of the specimen.
    clumps : bool
        Whether any particle class is a multisphere clump.
    """
    wanted = 2 if particles >= TWO_RANKS_FROM_PARTICLES and not clumps else 1
    return min(wanted, available_cores())


def check_ranks(np, oversubscribe: bool = False) -> int:
    """``np`` as an MPI rank count for this machine, or an InputError naming ``--np``.

    More ranks than cores only slow a run down (they take turns on a core), so
    they need ``oversubscribe``.
    """
    cores = available_cores()
    if isinstance(np, bool) or not isinstance(np, int) or np < 1 or (np > cores and not oversubscribe):
        raise InputError("--np", f"{np} ranks", f"1..{cores} (the cores here; more with --oversubscribe)")
    return np


def find_launcher(np: int) -> None:
    """Raise :class:`LiggghtsNotFound` unless the binary (and mpirun for ``np > 1``) is there."""
    find_binary()
    if np > 1:
        find_mpirun()


def ranks_in(folder: str | Path) -> list[int]:
    """Process ids of the LIGGGHTS processes whose working directory is ``folder``.

    Open MPI puts every rank in a process group of its own, and a rank outlives
    a killed mpirun by seconds, still writing; only the process table knows
    them (Linux ``/proc``: the executable and the working directory).
    """
    folder = Path(folder).resolve()
    try:
        binary = find_binary().resolve()
    except LiggghtsNotFound:
        return []
    found = []
    for entry in Path("/proc").glob("[0-9]*"):
        try:
            if Path(os.readlink(entry / "exe")) == binary and Path(os.readlink(entry / "cwd")) == folder:
                found.append(int(entry.name))
        except OSError:            # gone meanwhile, or another user's
            continue
    return found


def stop_ranks(folder: str | Path, grace_s: float = 10.0) -> None:
    """Wait up to ``grace_s`` for the LIGGGHTS processes of ``folder`` to end, then kill them."""
    deadline = time.monotonic() + grace_s
    while (pids := ranks_in(folder)) and time.monotonic() < deadline:
        time.sleep(0.1)
    for pid in pids:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    while ranks_in(folder) and time.monotonic() < deadline + grace_s:
        time.sleep(0.1)


def mpi_env() -> dict[str, str]:
    """Environment for mpirun: Open MPI refuses root unless told explicitly."""
    env = dict(os.environ)
    env.setdefault("OMPI_ALLOW_RUN_AS_ROOT", "1")
    env.setdefault("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
    # Oversubscription lets np=2 work on a one-core machine instead of failing.
    env.setdefault("OMPI_MCA_rmaps_base_oversubscribe", "1")
    # Ranks that spin while waiting starve each other when the cores are shared
    # (other runs, a busy CI machine); yielding costs little on idle cores.
    env.setdefault("OMPI_MCA_mpi_yield_when_idle", "1")
    return env


def var_args(variables: dict) -> list[str]:
    """``-var NAME VALUE`` arguments of LIGGGHTS' command line, one triple per deck variable."""
    return [arg for name, value in variables.items() for arg in ("-var", str(name), str(value))]


def command(input_file: str | Path, np: int = 2, log_file: str | Path = "log.liggghts",
            variables: dict[str, str] | None = None) -> list[str]:
    """Argument list that runs ``input_file`` on ``np`` MPI ranks.

    ``variables`` become ``-var NAME VALUE`` (index-style deck variables).

    ``-echo screen`` keeps the deck echo in the captured output so a
    failing command can be located; ``-screen none`` is avoided because it
    segfaults on the Debian 3.8.0 build when an STL mesh is read.
    """
    if np < 1:
        raise ValueError(f"np must be >= 1, got {np}")
    exe = str(find_binary())
    # Unbuffered stdout: on an error one rank calls MPI_Abort, and a buffered
    # ERROR line would die with the process.
    unbuffered = [UNBUFFER, "-o0", "-e0"] if UNBUFFER else []
    args = [*unbuffered, exe, "-in", str(input_file), "-log", str(log_file), "-echo", "screen"]
    args += var_args(variables or {})
    if np == 1:
        return args
    return [str(find_mpirun()), "-np", str(np), *args]


@dataclass(frozen=True)
class Completed:
    returncode: int
    output: str
    error_lines: tuple[str, ...]

    @property
    def ok(self) -> bool:
        return self.returncode == 0 and not self.error_lines


ERROR_RE = re.compile(r"^(ERROR.*)$", re.MULTILINE)


def run(input_file: str | Path, cwd: str | Path, np: int = 2, timeout_s: float = 600) -> Completed:
    """Run a deck to completion and collect its screen output.

    Intended for small decks (tests, checks). The production runner with
    progress and fault handling lives in :mod:`srmgen.run`.
    """
    proc = subprocess.run(
        command(input_file, np=np),
        cwd=str(cwd),
        env=mpi_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        errors="replace",      # LIGGGHTS may print raw bytes (e.g. after a bad seed)
        timeout=timeout_s,
    )
    return Completed(proc.returncode, proc.stdout, tuple(ERROR_RE.findall(proc.stdout)))


VERSION_RE = re.compile(r"LIGGGHTS \(Version ([^,]+),")


@functools.lru_cache(maxsize=None)
def help_text() -> str:
    """The binary's ``-h`` output (banner, compiled styles).

    ``-log none`` comes first: LIGGGHTS opens ``log.liggghts`` in the working
    directory before it reads ``-h``, which replaced the log of any run folder
    srmgen was started in.
    """
    proc = subprocess.run(
        [str(find_binary()), "-log", "none", "-h"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
        text=True, timeout=60, stdin=subprocess.DEVNULL,
    )
    return proc.stdout


def version() -> str:
    """Version string printed in the banner, e.g. ``LIGGGHTS-PUBLIC 3.8.0``."""
    match = VERSION_RE.search(help_text())
    return match.group(1).strip() if match else "unknown"


#: The line the restart probe prints after its read_restart.
RESTART_READ_MARK = "SRMGEN restart read"


def restart_readable(path: str | Path, timeout_s: float = 120) -> bool:
    """Whether LIGGGHTS reads the restart file ``path`` without an error.

    A restart written while the disk filled, or cut short by a kill, is empty
    or truncated; LIGGGHTS then stops with an ERROR ("Invalid flag in header
    section", "Did not assign all atoms"). The probe reads the file on one
    rank, with its deck on stdin and no log, so it writes nothing. The read counts once a line
    printed after it appears with no ERROR before it: a clump run's restart holds multisphere
    data that only its deck's ``fix multisphere`` takes up, and without it LIGGGHTS reports an
    ERROR at exit and crashes (segfault), after a good read. Unbuffered, so that line is not
    lost in the crash.
    """
    path = Path(path)
    if not path.is_file() or path.stat().st_size == 0:
        return False
    unbuffered = [shutil.which("stdbuf"), "-o0"] if shutil.which("stdbuf") else []
    proc = subprocess.run(
        [*unbuffered, str(find_binary()), "-log", "none", "-echo", "none"],
        input=f'read_restart {path.name}\nprint "{RESTART_READ_MARK}"\n',
        cwd=path.parent, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, errors="replace",
        timeout=timeout_s, env=mpi_env(),
    )
    before, read, _ = proc.stdout.partition(RESTART_READ_MARK)
    return bool(read) and not ERROR_RE.search(before)
