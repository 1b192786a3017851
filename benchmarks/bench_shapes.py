"""What real stone shapes cost in LIGGGHTS: clump settling vs sphere settling.

Each case settles under gravity in a walled box (deck
``tests/decks/shapes_settle.in.j2``): ``--stones`` stones of 10 mm, each a
k-sphere fill of one of the ten templates, plus ``--free`` free spheres,
against a sphere-only case with the same number of spheres (of the mean
clump-sphere radius). Swept, one factor at a time around a base set-up:
spheres per stone, MPI ranks (1, 2), neighbour skin and delay, and the
processor grid. The timing is LIGGGHTS' own loop time of the settling run.

Usage: ``.venv/bin/python benchmarks/bench_shapes.py [--stones 50] [--steps 8000] [--repeat 2] [--json OUT]``
"""
from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import sys
import tempfile
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from srmgen import liggghts, multisphere, shapes, spherefill  # noqa: E402
from srmgen.deck import _seed_stream  # noqa: E402

DECKS = ROOT / "tests" / "decks"
DENSITY = 2650.0
STONE_D_M = 0.010
BOX_M = (0.08, 0.04, 0.16)
LOOP_RE = re.compile(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms")
OTHER_RE = re.compile(r"Other\s+time \(%\) = [0-9.eE+-]+ \(([0-9.eE+-]+)\)")


@dataclass(frozen=True)
class Case:
    spheres_per_stone: int
    ranks: int
    skin_mm: float = 1.0
    neigh_delay: int = 0
    processors: str = "* * *"


@dataclass(frozen=True)
class Timing:
    case: Case
    stone_s: float
    sphere_s: float
    atoms: int
    expected_atoms: int
    stone_other_pct: float

    @property
    def correct(self) -> bool:
        """Every stone and sphere was inserted (a thin sub-domain can refuse clumps)."""
        return self.atoms == self.expected_atoms

    @property
    def ratio(self) -> float:
        return self.stone_s / self.sphere_s


def fills_for(k: int) -> list[spherefill.Clump]:
    """k-sphere fills of all templates (the committed library for k = 20)."""
    if k == multisphere.LIBRARY_SPHERES:
        return [spherefill.Clump(*multisphere.read_template(
            multisphere.CLUMPS_DIR / f"{shapes.template_name(i)}_n{k}.txt"), overlapping=True)
            for i in range(shapes.N_TEMPLATES)]
    return [spherefill.fill(m, k) for m in shapes.load_templates()]


def run_case(workdir: Path, clumps, case: Case, n_stones: int, n_free: int, steps: int,
             with_stones: bool) -> tuple[float, int, float]:
    """Loop time (s), atom count and 'Other' share (%) of one settling run."""
    seeds = _seed_stream(5)
    workdir.mkdir(parents=True, exist_ok=True)
    files = [f"clump_{i}.txt" for i in range(len(clumps))]
    for clump, name in zip(clumps, files):
        multisphere.write_template(clump, workdir / name)
    n_atoms = n_stones * int(np.mean([c.n_spheres for c in clumps])) + n_free
    r_mean = float(np.mean(np.concatenate([c.radii_m for c in clumps]))) * STONE_D_M
    if with_stones:
        classes = [multisphere.class_context(
            "stone", 1, DENSITY, clumps, files, [STONE_D_M] * len(clumps),
            [1.0 / len(clumps)] * len(clumps), [seeds() for _ in range(len(clumps) + 2)],
            cumulative_count=n_stones)]
        free = {"seeds": [seeds() for _ in range(3)], "density": DENSITY, "radius_m": 0.0012,
                "cumulative_count": n_stones + n_free}
    else:
        classes = []
        free = {"seeds": [seeds() for _ in range(3)], "density": DENSITY, "radius_m": r_mean,
                "cumulative_count": n_atoms}
    deck = workdir / "in.settle"
    deck.write_text(multisphere.fragment_environment(DECKS).get_template("shapes_settle.in.j2").render(
        classes=classes, free=free, processors=case.processors, box_m=BOX_M, margin_m=0.006,
        skin_m=case.skin_mm * 1e-3, neigh_delay=case.neigh_delay, kn_n_per_m=2.0e4, gamman=50.0,
        dt_s=2.0e-5, steps=steps))
    done = liggghts.run(deck, cwd=workdir, np=case.ranks, timeout_s=300)
    if not done.ok:
        raise RuntimeError(f"{case}: LIGGGHTS failed: {done.error_lines or done.output[-2000:]}")
    # the settling run is the only one of `steps` steps; every run prints one breakdown
    loops = LOOP_RE.findall(done.output)
    idx = next(i for i, m in enumerate(loops) if int(m[2]) == steps)
    return float(loops[idx][0]), int(loops[idx][3]), float(OTHER_RE.findall(done.output)[idx])


def sweep(n_stones: int, n_free: int, steps: int, workroot: Path, repeat: int = 1) -> list[Timing]:
    """Run every case ``repeat`` times (best time kept: the machine is shared)."""
    cases = [Case(k, r) for k in (5, 10, 20, 30) for r in (1, 2)]
    cases += [Case(20, 2, skin_mm=s) for s in (0.5, 2.0)]
    cases += [Case(20, 2, neigh_delay=5)]
    cases += [Case(20, 2, processors=p) for p in ("2 1 1", "1 2 1", "1 1 2")]
    fills = {k: fills_for(k) for k in sorted({c.spheres_per_stone for c in cases})}
    results = []
    for n, case in enumerate(cases):
        tag = workroot / f"case{n:02d}"
        stone_runs = [run_case(tag / "stones", fills[case.spheres_per_stone], case,
                               n_stones, n_free, steps, True) for _ in range(repeat)]
        stone_s, atoms, other = min(stone_runs)
        sphere_s = min(run_case(tag / "spheres", fills[case.spheres_per_stone], case,
                                n_stones, n_free, steps, False)[0] for _ in range(repeat))
        expected = n_stones * case.spheres_per_stone + n_free
        results.append(Timing(case, stone_s, sphere_s, atoms, expected, other))
        print(f"{case}: stones {stone_s:.2f} s, spheres {sphere_s:.2f} s, ratio {stone_s / sphere_s:.2f}, "
              f"{atoms}/{expected} atoms, Other {other:.0f} %", flush=True)
    return results


def table(results: list[Timing]) -> str:
    head = ("| spheres/stone | ranks | skin mm | delay | processors | atoms (expected) | clumps s "
            "| spheres s | ratio | clump 'Other' % |\n|---|---|---|---|---|---|---|---|---|---|\n")
    return head + "".join(
        f"| {t.case.spheres_per_stone} | {t.case.ranks} | {t.case.skin_mm:g} | {t.case.neigh_delay} "
        f"| {t.case.processors} | {t.atoms} ({t.expected_atoms}) | {t.stone_s:.2f} | {t.sphere_s:.2f} "
        f"| {t.ratio:.2f} | {t.stone_other_pct:.0f} |\n" for t in results)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stones", type=int, default=50)
    ap.add_argument("--free", type=int, default=100)
    ap.add_argument("--steps", type=int, default=8000)
    ap.add_argument("--repeat", type=int, default=2, help="runs per case, best kept")
    ap.add_argument("--json", type=Path, help="also write the results here")
    ap.add_argument("--keep", type=Path, help="work folder to keep (default: a temporary one)")
    args = ap.parse_args(argv)
    workroot = args.keep or Path(tempfile.mkdtemp(prefix="bench_shapes_"))
    # the machine may be shared: the load average says how far to trust the times
    load_before = os.getloadavg()
    try:
        results = sweep(args.stones, args.free, args.steps, workroot, args.repeat)
    finally:
        if args.keep is None:
            shutil.rmtree(workroot, ignore_errors=True)
    print(table(results))
    print(f"load average before/after: {load_before} / {os.getloadavg()}")
    best = min((t for t in results if t.correct), key=lambda t: t.stone_s)
    print(f"cheapest clump set-up: {best.case} ({best.stone_s:.2f} s, {best.ratio:.2f} x the sphere-only case)")
    if args.json:
        args.json.write_text(json.dumps([asdict(t.case) | {"stone_s": t.stone_s, "sphere_s": t.sphere_s,
                                                           "atoms": t.atoms, "ratio": t.ratio,
                                                           "correct": t.correct,
                                                           "stone_other_pct": t.stone_other_pct}
                                         for t in results], indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
