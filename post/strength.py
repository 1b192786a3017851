"""Strength of a monotonic (strain-controlled) triaxial compression from its ``history.txt``.

A ``[loading] kind = "monotonic"`` run compresses the specimen at a constant
axial speed while sigma3 is held; its history (the same columns as a cyclic
run's) gives the stress path against strain.  This module reduces it to the
numbers a capacity table needs (docs/capacity.md):

* mobilised friction angle ``phi = asin((s1 - s3) / (s1 + s3))`` with the
  measured axial (platen) and lateral stresses, and its peak and the axial
  strain at the peak;
* the residual (critical-state) angle: the mean over the last
  :data:`RESIDUAL_WINDOW` of axial strain, a critical state only when the
  strain is long enough and the volume constant there (``critical_state_reached``);
  a peak that is the test's end (``peak_reached`` false) is only a lower bound;
* the dilatancy angle from the volumetric strain rate (Schanz & Vermeer
  1996, triaxial compression, compression positive):
  ``sin psi = -d eps_v / (2 d eps_a - d eps_v)``, from a straight-line fit of
  ``eps_v`` against ``eps_a`` around the peak and over the residual window.

Strains are relative to the first history sample (the prepared specimen at
the start of the compression): ``eps_a = (h0 - h) / h0``, ``eps_v = (V0 - V)
/ V0``, compression positive.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
import pandas as pd

#: Axial strain over which the residual (critical-state) values are averaged.
RESIDUAL_WINDOW = 0.03
#: A critical state needs this axial strain at least and a residual window at constant volume
#: (|residual dilatancy angle| at most CRITICAL_DILATANCY_DEG); otherwise the residual values are
#: only the end of the test, and flagged so.
CRITICAL_STATE_STRAIN = 0.10
CRITICAL_DILATANCY_DEG = 3.0
#: Running-mean width (axial strain) of the stress ratio before its peak is taken: a few hundred
#: particles make a noisy curve, and the maximum of noise is biased upward.
SMOOTHING_WINDOW = 0.005
#: Half-width (axial strain) of the fit that gives the dilatancy angle at the peak.
DILATANCY_HALF_WINDOW = 0.01


@dataclass(frozen=True)
class Strength:
    """The strength figures of one monotonic compression (angles in degrees, strains as fractions)."""

    peak_friction_angle_deg: float
    peak_stress_ratio: float               # sigma1/sigma3 = (1 + sin phi) / (1 - sin phi)
    axial_strain_at_peak: float
    residual_friction_angle_deg: float
    residual_stress_ratio: float
    dilatancy_angle_at_peak_deg: float
    residual_dilatancy_angle_deg: float
    final_axial_strain: float
    final_volumetric_strain: float
    critical_state_reached: bool           # long enough, and at constant volume at the end
    peak_reached: bool                     # the maximum lies before the residual window (else: still hardening)

    def to_dict(self) -> dict:
        return asdict(self)


def friction_angle_deg(sigma1, sigma3):
    """Mobilised friction angle ``asin((s1 - s3) / (s1 + s3))`` in degrees (arrays or numbers)."""
    s1, s3 = np.asarray(sigma1, dtype=float), np.asarray(sigma3, dtype=float)
    return np.degrees(np.arcsin(np.clip((s1 - s3) / (s1 + s3), -1.0, 1.0)))


def stress_ratio(friction_angle: float) -> float:
    """``sigma1/sigma3 = (1 + sin phi) / (1 - sin phi)`` of a friction angle in degrees."""
    s = math.sin(math.radians(friction_angle))
    return (1.0 + s) / (1.0 - s)


def dilatancy_angle_deg(axial_strain, volumetric_strain) -> float:
    """Dilatancy angle (degrees) of a straight-line fit ``eps_v = a + b eps_a``:
    ``sin psi = -b / (2 - b)`` (compression positive; dilation is positive psi)."""
    slope = float(np.polyfit(np.asarray(axial_strain, float), np.asarray(volumetric_strain, float), 1)[0])
    return math.degrees(math.asin(max(-1.0, min(1.0, -slope / (2.0 - slope)))))


def _running_mean(x: np.ndarray, y: np.ndarray, width: float) -> np.ndarray:
    """Mean of ``y`` over the samples within ``width / 2`` of each ``x`` (x ascending)."""
    lo = np.searchsorted(x, x - 0.5 * width, side="left")
    hi = np.searchsorted(x, x + 0.5 * width, side="right")
    cumulative = np.concatenate([[0.0], np.cumsum(y)])
    return (cumulative[hi] - cumulative[lo]) / (hi - lo)


def strength(axial_strain, volumetric_strain, sigma1, sigma3) -> Strength:
    """Peak, residual and dilatancy of a compression given as samples in strain order.

    Parameters
    ----------
    axial_strain, volumetric_strain : array_like
        Compression positive, from the start of the compression.
    sigma1, sigma3 : array_like
        Axial and lateral stress (Pa, compression positive) at the same samples.

    Raises
    ------
    ValueError
        With fewer than 3 samples or a strain that does not grow.
    """
    ea, ev = np.asarray(axial_strain, float), np.asarray(volumetric_strain, float)
    if ea.size < 3 or not ea[-1] > ea[0]:
        raise ValueError("a compression needs 3 samples or more with a growing axial strain")
    order = np.argsort(ea, kind="stable")
    ea, ev = ea[order], ev[order]
    phi = friction_angle_deg(np.asarray(sigma1, float)[order], np.asarray(sigma3, float)[order])
    smooth = _running_mean(ea, phi, SMOOTHING_WINDOW)
    k = int(np.argmax(smooth))
    near = np.abs(ea - ea[k]) <= DILATANCY_HALF_WINDOW
    last = ea >= ea[-1] - RESIDUAL_WINDOW
    phi_res = float(np.mean(phi[last]))
    psi_res = dilatancy_angle_deg(ea[last], ev[last])
    return Strength(
        peak_friction_angle_deg=float(smooth[k]), peak_stress_ratio=stress_ratio(float(smooth[k])),
        axial_strain_at_peak=float(ea[k]),
        residual_friction_angle_deg=phi_res, residual_stress_ratio=stress_ratio(phi_res),
        dilatancy_angle_at_peak_deg=dilatancy_angle_deg(ea[near], ev[near]),
        residual_dilatancy_angle_deg=psi_res,
        final_axial_strain=float(ea[-1]), final_volumetric_strain=float(ev[-1]),
        critical_state_reached=bool(ea[-1] >= CRITICAL_STATE_STRAIN and abs(psi_res) <= CRITICAL_DILATANCY_DEG),
        peak_reached=bool(ea[k] < ea[-1] - RESIDUAL_WINDOW),
    )


def compression(history: pd.DataFrame) -> tuple[pd.DataFrame, pd.Series]:
    """The compression's samples of a monotonic run's ``history.txt`` (cycle >= 1) and their axial
    strain from the history's first height (positive in compression)."""
    loading = history[history["cycle"] >= 1]
    h0 = history["height_m"].iloc[0]
    return loading, (h0 - loading["height_m"]) / h0


def from_history(history: pd.DataFrame) -> Strength:
    """:func:`strength` of a monotonic run's ``history.txt`` (its compression: cycle >= 1)."""
    loading, axial_strain = compression(history)
    if len(loading) < 3:
        raise ValueError("the history holds fewer than 3 samples of the compression")
    v0 = history["volume_m3"].iloc[0]
    return strength(axial_strain, (v0 - loading["volume_m3"]) / v0,
                    loading["sig_axial_pa"], loading["sig_lateral_pa"])
