"""Real stone shape: field stones as rigid multisphere clumps of the ten crushed-stone templates."""
from dataclasses import replace
from functools import cache

from . import Parameter
from .. import deck, multisphere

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


def _clump_file(template: dict) -> str:
    return template["file"].rsplit("/", 1)[-1]


def _kind() -> deck.ParticleKind:
    def volume(pc):
        return sum(f * v for f, v in zip(pc.number_fraction_list(), pc.params["volumes_m3"]))

    return deck.ParticleKind(
        template="multisphere/particle_class.j2",
        particle_volume_m3=volume,
        min_mass_kg=lambda pc: min(pc.params["volumes_m3"]) * pc.density_kg_m3,
        max_radius_m=lambda pc: max(pc.params["bounding_radii_m"]),
        # the sphere files travel with the run folder, so it reruns on its own
        extra_files=lambda pc: {t["file"]: (multisphere.CLUMPS_DIR / _clump_file(t)).read_text()
                                for t in pc.params["templates"]},
    )


@cache
def _clumps(n: int) -> tuple[tuple[str, ...], tuple[multisphere.Clump, ...]]:
    files = sorted(multisphere.CLUMPS_DIR.glob(CLUMP_GLOB))[:n]
    clumps = tuple(multisphere.Clump(*multisphere.read_template(f), overlapping=True) for f in files)
    return tuple(f.name for f in files), clumps


def apply(inputs, params):
    deck.register_kind("multisphere", _kind())
    n = int(params["templates"])
    names, clumps = _clumps(n)
    files = [f"templates/{name}" for name in names]
    classes, ms_type, first = [], 1, True
    for pc in inputs.particle_classes:
        if pc.phase != "stone":
            classes.append(pc)
            continue
        diameter_m = 2.0 * max(pc.radii_m)
        shape = multisphere.class_params(list(clumps), files, [diameter_m] * n, first_ms_type=ms_type,
                                         define_integrator=first)
        classes.append(replace(pc, kind="multisphere", radii_m=tuple(shape["bounding_radii_m"]),
                               number_fractions=(1.0 / n,) * n, mass_fractions=None, params=shape))
        ms_type, first = ms_type + n, False
    return replace(inputs, particle_classes=tuple(classes))
