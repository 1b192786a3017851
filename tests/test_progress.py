"""A batch's progress line: counts, elapsed time and an ETA at the mean pace."""
from __future__ import annotations

from srmgen.progress import Tally


def test_the_eta_follows_the_mean_pace_of_the_tasks_done(capsys):
    now = [100.0]
    tally = Tally(total=4, what="run", prefix="diagnose", clock=lambda: now[0])
    assert tally.line() == "diagnose: run 0/4 done, elapsed 0 s, ETA --"
    now[0] = 130.0
    tally.finished("seed 1")
    now[0] = 160.0
    tally.finished()
    # 2 tasks in 60 s: 30 s each, 2 left
    assert tally.eta_s(160.0) == 60.0
    assert capsys.readouterr().err.splitlines() == [
        "diagnose: run 1/4 done, elapsed 30 s, ETA 90 s (seed 1)", "diagnose: run 2/4 done, elapsed 60 s, ETA 60 s"]


def test_a_silent_tally_counts_without_printing(capsys):
    tally = Tally(total=2, what="stone", show=False)
    tally.finished()
    assert tally.done == 1 and capsys.readouterr().err == ""


def test_shapes_show_reports_each_stone_it_fills(capsys):
    from srmgen import cli, multisphere, shapes

    fills = cli._fills(multisphere, shapes.load_templates()[:2], 5)
    lines = capsys.readouterr().err.splitlines()
    assert [line.split(" done")[0] for line in lines] == ["shapes show: stone filled 1/2", "shapes show: stone filled 2/2"]
    assert all(f"{len(f.radii_m)} spheres" in line for f, line in zip(fills, lines))
