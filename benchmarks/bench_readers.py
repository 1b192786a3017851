"""Throughput and memory of post.readers.iter_snapshots on a >= 200 MB dump.

Generates one real LIGGGHTS ``dump custom`` snapshot (an FCC block written
by the binary from ``tests/decks/post_lattice.in.j2``), replicates its
snapshot with increasing timesteps until the file passes the target size,
then parses the whole file with each reader in a fresh subprocess so peak RSS
belongs to one reader only:

* ``post.readers.iter_snapshots`` (the compiled row parser of
  ``post.fastparse`` over one reused buffer, one snapshot in memory);
* pandas' C parser on the same snapshot bodies (``pd.read_csv(header=None,
  engine="c")``, ``sep=" "`` as in issue 18 and ``sep=r"\\s+"``), the bodies
  split out at memory speed so that the time is the parser's;
* a line-by-line reader in the style of pizza.py's ``dump`` tool (split
  every line, convert the words with ``float`` in Python, copy row by row);
* a leaner line-by-line reader (one list comprehension per snapshot).

The fast reader's row parser is compiled by numba on its first use and
cached on disk; like the imports, loading it is done before the clock starts
(each fresh process pays it once, 0.4-1.6 s: it is printed, and so is the
speed with it included).

Issue 18 keeps the compiled parser only while it beats pandas. Measured
(pandas 3.1.2, numba 0.68.1, shared 2-core machine at load 11-15, 201 MB,
best of three processes, two runs): iter_snapshots 177 / 129 MB/s, pandas
``sep=" "`` 54 / 36 MB/s (3.3x / 3.6x), ``sep=r"\\s+"`` 33 / 24 MB/s
(5.4x / 5.4x); with numba's one-off load (1.2-1.6 s) 1.6-1.8x over
``sep=" "``. pandas reads the same doubles (0 of 379,890 differ).

``--ram-quarter`` also writes a dump larger than a quarter of this machine's
RAM and checks that the fast reader streams it: its RSS growth must stay at a
few snapshots, as on the small files.

Usage: ``.venv/bin/python benchmarks/bench_readers.py [--size-mb 200] [--workdir DIR] [--ram-quarter]``
"""
from __future__ import annotations

import argparse
import functools
import io
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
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


def make_warmup(snapshot_file: Path, target: Path, rows: int = 10) -> Path:
    """The first ``rows`` atoms of the snapshot as a dump of their own (to load the compiled parser)."""
    lines = snapshot_file.read_bytes().split(b"\n")
    assert lines[2].startswith(b"ITEM: NUMBER OF") and lines[8].startswith(b"ITEM: ATOMS")
    lines[3] = b"%d" % rows
    target.write_bytes(b"\n".join(lines[:9 + rows]) + b"\n")
    return target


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


def snapshot_bodies(path: Path, block: int = 1 << 21) -> Iterator[tuple[list[str], bytes]]:
    """Column names and row text of each snapshot, read in blocks and split with ``bytes.find``.

    Splitting runs at memory speed, so the pandas figures are its parser's;
    one snapshot (and one block) is held at a time, as iter_snapshots does.
    """
    marker = b"ITEM: TIMESTEP"
    buf = bytearray()
    eof = False
    with open(path, "rb") as fh:
        while True:
            following = buf.find(marker, 1)
            while following < 0 and not eof:
                searched = max(len(buf) - len(marker), 1)
                more = fh.read(block)
                eof = not more
                buf += more
                following = buf.find(marker, searched)
            end = len(buf) if following < 0 else following
            if end == 0:
                return
            line = 0
            for _ in range(8):  # TIMESTEP, its value, NUMBER OF ..., the count, BOX BOUNDS and 3 rows
                line = buf.find(b"\n", line) + 1
            body = buf.find(b"\n", line) + 1
            yield bytes(buf[line:body]).decode().split()[2:], bytes(buf[body:end])
            del buf[:end]


def read_pandas(path: Path, sep: str = " ") -> int:
    """Each snapshot's body through pandas' C parser (``pd.read_csv(engine="c")``), as named columns.

    With ``sep=" "`` the trailing space LIGGGHTS writes makes one empty field
    more than there are names: it is named and left out by ``usecols``.
    """
    import pandas as pd

    rows = 0
    for names, body in snapshot_bodies(path):
        if sep == " ":
            frame = pd.read_csv(io.BytesIO(body), sep=" ", header=None, names=[*names, "_trailing"],
                                usecols=names, engine="c")
        else:
            frame = pd.read_csv(io.BytesIO(body), sep=sep, header=None, names=names, engine="c")
        rows += len(frame)
    return rows


#: pandas' C parser two ways: the issue's ``sep=" "``, and ``sep=r"\s+"``, which also reads padded
#: columns and tabs, as iter_snapshots does.
PANDAS = {"pandas": " ", "pandas-ws": r"\s+"}
READERS = {"fast": read_fast, **{name: functools.partial(read_pandas, sep=sep) for name, sep in PANDAS.items()},
           "pizza": read_pizza_style, "comprehension": read_comprehension}


def differing_values(path: Path) -> tuple[int, int]:
    """How many values of the dump pandas reads as another double than iter_snapshots (that is, ``float()``)."""
    import numpy as np
    import pandas as pd

    from post.readers import iter_snapshots

    differ = total = 0
    for snap, (names, body) in zip(iter_snapshots(path), snapshot_bodies(path)):
        frame = pd.read_csv(io.BytesIO(body), sep=r"\s+", header=None, names=names, engine="c")
        mine, theirs = snap.data.to_numpy(dtype=float), frame.to_numpy(dtype=float)
        differ += int(np.sum(mine.view(np.int64) != theirs.view(np.int64)))
        total += mine.size
    return differ, total


def measure(which: str, path: Path, warmup: Path | None = None) -> dict:
    import numpy  # noqa: F401  (import cost not timed)
    import pandas  # noqa: F401

    import post.readers  # noqa: F401

    warmup_seconds = 0.0
    if which != "pizza" and which != "comprehension" and warmup is not None:
        # Loads numba and the cached machine code of the row parser, as importing does for the others;
        # pandas' first read_csv call sets itself up too.
        start = time.perf_counter()
        READERS[which](warmup)
        warmup_seconds = time.perf_counter() - start
    baseline_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    start = time.perf_counter()
    rows = READERS[which](path)
    seconds = time.perf_counter() - start
    return {"rows": rows, "seconds": seconds, "warmup_seconds": warmup_seconds,
            "baseline_rss_mb": baseline_kb / 1024,
            "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}


def run_measure(which: str, path: Path, warmup: Path) -> dict:
    """``measure`` in a fresh interpreter, so that peak RSS belongs to one reader and one file."""
    command = [sys.executable, __file__, "--measure", which, "--file", str(path), "--warmup", str(warmup)]
    return json.loads(subprocess.run(command, check=True, capture_output=True, text=True).stdout)


def rss_growth(label: str, run: dict, file_mb: float, snapshot_mb: float) -> float:
    growth = run["peak_rss_mb"] - run["baseline_rss_mb"]
    print(f"fast reader RSS growth on the {label} file ({file_mb:.0f} MB): {growth:.0f} MB "
          f"= {growth / snapshot_mb:.1f} snapshots' text")
    return growth


def ram_quarter_check(snapshot: Path, warmup: Path, workdir: Path, snapshot_mb: float, small_growth: float) -> None:
    """Stream a dump larger than a quarter of RAM; RSS must grow no more than on the small files."""
    ram_mb = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 1e6
    huge = workdir / "ram_quarter.dump"
    try:
        replicate(snapshot, huge, ram_mb / 4 * 1.05)
        mb = huge.stat().st_size / 1e6
        run = run_measure("fast", huge, warmup)
        print(f"fast reader on a dump over a quarter of RAM ({mb:.0f} MB of {ram_mb:.0f} MB): "
              f"{run['rows']} rows in {run['seconds']:.1f} s = {mb / run['seconds']:.0f} MB/s")
        growth = rss_growth("RAM-quarter", run, mb, snapshot_mb)
        assert growth <= small_growth + 4 * snapshot_mb + 16, "RSS grows with the file: it is not streamed"
    finally:
        huge.unlink(missing_ok=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size-mb", type=float, default=200.0)
    parser.add_argument("--workdir", type=Path, default=None)
    parser.add_argument("--repeat", type=int, default=3, help="runs per reader; the fastest is reported")
    parser.add_argument("--ram-quarter", action="store_true",
                        help="also stream a dump larger than a quarter of RAM and check memory stays bounded")
    parser.add_argument("--measure", choices=sorted(READERS), help=argparse.SUPPRESS)
    parser.add_argument("--file", type=Path, help=argparse.SUPPRESS)
    parser.add_argument("--warmup", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.measure:
        print(json.dumps(measure(args.measure, args.file, args.warmup)))
        return
    workdir = args.workdir or Path(tempfile.mkdtemp(prefix="bench_readers_"))
    workdir.mkdir(parents=True, exist_ok=True)
    snapshot = make_snapshot(workdir)
    big = workdir / "big.dump"
    copies, snapshot_bytes = replicate(snapshot, big, args.size_mb)
    size_mb = big.stat().st_size / 1e6
    print(f"dump: {big} {size_mb:.1f} MB, {copies} snapshots of {snapshot_bytes / 1e6:.2f} MB "
          f"(one real LIGGGHTS snapshot replicated)")
    warmup = make_warmup(snapshot, workdir / "warmup.dump")
    results = {}
    for which in READERS:
        # Best of three fresh processes: the machine is shared, so the fastest run is the least disturbed.
        runs = [run_measure(which, big, warmup) for _ in range(args.repeat)]
        results[which] = r = min(runs, key=lambda run: run["seconds"])
        print(f"{which:>13}: {r['rows']} rows in {r['seconds']:.2f} s = {size_mb / r['seconds']:.1f} MB/s, "
              f"peak RSS {r['peak_rss_mb']:.0f} MB (after imports {r['baseline_rss_mb']:.0f} MB, "
              f"growth {r['peak_rss_mb'] - r['baseline_rss_mb']:.0f} MB)")
    assert len({r["rows"] for r in results.values()}) == 1
    fast = results["fast"]["seconds"]
    warm = results["fast"]["warmup_seconds"]
    print(f"speed-up vs pizza.py style: {results['pizza']['seconds'] / fast:.1f}x (target >= 10x), "
          f"vs list comprehension: {results['comprehension']['seconds'] / fast:.1f}x; "
          f"fast reader {size_mb / fast:.0f} MB/s (target >= 100 MB/s)")
    print(f"one-off load of the compiled row parser in a fresh process: {warm:.2f} s; counting it, "
          f"{size_mb / (fast + warm):.0f} MB/s = {results['pizza']['seconds'] / (fast + warm):.1f}x pizza.py style")
    # The issue-18 rule: the compiled parser stays only while it beats pandas' C parser on the same bodies.
    for name in PANDAS:
        print(f"vs {name}: {results[name]['seconds'] / fast:.2f}x ({size_mb / results[name]['seconds']:.0f} MB/s); "
              f"counting the one-off loads, {(results[name]['seconds'] + results[name]['warmup_seconds']) / (fast + warm):.2f}x")
    differ, total = differing_values(snapshot)
    print(f"pandas: {differ} of {total} values of the snapshot differ from float()'s double")
    # Memory must not grow with the file: compare with a file a quarter the size.
    quarter = workdir / "quarter.dump"
    replicate(snapshot, quarter, args.size_mb / 4)
    small = run_measure("fast", quarter, warmup)
    snapshot_mb = snapshot_bytes / 1e6
    rss_growth("full", results["fast"], size_mb, snapshot_mb)
    small_growth = rss_growth("quarter", small, quarter.stat().st_size / 1e6, snapshot_mb)
    if args.ram_quarter:
        ram_quarter_check(snapshot, warmup, workdir, snapshot_mb, small_growth)


if __name__ == "__main__":
    main()
