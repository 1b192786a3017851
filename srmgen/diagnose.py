"""Which physical effect is the model missing? Run it, compare, choose among models.

``diagnose`` runs, each in its own run folder (:mod:`srmgen.ensemble`):

* the baseline case at ``replicates`` seeds, whose spread is the noise of
  one specimen at this scale (and, left out one at a time, the check of how
  far that noise model can be trusted);
* each candidate effect at the design values of its parameter, on the first
  ``signature_seeds`` of those seeds: every signature is paired with the
  baseline of its own specimen and measured on more than one specimen;

then reads every run at the measured points and hands them to
:func:`post.attribution.attribute`, which weighs *none*, each effect alone
and each pair by their evidence. The work folder keeps the runs, so
calibrating afterwards (:mod:`srmgen.calibrate`) reuses them.
:func:`diagnose_loop` repeats diagnose, add the winner, calibrate, until
*none* wins.
"""
from __future__ import annotations

import functools
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from post import attribution, matching, measurements, reliability, simulated
from post.attribution import Points

from . import effects as effect_library
from .ensemble import Outcome, Variant, run_all
from .errors import InputError
from .resolve import resolve
from .spec import CaseSpec, load_spec

DEFAULT_REPLICATES = 4
#: The accuracy benchmark's pooled reliability table (benchmarks/pool_reliability.py), quoted beside a
#: verdict's stated confidence
RELIABILITY_FILE = Path(__file__).resolve().parent / "data" / "diagnose_reliability.json"
#: Specimens each signature is measured on (the first seeds of the baseline).
SIGNATURE_SEEDS = 2
#: Seeds of the baseline replicates: the case's seed, then these offsets from it.
SEED_STRIDE = 7919


def work_dir_for(spec: CaseSpec) -> Path:
    return Path("runs") / f"diagnose-{spec.name}"


#: Baseline seeds at most: each is a run, and a hundred already take hours.
MAX_REPLICATES = 100


def replicate_seeds(spec: CaseSpec, replicates: int) -> list[int]:
    return [spec.seed + k * SEED_STRIDE for k in range(replicates)]


def baseline_variants(spec: CaseSpec, replicates: int) -> list[Variant]:
    """The baseline case at ``replicates`` seeds (checked here, for diagnose and calibrate alike)."""
    if isinstance(replicates, bool) or not 2 <= replicates <= MAX_REPLICATES:
        raise InputError("--replicates", f"{replicates} replicates",
                         f"[2, {MAX_REPLICATES}] (the noise floor needs a spread)")
    return [Variant(f"baseline-s{k + 1}", seed) for k, seed in enumerate(replicate_seeds(spec, replicates))]


def effect_variant(spec: CaseSpec, effect: str, parameter: str, value: float, seed: int | None = None) -> Variant:
    """The case with ``effect`` on and ``parameter`` at ``value`` (its other parameters at default),
    at ``seed`` (default: the case's)."""
    seed = spec.seed if seed is None else seed
    suffix = "" if seed == spec.seed else f"-seed{seed}"
    # a case name takes letters, digits, '-', '_', '.': no '+' of an exponent
    return Variant(f"{effect}-{parameter}-{value:.6g}{suffix}".replace("+", ""), seed, (effect,),
                   {effect: {parameter: value}})


def first_parameter(effect: str):
    """The parameter a diagnosis varies (an effect's first); None for an effect without one."""
    parameters = effect_library.available()[effect].parameters
    return parameters[0] if parameters else None


def candidate_variants(spec: CaseSpec, effect: str, seeds: list[int] | None = None) -> list[Variant]:
    """An effect at the design values of its first parameter (:meth:`Parameter.design_values`) on each
    of ``seeds`` (default: the case's): a signature can change shape along the parameter, and one
    specimen's signature carries that specimen's noise."""
    seeds = seeds or [spec.seed]
    return [single_variant(spec, effect, v, s) for v in _design_values(effect) for s in seeds]


def _design_values(effect: str) -> tuple[float, ...]:
    p = first_parameter(effect)
    return p.design_values() if p is not None else (0.0,)


def single_variant(spec: CaseSpec, effect: str, value: float, seed: int) -> Variant:
    """One of :func:`candidate_variants`: ``effect`` at ``value`` of its first parameter (ignored for
    an effect without one) on ``seed``."""
    p = first_parameter(effect)
    if p is None:
        return Variant(effect + ("" if seed == spec.seed else f"-seed{seed}"), seed, (effect,))
    return effect_variant(spec, effect, p.name, value, seed)


def completed_top(spec: CaseSpec, effect: str, runs: dict[str, Outcome], seeds: list[int]) -> float | None:
    """The largest design value whose runs of ``effect`` completed on every one of ``seeds`` (None: at
    none): where a pair's interaction is measured, inside the range the signatures cover."""
    for value in sorted(_design_values(effect), reverse=True):
        outcomes = [runs.get(single_variant(spec, effect, value, s).label) for s in seeds]
        if all(o is not None and o.ok for o in outcomes):
            return value
    return None


def pair_variants(spec: CaseSpec, first: str, second: str, values: tuple[float, float],
                  seeds: list[int]) -> list[Variant]:
    """Both effects, at ``values``, on each of ``seeds``: with the baseline and each effect alone on the
    same specimens, the pair's :class:`post.attribution.Interaction`."""
    parameters = {e: {first_parameter(e).name: v} for e, v in zip((first, second), values) if first_parameter(e)}
    return [Variant(f"pair-{first}-{second}" + ("" if s == spec.seed else f"-seed{s}"), s, (first, second),
                    parameters) for s in seeds]


def load_case(case_path) -> CaseSpec:
    """The model case, checked as ``srmgen run`` checks it (the deck's limits too) before any run."""
    spec = load_spec(case_path)
    resolve(spec)
    return spec


def check_candidates(spec: CaseSpec, names, field: str = "--effects") -> list[str]:
    """Candidate effect names: known, not already in the case, no repeats (``field`` names them in an error)."""
    library = effect_library.available()
    names = list(dict.fromkeys(names if names else library))
    for name in names:
        if name not in library:
            raise InputError(field, f"unknown effect {name!r}", ", ".join(sorted(library)))
        if name in spec.effects:
            raise InputError(field, f"{name} is already in the case", "effects the case does not use")
    if not names:
        raise InputError(field, "no candidate effect", "one or more effect names")
    return names


@dataclass(frozen=True)
class Evidence:
    """The measured points and every usable run's values there."""

    points: Points
    baseline: np.ndarray            # (k, n) replicate values, in the replicates' seed order
    baseline_seeds: tuple[int, ...]  # (k,) the seed of each row
    sigma: np.ndarray               # (n,) noise of one specimen
    values: dict                    # label -> (n,) values of the other runs
    dropped_points: int             # points outside the range every run covers


def check_series(table: pd.DataFrame, series: list[str] | None) -> None:
    """Every series named with ``--series`` is in the measurements."""
    unknown = sorted(set(series or ()) - set(table["series_id"]))
    if unknown:
        raise InputError("--series", f"{unknown[0]!r} is not in the measurements",
                         ", ".join(sorted(set(table["series_id"]))))


def select_series(table: pd.DataFrame, spec: CaseSpec, series: list[str] | None) -> pd.DataFrame:
    """The measured series of this case: named ones, or those whose conditions match the case's.

    Checked from the case alone, before any run is spent.
    """
    if series:
        check_series(table, series)
        return table[table["series_id"].isin(series)]
    matched, unmatched = matching.series_for_conditions(table, simulated.spec_conditions(spec))
    if not matched:
        why = "; ".join(f"{s}: {r}" for s, r in unmatched.items())
        raise InputError("measurements", f"no series matches the case's conditions ({why})",
                         "measurements of this case, or name them with --series")
    return table[table["series_id"].isin(matched)]


def gather(table: pd.DataFrame, runs: dict[str, Outcome], baseline: list[Variant], quantities=None) -> Evidence:
    """Read every complete run at the measured points (the common range of all of them)."""
    points = attribution.measured_points(table, quantities)
    if len(points) == 0:
        raise InputError("--quantities", "no measured point left", ", ".join(measurements.QUANTITIES))
    at = {label: attribution.simulated_at(points, simulated.simulation(o.run_dir).cycles)
          for label, o in runs.items() if o.ok}
    usable = np.all([np.isfinite(v) for v in at.values()], axis=0)
    if not usable.any():
        raise InputError("measurements", "no measured point lies in the cycles the runs cover",
                         "points at cycles 0..cycles of the case")
    points = points.subset(usable)
    at = {label: v[usable] for label, v in at.items()}
    base = [v for v in baseline if v.label in at]
    if len(base) < 2:
        raise RuntimeError(f"only {len(base)} baseline replicate(s) completed; the noise floor needs 2 or more: "
                           + "; ".join(f"{o.variant.label}: {o.reason}" for o in runs.values() if not o.ok))
    replicates = np.array([at[v.label] for v in base])
    sigma = attribution.specimen_noise(points, replicates)
    # a quantity that no seed moves and nobody measured with an uncertainty carries no information
    sigma = np.maximum(sigma, np.maximum(1e-6 * np.abs(points.value), 1e-12))
    labels = {v.label for v in baseline}
    others = {label: v for label, v in at.items() if label not in labels}
    return Evidence(points, replicates, tuple(v.seed for v in base), sigma, others, int((~usable).sum()))


def signatures(evidence: Evidence, designs: dict[str, list[Variant]]) -> tuple[attribution.Signature, ...]:
    """Each candidate's paired signature from its complete runs (a run whose specimen's baseline
    replicate is missing is left out)."""
    paired_row = {seed: i for i, seed in enumerate(evidence.baseline_seeds)}
    out = []
    for effect, variants in designs.items():
        p = first_parameter(effect)
        runs, paired = defaultdict(list), defaultdict(list)
        for v in variants:
            if v.label in evidence.values and v.seed in paired_row:
                theta = v.effect_parameters[effect][p.name] if p is not None else 0.0
                runs[theta].append(evidence.values[v.label])
                paired[theta].append(evidence.baseline[paired_row[v.seed]])
        if runs:
            out.append(attribution.Signature.from_runs(
                effect, p.name if p is not None else "", evidence.points,
                {t: np.array(v) for t, v in runs.items()}, {t: np.array(v) for t, v in paired.items()},
                p.neutral if p is not None else None, evidence.sigma ** 2))
    return tuple(out)


def interactions(evidence: Evidence, spec: CaseSpec, runs: dict[str, Outcome],
                 joint: dict[tuple[str, str], list[Variant]]) -> tuple[attribution.Interaction, ...]:
    """Each pair's :class:`post.attribution.Interaction` from the specimens on which its joint run,
    both effects' top runs and the baseline replicate all completed (a pair with none is left out:
    weighed as the sum of its signatures)."""
    row = {seed: i for i, seed in enumerate(evidence.baseline_seeds)}
    out = []
    for (a, b), variants in joint.items():
        at = tuple(_value_in(variants[0], e) for e in (a, b))
        sets = []
        for v in variants:
            first, second = (single_variant(spec, e, value, v.seed).label for e, value in zip((a, b), at))
            if v.label not in runs or not runs[v.label].ok or v.seed not in row:
                continue
            values = attribution.simulated_at(evidence.points, simulated.simulation(runs[v.label].run_dir).cycles)
            if first in evidence.values and second in evidence.values and np.all(np.isfinite(values)):
                sets.append((values, evidence.values[first], evidence.values[second], evidence.baseline[row[v.seed]]))
        if sets:
            out.append(attribution.Interaction.from_runs(
                (a, b), at, evidence.points, *(np.array(x) for x in zip(*sets)), evidence.sigma ** 2))
    return tuple(out)


def _value_in(variant: Variant, effect: str) -> float:
    p = first_parameter(effect)
    return variant.effect_parameters[effect][p.name] if p is not None else 0.0


@dataclass(frozen=True)
class Diagnosis:
    attribution: attribution.Attribution
    evidence: Evidence
    runs: dict
    candidates: tuple[str, ...]
    signatures: tuple[attribution.Signature, ...]
    interactions: tuple[attribution.Interaction, ...] = ()
    pairs: bool = True

    def claim_rates(self, acting: dict[str, float]) -> dict[str, float]:
        """How often a specimen showing the ``acting`` effects (one or two: effect -> parameter value)
        would get each of them named by this diagnosis' runs (:func:`post.attribution.claim_rates`):
        an effect is resolvable there, beside the other, where its rate reaches
        :data:`post.attribution.CLAIM_RATE`."""
        e = self.evidence
        return attribution.claim_rates(e.points, e.baseline, self.signatures, acting, self.interactions,
                                       self.attribution.tempering, self.pairs)

    @functools.cached_property
    def hidden_beside(self) -> tuple[str, ...]:
        """With one effect claimed: the partners (resolvable alone, their pair with it measured) that a
        specimen showing both, the claimed one at its fitted value and the partner where the pair was
        measured, would get named less often than :data:`post.attribution.CLAIM_RATE`: what this
        verdict cannot rule out."""
        found = self.attribution.missing_effects
        if len(found) != 1:
            return ()
        claimed = found[0]
        value = next(c.value for c in self.attribution.ranking if c.effect == claimed)
        resolvable = {c.effect for c in self.attribution.ranking if c.resolvable}
        partners = {e: v for i in self.interactions if claimed in i.effects
                    for e, v in zip(i.effects, i.at) if e != claimed and e in resolvable}
        return tuple(e for e, v in partners.items()
                     if self.claim_rates({claimed: value, e: v})[e] < attribution.CLAIM_RATE)

    def interaction_rows(self) -> list[dict]:
        """The measured pair interactions: effects, where measured, on how many specimens, and their
        size in noise units (whitened norm, as a signature's ``signal_to_noise``)."""
        noise = attribution.NoiseModel.from_replicates(self.evidence.points, self.evidence.baseline)
        return [{"effects": list(i.effects), "at": list(i.at), "seeds": i.seeds,
                 "size": float(np.sqrt(noise.whitened_norm2(i.mean)))} for i in self.interactions]

    def best_parameters(self, effect: str) -> dict:
        """The most likely value of the candidate's parameter, alone ({} for an effect without one)."""
        row = next(c for c in self.attribution.ranking if c.effect == effect)
        return {row.parameter: row.value} if row.parameter else {}

    @property
    def verdict(self) -> str:
        """The missing effect to add first, or ``"none"`` when no effect is probably present."""
        return self.attribution.missing_effect or "none"

    def statement(self) -> str:
        a = self.attribution
        noise = ", ".join(f"{q} {s:.3g}" for q, s in self.noise_floor().items())
        head = (f"Baseline misfit: chi2 {a.chi2:.1f} over {a.n_points} points, correlations along each curve "
                f"included (p = {a.p_value:.2g} that it is specimen noise; noise of one specimen: {noise}). "
                f"Evidence tempered by phi = {a.phi:.2g} ({a.tempering.estimation:.2g} for a covariance from "
                f"{self.evidence.baseline.shape[0]} replicates, {a.tempering.misspecification:.2g} from the "
                "replicates left out in turn as measurements of the baseline).")
        failed = [f"{label} ({o.reason})" for label, o in self.runs.items() if not o.ok and len(o.variant.effects) < 2]
        tail = f" Runs that failed and were left out: {', '.join(failed)}." if failed else ""
        measured = {frozenset(i.effects) for i in self.interactions}
        summed = sorted({"+".join(o.variant.effects) for o in self.runs.values()
                         if len(o.variant.effects) == 2 and frozenset(o.variant.effects) not in measured})
        if summed:
            tail += (f" Pairs whose joint runs failed, weighed as the sum of their signatures: {', '.join(summed)}.")
        blind = [c.effect for c in a.ranking if not c.resolvable]
        if blind:
            tail += f" Not resolvable anywhere in the range of their runs: {', '.join(blind)}."
        tail = self._measured_text() + tail
        if not a.claimed:
            none = next(m for m in a.models if not m.effects)
            top = a.ranking[0] if a.ranking else None
            lead = "" if top is None or top.confidence < 0.5 else (
                f" The most probably present, {top.effect}, has {100 * top.confidence:.0f} %, below the "
                f"{100 * attribution.CLAIM_LEVEL:.0f} % a claim needs.")
            undecided = "" if none.posterior >= 0.5 else (
                " Undecided: the baseline is not probable either, its probability is spread over "
                + ", ".join(f"{c.effect} {100 * c.confidence:.0f} %" for c in a.ranking[:3])
                + "; more measured cycles, quantities or specimens would decide.")
            return head + f" No effect is established as missing (the baseline: {100 * none.posterior:.0f} %)." \
                + lead + undecided + tail
        rows = [next(c for c in a.ranking if c.effect == e) for e in a.missing_effects]
        values = ", ".join(f"{c.effect} {self._value_text(c.effect, c.value)} ({100 * c.confidence:.0f} % present)"
                           for c in rows)
        if len(rows) == 1:
            hidden = "" if not self.hidden_beside else (
                f" Beside it the runs could not tell {', '.join(self.hidden_beside)} (a specimen showing both, this "
                "one at its value and the other where their joint runs were made, gets the other named in less "
                f"than {100 * attribution.CLAIM_RATE:.0f} % of draws), so this verdict does not rule them out.")
            return (head + f" Missing effect: {values}; alone it explains {100 * rows[0].explained_fraction:.0f} % "
                    "of the residual." + hidden + tail)
        return (head + f" Missing effects: {values} (both: {100 * a.confidence:.0f} %); add {self.verdict} first, "
                "calibrate it, and diagnose again." + tail)

    def measured_reliability(self) -> reliability.Bin | None:
        """The benchmark's bin of verdicts stated as confidently as this one (None: no table, or no
        verdict in that bin)."""
        table = _reliability_table()
        return None if table is None else table.bin_for(self.attribution.confidence)

    def _measured_json(self) -> dict | None:
        b = self.measured_reliability()
        return None if b is None else {"bin": [b.lo, b.hi], "verdicts": b.verdicts, "right": b.right,
                                       "hit_rate": b.hit_rate, "interval": list(b.interval())}

    def _measured_text(self) -> str:
        b = self.measured_reliability()
        if b is None:
            return ""
        lo, hi = b.interval()
        return (f" In the accuracy benchmark's twin cases, verdicts stated at {b.label()} were right in {b.right} of "
                f"{b.verdicts} ({100 * b.hit_rate:.0f} %, {100 * reliability.INTERVAL:.0f} % interval "
                f"{100 * lo:.0f}-{100 * hi:.0f} %; docs/diagnose.md).")

    def _value_text(self, effect: str, value: float) -> str:
        p = first_parameter(effect)
        return f"{p.name} = {value:.3g}" if p is not None else "on"

    def noise_floor(self) -> dict[str, float]:
        pts, sigma = self.evidence.points, self.evidence.sigma
        return {str(q): float(np.median(sigma[pts.quantity == q])) for q in np.unique(pts.quantity)}

    def to_json(self) -> dict:
        a = self.attribution
        return {
            "ranking": [{**c.to_json(), "parameters": self.best_parameters(c.effect)} for c in a.ranking],
            "verdict": self.verdict,
            "verdicts": list(a.missing_effects),
            "confidence": a.confidence,
            "confidence_measured": self._measured_json(),
            "statement": self.statement(),
            "models": [{"effects": list(m.effects), "parameters": list(m.parameters), "posterior": m.posterior,
                        "log_evidence": m.log_evidence} for m in a.models],
            "residual_above_noise": a.above_noise,
            "chi2": a.chi2, "n_points": a.n_points, "p_value": a.p_value,
            "phi": a.phi, "phi_estimation": a.tempering.estimation,
            "phi_misspecification": a.tempering.misspecification,
            "loo_statistics": list(a.tempering.loo_statistics),
            "noise_floor": self.noise_floor(),
            "replicates": int(self.evidence.baseline.shape[0]),
            "signature_seeds": min((s.seeds for s in self.signatures), default=0),
            "interactions": self.interaction_rows(),
            "hidden_beside": list(self.hidden_beside),
            "dropped_points": self.evidence.dropped_points,
            "candidates": list(self.candidates),
            "runs": {label: {"run_dir": str(o.run_dir), "status": o.status, "reason": o.reason}
                     for label, o in self.runs.items()},
        }


@functools.cache
def _reliability_table() -> reliability.Measured | None:
    """:data:`RELIABILITY_FILE`, read once (a statement and its JSON both quote it)."""
    return reliability.load(RELIABILITY_FILE)


def check_request(table: pd.DataFrame, spec: CaseSpec, replicates: int, signature_seeds: int,
                  quantities) -> None:
    """Everything a diagnosis can refuse, checked before a run is spent."""
    if not 3 <= replicates <= 100:
        raise InputError("--replicates", f"{replicates}", "3..100 (a noise floor and its leave-one-out check)")
    if not 1 <= signature_seeds <= replicates:
        raise InputError("--signature-seeds", f"{signature_seeds}", f"1..{replicates} (the baseline's seeds)")
    if quantities:
        bad = sorted(set(quantities) - set(measurements.QUANTITIES))
        if bad:
            raise InputError("--quantities", f"{bad[0]!r} is unknown", ", ".join(measurements.QUANTITIES))
        if table[table["quantity"].isin(quantities)].empty:
            raise InputError("--quantities", "none of them is measured", ", ".join(sorted(set(table["quantity"]))))


def diagnose(meas_csv, case_path, effects=None, replicates: int = DEFAULT_REPLICATES, work_dir=None,
             np: int = 1, workers: int | None = None, series=None, quantities=None,
             signature_seeds: int = SIGNATURE_SEEDS, pairs: bool = True, progress: str | None = "diagnose"
             ) -> Diagnosis:
    """Run the baseline replicates and the candidates, and weigh the models.

    Parameters
    ----------
    meas_csv : path
        Measurements (tidy schema, :mod:`post.measurements`).
    case_path : path
        The model case (TOML).
    effects : list of str, optional
        Candidate effects (default: every effect in the library the case lacks).
    replicates : int
        Baseline seeds (>= 3) for the noise model and its leave-one-out check.
    work_dir : path, optional
        Where the runs go and are reused from (default ``runs/diagnose-<case>``).
    np, workers : int
        MPI ranks per run, runs at a time.
    series, quantities : list of str, optional
        Restrict the measured series and quantities.
    signature_seeds : int
        Specimens each candidate's signature is measured on.
    pairs : bool
        Weigh pairs of effects acting together too.
    progress : str or None
        Prefix of a line on stderr as each run ends (runs done / to run, ETA); None: silent.
    """
    table = measurements.load(meas_csv)
    spec = load_case(case_path)
    check_request(table, spec, replicates, signature_seeds, quantities)
    default_candidates = [e for e in effect_library.available() if e not in spec.effects]
    names = check_candidates(spec, effects or default_candidates)
    table = select_series(table, spec, series)
    base = baseline_variants(spec, replicates)
    seeds = [v.seed for v in base[:signature_seeds]]
    designs = {name: candidate_variants(spec, name, seeds) for name in names}
    variants = base + [v for vs in designs.values() for v in vs]
    runs = run_all(spec, variants, work_dir or work_dir_for(spec), np=np, workers=workers, progress=progress)
    first = runs[base[0].label]
    if not first.ok:
        raise RuntimeError(f"the baseline run failed: {first.reason} ({first.run_dir})")
    evidence = gather(table, runs, base, quantities)
    found = signatures(evidence, designs)
    temper = attribution.tempering(evidence.points, evidence.baseline, found)
    # a pair's joint response is measured, not assumed the sum of its signatures: one effect can mask
    # another (contact plasticity leaves soil softening's porosity and resilient strain invisible)
    wanted = attribution.weighed_pairs(evidence.points, evidence.baseline, found, temper.phi) if pairs else ()
    tops = {e: completed_top(spec, e, runs, seeds) for pair in wanted for e in pair}
    joint = {(a, b): pair_variants(spec, a, b, (tops[a], tops[b]), seeds) for a, b in wanted
             if tops[a] is not None and tops[b] is not None}
    runs = {**runs, **run_all(spec, [v for vs in joint.values() for v in vs], work_dir or work_dir_for(spec),
                              np=np, workers=workers, progress=progress)}
    measured = interactions(evidence, spec, runs, joint)
    result = attribution.attribute(evidence.points, evidence.points.value, evidence.baseline, found, pairs=pairs,
                                   interactions=measured, temper=temper)
    return Diagnosis(result, evidence, runs, tuple(names), found, measured, pairs)
