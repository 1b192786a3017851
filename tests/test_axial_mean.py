"""The axial command's mean on a dynamic loading: the study's strong mode (29 Hz) in the cylinder.

LIGGGHTS' servo divides its error by the moving target, so a lagging force's mean falls
short of the target's (10 % at this loading before the deck corrected it, and no cycle
reached 90 % of its peak). The deck commands cycle 1's mean from the stiffness probe's lag
and corrects it cycle by cycle (docs/deck.md, "Axial command").
"""
import math
import re
import tomllib

import numpy as np
import pytest
import tomli_w

from srmgen import runfolder
from srmgen.generate import generate
from srmgen.run import run

pytestmark = pytest.mark.liggghts

CYCLES = 4
PROBE_RE = re.compile(r"^SRMGEN probe .* lag_s (\S+) cmd_p (\S+) cmd_q (\S+) cmd_m (\S+)", re.MULTILINE)


@pytest.fixture(scope="module")
def strong_run(tmp_path_factory, repo):
    root = tmp_path_factory.mktemp("strong")
    case = {
        "name": "strong_mean", "seed": 3, "cycles": CYCLES,
        "effects": ["rolling_resistance"], "effect_parameters": {"rolling_resistance": {"coefficient": 0.4}},
        "material": {"gradation": str(repo / "decks" / "gradation_jinan.toml"), "rock_content_percent": 30,
                     "n0": 0.35, "max_size_mm": 10},
        "loading": {"mode": "strong"},
        "specimen": {"diameter_mm": 50, "height_mm": 100, "cell": "cylinder"},
        "resolution": {"target_particles": 400, "min_particle_mm": 2.0},
    }
    path = root / "strong.toml"
    path.write_text(tomli_w.dumps(case))
    folder = generate(path, out=root / "run")
    run(folder, np=1, show_progress=False)
    return folder


def test_every_cycle_holds_the_mean_and_is_carried(strong_run):
    summary = runfolder.read_json(strong_run / runfolder.SUMMARY_FILE)
    assert summary["status"] == "complete", summary["failure"]
    assert summary["cycles_carried"] == CYCLES
    history = runfolder.read_history(strong_run / runfolder.HISTORY_FILE)
    loading = history[history["cycle"] >= 1].groupby("cycle")
    target = loading["sig1_target_pa"].mean()
    measured = loading["sig_axial_pa"].mean()
    error = (measured - target).abs() / target
    # cycle 1 from the probe's model, the later ones corrected by the measured mean
    assert error.iloc[0] < 0.04, error.tolist()
    assert error.iloc[1:].max() < 0.02, error.tolist()


def test_cycle_one_mean_solves_the_servo_balance(strong_run):
    """The probe's command mean is the one for which the first-order model's force F
    (the desired sinusoid) satisfies mean(F / C) = 1 over a cycle: no net platen travel."""
    screen = (strong_run / "screen.txt").read_text()
    tau, cmd_p, cmd_q, cmd_m = map(float, PROBE_RE.search(screen).groups())
    loading = tomllib.loads((strong_run / runfolder.RESOLVED_SPEC).read_text())["loading"]
    mid = 0.5e3 * (loading["sigma1_kpa"] + loading["sigma1_min_kpa"])
    amp = 0.5e3 * (loading["sigma1_kpa"] - loading["sigma1_min_kpa"])
    w = 2 * math.pi * loading["frequency_hz"]
    assert cmd_p == pytest.approx(-amp, rel=1e-3) and cmd_q == pytest.approx(amp * w * tau, rel=1e-3)
    t = np.linspace(0.0, 2 * math.pi / w, 20001)[:-1]
    command = cmd_m + cmd_p * np.cos(w * t) + cmd_q * np.sin(w * t)
    # the first-order lag of the command C = D (1 + i w tau) is the desired D
    force = mid - amp * np.cos(w * t)
    assert np.mean(force / command) == pytest.approx(1.0, abs=1e-6)
    assert cmd_m > mid                     # a lag needs a higher command mean
