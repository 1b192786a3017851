"""Pool the reliability tables of several accuracy-benchmark draws into the file a diagnosis quotes.

Reads the ``accuracy.json`` of each draw (``bench_diagnose_accuracy.py``, scored by
:func:`post.reliability.is_right`), pools their verdicts into one table
(:func:`post.reliability.table`), checks it on each draw left out in turn
(:func:`post.reliability.held_out`: the hit rate of the others' bin as a draw's confidence) and
writes the pooled table with its provenance (draws, cases, commit, date, the held-out check).

Usage: ``.venv/bin/python benchmarks/pool_reliability.py DRAW/accuracy.json[=LABEL] ... [--out
srmgen/data/diagnose_reliability.json]`` (``LABEL``: what the draw was, e.g. ``diagnose_smoke seed 2026``)
"""
from __future__ import annotations

import argparse
import datetime
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from post import reliability  # noqa: E402


def _commit() -> str:
    found = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True, text=True)
    return found.stdout.strip() or "unknown"


def _rows(bins) -> list[dict]:
    return [{"bin": b.label(), "verdicts": b.verdicts, "stated": round(b.stated, 3), "right": b.right,
             "hit_rate": round(b.hit_rate, 3), "interval": [round(x, 3) for x in b.interval()]} for b in bins]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("draws", nargs="+", help="accuracy.json files of bench_diagnose_accuracy.py, each =LABEL")
    parser.add_argument("--out", default=str(ROOT / "srmgen" / "data" / "diagnose_reliability.json"))
    args = parser.parse_args()
    draws, described = {}, []
    for given in args.draws:
        file, _, label = given.partition("=")
        path = Path(file)
        data = json.loads(path.read_text())
        if any("truth_resolvable" not in r for r in data["rows"]):
            sys.exit(f"{path}: rows without truth_resolvable (made before the scoring rule); diagnose its cases "
                     "again with bench_diagnose_accuracy.py --cases-from")
        name = label or str(path.parent.name)
        draws[name] = [{"confidence": r["confidence"], "right": r["right"]} for r in data["rows"]]
        described.append({"draw": name, "cases": len(data["rows"]), "right": data["summary"]["right"],
                          "resolvable": data["summary"]["resolvable"]})
    pooled = reliability.table([r for rows in draws.values() for r in rows])
    held = reliability.table(reliability.held_out(draws))
    measured = reliability.Measured(pooled, {
        "what": "verdicts of srmgen diagnose on twin cases of bench_diagnose_accuracy.py (hidden effects drawn at "
                "resolvable strengths, 2-3 % noise, random laboratory and noise seeds), binned by stated confidence",
        "draws": described, "verdicts": sum(len(v) for v in draws.values()), "commit": _commit(),
        "date": datetime.date.today().isoformat(),
        "held_out": {"what": "each draw given the hit rate the other draws measured for its bin as its confidence",
                     "bins": _rows(held)},
    })
    Path(args.out).write_text(json.dumps(measured.to_json(), indent=1) + "\n")
    print("pooled (stated confidence -> hit rate, 90 % interval):")
    for row in _rows(pooled):
        print(f"  {row['bin']:>9s}: {row['right']:3d}/{row['verdicts']:<3d} stated {100 * row['stated']:3.0f} %, right "
              f"{100 * row['hit_rate']:3.0f} % ({100 * row['interval'][0]:.0f}-{100 * row['interval'][1]:.0f} %)")
    print("held out (the others' hit rate as the confidence):")
    for row in _rows(held):
        print(f"  {row['bin']:>9s}: {row['right']:3d}/{row['verdicts']:<3d} stated {100 * row['stated']:3.0f} %, right "
              f"{100 * row['hit_rate']:3.0f} %")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
