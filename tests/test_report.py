"""Run-folder post-processing (post.rundir) and the HTML report (post.report) on a real smoke run.

Every expected value is computed here from the raw files the run wrote
(history.txt, screen.txt, the dump headers), not from post's functions.
"""
from __future__ import annotations

import json
import re
import shutil
from html.parser import HTMLParser
from pathlib import Path

import meshio
import numpy as np
import pytest
from PIL import Image

from post.report import write_report
from post.pictures import post_process
from srmgen import runfolder
from srmgen.assess import assess_run
from srmgen.errors import InputError
from srmgen.runfolder import METRICS_FILE, read_history

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def posted(smoke_run) -> dict:
    return post_process(smoke_run)


@pytest.fixture(scope="module")
def report_html(smoke_run, posted) -> str:
    return write_report(smoke_run).read_text()


def _dump_cycles(run: Path) -> list[int]:
    return sorted(int(m.group(1)) for p in (run / "dumps").iterdir()
                  if (m := re.fullmatch(r"particles_c(\d+)\.txt", p.name)))


def _header_count(path: Path, item: str) -> int:
    """The number under ``ITEM: NUMBER OF <item>`` of a one-snapshot dump."""
    lines = path.read_text().splitlines()
    return int(lines[lines.index(f"ITEM: NUMBER OF {item}") + 1])


def _nearest_history(history, step: int):
    return history.iloc[int(np.argmin(np.abs(history["step"].to_numpy() - step)))]


def _snapshot_rows(posted) -> list[dict]:
    """The rows of metrics.json with dump metrics (the snapshot cycles)."""
    return [row for row in posted["metrics"]["cycles"] if row["snapshot"]]


def _strict_json(text: str):
    def refuse(name):
        raise ValueError(f"non-standard JSON constant {name}")
    return json.loads(text, parse_constant=refuse)


@pytest.mark.liggghts
def test_metrics_json_is_strict_and_covers_every_dumped_cycle(smoke_run, posted):
    metrics = _strict_json((smoke_run / METRICS_FILE).read_text())
    assert metrics == posted["metrics"]
    assert [row["cycle"] for row in metrics["cycles"] if row["snapshot"]] == _dump_cycles(smoke_run)
    assert [row["cycle"] for row in metrics["cycles"]] == list(range(metrics["cycles"][-1]["cycle"] + 1))
    if metrics["run"]["status"] == "complete":
        assert metrics["cycles"][-1]["cycle"] == metrics["run"]["cycles_planned"]
    assert metrics["final"]["cycle"] == metrics["cycles"][-1]["cycle"]
    assert not list(smoke_run.glob(f".{METRICS_FILE}.*")), "temporary file left behind"


@pytest.mark.liggghts
def test_plastic_strain_is_the_platen_displacement_at_each_cycles_end(smoke_run, posted):
    rows = posted["metrics"]["cycles"]
    assert rows[0]["plastic_axial_strain"] == 0.0 and rows[0]["axial_strain"] == 0.0
    screen = (smoke_run / "screen.txt").read_text()
    h0 = float(re.search(r"^SRMGEN prepared .* height_m (\S+)", screen, re.M).group(1))
    # The mesh dump (6 significant digits) gives the platen height to ~1e-6 m.
    assert rows[0]["height_m"] == pytest.approx(h0, abs=2e-6)
    history = read_history(smoke_run / "history.txt")
    assert len(rows) > 1
    for row in rows[1:]:
        cycle = history[history["cycle"] == row["cycle"]]
        after = history[history["cycle"] == row["cycle"] + 1]
        # the platen at the cycle's end is the cycle-end dump's (row height_m, 1 um digits); the history
        # reaches that instant between two samples (the last cycle: past its last one), within the
        # strain change over that sampling interval
        samples = [*cycle["height_m"].iloc[-1 if len(after) else -2:], *after["height_m"].iloc[:1]]
        interval = abs(samples[1] - samples[0]) / h0
        at_end = (h0 - row["height_m"]) / h0
        assert row["plastic_axial_strain"] == pytest.approx(at_end, abs=1e-5 + interval)
        strain = (h0 - cycle["height_m"]) / h0
        assert row["resilient_axial_strain"] == pytest.approx(strain.max() - strain.min(), rel=0.02)


@pytest.mark.liggghts
def test_porosity_from_the_dumps_agrees_with_the_decks_column(smoke_run, posted):
    history = read_history(smoke_run / "history.txt")
    for row in _snapshot_rows(posted):
        deck = _nearest_history(history, row["step"])["porosity"]
        assert abs(row["porosity"] - deck) < 0.01
        # Overlaps and wall caps are solid the deck counts; removing them leaves more pore space.
        assert row["porosity"] > row["porosity_history"]


@pytest.mark.liggghts
def test_coordination_number_counts_the_contact_dump(smoke_run, posted):
    for row in _snapshot_rows(posted):
        k = row["cycle"]
        contacts = _header_count(smoke_run / "dumps" / f"contacts_c{k}.txt", "ENTRIES")
        particles = _header_count(smoke_run / "dumps" / f"particles_c{k}.txt", "ATOMS")
        assert (row["contacts"], row["particles"]) == (contacts, particles)
        assert row["coordination_number"] == pytest.approx(2 * contacts / particles, rel=1e-12)
        assert 0 < row["rattlers"] < particles


@pytest.mark.liggghts
def test_fabric_tensors_have_unit_trace(posted):
    for row in _snapshot_rows(posted):
        for key in ("fabric", "force_fabric"):
            tensor = np.array(row[key])
            assert np.trace(tensor) == pytest.approx(1.0, abs=1e-12)
            assert np.allclose(tensor, tensor.T)
        assert sum(row["fabric_eigenvalues"]) == pytest.approx(1.0, abs=1e-12)
        assert row["vertical_force_share"] == pytest.approx(row["force_fabric"][2][2], abs=1e-15)
        assert 0.2 < row["vertical_force_share"] < 0.8


@pytest.mark.liggghts
def test_love_weber_stress_matches_the_wall_stresses(smoke_run, posted):
    history = read_history(smoke_run / "history.txt")
    for row in _snapshot_rows(posted):
        sigma = np.array(row["love_weber_stress_pa"])
        sample = _nearest_history(history, row["step"])
        assert abs(sigma[2, 2] / sample["sig_axial_pa"] - 1) < 0.05
        assert abs(0.5 * (sigma[0, 0] + sigma[1, 1]) / sample["sig_lateral_pa"] - 1) < 0.05
        assert abs(row["axial_stress_rel_diff"]) < 0.05 and abs(row["lateral_stress_rel_diff"]) < 0.05
        # The top platen's force summed over the wall-contact dump agrees with the deck's sensor.
        assert row["platen_axial_stress_pa"] == pytest.approx(sample["sig_axial_pa"], rel=0.02)


class _Links(HTMLParser):
    def __init__(self):
        super().__init__()
        self.hrefs, self.images = [], []

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if tag == "a":
            self.hrefs.append(attrs.get("href"))
        if tag == "img":
            self.images.append(attrs.get("src", ""))


@pytest.mark.liggghts
def test_report_links_every_picture_and_paraview_file(smoke_run, posted, report_html):
    report = smoke_run / "report"
    links = _Links()
    links.feed(report_html)
    files = [f["file"] for f in posted["figures"]]
    last = posted["metrics"]["cycles"][-1]["cycle"]
    expected = {"stress_history.png", "plastic_strain.png", "porosity_c0.png", f"porosity_c{last}.png",
                f"displacement_c0_c{last}.png", "rose_c0.png", f"rose_c{last}.png"}
    assert expected <= set(files)
    assert sorted(p.name for p in report.glob("*.png")) == sorted(files)
    assert set(files) <= set(links.hrefs)
    assert len(links.images) == len(files) and all(src.startswith("data:image/png;base64,") for src in links.images)
    for name in files:
        data = (report / name).read_bytes()
        assert data.startswith(PNG_SIGNATURE) and len(data) > 20_000, name
        with Image.open(report / name) as image:
            assert min(image.size) > 300, name
    vtu = [f["file"] for f in posted["vtk"]]
    assert set(vtu) <= set(links.hrefs) and all((report / v).is_file() for v in vtu)
    assert not re.search(r"(src|href)=\"(https?:)?//", report_html), "external asset"
    status = posted["metrics"]["run"]["status"]
    assert ("FAILED" in report_html) == (status == "failed")


@pytest.mark.liggghts
def test_vtu_files_hold_the_particles_and_contacts(smoke_run, posted):
    last = posted["metrics"]["cycles"][-1]
    particles = meshio.read(smoke_run / "report" / "vtk" / f"particles_c{last['cycle']}.vtu")
    assert len(particles.points) == last["particles"]
    moved = particles.point_data["displacement"]
    assert moved.shape == (last["particles"], 3) and np.isfinite(moved).all() and np.abs(moved).max() > 0
    contacts = meshio.read(smoke_run / "report" / "vtk" / f"contacts_c{last['cycle']}.vtu")
    assert contacts.cells_dict["line"].shape == (last["contacts"], 2)


@pytest.mark.liggghts
def test_failed_run_is_reported_as_failed(smoke_run, tmp_path):
    """The real run cut back to a run killed during its last cycle, then assessed by srmgen itself."""
    run = tmp_path / "killed"
    shutil.copytree(smoke_run, run, ignore=shutil.ignore_patterns("restart", "report", METRICS_FILE))
    last = _dump_cycles(run)[-1]
    for path in (run / "dumps").glob(f"*_c{last}[._]*"):
        path.unlink()
    lines = (run / "history.txt").read_text().splitlines(keepends=True)
    cycle_column = lines[0].split().index("cycle")
    (run / "history.txt").write_text("".join(
        [lines[0]] + [line for line in lines[1:] if int(float(line.split()[cycle_column])) < last]))
    planned = runfolder.read_json(run / "manifest.json")["cycles"]
    summary = assess_run(run, cycles=planned, returncode=None, errors=[], nan_lines=[],
                         interrupted="SIGTERM", executions=[{"screen": "screen.txt", "wall_time_s": 1.0}])
    runfolder.write_json_atomic(run / "summary.json", summary)
    runfolder.set_status(run, summary["status"], reason=summary["failure"])
    page = write_report(run).read_text()
    assert summary["status"] == "failed" and "interrupted (SIGTERM)" in summary["failure"]
    block = re.search(r'<div class="status failed">(.*?)</div>', page, re.S)
    assert block and "FAILED" in block.group(1) and "interrupted (SIGTERM)" in block.group(1)
    assert "COMPLETE" not in page
    metrics = _strict_json((run / METRICS_FILE).read_text())
    assert metrics["run"]["status"] == "failed"
    assert [row["cycle"] for row in metrics["cycles"]] == list(range(last))


def test_only_finished_run_folders_are_accepted(tmp_path):
    with pytest.raises(InputError, match="not an srmgen run folder"):
        post_process(tmp_path)
    runfolder.set_status(tmp_path, "running", pid=1)
    with pytest.raises(InputError, match="'running', not finished"):
        write_report(tmp_path)
    with pytest.raises(InputError, match="not a directory"):
        post_process(tmp_path / "absent")


@pytest.mark.liggghts
def test_the_first_screen_says_why_the_smoke_run_is_not_a_lab_specimen(smoke_run, posted, report_html):
    import html as html_module

    from post import trust
    from srmgen.runfolder import RunFolder

    found = trust.concerns(RunFolder.open(smoke_run), posted["metrics"])
    # 400 particles and a resilient modulus of a few MPa: the smoke case is a smoke test, not a specimen
    assert {"particles", "resilient_modulus"} <= {c.key for c in found}
    assert report_html.index('class="trust"') < report_html.index("<h2>")
    assert all(html_module.escape(c.text) in report_html for c in found)


@pytest.mark.liggghts
def test_the_porosity_maps_say_how_their_mean_relates_to_the_specimen(posted):
    rows = {r["cycle"]: r for r in _snapshot_rows(posted)}
    maps = [f for f in posted["figures"] if f["title"].startswith("Porosity map")]
    assert maps
    for entry in maps:
        cycle = int(entry["title"].rsplit("= ", 1)[1])
        assert f"against {rows[cycle]['porosity']:.3f} for the whole specimen" in entry["caption"]


@pytest.mark.liggghts
def test_the_grading_figure_sets_the_model_against_the_curve_it_was_drawn_from(smoke_run, posted):
    from srmgen.runfolder import RunFolder
    from srmgen.specimen import model_curve

    run = RunFolder.open(smoke_run)
    target = run.manifest["design"]["target_curve"]
    expected = model_curve(run.spec)                  # recomputed from the run's own case
    np.testing.assert_allclose(target["size_mm"], expected.size_mm)
    np.testing.assert_allclose(target["percent_passing"], expected.percent_passing)
    assert sum(c["mass_percent"] for c in run.manifest["design"]["classes"]) == pytest.approx(100.0)
    assert "grading.png" in [f["file"] for f in posted["figures"]]


@pytest.mark.liggghts
def test_the_stress_path_of_a_constant_confinement_test_has_slope_three(smoke_run, posted):
    from post.cyclic import pq_path

    path = pq_path(read_history(smoke_run / runfolder.HISTORY_FILE))
    slope = np.polyfit(path["p_kpa"], path["q_kpa"], 1)[0]
    # sigma3 held by the servo: dq/dp = 3 up to the lateral stress's ripple
    assert slope == pytest.approx(3.0, rel=0.1)
    assert {"pq_path.png", "volumetric_strain.png"} <= {f["file"] for f in posted["figures"]}
