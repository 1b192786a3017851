import json
import subprocess
import sys

import pytest

from srmgen import roller
from srmgen.errors import InputError


@pytest.mark.parametrize("name", ["strong", "weak"])
def test_modes_reproduce_table2(paper, name):
    table2 = paper["loading_modes"][name]
    setting = roller.mode(name)
    assert setting.force_kn == table2["force_kn"]
    assert setting.frequency_hz == table2["frequency_hz"]
    result = roller.stress(setting)
    assert abs(result.sigma_p_kpa - table2["principal_stress_kpa"]) < 1.0
    assert abs(result.sigma3_kpa - table2["confining_kpa"]) < 1.0


def test_formula12_by_hand(paper):
    r = paper["roller"]
    setting = roller.Roller(force_kn=410, frequency_hz=29, drum_mass_kg=r["drum_mass_kg"],
                            drum_width_m=r["drum_width_m"], contact_width_m=r["contact_width_m"],
                            k0=r["lateral_pressure_coefficient"])
    expected_pa = (0.5 * 410e3 + r["drum_mass_kg"] * r["gravity_m_s2"]) / (r["drum_width_m"] * r["contact_width_m"])
    result = roller.stress(setting)
    assert result.sigma_p_kpa == pytest.approx(expected_pa / 1e3, rel=1e-12)
    assert result.sigma3_kpa == pytest.approx(expected_pa / 3e3, rel=1e-9)
    # Table 1's 6500 kg drum does not give Table 2: the documented choice of 5500 kg matters.
    assert abs(result.sigma_p_kpa - 781) > 10


def test_stress_is_affine_in_force():
    base = roller.stress(roller.Roller(force_kn=100, frequency_hz=30)).sigma_p_kpa
    double = roller.stress(roller.Roller(force_kn=200, frequency_hz=30)).sigma_p_kpa
    weight_only = roller.stress(roller.Roller(force_kn=1e-9, frequency_hz=30)).sigma_p_kpa
    assert double - base == pytest.approx(base - weight_only, rel=1e-6)


def test_unknown_mode():
    with pytest.raises(InputError, match="mode"):
        roller.mode("medium")


def test_cli_json_reproduces_table2(paper):
    out = subprocess.run([sys.executable, "-m", "srmgen.cli", "stress", "--mode", "strong", "--json"],
                         capture_output=True, text=True, check=True).stdout
    data = json.loads(out)
    assert set(data) >= {"sigma_p_kpa", "sigma3_kpa", "frequency_hz"}
    table2 = paper["loading_modes"]["strong"]
    assert abs(data["sigma_p_kpa"] - table2["principal_stress_kpa"]) < 1
    assert abs(data["sigma3_kpa"] - table2["confining_kpa"]) < 1
    assert data["frequency_hz"] == 29


def test_cli_custom_roller():
    out = subprocess.run([sys.executable, "-m", "srmgen.cli", "stress", "--force-kn", "300",
                          "--frequency-hz", "35", "--json"], capture_output=True, text=True, check=True).stdout
    data = json.loads(out)
    assert abs(data["sigma_p_kpa"] - 615) < 1 and data["frequency_hz"] == 35


def _stress_json(*args):
    result = subprocess.run([sys.executable, "-m", "srmgen.cli", "stress", *args, "--json"], capture_output=True,
                            text=True)
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout)


def test_mode_takes_the_drum_and_k0_given_with_it():
    # --mode sets F0 and f; the drum options and K0 act on it (they were silently ignored)
    strong = _stress_json("--mode", "strong")
    heavier = _stress_json("--mode", "strong", "--drum-mass-kg", "6500")
    by_hand = (0.5 * 410e3 + 6500 * roller.GRAVITY_M_S2) / (2.14 * 0.155) / 1e3
    assert heavier["sigma_p_kpa"] == pytest.approx(by_hand, rel=1e-12)
    assert heavier["sigma_p_kpa"] > strong["sigma_p_kpa"] + 25
    half = _stress_json("--mode", "strong", "--k0", "0.5")
    assert half["sigma_p_kpa"] == strong["sigma_p_kpa"]
    assert half["sigma3_kpa"] == pytest.approx(0.5 * strong["sigma_p_kpa"], rel=1e-12)
    assert roller.mode("weak", k0=0.5) == roller.Roller(force_kn=300.0, frequency_hz=35.0, k0=0.5)
    with pytest.raises(InputError, match="k0"):
        roller.mode("weak", k0=1.5)
