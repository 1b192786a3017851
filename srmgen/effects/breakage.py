"""Particle breakage: a stone falls apart when the force on one of its spheres is too high."""
import math

import numpy as np

from . import Parameter, fragment, with_fragments
from ..multisphere import stone_clumps, with_stone_clumps

NAME = "breakage"
SUMMARY = """
Under repeated roller passes the weakest stones crush: corners break off and
some stones split, which lets the skeleton settle further and feeds the fines.
Every stone is a clump of non-overlapping spheres (the crushed-stone templates,
disjoint fill) moved by fix multisphere/break: once the net force on any sphere
of a stone, checked at every history point of the loading, reaches
F = sigma_c * d^2 (sigma_c the crushing strength, d the stones' mean diameter,
as in a point-load index) the stone breaks: its spheres are released and move
on their own. There are no finer fragments. Disjoint spheres fill 52-58 % of a
stone, so each clump is enlarged until it carries the stone's volume. Stones
are intact while the specimen is prepared. With the study's soft contacts the
net sphere forces at 200-320 kPa are some 10-60 N, so rock-like strengths
(tens of MPa) break nothing at such stresses: the effect is for weak or
weathered stone, or for much higher stresses.
"""
PARAMETERS = (
    Parameter("crushing_strength_mpa", 5.0, 0.01, 1000.0, "MPa",
              "sigma_c: net force on one sphere of a stone, over the stones' mean diameter squared, that "
              "breaks the stone", log=True),
    Parameter("templates", 10, 1, 10, "-", "how many of the stone templates to use, in equal numbers"),
)
CLUMP_GLOB = "stone_*_n20_disjoint.txt"
TRIGGER = "brk_force"


def volume_factors(n: int) -> list[float]:
    """Diameter factor per template that gives its disjoint clump the stone's volume (pi/6 d^3)."""
    _, clumps = stone_clumps(n, CLUMP_GLOB, False)
    return [(math.pi / 6.0 / float(np.sum(4.0 / 3.0 * math.pi * c.radii_m ** 3))) ** (1.0 / 3.0) for c in clumps]


def threshold_n(inputs, crushing_strength_mpa: float) -> float:
    """The breaking force (N): crushing strength times the stones' count-weighted mean diameter squared."""
    stones = [pc for pc in inputs.particle_classes if pc.phase == "stone"]
    if not stones:
        raise ValueError("breakage needs stones in the specimen (rock content > 0)")
    counts = np.array([pc.count for pc in stones], dtype=float)
    diameters = np.array([2.0 * max(pc.radii_m) for pc in stones])
    return crushing_strength_mpa * 1e6 * float(np.average(diameters, weights=counts)) ** 2


def apply(inputs, params):
    n = int(params["templates"])
    breaking = {"threshold_n": threshold_n(inputs, params["crushing_strength_mpa"]), "trigger": TRIGGER}
    # fix ms after every stone class's own sphere integrator (see the multisphere template)
    changed = with_stone_clumps(inputs, n, CLUMP_GLOB, overlapping=False, size_factors=volume_factors(n),
                                extra_params={"break": breaking}, integrator_on_last=True)
    return with_fragments(changed, *(fragment(NAME, hook, trigger=TRIGGER)
                                     for hook in ("materials", "before_loading", "every_history_point")))
