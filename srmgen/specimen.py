"""From a case's material to the particle classes of a DEM specimen.

The model gradation (oversize substituted, rescaled to the rock content,
fines below 0.5 mm given to the 1..5 mm group) is cut into its sieve
fractions; each fraction becomes one particle class of one size and one
atom type, so that ``kn = A E* / L`` can be evaluated per type pair.

A real specimen holds far too many particles, so the resolution coarsens:

* ``coarse_graining = k`` multiplies every particle size by ``k``, capped at
  the instrument's maximum size (so no particle outgrows the cell);
* ``target_particles = N`` finds the ``k >= 1`` that gives about ``N``;
* ``min_particle_mm = d`` gives the mass finer than ``d`` to the soil
  fractions at or above ``d`` (the study's own trick, one level further).

Masses, and so the rock content, are kept; only the particle count of
each class is rounded.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import gradation as grad_mod
from .errors import InputError, plain
from .spec import CaseSpec


@dataclass(frozen=True)
class SizeClass:
    """One particle class: a phase, one diameter, and how many particles."""

    phase: str                # "stone" (> 5 mm in the real curve) or "soil"
    kind: str                 # "stone", "lumpy" or "sphere": the shape the study gives it
    diameter_mm: float        # modelled (possibly coarse-grained) diameter
    mass_percent: float       # share of the solid mass
    count: int


@dataclass(frozen=True)
class SpecimenDesign:
    classes: tuple[SizeClass, ...]
    coarse_graining: float
    solid_volume_m3: float
    specimen_volume_m3: float
    target_porosity: float
    rock_content_percent: float            # as rounded into particle counts (by mass)

    @property
    def particles(self) -> int:
        return sum(c.count for c in self.classes)


def model_curve(spec: CaseSpec) -> grad_mod.Gradation:
    """The case's sieve curve after oversize substitution and rock-content rescaling."""
    curve = grad_mod.substitute_oversize(spec.gradation, max_mm=spec.max_size_mm)
    return grad_mod.with_rock_content(curve, spec.rock_content_percent)


def _fractions(spec: CaseSpec) -> list[grad_mod.SizeFraction]:
    fractions = grad_mod.model_fractions(model_curve(spec))
    d_min = spec.resolution.min_particle_mm
    if d_min is None:
        return fractions
    fine = [f for f in fractions if f.upper_mm <= d_min + 1e-12]
    keep = [f for f in fractions if f.upper_mm > d_min + 1e-12]
    if not keep:
        # the limit depends on the curve, the rock content and max_size_mm together, so it is checked here
        top = plain(round(max(f.upper_mm for f in fractions), 6))
        raise InputError("resolution.min_particle_mm", f"{plain(d_min)} mm leaves no particle: the model "
                         f"gradation's largest particles are {top} mm", f"(0.05, {top}) mm")
    # a fraction straddling d_min is cut at d_min, its finer part moving with the rest
    keep = [grad_mod.SizeFraction(max(f.lower_mm, d_min), f.upper_mm, f.mass_percent, f.phase) for f in keep]
    receivers = [i for i, f in enumerate(keep) if f.phase != "stone"] or list(range(len(keep)))
    moved = sum(f.mass_percent for f in fine)
    total = sum(keep[i].mass_percent for i in receivers)
    out = list(keep)
    for i in receivers:
        f = keep[i]
        out[i] = grad_mod.SizeFraction(f.lower_mm, f.upper_mm, f.mass_percent * (1 + moved / total), f.phase)
    return out


def _diameters(fractions, factor: float, cap_mm: float) -> np.ndarray:
    """Representative diameter of each fraction after scaling: geometric mean, capped."""
    lower = np.array([f.lower_mm for f in fractions]) * factor
    upper = np.array([f.upper_mm for f in fractions]) * factor
    return np.minimum(np.sqrt(lower * upper), cap_mm)


def _counts(mass_percent: np.ndarray, diameter_mm: np.ndarray, solid_volume_m3: float) -> np.ndarray:
    particle_volume = math.pi / 6.0 * (diameter_mm * 1e-3) ** 3
    return np.maximum(np.rint(mass_percent / 100.0 * solid_volume_m3 / particle_volume), 0).astype(int)


def design(spec: CaseSpec) -> SpecimenDesign:
    """Particle classes and counts that fill the specimen at its initial porosity."""
    fractions = _fractions(spec)
    mass = np.array([f.mass_percent for f in fractions])
    specimen_volume = math.pi / 4.0 * (spec.diameter_mm * 1e-3) ** 2 * spec.height_mm * 1e-3
    solid_volume = (1.0 - spec.n0) * specimen_volume
    cap = spec.max_size_mm

    def count_for(k: float) -> int:
        return int(_counts(mass, _diameters(fractions, k, cap), solid_volume).sum())

    factor = spec.resolution.coarse_graining or 1.0
    target = spec.resolution.target_particles
    if target is not None:
        k_max = cap / min(f.lower_mm for f in fractions)
        if count_for(k_max) > target:
            raise InputError("resolution.target_particles", f"{target} particles cannot fill the specimen even with "
                             f"every particle at the {cap:g} mm maximum ({count_for(k_max)} needed)",
                             f">= {count_for(k_max)}")
        lo, hi = 1.0, k_max
        if count_for(lo) > target:
            for _ in range(60):
                mid = math.sqrt(lo * hi)
                lo, hi = (mid, hi) if count_for(mid) > target else (lo, mid)
            factor = hi
    diameters = _diameters(fractions, factor, cap)
    counts = _counts(mass, diameters, solid_volume)
    classes = _merge([
        SizeClass(phase="stone" if f.phase == "stone" else "soil", kind=f.phase, diameter_mm=float(d),
                  mass_percent=float(m), count=int(n))
        for f, d, m, n in zip(fractions, diameters, mass, counts) if n > 0
    ])
    if not classes:
        raise InputError("resolution", "the specimen would hold no particle", "a finer resolution")
    solid_mass = np.array([c.count * c.diameter_mm**3 for c in classes])
    stone = sum(m for m, c in zip(solid_mass, classes) if c.phase == "stone")
    return SpecimenDesign(
        classes=tuple(classes), coarse_graining=float(factor), solid_volume_m3=solid_volume,
        specimen_volume_m3=specimen_volume, target_porosity=spec.n0,
        rock_content_percent=float(100.0 * stone / solid_mass.sum()),
    )


def _merge(classes: list[SizeClass]) -> list[SizeClass]:
    """Join classes that coarse-graining made identical (same phase, kind and size)."""
    merged: dict[tuple, SizeClass] = {}
    for c in classes:
        key = (c.phase, c.kind, round(c.diameter_mm, 9))
        if key in merged:
            m = merged[key]
            merged[key] = SizeClass(c.phase, c.kind, c.diameter_mm, m.mass_percent + c.mass_percent, m.count + c.count)
        else:
            merged[key] = c
    return sorted(merged.values(), key=lambda c: (c.phase != "stone", -c.diameter_mm))
