"""The platen's gain schedule and the panels' learned harmonic of a wide-range cyclic load
(srmgen.deckplan.AxialSchedule): the LIGGGHTS servo divides its force error by the moving target,
so a constant gain, held at the damping limit of the smallest target, left the full-size ballast's
platen at its speed limit 89 % of the time (96 of 240 kPa reached). Scheduled, the platen's speed
per newton of error is the same at the trough and at the peak; the panels, at their damping limit,
lag the specimen's bulging once a cycle (sigma3 +-8 % at 10 kPa), which their command learns away.
Measured on the smoke specimen at 10 kPa, 10-60 kPa at 20 Hz: amplitude error 27 % -> 1.7 %, lateral
harmonic 7.9 % -> 0.1 % by cycle 10 (docs/ballast.md)."""
from __future__ import annotations

import json
import math
import tomllib

import numpy as np
import pytest

from srmgen import deck, deckplan, resolve, run, spec
from srmgen.runfolder import read_history, read_spec
from support import DECKS

SIGMA3_KPA, SIGMA1_KPA, FREQUENCY_HZ = 50.0, 250.0, 20.0


def wide_range(data: dict, sigma1_kpa: float = SIGMA1_KPA, cycles: int = 3) -> dict:
    """decks/smoke.toml with rolling resistance 0.4 under sigma1 from sigma3 to ``sigma1_kpa`` at 20 Hz."""
    data["cycles"] = cycles
    data["effects"] = ["rolling_resistance"]
    data["effect_parameters"] = {"rolling_resistance": {"coefficient": 0.4}}
    data["loading"] = {"frequency_hz": FREQUENCY_HZ, "sigma3_kpa": SIGMA3_KPA, "sigma1_kpa": sigma1_kpa}
    return data


def smoke() -> dict:
    return tomllib.loads((DECKS / "smoke.toml").read_text())


def planned(data: dict) -> tuple[str, deckplan.Plan]:
    return deck.render(resolve.resolve(spec.parse_spec(data, DECKS)).inputs)


def test_only_a_wide_cyclic_range_in_the_cylinder_is_scheduled():
    ratio = deckplan.AXIAL_SCHEDULE_MIN_RATIO
    assert planned(smoke())[1].axial_schedule is None
    assert planned(wide_range(smoke(), SIGMA3_KPA * ratio * 0.99))[1].axial_schedule is None
    text, plan = planned(wide_range(smoke(), SIGMA3_KPA * ratio))
    assert plan.axial_schedule is not None and plan.cyclic_lateral_servo is not None
    periodic = wide_range(smoke())
    periodic["specimen"]["cell"] = "periodic"
    assert resolve.resolve(spec.parse_spec(periodic, DECKS)).inputs.cell == "periodic"
    assert deckplan.plan(resolve.resolve(spec.parse_spec(periodic, DECKS)).inputs).axial_schedule is None
    plain = planned(smoke())[0]
    assert "kp_seg" not in plain and "cmd_lp" not in plain and "pre no" not in plain


def test_the_scheduled_speed_per_newton_is_the_constant_servos_at_the_trough():
    """kp vel_max / |F| = kp_per_pa |sigma| vel_max / (|sigma| A): the same g / (sigma_ref A) at any
    load, which the constant gain gives only at sigma_ref; kp reaches 1 at the peak."""
    text, plan = planned(wide_range(smoke()))
    s, axial = plan.axial_schedule, plan.axial_servo
    g = axial.kp * axial.vel_max_m_s
    for sigma_pa in (SIGMA3_KPA * 1e3, 0.5 * (SIGMA3_KPA + SIGMA1_KPA) * 1e3, SIGMA1_KPA * 1e3):
        assert s.kp_per_pa * sigma_pa * s.vel_max_m_s / sigma_pa == pytest.approx(g / s.reference_pa, rel=1e-12)
    assert s.reference_pa == SIGMA3_KPA * 1e3
    assert s.kp_per_pa * SIGMA1_KPA * 1e3 == pytest.approx(1.0, rel=1e-12)
    assert s.segment_steps == plan.history_every
    run_lines = [line for line in text.splitlines() if line.startswith("run ${upto} upto")]
    assert run_lines and all(f"pre no post no every {s.segment_steps} " in line for line in run_lines)
    # the cap is checked against LIGGGHTS' skin rule like every other wall speed
    assert max(s.vel_max_m_s, plan.cyclic_lateral_servo.vel_max_m_s) < plan.skin_m / (2 * plan.dt_s)
    inputs = resolve.resolve(spec.parse_spec(wide_range(smoke()), DECKS)).inputs
    names = [name for name, _ in deckplan._wall_speeds(inputs, plan.axial_servo, plan.lateral_servo, s)]
    assert "scheduled axial servo vel_max" in names and "cyclic lateral servo vel_max" in names


def test_the_command_is_clipped_above_zero_and_the_panels_get_a_pi_loop_of_the_same_p_speed():
    text, plan = planned(wide_range(smoke()))
    amp = 0.5 * (SIGMA1_KPA - SIGMA3_KPA) * 1e3
    s = plan.axial_schedule
    assert s.command_floor_pa == pytest.approx(deckplan.AXIAL_COMMAND_FLOOR * SIGMA3_KPA * 1e3)
    # corrections stay within cycle 1's largest lead: amplitude sqrt(1 + LEAD_MAX^2) amp
    assert s.command_amplitude_max_pa == pytest.approx(math.hypot(1.0, deckplan.LEAD_MAX) * amp)
    lines = text.splitlines()
    assert any(line.startswith(f"variable c_room equal {s.command_amplitude_max_pa:.10g}/") for line in lines)
    target = [line for line in lines if line.startswith("variable F_top equal")][-1]     # the loading's
    assert f"<{s.command_floor_pa:.10g}))*" in target
    lateral, cyclic = plan.lateral_servo, plan.cyclic_lateral_servo
    assert cyclic.kp * cyclic.vel_max_m_s == pytest.approx(lateral.kp * lateral.vel_max_m_s, rel=1e-12)
    assert cyclic.vel_max_m_s == pytest.approx(deckplan.CYCLIC_LATERAL_CAP_FACTOR * lateral.vel_max_m_s)
    integral_time_s = cyclic.kp / cyclic.ki
    assert 2 * math.pi * FREQUENCY_HZ * integral_time_s == pytest.approx(deckplan.CYCLIC_LATERAL_INTEGRAL_RADIANS)
    lines = [line for line in text.splitlines() if line.startswith("fix_modify p") and "ctrlParam" in line]
    assert len(lines) == plan.geometry.n_panels
    assert all([float(v) for v in line.split()[-3:]] == pytest.approx([cyclic.kp, cyclic.ki, 0.0], rel=1e-9)
               for line in lines)


def test_a_resume_reads_the_panels_learned_command_and_older_lines_without_it():
    new = ("SRMGEN cycle 3/4 time 0.15 porosity 0.4 height_m 0.1 sig_ax_pa 1 sig_lat_pa 2 amp_pa 3 atoms 400 "
           "cmd_p -1e5 cmd_q 2e4 cmd_m 1.5e5 cmd_lp -12.5 cmd_lq -830")
    old = "SRMGEN cycle 3/4 time 0.15 porosity 0.4 height_m 0.1 amp_pa 3 atoms 400 cmd_p -1e5 cmd_q 2e4 cmd_m 1.5e5"
    assert run.COMMAND_RE.findall(new) == [("3", "-1e5", "2e4", "1.5e5", "-12.5", "-830")]
    assert run.COMMAND_RE.findall(old) == [("3", "-1e5", "2e4", "1.5e5", "", "")]
    probe = "SRMGEN probe stiffness_n_per_m 5e4 lag_s 0.004 cmd_p -1e5 cmd_q 2e4 cmd_m 1.5e5 cmd_lp 0 cmd_lq -538"
    assert run.probe_command(probe) == {"cmd_p": "-1e5", "cmd_q": "2e4", "cmd_m": "1.5e5", "cmd_lp": "0",
                                        "cmd_lq": "-538"}


def harmonic(values: np.ndarray) -> complex:
    """First harmonic (cos + i sin amplitudes) of samples spread evenly over one cycle."""
    phase = 2 * np.pi * np.arange(len(values)) / len(values)
    return 2 * np.mean(values * np.cos(phase)) + 2j * np.mean(values * np.sin(phase))


@pytest.mark.liggghts
def test_a_scheduled_platen_has_one_gain_over_the_cycle_and_the_panels_learn_their_lag(tmp_path):
    import tomli_w

    data = wide_range(smoke())
    data["name"] = "axial_schedule"
    data["material"]["gradation"] = str(DECKS / data["material"]["gradation"])
    case = tmp_path / "case.toml"
    case.write_text(tomli_w.dumps(data))
    folder = run.run(case, np=1, out=tmp_path / "run", show_progress=False, timeout_s=900)
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["status"] == "complete", summary.get("failure")
    assert summary["axial_amplitude_error_max"] < 0.03            # measured 1.0 %
    schedule = json.loads((folder / "manifest.json").read_text())["axial_servo"]["schedule"]
    g = schedule["kp_per_pa"] * schedule["reference_pa"] * schedule["vel_max_m_s"]
    history = read_history(folder / "history.txt")
    late = history[history["cycle"] >= 2]

    # the platen's speed against its force error: one slope g / (sigma_ref A) at the trough and
    # at the peak (a constant gain's falls as 1/F: here to 0.22 of it above 3.5 sigma_ref)
    speed = -np.gradient(late["z_top_m"].to_numpy(), late["time_s"].to_numpy())
    error = (late["F_top_target_n"] - late["F_top_n"]).to_numpy()
    reference_n = schedule["reference_pa"] * late["area_m2"].to_numpy()
    target = late["F_top_target_n"].to_numpy()
    for phase in (target < 2 * reference_n, target > 3.5 * reference_n):
        slope = np.polyfit(error[phase], speed[phase], 1)[0]
        assert slope / np.mean(g / reference_n[phase]) == pytest.approx(1.0, abs=0.15)   # measured 0.94, 0.97

    # the panels: a P servo lags the radius's speed v by sigma3 v / g_lat; the learned command takes
    # the first harmonic of that lag out (measured 0.1 % left of 2.7 % by cycle 3)
    last = history[history["cycle"] == history["cycle"].max()]
    radius = last[[c for c in last.columns if c.startswith("r_p")]].mean(axis=1).to_numpy()
    lateral = deckplan.plan(resolve.resolve(read_spec(folder)).inputs).lateral_servo
    p_lag = 2 * np.pi * FREQUENCY_HZ * abs(harmonic(radius - radius.mean())) / (lateral.kp * lateral.vel_max_m_s)
    left = abs(harmonic(last["sig_lateral_pa"].to_numpy() / (SIGMA3_KPA * 1e3) - 1.0))
    assert p_lag > 0.01
    assert left < 0.2 * p_lag
    # and the platen's error is not divided by the moving target: no bias of the cycle's mean
    assert last["sig_axial_pa"].mean() == pytest.approx(0.5 * (SIGMA3_KPA + SIGMA1_KPA) * 1e3, rel=0.01)
