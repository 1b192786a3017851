"""Campaigns: smoke grids on the local and the Dask executor (real LIGGGHTS), and bad campaigns refused."""
import csv
import json
import os
import signal
import subprocess
import sys
import time

import pytest
import tomli_w

from srmgen import runfolder
from srmgen.errors import InputError
from srmgen.sweep import load_campaign, sweep


def write_campaign(folder, repo, grid, **keys):
    data = {"name": "t", "base": str(repo / "decks" / "smoke.toml"), **keys,
            **({} if grid is None else {"grid": grid})}
    path = folder / "campaign.toml"
    path.write_text(tomli_w.dumps(data))
    return path


def check_table(result, keys):
    """Both tables hold one complete row per case, equal to what each run folder says."""
    with result.table_csv.open() as handle:
        rows = list(csv.DictReader(handle))
    cases = json.loads(result.table_json.read_text())["cases"]
    assert [r["case"] for r in rows] == [c["case"] for c in cases] == [c.name for c in result.cases]
    for row, case in zip(rows, cases):
        folder = result.folder / row["run_dir"]
        summary = runfolder.read_json(folder / "summary.json")
        last = runfolder.read_json(folder / "metrics.json")["cycles"][-1]
        assert row["status"] == case["status"] == summary["status"] == "complete", row["failure"]
        expected = {"achieved_porosity": summary["achieved_porosity"],
                    "achieved_rock_content_percent": summary["achieved_rock_content"],
                    "wall_time_s": summary["wall_time_s"], "plastic_axial_strain": last["plastic_axial_strain"],
                    "resilient_axial_strain": last["resilient_axial_strain"]}
        for column, value in expected.items():
            assert float(row[column]) == case[column] == value, column
        for key in keys:
            assert json.loads(row[key]) == case[key]
        assert case["plastic_axial_strain_by_cycle"][-1] == [last["cycle"], last["plastic_axial_strain"]]
    assert result.plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.liggghts
def test_local_executor_runs_a_frequency_grid(tmp_path, repo):
    path = write_campaign(tmp_path, repo, {"cycles": [1], "loading.frequency_hz": [15, 20]})
    result = sweep(path, executor="local", workers=2, np=1, out=tmp_path / "out", show_progress=False)
    assert result.ok
    check_table(result, ["cycles", "loading.frequency_hz"])
    assert [c.values["loading.frequency_hz"] for c in result.cases] == [15, 20]
    for case in result.cases:
        spec = (result.folder / "runs" / case.name / "case.resolved.toml").read_text()
        assert f"frequency_hz = {case.values['loading.frequency_hz']:.1f}" in spec


@pytest.mark.liggghts
def test_dask_local_cluster_runs_a_seed_grid(tmp_path, repo):
    path = write_campaign(tmp_path, repo, {"cycles": [1], "loading.frequency_hz": [20]}, seeds=[1, 2])
    result = sweep(path, executor="dask", workers=2, np=1, out=tmp_path / "out", show_progress=False)
    assert result.ok
    check_table(result, ["cycles", "loading.frequency_hz", "seed"])
    seeds = [runfolder.read_json(result.folder / "runs" / c.name / "manifest.json")["seeds"]["case"]
             for c in result.cases]
    assert seeds == [1, 2]


@pytest.mark.liggghts
def test_a_failed_case_is_tabulated_and_the_sweep_exits_1(tmp_path, repo, monkeypatch):
    """Through the command line and an already running Dask scheduler; LIGGGHTS made unfindable."""
    from distributed import LocalCluster

    monkeypatch.setenv("SRMGEN_LIGGGHTS", str(tmp_path / "no-liggghts"))   # inherited by the workers
    path = write_campaign(tmp_path, repo, {"cycles": [1]})
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        result = subprocess.run([sys.executable, "-m", "srmgen.cli", "sweep", str(path), "--executor", "dask",
                                 "--scheduler", cluster.scheduler_address, "--out", str(tmp_path / "out"), "--json"],
                                capture_output=True, text=True, cwd=tmp_path)
    assert result.returncode == 1, result.stderr
    [case] = json.loads(result.stdout)["cases"]
    assert case["status"] == "failed" and "LIGGGHTS binary not found" in case["failure"]
    with (tmp_path / "out" / "results.csv").open() as handle:
        [row] = list(csv.DictReader(handle))
    assert row["status"] == "failed" and row["failure"] == case["failure"]
    # a run refused before it starts (no binary) leaves no half-made run folder behind
    assert not (tmp_path / "out" / row["run_dir"]).exists()


@pytest.mark.liggghts
def test_ctrl_c_stops_the_running_case_cancels_the_rest_and_still_writes_the_table(tmp_path, repo):
    path = write_campaign(tmp_path, repo, {"cycles": [1], "loading.frequency_hz": [10, 15, 20]})
    out = tmp_path / "out"
    # its own session, as a terminal's foreground job: the group's SIGINT reaches the sweep and its cases
    proc = subprocess.Popen([sys.executable, "-m", "srmgen.cli", "sweep", str(path), "--workers", "1", "--out",
                             str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    screen = out / "runs" / "t-01" / "screen.txt"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not (screen.is_file() and "SRMGEN inserted" in screen.read_text()):
        time.sleep(0.5)
    os.killpg(proc.pid, signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 1, stderr
    with (out / "results.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert [(r["status"], r["failure"].split(" (")[0]) for r in rows] == [
        ("failed", "interrupted"), ("failed", "not run: the sweep was interrupted"),
        ("failed", "not run: the sweep was interrupted")]
    assert runfolder.status(out / "runs" / "t-01")["status"] == "failed"
    assert not (out / "runs" / "t-02").exists()
    assert subprocess.run(["pgrep", "-f", str(out)], capture_output=True).stdout == b""

    # --resume: the interrupted case goes on from its restart, the cancelled ones run
    result = sweep(path, workers=2, out=out, resume=True, show_progress=False)
    assert result.ok, [c.failure for c in result.cases]
    check_table(result, ["cycles", "loading.frequency_hz"])
    # (stopped during its preparation, before any restart: kept beside with its log, and run afresh)
    assert (out / "runs" / "t-01.stopped-1" / "screen.txt").is_file()
    assert runfolder.status(out / "runs" / "t-01.stopped-1")["status"] == "failed"
    # and a finished campaign resumed again runs nothing: every run folder stays as it was
    stamps = {p: p.stat().st_mtime_ns for p in (out / "runs").glob("*/summary.json")}
    again = sweep(path, workers=2, out=out, resume=True, show_progress=False)
    assert again.ok and {p: p.stat().st_mtime_ns for p in stamps} == stamps


BAD = [
    ({"grid": {"loading.frequency": [5]}}, "loading.frequency"),
    ({"grid": {"material.rock_content_percent": [30, 150]}}, "material.rock_content_percent"),
    ({"grid": {"loading.frequency_hz": [10], "cycles.every": [1]}}, "grid.cycles.every"),
    ({"grid": {}}, "grid"),
    ({"grid": {"cycles": []}}, "grid.cycles"),
    ({"grid": {"cycles": [1]}, "seeds": [0]}, "seed"),
    ({"grid": {"cycles": [1]}, "base": "no_such_case.toml"}, "base"),
    ({"grid": {"cycles": [1]}, "colour": "red"}, "colour"),
    ({"grid": None}, "grid"),                                       # neither grid nor points
    ({"grid": None, "points": []}, "points"),
    ({"grid": None, "points": [{"name": "x"}]}, "points.name"),
    ({"grid": None, "points": [{"seed": 4}], "seeds": [1, 2]}, "seeds"),
    ({"grid": None, "points": [{"material.n0": 0.9}]}, "material.n0"),
]


@pytest.mark.parametrize("keys, field", BAD)
def test_bad_campaign_is_refused_before_anything_is_made(tmp_path, repo, keys, field):
    path = write_campaign(tmp_path, repo, **{"grid": {}, **keys})
    with pytest.raises(InputError) as caught:
        sweep(path, out=tmp_path / "out", show_progress=False)
    assert caught.value.field == field
    assert sorted(p.name for p in tmp_path.iterdir()) == ["campaign.toml"]


def test_bad_campaign_on_the_command_line_is_one_line_and_exit_2(tmp_path, repo):
    path = write_campaign(tmp_path, repo, {"material.rock_content_percent": [150]})
    result = subprocess.run([sys.executable, "-m", "srmgen.cli", "sweep", str(path)], capture_output=True,
                            text=True, cwd=tmp_path)
    assert result.returncode == 2 and result.stdout == ""
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("srmgen: error: material.rock_content_percent: 150")
    assert "campaign case t-01" in lines[0]
    assert not (tmp_path / "campaigns").exists()


def test_a_campaign_folder_is_never_overwritten(tmp_path, repo):
    path = write_campaign(tmp_path, repo, {"cycles": [1]})
    out = tmp_path / "out"
    out.mkdir()
    (out / "earlier.txt").write_text("kept")
    with pytest.raises(InputError, match="never overwritten"):
        sweep(path, out=out, show_progress=False)
    assert [p.name for p in out.iterdir()] == ["earlier.txt"] and (out / "earlier.txt").read_text() == "kept"


@pytest.mark.parametrize("options, field", [({"scheduler": "tcp://127.0.0.1:1"}, "--scheduler"),
                                            ({"executor": "slurm"}, "--executor"),
                                            ({"np": 0}, "--np"),
                                            ({"executor": "dask", "scheduler": "tcp://127.0.0.1:1", "workers": 2},
                                             "--workers")])
def test_bad_executor_options(tmp_path, repo, options, field):
    path = write_campaign(tmp_path, repo, {"cycles": [1]})
    with pytest.raises(InputError) as caught:
        sweep(path, out=tmp_path / "out", show_progress=False, **options)
    assert caught.value.field == field
    assert not (tmp_path / "out").exists()


def test_points_times_grid_times_seeds(tmp_path, repo):
    path = write_campaign(tmp_path, repo, {"cycles": [1, 2]}, seeds=[1, 2],
                          points=[{"loading": {"mode": "strong"}}, {"loading.frequency_hz": 5, "material.n0": 0.38}])
    campaign = load_campaign(path)
    assert campaign.keys == ("loading", "loading.frequency_hz", "material.n0", "cycles", "seed")
    assert len(campaign.points) == 2 * 2 * 2
    assert campaign.points[0].values == {"loading": {"mode": "strong"}, "cycles": 1, "seed": 1}
    last = campaign.points[-1]
    assert last.values == {"loading.frequency_hz": 5, "material.n0": 0.38, "cycles": 2, "seed": 2}
    assert last.data["loading"]["frequency_hz"] == 5 and last.data["material"]["n0"] == 0.38


def test_resume_needs_a_folder_of_the_same_campaign(tmp_path, repo):
    path = write_campaign(tmp_path, repo, {"cycles": [1]})
    with pytest.raises(InputError) as caught:
        sweep(path, resume=True, show_progress=False)
    assert caught.value.field == "--resume"
    with pytest.raises(InputError) as caught:
        sweep(path, out=tmp_path, resume=True, show_progress=False)      # holds campaign.toml: not a folder of it
    assert caught.value.field == "--out"
    other = tmp_path / "other"
    (other / "cases").mkdir(parents=True)
    (other / "campaign.toml").write_text("name = 'another'\n")
    with pytest.raises(InputError, match="another campaign file"):
        sweep(path, out=other, resume=True, show_progress=False)


def test_the_paper_campaign_is_the_studys_cases(repo):
    """decks/campaigns/paper.toml: Table 2's modes at R30 n0 0.35, the weak mode at R30/50/70 n0 0.25
    (100 cycles), the lab loading at 1/5/10 Hz, each at three seeds."""
    campaign = load_campaign(repo / "decks" / "campaigns" / "paper.toml")
    seeds = {p.values["seed"] for p in campaign.points}
    assert seeds == {1, 2, 3}
    def has(mode=None, rock=30, n0=0.35, frequency=None, cycles=50):
        matching = [p for p in campaign.points
                    if p.data["loading"].get("mode") == mode and p.data["material"]["rock_content_percent"] == rock
                    and p.data["material"]["n0"] == n0 and p.data["loading"].get("frequency_hz") == frequency
                    and p.data["cycles"] == cycles]
        return sorted(p.values["seed"] for p in matching) == [1, 2, 3]
    assert has("strong") and has("weak")
    assert all(has("weak", rock, 0.25, cycles=100) for rock in (30, 50, 70))
    assert all(has(None, frequency=f) for f in (1, 5, 10))
    lab = [p.data["loading"] for p in campaign.points if "frequency_hz" in p.data["loading"]]
    assert all(load["confining_kpa"] == 200 and load["axial_amplitude_kpa"] == 200 for load in lab)


def test_the_shipped_campaign_derives_self_contained_cases(repo):
    campaign = load_campaign(repo / "decks" / "campaigns" / "smoke_frequency.toml")
    assert 2 <= len(campaign.points) <= 3
    for point in campaign.points:
        gradation = point.data["material"]["gradation"]
        assert gradation == str((repo / "decks" / "gradation_jinan.toml").resolve())
        assert point.data["loading"]["frequency_hz"] == point.values["loading.frequency_hz"]
