"""Throughput and memory of post.readers.iter_snapshots on a >= 200 MB dump.

Generates one real LIGGGHTS ``dump custom`` snapshot (an FCC block written
by the binary from ``tests/decks/post_lattice.in.j2``), replicates its
snapshot with increasing timesteps until the file passes the target size,
then parses the whole file with each reader in a fresh subprocess so peak RSS
belongs to one reader only:

* ``post.readers.iter_snapshots`` (vectorised, one snapshot in memory);
* a line-by-line reader in the style of pizza.py's ``dump`` tool (split
  every line, convert the words with ``float`` in Python, copy row by row);
* a leaner line-by-line reader (one list comprehension per snapshot).

Usage: ``.venv/bin/python benchmarks/bench_readers.py [--size-mb 200] [--workdir DIR]``
"""
from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def make_snapshot(workdir: Path) -> Path:
    """Have LIGGGHTS write one snapshot of ~27k particles."""
    import jinja2

    from post.readers import local_column_names
    from srmgen import liggghts

    keywords = ["pos", "id", "force"]
    env = jinja2.Environment(loader=jinja2.FileSystemLoader(ROOT / "tests" / "decks"),
                             undefined=jinja2.StrictUndefined)
    deck = workdir / "in.bench"
    deck.write_text(env.get_template("post_lattice.in.j2").render(
        boundary="f f f", box=[0, 0.2] * 3, lattice="fcc", spacing=0.01, fill=[0.0049, 0.1851] * 3,
        diameter=0.00708, skin=0.001, keywords=keywords, ncols=len(local_column_names(keywords)),
        every=1, steps=0))
    done = liggghts.run(deck, workdir, np=2, timeout_s=300)
    if not done.ok:
        raise SystemExit("LIGGGHTS failed: " + "\n".join(done.error_lines))
    return workdir / "particles.dump"


def replicate(snapshot_file: Path, target: Path, size_mb: float) -> tuple[int, int]:
    """Write copies of the (single) snapshot with timesteps 0, 1000, ... until ``size_mb``."""
    raw = snapshot_file.read_bytes()
    marker, _, rest = raw.split(b"\n", 2)
    assert marker == b"ITEM: TIMESTEP"
    count = 0
    with open(target, "wb") as out:
        while out.tell() < size_mb * 1e6:
            out.write(b"ITEM: TIMESTEP\n%d\n" % (1000 * count) + rest)
            count += 1
    return count, len(raw)


def read_fast(path: Path) -> int:
    from post.readers import iter_snapshots

    return sum(len(s.data) for s in iter_snapshots(path))


def read_pizza_style(path: Path) -> int:
    """Baseline in the style of pizza.py's ``dump.read_snapshot``.

    Every row is split and its words appended to one list, all words are
    converted with ``float`` and copied row by row into a NumPy array.
    """
    import numpy as np

    rows = 0
    with open(path) as fh:
        while fh.readline():  # ITEM: TIMESTEP
            int(fh.readline())
            fh.readline()
            n = int(fh.readline())
            fh.readline()
            for _ in range(3):
                [float(v) for v in fh.readline().split()]
            fh.readline()  # ITEM: ATOMS ...
            words = fh.readline().split()
            ncol = len(words)
            for _ in range(1, n):
                words += fh.readline().split()
            floats = list(map(float, words))
            atoms = np.zeros((n, ncol))
            for i in range(n):
                atoms[i] = floats[i * ncol:(i + 1) * ncol]
            rows += len(atoms)
    return rows


def read_comprehension(path: Path) -> int:
    """A leaner line-by-line reader: one list comprehension per snapshot, one np.array call."""
    import numpy as np

    rows = 0
    with open(path) as fh:
        while fh.readline():
            int(fh.readline())
            fh.readline()
            n = int(fh.readline())
            for _ in range(5):
                fh.readline()
            rows += len(np.array([[float(v) for v in fh.readline().split()] for _ in range(n)]))
    return rows


READERS = {"fast": read_fast, "pizza": read_pizza_style, "comprehension": read_comprehension}


def measure(which: str, path: Path) -> dict:
    import numpy  # noqa: F401  (import cost not timed)
    import pandas  # noqa: F401

    import post.readers  # noqa: F401

    baseline_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    start = time.perf_counter()
    rows = READERS[which](path)
    seconds = time.perf_counter() - start
    return {"rows": rows, "seconds": seconds, "baseline_rss_mb": baseline_kb / 1024,
            "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size-mb", type=float, default=200.0)
    parser.add_argument("--workdir", type=Path, default=None)
    parser.add_argument("--repeat", type=int, default=3, help="runs per reader; the fastest is reported")
    parser.add_argument("--measure", choices=sorted(READERS), help=argparse.SUPPRESS)
    parser.add_argument("--file", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.measure:
        print(json.dumps(measure(args.measure, args.file)))
        return
    workdir = args.workdir or Path(tempfile.mkdtemp(prefix="bench_readers_"))
    workdir.mkdir(parents=True, exist_ok=True)
    snapshot = make_snapshot(workdir)
    big = workdir / "big.dump"
    copies, snapshot_bytes = replicate(snapshot, big, args.size_mb)
    size_mb = big.stat().st_size / 1e6
    print(f"dump: {big} {size_mb:.1f} MB, {copies} snapshots of {snapshot_bytes / 1e6:.2f} MB "
          f"(one real LIGGGHTS snapshot replicated)")
    results = {}
    for which in READERS:
        # Best of three fresh processes: the machine is shared, so the fastest run is the least disturbed.
        runs = [json.loads(subprocess.run([sys.executable, __file__, "--measure", which, "--file", str(big)],
                                          check=True, capture_output=True, text=True).stdout)
                for _ in range(args.repeat)]
        results[which] = r = min(runs, key=lambda run: run["seconds"])
        print(f"{which:>13}: {r['rows']} rows in {r['seconds']:.2f} s = {size_mb / r['seconds']:.1f} MB/s, "
              f"peak RSS {r['peak_rss_mb']:.0f} MB (after imports {r['baseline_rss_mb']:.0f} MB, "
              f"growth {r['peak_rss_mb'] - r['baseline_rss_mb']:.0f} MB)")
    assert len({r["rows"] for r in results.values()}) == 1
    fast = results["fast"]["seconds"]
    print(f"speed-up vs pizza.py style: {results['pizza']['seconds'] / fast:.1f}x (target >= 10x), "
          f"vs list comprehension: {results['comprehension']['seconds'] / fast:.1f}x; "
          f"fast reader {size_mb / fast:.0f} MB/s (target >= 100 MB/s)")
    # Memory must not grow with the file: compare with a file a quarter the size.
    quarter = workdir / "quarter.dump"
    replicate(snapshot, quarter, args.size_mb / 4)
    small = json.loads(subprocess.run([sys.executable, __file__, "--measure", "fast", "--file", str(quarter)],
                                      check=True, capture_output=True, text=True).stdout)
    for label, r, mb in (("full", results["fast"], size_mb), ("quarter", small, quarter.stat().st_size / 1e6)):
        growth = r["peak_rss_mb"] - r["baseline_rss_mb"]
        print(f"fast reader RSS growth on the {label} file ({mb:.0f} MB): {growth:.0f} MB "
              f"= {growth / (snapshot_bytes / 1e6):.1f} snapshots' text")

if __name__ == "__main__":
    main()
