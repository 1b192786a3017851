"""Real stone shape: field stones as rigid multisphere clumps of the ten crushed-stone templates."""
from . import Parameter
from ..multisphere import with_stone_clumps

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


def apply(inputs, params):
    return with_stone_clumps(inputs, int(params["templates"]))
