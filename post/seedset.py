"""Mean and spread over seed replicates of every per-cycle metric (``seed_metrics.json``).

A case run at several seeds (``srmgen run CASE --seeds N``, :mod:`srmgen.seeds`)
is one test realised N times: the seed draws another specimen of the same
gradation and porosity. Each number of a single run is one draw; the set
gives it a mean and a spread. :func:`summary` takes the post-processed
metrics of each run (:mod:`post.rundir`) and, per cycle, for every scalar
metric of the rows, the mean, the sample standard deviation (ddof 1) and
the range over the runs that have it; :func:`band_figure` draws the main
ones with their band.

The spread is that of the replicates as they are, not of the mean: a new
specimen (a laboratory test) falls about the mean within about the
standard deviation, which is what :mod:`post.compare` uses as the band.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from post import plots
from post.plots import plt
from post.rundir import accumulation_class, to_json
from srmgen.errors import InputError

#: Row keys that label a row rather than measure it.
_LABELS = ("cycle", "step", "snapshot")
#: Drawn by :func:`band_figure`: (metrics key, axis label, scale).
BAND_PANELS = (("plastic_axial_strain", "Plastic strain εp (%)", 100.0),
               ("volumetric_strain", "Volumetric strain εv (%)", 100.0),
               ("resilient_modulus_mpa", "Resilient modulus M_r (MPa)", 1.0),
               ("damping_ratio", "Damping ratio D (%)", 100.0))


def _number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def statistics(values) -> dict:
    """``n mean sd min max`` of a list of numbers (sd None below two values)."""
    v = np.asarray(values, dtype=float)
    return {"n": int(v.size), "mean": float(v.mean()), "sd": float(v.std(ddof=1)) if v.size > 1 else None,
            "min": float(v.min()), "max": float(v.max())}


def summary(metrics_by_run: dict) -> dict:
    """Per-cycle mean and spread over the runs.

    Parameters
    ----------
    metrics_by_run : dict of str to dict
        Run name -> its metrics.json (:func:`post.rundir.compute`).

    Returns
    -------
    dict
        ``runs`` (the names), ``cycles``: one row per cycle any run has,
        ``{"cycle": K, "runs": m, "<key>": {"n", "mean", "sd", "min", "max"}, ...}``
        for every scalar numeric key of the rows (a key a run lacks at that
        cycle, e.g. a dump metric between snapshots, is left out of its n);
        ``final``: the same over each run's last row; ``accumulation``: the
        shakedown class of the plastic strain from every run's cycles together.
    """
    rows_by_cycle: dict[int, list[dict]] = {}
    for metrics in metrics_by_run.values():
        for row in metrics.get("cycles", []):
            rows_by_cycle.setdefault(int(row["cycle"]), []).append(row)
    cycles = [dict(_over(rows), cycle=k, runs=len(rows)) for k, rows in sorted(rows_by_cycle.items())]
    finals = [m["final"] for m in metrics_by_run.values() if m.get("final")]
    return to_json({"runs": list(metrics_by_run), "cycles": cycles, "final": _over(finals) if finals else {},
                    "accumulation": _set_class(metrics_by_run)})


def _over(rows: list[dict]) -> dict:
    keys = sorted({k for row in rows for k, v in row.items() if k not in _LABELS and _number(v)})
    return {k: statistics([row[k] for row in rows if _number(row.get(k))]) for k in keys}


def _set_class(metrics_by_run: dict) -> dict:
    """The response class from all replicates' increments (:func:`post.accumulation.classify` takes several runs)."""
    from post import accumulation          # it imports post.rundir, which this module needs first

    first = accumulation.DEFAULT_FIRST_CYCLE
    runs = []
    for metrics in metrics_by_run.values():
        points = [(r["cycle"], r["plastic_axial_strain"]) for r in metrics.get("cycles", [])
                  if r["cycle"] >= 1 and _number(r.get("plastic_axial_strain"))]
        if points:
            runs.append(tuple(np.array(v, dtype=float) for v in zip(*points)))
    if len(runs) < 2:
        # one run's class is already in its own metrics.json
        return accumulation_class(next(iter(metrics_by_run.values()), {}).get("cycles", []), first)
    out = {"quantity": "plastic_axial_strain", "first_cycle": first, "shakedown": None}
    try:
        out["shakedown"] = accumulation.classify(runs, first).to_json()
    except InputError as exc:             # too few cycles for a slope: said in the file, not raised
        out["reason"] = f"{exc.problem} ({exc.allowed})"
    return out


def mean_and_sd(summary_: dict, key: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(cycles, mean, sd) of ``key`` from a :func:`summary` (sd NaN where fewer than two runs have it)."""
    found = [(r["cycle"], r[key]["mean"], r[key]["sd"]) for r in summary_["cycles"] if r.get(key)]
    if not found:
        return np.zeros(0), np.zeros(0), np.zeros(0)
    n, mean, sd = zip(*found)
    return (np.array(n, dtype=float), np.array(mean, dtype=float),
            np.array([math.nan if s is None else s for s in sd], dtype=float))


def band_figure(summary_: dict, path: Path, title: str) -> Path:
    """The mean over the seeds of :data:`BAND_PANELS` against N with a band of +- one standard deviation."""
    fig, axes = plt.subplots(2, 2, figsize=(10, 7), sharex=True)
    for ax, (key, label, scale) in zip(axes.flat, BAND_PANELS):
        n, mean, sd = mean_and_sd(summary_, key)
        keep = n >= 1
        n, mean, sd = n[keep], mean[keep], sd[keep]
        ax.fill_between(n, scale * (mean - sd), scale * (mean + sd), color="tab:blue", alpha=0.25,
                        label="± 1 sd over the seeds")
        ax.plot(n, scale * mean, "-", color="tab:blue", lw=1.4, label="mean")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        if len(n) and n.max() >= 20:
            ax.set_xscale("log")
    axes[0, 0].legend(frameon=False, fontsize=8)
    for ax in axes[1]:
        ax.set_xlabel("Number of load cycles N")
    fig.suptitle(f"{title}: {len(summary_['runs'])} seeds")
    fig.tight_layout()
    return plots.save(fig, path)
