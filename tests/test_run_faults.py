"""Faults on the real binary: a LIGGGHTS error, an interrupted run, a load the specimen cannot carry."""
import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import pytest
import tomli_w

from srmgen import liggghts, runfolder
from srmgen.generate import generate
from srmgen.run import run


@pytest.mark.liggghts
def test_liggghts_error_is_caught_and_the_log_kept(tmp_path, repo):
    folder = generate(repo / "decks" / "smoke.toml", out=tmp_path / "broken")
    (folder / "meshes" / "top.stl").unlink()          # LIGGGHTS cannot open a wall mesh
    run(folder, np=2, show_progress=False, timeout_s=300)
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["status"] == "failed"
    assert "LIGGGHTS error" in summary["failure"] and "top.stl" in summary["failure"]
    assert runfolder.status(folder)["status"] == "failed"
    assert "ERROR" in (folder / "screen.txt").read_text()


@pytest.mark.liggghts
def test_sigterm_marks_the_run_failed_and_keeps_its_log(tmp_path, repo):
    folder = generate(repo / "decks" / "smoke.toml", out=tmp_path / "killed")
    proc = subprocess.Popen([sys.executable, "-m", "srmgen.cli", "run", str(folder), "--quiet"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    screen = folder / "screen.txt"
    while time.monotonic() < deadline and not (screen.is_file() and "SRMGEN inserted" in screen.read_text()):
        time.sleep(0.5)
    proc.send_signal(signal.SIGTERM)
    proc.wait(timeout=60)
    assert proc.returncode == 128 + signal.SIGTERM          # as a shell reports a signalled command
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["status"] == "failed" and "interrupted (SIGTERM)" in summary["failure"]
    # stopped while the specimen was being made: no cycle 0 to count from
    assert "during the preparation" in summary["failure"], summary["failure"]
    assert runfolder.status(folder)["status"] == "failed"
    assert "SRMGEN inserted" in screen.read_text()
    # no LIGGGHTS rank outlives the interrupted run
    time.sleep(1)
    ranks = subprocess.run(["pgrep", "-f", f"{folder}"], capture_output=True, text=True).stdout.split()
    assert [pid for pid in ranks if int(pid) != os.getpid()] == []


@pytest.mark.liggghts
def test_a_load_the_specimen_cannot_carry_is_reported_as_failure(tmp_path, repo):
    case = tomllib.loads((repo / "decks" / "smoke.toml").read_text())
    case["name"] = "overload"
    case["cycles"] = 1
    # sigma1/sigma3 = 6: far beyond what a sphere packing carries (about 2-2.4)
    case["loading"] = {"frequency_hz": 20, "confining_kpa": 100, "axial_amplitude_kpa": 250}
    case["material"]["gradation"] = str(repo / "decks" / "gradation_jinan.toml")
    path = tmp_path / "overload.toml"
    path.write_text(tomli_w.dumps(case))
    folder = run(path, np=2, runs_root=tmp_path / "runs", show_progress=False, timeout_s=900)
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["status"] == "failed", summary
    assert "specimen failed" in summary["failure"]
    assert summary["peak_stress_ratio"] < 0.9 * summary["target_stress_ratio"]
    assert f"{summary['peak_stress_ratio']:.2f}" in summary["failure"]


def snapshot(root: Path) -> dict:
    """Every file below ``root`` with its bytes' hash."""
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file()}


def screen_steps(path: Path) -> int:
    """Particle-steps of one screen file, summed from its 'Loop time' lines (an independent count)."""
    total = 0
    for line in path.read_text().splitlines():
        if line.startswith("Loop time of"):
            words = line.split()
            total += int(words[8]) * int(words[11])
    return total


def _history_cycle(folder) -> float:
    """Cycle number of the last complete history row (0 before loading or without a history)."""
    path = folder / "history.txt"
    if not path.is_file():
        return 0
    lines = path.read_text().splitlines()
    rows = [line.split() for line in lines[1:-1] if not line.startswith("#")]   # the last may be half-written
    return float(rows[-1][lines[0].split().index("cycle")]) if rows else 0


@pytest.mark.liggghts
def test_liggghts_killed_mid_cycle_is_failed_then_resumed_to_the_same_cycle_count(tmp_path, repo):
    folder = generate(repo / "decks" / "smoke.toml", out=tmp_path / "resumable")
    proc = subprocess.Popen([sys.executable, "-m", "srmgen.cli", "run", str(folder), "--quiet"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    screen = folder / "screen.txt"
    deadline = time.monotonic() + 900
    while time.monotonic() < deadline and _history_cycle(folder) < 2:   # kill inside cycle 2
        time.sleep(0.05)
    os.killpg(runfolder.status(folder)["liggghts_pgid"], signal.SIGKILL)
    proc.wait(timeout=120)
    assert proc.returncode == 1
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["status"] == "failed" and summary["cycles_done"] == 1
    assert "SRMGEN cycle 1/" in screen.read_text()               # the log is kept

    # a refused resume changes nothing: bad rank counts, a missing binary
    before = snapshot(folder)
    for extra, env, needle in ((["--np", "0"], {}, "--np"), (["--np", "1000"], {}, "--np"),
                               ([], {"SRMGEN_LIGGGHTS": str(tmp_path / "none")}, "LIGGGHTS binary not found")):
        refused = subprocess.run([sys.executable, "-m", "srmgen.cli", "run", str(folder), "--resume", "--quiet",
                                  *extra], capture_output=True, text=True, env={**os.environ, **env})
        assert refused.returncode == 2 and needle in refused.stderr and "Traceback" not in refused.stderr
        assert snapshot(folder) == before, extra

    # the restart of cycle 1 as a full disk leaves it: empty; resume falls back to cycle 0
    (folder / "restart" / "cycle_1.restart").write_bytes(b"")
    result = subprocess.run([sys.executable, "-m", "srmgen.cli", "run", str(folder), "--resume", "--quiet"],
                            capture_output=True, text=True, timeout=900)
    assert result.returncode == 0, result.stdout + result.stderr
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["status"] == "complete", summary["failure"]
    assert summary["cycles_done"] == tomllib.loads((repo / "decks" / "smoke.toml").read_text())["cycles"]
    assert (folder / "screen.resume1.txt").is_file() and (folder / "history.before_resume1.txt").is_file()
    manifest = json.loads((folder / "manifest.json").read_text())
    assert [r["from_cycle"] for r in manifest["resumed"]] == [0]
    # the throughput counts both executions' steps over both executions' wall time
    executions = manifest["executions"]
    assert [e["screen"] for e in executions] == ["screen.txt", "screen.resume1.txt"]
    steps = sum(screen_steps(folder / e["screen"]) for e in executions)
    wall = sum(e["wall_time_s"] for e in executions)
    assert summary["wall_time_s"] == pytest.approx(wall)
    assert summary["particle_steps_per_s"] == pytest.approx(steps / wall)
    history = (folder / "history.txt").read_text().splitlines()
    steps = [float(line.split()[0]) for line in history[1:] if not line.startswith("#")]
    assert steps == sorted(steps) and len(set(steps)) == len(steps)   # no rows twice after the rewind


def test_a_missing_liggghts_binary_is_named_and_leaves_the_folder_runnable(tmp_path, repo):
    env = {**os.environ, "SRMGEN_LIGGGHTS": str(tmp_path / "no-liggghts")}
    folder = generate(repo / "decks" / "smoke.toml", out=tmp_path / "nobinary")
    result = subprocess.run([sys.executable, "-m", "srmgen.cli", "run", str(folder), "--quiet"],
                            capture_output=True, text=True, env=env)
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert "LIGGGHTS binary not found" in result.stderr and "apt-get install" in result.stderr
    assert runfolder.status(folder)["status"] == "generated"      # nothing started, nothing lost


@pytest.mark.liggghts
def test_a_folder_being_run_is_locked_while_any_of_its_processes_lives(tmp_path, repo):
    folder = generate(repo / "decks" / "smoke.toml", out=tmp_path / "locked")
    proc = subprocess.Popen([sys.executable, "-m", "srmgen.cli", "run", str(folder), "--quiet"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and "liggghts_pgid" not in runfolder.status(folder):
            time.sleep(0.2)
        second = subprocess.run([sys.executable, "-m", "srmgen.cli", "run", str(folder), "--resume", "--quiet"],
                                capture_output=True, text=True, timeout=60)
        assert second.returncode == 2 and "is being run" in second.stderr, second.stderr
        assert len(second.stderr.strip().splitlines()) == 1
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=60)

    # LIGGGHTS left working in a folder without its srmgen (as after a kill -9 of srmgen and
    # mpirun, when the ranks go on for seconds): found by the process table, not by the lock
    orphan_dir = generate(repo / "decks" / "smoke.toml", out=tmp_path / "orphan")
    orphan = subprocess.Popen(liggghts.command("in.triaxial", np=1, log_file="log.orphan"), cwd=orphan_dir,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=liggghts.mpi_env())
    try:
        time.sleep(1)
        before = snapshot(orphan_dir)
        refused = subprocess.run([sys.executable, "-m", "srmgen.cli", "run", str(orphan_dir), "--quiet"],
                                 capture_output=True, text=True, timeout=60)
        assert orphan.poll() is None, "the stand-in for an orphaned rank ended too early"
        assert refused.returncode == 2 and f"LIGGGHTS pid {orphan.pid}" in refused.stderr, refused.stderr
        assert runfolder.status(orphan_dir)["status"] == "generated"
        # what srmgen owns is untouched (the orphan itself writes its log and dumps meanwhile)
        owned = ("manifest.json", "status.json", "case.toml", "case.resolved.toml", "in.triaxial")
        assert {k: snapshot(orphan_dir)[k] for k in owned} == {k: before[k] for k in owned}
    finally:
        orphan.kill()
        orphan.wait(timeout=30)


@pytest.mark.liggghts
def test_srmgen_started_inside_a_run_folder_leaves_its_log_alone(smoke_run, tmp_path, repo):
    """`liggghts -h` (version, compiled styles) used to replace ./log.liggghts with its banner."""
    folder = tmp_path / "copy"
    shutil.copytree(smoke_run, folder, ignore=shutil.ignore_patterns("restart", "dumps", "report"))
    before = snapshot(folder)
    for args in (["doctor"], ["generate", str(repo / "decks" / "smoke.toml"), "--out", str(tmp_path / "new")]):
        done = subprocess.run([sys.executable, "-m", "srmgen.cli", *args], cwd=folder, capture_output=True,
                              text=True, timeout=300)
        assert done.returncode == 0, done.stderr
    assert snapshot(folder) == before
