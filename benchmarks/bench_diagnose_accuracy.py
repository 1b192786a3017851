"""Accuracy of srmgen diagnose on twin cases it has not seen: confusion matrix, null claims, calibration.

A campaign of hidden-effect twin cases drawn at random: the truth is none, one candidate effect
or two of them, each at a strength drawn in the range the diagnosis calls resolvable (from the
model's own runs, before any laboratory run is spent); every "laboratory" specimen has its own
random seed and 2-3 % measurement noise with its own noise seed. Each case is diagnosed against
the model runs, which all cases share (baseline replicates, candidates at their design values on
two specimens). Prints the confusion matrix, the accuracy, the false claims on null cases, the
confident wrong verdicts (and how many of them name only effects that act, missing another), a
reliability table (stated confidence against hit rate), the two-effect results and the cost;
writes everything to ``<work>/accuracy.json``.

Usage: ``.venv/bin/python benchmarks/bench_diagnose_accuracy.py [--case decks/diagnose_smoke.toml]
[--cases 24] [--seed 2026] [--workers 2] [--work DIR] [--effects a b ...] [--signature-seeds 2]
[--cases-from ACCURACY_JSON]``
(``--case decks/diagnose_periodic.toml``: the periodic cell, ten cycles a run)
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from post import attribution, reliability, simulated  # noqa: E402
from srmgen import diagnose, ensemble  # noqa: E402
from srmgen.spec import load_spec  # noqa: E402

CANDIDATES = ("rolling_resistance", "contact_plasticity", "rate_damping", "cohesion", "fouling_lubrication",
              "soil_softening")
KINDS = (("none", 0.2), ("single", 0.65), ("pair", 0.15))


def draw_strength(rng, span, nodes) -> float:
    """Uniform in the node coordinate (as the diagnosis' prior) within the resolvable span."""
    grid = np.asarray(nodes, float)
    lo, hi = (np.interp(v, grid, np.arange(len(grid))) for v in span)
    return float(np.interp(rng.uniform(lo, hi), np.arange(len(grid)), grid))


def draw_cases(rng, count: int, resolvable: dict, nodes: dict) -> list[dict]:
    names = sorted(resolvable)
    cases = []
    for i in range(count):
        kind = rng.choice([k for k, _ in KINDS], p=[p for _, p in KINDS])
        if kind == "pair" and len(names) < 2:
            kind = "single"
        chosen = [] if kind == "none" else list(rng.choice(names, size=1 if kind == "single" else 2, replace=False))
        cases.append({"case": i, "truth": sorted(chosen),
                      "parameters": {e: draw_strength(rng, resolvable[e], nodes[e]) for e in chosen},
                      "lab_seed": int(rng.integers(1000, 2**30)), "noise": float(rng.uniform(0.02, 0.03)),
                      "noise_seed": int(rng.integers(1, 2**30))})
    return cases


def resolvable_truth(case: dict, resolvable: dict, model: diagnose.Diagnosis) -> tuple[list[str], dict]:
    """The case's acting effects at a strength the resolvability check calls resolvable and, with two
    acting, resolvable beside the other too, with each one's claim rate there (:meth:`Diagnosis.claim_rates`,
    from the model's runs alone): one may mask the other, and a masked effect is resolvable no more
    than a weak one."""
    alone = sorted(e for e, v in case["parameters"].items()
                   if e in resolvable and resolvable[e][0] * (1 - 1e-9) <= v <= resolvable[e][1] * (1 + 1e-9))
    known = {s.effect for s in model.signatures}
    if not alone or len(case["parameters"]) < 2 or not set(case["parameters"]) <= known:
        return alone, {}
    rates = model.claim_rates(case["parameters"])
    return sorted(e for e in alone if rates[e] >= attribution.CLAIM_RATE), rates


def lab_variant(case: dict) -> ensemble.Variant:
    params = {e: {diagnose.first_parameter(e).name: v} for e, v in case["parameters"].items()}
    return ensemble.Variant(f"lab{case['case']:02d}", case["lab_seed"], tuple(case["truth"]), params)


def reliability_rows(rows: list[dict]) -> list[dict]:
    """The benchmark's reliability table (:func:`post.reliability.table`) as JSON rows."""
    return [{"bin": f"{b.lo:.2f}-{b.hi:.2f}", "verdicts": b.verdicts, "stated": b.stated, "hit_rate": b.hit_rate}
            for b in reliability.table(rows)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--case", default=str(ROOT / "decks" / "diagnose_smoke.toml"))
    parser.add_argument("--cases", type=int, default=24)
    parser.add_argument("--seed", type=int, default=2026)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--work", default=str(ROOT / "scratch" / "diagnose_accuracy"))
    parser.add_argument("--effects", nargs="+", default=list(CANDIDATES))
    parser.add_argument("--signature-seeds", type=int, default=diagnose.SIGNATURE_SEEDS,
                        help="specimens each candidate's signature is measured on (diagnose --signature-seeds)")
    parser.add_argument("--cases-from", default=None, metavar="ACCURACY_JSON",
                        help="diagnose the cases of an earlier run (its accuracy.json) instead of drawing new ones: "
                             "two versions of the diagnosis side by side on the same specimens")
    args = parser.parse_args()
    started = time.monotonic()
    case_path, work = Path(args.case), Path(args.work)
    spec = load_spec(case_path)
    rng = np.random.default_rng(args.seed)

    # 1. the model's runs (shared by every case) and, from them and one null specimen, the resolvable ranges
    null = {"case": -1, "truth": [], "parameters": {}, "lab_seed": int(rng.integers(1000, 2**30)), "noise": 0.025,
            "noise_seed": int(rng.integers(1, 2**30))}
    keys = ("case", "truth", "parameters", "lab_seed", "noise", "noise_seed")
    earlier = ([{k: row[k] for k in keys} for row in json.loads(Path(args.cases_from).read_text())["rows"]]
               if args.cases_from else None)
    if earlier:
        null = next(c for c in earlier if c["case"] == -1)
    base = diagnose.baseline_variants(spec, diagnose.DEFAULT_REPLICATES)
    seeds = [v.seed for v in base[:args.signature_seeds]]
    model = base + [v for e in args.effects for v in diagnose.candidate_variants(spec, e, seeds)]
    runs = ensemble.run_all(spec, model + [lab_variant(null)], work, np=1, workers=args.workers)
    model_minutes = (time.monotonic() - started) / 60
    measured = {}

    def measurements(case: dict) -> Path:
        path = work / f"measured-{case['case']:02d}.csv"
        if case["case"] not in measured:
            label = lab_variant(case).label
            simulated.synthetic_measurements(runs[label].run_dir, label, case["noise"],
                                           case["noise_seed"]).to_csv(path, index=False)
            measured[case["case"]] = path
        return path

    first = diagnose.diagnose(measurements(null), case_path, effects=args.effects, work_dir=work,
                              workers=args.workers, signature_seeds=args.signature_seeds)
    resolvable = {c.effect: c.resolvable_range for c in first.attribution.ranking if c.resolvable}
    nodes = {s.effect: s.nodes for s in first.signatures}
    print(f"model: {len(model)} runs ({sum(runs[v.label].ok for v in model)} complete) in {model_minutes:.1f} min; "
          f"tempering phi {first.attribution.phi:.2f}", flush=True)
    for c in first.attribution.ranking:
        span = "not resolvable" if c.resolvable_range is None else f"{c.resolvable_range[0]:.3g}..{c.resolvable_range[1]:.3g}"
        print(f"  {c.effect:22s} {c.parameter} resolvable {span}  (S/N {c.signal_to_noise:.1f})")

    # 2. the cases, their laboratory runs, their diagnoses
    cases = [null] + ([c for c in earlier if c["case"] != -1] if earlier else
                      draw_cases(rng, args.cases - 1, resolvable, nodes))
    labs = ensemble.run_all(spec, [lab_variant(c) for c in cases[1:]], work, np=1, workers=args.workers)
    runs.update(labs)
    rows = []
    for case in cases:
        lab = runs[lab_variant(case).label]
        if not lab.ok:
            print(f"case {case['case']}: laboratory run failed ({lab.reason}); left out", flush=True)
            continue
        result = first if case is null else diagnose.diagnose(measurements(case), case_path, effects=args.effects,
                                                               work_dir=work, workers=args.workers,
                                                               signature_seeds=args.signature_seeds)
        found = sorted(result.attribution.missing_effects)
        acting, beside = resolvable_truth(case, resolvable, first)
        row = {**case, "verdicts": found, "verdict": result.verdict, "confidence": result.attribution.confidence,
               "truth_resolvable": acting, "claim_rates_beside": beside,
               "right": reliability.is_right(found, case["truth"], acting),
               "phi": result.attribution.phi,
               "fitted": {c.effect: c.value for c in result.attribution.ranking if c.effect in found}}
        rows.append(row)
        print(f"case {case['case']:2d}: truth {'+'.join(case['truth']) or 'none':40s} "
              f"{json.dumps({k: round(v, 4) for k, v in case['parameters'].items()})}  verdict "
              f"{'+'.join(found) or 'none':40s} confidence {100 * row['confidence']:3.0f} %  "
              f"{'right' if row['right'] else 'WRONG'}", flush=True)

    # 3. the tables
    label = lambda names: "+".join(names) or "none"  # noqa: E731
    confusion = Counter((label(r["truth"]), label(r["verdicts"])) for r in rows)
    nulls = [r for r in rows if not r["truth"]]
    pairs = [r for r in rows if len(r["truth"]) == 2]
    summary = {
        "cases": len(rows), "right": sum(r["right"] for r in rows),
        "accuracy": float(np.mean([r["right"] for r in rows])) if rows else None,
        "null_cases": len(nulls), "null_claims": sum(bool(r["verdicts"]) for r in nulls),
        "confident_wrong": sum((not r["right"]) and r["confidence"] >= 0.9 for r in rows),
        # of those: a claim that is false (an effect named that is absent, or none while one acts) and
        # one that is true as far as it goes (every effect named acts, another one too: the loop's next
        # round is there to find it)
        "confident_incomplete": sum((not r["right"]) and r["confidence"] >= 0.9 and bool(r["verdicts"])
                                    and set(r["verdicts"]) < set(r["truth"]) for r in rows),
        "pairs": len(pairs), "pairs_both_found": sum(r["right"] for r in pairs),
        "pairs_one_found": sum(bool(set(r["verdicts"]) & set(r["truth"])) and not r["right"] for r in pairs),
        "reliability": reliability_rows(rows),
        "runs": len(model) + len(cases), "minutes": (time.monotonic() - started) / 60,
        "confusion": [{"truth": t, "verdict": v, "count": n} for (t, v), n in sorted(confusion.items())],
        "resolvable": {e: list(r) for e, r in resolvable.items()},
    }
    print("\nconfusion (truth -> verdict):")
    for item in summary["confusion"]:
        print(f"  {item['truth']:45s} -> {item['verdict']:45s} {item['count']}")
    print(f"\naccuracy {summary['right']}/{summary['cases']} = {100 * summary['accuracy']:.0f} %; null claims "
          f"{summary['null_claims']}/{summary['null_cases']}; wrong with confidence >= 0.9: {summary['confident_wrong']} "
          f"({summary['confident_incomplete']} of them every named effect present, another missed); "
          f"two effects: both found {summary['pairs_both_found']}/{summary['pairs']}, one {summary['pairs_one_found']}")
    print("reliability (stated confidence vs hit rate):")
    for b in summary["reliability"]:
        print(f"  {b['bin']}: {b['verdicts']:3d} verdicts, stated {100 * b['stated']:3.0f} %, right {100 * b['hit_rate']:3.0f} %")
    print(f"cost: {summary['runs']} runs, {summary['minutes']:.0f} min ({args.workers} at a time, 1 rank each)")
    (work / "accuracy.json").write_text(json.dumps({"summary": summary, "rows": rows}, indent=2, default=str))


if __name__ == "__main__":
    main()
