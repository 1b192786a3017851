"""Seconds per loading cycle of the diagnosis specimen, cylinder cell against periodic cell.

Part 1, cost (side by side in one run): for each cell type the diagnosis-scale
specimen (decks/diagnose_smoke.toml: 400 particles, 50 x 100 mm, 10 Hz,
sigma3 200 kPa, amplitude 60 kPa) is prepared once on one rank; then its
loading, resumed from the cycle-0 restart for ``TIMED_CYCLES`` cycles, is
timed on 1 and 2 ranks, and so is a bare deck of the same particles
(templates/triaxial/bare.j2: the particles of the restart with the deck's
contact model, no walls, no servos, held in place), and with ``--before REV`` on 1 rank the same loading with
the deck srmgen at git revision REV generates (``generate_at``): a lever
measured side by side against the code before it.  Each cell runs at the case's
time step (margin 1 in both cells since their convergence check, docs/periodic.md);
the bare deck's time per step is given at both.  Every configuration is timed ``--repeats``
times, interleaved, and the fastest is reported (other load on a shared
machine only ever adds time); the CPU time of the process is printed too.

With ``--large`` part 1 also times bench_cell.py's ~10,000-particle specimen
(srmgen.example "bench": 11,542 spheres, 90 x 180 mm, 40 Hz) in each cell on
1 and 2 ranks against its bare deck (``bench_cell.bench_case``).

Part 2, response (``--seeds``, default 1 2 3): each cell's full run (preparation
and ``--cycles`` cycles, default 20) per seed, post-processed; the plastic,
resilient and volumetric strain and the porosity at the last cycle, mean and
spread over the seeds, cylinder against periodic.  The two cells are different
physics (no membrane, no lateral wall friction, a square section): the
differences are reported, not claimed to vanish.

Part 3, time step (``--dt-check CELL``): the same response at dt and dt/2,
(a) from full runs (each prepares its own packing, so the seed's specimen
differs too) and (b) paired: the packing prepared at dt/2 loaded at dt (its
cycle-0 restart resumed with the dt deck), against its own loading at dt/2.

    .venv/bin/python benchmarks/bench_cycles.py [--out DIR] [--repeats 3] [--seeds 1 2 3]
        [--cycles 20] [--dt-check periodic] [--workers 2] [--skip-cost] [--skip-response] [--large]
        [--before REV] [--json FILE]

Run folders are kept under ``--out`` and reused when they hold a metrics.json
(``runs/<cell>_s<seed>_m<margin>``), so a rerun only times.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import resource
import shutil
import statistics
import subprocess
import sys
import time
import tomllib
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import tomli_w

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

sys.path.insert(0, str(ROOT / "benchmarks"))

import bench_cell  # noqa: E402
from post.rundir import write_metrics  # noqa: E402
from srmgen import deck, deckplan, liggghts, runfolder  # noqa: E402
from srmgen.resolve import resolve  # noqa: E402
from srmgen.generate import generate  # noqa: E402
from srmgen.run import load_packing, probe_command, resume, run_in_child  # noqa: E402
from srmgen.spec import load_spec  # noqa: E402

CASE = ROOT / "decks" / "diagnose_smoke.toml"
CELLS = ("cylinder", "periodic")
TIMED_CYCLES = 2
BARE_STEPS = 4000
LOOP_RE = re.compile(r"^Loop time of (\S+) on (\d+) procs for (\d+) steps with (\d+) atoms", re.MULTILINE)
RESPONSE_KEYS = ("plastic_axial_strain", "resilient_axial_strain", "volumetric_strain", "porosity")


# ------------------------------------------------------------------ cases
def case_data(cell: str, seed: int, cycles: int, timestep_s: float | None = None) -> dict:
    """decks/diagnose_smoke.toml with another seed, cycle count, cell and (optionally) time step."""
    data = tomllib.loads(CASE.read_text())
    data.update(seed=seed, cycles=cycles)
    data["specimen"] = dict(data["specimen"], cell=cell)
    if timestep_s is not None:     # in place of the case's margin (a spec takes one of the two)
        resolution = {k: v for k, v in data["resolution"].items() if k != "timestep_margin"}
        data["resolution"] = dict(resolution, timestep_s=timestep_s)
    return data


def write_case(path: Path, data: dict) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    data = dict(data, material=dict(data["material"], gradation=str(ROOT / "decks" / data["material"]["gradation"])))
    path.write_text(tomli_w.dumps(data))
    return path


def plan_of(case_file: Path):
    case = resolve(load_spec(case_file))
    return case, deckplan.plan(case.inputs)


# ------------------------------------------------------------------ part 1: cost
def run_deck(folder: Path, deck_file: str, np_: int, extra: list[str]) -> tuple[str, float, float]:
    """Run a deck; returns its screen output, wall time and CPU time (all ranks, s)."""
    cmd = liggghts.command(deck_file, np=np_, log_file="log.bench") + extra
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.monotonic()
    proc = subprocess.run(cmd, cwd=folder, env=liggghts.mpi_env(), stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT, text=True, errors="replace", timeout=3600)
    wall = time.monotonic() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0 or "ERROR" in proc.stdout:
        raise RuntimeError(f"{deck_file} np={np_} failed in {folder}:\n{proc.stdout[-3000:]}")
    cpu = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
    return proc.stdout, wall, cpu


def generate_at(rev: str, case_file: Path, folder: Path, out: Path) -> Path:
    """Generate ``case_file`` into ``folder`` with srmgen as it was at git revision ``rev``.

    The revision's tree is exported once under ``out`` (``git archive``: the
    repository itself is not touched) and its generator run in a child with
    that tree first on the path; the deck is then run by today's runner.
    """
    tree = out / f"srmgen_at_{rev}"
    if not (tree / "srmgen").is_dir():
        tree.mkdir(parents=True, exist_ok=True)
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev], check=True, capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", str(tree)], input=archive, check=True)
    shutil.rmtree(folder, ignore_errors=True)
    code = "import sys; from srmgen.generate import generate; generate(sys.argv[1], out=sys.argv[2])"
    subprocess.run([sys.executable, "-c", code, str(case_file), str(folder)], cwd=tree, check=True,
                   env={**os.environ, "PYTHONPATH": str(tree)})
    return folder


def resumable_copy(folder: Path, copy: Path, deck_from: Path) -> Path:
    """``copy``: the cycle-0 restart of ``folder`` with the deck and meshes of ``deck_from``."""
    shutil.rmtree(copy, ignore_errors=True)
    (copy / "restart").mkdir(parents=True)
    shutil.copytree(deck_from / "meshes", copy / "meshes")
    for f in (folder / "restart").glob("cycle_0.*"):
        shutil.copy(f, copy / "restart")
    shutil.copy(deck_from / deck.DECK_NAME, copy)
    return copy


def prepare(cell: str, out: Path, before_rev: str | None = None) -> dict:
    """One prepared specimen of ``cell`` (run of TIMED_CYCLES cycles on one rank) and its resumable copies."""
    data = case_data(cell, 1, TIMED_CYCLES)
    case_file = write_case(out / "cases" / f"cost_{cell}.toml", data)
    folder = out / "cost" / cell
    if not (folder / "restart" / "cycle_0.restart").is_file():
        shutil.rmtree(folder, ignore_errors=True)
        error = run_in_child(case_file, folder, 1)
        if error:
            raise RuntimeError(f"{cell}: {error}")
    case, plan = plan_of(case_file)
    screen = (folder / "screen.txt").read_text()
    command = probe_command(screen)
    copies = {np_: resumable_copy(folder, out / "cost" / f"{cell}_np{np_}", folder) for np_ in (1, 2)}
    if before_rev:
        before = generate_at(before_rev, case_file, out / "cost" / f"{cell}_before_deck", out)
        copies["before"] = resumable_copy(folder, out / "cost" / f"{cell}_before", before)
    bare = folder / "in.bare"
    bare.write_text(deck.render_bare(case.inputs, "restart/cycle_0.restart", BARE_STEPS))
    return {"cell": cell, "folder": folder, "copies": copies, "cmd": ["-var", "resume", "0",
                                                                      *liggghts.var_args(command)],
            "dt_s": plan.dt_s, "margin": plan.timestep.margin, "steps_per_cycle": plan.steps_per_cycle,
            "atoms": case.design.particles}


def time_cell(prep: dict, np_: int, copy: int | str | None = None) -> dict:
    out, wall, cpu = run_deck(prep["copies"][np_ if copy is None else copy], deck.DECK_NAME, np_, prep["cmd"])
    loops = [(float(t), int(n)) for t, _, n, _ in LOOP_RE.findall(out)]
    cycle_runs = [(t, n) for t, n in loops if n == prep["steps_per_cycle"]]
    if len(cycle_runs) != TIMED_CYCLES:
        raise RuntimeError(f"{prep['cell']} np={np_}: expected {TIMED_CYCLES} cycle runs, got {len(cycle_runs)}")
    steps = sum(n for _, n in loops)
    loop_s = sum(t for t, _ in loops)               # the cycles' runs and the per-cycle outputs (run 0)
    return {"s_per_cycle": loop_s / TIMED_CYCLES, "us_per_step": 1e6 * sum(t for t, _ in cycle_runs)
            / sum(n for _, n in cycle_runs), "wall_s_per_cycle": wall / TIMED_CYCLES,
            "cpu_us_per_step": 1e6 * cpu / steps}


def time_bare(prep: dict, np_: int) -> dict:
    out, wall, cpu = run_deck(prep["folder"], "in.bare", np_, [])
    t, n = [(float(t), int(n)) for t, _, n, _ in LOOP_RE.findall(out) if int(n) == BARE_STEPS][0]
    return {"us_per_step": 1e6 * t / n, "cpu_us_per_step": 1e6 * cpu / n}


def fastest(samples: list[dict], key: str = "us_per_step") -> dict:
    best = min(samples, key=lambda s: s[key])
    return {**best, "samples_us_per_step": [round(s[key], 1) for s in samples]}


def cost(out: Path, repeats: int, before_rev: str | None = None) -> dict:
    preps = {cell: prepare(cell, out, before_rev) for cell in CELLS}
    samples: dict[tuple, list] = {}
    for _ in range(repeats):                      # interleaved: a slow spell hits every configuration
        for cell, prep in preps.items():
            for np_ in (1, 2):
                samples.setdefault((cell, np_), []).append(time_cell(prep, np_))
                samples.setdefault((f"bare_{cell}", np_), []).append(time_bare(prep, np_))
            if before_rev:
                samples.setdefault((f"before_{cell}", 1), []).append(time_cell(prep, 1, "before"))
    result = {"cells": {}, "bare": {}, "before": {}}
    for cell, prep in preps.items():
        result["cells"][cell] = {"dt_s": prep["dt_s"], "margin": prep["margin"],
                                 "steps_per_cycle": prep["steps_per_cycle"], "atoms": prep["atoms"],
                                 **{f"np{k}": fastest(samples[cell, k]) for k in (1, 2)}}
        result["bare"][cell] = {f"np{k}": fastest(samples[f"bare_{cell}", k]) for k in (1, 2)}
        if before_rev:
            result["before"][cell] = {"np1": fastest(samples[f"before_{cell}", 1]), "rev": before_rev}
    return result


def print_cost(result: dict) -> None:
    print("Cost per loading cycle, diagnosis specimen (fastest of the repeats; loop time of the cycle runs"
          " and their per-cycle output)")
    print(f"{'configuration':34s} {'dt (s)':>10s} {'steps/cycle':>11s} {'us/step':>8s} {'s/cycle':>8s}"
          f" {'cycles/h':>9s} {'cpu us/step':>11s}  all us/step")
    for cell, c in result["cells"].items():
        for k in ("np1", "np2"):
            r = c[k]
            print(f"{cell + ' cell, ' + k[2:] + ' rank(s)':34s} {c['dt_s']:10.4g} {c['steps_per_cycle']:11d}"
                  f" {r['us_per_step']:8.0f} {r['s_per_cycle']:8.2f} {3600 / r['s_per_cycle']:9.0f}"
                  f" {r['cpu_us_per_step']:11.0f}  {r['samples_us_per_step']}")
    for cell, b in result["bare"].items():
        c = result["cells"][cell]
        for k in ("np1", "np2"):
            r = b[k]
            s = r["us_per_step"] * 1e-6 * c["steps_per_cycle"]
            print(f"{'bare deck (' + cell + ' packing), ' + k[2:] + ' rank(s)':34s} {c['dt_s']:10.4g}"
                  f" {c['steps_per_cycle']:11d} {r['us_per_step']:8.0f} {s:8.2f} {3600 / s:9.0f}"
                  f" {r['cpu_us_per_step']:11.0f}  {r['samples_us_per_step']}")
    cyl, per = result["cells"]["cylinder"], result["cells"]["periodic"]
    for k in ("np1", "np2"):
        print(f"  {k}: periodic {per[k]['s_per_cycle']:.2f} s/cycle vs cylinder {cyl[k]['s_per_cycle']:.2f}:"
              f" {cyl[k]['s_per_cycle'] / per[k]['s_per_cycle']:.2f}x faster per cycle"
              f" ({cyl[k]['us_per_step'] / per[k]['us_per_step']:.2f}x per step); periodic/bare per step"
              f" {per[k]['us_per_step'] / result['bare']['periodic'][k]['us_per_step']:.2f},"
              f" cylinder/bare {cyl[k]['us_per_step'] / result['bare']['cylinder'][k]['us_per_step']:.2f}")
    for cell, b in result["before"].items():
        now, then = result["cells"][cell]["np1"], b["np1"]
        print(f"  {cell}, 1 rank: {now['s_per_cycle']:.2f} s/cycle against {then['s_per_cycle']:.2f} with the"
              f" deck srmgen {b['rev']} generates (same prepared specimen; samples {then['samples_us_per_step']}"
              f" us/step): {then['s_per_cycle'] / now['s_per_cycle']:.3f}x faster")
    print(f"  goal <= 1.8 s per cycle on one rank: periodic {per['np1']['s_per_cycle']:.2f} s"
          f" ({'met' if per['np1']['s_per_cycle'] <= 1.8 else 'not met'})")


def print_large(results: list[dict]) -> None:
    """The large specimen's cost per cycle (its own case: bench_cell.py's, 40 Hz) in each cell."""
    print("\nCost per loading cycle, ~10,000-particle specimen (srmgen.example 'bench', 40 Hz; fastest of the"
          " repeats)")
    for r in results:
        for k in ("np1", "np2"):
            c, b = r["cell"][k], r["bare"][k]
            s = c["us_per_step"] * 1e-6 * r["steps_per_cycle"]
            print(f"  {r['cell_type']:9s} {r['atoms']} particles, {k[2:]} rank(s): {c['us_per_step']:.0f} us/step,"
                  f" {s:.2f} s/cycle ({3600 / s:.0f} cycles/h); bare deck {b['us_per_step']:.0f} us/step;"
                  f" cell/bare {r['cell_over_bare'][k]:.2f}")


# ------------------------------------------------------------------ parts 2 and 3: response
def run_name(cell: str, seed: int, margin: float) -> str:
    return f"{cell[:3]}_s{seed}_m{round(margin, 2):g}"


def response_runs(out: Path, plans: list[tuple], cycles: int, workers: int) -> dict:
    """Full runs (and their metrics) of (cell, seed, time step or None[, git revision]) on one rank each.

    With a revision the deck is the one srmgen at that revision generates
    (:func:`generate_at`), run by today's runner.  Finished runs are reused.
    """
    jobs = []
    for cell, seed, dt, *rev in plans:
        case_file = write_case(out / "cases" / f"{cell}_s{seed}_{dt or 'default'}.toml",
                               case_data(cell, seed, cycles, dt))
        _, plan = plan_of(case_file)
        name = run_name(cell, seed, plan.timestep.margin) + (f"_at_{rev[0]}" if rev else "")
        jobs.append((name, case_file, out / "runs" / name, rev[0] if rev else None))

    def run_one(job):
        name, case_file, folder, rev = job
        finished = runfolder.status(folder).get("status") in ("complete", "failed") if folder.is_dir() else False
        if finished:
            return
        shutil.rmtree(folder, ignore_errors=True)
        if rev is None:
            run_in_child(case_file, folder, 1)
            return
        generate_at(rev, case_file, folder, out)
        subprocess.run([sys.executable, "-m", "srmgen.cli", "run", str(folder), "--np", "1", "--quiet"],
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)

    with ThreadPoolExecutor(max_workers=workers) as pool:       # LIGGGHTS in child processes
        list(pool.map(run_one, jobs))
    found = {}
    for name, _, folder, _ in jobs:          # post-processing here, one at a time (numba compiles once)
        if runfolder.status(folder).get("status") not in ("complete", "failed"):
            found[name] = {"error": "did not finish"}
            continue
        if not (folder / "metrics.json").is_file():
            write_metrics(folder)
        metrics = json.loads((folder / "metrics.json").read_text())
        summary = json.loads((folder / "summary.json").read_text())
        last = metrics["cycles"][-1]
        found[name] = {"status": summary["status"], "failure": summary.get("failure", ""),
                       "cycle": last["cycle"], "wall_time_s": summary.get("wall_time_s"),
                       "sigma3_error_max": summary.get("sigma3_error_max"),
                       "axial_amplitude_error_max": summary.get("axial_amplitude_error_max"),
                       "achieved_porosity": summary.get("achieved_porosity"),
                       **{k: last.get(k) for k in RESPONSE_KEYS}}
    return found


def paired_runs(out: Path, cell: str, seeds: list[int], cycles: int, margins: tuple[float, float]) -> dict:
    """The loading at dt (margin ``margins[0]``) of each packing prepared at dt/2 (``margins[1]``).

    The dt run's case is generated again and given the dt/2 run's prepared
    specimen (:func:`srmgen.run.load_packing`: its cycle-0 restart, dumps and
    screen, whose probe line gives the first command), then resumed from cycle 0.
    """
    found = {}
    for seed in seeds:
        fine, coarse = (out / "runs" / run_name(cell, seed, m) for m in (margins[1], margins[0]))
        name = f"{run_name(cell, seed, margins[1])}_loaded_m{round(margins[0], 2):g}"
        folder = out / "runs" / name
        if not (folder / "metrics.json").is_file():
            shutil.rmtree(folder, ignore_errors=True)
            # the dt run's deck, loading the dt/2 run's packing (their preparation keys differ on purpose)
            generate(coarse / runfolder.RESOLVED_SPEC, out=folder)
            load_packing(folder, fine, runfolder.restarts(fine)[0])
            resume(folder, np=1, show_progress=False, timeout_s=7200)
            write_metrics(folder)
        metrics = json.loads((folder / "metrics.json").read_text())
        last = metrics["cycles"][-1]
        found[name] = {"status": json.loads((folder / "summary.json").read_text())["status"],
                       **{k: last.get(k) for k in RESPONSE_KEYS}}
    return found


def spread(values: list[float]) -> dict:
    return {"mean": statistics.fmean(values), "sd": statistics.stdev(values) if len(values) > 1 else 0.0,
            "min": min(values), "max": max(values), "n": len(values)}


def compare(runs: dict, group_a: list[str], group_b: list[str]) -> dict:
    """Per response quantity: mean and spread of both groups, the difference of the means, and the
    difference in units of the larger seed spread."""
    table = {}
    for key in RESPONSE_KEYS:
        a = [runs[n][key] for n in group_a if runs[n].get(key) is not None]
        b = [runs[n][key] for n in group_b if runs[n].get(key) is not None]
        if not a or not b:
            continue
        sa, sb = spread(a), spread(b)
        noise = max(sa["sd"], sb["sd"], 1e-12)
        table[key] = {"a": sa, "b": sb, "difference": sb["mean"] - sa["mean"],
                      "difference_in_sd": (sb["mean"] - sa["mean"]) / noise}
    return table


def print_compare(title: str, label_a: str, label_b: str, table: dict) -> None:
    print(title)
    print(f"  {'quantity':24s} {label_a:>26s} {label_b:>26s} {'difference':>12s} {'in seed sd':>10s}")
    for key, row in table.items():
        a, b = row["a"], row["b"]
        print(f"  {key:24s} {a['mean']:12.5g} +- {a['sd']:<10.2g} {b['mean']:12.5g} +- {b['sd']:<10.2g}"
              f" {row['difference']:12.4g} {row['difference_in_sd']:10.2f}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="scratch/bench_cycles")
    ap.add_argument("--repeats", type=int, default=3, help="timings per configuration; the fastest is reported")
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--cycles", type=int, default=20)
    ap.add_argument("--dt-check", nargs="*", default=["periodic"], choices=CELLS,
                    help="cells whose response is compared at dt and dt/2")
    ap.add_argument("--workers", type=int, default=2, help="response runs at once (1 rank each)")
    ap.add_argument("--skip-cost", action="store_true")
    ap.add_argument("--skip-response", action="store_true")
    ap.add_argument("--large", action="store_true",
                    help="also time the ~10,000-particle specimen of bench_cell.py in each cell (1 and 2 ranks,"
                         " and its bare deck)")
    ap.add_argument("--before", default=None, metavar="REV",
                    help="git revision whose generated decks are timed (1 rank) and run (response) side by side"
                         " with the working tree's")
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    out = Path(args.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    report = {"liggghts": liggghts.version(), "loadavg_before": os.getloadavg(), "cpus": os.cpu_count()}
    if not args.skip_cost:
        report["cost"] = cost(out, args.repeats, args.before)
        print_cost(report["cost"])
        if args.large:
            report["large"] = [bench_cell.bench_case("bench", out / "large", args.repeats, cell) for cell in CELLS]
            print_large(report["large"])
    if not args.skip_response:
        plans = [(cell, seed, None) for cell in CELLS for seed in args.seeds]
        margins, halves = {}, {}
        for cell in CELLS:
            _, plan = plan_of(write_case(out / "cases" / f"plan_{cell}.toml", case_data(cell, 1, args.cycles)))
            margins[cell], halves[cell] = plan.timestep.margin, 0.5 * plan.dt_s
        plans += [(cell, seed, halves[cell]) for cell in args.dt_check for seed in args.seeds]
        if args.before:
            plans += [(cell, seed, None, args.before) for cell in CELLS for seed in args.seeds]
        runs = response_runs(out, plans, args.cycles, args.workers)
        report["runs"] = runs
        print(f"\n{args.cycles}-cycle response at the last cycle, seeds {args.seeds}, one rank each")
        for name, r in sorted(runs.items()):
            print(f"  {name}: {r.get('status')} {r.get('failure') or ''} porosity {r.get('porosity')}"
                  f" sigma3 error {r.get('sigma3_error_max')} amplitude error {r.get('axial_amplitude_error_max')}"
                  f" wall {r.get('wall_time_s')}")
        default = {cell: [run_name(cell, seed, margins[cell]) for seed in args.seeds] for cell in CELLS}
        table = compare(runs, default["cylinder"], default["periodic"])
        report["cylinder_vs_periodic"] = table
        print_compare("\nCylinder against periodic cell (each at its own time step; b - a)", "cylinder (a)",
                      "periodic (b)", table)
        if args.before:
            for cell in CELLS:
                table = compare(runs, [f"{n}_at_{args.before}" for n in default[cell]], default[cell])
                report[f"before_{cell}"] = table
                print_compare(f"\n{cell}: decks of srmgen {args.before} (a) against the working tree's (b), b - a",
                              f"at {args.before} (a)", "now (b)", table)
        for cell in args.dt_check:
            halved = [run_name(cell, seed, 2 * margins[cell]) for seed in args.seeds]
            table = compare(runs, default[cell], halved)
            report[f"dt_check_{cell}"] = table
            print_compare(f"\n{cell}: time step dt against dt/2, full runs (b - a)", "dt (a)", "dt/2 (b)", table)
            loaded = paired_runs(out, cell, args.seeds, args.cycles, (margins[cell], 2 * margins[cell]))
            runs.update(loaded)
            table = compare(runs, halved, list(loaded))
            for key, row in table.items():
                diffs = [runs[b][key] - runs[a][key] for a, b in zip(halved, loaded)]
                row["paired_difference"] = spread(diffs)
            report[f"dt_check_paired_{cell}"] = table
            print_compare(f"\n{cell}: the packings prepared at dt/2, loaded at dt/2 (a) and at dt (b)", "dt/2 (a)",
                          "dt (b)", table)
            for key, row in table.items():
                d = row["paired_difference"]
                in_sd = d["mean"] / max(row["a"]["sd"], 1e-12)
                print(f"  paired {key}: {d['mean']:+.3g} (sd {d['sd']:.2g}) = {in_sd:+.2f} seed sd")
    report["loadavg_after"] = os.getloadavg()
    print(f"\nload average before {report['loadavg_before']}, after {report['loadavg_after']}"
          f" ({report['cpus']} cores)")
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=2, default=str) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
