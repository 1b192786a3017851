"""One self-contained HTML page for an srmgen run folder (``srmgen report DIR``).

The page (``report/index.html``) shows the case (loading, specimen,
particles), the run status (a failed run is marked FAILED with its reason,
in red, above everything else), the per-cycle metrics of
``metrics.json``, the pictures of :func:`post.pictures.post_process`
(embedded as base64 so the page works on its own, each linked to its PNG
file) and links to the ParaView files. No external assets.
"""
from __future__ import annotations

import base64
import html
import os
import tempfile
from datetime import datetime, timezone
from pathlib import Path

from post import strength, trust
from post.pictures import post_process, read_figures
from srmgen.runfolder import METRICS_FILE, REPORT_DIR, RunFolder

REPORT_FILE = "index.html"

_STYLE = """
body { font-family: system-ui, sans-serif; margin: 2em auto; max-width: 72em; color: #222; line-height: 1.4; }
h1 { margin-bottom: 0.2em; } h2 { border-bottom: 1px solid #ccc; padding-bottom: 0.2em; margin-top: 1.6em; }
table { border-collapse: collapse; margin: 0.6em 0; font-size: 0.92em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: right; }
th { background: #f2f2f2; } td.text, th.text { text-align: left; }
.status { padding: 0.8em 1em; border-radius: 4px; font-size: 1.1em; margin: 1em 0; }
.complete { background: #e7f5e9; border: 1px solid #3c8d40; color: #1e5a22; }
.failed { background: #fdeaea; border: 2px solid #c62828; color: #b71c1c; font-weight: bold; }
.failed-note { color: #b71c1c; }
.trust { border: 2px solid #e65100; background: #fff3e0; padding: 0.5em 1em; margin: 0.5em 0; }
figure { display: inline-block; vertical-align: top; width: 30em; margin: 0.6em 1em 0.6em 0; }
figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-size: 0.88em; color: #444; }
.scroll { overflow-x: auto; }
"""

#: Per-cycle table: (metrics key, header, scale, format).
_CYCLE_COLUMNS = (
    ("cycle", "N", 1, "{:d}"),
    ("plastic_axial_strain", "ε<sub>p</sub> (%)", 100, "{:.4f}"),
    ("resilient_axial_strain", "ε<sub>r</sub> (%)", 100, "{:.4f}"),
    ("volumetric_strain", "ε<sub>v</sub> (%)", 100, "{:.4f}"),
    ("resilient_modulus_mpa", "M<sub>r</sub> (MPa)", 1, "{:.3f}"),
    ("damping_ratio", "D (%)", 100, "{:.3f}"),
    ("porosity", "n (dumps)", 1, "{:.4f}"),
    ("porosity_history", "n (deck)", 1, "{:.4f}"),
    ("coordination_number", "Z", 1, "{:.3f}"),
    ("mechanical_coordination_number", "Z<sub>m</sub>", 1, "{:.3f}"),
    ("vertical_force_share", "vertical force share", 1, "{:.3f}"),
    ("strong_force_share", "strong-network force share", 1, "{:.3f}"),
    ("love_weber_axial_pa", "σ<sub>zz</sub> Love-Weber (kPa)", 1e-3, "{:.1f}"),
    ("wall_axial_stress_pa", "σ<sub>1</sub> platen (kPa)", 1e-3, "{:.1f}"),
    ("axial_stress_rel_diff", "Δ axial (%)", 100, "{:+.2f}"),
    ("love_weber_lateral_pa", "(σ<sub>xx</sub>+σ<sub>yy</sub>)/2 Love-Weber (kPa)", 1e-3, "{:.1f}"),
    ("wall_lateral_stress_pa", "σ<sub>3</sub> panels (kPa)", 1e-3, "{:.1f}"),
    ("lateral_stress_rel_diff", "Δ lateral (%)", 100, "{:+.2f}"),
)


def write_report(run_dir) -> Path:
    """Write ``report/index.html`` for a finished run folder; post-process it first if needed.

    Post-processing (:func:`post.pictures.post_process`) runs when
    ``metrics.json`` or ``report/figures.json`` is missing.

    Raises
    ------
    srmgen.errors.InputError
        Not a finished srmgen run folder (see :meth:`srmgen.runfolder.RunFolder.open`).
    """
    run = RunFolder.open(run_dir)
    figures = read_figures(run.path)
    if figures is None or not (run.path / METRICS_FILE).is_file():
        post_process(run.path)
        figures = read_figures(run.path)
    metrics = run.metrics
    out_dir = run.path / REPORT_DIR
    out_dir.mkdir(exist_ok=True)
    path = out_dir / REPORT_FILE
    _write_atomic(path, render(run, metrics, figures, out_dir))
    return path


def _write_atomic(path: Path, text: str) -> None:
    """Readers see the old page or the new one, never half of one."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as handle:
            handle.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def render(run: RunFolder, metrics: dict, figures: dict, out_dir: Path) -> str:
    """The HTML page as a string (pictures read from ``out_dir`` and embedded)."""
    facts = metrics.get("run", {})
    failed = run.status.get("status") != "complete"
    name = html.escape(str(facts.get("name") or run.path.name))
    title = f"{'FAILED: ' if failed else ''}srmgen run {name}"
    parts = [f"<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{title}</title>",
             f"<style>{_STYLE}</style></head><body>",
             f"<h1>{title}</h1><p>Run folder <code>{html.escape(str(run.path))}</code></p>",
             status_block(run),
             trust_block(trust.concerns(run, metrics)),
             case_section(run),
             run_section(run, facts),
             summary_section(metrics, failed),
             strength_section(metrics.get("strength"), failed),
             cycles_section(metrics.get("cycles", []), failed),
             figures_section(figures.get("figures", []), out_dir),
             vtk_section(figures.get("vtk", [])),
             f"<p><small>Written by post.report at {datetime.now(timezone.utc).isoformat(timespec='seconds')} "
             f"from metrics.json and report/figures.json.</small></p></body></html>\n"]
    return "\n".join(parts)


def status_block(run: RunFolder) -> str:
    """Green COMPLETE, or red FAILED with the runner's reason."""
    state = run.status.get("status", "unknown")
    if state == "complete":
        return '<div class="status complete">COMPLETE: every cycle ran and the cell held its loads.</div>'
    reason = run.status.get("reason") or run.summary.get("failure") or "no reason recorded"
    return (f'<div class="status failed">FAILED: {html.escape(reason)}<br>'
            "The numbers and pictures below describe what the failed run left behind; "
            "they are not a test result.</div>")


def trust_block(concerns: list) -> str:
    """The reasons not to read the run as a laboratory specimen (post.trust), first thing under the status."""
    if not concerns:
        return ""
    items = "".join(f"<li><b>{html.escape(c.key.replace('_', ' '))}</b>: {html.escape(c.text)}</li>" for c in concerns)
    return (f'<div class="trust"><b>Read with care</b> ({len(concerns)} of the checks in post.trust failed):'
            f"<ul>{items}</ul></div>")


def _modelled_as(atom_type: dict) -> str:
    """What the deck makes of a class (the manifest's atom type): spheres, or rigid clumps and how many
    spheres a clump has on average (older manifests do not say)."""
    if atom_type.get("kind") != "multisphere":
        return "spheres"
    n = atom_type.get("spheres_per_particle")
    return "clumps" + ("" if n is None else f" of {n:.3g} spheres")


def _table(rows) -> str:
    """Two-column key/value table from ``(label, value)`` pairs; values are escaped."""
    body = "".join(f'<tr><th class="text">{label}</th><td class="text">{html.escape(str(value))}</td></tr>'
                   for label, value in rows if value is not None)
    return f"<table>{body}</table>"


def case_section(run: RunFolder) -> str:
    """Loading, specimen and particle classes of the case."""
    spec, load = run.spec, run.spec.loading
    loading = [("Frequency", _unit(load.frequency_hz, "Hz")),
               ("Confining stress σ<sub>3</sub>", _unit(load.sigma3_kpa, "kPa")),
               ("Axial stress σ<sub>1</sub>, min to max", f"{load.sigma1_min_kpa:g} to {load.sigma1_max_kpa:g} kPa"),
               ("Axial amplitude", _unit(load.amplitude_kpa, "kPa")),
               ("Cycles", spec.cycles)]
    sample = [("Diameter × height", f"{spec.diameter_mm:g} mm × {spec.height_mm:g} mm"),
              ("Target porosity n<sub>0</sub>", spec.n0),
              ("Rock content", _unit(spec.rock_content_percent, "% by mass")),
              ("Largest size", _unit(spec.max_size_mm, "mm")),
              ("Effects", ", ".join(spec.effects) or "none")]
    out = ["<h2>Case</h2><h3>Loading</h3>", _table(loading), "<h3>Specimen</h3>", _table(sample)]
    design = run.manifest.get("design", {})
    classes = design.get("classes", [])
    if classes:
        head = "".join(f"<th>{h}</th>" for h in ("atom type", "kind", "modelled as", "phase", "diameter (mm)",
                                                 "count", "mass (%)"))
        modelled = [_modelled_as(t) for t in run.manifest.get("atom_types", [])]
        modelled += ["?"] * (len(classes) - len(modelled))
        body = "".join(
            f"<tr><td>{k}</td><td class=\"text\">{html.escape(str(c.get('kind')))}</td>"
            f"<td class=\"text\">{modelled[k - 1]}</td>"
            f"<td class=\"text\">{html.escape(str(c.get('phase')))}</td><td>{_number(c.get('diameter_mm'), '{:.3g}')}"
            f"</td><td>{c.get('count')}</td><td>{_number(c.get('mass_percent'), '{:.1f}')}</td></tr>"
            for k, c in enumerate(classes, start=1))
        total = sum(int(c.get("count", 0)) for c in classes)
        out += ["<h3>Particles</h3>", f"<table><tr>{head}</tr>{body}</table>",
                f"<p>{total} particles; rock content of the design "
                f"{_number(design.get('rock_content_percent'), '{:.1f}')} %; coarse-graining factor "
                f"{_number(run.manifest.get('coarse_graining'), '{:.3g}')}.</p>"]
    return "\n".join(out)


def run_section(run: RunFolder, facts: dict) -> str:
    """How the run went: status, cycles, servo errors, timing."""
    summary, manifest = run.summary, run.manifest
    timestep = manifest.get("timestep", {})
    rows = [("Status", run.status.get("status")),
            ("Reason", run.status.get("reason") or None),
            ("Cycles done / planned", f"{summary.get('cycles_done', '?')} / {facts.get('cycles_planned', '?')}"),
            ("Cycles with dumps analysed", facts.get("cycles_processed")),
            ("Largest σ<sub>3</sub> error", _percent(summary.get("sigma3_error_max"))),
            ("Largest axial amplitude error (after cycle 1)", _percent(summary.get("axial_amplitude_error_max"))),
            ("Axial amplitude error of cycle 1 (the servo's learning cycle)",
             _percent(summary.get("axial_amplitude_error_first_cycle"))),
            ("Peak σ<sub>1</sub>/σ<sub>3</sub> carried (target)",
             f"{_number(summary.get('peak_stress_ratio'), '{:.3f}')} "
             f"({_number(summary.get('target_stress_ratio'), '{:.3f}')})"),
            ("Time step", _unit(timestep.get("dt_s"), "s", "{:.3g}")),
            ("Wall time", _unit(summary.get("wall_time_s"), "s", "{:.0f}")),
            ("Particle steps per second", _number(summary.get("particle_steps_per_s"), "{:.3g}")),
            ("LIGGGHTS", manifest.get("liggghts_version")),
            ("MPI ranks", manifest.get("mpi_ranks"))]
    return "<h2>Run</h2>" + _table(rows)


def summary_section(metrics: dict, failed: bool) -> str:
    """The headline numbers after the last analysed cycle."""
    final = metrics.get("final", {})
    if not final:
        return "<h2>Results</h2><p class=\"failed-note\">No cycle dumps to analyse.</p>"
    note = '<p class="failed-note">From a FAILED run.</p>' if failed else ""
    rows = [("Cycles analysed", final.get("cycle")),
            ("Cumulative plastic axial strain", _percent(final.get("plastic_axial_strain"), "{:.4f} %")),
            ("Resilient axial strain, last cycle", _percent(final.get("resilient_axial_strain"), "{:.4f} %")),
            ("Resilient modulus M<sub>r</sub>, last cycle", _unit(final.get("resilient_modulus_mpa"), "MPa", "{:.3f}")),
            ("Damping ratio D, last cycle", _percent(final.get("damping_ratio"), "{:.3f} %")),
            ("Response of the plastic strain", response(metrics.get("accumulation", {}))),
            ("Porosity (dumps; change since N = 0)",
             f"{_number(final.get('porosity'), '{:.4f}')} ({_number(final.get('porosity_change'), '{:+.4f}')})"),
            ("Coordination number Z (change)",
             f"{_number(final.get('coordination_number'), '{:.3f}')} "
             f"({_number(final.get('coordination_number_change'), '{:+.3f}')})"),
            ("Vertical share of the normal contact force (1/3 isotropic)",
             _number(final.get("vertical_force_share"), "{:.3f}")),
            ("Love-Weber σ<sub>zz</sub> vs platen σ<sub>1</sub>", _stress_pair(final, "axial")),
            ("Love-Weber (σ<sub>xx</sub>+σ<sub>yy</sub>)/2 vs panel σ<sub>3</sub>", _stress_pair(final, "lateral"))]
    return "<h2>Results</h2>" + note + _table(rows)


def strength_section(values: dict | None, failed: bool) -> str:
    """Peak and residual friction angle and dilatancy of a monotonic compression (post.strength); ''
    for a cyclic run."""
    if not values:
        return ""
    note = '<p class="failed-note">From a FAILED run.</p>' if failed else ""
    if not values["critical_state_reached"]:
        note += (f'<p class="failed-note">Not a critical state (compressed {100 * values["final_axial_strain"]:.1f} %, '
                 f'residual dilatancy {values["residual_dilatancy_angle_deg"]:+.1f}°; one needs '
                 f"{100 * strength.CRITICAL_STATE_STRAIN:g} % or more at constant volume, "
                 f"|ψ| ≤ {strength.CRITICAL_DILATANCY_DEG:g}°): the residual values are the end of the test.</p>")
    if not values["peak_reached"]:
        note += ('<p class="failed-note">No peak: the stress ratio still rose at the end of the test, so the '
                 "peak is a lower bound.</p>")
    rows = [("Peak friction angle φ (σ<sub>1</sub>/σ<sub>3</sub>)",
             f"{values['peak_friction_angle_deg']:.2f}° ({values['peak_stress_ratio']:.3f})"),
            ("Axial strain at the peak", _percent(values["axial_strain_at_peak"])),
            (f"Residual friction angle, last {100 * strength.RESIDUAL_WINDOW:g} % of strain (σ<sub>1</sub>/σ<sub>3</sub>)",
             f"{values['residual_friction_angle_deg']:.2f}° ({values['residual_stress_ratio']:.3f})"),
            ("Dilatancy angle ψ at the peak (residual)",
             f"{values['dilatancy_angle_at_peak_deg']:+.2f}° ({values['residual_dilatancy_angle_deg']:+.2f}°)"),
            ("Final axial / volumetric strain",
             f"{_percent(values['final_axial_strain'])} / {_percent(values['final_volumetric_strain'])}")]
    return ("<h2>Strength (monotonic compression)</h2>" + note +
            "<p>φ = asin((σ<sub>1</sub> − σ<sub>3</sub>)/(σ<sub>1</sub> + σ<sub>3</sub>)) from the platen and "
            "lateral stresses of <code>history.txt</code>; sin ψ = −dε<sub>v</sub>/(2 dε<sub>a</sub> − "
            "dε<sub>v</sub>), compression positive (docs/capacity.md).</p>" + _table(rows))


def response(accumulation: dict) -> str | None:
    """The shakedown range of the plastic strain in words (None: the row is left out)."""
    found = accumulation.get("shakedown")
    if found is None:
        return accumulation.get("reason") and f"not classified: {accumulation['reason']}"
    return (f"range {found['range']}, {found['response']} (increment-rate slope {found['slope']:.2f}, "
            f"{100 * found['level']:.0f} % interval {found['slope_low']:.2f} to {found['slope_high']:.2f}"
            f"{'' if found['certain'] else ', uncertain'})")


def _stress_pair(row: dict, which: str) -> str:
    lw, wall = row.get(f"love_weber_{which}_pa"), row.get(f"wall_{which}_stress_pa")
    diff = row.get(f"{which}_stress_rel_diff")
    if lw is None or wall is None:
        return "–"
    return f"{lw / 1e3:.1f} kPa vs {wall / 1e3:.1f} kPa ({_percent(diff, '{:+.2f} %')})"


def cycles_section(rows: list[dict], failed: bool) -> str:
    """The per-cycle metrics table."""
    if not rows:
        return ""
    head = "".join(f"<th>{label}</th>" for _, label, _, _ in _CYCLE_COLUMNS)
    body = "".join("<tr>" + "".join(f"<td>{_scaled(row.get(key), scale, fmt)}</td>"
                                    for key, _, scale, fmt in _CYCLE_COLUMNS) + "</tr>" for row in rows)
    note = ('<p class="failed-note">From a FAILED run.</p>' if failed else "")
    return ("<h2>Per cycle</h2>" + note +
            "<p>N = 0 is the prepared specimen, N = K the end of load cycle K. Strains are compression positive, "
            "relative to N = 0; n (dumps) subtracts contact overlaps, n (deck) is the deck's own value (sphere "
            "volumes over the cell volume). M<sub>r</sub> and D are of the cycle's q-ε<sub>a</sub> loop in the "
            "history, which samples every cycle; the dump quantities (n (dumps), Z, fabric, Love-Weber) exist "
            "only at the snapshot cycles (– elsewhere). Wall stresses are the deck's sensors at the dump step; Δ = "
            "(Love-Weber − wall) / wall. All quantities with units: <code>metrics.json</code>.</p>"
            f'<div class="scroll"><table><tr>{head}</tr>{body}</table></div>')


def figures_section(figures: list[dict], out_dir: Path) -> str:
    """Each picture embedded (base64) and linked to its PNG file, with its caption."""
    if not figures:
        return "<h2>Pictures</h2><p>No pictures: the run left no data to draw.</p>"
    items = []
    for fig in figures:
        data = base64.b64encode((out_dir / fig["file"]).read_bytes()).decode("ascii")
        href = html.escape(fig["file"], quote=True)
        items.append(f'<figure><a href="{href}"><img src="data:image/png;base64,{data}" '
                     f'alt="{html.escape(fig["title"], quote=True)}"></a>'
                     f'<figcaption><b>{html.escape(fig["title"])}.</b> {html.escape(fig["caption"])}</figcaption>'
                     "</figure>")
    return "<h2>Pictures</h2>" + "\n".join(items)


def vtk_section(files: list[dict]) -> str:
    """Links to the ParaView files."""
    if not files:
        return ""
    items = "".join(f'<li><a href="{html.escape(f["file"], quote=True)}">{html.escape(f["file"])}</a>: '
                    f'{html.escape(f["caption"])}</li>' for f in files)
    return f"<h2>ParaView files</h2><ul>{items}</ul>"


def _number(value, fmt: str) -> str:
    return "–" if value is None else fmt.format(value)


def _scaled(value, scale: float, fmt: str) -> str:
    if value is None:
        return "–"
    return fmt.format(value) if isinstance(value, int) and scale == 1 else fmt.format(value * scale)


def _percent(value, fmt: str = "{:.2f} %") -> str | None:
    return None if value is None else fmt.format(100 * value)


def _unit(value, unit: str, fmt: str = "{}") -> str | None:
    """``value unit``, or None (row left out) when the value is missing."""
    return None if value is None else f"{fmt.format(value)} {unit}"
