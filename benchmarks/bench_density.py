"""Density scaling ([resolution] density_scale): the scaled and unscaled response side by side, with seed spread.

For each loading frequency (``--frequencies``, default 10 and 2 Hz) the
diagnosis-scale specimen (decks/diagnose_smoke.toml, in ``--cell``, default
periodic) is run per seed unscaled and at the largest scale srmgen allows there
(:func:`srmgen.densityscale.largest_scale`, floored to two decimals: about 1.2
at 10 Hz, 29 at 2 Hz), each a full run (preparation and ``--cycles`` cycles) on
one rank, ``--workers`` at a time. Printed: the steps per cycle of both decks
(their ratio is the saving: the cost of a step does not depend on the mass),
each run's wall time and LIGGGHTS' loop time of its loading per cycle, and the plastic, resilient and volumetric strain and the
porosity at the last cycle, mean and spread over the seeds, with the scaled
minus unscaled difference in units of the larger seed spread.

    .venv/bin/python benchmarks/bench_density.py [--out DIR] [--seeds 1 2 3] [--cycles 20]
        [--frequencies 10 2] [--cell periodic] [--workers 2] [--json FILE]

Run folders are kept under ``--out`` and reused when finished.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import re
import shutil
import sys
import tomllib
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_cycles import CASE, RESPONSE_KEYS, compare, print_compare, write_case  # noqa: E402
from post.rundir import write_metrics  # noqa: E402
from srmgen import deckplan, runfolder  # noqa: E402
from srmgen.resolve import resolve  # noqa: E402
from srmgen.run import run_in_child  # noqa: E402
from srmgen.spec import load_spec  # noqa: E402


def case_data(cell: str, seed: int, cycles: int, frequency_hz: float, scale: float | None) -> dict:
    """decks/diagnose_smoke.toml with another seed, cycle count, cell, frequency and density scale."""
    data = tomllib.loads(CASE.read_text())
    data.update(seed=seed, cycles=cycles)
    data["specimen"] = dict(data["specimen"], cell=cell)
    data["loading"] = dict(data["loading"], frequency_hz=frequency_hz)
    if scale is not None:
        data["resolution"] = dict(data["resolution"], density_scale=scale)
    return data


def largest_allowed(out: Path, cell: str, cycles: int, frequency_hz: float) -> float:
    """The largest density scale srmgen accepts for the case at ``frequency_hz``, floored to 0.01."""
    probe = write_case(out / "cases" / f"probe_{frequency_hz:g}hz.toml", case_data(cell, 1, cycles, frequency_hz, 1.0))
    return math.floor(resolve(load_spec(probe)).inertia.largest_scale * 100) / 100


def steps_per_cycle(case_file: Path) -> int:
    return deckplan.plan(resolve(load_spec(case_file)).inputs).steps_per_cycle


LOOP_RE = re.compile(r"^Loop time of (\S+)", re.MULTILINE)


def loading_s_per_cycle(folder: Path) -> float:
    """LIGGGHTS' loop time of the loading (every run after the 'SRMGEN prepared' line), per cycle, s."""
    text = (folder / runfolder.LOG_FILE).read_text(errors="replace")
    loading = text[text.find("SRMGEN prepared"):]
    cycles = len(re.findall(r"^SRMGEN cycle ", loading, re.MULTILINE))
    return sum(float(t) for t in LOOP_RE.findall(loading)) / max(cycles, 1)


def run_all(jobs: list[tuple[str, Path, Path]], workers: int) -> dict:
    def one(job):
        _, case_file, folder = job
        if runfolder.status(folder).get("status") not in ("complete", "failed") if folder.is_dir() else True:
            shutil.rmtree(folder, ignore_errors=True)
            run_in_child(case_file, folder, 1)

    with ThreadPoolExecutor(max_workers=workers) as pool:
        list(pool.map(one, jobs))
    found = {}
    for name, _, folder in jobs:
        if runfolder.status(folder).get("status") not in ("complete", "failed"):
            found[name] = {"error": "did not finish"}
            continue
        if not (folder / "metrics.json").is_file():
            write_metrics(folder)
        last = json.loads((folder / "metrics.json").read_text())["cycles"][-1]
        summary = json.loads((folder / "summary.json").read_text())
        found[name] = {"status": summary["status"], "failure": summary.get("failure", ""), "cycle": last["cycle"],
                       "wall_time_s": summary.get("wall_time_s"), "loading_s_per_cycle": loading_s_per_cycle(folder),
                       **{k: last.get(k) for k in RESPONSE_KEYS}}
    return found


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="scratch/bench_density")
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--cycles", type=int, default=20)
    ap.add_argument("--frequencies", type=float, nargs="+", default=[10.0, 2.0])
    ap.add_argument("--cell", default="periodic", choices=("cylinder", "periodic"))
    ap.add_argument("--workers", type=int, default=2, help="runs at once (1 rank each)")
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    out = Path(args.out).resolve()
    report = {"loadavg_before": os.getloadavg(), "cell": args.cell, "frequencies": {}}
    for frequency in args.frequencies:
        scale = largest_allowed(out, args.cell, args.cycles, frequency)
        jobs, groups = [], {"unscaled": [], "scaled": []}
        for seed in args.seeds:
            for label, k in (("unscaled", None), ("scaled", scale)):
                name = f"{args.cell[:3]}_{frequency:g}hz_s{seed}_{label}"
                case_file = write_case(out / "cases" / f"{name}.toml",
                                       case_data(args.cell, seed, args.cycles, frequency, k))
                jobs.append((name, case_file, out / "runs" / name))
                groups[label].append(name)
        steps = {label: steps_per_cycle(jobs[i][1]) for i, label in enumerate(("unscaled", "scaled"))}
        runs = run_all(jobs, args.workers)
        table = compare(runs, groups["unscaled"], groups["scaled"])
        report["frequencies"][f"{frequency:g}"] = {"density_scale": scale, "steps_per_cycle": steps, "runs": runs,
                                                   "response": table}
        print(f"\n{frequency:g} Hz, {args.cell} cell, density_scale {scale:g}: steps per cycle "
              f"{steps['unscaled']} -> {steps['scaled']} ({steps['unscaled'] / steps['scaled']:.2f}x fewer)")
        for name, r in sorted(runs.items()):
            print(f"  {name}: {r.get('status')} {r.get('failure') or ''} cycle {r.get('cycle')} "
                  f"wall {r.get('wall_time_s') or float('nan'):.0f} s, loading {r.get('loading_s_per_cycle', float('nan')):.2f}"
                  " s per cycle")
        print_compare(f"  {args.cycles}-cycle response, seeds {args.seeds} (b - a)", "unscaled (a)",
                      f"scaled {scale:g} (b)", table)
    report["loadavg_after"] = os.getloadavg()
    print(f"\nload average before {report['loadavg_before']}, after {report['loadavg_after']}")
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=2, default=str) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
