"""Heavy dependencies only where used: pyvista/VTK and Dask are extras, imported by the commands that need them."""
from __future__ import annotations

import json
import subprocess
import sys
import tomllib

import pytest

from conftest import REPO
from srmgen.errors import InputError
from srmgen.extras import require

HEAVY = ("pyvista", "vtk", "vtkmodules", "distributed", "dask", "dask_jobqueue", "pytest", "hypothesis")


def test_post_processing_a_dump_imports_no_heavy_module(tmp_path):
    # the library and the CLI's data commands, run for real on the committed smoke run
    code = f"""
import json, sys
import srmgen.cli, srmgen.sweep, srmgen.shapes, srmgen.generate, srmgen.run
import post.readers, post.rundir, post.pictures, post.report, post.metrics, post.compare, post.vtk
srmgen.cli.main(["metrics", "--dump", {str(REPO / "runs/reference/smoke/dumps/particles_c2.txt")!r}, "--json"])
srmgen.cli.main(["generate", {str(REPO / "decks/smoke.toml")!r}, "--out", "g"])
print(json.dumps(sorted({{m.split(".")[0] for m in sys.modules}} & set({HEAVY!r}))))
"""
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout.splitlines()[-1]) == []


def test_a_missing_extra_is_named_in_one_line():
    with pytest.raises(InputError) as caught:
        require("srmgen_no_such_module", "viz", "shapes show", "rendering the stones")
    assert str(caught.value) == ("shapes show: rendering the stones needs srmgen_no_such_module, which is not "
                                 "installed (allowed: with pip install 'srmgen[viz]')")
    assert require("json", "viz", "x", "y") is json


def test_pyproject_declares_the_extras():
    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    base = " ".join(project["dependencies"])
    assert not any(name in base for name in ("pyvista", "dask", "pytest", "hypothesis"))
    extras = {name: " ".join(deps) for name, deps in project["optional-dependencies"].items()}
    assert "pyvista" in extras["viz"]
    assert "dask[distributed]" in extras["dask"] and "dask-jobqueue" in extras["dask"]
    assert "pytest" in extras["test"] and "hypothesis" in extras["test"]
    setup = (REPO / "scripts" / "setup.sh").read_text()
    assert 'pip install -q -e ".[viz,dask,test]"' in setup
