"""The scheduled platen and the learning panels of a wide-range cyclic load against the constant gains
of the code before them (srmgen.deckplan.AxialSchedule, docs/ballast.md), side by side.

The case (default: decks/smoke.toml with rolling resistance 0.4 at sigma3 10 kPa, sigma1 10-60 kPa at
20 Hz, 10 cycles, seed 1) is generated twice: by this checkout and by srmgen at ``--before REV``
(bench_cycles.generate_at; default the commit before the schedule). Both prepare the same specimen (the
preparation differs only in the numbers the stiffness probe prints) and run in full on one rank, the
two interleaved ``--repeats`` times (the fastest loading reported: other load on a shared machine
only adds time). Per deck: the loading's seconds per cycle (LIGGGHTS' loop times after the
preparation line), the axial amplitude error and sigma3 error over the loading (srmgen.assess), the
first harmonic of the mean lateral stress in the last cycle, the share of the loading the platen
spent at the constant servo's speed limit, and the run's verdict.

    .venv/bin/python benchmarks/bench_gain_schedule.py [--out DIR] [--before REV] [--repeats 1]
        [--sigma3-kpa 10] [--sigma1-kpa 60] [--frequency-hz 20] [--cycles 10] [--seed 1] [--json FILE]
"""
from __future__ import annotations

import argparse
import json
import shutil
import sys
import tomllib
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_cycles import LOOP_RE, generate_at, write_case  # noqa: E402
from srmgen import assess, runfolder  # noqa: E402
from srmgen.generate import generate  # noqa: E402
from srmgen.run import run  # noqa: E402

BEFORE = "75b45c1"      # main before the gain schedule


def case_data(args) -> dict:
    data = tomllib.loads((ROOT / "decks" / "smoke.toml").read_text())
    data.update(name="gain_schedule", seed=args.seed, cycles=args.cycles, effects=["rolling_resistance"],
                effect_parameters={"rolling_resistance": {"coefficient": 0.4}})
    data["loading"] = {"frequency_hz": args.frequency_hz, "sigma3_kpa": args.sigma3_kpa,
                       "sigma1_kpa": args.sigma1_kpa}
    return data


def loading_s_per_cycle(folder: Path, cycles: int) -> float:
    """LIGGGHTS' loop time after the preparation line, per cycle (s)."""
    text = (folder / "log.liggghts").read_text(errors="replace")
    loading = text[text.index("SRMGEN prepared"):]
    return sum(float(m.group(1)) for m in LOOP_RE.finditer(loading)) / cycles


def lateral_harmonic(history, sigma3_pa: float) -> float:
    """|first harmonic| of sig_lateral / sigma3 - 1 over the last cycle."""
    last = history[history["cycle"] == history["cycle"].max()]
    e = last["sig_lateral_pa"].to_numpy() / sigma3_pa - 1.0
    phase = 2 * np.pi * np.arange(len(e)) / len(e)
    return float(np.hypot(2 * np.mean(e * np.cos(phase)), 2 * np.mean(e * np.sin(phase))))


def measure(folder: Path, args, constant_vel_max: float) -> dict:
    summary = runfolder.read_json(folder / "summary.json")
    history = runfolder.read_history(folder / runfolder.HISTORY_FILE)
    cycles = range(1, int(history["cycle"].max()) + 1)
    return {"status": summary["status"], "failure": summary.get("failure"),
            "loading_s_per_cycle": loading_s_per_cycle(folder, args.cycles),
            "axial_amplitude_error_max": summary["axial_amplitude_error_max"],
            "sigma3_error_max": summary["sigma3_error_max"],
            "lateral_harmonic_last_cycle": lateral_harmonic(history, args.sigma3_kpa * 1e3),
            "platen_at_constant_speed_limit": assess.platen_at_speed_limit(history, cycles, constant_vel_max)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "out" / "gain_schedule")
    ap.add_argument("--before", default=BEFORE)
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--sigma3-kpa", type=float, default=10.0)
    ap.add_argument("--sigma1-kpa", type=float, default=60.0)
    ap.add_argument("--frequency-hz", type=float, default=20.0)
    ap.add_argument("--cycles", type=int, default=10)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)
    case_file = write_case(args.out / "case.toml", case_data(args))
    results: dict[str, list[dict]] = {"scheduled": [], "constant": []}
    for repeat in range(args.repeats):
        folders = {"scheduled": args.out / f"scheduled_{repeat}", "constant": args.out / f"constant_{repeat}"}
        for name, folder in folders.items():
            if not (folder / "summary.json").is_file():
                if name == "scheduled":
                    shutil.rmtree(folder, ignore_errors=True)
                    generate(case_file, out=folder)
                else:
                    generate_at(args.before, case_file, folder, args.out)
                run(folder, np=1, show_progress=False)
        constant_vel_max = runfolder.read_json(folders["constant"] / runfolder.MANIFEST_FILE)["axial_servo"]["vel_max_m_s"]
        for name, folder in folders.items():
            results[name].append(measure(folder, args, constant_vel_max))
    best = {name: min(rows, key=lambda r: r["loading_s_per_cycle"]) for name, rows in results.items()}
    for name, row in best.items():
        print(f"{name:9s} {row['status']:8s} loading {row['loading_s_per_cycle']:.3f} s/cycle  "
              f"amplitude error {100 * row['axial_amplitude_error_max']:.1f} %  sigma3 error "
              f"{100 * row['sigma3_error_max']:.1f} %  lateral harmonic (last cycle) "
              f"{100 * row['lateral_harmonic_last_cycle']:.2f} %  platen at the constant limit "
              f"{100 * row['platen_at_constant_speed_limit']:.0f} %")
    ratio = best["scheduled"]["loading_s_per_cycle"] / best["constant"]["loading_s_per_cycle"]
    print(f"loading cost scheduled / constant: {ratio:.3f}x")
    if args.json:
        args.json.write_text(json.dumps({"args": {k: str(v) for k, v in vars(args).items()},
                                         "runs": results, "cost_ratio": ratio}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
