"""Telling a servo too slow for its load from a specimen too weak for it (srmgen.assess): both leave
the axial stress short of its peak, but a speed-limited platen runs back and forth at its vel_max,
while a platen chasing a collapsing specimen runs at the limit one way. Measured on the full-size
ballast at 20 Hz (docs/ballast.md): 89 % of the time at 0.0732 m/s over 50 cycles, peak 96 of 240 kPa.
The histories here are analytic: a sinusoid clipped at the speed limit, and a one-way ramp."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from srmgen import assess

F_HZ, V_MAX = 20.0, 0.07
T = np.arange(0, 2.0 / F_HZ, 1e-4)
CYCLE = 1 + np.floor(T * F_HZ).astype(int)


def history(z: np.ndarray) -> pd.DataFrame:
    return pd.DataFrame({"cycle": CYCLE, "time_s": T, "z_top_m": z})


def test_a_clipped_oscillation_is_at_its_speed_limit_for_the_share_the_clip_takes():
    wanted = 4 * V_MAX * np.cos(2 * np.pi * F_HZ * T)          # a speed four times the limit
    speed = np.clip(wanted, -V_MAX, V_MAX)
    z = 0.6 + np.concatenate([[0.0], np.cumsum(speed[:-1] * np.diff(T))])
    # |4 cos| >= 0.98 the limit except where |cos| < 0.245: 1 - (2/pi) asin(0.245) of the time
    expected = 1 - 2 / np.pi * np.arcsin(0.98 / 4)
    assert assess.platen_at_speed_limit(history(z), [1, 2], V_MAX) == pytest.approx(expected, abs=0.01)
    assert assess.platen_at_speed_limit(history(z), [1, 2], 10 * V_MAX) == 0.0


def test_a_platen_chasing_a_collapse_one_way_is_not_taken_for_a_slow_servo():
    z = 0.6 - V_MAX * T                                       # at the limit all the time, downwards
    assert assess.platen_at_speed_limit(history(z), [1, 2], V_MAX) == 0.0
