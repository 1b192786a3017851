"""The study's trend table, regenerated from the committed campaign record (runs/paper) and every
row's numbers recomputed from the runs' metrics.json files on their own (statistics module, no
post.trends code), and the README's copy of the table checked against it."""
import json
import math
import shutil
import statistics
import subprocess
import sys
import tomllib

import pytest

RECORD = "runs/paper"


@pytest.fixture(scope="module")
def regenerated(repo, tmp_path_factory):
    copy = tmp_path_factory.mktemp("record") / "paper"
    shutil.copytree(repo / RECORD, copy)
    for name in ("trends.md", "trends.json"):
        (copy / name).unlink()
    done = subprocess.run([sys.executable, "-m", "srmgen.cli", "reproduce", "--table-only", "--out", str(copy)],
                          capture_output=True, text=True, cwd=copy.parent)
    assert done.returncode == 0, done.stderr
    return copy


def test_the_table_regenerates_as_committed(regenerated, repo):
    assert (regenerated / "trends.md").read_text() == (repo / RECORD / "trends.md").read_text()
    for figure in {row["figure"] for row in json.loads((regenerated / "trends.json").read_text())["findings"]}:
        assert (regenerated / figure).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", figure


def by_point(record):
    """Complete runs' metrics rows grouped by campaign point, read straight from the files."""
    groups = {}
    for row in json.loads((record / "results.json").read_text())["cases"]:
        case = tomllib.loads((record / "cases" / f"{row['case']}.toml").read_text())
        loading, material = case["loading"], case["material"]
        head = loading.get("mode") or f"lab {loading['frequency_hz']:g} Hz"
        point = f"{head} R{material['rock_content_percent']:g} n0={material['n0']:g}"
        if row["status"] == "complete":
            rows = json.loads((record / row["run_dir"] / "metrics.json").read_text())["cycles"]
            groups.setdefault(point, {})[case["seed"]] = {r["cycle"]: r for r in rows}
    return groups


def porosity(rows, cycle):
    return 1 - (1 - rows[0]["porosity_history"]) / (1 - rows[cycle]["volumetric_strain"]) if cycle in rows else None


def quantity(name, rows):
    """The quantity a finding's group is summarised by, for one run's rows (None if absent)."""
    kind, _, arg = name.partition(":")
    if kind == "porosity":
        return porosity(rows, int(arg))
    if kind == "reduction":
        after = porosity(rows, int(arg))
        return None if after is None else porosity(rows, 0) - after
    if kind == "plastic":
        return rows[int(arg)]["plastic_axial_strain"] if int(arg) in rows else None
    if kind == "gain":
        if 100 not in rows:
            return None
        e50, e100 = rows[50]["plastic_axial_strain"], rows[100]["plastic_axial_strain"]
        return (e100 - e50) / e100
    if kind == "share":
        return rows[int(arg)].get("vertical_force_share") if int(arg) in rows else None
    raise ValueError(name)


#: Each row's groups as (point, quantity), in the table's order.
ROWS = [
    [("strong R30 n0=0.35", "porosity:50"), ("weak R30 n0=0.35", "porosity:50")],
    [(f"weak R{r} n0=0.25", "reduction:50") for r in (50, 30, 70)],
    [("strong R30 n0=0.35", "plastic:50"), ("weak R30 n0=0.35", "plastic:50")],
    [(f"weak R{r} n0=0.25", "plastic:50") for r in (50, 30, 70)],
    [(f"weak R{r} n0=0.25", "gain:") for r in (70, 30, 50)],
    [("strong R30 n0=0.35", "share:0"), ("strong R30 n0=0.35", "share:50")],
    [(f"lab {f} Hz R30 n0=0.35", "plastic:50") for f in (1, 5, 10)],
]


def independent_verdict(samples, larger_first=True):
    if any(len(s) < 2 for s in samples):
        return "not resolvable"
    signs = []
    for a, b in zip(samples, samples[1:]):
        se = math.sqrt(statistics.variance(a) / len(a) + statistics.variance(b) / len(b))
        diff = statistics.mean(a) - statistics.mean(b)
        signs.append(0 if abs(diff) <= 2 * se else (1 if diff > 0 else -1))
    return "does not hold" if -1 in signs else ("holds" if all(s == 1 for s in signs) else "not resolvable")


def test_every_rows_numbers_and_verdict_from_the_metrics_files(regenerated):
    groups = by_point(regenerated)
    findings = json.loads((regenerated / "trends.json").read_text())["findings"]
    assert len(findings) == len(ROWS)
    for row, spec in zip(findings, ROWS):
        samples = []
        for point, name in spec:
            label = f"{point} N{name.split(':')[1]}" if name.startswith("share") else point
            group = row["groups"][label]
            values = {seed: quantity(name, rows) for seed, rows in groups.get(point, {}).items()}
            values = {seed: v for seed, v in values.items() if v is not None}
            assert group["n"] == len(values), (row["finding"], label)
            if values:
                assert group["mean"] == pytest.approx(statistics.mean(values.values()), rel=1e-12, abs=1e-15)
            if len(values) > 1:
                assert group["sd"] == pytest.approx(statistics.stdev(values.values()), rel=1e-9, abs=1e-15)
            samples.append(list(values.values()))
        # the first finding claims strong < weak: its order is checked with weak first
        ordered = samples[::-1] if row is findings[0] or "share" in spec[0][1] else samples
        expected = independent_verdict(ordered)
        if "share" in spec[0][1] and expected == "holds":
            end = samples[1]
            if statistics.mean(end) + 2 * statistics.stdev(end) / math.sqrt(len(end)) < 0.60:
                expected = "does not hold"
        assert row["verdict"] == expected, row["finding"]


def test_the_readme_shows_the_table(repo):
    readme = (repo / "README.md").read_text()
    for line in (repo / RECORD / "trends.md").read_text().splitlines()[2:]:
        finding = line.split(" | ")[0].lstrip("| ")
        assert finding in readme, finding


def test_the_record_holds_metrics_but_no_dumps(repo):
    record = repo / RECORD
    assert not list(record.rglob("*.restart")) and not list(record.rglob("particles_*"))
    runs = json.loads((record / "results.json").read_text())["cases"]
    assert len(runs) >= 45
    complete = [r for r in runs if r["status"] == "complete"]
    for r in complete:
        assert (record / r["run_dir"] / "metrics.json").is_file()


def test_recommend_interpolates_the_record_bilinearly(repo, regenerated):
    """R 40 %, n0 0.30 lies midway between the campaign's R 30/50 and n0 0.25/0.35 points: each
    mode's final porosity is the mean of the four corners' seed means, at the last cycle all reached."""
    done = subprocess.run([sys.executable, "-m", "srmgen.cli", "recommend", "--rock-content", "40", "--n0", "0.30",
                           "--campaign", str(regenerated), "--json"], capture_output=True, text=True, cwd=repo)
    assert done.returncode == 0, done.stderr
    advice = {m["mode"]: m for m in json.loads(done.stdout)["modes"]}
    groups = by_point(regenerated)
    for mode in ("strong", "weak"):
        corners = [groups[f"{mode} R{r} n0={n}"] for r in (30, 50) for n in (0.25, 0.35)]
        last = min(max(rows) for corner in corners for rows in corner.values())
        expected = statistics.mean(statistics.mean(porosity(rows, last) for rows in corner.values())
                                   for corner in corners)
        assert advice[mode]["cycles"] == last
        assert advice[mode]["final_porosity_mean"] == pytest.approx(expected, rel=1e-12)


def test_recommend_refuses_outside_the_campaign(repo, regenerated):
    done = subprocess.run([sys.executable, "-m", "srmgen.cli", "recommend", "--rock-content", "85", "--n0", "0.30",
                           "--campaign", str(regenerated)], capture_output=True, text=True, cwd=repo)
    assert done.returncode == 2 and done.stdout == ""
    [line] = done.stderr.strip().splitlines()
    assert line.startswith("srmgen: error: --rock-content: 85 is outside") and "[30, 70]" in line


@pytest.mark.parametrize("argv, field", [(("recommend", "--rock-content", "40", "--n0", "0.3", "--campaign"), "--campaign"),
                                         (("reproduce", "--table-only", "--out"), "--out")])
def test_a_folder_without_campaign_results_is_refused(repo, tmp_path, argv, field):
    done = subprocess.run([sys.executable, "-m", "srmgen.cli", *argv, str(tmp_path)], capture_output=True, text=True,
                          cwd=repo)
    assert done.returncode == 2 and done.stdout == ""
    [line] = done.stderr.strip().splitlines()
    assert line.startswith(f"srmgen: error: {field}: ") and "results.json" in line
    assert list(tmp_path.iterdir()) == []
