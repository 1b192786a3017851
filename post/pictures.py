"""The pictures of a post-processed run folder (``srmgen post DIR``).

From one pass of :func:`post.rundir.analyse` over the dumps and the
history, :func:`post_process` writes ``metrics.json`` and, in
``report/``, the PNG pictures (stress and strain history, strain per
cycle, q-eps_a loops, resilient modulus and damping ratio, plastic strain
against log N, porosity and displacement maps, contact-force roses) and
the ParaView files in ``report/vtk/``, listed with captions in
``report/figures.json`` for :mod:`post.report`.

The analysis of the run folder is :mod:`post.rundir`'s; this module only
draws it (it imports the analysis, never the reverse). Lengths in m,
stresses in Pa inside; the pictures show mm, kPa and % as labelled.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from post import cyclic, paraview, plots, views3d
from post.fabric import contact_normals, displacements, normal_force_magnitude, orientation_rose, vertical_force_share
from post.macro import local_porosity, section_grid
from post.plots import plt
from post.rundir import (PROBE_RADIUS_FRACTION, STUDY_PROBE_RADIUS_M, Analysis, CycleState, analyse, probe_radius,
                         reference, to_json)
from srmgen import runfolder
from srmgen.runfolder import FIGURES_FILE, METRICS_FILE, REPORT_DIR, RunFolder

VTK_DIR = "vtk"
ROSE_BINS = 36


def post_process(run_dir) -> dict:
    """``srmgen post``: metrics.json, the pictures and the ParaView files of a run folder.

    Returns
    -------
    dict
        ``metrics`` (as written to metrics.json), ``metrics_path``,
        ``figures`` and ``vtk`` (lists of ``{"file", "title", "caption"}``
        relative to ``report/``), also written to ``report/figures.json``.
    """
    run = RunFolder.open(run_dir)
    analysis = analyse(run)
    metrics = to_json(analysis.metrics)
    metrics_path = run.path / METRICS_FILE
    # staged: a full disk half way through the pictures leaves the old report/ as it was
    with runfolder.replacing_dir(run.path / REPORT_DIR) as out_dir:
        figures = pictures(run, analysis, out_dir)
        files = vtk_files(run, analysis, out_dir / VTK_DIR)
        listing = {"figures": figures, "vtk": files}
        runfolder.write_json_atomic(out_dir / FIGURES_FILE, listing)
        runfolder.write_json_atomic(metrics_path, metrics)
    return {"metrics": metrics, "metrics_path": metrics_path, **listing}


def _entry(path: Path, root: Path, title: str, caption: str) -> dict:
    return {"file": path.relative_to(root).as_posix(), "title": title, "caption": caption}


def pictures(run: RunFolder, analysis: Analysis, out_dir: Path) -> list[dict]:
    """Every PNG of the report that the run's data allow; list of ``{"file", "title", "caption"}``."""
    rows, first, last = analysis.metrics["cycles"], analysis.first, analysis.last
    name = analysis.metrics["run"]["name"]
    figures = []
    if analysis.series is not None:
        figures.append(_entry(stress_history(run.history, analysis.series, rows, out_dir / "stress_history.png",
                                             f"{name}: wall stresses and axial strain"),
                              out_dir, "Stress and strain history",
                              "Axial stress on the top platen and mean lateral stress on the panels (the deck's "
                              "wall sensors, history.txt) with their targets, and the axial strain from the platen "
                              "positions; dots mark the plastic strain at each cycle's stress minimum."))
        if len(rows) > 1:
            path = strain_per_cycle(rows, out_dir / "plastic_strain.png", name)
            figures.append(_entry(path, out_dir, "Plastic and resilient strain per cycle",
                                  "Cumulative plastic axial strain (the axial strain at each cycle's axial-stress "
                                  "minimum, relative to the prepared specimen, from the platen positions) and "
                                  "resilient strain (maximum minus minimum axial strain within the cycle) against "
                                  "the number of load cycles N; negative plastic strain is a net extension."))
    design = run.manifest.get("design", {})
    if design.get("target_curve") and design.get("classes"):
        figures.append(grading_figure(design, run.manifest.get("coarse_graining") or 1.0, out_dir, name))
    if analysis.series is not None and any(r.get("resilient_modulus_mpa") is not None for r in rows):
        figures += cyclic_figures(run, analysis.metrics, out_dir)
    if first is not None and "height_m" in rows[0]:
        snapshots = [r for r in rows if r.get("snapshot")]
        areas = {r["cycle"]: r["area_m2"] for r in snapshots}
        figures += porosity_maps(run, first, last, areas, out_dir, {r["cycle"]: r.get("porosity") for r in snapshots})
    if first is not None and last is not None and last.cycle > first.cycle:
        figures += displacement_maps(first, last, analysis.step_displacements, out_dir)
        figures += contact_roses(first, last, out_dir)
    if first is not None and views3d.available():
        figures += views(run, first, last, out_dir, name)
    return figures


def views(run: RunFolder, first: CycleState, last: CycleState, out_dir: Path, name: str) -> list[dict]:
    """3D views (post.views3d): the specimen by phase at the last cycle, the strong chains at the first and last."""
    path = views3d.specimen_view(last.particles, paraview.phase_codes(run.manifest),
                                 out_dir / f"specimen_c{last.cycle}.png", f"{name}, N = {last.cycle}")
    out = [_entry(path, out_dir, f"Specimen, N = {last.cycle}",
                  f"The {len(last.particles)} particles at the end of cycle {last.cycle}, coloured by phase "
                  "(grey stone, brown lumpy soil, tan soil), seen from the front, raised 20°.")]
    for state in (first, last) if last.cycle != first.cycle else (first,):
        strong = len(views3d.strong_contacts(state.contacts, state.period)[2])
        path = views3d.force_chain_view(state.particles, state.contacts, out_dir / f"force_chains_c{state.cycle}.png",
                                        f"{name}: strong force chains, N = {state.cycle}", state.period)
        out.append(_entry(path, out_dir, f"Strong force chains, N = {state.cycle}",
                          f"The {strong} of {len(state.contacts)} contacts whose normal force is above the mean (the "
                          "strong network), as tubes between the centres, thicker and brighter with the force."))
    return out


def grading_figure(design: dict, coarse_graining: float, out_dir: Path, name: str) -> dict:
    """The model's size classes against the sieve curve they were drawn from (manifest ``design``)."""
    classes = design["classes"]
    path = plots.grading_curve(design["target_curve"], [c["diameter_mm"] for c in classes],
                               [c["mass_percent"] for c in classes], coarse_graining, out_dir / "grading.png",
                               f"{name}: model grading against its target")
    return _entry(path, out_dir, "Grading: model against target",
                  f"Percent passing of the case's sieve curve (oversize substituted, rock content set) and of the "
                  f"{len(classes)} model size classes, as modelled and, coarse-grained {coarse_graining:.3g}x, scaled "
                  "back: each class is one diameter, so the model's curve is a staircase through the target.")


def porosity_maps(run: RunFolder, first: CycleState, last: CycleState, areas_m2: dict,
                  out_dir: Path, specimen_porosity: dict) -> list[dict]:
    """Local porosity in measurement spheres on the vertical xz section through the axis, first and last cycle.

    The spheres fill the section of the cell's equivalent cylinder (radius
    from the deck's cross-section area at that cycle), inset by their radius.
    """
    radius = probe_radius(run.specimen_radius_m)
    maps = []
    for state in (first, last) if last.cycle != first.cycle else (first,):
        # the equivalent cylinder's radius; a periodic cell's square half side
        cell_r = math.sqrt(areas_m2[state.cycle] / math.pi) if state.period is None else 0.5 * state.period[0]
        bounds = (-cell_r, cell_r, -cell_r, cell_r, state.z_bottom_m, state.z_top_m)
        centres, (h, v) = section_grid(bounds, probe_radius=radius, plane="xz", offset=0.0)
        maps.append((state, h, v, local_porosity(state.particles, centres, radius, state.contacts, state.period,
                                                    state.origin)))
    low = min(float(np.nanmin(m[3])) for m in maps)
    high = max(float(np.nanmax(m[3])) for m in maps)
    out = []
    for state, h, v, porosity in maps:
        path = plots.porosity_map(h, v, porosity, out_dir / f"porosity_c{state.cycle}.png", probe_radius_m=radius,
                                  title=f"Porosity, section y = 0, N = {state.cycle}", vmin=low, vmax=high)
        out.append(_entry(path, out_dir, f"Porosity map, N = {state.cycle}",
                          _porosity_caption(porosity, radius, run.specimen_radius_m, state.cycle,
                                            specimen_porosity.get(state.cycle))))
    return out


def _porosity_caption(porosity: np.ndarray, probe_radius_m: float, specimen_radius_m: float, cycle: int,
                      specimen: float | None) -> str:
    scaled = (f"the study's 9 mm scaled to {PROBE_RADIUS_FRACTION:g} of the {1e3 * specimen_radius_m:g} mm "
              "specimen radius" if probe_radius_m < STUDY_PROBE_RADIUS_M else "as in the study")
    # the map's mean is a sample of one section, not the specimen's porosity: say by how much they may differ
    sampling = 2 * np.std(porosity, ddof=1) / math.sqrt(len(porosity)) if len(porosity) > 1 else math.nan
    versus = ("" if specimen is None else
              f" against {specimen:.3f} for the whole specimen: the spheres are inset from the walls, so they miss the "
              "looser layer a wall makes in a packing, and sample one section with probes about a grain across; "
              f"their mean estimates the interior's porosity to +-{sampling:.3f} (two standard errors)")
    return (f"Porosity in {len(porosity)} measurement spheres of radius {1e3 * probe_radius_m:.2g} mm ({scaled}) "
            f"centred on the vertical xz section through the axis, at the end of cycle {cycle}; mean "
            f"{np.mean(porosity):.3f}{versus}, range {porosity.min():.3f} to {porosity.max():.3f}. Same colour "
            "scale on every map.")


def _with_radius(moved: pd.DataFrame, particles: pd.DataFrame) -> pd.DataFrame:
    return moved.merge(particles[["id", "radius"]], on="id")


def displacement_maps(first: CycleState, last: CycleState, steps: dict, out_dir: Path) -> list[dict]:
    """Displacement maps on the xz section: cycle 0 to the last cycle, then selected single cycles."""
    out = []
    total = _with_radius(displacements(first.particles, last.particles, last.period), last.particles)
    path = plots.displacement_map(total, out_dir / f"displacement_c{first.cycle}_c{last.cycle}.png", plane="xz",
                                  offset_m=0.0, title=f"Displacement, N = {first.cycle} to {last.cycle}")
    out.append(_entry(path, out_dir, f"Displacement, cycles {first.cycle} to {last.cycle}",
                      _displacement_caption(total, first.cycle, last.cycle)))
    for k, moved in sorted(steps.items()):
        moved = _with_radius(moved, last.particles)
        path = plots.displacement_map(moved, out_dir / f"displacement_c{k - 1}_c{k}.png", plane="xz", offset_m=0.0,
                                      title=f"Displacement during cycle {k}")
        out.append(_entry(path, out_dir, f"Displacement during cycle {k}", _displacement_caption(moved, k - 1, k)))
    return out


def _displacement_caption(moved: pd.DataFrame, k0: int, k1: int) -> str:
    mm = 1e3 * moved["displacement"].to_numpy()
    return (f"Particles whose centres lie within one mean diameter of the xz section through the axis, coloured by "
            f"the magnitude of their displacement from the end of cycle {k0} to the end of cycle {k1} (colour "
            f"scale capped at the 99th percentile); arrows show the in-plane direction. Over all particles: "
            f"median {np.median(mm):.3g} mm, max {mm.max():.3g} mm.")


def contact_roses(first: CycleState, last: CycleState, out_dir: Path) -> list[dict]:
    """Mean normal contact force per orientation sector in the xz plane, first and last cycle."""
    out = []
    for state in (first, last):
        if not len(state.contacts):
            continue
        normals = contact_normals(state.contacts, state.period)
        force = normal_force_magnitude(state.contacts, state.period)
        edges, mean = orientation_rose(normals, "xz", ROSE_BINS, weights=force, statistic="mean")
        path = plots.contact_rose(edges, mean, out_dir / f"rose_c{state.cycle}.png",
                                  title=f"Mean normal contact force, N = {state.cycle}")
        out.append(_entry(path, out_dir, f"Contact-force rose, N = {state.cycle}",
                          _rose_caption(len(force), state.cycle, vertical_force_share(normals, force))))
    return out


def _rose_caption(contacts: int, cycle: int, vertical_share: float) -> str:
    return (f"Mean normal force of the {contacts} particle-particle contacts whose normals, projected on the xz "
            f"plane, fall in each of {ROSE_BINS} sectors (n and -n both counted), at the end of cycle {cycle}; "
            f"vertical share of the normal force {vertical_share:.3f} (1/3 isotropic).")


def loop_cycles(last: int) -> list[int]:
    """The cycles whose q-eps_a loop is drawn: the first, one in the middle (on a log scale) and the last."""
    return sorted({1, max(1, round(math.sqrt(last))), last})


def cyclic_figures(run: RunFolder, metrics: dict, out_dir: Path) -> list[dict]:
    """The q-eps_a loops, M_r and D per cycle, and the plastic strain against log N with its class."""
    rows, name = metrics["cycles"], metrics["run"]["name"]
    frequency = run.spec.loading.frequency_hz
    with_loops = [r["cycle"] for r in rows if r.get("resilient_modulus_mpa") is not None]
    shown = loop_cycles(max(with_loops))
    loops = {k: cyclic.loop(run.history, k, frequency, reference(rows[0])) for k in shown}
    out = [_entry(loop_figure(loops, out_dir / "loops.png", name), out_dir, "Stress-strain loops",
                  "Deviator stress q = σ1 − σ3 (the deck's platen and panel sensors) against the axial strain "
                  "(relative to N = 0, from the platen positions in history.txt) through load cycles "
                  f"{', '.join(map(str, shown))}: every history sample of the cycle, in time order. The loop's "
                  "area is the energy dissipated per unit volume; its slope the resilient modulus.")]
    out.append(_entry(moduli_figure(rows, out_dir / "resilient_modulus.png", name), out_dir,
                      "Resilient modulus and damping ratio per cycle",
                      "Resilient modulus M_r = (q_max − q_min) / resilient axial strain and damping ratio D = "
                      "W_d / (4π W_s) (loop area over 4π times the energy stored at the single amplitudes, the "
                      "cycle's net strain drift removed first) of every cycle, from the history "
                      "(post.cyclic.cycle_table); hollow markers: cycles without full dumps."))
    out.append(_entry(volumetric_figure(rows, out_dir / "volumetric_strain.png", name), out_dir,
                      "Volumetric strain per cycle",
                      "Volumetric strain at the end of every cycle (compression positive: the specimen's volume "
                      "from the platens and the panels' cross-section in history.txt, relative to N = 0); a rising "
                      "curve is contraction, a falling one dilation."))
    out.append(_entry(pq_figure(cyclic.pq_path(run.history), out_dir / "pq_path.png", name), out_dir,
                      "Stress path p-q",
                      "Mean stress p = (σ1 + 2σ3)/3 against deviator q = σ1 − σ3 of every history sample (the deck's "
                      "wall sensors); a drained cyclic triaxial test at constant σ3 runs along a line of slope 3."))
    shakedown = metrics.get("accumulation", {}).get("shakedown")
    out.append(_entry(log_strain_figure(rows, shakedown, out_dir / "plastic_strain_log.png", name), out_dir,
                      "Plastic strain against log N", _class_caption(metrics.get("accumulation", {}))))
    return out


def _class_caption(accumulation: dict) -> str:
    text = ("Cumulative plastic axial strain of every cycle against the number of load cycles on a log axis "
            "(linear growth here is the logarithmic accumulation law). ")
    found = accumulation.get("shakedown")
    if found is None:
        return text + f"No response class: {accumulation.get('reason', 'no cycles')}."
    certainty = "" if found["certain"] else ", not certain: the interval spans more than one range"
    return text + (f"Response from cycle {found['first_cycle']:g} on: range {found['range']} ({found['response']}; "
                   f"Werkmeister, Dawson & Wellner 2001), from the slope s = {found['slope']:.2f} of the "
                   f"increment rate dε/dN ~ N^s ({100 * found['level']:.0f} % interval {found['slope_low']:.2f} "
                   f"to {found['slope_high']:.2f}{certainty}); s < −1 shakedown, −1 ≤ s ≤ 0 creep, s > 0 collapse.")


def loop_figure(loops: dict, path: Path, name: str) -> Path:
    """q (kPa) against eps_a (%) of a few cycles, one line each."""
    fig, ax = plt.subplots(figsize=(6.5, 5))
    for k, frame in loops.items():
        if len(frame):
            # closed: the last sample joined to the first, as the loop area is measured
            x, y = np.r_[frame["axial_strain"], frame["axial_strain"][:1]], np.r_[frame["q_kpa"], frame["q_kpa"][:1]]
            ax.plot(100 * x, y, "-", lw=1.3, label=f"N = {k}")
    return _finish(fig, ax, "Axial strain εa (%)", "Deviator stress q (kPa)", f"{name}: q-εa loops", path)


def volumetric_figure(rows: list[dict], path: Path, name: str) -> Path:
    """Volumetric strain (%) at the end of each cycle against N."""
    n, value, snap = _series(rows, "volumetric_strain")
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    ax.plot(n, 100 * value, "-", color="tab:purple", lw=1.2)
    ax.plot(n[snap], 100 * value[snap], "o", color="tab:purple", ms=4)
    ax.axhline(0, color="0.5", lw=0.8)
    _log_axis(ax, n)
    return _finish(fig, ax, "Number of load cycles N", "Volumetric strain εv (%, compression +)",
                   f"{name}: volumetric strain per cycle", path, legend=False)


def pq_figure(path_table: pd.DataFrame, path: Path, name: str) -> Path:
    """The p-q stress path (kPa) of the loading, with the slope-3 line of a constant-σ3 test through its start."""
    fig, ax = plt.subplots(figsize=(6.0, 5.0))
    ax.plot(path_table["p_kpa"], path_table["q_kpa"], "-", color="tab:blue", lw=0.8)
    p0, q0 = float(path_table["p_kpa"].iloc[0]), float(path_table["q_kpa"].iloc[0])
    span = np.array([path_table["p_kpa"].min(), path_table["p_kpa"].max()])
    ax.plot(span, q0 + 3 * (span - p0), "--", color="0.5", lw=0.8, label="slope 3 (constant σ3)")
    return _finish(fig, ax, "Mean stress p (kPa)", "Deviator stress q (kPa)", f"{name}: p-q stress path", path)


def _finish(fig, ax, xlabel: str, ylabel: str, title: str, path: Path, legend: bool = True) -> Path:
    """Axis labels, title, grid (and legend) of a one-panel figure, then the PNG."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    if legend:
        ax.legend(frameon=False)
    fig.tight_layout()
    return plots.save(fig, path)


def _series(rows: list[dict], key: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    kept = [r for r in rows if r["cycle"] >= 1 and r.get(key) is not None]
    return (np.array([r["cycle"] for r in kept], dtype=float), np.array([r[key] for r in kept], dtype=float),
            np.array([bool(r.get("snapshot")) for r in kept]))


def _log_axis(ax, n) -> None:
    if len(n) and n.max() >= 20:      # a few cycles read better on a linear axis
        ax.set_xscale("log")


def moduli_figure(rows: list[dict], path: Path, name: str) -> Path:
    """M_r (MPa) and D (%) per cycle, two panels; filled markers at the snapshot cycles."""
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(6.5, 6), sharex=True)
    for ax, key, scale, label, color in ((top, "resilient_modulus_mpa", 1.0, "Resilient modulus M_r (MPa)",
                                          "tab:blue"),
                                         (bottom, "damping_ratio", 100.0, "Damping ratio D (%)", "tab:red")):
        n, value, snap = _series(rows, key)
        ax.plot(n, scale * value, "-", color=color, lw=1)
        ax.plot(n[snap], scale * value[snap], "o", color=color, ms=4)
        ax.plot(n[~snap], scale * value[~snap], "o", mfc="none", color=color, ms=3)
        ax.set_ylabel(label)
        ax.set_ylim(bottom=0)      # magnitudes from zero: a 2 % change looks like 2 %, not like the whole axis
        ax.grid(alpha=0.3)
        _log_axis(ax, n)
    top.set_title(f"{name}: resilient modulus and damping ratio per cycle")
    bottom.set_xlabel("Number of load cycles N")
    fig.tight_layout()
    return plots.save(fig, path)


def log_strain_figure(rows: list[dict], shakedown: dict | None, path: Path, name: str) -> Path:
    """Plastic axial strain (%) against N on a log axis, titled with the response class."""
    n, value, snap = _series(rows, "plastic_axial_strain")
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    ax.plot(n, 100 * value, "-", color="tab:blue", lw=1.2)
    ax.plot(n[snap], 100 * value[snap], "o", color="tab:blue", ms=4)
    ax.set_xscale("log")
    ax.axhline(0, color="0.5", lw=0.8)
    ax.set_xlabel("Number of load cycles N (log)")
    ax.set_ylabel("Cumulative plastic strain εp (%)")
    verdict = ("no response class" if shakedown is None else
               f"range {shakedown['range']}: {shakedown['response']}{'' if shakedown['certain'] else ' (uncertain)'}")
    ax.set_title(f"{name}: {verdict}")
    ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    return plots.save(fig, path)


def strain_per_cycle(rows: list[dict], path: Path, name: str) -> Path:
    """Plastic and resilient axial strain (%) against the cycle number, two panels.

    Unlike :func:`post.plots.cumulative_strain` the strain axis is not cut
    at zero, since a specimen may end a cycle taller than it started.
    """
    n = np.array([r["cycle"] for r in rows])
    plastic = np.array([np.nan if r.get("plastic_axial_strain") is None else r["plastic_axial_strain"] for r in rows])
    resilient = np.array([np.nan if r.get("resilient_axial_strain") is None else r["resilient_axial_strain"]
                          for r in rows])
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(6.5, 6), sharex=True)
    top.plot(n, 100 * plastic, "o-", color="tab:blue", ms=4, lw=1.5, label=name)
    top.axhline(0, color="0.5", lw=0.8)
    top.set_ylabel("Cumulative plastic strain εp (%)")
    top.set_title(f"{name}: axial strain per load cycle")
    top.legend(frameon=False)
    bottom.plot(n, 100 * resilient, "s-", color="tab:green", ms=4, lw=1.5)
    bottom.set_ylabel("Resilient strain εr (%)")
    bottom.set_ylim(bottom=0)      # a magnitude: from zero, so that cycle-to-cycle scatter is not magnified
    bottom.set_xlabel("Number of load cycles N")
    bottom.xaxis.get_major_locator().set_params(integer=True)
    for ax in (top, bottom):
        ax.grid(alpha=0.3)
        ax.set_xlim(left=0)
    fig.tight_layout()
    return plots.save(fig, path)


def stress_history(history: pd.DataFrame, series: pd.DataFrame, rows: list[dict], path: Path, title: str) -> Path:
    """Two panels against the load clock: wall stresses with targets (kPa), and axial strain (%)."""
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True, gridspec_kw={"height_ratios": [3, 2]})
    t = history["time_s"].to_numpy()
    top.plot(t, history["sig_axial_pa"] / 1e3, color="tab:blue", lw=1.4, label="axial σ1 (top platen)")
    top.plot(t, history["sig1_target_pa"] / 1e3, color="tab:blue", lw=1, ls="--", label="axial target")
    top.plot(t, history["sig_lateral_pa"] / 1e3, color="tab:red", lw=1.4, label="lateral σ3 (panels)")
    top.plot(t, history["sig3_target_pa"] / 1e3, color="tab:red", lw=1, ls="--", label="lateral target")
    top.set_ylabel("Stress (kPa)")
    top.legend(frameon=False, ncol=2, fontsize=8, loc="upper right")
    top.grid(alpha=0.3)
    top.set_title(title)
    bottom.plot(series["time_s"], 100 * series["axial_strain"], color="k", lw=1.2, label="axial strain")
    plastic = [(r["time_s"], r["plastic_axial_strain"]) for r in rows
               if r.get("plastic_axial_strain") is not None and r["cycle"] > 0]
    if plastic:
        # The plastic strain is read at the cycle's stress minimum; mark it at the cycle's end.
        when, value = np.array(plastic).T
        bottom.plot(when, 100 * value, "o", color="tab:orange", ms=5, label="plastic strain (cycle end)")
    bottom.set_xlabel("Load time t (s, from the start of cycle 1)")
    bottom.set_ylabel("Axial strain εa (%)")
    bottom.grid(alpha=0.3)
    bottom.legend(frameon=False, fontsize=8, loc="upper left")
    fig.tight_layout()
    return plots.save(fig, path)


def vtk_files(run: RunFolder, analysis: Analysis, out_dir: Path) -> list[dict]:
    """The ParaView files of every dumped cycle (:func:`post.paraview.write_series`), listed as the three
    ``.pvd`` collections and the first and last cycle's particles and contacts."""
    first, last = analysis.first, analysis.last
    if first is None or run.history is None:
        return []
    root = out_dir.parent
    written = {path.name: path for path in paraview.write_series(run, out_dir)}
    files = [_entry(written[f"{kind}.pvd"], root, f"{kind.capitalize()}, every dumped cycle (ParaView)", caption)
             for kind, caption in (
                 ("particles", f"{len(run.dumps)} dumped cycles on the load clock (s): phase (0 stone, 1 lumpy soil, "
                               "2 soil), type, radius, velocity, force, displacement since cycle 0 (Point Gaussian, "
                               "scale by radius; colour phase as categories)."),
                 ("contacts", "Particle-particle contacts as lines between centres, cell data force = normal force "
                              "magnitude (N)."),
                 ("walls", "The cell's platens and panels as meshes: panel code (see the .pvd's legend) and the "
                           "normal stress the deck measured on each (Pa); LIGGGHTS' own stress of the "
                           "particles on each triangle (contact_normal/shear_stress_pa)."))]
    for state in (first, last) if last.cycle != first.cycle else (first,):
        files.append(_entry(written[f"particles_c{state.cycle}.vtu"], root, f"Particles, N = {state.cycle}",
                            f"{len(state.particles)} particles at the end of cycle {state.cycle}: phase, radius, type, "
                            "velocity, force, displacement since cycle 0 (Point Gaussian, scale by radius)."))
        files.append(_entry(written[f"contacts_c{state.cycle}.vtu"], root, f"Contacts, N = {state.cycle}",
                            f"{len(state.contacts)} particle-particle contacts as lines between centres, cell "
                            "data force = normal force magnitude (N)."))
    return files


def read_figures(run_dir) -> dict | None:
    """``report/figures.json`` of a post-processed folder, or None."""
    path = Path(run_dir) / REPORT_DIR / FIGURES_FILE
    return runfolder.read_json(path) if path.exists() else None
