"""``srmgen demo``: the default case end to end.

Prints the closed-form part of the study (roller stresses, porosity split,
default gradation), then generates the smoke case, runs it in LIGGGHTS on
two ranks, post-processes it and writes its HTML report.
"""
from __future__ import annotations

from dataclasses import asdict

from . import gradation, porosity, roller
from .resources import DECKS_DIR

DECKS = DECKS_DIR
POROSITY_CASES = ((0.35, 30), (0.25, 30), (0.25, 50), (0.25, 70))     # (n0, rock content %) of Tables 5-7
SUMMARY_KEYS = ("particles", "achieved_porosity", "achieved_rock_content", "sigma3_error_max",
                "axial_amplitude_error_max", "peak_stress_ratio", "cycles_done", "wall_time_s",
                "particle_steps_per_s")


def closed_form() -> dict:
    """The study's closed-form numbers: roller stresses, porosity splits, the default gradation.

    Returns
    -------
    dict
        ``roller`` (mode -> stresses), ``porosity`` (one split per Table 5-7 case),
        ``gradation`` (descriptors) and ``lab_specimen_phase_mass_percent``
        (stone, lumpy, sphere: the curve cut at 20 mm, R = 30 %).
    """
    grad = gradation.load(DECKS / "gradation_jinan.toml")
    model = gradation.with_rock_content(gradation.substitute_oversize(grad), 30.0)
    return {
        "roller": {name: asdict(roller.stress(roller.mode(name))) for name in ("strong", "weak")},
        "porosity": [asdict(porosity.split(n0, rock)) for n0, rock in POROSITY_CASES],
        "gradation": asdict(gradation.descriptors(grad)),
        "lab_specimen_phase_mass_percent": gradation.phase_mass_percent(gradation.model_fractions(model)),
    }


def closed_form_report(data: dict) -> list[str]:
    """The numbers of :func:`closed_form` as text lines."""
    lines = ["Roller to triaxial stresses (Formula 12, K0 = 1/3):"]
    for name, s in data["roller"].items():
        lines.append(f"  {name:6s} {s['frequency_hz']:4g} Hz  sigma_p {s['sigma_p_kpa']:6.1f} kPa  "
                     f"sigma_3 {s['sigma3_kpa']:6.1f} kPa")
    lines.append("Porosity split (stone volume b, soil volume a, phase porosities):")
    for p in data["porosity"]:
        lines.append(f"  n0 {p['n0']:4.2f} R {p['rock_content_percent']:3g} %  b {p['b']:.3f}  a {p['a']:.3f}  "
                     f"n_stone {p['n_stone']:.3f}  n_soil {p['n_soil']:.3f}")
    d = data["gradation"]
    lines.append(f"Default gradation: Cu {d['cu']:.2f}  Cc {d['cc']:.3f}  dmax {d['dmax_mm']:g} mm  "
                 f"rock content {d['rock_content_percent']:.1f} %")
    phases = data["lab_specimen_phase_mass_percent"]
    lines.append(f"  lab specimen (<= 20 mm, R = 30 %): stone {phases['stone']:.1f} %  lumpy soil "
                 f"{phases['lumpy']:.1f} %  spherical soil {phases['sphere']:.1f} %")
    return lines


def demo(out=None, show_progress: bool = True, echo=print) -> dict:
    """Generate, run and report the smoke case; the closed-form numbers beside it.

    Parameters
    ----------
    out : str or Path, optional
        Run folder to create (default: a new folder under ``runs/``).
    show_progress : bool
        Progress bar of the run on stderr.
    echo : callable or None
        Called with each text line as soon as it is known (None: silent).

    Returns
    -------
    dict
        ``closed_form`` (:func:`closed_form`), ``run_dir``, ``status``, ``failure``,
        ``summary`` (the run's main figures) and ``report`` (the HTML page).
    """
    from post.report import write_report

    from . import runfolder
    from .generate import generate
    from .run import run

    echo = echo or (lambda line: None)
    case = DECKS / "smoke.toml"
    # first, so that a refused --out prints nothing but its one-line error
    folder = generate(case, out=out) if out else generate(case)
    numbers = closed_form()
    echo("\n".join(closed_form_report(numbers)))
    echo(f"\nSmoke case {case.name} -> {folder}")
    run(folder, show_progress=show_progress)
    summary = runfolder.read_json(folder / runfolder.SUMMARY_FILE)
    echo(f"status: {summary['status']}" + (f" ({summary['failure']})" if summary["failure"] else ""))
    for key in SUMMARY_KEYS:
        echo(f"  {key}: {summary[key]}")
    report = write_report(folder)
    echo(f"report: {report}")
    return {"closed_form": numbers, "run_dir": str(folder), "status": summary["status"],
            "failure": summary["failure"], "summary": {key: summary[key] for key in SUMMARY_KEYS},
            "report": str(report)}
