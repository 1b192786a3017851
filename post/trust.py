"""When a run's numbers should not be trusted as a laboratory specimen's: the report's first warnings.

A DEM specimen can run to completion and still say little about the test it
models. Five checks, each from the run folder alone (case, manifest,
metrics), each a :class:`Concern` with the value, the limit and why it
matters:

* ``specimen_to_particle_ratio``: specimen diameter over the largest
  modelled particle. Triaxial standards (ASTM D3999 / D5311 for cyclic
  tests, D4767) ask for at least :data:`SPECIMEN_TO_PARTICLE_MIN` so that
  the walls do not order the packing and one grain does not carry a column.
* ``particles``: below :data:`PARTICLES_MIN` the specimen is a few grains
  across and every number is one draw with a wide seed-to-seed spread.
* ``coarse_graining``: the sizes were scaled up to reach the particle count;
  when the largest modelled soil grain is as large as the smallest stone the
  stone/soil distinction the gradation describes is gone.
* ``resilient_modulus``: the median resilient modulus over the cycles against
  the range of compacted granular soils and soil-rock fills
  (:data:`RESILIENT_MODULUS_PLAUSIBLE_MPA`); outside it the contact stiffness
  (often lowered for a longer timestep) sets the response, not the material.
* ``inertia``: the specimen's first axial natural frequency, from the
  measured modulus (f1 grows as its square root) and the manifest's
  ``inertia`` record, must be at least the recorded ratio (10) times the
  loading frequency, or inertia is part of the response: a density-scaled
  run was let through on an estimated modulus, and a soft model (the study's
  contact moduli) makes a tall specimen's test dynamic even unscaled.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from srmgen.runfolder import RunFolder

SPECIMEN_TO_PARTICLE_MIN = 6.0
PARTICLES_MIN = 1000
#: Resilient moduli of unbound granular materials and compacted soil-rock fills span about 50-500 MPa;
#: an order of magnitude outside (below 20 or above 2000 MPa) is not that material.
RESILIENT_MODULUS_PLAUSIBLE_MPA = (20.0, 2000.0)


@dataclass(frozen=True)
class Concern:
    """One reason to distrust a run: the quantity, its value, the limit it misses, and why.

    Attributes
    ----------
    key : str
        ``specimen_to_particle_ratio``, ``particles``, ``coarse_graining``, ``resilient_modulus`` or
        ``inertia``.
    value : float
    limit : str
        The limit in words (e.g. ``">= 6"``).
    text : str
        One sentence for the engineer.
    """

    key: str
    value: float
    limit: str
    text: str

    def to_json(self) -> dict:
        return {"key": self.key, "value": self.value, "limit": self.limit, "text": self.text}


def concerns(run: RunFolder, metrics: dict | None = None) -> list[Concern]:
    """Every check of the module docstring that ``run`` fails, in its order.

    Parameters
    ----------
    run : RunFolder
        Any run folder (the checks of the specimen need only its case and manifest).
    metrics : dict, optional
        Its ``metrics.json`` content; without it (or without resilient moduli,
        e.g. a monotonic run) the stiffness check is left out.
    """
    classes = run.manifest.get("design", {}).get("classes", [])
    found = [specimen_ratio(2e3 * run.specimen_radius_m, classes), particle_count(run.manifest.get("particles")),
             grain_overlap(classes, run.manifest.get("coarse_graining")),
             stiffness((metrics or {}).get("cycles", [])),
             inertia(run.manifest.get("inertia"), (metrics or {}).get("cycles", []))]
    return [c for c in found if c is not None]


def specimen_ratio(diameter_mm: float, classes) -> Concern | None:
    """Specimen diameter over the largest modelled particle diameter, when below the standards' minimum."""
    largest = max((float(c["diameter_mm"]) for c in classes), default=math.nan)
    ratio = diameter_mm / largest
    if not ratio < SPECIMEN_TO_PARTICLE_MIN:
        return None
    return Concern("specimen_to_particle_ratio", ratio, f">= {SPECIMEN_TO_PARTICLE_MIN:g}",
                   f"The specimen is {ratio:.1f} largest particles across ({diameter_mm:g} mm over "
                   f"{largest:g} mm); triaxial standards ask for {SPECIMEN_TO_PARTICLE_MIN:g} or more, or the walls "
                   "order the packing and single grains carry the load.")


def particle_count(particles) -> Concern | None:
    """The particle count, when below :data:`PARTICLES_MIN`."""
    if particles is None or particles >= PARTICLES_MIN:
        return None
    return Concern("particles", float(particles), f">= {PARTICLES_MIN}",
                   f"{particles} particles: every number is one draw with a wide seed-to-seed spread; "
                   "run several seeds (srmgen run CASE --seeds 3) before comparing or ranking.")


def grain_overlap(classes, coarse_graining) -> Concern | None:
    """The coarse-graining factor, when it made the largest soil grain at least as large as the smallest stone."""
    stones = [float(c["diameter_mm"]) for c in classes if c["phase"] == "stone"]
    soil = [float(c["diameter_mm"]) for c in classes if c["phase"] != "stone"]
    if not stones or not soil or max(soil) < min(stones):
        return None
    factor = float(coarse_graining) if coarse_graining is not None else math.nan
    return Concern("coarse_graining", factor, f"soil grains smaller than the stones (largest soil {max(soil):g} mm "
                   f"< smallest stone {min(stones):g} mm)",
                   f"Sizes scaled up {factor:.3g}x to reach the particle count: the largest soil grain "
                   f"({max(soil):g} mm) is as large as the smallest stone ({min(stones):g} mm), so the model no longer "
                   "separates stones from soil; a finer resolution (more particles) restores it.")


def _moduli_mpa(rows) -> np.ndarray:
    moduli = np.array([r["resilient_modulus_mpa"] for r in rows if r.get("resilient_modulus_mpa") is not None],
                      dtype=float)
    return moduli[np.isfinite(moduli)]


def stiffness(rows) -> Concern | None:
    """The median resilient modulus over the cycles, when outside :data:`RESILIENT_MODULUS_PLAUSIBLE_MPA`."""
    moduli = _moduli_mpa(rows)
    if not len(moduli):
        return None
    median = float(np.median(moduli))
    low, high = RESILIENT_MODULUS_PLAUSIBLE_MPA
    if low <= median <= high:
        return None
    return Concern("resilient_modulus", median, f"{low:g}-{high:g} MPa",
                   f"Resilient modulus {median:.3g} MPa (median over {len(moduli)} cycles) is an order of magnitude "
                   "outside compacted granular soils and soil-rock fills (about 50-500 MPa): the contact stiffness, "
                   "not the material, sets the response; strains scale with it.")


def inertia(scaled: dict | None, rows) -> Concern | None:
    """A cyclic run's first axial natural frequency with its measured (median) resilient modulus, when below
    the manifest's ``frequency_ratio_min`` times the loading frequency.

    ``scaled`` is the manifest's ``inertia`` record (:class:`srmgen.densityscale.Inertia`).
    """
    moduli = _moduli_mpa(rows)
    if not scaled or not len(moduli):
        return None
    measured = float(np.median(moduli))
    f1 = scaled["natural_frequency_hz"] * math.sqrt(1e6 * measured / scaled["modulus_estimate_pa"])
    needed = scaled["frequency_ratio_min"] * scaled["loading_frequency_hz"]
    if f1 >= needed:
        return None
    scaled_by = f"Density scaled {scaled['scale']:g}x: with" if scaled["scale"] > 1 else "With"
    remedy = ("rerun with a smaller density_scale" if scaled["scale"] > 1 else
              "the test is dynamic in the model (a stiffer contact model or a shorter specimen is not)")
    return Concern("inertia", f1, f">= {needed:g} Hz",
                   f"{scaled_by} the measured resilient modulus ({measured:.3g} MPa) the specimen's first axial "
                   f"natural frequency is {f1:.3g} Hz, below {scaled['frequency_ratio_min']:g} x the loading "
                   f"frequency ({scaled['loading_frequency_hz']:g} Hz), so inertia is part of the response; {remedy}.")
