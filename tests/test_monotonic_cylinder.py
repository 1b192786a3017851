"""The cylinder's panels in a monotonic compression: a P servo lags a dilating specimen by the
wall speed it must follow over its gain, ``e/F = v/g`` (measured on P-only runs: 0.33 % predicted,
0.33 % seen at 50 kPa; 3.4 % and 3.4 % at 10 kPa; the dense ballast clumps ran sigma3 17 % high), so
the panels add an integral term during the compression (srmgen.deckplan.monotonic_lateral_servo)."""
from __future__ import annotations

import tomllib

import numpy as np
import pytest

from srmgen import deck, deckplan, resolve, spec
from srmgen.runfolder import read_history, read_spec
from support import DECKS

RATE_PER_S = 0.4


def smoke_monotonic(data: dict) -> None:
    """decks/smoke.toml with rolling resistance 0.4 (a dilating packing), compressed 3 % at 50 kPa."""
    del data["cycles"]
    data["effects"] = ["rolling_resistance"]
    data["effect_parameters"] = {"rolling_resistance": {"coefficient": 0.4}}
    data["material"]["n0"] = 0.36
    data["loading"] = {"kind": "monotonic", "confining_kpa": 50, "axial_strain_percent": 3,
                       "strain_rate_per_s": RATE_PER_S}


def rendered(data: dict) -> tuple[str, deckplan.Plan]:
    return deck.render(resolve.resolve(spec.parse_spec(data, DECKS)).inputs)


def test_the_panels_get_an_integral_term_only_in_a_monotonic_compression():
    data = tomllib.loads((DECKS / "smoke.toml").read_text())
    cyclic, _ = rendered(data)
    smoke_monotonic(data)
    text, plan = rendered(data)
    gains = plan.monotonic_lateral_servo
    integral_time_s = deckplan.MONOTONIC_LATERAL_INTEGRAL_STRAIN / RATE_PER_S
    assert gains.kp == plan.lateral_servo.kp and gains.vel_max_m_s == plan.lateral_servo.vel_max_m_s
    assert gains.ki == pytest.approx(gains.kp / integral_time_s, rel=1e-12)
    lines = [line for line in text.splitlines() if line.startswith("fix_modify p") and "ctrlParam" in line]
    assert len(lines) == plan.geometry.n_panels
    assert all(line.split()[-3:] == [f"{gains.kp:g}", f"{gains.ki:g}", "0"] for line in lines)
    assert not any(line.startswith("fix_modify p") and "ctrlParam" in line for line in cyclic.splitlines())


@pytest.mark.liggghts
def test_the_integral_term_takes_out_the_lag_of_a_dilating_specimen(tmp_path):
    import tomli_w

    from srmgen.run import run
    data = tomllib.loads((DECKS / "smoke.toml").read_text())
    data["name"] = "monotonic_cylinder"
    data["material"]["gradation"] = str(DECKS / data["material"]["gradation"])
    smoke_monotonic(data)
    case = tmp_path / "case.toml"
    case.write_text(tomli_w.dumps(data))
    folder = run(case, np=1, out=tmp_path / "run", show_progress=False, timeout_s=600)
    history = read_history(folder / "history.txt")
    loading = history[history["cycle"] >= 1]
    late = loading.iloc[len(loading) // 2:]
    radius = late[[c for c in late.columns if c.startswith("r_p")]].mean(axis=1)
    speed_m_s = np.polyfit(late["time_s"], radius, 1)[0]
    lateral = deckplan.plan(resolve.resolve(read_spec(folder)).inputs).lateral_servo
    p_lag = speed_m_s / (lateral.kp * lateral.vel_max_m_s)
    error = (late["sig_lateral_pa"] / late["sig3_target_pa"] - 1.0).mean()
    assert p_lag > 0.002                         # the specimen dilates: a P servo would lag visibly
    assert abs(error) < 0.35 * p_lag             # measured: 0.04 % against 0.33 % (8x less)
