"""Moisture softening of the fine soil: softer contacts wherever a soil grain touches."""
from dataclasses import replace

from . import Parameter, fragment, pair_matrix, phases, with_fragments

NAME = "soil_softening"
SUMMARY = """
The stiffness of a silty or clayey fine fraction falls steeply with its water
content: wetter soil has weaker bonds and less suction, and its resilient
modulus can drop by half between the dry and the wet side of the optimum.
The study's Table 8 stiffnesses are calibrated at one moisture. The effect
lowers kn and kt of every contact in which a soil grain takes part
(soil-soil, soil-stone, soil-wall) by a lost fraction, and its damping
coefficients by the square root of that so the damping ratio stays the same;
stone-stone contacts keep theirs. The specimen is built and consolidated
with the baseline stiffness and softened once it has reached its porosity,
like a specimen soaked under its confining stress: it settles (the softened
contacts take up the load with a larger overlap) before the loading starts,
so runs with and without the effect start from the same packing, and it then
responds with a resilient strain larger by about 1 / (1 - loss). Switched on
at the start of loading instead, the settlement came as a jump the servos
could not follow (sigma3 lost by 19 % at a loss of 0.3).
"""
PARAMETERS = (
    Parameter("stiffness_loss", 0.25, 0.0, 0.6, "-", "fraction of kn and kt that contacts with a soil grain lose",
              neutral=0.0),
)


def apply(inputs, params):
    keep = 1.0 - params["stiffness_loss"]

    def law(i, j):
        base = inputs.contact_pair(i, j)
        if "soil" not in phases(inputs, i, j):
            return base
        return replace(base, kn_n_per_m=base.kn_n_per_m * keep, kt_n_per_m=base.kt_n_per_m * keep,
                       gamman=base.gamman * keep ** 0.5, gammat=base.gammat * keep ** 0.5)

    def matrix(field):
        return pair_matrix(inputs, lambda i, j: getattr(law(i, j), field))

    values = dict(n_types=inputs.n_types, absolute_damping=inputs.absolute_damping, kn=matrix("kn_n_per_m"),
                  kt=matrix("kt_n_per_m"), gamman=matrix("gamman"), gammat=matrix("gammat"))
    # before_loading sets the same values again for a run resumed from a restart (which reads the
    # baseline materials)
    return with_fragments(inputs, fragment(NAME, "before_settle", **values), fragment(NAME, "before_loading", **values))
