"""The study's findings, measured on a reproduction campaign: one row per finding, with the seed spread.

A campaign folder (``srmgen sweep`` / ``srmgen reproduce``; or its record, the same files without
dumps) holds one run folder per case and seed. The runs are grouped by campaign point (every
case key but the seed), each group's quantity is summarised as mean +- sd over its complete
seeds, and each finding of the study (``FINDINGS``, from ``reference/paper.toml [results]``) is
judged against them:

* **holds**: every comparison the finding makes goes the study's way by more than twice its
  standard error (``sqrt(sd_a^2/n_a + sd_b^2/n_b)``);
* **does not hold**: at least one goes the other way by more than that;
* **not resolvable**: the rest (the differences are within the seed spread, or a group has
  fewer than two complete seeds).

A finding is never tuned until it holds: the row reports what was measured.
"""
from __future__ import annotations

import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from srmgen.errors import InputError
from srmgen.runfolder import CAMPAIGN_RESULTS_FILE as RESULTS_FILE

TABLE_JSON = "trends.json"
TABLE_MD = "trends.md"
RESOLVED = 2.0          # a difference counts when it exceeds this many standard errors


# ------------------------------------------------------------------ runs and groups
@dataclass(frozen=True)
class Run:
    """One case's run folder, read for the trend table.

    Attributes
    ----------
    point : str
        The campaign point it belongs to (:func:`point_label`).
    cycles : numpy.ndarray, shape (n,)
        Cycle numbers 0..N of the per-cycle rows.
    porosity, plastic_axial_strain : numpy.ndarray, shape (n,)
        Specimen porosity (fraction: the prepared specimen's, carried by the history's
        volumetric strain at the cycle's end, ``1 - (1 - n0) / (1 - eps_v)``) and plastic axial
        strain (fraction, compression positive) per cycle.
    snapshots : dict
        Cycle -> ``{"vertical_force_share": float, "fabric": 3x3 list}`` at the dumped cycles.
    """

    case: str
    point: str
    seed: int
    status: str
    failure: str
    rock_content_percent: float
    n0: float
    mode: str | None
    frequency_hz: float         # NaN for a roller mode (its frequency is the mode's)
    cell: str
    achieved_porosity: float | None
    cycles: np.ndarray = field(default_factory=lambda: np.zeros(0))
    porosity: np.ndarray = field(default_factory=lambda: np.zeros(0))
    plastic_axial_strain: np.ndarray = field(default_factory=lambda: np.zeros(0))
    snapshots: dict = field(default_factory=dict)

    @property
    def complete(self) -> bool:
        return self.status == "complete"

    def at(self, name: str, cycle: int) -> float | None:
        """``porosity`` or ``plastic_axial_strain`` at ``cycle`` (None past the run's end)."""
        values = getattr(self, name)
        hit = np.nonzero(self.cycles == cycle)[0]
        return float(values[hit[0]]) if hit.size and np.isfinite(values[hit[0]]) else None


def point_label(mode: str | None, rock_content_percent: float, n0: float, frequency_hz: float) -> str:
    """``strong R30 n0=0.35`` for a roller mode, ``lab 5 Hz R30 n0=0.35`` for a frequency-and-stress loading."""
    head = mode if mode else f"lab {frequency_hz:g} Hz"
    return f"{head} R{rock_content_percent:g} n0={n0:g}"


def require_results(folder: str | Path, field: str) -> Path:
    """``folder`` as a Path, refused (InputError on ``field``) unless it holds a campaign's results."""
    folder = Path(folder)
    if not (folder / RESULTS_FILE).is_file():
        raise InputError(field, f"{folder} holds no campaign results ({RESULTS_FILE})",
                         "a campaign folder or record made by srmgen sweep / srmgen reproduce")
    return folder


def read_runs(folder: str | Path) -> list[Run]:
    """Every case of a campaign folder (or its record), in the campaign's order."""
    folder = Path(folder)
    results = json.loads((folder / RESULTS_FILE).read_text())
    return [read_run(folder / "cases" / f"{row['case']}.toml", folder / row["run_dir"], row)
            for row in results["cases"]]


def read_run(case_file: Path, run_dir: Path, row: dict) -> Run:
    """One case: its spec as the campaign derived it, its results row and, when it ran to the end,
    its run folder's per-cycle metrics. (A case never started has no run folder.)"""
    case = tomllib.loads(case_file.read_text())
    material, loading = case["material"], case.get("loading", {})
    mode = loading.get("mode")
    fields = dict(case=row["case"], seed=int(case["seed"]), status=row["status"], failure=row.get("failure") or "",
                  rock_content_percent=float(material["rock_content_percent"]), n0=float(material["n0"]), mode=mode,
                  frequency_hz=float(loading.get("frequency_hz", math.nan)),
                  cell=case.get("specimen", {}).get("cell", "cylinder"), achieved_porosity=row.get("achieved_porosity"))
    fields["point"] = point_label(mode, fields["rock_content_percent"], fields["n0"], fields["frequency_hz"])
    metrics_path = run_dir / "metrics.json"
    if row["status"] != "complete" or not metrics_path.is_file():
        return Run(**fields)
    rows = json.loads(metrics_path.read_text())["cycles"]
    column = lambda key: np.array([np.nan if r.get(key) is None else r[key] for r in rows], dtype=float)  # noqa: E731
    snapshots = {r["cycle"]: {"vertical_force_share": r.get("vertical_force_share"), "fabric": r.get("fabric")}
                 for r in rows if r.get("snapshot") and r.get("vertical_force_share") is not None}
    # the porosity from the prepared specimen's and the volumetric strain, both from the history: one
    # source for every cycle (the snapshot rows' deck porosity is sampled at the dump step, the others
    # at the interpolated cycle end, which differ by ~1e-3 under a 29 Hz loading's fast breathing)
    porosity = 1.0 - (1.0 - rows[0]["porosity_history"]) / (1.0 - column("volumetric_strain"))
    return Run(**fields, cycles=column("cycle").astype(int), porosity=porosity,
               plastic_axial_strain=column("plastic_axial_strain"), snapshots=snapshots)


@dataclass(frozen=True)
class Stat:
    """Mean +- sample sd of one quantity over a group's complete seeds (``values`` by seed)."""

    values: dict

    @property
    def n(self) -> int:
        return len(self.values)

    @property
    def mean(self) -> float:
        return float(np.mean(list(self.values.values()))) if self.values else math.nan

    @property
    def sd(self) -> float:
        return float(np.std(list(self.values.values()), ddof=1)) if self.n > 1 else math.nan

    def text(self, scale: float = 1.0, digits: int = 3) -> str:
        if not self.values:
            return "no complete run"
        sd = "" if self.n < 2 else f" +- {scale * self.sd:.{digits}g}"
        return f"{scale * self.mean:.{digits}g}{sd} ({self.n})"

    def as_dict(self) -> dict:
        return {"mean": self.mean, "sd": None if self.n < 2 else self.sd, "n": self.n,
                "by_seed": {str(k): v for k, v in self.values.items()}}


def stat(runs: list[Run], point: str, quantity) -> Stat:
    """``quantity(run)`` (None when it has no value) over the complete runs of ``point``."""
    values = {r.seed: quantity(r) for r in runs if r.point == point and r.complete}
    return Stat({seed: v for seed, v in values.items() if v is not None})


def order_verdict(stats: list[Stat]) -> str:
    """Whether ``stats[0] > stats[1] > ...`` holds, does not hold, or cannot be told from the seeds."""
    if any(s.n < 2 for s in stats):
        return "not resolvable"
    signs = []
    for a, b in zip(stats, stats[1:]):
        se = math.sqrt(a.sd ** 2 / a.n + b.sd ** 2 / b.n)
        diff = a.mean - b.mean
        signs.append(0 if abs(diff) <= RESOLVED * se else (1 if diff > 0 else -1))
    if -1 in signs:
        return "does not hold"
    return "holds" if all(s == 1 for s in signs) else "not resolvable"


# ------------------------------------------------------------------ the findings
def _reduction(cycle: int):
    return lambda r: None if r.at("porosity", cycle) is None else r.porosity[0] - r.at("porosity", cycle)


def _value(name: str, cycle: int):
    return lambda r: r.at(name, cycle)


def _second_half_gain(r: Run) -> float | None:
    """Share of the plastic strain at cycle 100 gained after cycle 50 (0: levelled off by 50)."""
    e50, e100 = r.at("plastic_axial_strain", 50), r.at("plastic_axial_strain", 100)
    return None if e50 is None or e100 is None or e100 == 0 else (e100 - e50) / e100


def _force_share(cycle: int):
    return lambda r: (r.snapshots.get(cycle) or {}).get("vertical_force_share")


def _row(finding: str, study: str, points: list[str], stats: list[Stat], verdict: str, figure: str,
         scale: float = 1.0, unit: str = "", before: list[Stat] | None = None, digits: int = 3) -> dict:
    """A table row; ``before`` (the same quantity at cycle 0, per point) is shown as ``before -> after``."""
    starts = [f"{b.mean * scale:.{digits}g} -> " if b.values else "" for b in before] if before else [""] * len(stats)
    measured = "; ".join(f"{p}: {start}{s.text(scale, digits)}{unit if s.values else ''}"
                         for p, s, start in zip(points, stats, starts))
    return {"finding": finding, "study": study, "measured": measured, "verdict": verdict, "figure": figure,
            "groups": {p: s.as_dict() for p, s in zip(points, stats)}}


def trend_rows(runs: list[Run]) -> list[dict]:
    """One row per finding of the study (``FINDINGS``), judged on ``runs``."""
    strong, weak = "strong R30 n0=0.35", "weak R30 n0=0.35"
    rock = [f"weak R{r} n0=0.25" for r in (50, 30, 70)]
    lab = [f"lab {f} Hz R30 n0=0.35" for f in (1, 5, 10)]
    rows = []
    s, w = stat(runs, strong, _value("porosity", 50)), stat(runs, weak, _value("porosity", 50))
    rows.append(_row("porosity after 50 cycles: strong < weak (R30, n0 0.35)", "0.35 -> 0.22 strong, 0.26 weak",
                     [strong, weak], [s, w], order_verdict([w, s]), "porosity_modes.png",
                     before=[stat(runs, p, _value("porosity", 0)) for p in (strong, weak)], digits=4))
    stats = [stat(runs, p, _reduction(50)) for p in rock]
    rows.append(_row("porosity change over 50 cycles (n(0) - n(50)): R50 > R30 > R70 (weak, n0 0.25)",
                     "R50 > R30 > R70", rock, stats, order_verdict(stats), "porosity_rock.png"))
    stats = [stat(runs, p, _value("plastic_axial_strain", 50)) for p in (strong, weak)]
    rows.append(_row("plastic axial strain after 50 cycles: strong > weak (R30, n0 0.35)", "strong > weak",
                     [strong, weak], stats, order_verdict(stats), "plastic_modes.png", 100, " %"))
    stats = [stat(runs, p, _value("plastic_axial_strain", 50)) for p in rock]
    rows.append(_row("plastic axial strain after 50 cycles: R50 > R30 > R70 (weak, n0 0.25)", "R50 > R30 > R70",
                     rock, stats, order_verdict(stats), "plastic_rock.png", 100, " %"))
    stats = [stat(runs, p, _second_half_gain) for p in reversed(rock)]
    rows.append(_row("cycles 50-100, share of the plastic strain gained: R70 > R30 > R50 (R50 levels off near 20, "
                     "R30 at 40-50, R70 keeps rising)", "R70 > R30 > R50", list(reversed(rock)), stats,
                     order_verdict(stats), "plastic_rock.png"))
    start, end = stat(runs, strong, _force_share(0)), stat(runs, strong, _force_share(50))
    verdict = order_verdict([end, start])
    if verdict == "holds" and end.mean + RESOLVED * end.sd / math.sqrt(end.n) < 0.60:
        verdict = "does not hold"        # it rises, but not to the study's 60 %
    rows.append(_row("vertical contact-force share: about 1/3 -> over 60 % after 50 cycles (strong)",
                     "0.33 -> > 0.60", [f"{strong} N0", f"{strong} N50"], [start, end], verdict, "force_share.png"))
    stats = [stat(runs, p, _value("plastic_axial_strain", 50)) for p in lab]
    rows.append(_row("lab loading, axial strain after 50 cycles: 1 Hz > 5 Hz > 10 Hz", "1 > 5 > 10 Hz",
                     lab, stats, order_verdict(stats), "lab_frequency.png", 100, " %"))
    return rows


def markdown(rows: list[dict]) -> str:
    """The trend table as Markdown."""
    lines = ["| finding | the study | srmgen: mean +- sd (complete seeds) | verdict | figure |",
             "| --- | --- | --- | --- | --- |"]
    lines += [f"| {r['finding']} | {r['study']} | {r['measured']} | **{r['verdict']}** | [{r['figure']}]({r['figure']}) |"
              for r in rows]
    return "\n".join(lines) + "\n"


def runs_table(runs: list[Run]) -> list[dict]:
    """One line per run: what the table was computed from."""
    return [{"case": r.case, "point": r.point, "seed": r.seed, "status": r.status, "failure": r.failure,
             "cell": r.cell, "achieved_porosity": r.achieved_porosity,
             "porosity_at_50": r.at("porosity", 50), "plastic_axial_strain_at_50": r.at("plastic_axial_strain", 50)}
            for r in runs]


# ------------------------------------------------------------------ the files
FIGURES = ("porosity_modes.png", "porosity_rock.png", "plastic_modes.png", "plastic_rock.png", "force_share.png",
           "fabric_roses.png", "lab_frequency.png")


def write_trends(folder: str | Path) -> Path:
    """``trends.json``, ``trends.md`` and the figures, in ``folder`` (a campaign folder or its record).

    Returns the path of ``trends.md``.
    """
    from . import trend_plots as tp      # matplotlib only for the writer

    folder = Path(folder)
    runs = read_runs(folder)
    rows = trend_rows(runs)
    strong, weak = "strong R30 n0=0.35", "weak R30 n0=0.35"
    rock = [f"weak R{r} n0=0.25" for r in (30, 50, 70)]
    lab = [f"lab {f} Hz R30 n0=0.35" for f in (1, 5, 10)]
    tp.against_cycles(runs, [strong, weak], "porosity", folder / "porosity_modes.png", "Porosity",
                      "Porosity, strong and weak vibration (R30, n0 0.35)")
    tp.against_cycles(runs, rock, "porosity", folder / "porosity_rock.png", "Porosity",
                      "Porosity per rock content (weak vibration, n0 0.25)")
    tp.against_cycles(runs, [strong, weak], "plastic_axial_strain", folder / "plastic_modes.png",
                      "Plastic axial strain (%)", "Plastic axial strain, strong and weak (R30, n0 0.35)", 100)
    tp.against_cycles(runs, rock, "plastic_axial_strain", folder / "plastic_rock.png", "Plastic axial strain (%)",
                      "Plastic axial strain per rock content (weak vibration, n0 0.25)", 100)
    tp.force_share(runs, strong, folder / "force_share.png")
    tp.fabric_roses(runs, strong, (0, 50), folder / "fabric_roses.png")
    tp.against_cycles(runs, lab, "plastic_axial_strain", folder / "lab_frequency.png", "Plastic axial strain (%)",
                      "Laboratory loading (sigma3 200, sigma1 200-600 kPa) at 1, 5, 10 Hz", 100)
    from srmgen import runfolder

    runfolder.write_json_atomic(folder / TABLE_JSON, {"findings": rows, "runs": runs_table(runs),
                                                      "resolved_at_standard_errors": RESOLVED})
    text = markdown(rows)
    runfolder.replace_atomic(folder / TABLE_MD, lambda tmp: tmp.write_text(text), "--out")
    return folder / TABLE_MD
