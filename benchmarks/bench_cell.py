"""Cost of the triaxial cell against a bare deck of the same particles.

For the smoke case (427 particles) and the bench case (11,542 particles), in
each cell type (``--cells``: the cylinder of servo panels and the laterally
periodic cell, docs/periodic.md), it prepares the specimen once on 2 ranks (full deck), then times the cyclic
loading of that same prepared specimen (resumed from its cycle-0 restart) on
1 and 2 ranks, and a bare deck (templates/triaxial/bare.j2: the same
particles and contact model read from the restart, no walls, no servos, held
in place) on 1 and 2 ranks.  The four configurations are timed ``--repeats``
times, interleaved, and the fastest timing of each is reported (other load
on a shared machine only ever adds time; every timing is printed too).
Figures are particle-steps per second of the LIGGGHTS loop ("Loop time of
... for N steps with M atoms").

    .venv/bin/python benchmarks/bench_cell.py [--out DIR] [--json FILE] [--cases smoke,bench]
        [--cells cylinder,periodic] [--repeats 3]

Targets (docs/liggghts-notes.md): cell <= 1.3 x the bare deck's time per
step; np=2 >= 1.5 x faster than np=1 at 10,000 particles.  The machine's other
load is printed with the results.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import os
import re
import shutil
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from srmgen import deck, deckplan, example, liggghts, periodic  # noqa: E402
from srmgen.run import probe_command  # noqa: E402

LOOP_RE = re.compile(r"^Loop time of (\S+) on (\d+) procs for (\d+) steps with (\d+) atoms", re.MULTILINE)
BARE_STEPS = {"smoke": 4000, "bench": 1500}


def loops(output: str) -> list[tuple[float, int, int, int]]:
    return [(float(t), int(p), int(n), int(a)) for t, p, n, a in LOOP_RE.findall(output)]


def rate(entries) -> dict:
    t = sum(e[0] for e in entries)
    steps = sum(e[2] for e in entries)
    atoms = entries[0][3]
    return {"seconds": t, "steps": steps, "atoms": atoms, "us_per_step": 1e6 * t / steps,
            "particle_steps_per_s": atoms * steps / t}


def run(folder: Path, deck_file: str, np_: int, extra: list[str] | None = None) -> str:
    cmd = liggghts.command(deck_file, np=np_) + (extra or [])
    import subprocess
    proc = subprocess.run(cmd, cwd=folder, env=liggghts.mpi_env(), stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT, text=True, timeout=3600)
    if proc.returncode != 0 or "ERROR" in proc.stdout:
        tail = proc.stdout[-3000:]
        raise RuntimeError(f"{deck_file} np={np_} failed in {folder}:\n{tail}")
    return proc.stdout


def best(samples: list[dict]) -> dict:
    """The fastest of repeated timings: other load on a shared machine only ever adds time."""
    chosen = min(samples, key=lambda r: r["us_per_step"])
    return {**chosen, "samples_us_per_step": [round(r["us_per_step"], 1) for r in samples]}


def bench_case(name: str, out: Path, repeats: int, cell: str = "cylinder") -> dict:
    inputs = example.example_inputs(name)
    inputs = dataclasses.replace(inputs, dump_cycles=(), cell=cell)       # one run per cycle
    plan = periodic.plan(inputs).base if cell == "periodic" else deckplan.plan(inputs)
    spc = plan.steps_per_cycle
    name = name if cell == "cylinder" else f"{name}_{cell}"
    folder = out / name
    shutil.rmtree(folder, ignore_errors=True)
    deck.write_deck(inputs, folder)
    t0 = time.time()
    full = run(folder, deck.DECK_NAME, 2)
    wall_full = time.time() - t0
    command = probe_command(full)
    zero = "0" * len(str(inputs.cycles))
    bare_steps = BARE_STEPS[name.split("_")[0]]
    (folder / "in.bare").write_text(deck.render_bare(inputs, f"restart/cycle_{zero}.restart", bare_steps))
    # the loading of the same prepared specimen, resumed in a copy per rank count
    resumed = {}
    for np_ in (1, 2):
        copy = out / f"{name}_np{np_}"
        shutil.rmtree(copy, ignore_errors=True)
        copy.mkdir(parents=True)
        shutil.copytree(folder / "meshes", copy / "meshes")
        (copy / "restart").mkdir()
        for f in (folder / "restart").glob(f"cycle_{zero}.*"):      # the periodic cell's platen fit too
            shutil.copy(f, copy / "restart")
        shutil.copy(folder / deck.DECK_NAME, copy)
        resumed[np_] = copy
    samples = {(kind, np_): [] for kind in ("cell", "bare") for np_ in (1, 2)}
    for _ in range(repeats):                    # interleaved, so slow spells hit every configuration
        for np_ in (1, 2):
            loaded = run(resumed[np_], deck.DECK_NAME, np_, ["-var", "resume", zero, *liggghts.var_args(command)])
            samples["cell", np_].append(rate([e for e in loops(loaded) if e[2] == spc]))
            bare = run(folder, "in.bare", np_)
            samples["bare", np_].append(rate([e for e in loops(bare) if e[2] == bare_steps]))
    cell1, cell2 = best(samples["cell", 1]), best(samples["cell", 2])
    bare1, bare2 = best(samples["bare", 1]), best(samples["bare", 2])
    n_meshes = 1 if cell == "periodic" else 2 + inputs.n_panels
    return {
        "case": name, "cell_type": cell, "atoms": cell2["atoms"], "steps_per_cycle": spc, "dt_s": plan.dt_s,
        "full_run_wall_s": wall_full, "repeats": repeats,
        "cell": {"np1": cell1, "np2": cell2}, "bare": {"np1": bare1, "np2": bare2},
        "cell_over_bare": {f"np{k}": c["us_per_step"] / b["us_per_step"]
                           for k, c, b in ((1, cell1, bare1), (2, cell2, bare2))},
        "speedup_np2": {"cell": cell1["us_per_step"] / cell2["us_per_step"],
                        "bare": bare1["us_per_step"] / bare2["us_per_step"]},
        "wall_cost_us_per_mesh_step_np1": (cell1["us_per_step"] - bare1["us_per_step"]) / n_meshes,
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="scratch/bench_cell")
    ap.add_argument("--json", default=None)
    ap.add_argument("--cases", default="smoke,bench")
    ap.add_argument("--cells", default="cylinder,periodic", help="cell types, each timed on every case")
    ap.add_argument("--repeats", type=int, default=3, help="timings per configuration; the fastest is reported")
    args = ap.parse_args(argv)
    out = Path(args.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    load_before = os.getloadavg()
    results = [bench_case(c, out, args.repeats, cell) for c in args.cases.split(",") for cell in args.cells.split(",")]
    report = {"liggghts": liggghts.version(), "loadavg_before": load_before,
              "loadavg_after": os.getloadavg(), "results": results}
    for r in results:
        print(f"{r['case']} ({r['cell_type']} cell): {r['atoms']} atoms, dt {r['dt_s']:.3g} s, {r['steps_per_cycle']} steps/cycle, "
              f"full run {r['full_run_wall_s']:.0f} s on 2 ranks")
        for k in ("np1", "np2"):
            c, b = r["cell"][k], r["bare"][k]
            print(f"  {k}: cell {c['particle_steps_per_s'] / 1e6:.3f} M p-steps/s ({c['us_per_step']:.0f} us/step), "
                  f"bare {b['particle_steps_per_s'] / 1e6:.3f} M p-steps/s ({b['us_per_step']:.0f} us/step), "
                  f"cell/bare {r['cell_over_bare'][k]:.2f}; all timings us/step: cell {c['samples_us_per_step']}, "
                  f"bare {b['samples_us_per_step']}")
        print(f"  np2 speedup: cell {r['speedup_np2']['cell']:.2f}, bare {r['speedup_np2']['bare']:.2f}; "
              f"walls+servos {r['wall_cost_us_per_mesh_step_np1']:.1f} us per mesh per step (np1)")
    print(f"load average before {load_before}, after {report['loadavg_after']}")
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
