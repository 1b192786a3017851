"""Many runs at once: does a 1-rank run slow down when another runs beside it?

Diagnosis and campaigns run many short 1-rank runs, two at a time on the
2-core machine. This times the loading of the diagnosis-scale case
(``--case``, default decks/diagnose_periodic.toml, ``--cycles`` cycles) alone
and as one of two identical runs started together, ``--repeats`` times,
interleaved (alone, pair, alone, pair, ...). The figure per run is LIGGGHTS'
loop time of the loading per cycle (bench_density.loading_s_per_cycle: the
preparation left out); the slowdown is the pair's mean over the lone runs'
mean. The issue's target: each of the two loses at most 10 %.

    .venv/bin/python benchmarks/bench_concurrency.py [--out DIR] [--repeats 3] [--cycles 10] [--json FILE]
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import sys
import tomllib
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import tomli_w

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_density import loading_s_per_cycle  # noqa: E402
from srmgen.run import run_in_child  # noqa: E402


def case_file(out: Path, case: Path, cycles: int) -> Path:
    data = tomllib.loads(case.read_text())
    data["material"]["gradation"] = str(case.parent / data["material"]["gradation"])
    data["cycles"] = cycles
    path = out / "case.toml"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(tomli_w.dumps(data))
    return path


def timed(case: Path, folders: list[Path]) -> list[float]:
    """Run ``case`` into every folder at once (1 rank each); loading seconds per cycle of each."""
    for folder in folders:
        shutil.rmtree(folder, ignore_errors=True)
    with ThreadPoolExecutor(max_workers=len(folders)) as pool:
        errors = list(pool.map(lambda folder: run_in_child(case, folder, 1), folders))
    if any(errors):
        raise RuntimeError(f"runs failed: {errors}")
    return [loading_s_per_cycle(folder) for folder in folders]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="scratch/bench_concurrency")
    ap.add_argument("--case", type=Path, default=ROOT / "decks" / "diagnose_periodic.toml")
    ap.add_argument("--cycles", type=int, default=10)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    out = Path(args.out).resolve()
    case = case_file(out, args.case.resolve(), args.cycles)
    alone, pairs = [], []
    load = [os.getloadavg()]
    for k in range(args.repeats):
        alone += timed(case, [out / f"alone_{k}"])
        pairs += timed(case, [out / f"pair_{k}_a", out / f"pair_{k}_b"])
        load.append(os.getloadavg())
    slowdown = statistics.fmean(pairs) / statistics.fmean(alone)
    print(f"{args.case.name}, {args.cycles} cycles, 1 rank, {os.cpu_count()} cores: loading s per cycle")
    print(f"  alone:        {statistics.fmean(alone):.3f} (runs {', '.join(f'{t:.3f}' for t in alone)})")
    print(f"  two at once:  {statistics.fmean(pairs):.3f} (runs {', '.join(f'{t:.3f}' for t in pairs)})")
    print(f"  each of two runs side by side takes {slowdown:.2f}x the time of one alone "
          f"({100 * (slowdown - 1):+.0f} %; target <= +10 %)")
    print(f"  load average at the start of each repeat and at the end: {load}")
    if args.json:
        Path(args.json).write_text(json.dumps({"alone_s_per_cycle": alone, "pair_s_per_cycle": pairs,
                                               "slowdown": slowdown, "loadavg": load}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
