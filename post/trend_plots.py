"""Figures of the trend table (:mod:`post.trends`): curves against the cycle with seed bands, and
fabric roses, each from a campaign's runs. Every function writes ``path`` and returns it."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .plots import plt, save
from .trends import Run

BAND_ALPHA = 0.25


def curve_band(runs: list[Run], point: str, quantity: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Cycles, mean and sd of a per-cycle quantity over ``point``'s complete runs (cycles all of them reached).

    Returns
    -------
    (cycles (n,), mean (n,), sd (n,), number of runs); sd is 0 for a single run.
    """
    curves = [r for r in runs if r.point == point and r.complete and r.cycles.size]
    if not curves:
        return np.zeros(0), np.zeros(0), np.zeros(0), 0
    last = min(r.cycles[-1] for r in curves)
    stack = np.array([getattr(r, quantity)[r.cycles <= last] for r in curves], dtype=float)
    sd = stack.std(axis=0, ddof=1) if len(curves) > 1 else np.zeros(stack.shape[1])
    return np.arange(last + 1), stack.mean(axis=0), sd, len(curves)


def against_cycles(runs: list[Run], points: list[str], quantity: str, path, ylabel: str, title: str,
                   scale: float = 1.0) -> Path:
    """Mean curve and +-1 sd band of ``quantity`` for each point (the legend gives the runs behind it)."""
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for point in points:
        cycles, mean, sd, n = curve_band(runs, point, quantity)
        if not n:
            ax.plot([], [], label=f"{point}: no complete run")
            continue
        line, = ax.plot(cycles, scale * mean, label=f"{point} ({n} seeds)")
        ax.fill_between(cycles, scale * (mean - sd), scale * (mean + sd), color=line.get_color(), alpha=BAND_ALPHA,
                        linewidth=0)
    ax.set_xlabel("Cycle N")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return save(fig, path)


def force_share(runs: list[Run], point: str, path) -> Path:
    """Vertical contact-force share at the dumped cycles: each seed, and the study's 1/3 and 60 %."""
    fig, ax = plt.subplots(figsize=(6, 4))
    for run in (r for r in runs if r.point == point and r.complete):
        cycles = sorted(run.snapshots)
        ax.plot(cycles, [run.snapshots[c]["vertical_force_share"] for c in cycles], "o-", label=f"seed {run.seed}")
    ax.axhline(1 / 3, color="0.5", linestyle=":", label="isotropic (1/3)")
    ax.axhline(0.60, color="k", linestyle="--", label="the study after 50 cycles (> 0.60)")
    ax.set_xlabel("Cycle N")
    ax.set_ylabel("Vertical share of the normal contact force")
    ax.set_title(f"Force network, {point}")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return save(fig, path)


def fabric_density(fabric, directions) -> np.ndarray:
    """Contact-normal density on the unit sphere from the Satake fabric tensor (second-order approximation).

    ``E(n) = (1 + 15/2 d_ij n_i n_j) / (4 pi)`` with ``d`` the deviatoric part of the fabric (trace 1):
    the distribution's second-order fit on the sphere (Kanatani 1984), whose integral is 1 and whose
    second moment ``int n_i n_j E dOmega`` is the fabric again.

    Parameters
    ----------
    fabric : array_like, shape (3, 3)
    directions : array_like, shape (m, 3)
        Unit vectors.

    Returns
    -------
    numpy.ndarray, shape (m,)
        Density per steradian.
    """
    d = np.asarray(fabric, dtype=float) - np.eye(3) / 3.0
    n = np.asarray(directions, dtype=float)
    return (1.0 + 7.5 * np.einsum("ki,ij,kj->k", n, d, n)) / (4 * np.pi)


def fabric_roses(runs: list[Run], point: str, cycles: tuple[int, ...], path) -> Path:
    """Contact-normal roses (xz plane) at ``cycles``: the seed-mean fabric's, one panel per cycle."""
    theta = np.linspace(0, 2 * np.pi, 361)
    fig = plt.figure(figsize=(4.5 * len(cycles), 4.6))
    for k, cycle in enumerate(cycles, start=1):
        ax = fig.add_subplot(1, len(cycles), k, projection="polar")
        tensors = [r.snapshots[cycle]["fabric"] for r in runs
                   if r.point == point and r.complete and r.snapshots.get(cycle, {}).get("fabric")]
        if tensors:
            mean = np.mean(np.array(tensors, dtype=float), axis=0)
            in_xz = np.stack([np.cos(theta), np.zeros_like(theta), np.sin(theta)], axis=1)
            ax.plot(theta, fabric_density(mean, in_xz))
            ax.set_title(f"N = {cycle} ({len(tensors)} seeds), F_zz = {mean[2, 2]:.3f}", fontsize=9)
        else:
            ax.set_title(f"N = {cycle}: no complete run", fontsize=9)
        ax.set_xticks(np.deg2rad([0, 90, 180, 270]))
        ax.set_xticklabels(["+x", "+z", "-x", "-z"])
    fig.suptitle(f"Contact-normal density from the fabric tensor, {point}")
    return save(fig, path)
