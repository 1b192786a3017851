"""Wall time of srmgen diagnose at smoke scale, and how it grows with the candidates.

Twin set-up: "measurements" from one run of decks/diagnose_smoke.toml with
rolling resistance (mu_r = 0.06, another seed, 2 % noise). Then, each in a
fresh work folder (nothing cached), diagnose with the first 1, 3 and 6 of:
rolling_resistance, contact_plasticity, cohesion, rate_damping, real_shape
and the external example effect stiffer_stones (docs/examples/effects, on
SRMGEN_EFFECT_PATH). A diagnosis runs 3 baseline seeds plus 3 parameter
values per candidate, one rank each, ``--workers`` at a time.

Usage: ``.venv/bin/python benchmarks/bench_diagnose.py [--counts 1 3 6] [--workers 2] [--out DIR]``
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
os.environ["SRMGEN_EFFECT_PATH"] = str(ROOT / "docs" / "examples" / "effects")

from post import simulated  # noqa: E402
from srmgen import diagnose, ensemble  # noqa: E402
from srmgen.spec import load_spec  # noqa: E402

CASE = ROOT / "decks" / "diagnose_smoke.toml"
CANDIDATES = ("rolling_resistance", "contact_plasticity", "cohesion", "rate_damping", "real_shape",
              "stiffer_stones")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--counts", type=int, nargs="+", default=[1, 3, 6])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", default=None, help="work folder (default: a temporary one)")
    args = parser.parse_args()
    out = Path(args.out or tempfile.mkdtemp(prefix="bench_diagnose_"))
    spec = load_spec(CASE)
    lab = ensemble.Variant("lab", 101, ("rolling_resistance",), {"rolling_resistance": {"coefficient": 0.06}})
    t0 = time.monotonic()
    run = ensemble.run_all(spec, [lab], out / "lab", np=1, workers=1)["lab"]
    lab_s = time.monotonic() - t0
    measured = out / "measured.csv"
    simulated.synthetic_measurements(run.run_dir, "lab", 0.02, 101).to_csv(measured, index=False)
    print(f"one run of {CASE.name} on 1 rank: {lab_s:.1f} s")
    rows = []
    for n in args.counts:
        names = list(CANDIDATES[:n])
        t0 = time.monotonic()
        result = diagnose.diagnose(measured, CASE, effects=names, work_dir=out / f"n{n}", workers=args.workers)
        wall = time.monotonic() - t0
        runs = len(result.runs)
        failed = [label for label, o in result.runs.items() if not o.ok]
        rows.append({"candidates": n, "runs": runs, "wall_s": wall, "per_run_s": wall / runs,
                     "verdict": result.verdict, "failed": failed})
        print(f"{n} candidate(s) ({', '.join(names)}): {runs} runs, {wall:.0f} s wall, "
              f"{wall / runs:.1f} s per run with {args.workers} at a time; verdict {result.verdict}"
              + (f"; failed: {', '.join(failed)}" if failed else ""))
    (out / "bench_diagnose.json").write_text(json.dumps(rows, indent=2))
    if len(rows) > 1:
        a, b = rows[0], rows[-1]
        slope = (b["wall_s"] - a["wall_s"]) / (b["candidates"] - a["candidates"])
        print(f"each further candidate adds {slope:.0f} s (3 runs); fixed part "
              f"{a['wall_s'] - slope * a['candidates']:.0f} s (baseline seeds)")


if __name__ == "__main__":
    main()
