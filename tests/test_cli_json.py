"""``--json`` on every command that prints data: strictly valid JSON, and a closed pipe ends quietly."""
from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from conftest import REPO
from srmgen import cli

REFERENCE = REPO / "runs" / "reference"


def _strict_json(text: str):
    """Parse as a strict JSON reader does: NaN and Infinity are not JSON."""
    def refuse(constant):
        raise ValueError(f"{constant} is not JSON")
    return json.loads(text, parse_constant=refuse)


def _srmgen(args, cwd, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "srmgen.cli", *args], capture_output=True, text=True, cwd=cwd,
                          **kwargs)


def test_every_command_that_prints_data_takes_json():
    parser = cli.build_parser()
    # every command that prints data (the shapes subcommands below)
    data_commands = ["doctor", "gradation", "stress", "porosity", "contact", "generate", "run", "sweep", "diff",
                     "metrics", "post", "report", "effects", "compare", "diagnose", "calibrate", "demo"]
    for name in data_commands:
        assert "--json" in parser.subcommands[name].format_help(), name
    shapes = parser.subcommands["shapes"].subcommands
    assert "--json" in shapes["show"].format_help() and "--json" in shapes["import"].format_help()


@pytest.mark.parametrize("args, key", [
    (["gradation", str(REPO / "decks" / "gradation_jinan.toml"), "--rock-content", "30"], "cu"),
    (["stress", "--mode", "strong"], "sigma3_kpa"),
    (["porosity", "--n0", "0.25", "--rock-content", "30"], "n_stone"),
    (["contact", "soil", "stone", "--radius-1-mm", "1", "--radius-2-mm", "6"], "kn_n_per_m"),
    (["effects"], "rolling_resistance"),
    (["metrics", "--dump", str(REFERENCE / "smoke" / "dumps" / "particles_c2.txt")], "porosity"),
])
def test_json_is_strict(tmp_path, args, key):
    result = _srmgen([*args, "--json"], tmp_path)
    assert result.returncode == 0, result.stderr
    assert key in _strict_json(result.stdout)


def test_generate_json_names_the_run_folder_and_its_manifest(tmp_path):
    result = _srmgen(["generate", str(REPO / "decks" / "smoke.toml"), "--out", "g", "--json"], tmp_path)
    assert result.returncode == 0, result.stderr
    data = _strict_json(result.stdout)
    assert data["run_dir"] == "g"
    assert data["case"] == "smoke" and data["particles"] > 300
    assert data == {"run_dir": "g", **json.loads((tmp_path / "g" / "manifest.json").read_text())}


def test_nan_is_written_as_null(capsys):
    cli._print_json({"a": float("nan"), "b": [1.0, float("inf"), np.float64("-inf")], "c": np.float64(2.5)})
    assert _strict_json(capsys.readouterr().out) == {"a": None, "b": [1.0, None, None], "c": 2.5}


def test_closed_pipe_ends_quietly(tmp_path):
    # well over a pipe's buffer (64 KiB), so that the writer meets the closed end
    sizes = np.geomspace(0.01, 60, 4000)
    passing = np.linspace(0.5, 100, 4000)
    (tmp_path / "long.csv").write_text("size_mm,percent_passing\n"
                                       + "".join(f"{s:.6g},{p:.6g}\n" for s, p in zip(sizes, passing)))
    proc = subprocess.Popen([sys.executable, "-m", "srmgen.cli", "gradation", "long.csv", "--json"], cwd=tmp_path,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "{"
    proc.stdout.close()             # as `| head -1` does
    stderr = proc.stderr.read()
    assert proc.wait(timeout=120) == 141
    assert stderr == ""


def test_shapes_show_json_names_the_image_and_each_template(tmp_path):
    result = _srmgen(["shapes", "show", "--out", "stones.png", "--no-fill", "--json"], tmp_path)
    assert result.returncode == 0, result.stderr
    data = _strict_json(result.stdout)
    assert data["image"] == "stones.png" and (tmp_path / "stones.png").stat().st_size > 10_000
    assert len(data["templates"]) == 10
    assert all(t["stl"].endswith(".stl") and t["spheres"] is None for t in data["templates"])


@pytest.mark.liggghts          # a report needs a finished run: the suite's smoke run
def test_report_json_names_the_page(tmp_path, smoke_run):
    result = _srmgen(["report", str(smoke_run), "--json"], tmp_path)
    assert result.returncode == 0, result.stderr
    data = _strict_json(result.stdout)
    assert data == {"run_dir": str(smoke_run), "report": str(smoke_run / "report" / "index.html")}
    assert "<html" in (smoke_run / "report" / "index.html").read_text().lower()
