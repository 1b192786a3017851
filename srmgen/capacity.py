"""The measured capacity of the particle models, and the check of a cyclic case against it.

``srmgen/data/capacity.json`` is written by ``benchmarks/bench_capacity.py``
(docs/capacity.md): per particle model (spheres; spheres with the
``rolling_resistance`` effect at a coefficient mu_r; stones as the ``real_shape``
effect's clumps of 5, 10 or 20 spheres) and sigma3, the peak and
residual sigma1/sigma3 of monotonic drained compressions over seeds, and the
model's cost per particle-step.  :func:`check_case` compares a cyclic case's
peak sigma1/sigma3 with the peak its model carried there: a case asking more
fails in its first cycles (README, "What a sphere-only specimen can carry"),
so ``srmgen generate`` refuses it unless forced.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

from . import deckplan, densityscale, resolve
from .effects import real_shape
from .errors import InputError
from .particlekinds import PARTICLE_KINDS
from .resolve import ResolvedCase

TABLE_PATH = Path(__file__).resolve().parent / "data" / "capacity.json"


def model_name(mu_r: float, spheres_per_stone: int | None = None, contact: dict | None = None,
               lumpy_soil: bool = False) -> str:
    """The table's name of a particle model: spheres with rolling resistance ``mu_r`` (0: plain
    spheres), or with ``spheres_per_stone`` the stones as real-shape clumps of that many spheres
    (with rolling resistance ``mu_r`` between them when it is not 0; ``lumpy_soil``: the lumpy soil
    as clumps too);
    a case's own contact rows (``CaseSpec.contact``) follow after a semicolon, e.g.
    ``"real_shape clumps n=5; stone_stone friction=0.8"`` (Table 8's rows have no suffix)."""
    rolling = f"rolling_resistance mu_r={mu_r:g}"
    name = ((f"real_shape clumps n={spheres_per_stone}" + (" + lumpy soil clumps" if lumpy_soil else "")
             + (f" + {rolling}" if mu_r else ""))
            if spheres_per_stone is not None else "spheres" if mu_r == 0 else rolling)
    rows = [f"{row} {key}={value:g}" for row, values in sorted((contact or {}).items())
            for key, value in sorted(values.items())]
    return "; ".join([name, *rows])


@dataclass(frozen=True)
class Capacity:
    """What a case's particle model carried at its sigma3, and what the case asks."""

    model: str
    sigma3_kpa: float
    peak_stress_ratio: float              # measured (mean over seeds, interpolated in log sigma3)
    peak_stress_ratio_sd: float | None
    asked_stress_ratio: float             # the case's sigma1_max / sigma3
    cost_us_per_particle_step: float
    measured_sigma3_kpa: tuple[float, ...]
    cell: str                             # the cell the table was measured in

    @property
    def carried(self) -> bool:
        return self.asked_stress_ratio <= self.peak_stress_ratio


def read_table(path: Path = TABLE_PATH) -> dict:
    """The capacity table ({} when it has not been measured on this checkout)."""
    return json.loads(path.read_text()) if path.is_file() else {}


def case_model(case: ResolvedCase) -> str | None:
    """The table's model name of a case, or None when the table cannot describe it: any effect but
    rolling resistance and real-shape clumps of all ten templates (cohesion, ...) makes a model the
    table has not measured.  A case's own contact rows are part of the name (:func:`model_name`)."""
    effects = set(case.spec.effects)
    contact = case.spec.contact
    if not effects <= {"rolling_resistance", "real_shape"}:
        return None
    mu_r = (float(case.spec.effect_parameters.get("rolling_resistance", {}).get("coefficient", 0.1))
            if "rolling_resistance" in effects else 0.0)
    if "real_shape" not in effects:
        return model_name(mu_r, contact=contact)
    params = case.spec.effect_parameters.get("real_shape", {})
    if int(params.get("templates", 10)) != 10:
        return None
    return model_name(mu_r, real_shape.fill_size(float(params.get("spheres_per_stone", 20))), contact,
                      float(params.get("lumpy_soil", 0)) >= 0.5)


def _interpolated(points: dict[float, float], sigma3_kpa: float) -> float:
    """Linear in log sigma3 between the measured stresses, the nearest one outside them."""
    xs = sorted(points)
    if sigma3_kpa <= xs[0]:
        return points[xs[0]]
    if sigma3_kpa >= xs[-1]:
        return points[xs[-1]]
    hi = next(i for i, x in enumerate(xs) if x >= sigma3_kpa)
    a, b = xs[hi - 1], xs[hi]
    t = (math.log(sigma3_kpa) - math.log(a)) / (math.log(b) - math.log(a))
    return points[a] + t * (points[b] - points[a])


def capacity(case: ResolvedCase, table: dict) -> Capacity | None:
    """The measured capacity of ``case``'s model at its sigma3; None if the table lacks the model."""
    model = case_model(case)
    entry = table.get("models", {}).get(model) if model else None
    if not entry or not entry["sigma3_kpa"]:
        return None
    by_sigma3 = {float(k): v for k, v in entry["sigma3_kpa"].items()}
    load = case.spec.loading
    sd = {k: v["peak_stress_ratio"]["sd"] for k, v in by_sigma3.items() if v["peak_stress_ratio"]["sd"] is not None}
    return Capacity(
        model=model, sigma3_kpa=load.sigma3_kpa,
        peak_stress_ratio=_interpolated({k: v["peak_stress_ratio"]["mean"] for k, v in by_sigma3.items()},
                                        load.sigma3_kpa),
        peak_stress_ratio_sd=_interpolated(sd, load.sigma3_kpa) if sd else None,
        asked_stress_ratio=load.sigma1_max_kpa / load.sigma3_kpa,
        cost_us_per_particle_step=entry["cost_us_per_particle_step"]["mean"],
        measured_sigma3_kpa=tuple(sorted(by_sigma3)), cell=provenance(table, model).get("cell", "?"),
    )


def provenance(table: dict, model: str) -> dict:
    """Where a model's rows were measured: its own ``provenance`` (a campaign on another case, e.g.
    the full-size ballast), else the table's."""
    entry = table.get("models", {}).get(model, {})
    return entry.get("provenance") or table.get("provenance", {})


def estimated_steps(case: ResolvedCase) -> int:
    """Time steps of the loading (cycles x steps per cycle); the preparation comes on top."""
    return case.spec.cycles * deckplan.plan(case.inputs).steps_per_cycle


def estimated_spheres(case: ResolvedCase) -> int:
    """The spheres (LIGGGHTS atoms) of a case: its particles, a clump counted by its spheres. The
    measured cost is per atom-step (LIGGGHTS' loop), so a run's cost scales with these."""
    return round(sum(pc.count * PARTICLE_KINDS[pc.kind].spheres_per_particle(pc)
                     for pc in case.inputs.particle_classes))


def estimated_hours(case: ResolvedCase, cost_us_per_particle_step: float) -> float:
    """Loading steps x spheres at the measured cost, in hours (one rank)."""
    return estimated_steps(case) * estimated_spheres(case) * cost_us_per_particle_step * 1e-6 / 3600.0


def check_case(case: ResolvedCase, table: dict) -> Capacity | None:
    """Refuse a cyclic case whose peak sigma1/sigma3 its particle model did not carry.

    Returns the capacity (None for a monotonic case, which measures it, or a model the
    table lacks).

    Raises
    ------
    InputError
        ``loading``, with the asked and the measured ratio, when the case asks more.
    """
    if case.spec.loading.monotonic:
        return None
    found = capacity(case, table)
    if found is not None and not found.carried:
        spread = "" if found.peak_stress_ratio_sd is None else f" +- {found.peak_stress_ratio_sd:.2f}"
        raise InputError("loading", f"peak sigma1/sigma3 {found.asked_stress_ratio:.2f} exceeds what {found.model} "
                         f"carried at sigma3 {found.sigma3_kpa:g} kPa in monotonic compression ({found.cell} cell): "
                         f"{found.peak_stress_ratio:.2f}{spread} (docs/capacity.md; --force runs it anyway)",
                         f"sigma1/sigma3 <= {found.peak_stress_ratio:.2f} for this particle model")
    return found


def describe(case: ResolvedCase, table: dict) -> list[str]:
    """What ``srmgen generate`` says about a case: its model's capacity, the cost, the resolution."""
    found = capacity(case, table)
    design = case.design
    largest_mm = max(c.diameter_mm for c in design.classes)
    lines = []
    if case.spec.loading.monotonic:
        lines.append("capacity: a monotonic compression measures it (docs/capacity.md)")
    elif not table:
        lines.append("capacity: not measured on this checkout (benchmarks/bench_capacity.py writes "
                     "srmgen/data/capacity.json)")
    elif found is None:
        model = case_model(case) or f"effects: {', '.join(case.spec.effects)}"
        lines.append(f"capacity: not measured for this particle model ({model}; docs/capacity.md)")
    else:
        spread = (" (one seed: its spread not measured)" if found.peak_stress_ratio_sd is None else
                  f" +- {found.peak_stress_ratio_sd:.2f} (sd over seeds)")
        lines.append(f"capacity: {found.model} carried sigma1/sigma3 {found.peak_stress_ratio:.2f}{spread} at sigma3 "
                     f"{found.sigma3_kpa:g} kPa (measured at {', '.join(f'{s:g}' for s in found.measured_sigma3_kpa)}"
                     f" kPa, {found.cell} cell); this case asks {found.asked_stress_ratio:.2f}" + _margin(found))
    steps = estimated_steps(case)
    cost = found.cost_us_per_particle_step if found else _any_cost(table)
    hours = "" if cost is None else (f" at {cost:.3g} us per particle-step (measured) = "
                                     f"{_duration(estimated_hours(case, cost))} on one rank")
    spheres = estimated_spheres(case)
    counted = (f"{design.particles:,} particles" if spheres == design.particles else
               f"{spheres:,} spheres ({design.particles:,} particles)")
    lines.append(f"estimated cost: {steps:,} loading steps x {counted}{hours}, preparation not included")
    lines.append(f"specimen-to-largest-particle ratio: {case.spec.diameter_mm / largest_mm:.3g} "
                 f"(diameter {case.spec.diameter_mm:g} mm, largest particle {largest_mm:.3g} mm)")
    if case.inertia is not None:
        lines.append(densityscale.describe(case.inertia))
    plan = deckplan.plan(case.inputs)
    soft = plan.stiffening
    if soft is not None:
        level = resolve.stiffness_level(soft.scale * resolve.softest_e_mpa(case.spec, design), case.inputs.sigma3_pa)
        lines.append(f"preparation at {soft.scale:g} x the contact stiffness: time step {soft.prep_dt_s / plan.dt_s:.3g} x "
                     f"and servo speed {soft.prep_axial_servo.vel_max_m_s / plan.axial_servo.vel_max_m_s:.3g} x the "
                     f"loading's; its softest contacts at the stiffness level {level:.3g} (at least "
                     f"{resolve.PREP_STIFFNESS_LEVEL_MIN:g})")
    return lines


def _margin(found: Capacity) -> str:
    """A warning when a carried case asks within the seed spread (or 10 %) of what its model carried."""
    gap = found.peak_stress_ratio - found.asked_stress_ratio
    close = gap < (found.peak_stress_ratio_sd or 0.1 * found.peak_stress_ratio)
    return (f"; {100 * gap / found.peak_stress_ratio:.1f} % below the measured peak, within its spread: another "
            f"specimen may not carry it") if found.carried and close else ""


def _duration(hours: float) -> str:
    """Hours, with days beside them when it is more than two days (a run that needs planning)."""
    return f"{hours:.3g} h" + (f" ({hours / 24:.3g} days)" if hours > 48 else "")


def _any_cost(table: dict) -> float | None:
    """The plain sphere model's cost per particle-step when the case's own model is not measured."""
    entry = table.get("models", {}).get(model_name(0.0))
    return entry["cost_us_per_particle_step"]["mean"] if entry else None
