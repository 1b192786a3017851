"""``srmgen demo``: the default case end to end.

Prints the closed-form part of the study (roller stresses, porosity split,
default gradation), then generates the smoke case, runs it in LIGGGHTS on
two ranks, post-processes it and writes its HTML report.
"""
from __future__ import annotations

from pathlib import Path

from . import gradation, porosity, roller

DECKS = Path(__file__).resolve().parent.parent / "decks"


def closed_form_report() -> list[str]:
    lines = ["Roller to triaxial stresses (Formula 12, K0 = 1/3):"]
    for name in ("strong", "weak"):
        s = roller.stress(roller.mode(name))
        lines.append(f"  {name:6s} {s.frequency_hz:4g} Hz  sigma_p {s.sigma_p_kpa:6.1f} kPa  sigma_3 {s.sigma3_kpa:6.1f} kPa")
    lines.append("Porosity split (stone volume b, soil volume a, phase porosities):")
    for n0, rock in ((0.35, 30), (0.25, 30), (0.25, 50), (0.25, 70)):
        p = porosity.split(n0, rock)
        lines.append(f"  n0 {n0:4.2f} R {rock:3d} %  b {p.b:.3f}  a {p.a:.3f}  n_stone {p.n_stone:.3f}  n_soil {p.n_soil:.3f}")
    grad = gradation.load(DECKS / "gradation_jinan.toml")
    d = gradation.descriptors(grad)
    lines.append(f"Default gradation: Cu {d.cu:.2f}  Cc {d.cc:.3f}  dmax {d.dmax_mm:g} mm  "
                 f"rock content {d.rock_content_percent:.1f} %")
    model = gradation.with_rock_content(gradation.substitute_oversize(grad), 30.0)
    phases = gradation.phase_mass_percent(gradation.model_fractions(model))
    lines.append(f"  lab specimen (<= 20 mm, R = 30 %): stone {phases['stone']:.1f} %  lumpy soil "
                 f"{phases['lumpy']:.1f} %  spherical soil {phases['sphere']:.1f} %")
    return lines


def main(args) -> int:
    from post.report import write_report

    from . import runfolder
    from .generate import generate
    from .run import run

    case = DECKS / "smoke.toml"
    # first, so that a refused --out prints nothing but its one-line error
    folder = generate(case, out=args.out) if args.out else generate(case)
    print("\n".join(closed_form_report()))
    print(f"\nSmoke case {case.name} -> {folder}")
    run(folder, np=2)
    summary = runfolder.read_json(folder / runfolder.SUMMARY_FILE)
    print(f"status: {summary['status']}" + (f" ({summary['failure']})" if summary["failure"] else ""))
    for key in ("particles", "achieved_porosity", "achieved_rock_content", "sigma3_error_max",
                "axial_amplitude_error_max", "peak_stress_ratio", "cycles_done", "wall_time_s",
                "particle_steps_per_s"):
        print(f"  {key}: {summary[key]}")
    report = write_report(folder)
    print(f"report: {report}")
    return 0 if summary["status"] == "complete" else 1
