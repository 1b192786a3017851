"""Real stone shape: field stones as rigid multisphere clumps of the ten crushed-stone templates."""
from dataclasses import replace
from functools import cache

from . import Parameter
from .. import multisphere

NAME = "real_shape"
SUMMARY = """
Crushed stone is angular, elongated and flat; a sphere of the same volume rolls
where the real stone interlocks. This effect gives every stone class (> 5 mm in
the real curve) the shapes of the ten crushed-stone templates in templates/stones,
each filled with 20 overlapping spheres (volume within 0.05 %, principal moments
within 5 %) and moved as one rigid body by fix multisphere. Soil stays spherical.
It raises the stress ratio the skeleton carries and changes the fabric; it costs
1.6-2.8x the run time of spheres and does not scale across ranks (docs/shapes.md).
"""
PARAMETERS = (
    Parameter("templates", 10, 1, 10, "-", "how many of the stone templates to use, in equal numbers"),
)
CLUMP_GLOB = "stone_*_n20.txt"


@cache
def stone_clumps(n: int, pattern: str = CLUMP_GLOB, overlapping: bool = True
            ) -> tuple[tuple[str, ...], tuple[multisphere.Clump, ...]]:
    files = sorted(multisphere.CLUMPS_DIR.glob(pattern))[:n]
    clumps = tuple(multisphere.Clump(*multisphere.read_template(f), overlapping=overlapping) for f in files)
    return tuple(f.name for f in files), clumps


def with_stone_clumps(inputs, n: int, pattern: str = CLUMP_GLOB, overlapping: bool = True,
                      size_factors=None, extra_params=None, integrator_on_last: bool = False):
    """Every stone class as multisphere clumps of the first ``n`` templates matching ``pattern``.

    ``size_factors`` (one per template, default 1) scale each clump's
    equivalent diameter; ``extra_params`` is merged into every stone class's
    params; the one fix multisphere is declared with the first stone class,
    or with the last when ``integrator_on_last`` (after every class's own
    fixes).
    """
    names, clumps = stone_clumps(n, pattern, overlapping)
    files = [f"templates/{name}" for name in names]
    factors = list(size_factors or [1.0] * len(clumps))
    stones = [k for k, pc in enumerate(inputs.particle_classes) if pc.phase == "stone"]
    if not stones:
        return inputs
    owner = stones[-1] if integrator_on_last else stones[0]
    classes, ms_type = [], 1
    for k, pc in enumerate(inputs.particle_classes):
        if pc.phase != "stone":
            classes.append(pc)
            continue
        diameter_m = 2.0 * max(pc.radii_m)
        shape = multisphere.class_params(list(clumps), files, [diameter_m * f for f in factors],
                                         first_ms_type=ms_type, define_integrator=k == owner)
        shape.update(extra_params or {})
        classes.append(replace(pc, kind="multisphere", radii_m=tuple(shape["bounding_radii_m"]),
                               number_fractions=(1.0 / len(clumps),) * len(clumps), mass_fractions=None,
                               params=shape))
        ms_type += len(clumps)
    return replace(inputs, particle_classes=tuple(classes))


def apply(inputs, params):
    return with_stone_clumps(inputs, int(params["templates"]))
