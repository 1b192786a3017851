"""Fit one parameter of an effect to measurements; keep a ledger of model revisions.

The search is iterative and surrogate-based, in the manner of
GrainLearning's resampling reduced to one dimension:

1. run the case with the effect at its default and halfway (in the search
   variable: the value, or its log) from the default to each bound, the
   runs :func:`srmgen.diagnose.diagnose` makes of a candidate;
2. interpolate every measured point's model value between the samples
   (piecewise linear in the search variable) and take the value whose
   interpolated misfit is least; at an end of the sampled range, step
   halfway towards that bound instead of extrapolating; where a run at that
   value failed (a servo or the specimen gave way), step halfway from the best
   run towards it instead;
3. run there and repeat until ``max_runs`` runs are spent; when the
   interpolation points at a value already run (within ``rtol``), take the
   vertex of the parabola through the best run's misfit and its neighbours'
   instead (as Brent's method does), and stop when that too was run.

Every run uses the case's seed (common random numbers: the misfit then
varies smoothly with the parameter instead of jumping from specimen to
specimen); the noise that weights the misfit is the baseline replicates'
(:func:`srmgen.diagnose.gather`). The best sample becomes the calibrated
case. The ledger (CSV) gets one row per model revision: the baseline, the
effect at its default, the calibrated effect. The misfit the search
minimises is the squared residual in noise units with the correlations
along each measured curve (:class:`post.attribution.NoiseModel`, one model
run against one specimen); the error the ledger reports is the RMS residual
in noise units.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import tomli_w

from post import attribution, measurements, simulated
from post.plots import plt, save

from . import diagnose, effects as effect_library, runfolder
from .ensemble import Variant, case_data, run_all
from .errors import InputError

LEDGER_FILE = "ledger.csv"
PLOT_FILE = "error_by_revision.png"
DEFAULT_MAX_RUNS = 6
GRID = 400


@dataclass(frozen=True)
class Sample:
    value: float
    label: str
    run_dir: Path
    values: np.ndarray | None   # the run at the measured points; None for a failed run
    error_rms: float            # sqrt(mean(((sim - meas) / sigma)^2)); inf for a failed run
    deviance: float             # r^T C^-1 r of the same residuals, correlations included (what the search minimises)

    @property
    def ok(self) -> bool:
        return self.values is not None


@dataclass(frozen=True)
class Calibration:
    effect: str
    parameter: str
    value: float
    samples: tuple[Sample, ...]
    baseline_error_rms: float
    case_file: Path
    ledger: Path
    plot: Path

    @property
    def best(self) -> Sample:
        return min(self.samples, key=lambda s: s.deviance)

    def to_json(self) -> dict:
        return {"effect": self.effect, "parameter": self.parameter, "value": self.value,
                "baseline_error_rms": self.baseline_error_rms, "error_rms": self.best.error_rms,
                "error_reduction": 1.0 - self.best.error_rms / self.baseline_error_rms,
                "case_file": str(self.case_file), "ledger": str(self.ledger), "plot": str(self.plot),
                "samples": [{"value": s.value, "error_rms": s.error_rms if math.isfinite(s.error_rms) else None,
                             "deviance": s.deviance if math.isfinite(s.deviance) else None,
                             "run_dir": str(s.run_dir), "ok": s.ok} for s in self.samples]}


def _forward(value: float, log: bool) -> float:
    return math.log(value) if log else value


def _inverse(t: float, log: bool) -> float:
    return math.exp(t) if log else t


def next_value(values, predictions, measured, misfit, lo: float, hi: float, log: bool) -> float:
    """Where the interpolated misfit is least (see the module docstring).

    Parameters
    ----------
    values : array (m,)
        Parameter values run so far (successful runs).
    predictions : array (m, n)
        Their model values at the n measured points.
    measured : array (n,)
    misfit : callable
        Residuals (n, g) to their misfits (g,), e.g. :meth:`post.attribution.NoiseModel.whitened_norm2`.
    """
    order = np.argsort(values)
    t = np.array([_forward(v, log) for v in np.asarray(values)[order]])
    y = np.asarray(predictions)[order]
    grid = np.linspace(t[0], t[-1], GRID)
    curves = np.array([np.interp(grid, t, y[:, i]) for i in range(y.shape[1])])
    k = int(np.argmin(misfit(curves - measured[:, None])))
    if k == 0 and t[0] > _forward(lo, log) + 1e-12:
        return _inverse(0.5 * (t[0] + _forward(lo, log)), log)
    if k == GRID - 1 and t[-1] < _forward(hi, log) - 1e-12:
        return _inverse(0.5 * (t[-1] + _forward(hi, log)), log)
    return _inverse(grid[k], log)


def _near(value: float, samples, rtol: float) -> bool:
    return any(abs(value - s.value) <= rtol * max(abs(s.value), 1e-300) for s in samples)


def toward(value: float, target: float, log: bool) -> float:
    """Halfway from ``value`` to ``target`` in the search variable."""
    return _inverse(0.5 * (_forward(value, log) + _forward(target, log)), log)


def bracket_step(samples, log: bool) -> float | None:
    """Next value from the runs' own misfits around the best run (successive parabolic interpolation).

    With a run on each side of the best, the vertex of the parabola through the three
    (in the search variable), kept inside their bracket; with a run on one side only, the
    midpoint towards it; None without a neighbour.
    """
    ordered = sorted(samples, key=lambda s: s.value)
    k = min(range(len(ordered)), key=lambda i: ordered[i].deviance)
    t = [_forward(s.value, log) for s in ordered]
    if 0 < k < len(ordered) - 1:
        (x1, x2, x3), (y1, y2, y3) = t[k - 1:k + 2], [s.deviance for s in ordered[k - 1:k + 2]]
        den = (x2 - x1) * (y2 - y3) - (x2 - x3) * (y2 - y1)
        if den != 0:
            vertex = x2 - 0.5 * ((x2 - x1) ** 2 * (y2 - y3) - (x2 - x3) ** 2 * (y2 - y1)) / den
            return _inverse(min(max(vertex, x1), x3), log)
    neighbours = [i for i in (k - 1, k + 1) if 0 <= i < len(ordered)]
    if not neighbours:
        return None
    return toward(ordered[k].value, ordered[neighbours[0]].value, log)


def propose(samples, measured, misfit, lo: float, hi: float, log: bool, rtol: float) -> float | None:
    """The next parameter value to run, or None when the search has converged.

    ``samples``: the runs so far (:class:`Sample`, failed ones included); ``measured``: shape
    (n,), the measured points; ``misfit``: as for :func:`next_value`.
    """
    good = [s for s in samples if s.ok]
    if len(good) < 2:
        return None
    value = next_value([s.value for s in good], [s.values for s in good], measured, misfit, lo, hi, log)
    failed_there = [s for s in samples if not s.ok and _near(value, [s], rtol)]
    if failed_there:
        # a run at that value failed (a servo or the specimen gave way), which says nothing of
        # the misfit between it and the best run: approach it from the best run
        value = toward(min(good, key=lambda s: s.deviance).value, failed_there[0].value, log)
    if _near(value, samples, rtol):
        # the interpolation points at a value already run: narrow the bracket around the best run instead
        value = bracket_step(good, log)
        if value is None or _near(value, samples, rtol):
            return None
    return value


def calibrate(meas_csv, case_path, effect: str, parameter: str | None = None, work_dir=None, np: int = 1,
              workers: int | None = None, replicates: int = diagnose.DEFAULT_REPLICATES,
              max_runs: int = DEFAULT_MAX_RUNS, rtol: float = 0.05, out=None, series=None,
              quantities=None, initial: float | None = None, progress: str | None = "calibrate") -> Calibration:
    """Fit ``parameter`` of ``effect`` (default: its first) and write the calibrated case.

    The baseline replicates and the design runs are the ones
    :func:`srmgen.diagnose.diagnose` makes, so after a diagnosis in the same
    ``work_dir`` they are reused. ``initial``: a value to run first as well
    (the diagnosis' most likely one), within the search bounds. ``progress``:
    prefix of a line on stderr as each run ends (None: silent).
    """
    spec = diagnose.load_case(case_path)
    [effect] = diagnose.check_candidates(spec, [effect], field="--effect")
    params = {p.name: p for p in effect_library.available()[effect].parameters}
    if not params:
        raise InputError("--effect", f"{effect} has no parameter to fit", "an effect with parameters")
    parameter = parameter or next(iter(params))
    if parameter not in params:
        raise InputError("--parameter", f"{effect} has no parameter {parameter!r}", ", ".join(params))
    if max_runs < 3:
        raise InputError("--max-runs", f"{max_runs}", ">= 3")
    p = params[parameter]
    lo, hi = p.search_bounds()
    work = Path(work_dir or diagnose.work_dir_for(spec))
    out = Path(out) if out else work / f"{spec.name}-calibrated.toml"
    if out.exists():
        raise InputError("--out", f"{out} exists; a calibrated case is never overwritten", "a new file name")
    chosen = diagnose.select_series(measurements.load(meas_csv), spec, series)     # before any run

    base = diagnose.baseline_variants(spec, replicates)
    values = list(p.design_values())
    if initial is not None and lo <= initial <= hi and not any(abs(initial - v) <= rtol * abs(v) for v in values):
        values.append(initial)
    first = [diagnose.effect_variant(spec, effect, parameter, v) for v in values]
    runs = run_all(spec, base + first, work, np=np, workers=workers, progress=progress)
    if not runs[base[0].label].ok:
        raise RuntimeError(f"the baseline run failed: {runs[base[0].label].reason}")
    evidence = diagnose.gather(chosen, runs, base, quantities)
    # one model specimen against one measured specimen: twice one specimen's covariance
    points, sigma = evidence.points, evidence.sigma * math.sqrt(2.0)
    noise = attribution.NoiseModel.from_replicates(points, evidence.baseline, mean_of=1)

    def sample(value: float, label: str, outcome) -> Sample:
        if not outcome.ok:
            return Sample(value, label, outcome.run_dir, None, math.inf, math.inf)
        y = evidence.values.get(label)
        if y is None:           # a run the search added after the evidence was gathered
            y = attribution.simulated_at(points, simulated.simulation(outcome.run_dir).cycles)
        fit = attribution.misfit(points, y, sigma)
        return Sample(value, label, outcome.run_dir, y, fit["rms"], noise.whitened_norm2(y - points.value))

    samples = [sample(v.effect_parameters[effect][parameter], v.label, runs[v.label]) for v in first]
    spent = len(samples)
    while spent < max_runs:
        value = propose(samples, points.value, noise.whitened_norm2, lo, hi, p.log, rtol)
        if value is None:
            break
        variant = diagnose.effect_variant(spec, effect, parameter, value)
        outcome = run_all(spec, [variant], work, np=np, workers=1, progress=progress)[variant.label]
        samples.append(sample(value, variant.label, outcome))
        spent += 1

    ok = [s for s in samples if s.ok]
    if not ok:
        raise RuntimeError(f"every calibration run of {effect} failed; see {work}")
    best = min(ok, key=lambda s: s.deviance)
    baseline_y = evidence.baseline[0]          # the case's own seed: the first replicate
    baseline_rms = attribution.misfit(points, baseline_y, sigma)["rms"]

    calibrated = case_data(spec, Variant("calibrated", spec.seed, (effect,), {effect: {parameter: best.value}}))
    calibrated["name"] = f"{spec.name}-calibrated"
    out.parent.mkdir(parents=True, exist_ok=True)
    runfolder.replace_atomic(out, lambda tmp: tmp.write_text(tomli_w.dumps(calibrated)), "--out")

    default = samples[0]                       # design_values() starts with the default
    revisions = [("baseline", list(spec.effects), dict(spec.effect_parameters), runs[base[0].label].run_dir,
                  baseline_y),
                 (f"+{effect} (default)", [*spec.effects, effect], {effect: {parameter: p.default}},
                  default.run_dir, default.values),
                 (f"+{effect} calibrated", [*spec.effects, effect], {effect: {parameter: best.value}}, best.run_dir,
                  best.values)]
    ledger = work / LEDGER_FILE
    append_ledger(ledger, revisions, points, sigma, noise, case_path)
    plot = plot_ledger(ledger, work / PLOT_FILE)
    return Calibration(effect, parameter, best.value, tuple(samples), baseline_rms, out, ledger, plot)


def append_ledger(path: Path, revisions, points, sigma, noise, case_path) -> pd.DataFrame:
    """Add one row per revision (label, effects, parameters, run folder, its values at the
    points or None for a failed run) with the error overall and per series."""
    old = pd.read_csv(path) if path.is_file() else pd.DataFrame()
    start = int(old["revision"].max()) + 1 if not old.empty else 0
    rows = []
    for k, (label, names, params, run_dir, y) in enumerate(revisions):
        fit = attribution.misfit(points, y, sigma) if y is not None else {"rms": math.nan, "per_series": {}}
        fit["deviance"] = noise.whitened_norm2(y - points.value) if y is not None else math.nan
        row = {"revision": start + k, "label": label, "case": str(case_path), "effects": " ".join(names),
               "parameters": json.dumps(params, sort_keys=True), "run_dir": str(run_dir), "error_rms": fit["rms"],
               "deviance": fit["deviance"]}
        for series, per in fit["per_series"].items():
            row.update({f"rmse:{series}:{q}": v for q, v in per.items()})
        rows.append(row)
    table = pd.concat([old, pd.DataFrame(rows)], ignore_index=True)
    path.parent.mkdir(parents=True, exist_ok=True)
    runfolder.replace_atomic(path, lambda tmp: table.to_csv(tmp, index=False), "--work-dir")
    return table


def plot_ledger(ledger: Path, out: Path) -> Path:
    """Misfit (noise units) against model revision: the error falling as effects are added."""
    table = pd.read_csv(ledger)
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(table["revision"], table["error_rms"], "o-", color="tab:blue")
    for _, row in table.iterrows():
        ax.annotate(row["label"], (row["revision"], row["error_rms"]), textcoords="offset points",
                    xytext=(4, 6), fontsize=8)
    ax.axhline(1.0, color="grey", lw=0.8, ls="--", label="noise floor (1 = one specimen's scatter)")
    ax.set_xlabel("model revision")
    ax.set_ylabel("misfit, RMS of residual / noise")
    ax.set_yscale("log")
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    return save(fig, out)
