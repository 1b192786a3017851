"""Which physical effect is the model missing? Run it, compare, attribute.

``diagnose`` runs, each in its own run folder (:mod:`srmgen.ensemble`):

* the baseline case at ``replicates`` seeds, whose spread is the noise floor
  of one specimen at this scale;
* the case with each candidate effect switched on at its default parameters,
  at the case's own seed;

then reads every run at the measured points and hands the residual and the
signatures to :func:`post.attribution.attribute`. The work folder keeps the
runs, so calibrating afterwards (:mod:`srmgen.calibrate`) reuses them.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from post import attribution, compare, measurements
from post.attribution import Points

from . import effects as effect_library
from .ensemble import Outcome, Variant, run_all
from .errors import InputError
from .spec import CaseSpec, load_spec

DEFAULT_REPLICATES = 3
#: Seeds of the baseline replicates: the case's seed, then these offsets from it.
SEED_STRIDE = 7919


def work_dir_for(spec: CaseSpec) -> Path:
    return Path("runs") / f"diagnose-{spec.name}"


#: Baseline seeds at most: each is a run, and a hundred already take hours.
MAX_REPLICATES = 100


def baseline_variants(spec: CaseSpec, replicates: int) -> list[Variant]:
    """The baseline case at ``replicates`` seeds (checked here, for diagnose and calibrate alike)."""
    if isinstance(replicates, bool) or not 2 <= replicates <= MAX_REPLICATES:
        raise InputError("--replicates", f"{replicates} replicates",
                         f"[2, {MAX_REPLICATES}] (the noise floor needs a spread)")
    return [Variant(f"baseline-s{k + 1}", spec.seed + k * SEED_STRIDE) for k in range(replicates)]


def effect_variant(spec: CaseSpec, effect: str, parameter: str, value: float) -> Variant:
    """The case with ``effect`` on and ``parameter`` at ``value`` (its other parameters at default)."""
    # a case name takes letters, digits, '-', '_', '.': no '+' of an exponent
    return Variant(f"{effect}-{parameter}-{value:.6g}".replace("+", ""), spec.seed, (effect,),
                   {effect: {parameter: value}})


def first_parameter(effect: str):
    """The parameter a diagnosis varies (an effect's first); None for an effect without one."""
    parameters = effect_library.available()[effect].parameters
    return parameters[0] if parameters else None


def candidate_variants(spec: CaseSpec, effect: str) -> list[Variant]:
    """An effect at the design values of its first parameter (:meth:`Parameter.design_values`):
    a signature can change shape along the parameter, so one value is not enough."""
    p = first_parameter(effect)
    if p is None:
        return [Variant(effect, spec.seed, (effect,))]
    return [effect_variant(spec, effect, p.name, v) for v in p.design_values()]


def check_candidates(spec: CaseSpec, names) -> list[str]:
    """Candidate effect names: known, not already in the case, no repeats."""
    library = effect_library.available()
    names = list(dict.fromkeys(names if names else library))
    for name in names:
        if name not in library:
            raise InputError("--effects", f"unknown effect {name!r}", ", ".join(sorted(library)))
        if name in spec.effects:
            raise InputError("--effects", f"{name} is already in the case", "effects the case does not use")
    if not names:
        raise InputError("--effects", "no candidate effect", "one or more effect names")
    return names


@dataclass(frozen=True)
class Evidence:
    """The measured points and every usable run's values there."""

    points: Points
    baseline: np.ndarray            # (k, n) replicate values
    sigma: np.ndarray               # (n,) noise of one specimen
    values: dict                    # label -> (n,) values of the other runs
    dropped_points: int             # points outside the range every run covers


def check_series(table: pd.DataFrame, series: list[str] | None) -> None:
    """Every series named with ``--series`` is in the measurements."""
    unknown = sorted(set(series or ()) - set(table["series_id"]))
    if unknown:
        raise InputError("--series", f"{unknown[0]!r} is not in the measurements",
                         ", ".join(sorted(set(table["series_id"]))))


def select_series(table: pd.DataFrame, run_dir: Path, series: list[str] | None) -> pd.DataFrame:
    """The measured series of this case: named ones, or those whose conditions match the run."""
    if series:
        check_series(table, series)
        return table[table["series_id"].isin(series)]
    matching = compare.match(table, [run_dir])
    if not matching:
        why = "; ".join(f"{s}: {r}" for s, r in matching.unmatched_series.items())
        raise InputError("measurements", f"no series matches the case's conditions ({why})",
                         "measurements of this case, or name them with --series")
    return table[table["series_id"].isin([p.series_id for p in matching])]


def gather(table: pd.DataFrame, runs: dict[str, Outcome], baseline_labels: list[str],
           quantities=None) -> Evidence:
    """Read every complete run at the measured points (the common range of all of them)."""
    points = attribution.measured_points(table, quantities)
    if len(points) == 0:
        raise InputError("--quantities", "no measured point left", ", ".join(measurements.QUANTITIES))
    at = {label: attribution.simulated_at(points, compare.simulation(o.run_dir).cycles)
          for label, o in runs.items() if o.ok}
    usable = np.all([np.isfinite(v) for v in at.values()], axis=0)
    if not usable.any():
        raise InputError("measurements", "no measured point lies in the cycles the runs cover",
                         "points at cycles 0..cycles of the case")
    points = points.subset(usable)
    at = {label: v[usable] for label, v in at.items()}
    base = [label for label in baseline_labels if label in at]
    if len(base) < 2:
        raise RuntimeError(f"only {len(base)} baseline replicate(s) completed; the noise floor needs 2 or more: "
                           + "; ".join(f"{o.variant.label}: {o.reason}" for o in runs.values() if not o.ok))
    replicates = np.array([at[label] for label in base])
    sigma = attribution.specimen_noise(points, replicates)
    # a quantity that no seed moves and nobody measured with an uncertainty carries no information
    floor = np.maximum(1e-6 * np.abs(points.value), 1e-12)
    sigma = np.maximum(sigma, floor)
    others = {label: v for label, v in at.items() if label not in baseline_labels}
    return Evidence(points, replicates, sigma, others, int((~usable).sum()))


@dataclass(frozen=True)
class Diagnosis:
    attribution: attribution.Attribution
    evidence: Evidence
    runs: dict
    candidates: tuple[str, ...]
    sampled: dict                   # effect -> the Variants its signatures come from

    def best_parameters(self, effect: str) -> dict:
        """The parameter values of the candidate's run that explains most."""
        row = next(c for c in self.attribution.ranking if c.effect == effect)
        return dict(self.sampled[effect][row.sample].effect_parameters.get(effect, {}))

    @property
    def verdict(self) -> str:
        """The missing effect's name, or ``"none"`` when no candidate explains the residual."""
        return self.attribution.missing_effect or "none"

    def statement(self) -> str:
        a = self.attribution
        noise = ", ".join(f"{q} {s:.3g}" for q, s in self.noise_floor().items())
        head = (f"Baseline misfit: t deviance {a.deviance:.1f} over {a.n_points} points, chi2 {a.chi2:.1f} "
                f"(p = {a.p_value:.2g} that it is specimen noise; noise of one specimen: {noise}).")
        failed = [f"{label} ({o.reason})" for label, o in self.runs.items() if not o.ok]
        tail = f" Runs that failed and were left out: {', '.join(failed)}." if failed else ""
        blind = [c.effect for c in a.ranking if not c.resolvable]
        if blind:
            tail += (f" Not resolvable at this scale (signature below {attribution.RESOLVABLE_SNR:g} noise units): "
                     f"{', '.join(blind)}.")
        if not a.above_noise:
            return head + " The baseline agrees with the measurements within noise: no candidate explains " \
                          "the residual above noise." + tail
        if self.verdict == "none":
            best = a.ranking[0] if a.ranking else None
            lead = f" (the best, {best.effect}, explains {100 * best.explained_fraction:.0f} %)" if best else ""
            return head + f" The residual is above noise, but no candidate explains it{lead}." + tail
        best = a.ranking[0]
        at = ", ".join(f"{k} = {v:.3g}" for k, v in self.best_parameters(best.effect).items())
        return (head + f" Missing effect: {best.effect}. Alone it explains {100 * best.explained_fraction:.0f} % "
                f"of the residual ({best.scale:.2g} times its signature at {at or 'its defaults'}; confidence "
                f"{100 * best.confidence:.0f} %)." + tail)

    def noise_floor(self) -> dict[str, float]:
        pts, sigma = self.evidence.points, self.evidence.sigma
        return {str(q): float(np.median(sigma[pts.quantity == q])) for q in np.unique(pts.quantity)}

    def to_json(self) -> dict:
        a = self.attribution
        return {
            "ranking": [{**c.to_json(), "parameters": self.best_parameters(c.effect)} for c in a.ranking],
            "verdict": self.verdict,
            "statement": self.statement(),
            "residual_above_noise": a.above_noise,
            "deviance": a.deviance, "chi2": a.chi2, "dof": a.dof, "n_points": a.n_points, "p_value": a.p_value,
            "alpha": a.alpha,
            "noise_floor": self.noise_floor(),
            "replicates": int(self.evidence.baseline.shape[0]),
            "dropped_points": self.evidence.dropped_points,
            "candidates": list(self.candidates),
            "runs": {label: {"run_dir": str(o.run_dir), "status": o.status, "reason": o.reason}
                     for label, o in self.runs.items()},
        }


def diagnose(meas_csv, case_path, effects=None, replicates: int = DEFAULT_REPLICATES, work_dir=None,
             np: int = 1, workers: int | None = None, series=None, quantities=None) -> Diagnosis:
    """Run the baseline replicates and the candidates, and attribute the residual.

    Parameters
    ----------
    meas_csv : path
        Measurements (tidy schema, :mod:`post.measurements`).
    case_path : path
        The model case (TOML).
    effects : list of str, optional
        Candidate effects (default: every effect in the library the case lacks).
    replicates : int
        Baseline seeds (>= 2) for the noise floor.
    work_dir : path, optional
        Where the runs go and are reused from (default ``runs/diagnose-<case>``).
    np, workers : int
        MPI ranks per run, runs at a time.
    series, quantities : list of str, optional
        Restrict the measured series and quantities.
    """
    table = measurements.load(meas_csv)
    spec = load_spec(case_path)
    check_series(table, series)
    if quantities:
        bad = sorted(set(quantities) - set(measurements.QUANTITIES))
        if bad:
            raise InputError("--quantities", f"{bad[0]!r} is unknown", ", ".join(measurements.QUANTITIES))
    default_candidates = [e for e in effect_library.available() if e not in spec.effects]
    names = check_candidates(spec, effects or default_candidates)
    base = baseline_variants(spec, replicates)
    designs = {name: candidate_variants(spec, name) for name in names}
    variants = base + [v for vs in designs.values() for v in vs]
    runs = run_all(spec, variants, work_dir or work_dir_for(spec), np=np, workers=workers)
    first = runs[base[0].label]
    if not first.ok:
        raise RuntimeError(f"the baseline run failed: {first.reason} ({first.run_dir})")
    table = select_series(table, first.run_dir, series)
    evidence = gather(table, runs, [v.label for v in base], quantities)
    sampled = {name: [v for v in vs if v.label in evidence.values] for name, vs in designs.items()}
    sampled = {name: vs for name, vs in sampled.items() if vs}
    return Diagnosis(attribute(evidence, sampled), evidence, runs, tuple(names), sampled)


def attribute(evidence: Evidence, sampled: dict) -> attribution.Attribution:
    """Residual and signatures (one row per sampled run of each candidate) to the ranking.

    The residual is measured against the mean of the replicates; a signature is a candidate run
    minus the replicate at its own seed (the case's, the first): the same prepared specimen with
    and without the effect, so the specimen's own deviation from the mean is not taken for part of
    the effect (it was: a run of an effect that does nothing, scaled up, fitted specimen noise).
    """
    baseline = evidence.baseline.mean(axis=0)
    same_specimen = evidence.baseline[0]
    signatures = {name: np.array([evidence.values[v.label] - same_specimen for v in vs])
                  for name, vs in sampled.items()}
    return attribution.attribute(evidence.points.value - baseline, signatures, evidence.sigma,
                                 replicates=evidence.baseline.shape[0])
