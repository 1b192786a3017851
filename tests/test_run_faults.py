"""Faults on the real binary: a LIGGGHTS error, an interrupted run, a load the specimen cannot carry."""
import json
import os
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import tomli_w

from srmgen import runfolder
from srmgen.generate import generate
from srmgen.run import run


def test_liggghts_error_is_caught_and_the_log_kept(tmp_path, repo):
    folder = generate(repo / "decks" / "smoke.toml", out=tmp_path / "broken")
    (folder / "meshes" / "top.stl").unlink()          # LIGGGHTS cannot open a wall mesh
    run(folder, np=2, show_progress=False, timeout_s=300)
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["status"] == "failed"
    assert "LIGGGHTS error" in summary["failure"] and "top.stl" in summary["failure"]
    assert runfolder.status(folder)["status"] == "failed"
    assert "ERROR" in (folder / "screen.txt").read_text()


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
    assert proc.returncode != 0
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["status"] == "failed" and "interrupted (SIGTERM)" in summary["failure"]
    assert runfolder.status(folder)["status"] == "failed"
    assert "SRMGEN inserted" in screen.read_text()
    # no LIGGGHTS rank outlives the interrupted run
    time.sleep(1)
    ranks = subprocess.run(["pgrep", "-f", f"{folder}"], capture_output=True, text=True).stdout.split()
    assert [pid for pid in ranks if int(pid) != os.getpid()] == []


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


def _history_cycle(folder) -> float:
    """Cycle number of the last complete history row (0 before loading or without a history)."""
    path = folder / "history.txt"
    if not path.is_file():
        return 0
    lines = path.read_text().splitlines()
    rows = [line.split() for line in lines[1:-1] if not line.startswith("#")]   # the last may be half-written
    return float(rows[-1][lines[0].split().index("cycle")]) if rows else 0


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
    result = subprocess.run([sys.executable, "-m", "srmgen.cli", "run", str(folder), "--resume", "--quiet"],
                            capture_output=True, text=True, timeout=900)
    assert result.returncode == 0, result.stdout + result.stderr
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["status"] == "complete", summary["failure"]
    assert summary["cycles_done"] == tomllib.loads((repo / "decks" / "smoke.toml").read_text())["cycles"]
    assert (folder / "screen.resume1.txt").is_file() and (folder / "history.before_resume1.txt").is_file()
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
