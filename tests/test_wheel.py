"""The built wheel works on its own: installed into a fresh environment, away from the checkout.

The wheel is built from the checkout (``pip wheel``), installed with ``--no-deps`` into a new
virtual environment, and used from a folder that holds nothing but a copy of the smoke case.
Its dependencies (numpy, numba, VTK, ...) come from the test's own environment through a
``.pth`` line: downloading hundreds of MB of them again on every test run would test the
network, while what can break here is which of srmgen's own files the wheel carries. The
checkout's srmgen is never importable there (the ``.pth`` adds only the dependencies' folder,
whose own ``.pth`` files, the editable install's among them, are not processed).
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
import venv
from pathlib import Path

import pytest

from conftest import REPO

# building and installing the wheel costs 7 s: the full suite's, not the developer's loop
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> dict:
    """A fresh environment with the wheel installed, and an empty folder to work in."""
    root = tmp_path_factory.mktemp("wheel")
    # a PYTHONPATH with the checkout on it would make pip take srmgen as installed already
    environment = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    # built from a copy: setuptools leaves build/ in the source tree, and files deleted from the source since
    # an earlier build would linger there and go into the wheel
    source = shutil.copytree(REPO, root / "source", ignore=shutil.ignore_patterns(
        ".git", ".venv", "build", "runs", "tests", "campaigns", "compare", "scratch", "__pycache__", "*.egg-info"))
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(root / "dist"), str(source)],
                   check=True, capture_output=True, text=True, timeout=600, env=environment)
    wheel = next((root / "dist").glob("srmgen-*.whl"))
    env_dir = root / "env"
    venv.EnvBuilder(with_pip=False).create(env_dir)
    python = env_dir / "bin" / "python"
    subprocess.run([sys.executable, "-m", "pip", "--python", str(python), "install", "-q", "--no-deps", "--no-index",
                    str(wheel)], check=True, capture_output=True, text=True, timeout=600, env=environment)
    site = Path(subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                               check=True, capture_output=True, text=True).stdout.strip())
    (site / "dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    work = root / "elsewhere"
    work.mkdir()
    shutil.copy(REPO / "decks" / "smoke.toml", work / "smoke.toml")
    return {"python": python, "srmgen": env_dir / "bin" / "srmgen", "site": site, "work": work, "env": environment}


def _srmgen(installed, *args, timeout=300) -> subprocess.CompletedProcess:
    return subprocess.run([str(installed["srmgen"]), *args], cwd=installed["work"], env=installed["env"],
                          capture_output=True, text=True, timeout=timeout)


def test_wheel_imports_srmgen_from_the_environment_not_the_checkout(installed):
    out = subprocess.run([str(installed["python"]), "-c", "import srmgen, srmgen.resources as r; "
                          "print(srmgen.__file__); print(r.TEMPLATES_DIR); print(r.DECKS_DIR)"],
                         cwd=installed["work"], env=installed["env"], capture_output=True, text=True, check=True)
    module, templates, decks = (Path(line) for line in out.stdout.split())
    assert module.is_relative_to(installed["site"]), module
    assert templates == installed["site"] / "srmgen" / "_data" / "templates"
    assert (templates / "triaxial" / "in.triaxial.j2").is_file()
    assert (templates / "stones" / "stone_01.stl").is_file()
    assert (decks / "gradation_jinan.toml").is_file()


def test_wheel_generates_the_smoke_case_from_another_folder(installed):
    result = _srmgen(installed, "generate", "smoke.toml", "--out", "gen")
    assert result.returncode == 0, result.stderr
    folder = installed["work"] / "gen"
    assert (installed["work"] / result.stdout.strip()).resolve() == folder.resolve()
    deck = (folder / "in.triaxial").read_text()
    assert "run" in deck and "{{" not in deck
    # only the run folder and the case were there afterwards: nothing written beside them
    assert sorted(p.name for p in installed["work"].iterdir()) == ["gen", "smoke.toml"]


@pytest.mark.liggghts
def test_wheel_runs_the_smoke_case_from_another_folder(installed):
    result = _srmgen(installed, "run", "smoke.toml", "--out", "ran", "--np", "1", "--quiet", timeout=1500)
    assert result.returncode == 0, result.stdout + result.stderr
    assert result.stdout.startswith("ran: complete"), result.stdout
    assert (installed["work"] / "ran" / "summary.json").is_file()


def test_wheel_metadata_keeps_heavy_dependencies_in_extras(installed):
    metadata = next(installed["site"].glob("srmgen-*.dist-info")) / "METADATA"
    requires = [line.removeprefix("Requires-Dist: ") for line in metadata.read_text().splitlines()
                if line.startswith("Requires-Dist: ")]
    unconditional = [r for r in requires if "extra ==" not in r]
    assert any(r.startswith("numpy") for r in unconditional)
    assert not any(r.startswith(("pyvista", "dask", "pytest", "hypothesis")) for r in unconditional)
    assert any(r.startswith("pyvista") and 'extra == "viz"' in r for r in requires)
    assert any(r.startswith("dask-jobqueue") and 'extra == "dask"' in r for r in requires)
    assert any(r.startswith("pytest") and 'extra == "test"' in r for r in requires)
