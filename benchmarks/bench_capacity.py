"""Capacity of the particle models: monotonic drained compressions, peak and residual sigma1/sigma3.

For every particle model (spheres; spheres with the ``rolling_resistance``
effect at each ``--mu-r``; stones as ``real_shape`` clumps of each ``--clumps``
spheres, with the rolling resistance of each ``--clump-mu-r`` between them), every ``--sigma3-kpa`` and every ``--seeds`` the
specimen of ``--case`` (default the smoke specimen, decks/smoke.toml: about 400 particles,
50 x 100 mm, n0 0.40; its own contact rows, if any, name the model: docs/capacity.md)
is compressed with ``[loading] kind = "monotonic"`` to ``--strain-percent``
axial strain in the ``--cell`` cell, one run at a time on ``--np`` ranks.  The
strain rate is the one that puts the compression at the inertial number
``--inertial-number`` (half the quasi-static limit by default), capped at
``--max-rate``.  Each run is post-processed (post.strength) and the capacity
table is rewritten after every run, so an interrupted campaign keeps what it
measured.  A run enters the table when it is complete, or when it failed only because sigma3
drifted past 5 % after its peak (``peak_valid``; counted per cell as
``runs_sigma3_lost_after_peak``: its peak is sound, its residual carries that error).  The models of the existing table that this campaign does not measure are kept, with
their own provenance (so a campaign on the ballast case adds its rows beside the smoke case's):

    {"provenance": {...commit, date, cell, case, seeds, strain...},
     "models": {"spheres": {"provenance": {...}, "cost_us_per_particle_step": ..., "sigma3_kpa": {"50": {
         "peak_stress_ratio": {"mean", "sd", "n", "by_seed"}, "residual_stress_ratio": {...},
         "peak_friction_angle_deg": {...}, "residual_friction_angle_deg": {...},
         "axial_strain_at_peak": {...}, "dilatancy_angle_at_peak_deg": {...}}}}, ...},
     "runs": [one row per run]}

The rolling resistance acts from the start of the loading (the packing is prepared without it),
so a seed's specimens are the same packing for every mu_r.

    nice -n 19 .venv/bin/python benchmarks/bench_capacity.py [--sigma3-kpa 10 50 200]
        [--mu-r 0 0.05 0.1 0.2 0.4] [--seeds 1 2] [--strain-percent 12] [--cell periodic]
        [--out runs/capacity] [--table srmgen/data/capacity.json]

Run folders are kept under ``--out`` (``spheres|rr<mu_r>_s3_<kPa>_seed<k>``) and reused when they hold a
metrics.json, so a rerun only adds what is missing.
"""
from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tomllib
from datetime import datetime, timezone
from pathlib import Path

import tomli_w

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from post import strength  # noqa: E402
from post.rundir import write_metrics  # noqa: E402
from srmgen import capacity, runfolder  # noqa: E402
from srmgen.assess import TOLERANCE  # noqa: E402
from srmgen.resolve import inertial_number, resolve  # noqa: E402
from srmgen.run import run  # noqa: E402
from srmgen.spec import load_spec  # noqa: E402

#: A rate surely quasi-static, to resolve the case before its rate is known.
PROBE_RATE_PER_S = 1e-4
FIGURES = ("peak_stress_ratio", "residual_stress_ratio", "peak_friction_angle_deg", "residual_friction_angle_deg",
           "axial_strain_at_peak", "dilatancy_angle_at_peak_deg")


def case_file(root: Path, mu_r: float, sigma3_kpa: float, seed: int, args, clumps: int | None = None) -> Path:
    """``args.case`` as a monotonic compression of one model (spheres with rolling resistance
    ``mu_r``, or stones as clumps of ``clumps`` spheres with rolling resistance ``mu_r`` between them),
    sigma3 and seed, at the chosen rate."""
    data = tomllib.loads(args.case.read_text())
    data.pop("cycles", None)
    data.pop("output", None)
    # case names are plain (no space, no '=')
    rolling = f"rr{mu_r:g}" if mu_r else ""
    model = f"clumps{clumps}{rolling}" if clumps else rolling or "spheres"
    name = f"{model}_s3_{sigma3_kpa:g}_seed{seed}"
    data.update(name=name, seed=seed)
    data["material"]["gradation"] = str(args.case.resolve().parent / data["material"]["gradation"])
    data["specimen"]["cell"] = args.cell
    data["loading"] = {"kind": "monotonic", "confining_kpa": sigma3_kpa,
                       "axial_strain_percent": args.strain_percent, "strain_rate_per_s": PROBE_RATE_PER_S}
    # the model's effects replace the case's own (the ballast case's clumps, say)
    data["effects"], data["effect_parameters"] = [], {}
    if clumps:
        data["effects"].append("real_shape")
        data["effect_parameters"]["real_shape"] = {"spheres_per_stone": clumps}
    if mu_r > 0:
        data["effects"].append("rolling_resistance")
        data["effect_parameters"]["rolling_resistance"] = {"coefficient": mu_r}
    path = root / f"{name}.toml"
    path.write_text(tomli_w.dumps(data))
    # the rate that gives the target inertial number (proportional to the rate) for these particles
    i_number = inertial_number(resolve(load_spec(path)).inputs)
    rate = min(args.max_rate, PROBE_RATE_PER_S * args.inertial_number / i_number)
    data["loading"]["strain_rate_per_s"] = float(f"{rate:.3g}")
    path.write_text(tomli_w.dumps(data))
    return path


def measure(case: Path, folder: Path, np: int) -> dict:
    """Run (unless the folder already holds its metrics) and read one row of the table."""
    if not (folder / runfolder.METRICS_FILE).is_file():
        run(case, np=np, out=folder, show_progress=False, timeout_s=7200)
        write_metrics(folder)
    summary = runfolder.read_json(folder / runfolder.SUMMARY_FILE)
    # from the history, not the folder's metrics.json: a reused folder gets today's post.strength
    history = runfolder.read_history(folder / runfolder.HISTORY_FILE)
    figures = strength.from_history(history).to_dict()
    spec = runfolder.read_spec(folder)
    created = runfolder.read_json(folder / runfolder.MANIFEST_FILE)["created"]
    return {"folder": folder.name, "created": created, "status": summary["status"],
            "failure": summary.get("failure", ""),
            "seed": spec.seed, "strain_rate_per_s": spec.loading.strain_rate_per_s,
            "particles": summary["particles"], "wall_time_s": summary["wall_time_s"],
            "loop_time_s": summary["loop_time_s"], "particle_steps_per_s": summary["particle_steps_per_s"],
            "sigma3_error_max": summary["sigma3_error_max"],
            "sigma3_error_to_peak": sigma3_error_to_peak(history, figures["axial_strain_at_peak"]), **figures}


def sigma3_error_to_peak(history, strain_at_peak: float) -> float:
    """Largest |sigma_lateral / sigma3 - 1| of the compression up to its peak (axial strain as
    post.strength takes it)."""
    loading, strain = strength.compression(history)
    upto = loading[strain <= strain_at_peak]
    return float((upto["sig_lateral_pa"] / upto["sig3_target_pa"] - 1.0).abs().max())


def peak_valid(row: dict) -> bool:
    """A run whose peak the table takes: complete, or failed only because sigma3 drifted past the
    tolerance after the peak (the dense ballast clumps dilate 25 % after it: the PI panels held 1 % to
    the peak, 5.7 % at worst beyond it); its residual figures then carry that error."""
    held_to_peak = (row["failure"].startswith("servo did not hold its target: sigma3_error_max")
                    and row.get("sigma3_error_to_peak", 1.0) <= TOLERANCE)
    return row["status"] == "complete" or held_to_peak


def spread(values: list[float]) -> dict:
    return {"mean": statistics.fmean(values), "sd": statistics.stdev(values) if len(values) > 1 else None,
            "n": len(values)}


def table(rows: list[dict], provenance: dict, earlier: dict | None = None) -> dict:
    """The capacity table of the complete runs (see the module docstring), with the models of the
    ``earlier`` table that these rows do not measure."""
    models: dict = {}
    for row in rows:
        if not peak_valid(row):
            continue
        entry = models.setdefault(row["model"], {"mu_r": row["mu_r"], "spheres_per_stone": row.get("clumps"),
                                                 "provenance": provenance, "sigma3_kpa": {}, "_cost": []})
        entry["_cost"].append(1e6 / row["particle_steps_per_s"])
        cell = entry["sigma3_kpa"].setdefault(f"{row['sigma3_kpa']:g}", {
            **{key: {} for key in FIGURES}, "runs_with_a_peak": 0, "runs_at_critical_state": 0,
            "runs_sigma3_lost_after_peak": 0})
        for key in FIGURES:
            cell[key][str(row["seed"])] = row[key]
        # a peak at the test's end is a lower bound; a residual off constant volume is no critical state
        cell["runs_with_a_peak"] += row["peak_reached"]
        cell["runs_at_critical_state"] += row["critical_state_reached"]
        cell["runs_sigma3_lost_after_peak"] += row["status"] != "complete"
    for entry in models.values():
        costs = entry.pop("_cost")
        entry["cost_us_per_particle_step"] = spread(costs)
        for cell in entry["sigma3_kpa"].values():
            for key in FIGURES:
                by_seed = cell[key]
                cell[key] = {**spread(list(by_seed.values())), "by_seed": by_seed}
    earlier = earlier or {}
    kept = {name: {**entry, "provenance": capacity.provenance(earlier, name)}
            for name, entry in earlier.get("models", {}).items() if name not in {row["model"] for row in rows}}
    kept_runs = [row for row in earlier.get("runs", []) if row["model"] in kept]
    return {"provenance": provenance, "models": {**kept, **models}, "runs": kept_runs + rows}


def markdown(capacity_table: dict) -> str:
    """The table as docs/capacity.md shows it: per model and sigma3, mean +- sd (n) of the figures."""
    def cell(figure: dict, fmt: str) -> str:
        sd = "" if figure["sd"] is None else f" +- {figure['sd']:{fmt}}"
        return f"{figure['mean']:{fmt}}{sd} ({figure['n']})"

    lines = ["| model | sigma3 (kPa) | peak s1/s3 | residual s1/s3 | peak phi (deg) | residual phi (deg) | "
             "strain at peak (%) | psi at peak (deg) | runs with a peak / at critical state | us per particle-step |",
             "|" + " --- |" * 10]
    order = lambda item: (item[1].get("spheres_per_stone") or 0, item[1]["mu_r"])  # noqa: E731
    for name, entry in sorted(capacity_table["models"].items(), key=order):
        for sigma3, figures in sorted(entry["sigma3_kpa"].items(), key=lambda item: float(item[0])):
            strain = {**figures["axial_strain_at_peak"]}
            strain.update(mean=100 * strain["mean"], sd=None if strain["sd"] is None else 100 * strain["sd"])
            lines.append(f"| {name} | {sigma3} | {cell(figures['peak_stress_ratio'], '.3f')} | "
                         f"{cell(figures['residual_stress_ratio'], '.3f')} | "
                         f"{cell(figures['peak_friction_angle_deg'], '.1f')} | "
                         f"{cell(figures['residual_friction_angle_deg'], '.1f')} | {cell(strain, '.1f')} | "
                         f"{cell(figures['dilatancy_angle_at_peak_deg'], '.1f')} | "
                         f"{figures['runs_with_a_peak']} / {figures['runs_at_critical_state']} | "
                         f"{cell(entry['cost_us_per_particle_step'], '.3f')} |")
    return "\n".join(lines)


def _shown(path: Path) -> str:
    """A path as the provenance records it: relative to the repository when inside it."""
    path = path.resolve()
    return str(path.relative_to(ROOT)) if path.is_relative_to(ROOT) else str(path)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--case", type=Path, default=ROOT / "decks" / "smoke.toml",
                        help="the case whose specimen is compressed (its loading and effects are replaced)")
    parser.add_argument("--sigma3-kpa", type=float, nargs="+", default=[10.0, 50.0, 200.0])
    parser.add_argument("--mu-r", type=float, nargs="*", default=[0.0, 0.05, 0.1, 0.2, 0.4],
                        help="the sphere models (0: plain spheres); none with --clumps alone")
    parser.add_argument("--clump-mu-r", type=float, nargs="+", default=[0.0],
                        help="the rolling resistance between the clumps of --clumps (0: none)")
    parser.add_argument("--clumps", type=int, nargs="*", default=[], choices=[5, 10, 20],
                        help="also the real-shape clump models with this many spheres per stone")
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--strain-percent", type=float, default=12.0)
    parser.add_argument("--inertial-number", type=float, default=5e-4)
    parser.add_argument("--max-rate", type=float, default=0.5, help="strain rate cap, 1/s")
    parser.add_argument("--cell", choices=("periodic", "cylinder"), default="periodic")
    parser.add_argument("--np", type=int, default=1)
    parser.add_argument("--out", type=Path, default=ROOT / "runs" / "capacity")
    parser.add_argument("--table", type=Path, default=capacity.TABLE_PATH)
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    commit = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True,
                            text=True).stdout.strip()
    provenance = {"commit": commit, "date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
                  "benchmark": "benchmarks/bench_capacity.py", "case": _shown(args.case), "cell": args.cell,
                  "axial_strain_percent": args.strain_percent, "inertial_number": args.inertial_number,
                  "seeds": args.seeds, "np": args.np,
                  "note": "ratios from the history's platen and lateral stresses (post.strength); cost = "
                          "1/(particle-steps per second) of the whole run, preparation included, 1 rank "
                          "on a shared 2-core machine"}
    earlier = capacity.read_table(args.table)
    rows = []
    # seeds outermost: a cut-short campaign has every model and sigma3 at least once
    for seed in args.seeds:
        for sigma3 in args.sigma3_kpa:
            for mu_r, clumps in ([(m, None) for m in args.mu_r]
                                 + [(m, k) for k in args.clumps for m in args.clump_mu_r]):
                case = case_file(args.out, mu_r, sigma3, seed, args, clumps)
                row = measure(case, args.out / case.stem, args.np)
                row.update(model=capacity.model_name(mu_r, clumps, load_spec(case).contact), mu_r=mu_r, clumps=clumps,
                           sigma3_kpa=sigma3)
                rows.append(row)
                print(f"{row['model']:>24} sigma3 {sigma3:6g} kPa seed {seed}: {row['status']}, peak "
                      f"{row.get('peak_stress_ratio', float('nan')):.3f}, residual "
                      f"{row.get('residual_stress_ratio', float('nan')):.3f}, {row['wall_time_s']:.0f} s",
                      flush=True)
                args.table.parent.mkdir(parents=True, exist_ok=True)
                args.table.write_text(json.dumps(table(rows, provenance, earlier), indent=1, sort_keys=True) + "\n")
    print(markdown(table(rows, provenance, earlier)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
