"""Is the accumulation band honest? Fit on the first 10 % of long runs, predict the rest.

For each seed replicate of a long run of the diagnosis-scale specimen
(decks/diagnose_smoke.toml with more cycles and other seeds), the per-cycle
plastic axial and volumetric strain are read as ``srmgen compare`` reads
them (:func:`post.simulated.simulation`). Each law of
:mod:`post.accumulation` is fitted to cycles ``--fit-from`` .. 10 % of the
cycles and predicts the later cycles with its 90 % band, three ways:

* ``pooled``: fitted to every seed's first 10 % (seed spread in the band),
  judged on every seed's later cycles;
* ``new seed``: fitted to all seeds but one, judged on the one left out
  (what ``compare --extrapolate`` does with a laboratory test: a specimen
  none of the runs is);
* ``one run``: each seed fitted alone (no seed spread), judged on its own
  later cycles.

Coverage = fraction of the later (seed, cycle) values inside the band;
last-cycle error = |law - truth| at the last cycle (strain, and relative
to the truth's magnitude, and in band half-widths), mean over seeds, and
in how many seeds the last cycle's truth lies inside the band.

Usage::

    .venv/bin/python benchmarks/bench_accumulation.py RUN_DIR RUN_DIR RUN_DIR ... [--json OUT]
    .venv/bin/python benchmarks/bench_accumulation.py --generate --seeds 11 12 13 --cycles 200 \\
        --work /work/scratch-accum          # srmgen run, 1 rank each, 2 at a time, then the table
    .venv/bin/python benchmarks/bench_accumulation.py --generate --case decks/diagnose_periodic.toml \\
        --seeds 11 12 13 14 --cycles 500 --work /work/scratch-accum500   # the long-horizon cell
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import tomllib
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import tomli_w

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from post import accumulation, simulated  # noqa: E402
from srmgen import runfolder  # noqa: E402
from srmgen.run import run_in_child  # noqa: E402

CASE = ROOT / "decks" / "diagnose_smoke.toml"
QUANTITIES = ("plastic_axial_strain", "volumetric_strain")
FIT_FRACTION = 0.10
SCHEMES = ("pooled", "new seed", "one run")


def generate(work: Path, seeds, cycles: int, workers: int = 2, case_file: Path = CASE) -> list[Path]:
    """Long runs of the diagnosis-scale case (``case_file``), one per seed (kept when already complete)."""
    case_file = case_file.resolve()
    base = tomllib.loads(case_file.read_text())
    base["material"]["gradation"] = str(case_file.parent / base["material"]["gradation"])
    cases, folders = work / "cases", work / "runs"
    cases.mkdir(parents=True, exist_ok=True)
    jobs = []
    for seed in seeds:
        case = cases / f"accum_s{seed}.toml"
        case.write_text(tomli_w.dumps(dict(base, seed=seed, cycles=cycles, name=f"accum_s{seed}")))
        folder = folders / f"accum_s{seed}"
        if not (folder.is_dir() and runfolder.status(folder).get("status") == "complete"):
            jobs.append((case, folder))
    with ThreadPoolExecutor(max_workers=workers) as pool:
        errors = list(pool.map(lambda job: run_in_child(job[0], job[1], 1), jobs))
    for (case, _), error in zip(jobs, errors):
        if error:
            print(f"{case.name}: {error}", file=sys.stderr)
    return [folders / f"accum_s{seed}" for seed in seeds]


def series(run_dirs, quantity: str) -> list[tuple[np.ndarray, np.ndarray]]:
    """(cycles, values) of ``quantity`` per run, N >= 1."""
    out = []
    for run_dir in run_dirs:
        table = simulated.simulation(run_dir).cycles[["cycle", quantity]].dropna()
        table = table[table["cycle"] >= 1]
        out.append((table["cycle"].to_numpy(), table[quantity].to_numpy()))
    return out


def split(run, fit_to: float):
    n, v = run
    return (n[n <= fit_to], v[n <= fit_to]), (n[n > fit_to], v[n > fit_to])


def judge(fitted, later) -> dict:
    """Coverage of the later cycles and the error at the last one."""
    n, truth = later
    band = fitted.predict(n)
    half = 0.5 * (band.upper[-1] - band.lower[-1])
    error = abs(band.value[-1] - truth[-1])
    return {"inside": band.inside(truth), "last_abs": error, "last_rel": error / max(abs(truth[-1]), 1e-12),
            "last_halfwidths": error / half, "last_inside": bool(band.inside(truth)[-1])}


def evaluate(runs, law: str, first_cycle: float) -> dict:
    """Coverage and last-cycle error of one law under the three schemes."""
    last = min(float(n.max()) for n, _ in runs)
    fit_to = math.ceil(FIT_FRACTION * last)
    parts = [split(run, fit_to) for run in runs]
    early, later = [p[0] for p in parts], [p[1] for p in parts]
    found = {"pooled": [], "new seed": [], "one run": []}
    # "auto" as it would choose with every law offered: the benchmark is what decides the offer
    every = {name: True for name in accumulation.LAWS}

    def fitted(subset):
        return accumulation.fit(subset, law, first_cycle, offered=every)

    pooled = fitted(early)
    for k in range(len(runs)):
        found["pooled"].append(judge(pooled, later[k]))
        found["new seed"].append(judge(fitted([e for j, e in enumerate(early) if j != k]), later[k]))
        found["one run"].append(judge(fitted([early[k]]), later[k]))
    out = {"fit_to": fit_to, "last": last, "law_chosen": pooled.law, "runs": len(runs)}
    for scheme, rows in found.items():
        out[scheme] = {"coverage": float(np.mean(np.concatenate([r["inside"] for r in rows]))),
                       "last_abs_error": float(np.mean([r["last_abs"] for r in rows])),
                       "last_rel_error": float(np.mean([r["last_rel"] for r in rows])),
                       "last_halfwidths": float(np.mean([r["last_halfwidths"] for r in rows])),
                       "last_inside": int(sum(r["last_inside"] for r in rows))}
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dirs", nargs="*", type=Path)
    parser.add_argument("--generate", action="store_true", help="make the runs first (srmgen run)")
    parser.add_argument("--seeds", type=int, nargs="+", default=[11, 12, 13])
    parser.add_argument("--cycles", type=int, default=200)
    parser.add_argument("--work", type=Path, default=Path("/work/scratch-accum"))
    parser.add_argument("--case", type=Path, default=CASE, help="the case to run long (with --generate)")
    parser.add_argument("--fit-from", type=float, default=accumulation.DEFAULT_FIRST_CYCLE)
    parser.add_argument("--json", type=Path, default=None, help="write the figures here too")
    args = parser.parse_args()
    run_dirs = generate(args.work, args.seeds, args.cycles, case_file=args.case) if args.generate else args.run_dirs
    run_dirs = [d for d in run_dirs
                if (d / runfolder.STATUS_FILE).is_file() and runfolder.status(d).get("status") == "complete"]
    if len(run_dirs) < 3:
        sys.exit(f"need >= 3 complete runs, have {len(run_dirs)}")
    print(f"{len(run_dirs)} runs: " + ", ".join(d.name for d in run_dirs))
    figures = {}
    for quantity in QUANTITIES:
        runs = series(run_dirs, quantity)
        figures[quantity] = {law: evaluate(runs, law, args.fit_from) for law in (*accumulation.LAWS, "auto")}
    print_table(figures, args.fit_from)
    print_verdict(figures)
    if args.json:
        args.json.write_text(json.dumps(figures, indent=2))


def print_table(figures: dict, first_cycle: float) -> None:
    for quantity, laws in figures.items():
        any_law = next(iter(laws.values()))
        print(f"\n{quantity}: fitted on cycles {first_cycle:g}..{any_law['fit_to']}, predicted "
              f"{any_law['fit_to'] + 1}..{any_law['last']:g}; 90 % band")
        print(f"{'law':<18} {'scheme':<9} {'coverage':>8} {'last |err| %':>12} {'last rel err':>12} "
              f"{'last / half-band':>16} {'last inside':>11}")
        for law, result in laws.items():
            # auto chooses per fit; the name shows its choice for the pooled fit
            name = law if law != "auto" else f"auto({result['law_chosen']})"
            for scheme in SCHEMES:
                r = result[scheme]
                print(f"{name:<18} {scheme:<9} {r['coverage']:>8.2f} {100 * r['last_abs_error']:>12.4f} "
                      f"{100 * r['last_rel_error']:>11.0f}% {r['last_halfwidths']:>16.2f} "
                      f"{r['last_inside']:>8d}/{result['runs']}")


def print_verdict(figures: dict) -> None:
    """Which laws ``auto`` may offer: coverage >= ADEQUATE_COVERAGE in every scheme and quantity."""
    print(f"\nadequate band (coverage >= {accumulation.ADEQUATE_COVERAGE:g} in every scheme and quantity):")
    for law in accumulation.LAWS:
        worst = min(figures[q][law][scheme]["coverage"] for q in figures for scheme in SCHEMES)
        pooled = min(figures[q][law][scheme]["coverage"] for q in figures for scheme in ("pooled", "new seed"))
        print(f"  {law:<12} worst {worst:.2f} (seeds only: {pooled:.2f}): "
              f"{'offered' if worst >= accumulation.ADEQUATE_COVERAGE else 'not offered'}")


if __name__ == "__main__":
    main()
