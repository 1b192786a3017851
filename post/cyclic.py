"""Per-cycle quantities of a cyclic triaxial test from the deck's history table.

The deck's ``history.txt`` (read by :func:`srmgen.runfolder.read_history`)
samples the cell about 50 times per load cycle: ``step time_s cycle
height_m area_m2 volume_m3 porosity sig_axial_pa sig_lateral_pa ...``,
time on the load clock (0 at the start of cycle 1; samples of a ramp
before it, if the case has one, come first with negative times). From it,
one row per complete cycle N:

* plastic and resilient axial strain (:func:`post.macro.cycle_strains`:
  the strain at the cycle's axial-stress minimum, and max - min);
* resilient modulus M_r = (q_max - q_min) / (eps_max - eps_min), q the
  deviator stress sigma_axial - sigma_lateral;
* damping ratio D = W_d / (4 pi W_s), W_d the area of the cycle's q-eps_a
  loop (energy dissipated per unit volume) and W_s = 1/2 q_a eps_a the
  energy stored at the single amplitudes q_a = (q_max - q_min)/2,
  eps_a = (eps_max - eps_min)/2 (:func:`cycle_table` gives the details);
* volumetric strain, lateral strain and porosity at the cycle's end.

:func:`loop` gives the q-eps_a loop of one cycle and :func:`pq_path` the
stress path in the p-q plane. Strains are fractions, compression
positive; stresses in the column names' units.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from post.macro import at_times, complete_cycles, cycle_index, cycle_strains

#: A cycle with fewer samples has no loop to speak of (its D is NaN).
MIN_LOOP_SAMPLES = 4
KPA = 1e-3           # Pa -> kPa
MPA = 1e-6           # Pa -> MPa


def reference_state(history: pd.DataFrame) -> dict:
    """Height, area and volume the strains are measured from: the first history sample.

    That is the specimen as the deck first records it after preparation
    (the start of the axial ramp when the case has one, else the first
    sample of cycle 1), the state nearest to the prepared specimen that
    the history holds.
    """
    first = history.iloc[0]
    return {"height_m": float(first["height_m"]), "area_m2": float(first["area_m2"]),
            "volume_m3": float(first["volume_m3"])}


def strains(history: pd.DataFrame, reference: dict | None = None) -> pd.DataFrame:
    """Axial, lateral and volumetric strain and the stress invariants of every sample.

    Parameters
    ----------
    history : pandas.DataFrame
        The history table, shape (n, ...).
    reference : dict, optional
        ``height_m area_m2 volume_m3`` of the reference state (default
        :func:`reference_state`).

    Returns
    -------
    pandas.DataFrame, shape (n, 7)
        ``time_s``; ``axial_strain`` = 1 - H / H_ref; ``lateral_strain`` =
        1 - sqrt(A / A_ref), the radial strain of the cylinder of the cell's
        cross-section area A; ``volumetric_strain`` = 1 - V / V_ref (so that
        1 - eps_v = (1 - eps_a)(1 - eps_l)^2 when V = H A); ``p_kpa`` =
        (sigma_a + 2 sigma_l) / 3, ``q_kpa`` = sigma_a - sigma_l, ``sig_axial_kpa``.
    """
    ref = reference_state(history) if reference is None else reference
    sig_a = history["sig_axial_pa"].to_numpy(dtype=float)
    sig_l = history["sig_lateral_pa"].to_numpy(dtype=float)
    return pd.DataFrame({
        "time_s": history["time_s"].to_numpy(dtype=float),
        "axial_strain": 1.0 - history["height_m"].to_numpy(dtype=float) / ref["height_m"],
        "lateral_strain": 1.0 - np.sqrt(history["area_m2"].to_numpy(dtype=float) / ref["area_m2"]),
        "volumetric_strain": 1.0 - history["volume_m3"].to_numpy(dtype=float) / ref["volume_m3"],
        "p_kpa": KPA * (sig_a + 2.0 * sig_l) / 3.0,
        "q_kpa": KPA * (sig_a - sig_l),
        "sig_axial_kpa": KPA * sig_a,
    })


def record_end(time_s) -> float:
    """Time the history reaches: its last sample plus one sampling interval.

    The deck samples every few hundred steps, so its last sample falls up
    to one interval before the end of the last cycle; the record is taken
    to reach one (median) interval past it.
    """
    t = np.asarray(time_s, dtype=float)
    step = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    return float(t[-1] + step)


def cycle_table(history: pd.DataFrame, frequency_hz: float, reference: dict | None = None) -> pd.DataFrame:
    """One row per complete load cycle N >= 1 of a history table.

    Definitions, per cycle (its samples: ``(N-1)/f <= t < N/f``):

    * ``plastic_axial_strain``, ``resilient_axial_strain``: of
      :func:`post.macro.cycle_strains` (the strain at the cycle's end, the
      unloaded state after it; max - min);
    * ``resilient_modulus_mpa`` M_r = (q_max - q_min) / resilient strain;
    * ``damping_ratio`` D = W_d / (4 pi W_s), from the cycle's loop: the
      closed polygon through its samples in the q-eps_a plane, after the
      cycle's net strain drift (the strain at t = N/f minus that at
      (N-1)/f) has been removed linearly in time, so that a ratcheting
      cycle's permanent strain is neither loop area nor loop width. W_d
      (``dissipated_energy_j_m3``) is the loop's area; W_s
      (``stored_energy_j_m3``) = 1/2 q_a eps_a with the single amplitudes
      q_a = (q_max - q_min)/2 and eps_a = half the loop's strain range (the
      resilient strain less the drift): the triangle under the secant from
      the loop's centre to its tip. This is the energy definition of the
      literature, D = W_d / (4 pi W_s) (e.g. Kramer 1996), in the form of the
      cyclic triaxial standard ASTM D3999 (loop area over 4 pi times that
      triangle); a linear viscoelastic loop has D = sin(delta) / 2.
    * ``volumetric_strain``, ``lateral_strain``, ``porosity``: at the
      cycle's end t = N/f.

    Values at a cycle boundary are interpolated linearly in time between
    the samples around it (extrapolated from the last two samples past the
    record's ends). A cycle is complete when the record reaches its end
    (:func:`record_end`: the last sample plus one sampling interval).

    Parameters
    ----------
    history : pandas.DataFrame
        As read by :func:`srmgen.runfolder.read_history`: ``time_s height_m
        area_m2 volume_m3 porosity sig_axial_pa sig_lateral_pa``, in time order.
    frequency_hz : float
        Loading frequency (``loading.frequency_hz`` of the resolved case).
    reference : dict, optional
        Reference state of the strains (default :func:`reference_state`).

    Returns
    -------
    pandas.DataFrame
        ``N t_end_s samples plastic_axial_strain resilient_axial_strain
        deviator_min_kpa deviator_max_kpa resilient_modulus_mpa
        dissipated_energy_j_m3 stored_energy_j_m3 damping_ratio
        volumetric_strain lateral_strain porosity``, one row per cycle.
    """
    sample = strains(history, reference)
    t = sample["time_s"].to_numpy()
    t_end = record_end(t)
    eps = sample["axial_strain"].to_numpy()
    table = cycle_strains(t, eps, sample["sig_axial_kpa"], frequency_hz, t_end_s=t_end)
    n_cycles = complete_cycles(t_end, frequency_hz)
    cycle = cycle_index(t, frequency_hz)
    inside = (cycle >= 1) & (cycle <= n_cycles)
    bounds = np.arange(n_cycles + 1) / frequency_hz
    drift = np.diff(at_times(bounds, t, eps))
    loop_strain = without_drift(t[inside], eps[inside], cycle[inside], drift, frequency_hz)
    q = sample["q_kpa"].to_numpy()[inside] / KPA                                             # Pa
    per_cycle = pd.DataFrame({"N": cycle[inside], "q": q, "x": loop_strain}).groupby("N").agg(
        q_min=("q", "min"), q_max=("q", "max"), x_min=("x", "min"), x_max=("x", "max"), samples=("q", "size"))
    n = table["N"].to_numpy()                 # the cycles with samples (all of 1..C in a deck's history)
    per_cycle, ends = per_cycle.loc[n], bounds[n]
    dissipated = loop_areas(loop_strain, q, cycle[inside] - 1, n_cycles)[n - 1]
    q_range = (per_cycle["q_max"] - per_cycle["q_min"]).to_numpy()
    stored = q_range * (per_cycle["x_max"] - per_cycle["x_min"]).to_numpy() / 8.0   # 1/2 (range/2) (range/2)
    resilient = table["resilient_strain"].to_numpy()
    out = pd.DataFrame({
        "N": n,
        "t_end_s": ends,
        "samples": per_cycle["samples"].to_numpy(),
        "plastic_axial_strain": table["plastic_strain"].to_numpy(),
        "resilient_axial_strain": resilient,
        "deviator_min_kpa": KPA * per_cycle["q_min"].to_numpy(),
        "deviator_max_kpa": KPA * per_cycle["q_max"].to_numpy(),
        "resilient_modulus_mpa": MPA * _ratio(q_range, resilient),
        "dissipated_energy_j_m3": dissipated,
        "stored_energy_j_m3": stored,
        "damping_ratio": _ratio(dissipated, 4.0 * np.pi * stored),
        "volumetric_strain": at_times(ends, t, sample["volumetric_strain"].to_numpy()),
        "lateral_strain": at_times(ends, t, sample["lateral_strain"].to_numpy()),
        "porosity": at_times(ends, t, history["porosity"].to_numpy(dtype=float)),
    })
    out.loc[out["samples"] < MIN_LOOP_SAMPLES, "damping_ratio"] = np.nan
    return out


def _ratio(numerator, denominator) -> np.ndarray:
    """numerator / denominator, NaN where the denominator is 0 (a cycle that did not move)."""
    den = np.asarray(denominator, dtype=float)
    return np.divide(numerator, den, out=np.full(den.shape, np.nan), where=den != 0)


def without_drift(time_s, strain, cycle, drift, frequency_hz: float) -> np.ndarray:
    """Strain less each cycle's net drift, removed linearly in time from the cycle's start.

    Parameters
    ----------
    time_s, strain : ndarray, shape (n,)
    cycle : ndarray of int, shape (n,)
        Cycle numbers (1-based) of the samples.
    drift : ndarray, shape (C,)
        Net strain change over each cycle 1..C.
    """
    k = cycle - 1
    return strain - drift[k] * (time_s * frequency_hz - k)


def loop_areas(strain, q, group, n_groups: int) -> np.ndarray:
    """Area of each group's closed q-strain polygon: the integral of q d(strain) around it.

    Parameters
    ----------
    strain, q : ndarray, shape (n,)
        Samples in time order.
    group : ndarray of int, shape (n,)
        Group (cycle - 1) of each sample, 0..n_groups-1, each group contiguous.

    Returns
    -------
    ndarray, shape (n_groups,)
        Positive for a loop whose strain lags the stress (dissipation), in
        q's unit; the shoelace formula, each group's last sample joined to its first.
    """
    starts = np.flatnonzero(np.r_[True, group[1:] != group[:-1]])
    follow = np.arange(1, len(group) + 1)
    follow[np.r_[starts[1:] - 1, len(group) - 1]] = starts       # the last sample closes onto the first
    cross = strain * q[follow] - strain[follow] * q
    # shoelace: signed area = 1/2 sum(x_i y_i+1 - x_i+1 y_i) = -(integral of q d eps) with eps on x
    return -0.5 * np.bincount(group, weights=cross, minlength=n_groups)


def loop(history: pd.DataFrame, cycle: int, frequency_hz: float, reference: dict | None = None) -> pd.DataFrame:
    """The q-eps_a loop of load cycle ``cycle`` (1-based): its samples in time order.

    Returns
    -------
    pandas.DataFrame
        ``time_s axial_strain q_kpa p_kpa`` of the samples with
        ``(cycle-1)/f <= t < cycle/f`` (empty if the history has none).
    """
    sample = strains(history, reference)
    mine = cycle_index(sample["time_s"], frequency_hz) == cycle
    return sample.loc[mine, ["time_s", "axial_strain", "q_kpa", "p_kpa"]].reset_index(drop=True)


def pq_path(history: pd.DataFrame) -> pd.DataFrame:
    """The stress path: ``time_s cycle p_kpa q_kpa`` of every sample.

    p = (sigma_axial + 2 sigma_lateral) / 3, q = sigma_axial - sigma_lateral
    (triaxial symmetry: both lateral stresses equal the panels' mean).
    """
    sample = strains(history)
    return pd.DataFrame({"time_s": sample["time_s"], "cycle": history["cycle"].to_numpy(),
                         "p_kpa": sample["p_kpa"], "q_kpa": sample["q_kpa"]})
