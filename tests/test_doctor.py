import json
import subprocess
import sys

import pytest

from srmgen import doctor


@pytest.mark.liggghts
def test_doctor_on_this_machine():
    result = subprocess.run([sys.executable, "-m", "srmgen.cli", "doctor", "--json"], capture_output=True, text=True)
    checks = json.loads(result.stdout)
    failed = [c for c in checks if not c["ok"]]
    assert result.returncode == 0 and not failed, failed
    names = " ".join(c["name"] for c in checks)
    for style in ("multisphere", "hooke/stiffness", "mesh/surface/stress/servo", "pair/gran/local"):
        assert style in names


def test_doctor_names_a_missing_binary(tmp_path):
    env = {"PATH": "/usr/bin:/bin", "SRMGEN_LIGGGHTS": str(tmp_path / "no-such-liggghts")}
    result = subprocess.run([sys.executable, "-m", "srmgen.cli", "doctor"], capture_output=True, text=True, env=env)
    assert result.returncode == 1
    assert "MISSING" in result.stdout and "apt-get install" in result.stdout


def test_style_parser_reads_sections():
    text = "* Fix styles\n\nmultisphere   nve\n\n* Compute styles:\n\npair/gran/local\n"
    styles = doctor.compiled_styles(text)
    assert styles == {"Fix styles": {"multisphere", "nve"}, "Compute styles": {"pair/gran/local"}}
