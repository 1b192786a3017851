"""Real stone shape: field stones as rigid multisphere clumps of the ten crushed-stone templates."""
from . import Parameter
from ..multisphere import STONE_FILLS, stone_glob, with_lumpy_clumps, with_stone_clumps

NAME = "real_shape"
SUMMARY = """
Crushed stone is angular, elongated and flat; a sphere of the same volume rolls
where the real stone interlocks. This effect gives every stone class (> 5 mm in
the real curve) the shapes of the ten crushed-stone templates in templates/stones,
each filled with 5, 10 or 20 overlapping spheres (at 20: volume within 0.05 %,
principal moments within 5 %; at 10 within 8 %) and moved as one rigid body by fix
multisphere. Soil stays spherical, unless lumpy_soil = 1 makes the study's lumpy soil
(2.5-5 mm) clumps of 2, 3 and 4 overlapping spheres too, as the study builds it. It raises the stress ratio the skeleton carries
and changes the fabric; it costs 1.6-2.8x the run time of spheres and does not
scale across ranks (docs/shapes.md).
"""
PARAMETERS = (
    Parameter("templates", 10, 1, 10, "-", "how many of the stone templates to use, in equal numbers"),
    Parameter("spheres_per_stone", 20, 5, 20, "-",
              "spheres per stone clump: the committed fill nearest the value (5, 10 or 20)"),
    Parameter("lumpy_soil", 0, 0, 1, "-", "1: the lumpy soil (2.5-5 mm) as clumps of 2-4 spheres; 0: spheres"),
)


def fill_size(value: float) -> int:
    """The committed fill (spheres per stone) nearest ``value``; the finer of two equally near."""
    return min(STONE_FILLS, key=lambda k: (abs(k - value), -k))


def apply(inputs, params):
    stones = with_stone_clumps(inputs, int(params["templates"]), stone_glob(fill_size(params["spheres_per_stone"])))
    return with_lumpy_clumps(stones) if params["lumpy_soil"] >= 0.5 else stones
