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
    from srmgen import cli, shapes, spherefill

    fills = cli._fills(spherefill, shapes.load_templates()[:2], 5)
    lines = capsys.readouterr().err.splitlines()
    assert [line.split(" done")[0] for line in lines] == ["shapes show: stone filled 1/2", "shapes show: stone filled 2/2"]
    assert all(f"{len(f.radii_m)} spheres" in line for f, line in zip(fills, lines))


def test_a_run_reports_each_preparation_stage_before_the_first_cycle(capsys):
    """The deck's stage lines as they appear in a real screen.txt (smoke run), fed to the run's progress."""
    from srmgen.run import Progress

    progress = Progress(cycles_total=2)
    for line in ["SRMGEN inserted 400 of 400\n", "Step Atoms KinEng\n",
                 "SRMGEN prep compacted porosity 0.4214 height_m 0.1041 sig_ax_pa 188405.05\n",
                 "SRMGEN prep friction_scale 1 porosity 0.3968\n",
                 "SRMGEN probe stiffness_n_per_m 69722.26 lag_s 0.0047 cmd_p -60000 cmd_q 17738.8\n",
                 "SRMGEN prepared porosity 0.3973 target 0.4 height_m 0.1052\n"]:
        progress.feed(line)
    lines = capsys.readouterr().err.splitlines()
    assert [line.split("  elapsed")[0] for line in lines] == [
        "preparing: inserted 400 of 400",
        "preparing: prep compacted porosity 0.4214 height_m 0.1041 sig_ax_pa 188405.05",
        "preparing: prep friction_scale 1 porosity 0.3968",
        "preparing: probe stiffness_n_per_m 69722.26 lag_s 0.0047 cmd_p -60000 cmd_q 17738.8",
        "preparing: prepared porosity 0.3973 target 0.4 height_m 0.1052"]
    assert progress.loading_started is not None and progress.cycle == 0
