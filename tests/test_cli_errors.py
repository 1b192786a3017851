"""Bad input: one line naming the field and the allowed range, exit 2, no traceback."""
import subprocess
import sys

import pytest

BAD_CSV = "size_mm,percent_passing\n1,10\n2,5\n3,100\n"
ABOVE_100 = "size_mm,percent_passing\n1,10\n2,150\n"
NOT_100 = "size_mm,percent_passing\n1,10\n2,90\n"
NO_HEADER = "1,10\n2,100\n"


def run(args, tmp_path):
    return subprocess.run([sys.executable, "-m", "srmgen.cli", *args], capture_output=True, text=True,
                          cwd=tmp_path)


CASES = [
    (["stress", "--force-kn", "300", "--frequency-hz", "-5"], "frequency_hz", "(0, 1000]"),
    (["stress", "--force-kn", "300", "--frequency-hz", "0"], "frequency_hz", "(0, 1000]"),
    (["stress", "--force-kn", "-1", "--frequency-hz", "30"], "force_kn", "> 0"),
    (["stress", "--mode", "medium"], "--mode", "strong"),
    (["stress"], "stress", "--mode"),
    (["stress", "--mode", "strong", "--force-kn", "3"], "--mode", None),
    (["stress", "--force-kn", "300", "--frequency-hz", "30", "--k0", "1.5"], "k0", "(0, 1]"),
    (["stress", "--force-kn", "300", "--frequency-hz", "30", "--contact-width-m", "0"], "contact_width_m", "> 0"),
    (["stress", "--force-kn", "abc", "--frequency-hz", "30"], "--force-kn", None),
    (["porosity", "--n0", "1.2", "--rock-content", "30"], "n0", "(0, 1)"),
    (["porosity", "--n0", "0.3", "--rock-content", "130"], "rock_content", "[0, 100]"),
    (["porosity", "--n0", "0.3", "--rock-content", "-1"], "rock_content", "[0, 100]"),
    (["porosity", "--n0", "0.3"], "--rock-content", None),
    (["gradation", "missing.csv"], "gradation file", "existing"),
    (["gradation", "bad.csv"], "percent_passing", "non-decreasing"),
    (["gradation", "above.csv"], "percent_passing", "0 to 100"),
    (["gradation", "short.csv"], "percent_passing", "100 %"),
    (["gradation", "noheader.csv"], "gradation file", "size_mm,percent_passing"),
    (["gradation", "curve.txt"], "gradation file", ".csv or .toml"),
    (["gradation", "ok.csv", "--rock-content", "101"], "rock_content", "[0, 100]"),
    (["contact", "soil", "wall", "--radius-1-mm", "-2"], "radius_m", "> 0"),
    (["contact", "soil", "wall", "--radius-1-mm", "2", "--radius-2-mm", "5"], "--radius-2-mm", "soil or stone"),
    (["stress", "--mode", "weak", "--drum-mass-kg", "-1"], "drum_mass_kg", ">= 0"),
    (["frobnicate"], "srmgen", None),
]


@pytest.mark.parametrize("args, field, allowed", CASES)
def test_bad_input(tmp_path, args, field, allowed):
    (tmp_path / "bad.csv").write_text(BAD_CSV)
    (tmp_path / "above.csv").write_text(ABOVE_100)
    (tmp_path / "short.csv").write_text(NOT_100)
    (tmp_path / "noheader.csv").write_text(NO_HEADER)
    (tmp_path / "curve.txt").write_text(BAD_CSV)
    (tmp_path / "ok.csv").write_text("size_mm,percent_passing\n1,10\n5,60\n10,100\n")
    result = run(args, tmp_path)
    assert result.returncode == 2, result.stderr
    assert "Traceback" not in result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("srmgen: error: ")
    assert field in lines[0]
    if allowed:
        assert allowed in lines[0]
    assert result.stdout == ""


def test_count():
    assert len(CASES) >= 15
