"""Running a run folder's deck under MPI, with progress and honest failure.

LIGGGHTS is started with an argument list (never through a shell), its
screen output streamed to ``screen.txt`` and parsed on the fly for the
deck's ``SRMGEN ...`` progress lines and for ``ERROR`` lines. After the
process ends, the history is checked: did the servos hold their targets,
did the specimen carry the load? Only a run that finished every cycle,
with no error and a carried load, is marked ``complete``.
"""
from __future__ import annotations

import contextlib
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import deck, liggghts, runfolder
from .assess import assess_run
from .errors import InputError
from .generate import RUNS_ROOT, generate
from .resolve import resolve
from .spec import load_spec


CYCLE_RE = re.compile(r"^SRMGEN cycle (\d+)/(\d+) time (\S+)")
ERROR_RE = re.compile(r"^(ERROR.*|.*Lost atoms.*)$")
NAN_RE = re.compile(r"\b(-?nan|-?inf)\b", re.IGNORECASE)


PREPARED_RE = re.compile(r"^SRMGEN prepared ")
#: The preparation's stage lines (insertion, compaction, friction scaling, stiffness probe, prepared):
#: a long preparation shows where it stands before the first cycle's line.
STAGE_RE = re.compile(r"^SRMGEN (inserted|prep|probe|prepared)\b ?(.*)$")


@dataclass
class Progress:
    """Live state of a run as read from its screen output.

    The rate (cycles per hour) and the ETA come from the loading alone: the
    clock starts when the specimen is prepared (or at once for a resumed run,
    which starts loading from its restart), so a long preparation does not
    distort them.
    """

    cycles_total: int
    cycle: int = 0
    first_cycle: int = 0
    sim_time_s: float = 0.0
    started: float = field(default_factory=time.monotonic)
    loading_started: float | None = None
    errors: list[str] = field(default_factory=list)
    nan_lines: list[str] = field(default_factory=list)
    show: bool = True

    def __post_init__(self) -> None:
        if self.first_cycle > 0:
            self.loading_started = self.started

    def feed(self, line: str) -> None:
        match = CYCLE_RE.match(line)
        if match:
            self.cycle, self.sim_time_s = int(match.group(1)), float(match.group(3))
            self.draw()
        elif STAGE_RE.match(line):
            if PREPARED_RE.match(line):
                self.loading_started = time.monotonic()
            self.draw_stage(STAGE_RE.match(line))
        elif ERROR_RE.match(line):
            self.errors.append(line.strip())
        elif line.startswith("SRMGEN") and NAN_RE.search(line):
            self.nan_lines.append(line.strip())

    def cycles_per_hour(self, now: float) -> float:
        done = self.cycle - self.first_cycle
        if self.loading_started is None or done <= 0 or now <= self.loading_started:
            return math.nan
        return 3600.0 * done / (now - self.loading_started)

    def draw_stage(self, match: re.Match) -> None:
        """One line per preparation stage: its name and numbers as the deck printed them."""
        if self.show:
            stage, numbers = match.group(1), match.group(2).strip()
            print(f"preparing: {stage}" + (f" {numbers}" if numbers else "")
                  + f"  elapsed {time.monotonic() - self.started:.0f} s", file=sys.stderr, flush=True)

    def draw(self) -> None:
        if not self.show:
            return
        now = time.monotonic()
        rate = self.cycles_per_hour(now)
        eta = 3600.0 * (self.cycles_total - self.cycle) / rate if rate > 0 else math.nan
        done = self.cycle / max(self.cycles_total, 1)
        width = 24
        bar = "#" * int(round(width * done)) + "-" * (width - int(round(width * done)))
        text = (f"[{bar}] cycle {self.cycle}/{self.cycles_total}  t = {self.sim_time_s:.4g} s  "
                f"elapsed {now - self.started:.0f} s  {'--' if math.isnan(rate) else f'{rate:.0f}'} cycles/h  "
                f"ETA {'--' if math.isnan(eta) else f'{eta:.0f} s'}")
        end = "\r" if sys.stderr.isatty() else "\n"
        print(text, end=end, file=sys.stderr, flush=True)


class Interrupted(Exception):
    """The run was stopped from outside: ``signal`` is the signal's name, or None for a timeout."""

    def __init__(self, reason: str, signal_name: str | None = None):
        super().__init__(reason)
        self.signal = signal_name


def _raise_interrupted(signum, frame):
    name = signal.Signals(signum).name
    raise Interrupted(name, name)


def prepare(target: str | Path, runs_root: Path = RUNS_ROOT, out: str | Path | None = None) -> Path:
    """A run folder ready to run: generated from a case file (into ``out`` if given), or an
    existing fresh folder."""
    target = Path(target)
    if target.is_file():
        return generate(target, out=out, runs_root=runs_root)
    return _fresh_folder(target, out)


def _fresh_folder(target: Path, out) -> Path:
    """``target`` when it is a freshly generated run folder (and no ``--out`` is given), else InputError."""
    if out is not None:
        raise InputError("--out", "a run folder is run where it is", "--out only with a case file")
    if not target.is_dir():
        raise InputError("target", f"{str(target)!r} is neither a case file nor a run folder",
                         "a .toml case or a folder made by srmgen generate")
    state = runfolder.status(target)["status"]
    if state != "generated":
        raise InputError("target", f"{target} is {state}; a run folder is run once and never overwritten",
                         "a freshly generated folder (srmgen generate CASE.toml)")
    return target


def run(target: str | Path, np: int | None = None, runs_root: Path = RUNS_ROOT, show_progress: bool = True,
        timeout_s: float | None = None, out: str | Path | None = None, oversubscribe: bool = False,
        packing_from: str | Path | None = None) -> Path:
    """Run a case (or a generated folder) to completion; returns the run folder.

    The folder ends ``complete`` or ``failed``; ``summary.json`` says why.
    ``np`` may exceed the cores present only with ``oversubscribe``; without
    it, the ranks the benchmarks support for the specimen
    (:func:`srmgen.liggghts.default_ranks`). With ``packing_from`` (a run
    folder whose deck prepares the same specimen) the loading starts from
    that run's prepared specimen instead of preparing one (:func:`load_packing`).
    """
    if np is not None:
        liggghts.check_ranks(np, oversubscribe)
    target_is_case = Path(target).is_file()
    # a bad case is named as such, before a missing binary is
    case = resolve(load_spec(target)) if target_is_case else None
    if np is None:
        np = _default_ranks(case, Path(target))
    liggghts.find_launcher(np)
    if packing_from is not None:
        key = (deck.preparation_key(case.inputs) if case else
               runfolder.read_json(_fresh_folder(Path(target), out) / runfolder.MANIFEST_FILE).get("preparation_key"))
        donor = _packing_restart(Path(packing_from), key)
    folder = prepare(target, runs_root, out)
    if packing_from is not None:
        load_packing(folder, Path(packing_from), donor)
        return resume(folder, np, show_progress, timeout_s, oversubscribe)
    with _claimed(folder) as lock:
        return _execute(folder, np, {}, runfolder.SCREEN_FILE, show_progress, timeout_s, lock)


def _packing_restart(donor: Path, key: str | None) -> Path:
    """The cycle-0 restart of ``donor`` when its deck prepares the specimen of preparation key ``key``,
    else InputError (checked before anything is written)."""
    allowed = "a run folder with a prepared specimen (cycle-0 restart) whose deck prepares the same specimen"
    manifest = donor / runfolder.MANIFEST_FILE
    if not manifest.is_file():
        raise InputError("--packing-from", f"{donor} is not a run folder", allowed)
    theirs = runfolder.read_json(manifest, "--packing-from").get("preparation_key")
    if key is None or theirs != key:
        raise InputError("--packing-from", f"{donor} prepares another specimen (preparation key {theirs}, "
                         f"this case {key})", allowed)
    restart = runfolder.restarts(donor).get(0)
    if restart is None or not liggghts.restart_readable(restart):
        raise InputError("--packing-from", f"{donor} has no readable prepared specimen", allowed)
    return restart


def load_packing(folder: Path, donor: Path, restart: Path) -> None:
    """Make the fresh run folder ``folder`` start its loading from ``donor``'s prepared specimen.

    The donor's cycle-0 restart with the files beside it (the periodic cell's
    platen fit), dumps, preparation record and screen (whose stiffness probe
    gives the first axial command) are copied in, the history
    keeps only its title line, the manifest records where the packing came
    from (with the restart's sha256), and the folder is left ``failed`` at
    cycle 0 for :func:`resume`. The two decks prepare the same specimen
    (equal :func:`srmgen.deck.preparation_key`), so this is the packing the
    folder's own preparation would have made, without making it.
    """
    tag = restart.name[len("cycle_"):-len(".restart")]
    (folder / runfolder.RESTART_DIR).mkdir(exist_ok=True)
    (folder / runfolder.DUMPS_DIR).mkdir(exist_ok=True)
    for path in restart.parent.glob(f"cycle_{tag}.*"):
        if path.suffix != ".partial":
            shutil.copy2(path, folder / runfolder.RESTART_DIR / path.name)
    for path in (donor / runfolder.DUMPS_DIR).glob(f"*_c{tag}[._]*"):
        shutil.copy2(path, folder / runfolder.DUMPS_DIR / path.name)
    for name in (runfolder.PREP_FILE, runfolder.SCREEN_FILE):
        if (donor / name).is_file():
            shutil.copy2(donor / name, folder / name)
    title = (donor / runfolder.HISTORY_FILE).read_text().splitlines()[0]
    (folder / runfolder.HISTORY_FILE).write_text(title + "\n")
    manifest = runfolder.read_json(folder / runfolder.MANIFEST_FILE)
    manifest["packing_from"] = {"run": str(donor.resolve()), "restart_sha256": runfolder.sha256(restart)}
    runfolder.write_json_atomic(folder / runfolder.MANIFEST_FILE, manifest)
    runfolder.set_status(folder, "failed", reason=f"prepared specimen from {donor}: to be loaded")


def _default_ranks(case, target: Path) -> int:
    """:func:`srmgen.liggghts.default_ranks` of a resolved case, or of a generated folder's manifest."""
    if case is not None:
        return liggghts.default_ranks(case.design.particles,
                                      any(pc.kind != "sphere" for pc in case.inputs.particle_classes))
    manifest = runfolder.read_json(target / runfolder.MANIFEST_FILE) if target.is_dir() else {}
    kinds = {t.get("kind", "sphere") for t in manifest.get("atom_types", [])}
    return liggghts.default_ranks(int(manifest.get("particles", 0)), kinds - {"sphere"} != set())


def default_workers(np: int) -> int:
    """Runs of ``np`` ranks each that fit the machine's cores at once."""
    return max(1, (os.cpu_count() or 1) // np)


def run_in_child(case_file: str | Path, run_dir: str | Path, np: int, packing_from: str | Path | None = None) -> str:
    """Generate ``case_file`` into ``run_dir`` and run it in a child interpreter (its loading from
    ``packing_from``'s prepared specimen when given: :func:`run`).

    For callers on threads (executor pools): the runner traps SIGINT/SIGTERM to
    stop LIGGGHTS cleanly, which Python allows only on an interpreter's main
    thread, and a child that dies takes only its own run with it. Returns the
    child's last error line when it exited non-zero, else "" (a run that ends
    ``failed`` says why in its folder).
    """
    return _child([str(case_file), "--out", str(run_dir), "--np", str(np), "--quiet",
                   *(["--packing-from", str(packing_from)] if packing_from is not None else [])])


def _child(run_args: list[str]) -> str:
    """``srmgen run RUN_ARGS`` in a child interpreter: its last error line when it exited non-zero, else ""."""
    args = [sys.executable, "-m", "srmgen.cli", "run", *run_args]
    done = subprocess.run(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, errors="replace")
    if done.returncode == 0:
        return ""
    lines = [line.removeprefix("srmgen: error: ") for line in done.stderr.splitlines() if line.strip()]
    return lines[-1] if lines else f"srmgen run exited with status {done.returncode}"


def continue_in_child(run_dir: str | Path, np: int) -> str:
    """Go on with a run folder in a child interpreter: run it if it was only generated, else resume
    it from its last restart (:func:`resume`). Returns the child's last error line, as
    :func:`run_in_child`."""
    state = runfolder.status(Path(run_dir))["status"]
    args = [str(run_dir), "--np", str(np), "--quiet", *(["--resume"] if state != "generated" else [])]
    return _child(args)


# The axial command the deck had learned at a cycle boundary: after cycle k
# from its cycle line, after preparation (tag 0) from the stiffness probe.
# (cmd_m, the command's mean, is absent from the lines of decks made before it; cmd_lp, cmd_lq, the
# panels' learned harmonic, from those of decks without the lateral correction)
COMMAND_RE = re.compile(r"^SRMGEN cycle (\d+)/\d+ .* cmd_p (\S+) cmd_q (\S+)(?: cmd_m (\S+))?"
                        r"(?: cmd_lp (\S+) cmd_lq (\S+))?", re.MULTILINE)
PROBE_RE = re.compile(r"^SRMGEN probe .* cmd_p (\S+) cmd_q (\S+)(?: cmd_m (\S+))?"
                      r"(?: cmd_lp (\S+) cmd_lq (\S+))?", re.MULTILINE)
COMMAND_NAMES = ("cmd_p", "cmd_q", "cmd_m", "cmd_lp", "cmd_lq")


def probe_command(text: str) -> dict[str, str]:
    """The deck variables of the axial command the stiffness probe chose, from a screen text
    (``{}`` if it has no probe line): pass them with ``-var`` to load a prepared specimen."""
    match = PROBE_RE.search(text)
    return {} if match is None else {name: value for name, value in zip(COMMAND_NAMES, match.groups()) if value}


def resume(folder: str | Path, np: int | None = None, show_progress: bool = True,
           timeout_s: float | None = None, oversubscribe: bool = False) -> Path:
    """Continue a failed (killed, crashed) run from its last readable cycle-boundary restart.

    The deck carries the sinusoid's phase on its own step clock and is told
    the axial command it had learned by the end of that cycle, so the
    resumed cycles continue the load exactly where the restart left it.
    Everything that can refuse the resume (state, ranks, binary, a process
    still running the folder, no readable restart) is checked before the
    folder is touched: a refused resume changes nothing.
    """
    folder = Path(folder)
    state = runfolder.status(folder)["status"]
    if state not in ("failed", "running"):
        raise InputError("--resume", f"{folder} is {state}", "a failed or interrupted run folder")
    manifest = runfolder.read_json(folder / runfolder.MANIFEST_FILE)
    np = (manifest.get("mpi_ranks") or 2) if np is None else np
    liggghts.check_ranks(np, oversubscribe)
    liggghts.find_launcher(np)
    with _claimed(folder) as lock:
        cycle, tag = _last_readable_restart(folder)
        variables = {"resume": tag}
        screens = runfolder.screen_files(folder)
        texts = [path.read_text(errors="replace") for path in screens]
        commands = {int(c): rest for text in texts for c, *rest in COMMAND_RE.findall(text)}
        probes = [match for text in texts for match in PROBE_RE.findall(text)]
        if probes:
            commands.setdefault(0, probes[0])
        variables.update((name, value) for name, value in zip(COMMAND_NAMES, commands.get(cycle, ())) if value)
        screen = f"screen.resume{len(screens)}.txt"
        _rewind_history(folder, cycle, keep_as=f"history.before_resume{len(screens)}.txt")
        manifest.setdefault("resumed", []).append({"from_cycle": cycle, "at": runfolder.now_iso(),
                                                   "mpi_ranks": np})
        runfolder.write_json_atomic(folder / runfolder.MANIFEST_FILE, manifest)
        return _execute(folder, np, variables, screen, show_progress, timeout_s, lock, start_cycle=cycle)


@contextlib.contextmanager
def _claimed(folder: Path):
    """The folder's lock, refused while LIGGGHTS ranks of an earlier run still work in it
    (a rank outlives a killed srmgen and mpirun by seconds)."""
    with runfolder.locked(folder) as lock:
        if pids := liggghts.ranks_in(folder):
            raise InputError("run folder", f"{folder} is being run (LIGGGHTS pid {pids[0]} works in it)",
                             "a folder no srmgen or LIGGGHTS process is running")
        yield lock


def _last_readable_restart(folder: Path) -> tuple[int, str]:
    """Cycle number and file tag of the newest restart LIGGGHTS can read.

    A restart cut short (full disk, a kill during the write) is skipped for
    the one before it.
    """
    found = sorted(runfolder.restarts(folder).items(), reverse=True)
    for cycle, path in found:
        if liggghts.restart_readable(path):
            return cycle, path.name[len("cycle_"):-len(".restart")]
    what = f"only unreadable restart files ({len(found)})" if found else "no restart file"
    raise InputError("--resume", f"{folder} has {what}: it stopped before the specimen was prepared",
                     "a run that reached a cycle boundary; rerun it with srmgen generate")


def _rewind_history(folder: Path, cycle: int, keep_as: str) -> None:
    """Drop history rows written after the restart point (kept whole in ``keep_as``)."""
    path = folder / runfolder.HISTORY_FILE
    if not path.is_file():
        return
    shutil.copy2(path, folder / keep_as)
    lines = path.read_text().splitlines(keepends=True)
    column = lines[0].split().index("cycle")
    rows = [line for line in lines[1:] if line.strip() and not line.startswith("#")]
    cycles = np.array([float(line.split()[column]) for line in rows])
    kept = [lines[0]] + [line for line, c in zip(rows, cycles) if c <= cycle]
    tmp = path.with_suffix(".rewind")
    tmp.write_text("".join(kept))
    os.replace(tmp, path)


def _execute(folder: Path, np: int, variables: dict, screen_name: str, show_progress: bool,
             timeout_s: float | None, lock: runfolder.Lock, start_cycle: int = 0) -> Path:
    manifest = runfolder.read_json(folder / runfolder.MANIFEST_FILE)
    cycles = int(manifest["cycles"])
    log_name = runfolder.LOG_FILE if screen_name == runfolder.SCREEN_FILE else screen_name.replace("screen.", "log.").replace(".txt", ".liggghts")
    args = liggghts.command(deck.DECK_NAME, np=np, log_file=log_name, variables=variables)
    manifest.update({"mpi_ranks": np, "liggghts_command": args, "started": manifest.get("started",
                                                                                      runfolder.now_iso())})
    runfolder.write_json_atomic(folder / runfolder.MANIFEST_FILE, manifest)
    runfolder.set_status(folder, "running", pid=os.getpid(), mpi_ranks=np)

    progress = Progress(cycles_total=cycles, cycle=start_cycle, first_cycle=start_cycle, show=show_progress)
    previous = {s: signal.signal(s, _raise_interrupted) for s in (signal.SIGTERM, signal.SIGINT)}
    interrupted = None
    t0 = time.monotonic()
    returncode = None
    try:
        try:
            with (folder / screen_name).open("w") as screen:
                # The ranks inherit the folder's lock: it is held while any of them lives, even
                # when this process is killed, so no second run can start on the folder.
                proc = subprocess.Popen(args, cwd=folder, env=liggghts.mpi_env(), stdout=subprocess.PIPE,
                                        stderr=subprocess.STDOUT, text=True, errors="replace", bufsize=1,
                                        start_new_session=True, pass_fds=(lock.fd,))
                runfolder.set_status(folder, "running", pid=os.getpid(), mpi_ranks=np, liggghts_pgid=proc.pid)
                try:
                    for line in proc.stdout:
                        screen.write(line)
                        done = progress.cycle
                        progress.feed(line)
                        if progress.cycle > done:
                            runfolder.prune_restarts(folder, progress.cycle - 1)
                        if timeout_s is not None and time.monotonic() - t0 > timeout_s:
                            raise Interrupted(f"timeout after {timeout_s:g} s")
                    returncode = proc.wait()
                    liggghts.stop_ranks(folder)
                except Interrupted as exc:
                    interrupted = exc
                    _stop(proc, folder)
                    returncode = proc.returncode
                except OSError as exc:
                    # the folder filled up or went read-only under the run: nothing more can be recorded
                    _stop(proc, folder)
                    raise runfolder.Unwritable("run folder", folder / screen_name, exc) from None
        except OSError as exc:
            # a full disk also fails the screen file's last write when it is closed, after (or
            # instead of) the error above: that too is one line, not a traceback
            raise runfolder.Unwritable("run folder", folder / screen_name, exc) from None
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
    wall = time.monotonic() - t0
    if show_progress and sys.stderr.isatty():
        print(file=sys.stderr)

    manifest.setdefault("executions", []).append({"screen": screen_name, "mpi_ranks": np, "wall_time_s": wall})
    summary = assess_run(folder, cycles=cycles, returncode=returncode, errors=progress.errors,
                         nan_lines=progress.nan_lines, interrupted=None if interrupted is None else str(interrupted),
                         executions=manifest["executions"])
    summary["signal"] = None if interrupted is None else interrupted.signal
    runfolder.write_json_atomic(folder / runfolder.SUMMARY_FILE, summary)
    manifest["finished"] = runfolder.now_iso()
    manifest["status"] = summary["status"]
    runfolder.write_json_atomic(folder / runfolder.MANIFEST_FILE, manifest)
    runfolder.set_status(folder, summary["status"], reason=summary.get("failure", ""))
    return folder


def _stop(proc: subprocess.Popen, folder: Path) -> None:
    """Stop mpirun and its ranks: TERM the process group (mpirun passes it on to the
    ranks), then KILL; ranks left behind by a killed mpirun are killed by name."""
    for sig, wait in ((signal.SIGTERM, 10), (signal.SIGKILL, 10)):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            break
        try:
            proc.wait(timeout=wait)
            break
        except subprocess.TimeoutExpired:
            continue
    liggghts.stop_ranks(folder)
