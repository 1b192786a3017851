"""Rolling resistance: a resisting torque against the relative rolling of two grains."""
from dataclasses import replace

from . import Parameter, fragment, pair_matrix, with_fragments

NAME = "rolling_resistance"
SUMMARY = """
Spheres roll far more easily than angular grains, so a sphere packing is weaker
and creeps more under cyclic load than the soil it stands for. The elastic-
plastic spring-dashpot model (EPSD2, Iwashita and Oda) puts a rotational spring
of stiffness k_r = kt reff^2 at every contact whose torque is capped at
mu_r * r * Fn; above the cap the contact rolls plastically. It stands in for the
interlocking of real particle shapes: it raises the peak stress ratio and cuts
the accumulated plastic strain, strongly (shakedown after the first cycle at
mu_r = 0.2 on a 600-sphere cell). The torque acts from the start of loading:
the specimen is prepared without it (mu_r = 0), so runs with and without the
effect load the same packing.
"""
PARAMETERS = (
    Parameter("coefficient", 0.1, 0.0, 1.0, "-", "rolling friction coefficient mu_r of every pair", neutral=0.0),
)


#: EPSD2's spring k_r = kt reff^2 with reff = r/2 between equal spheres (rolling_model_epsd2.h of
#: LIGGGHTS-PUBLIC 3.8.0): a quarter more rotational stiffness, a shorter stable step.
ROLLING_LEVER = 0.5


def apply(inputs, params):
    mu_r = params["coefficient"]
    return with_fragments(
        replace(inputs, rolling_lever=ROLLING_LEVER) if mu_r > 0 else inputs,
        fragment(NAME, "pair_model"),
        fragment(NAME, "materials", n_types=inputs.n_types, values=pair_matrix(inputs, lambda i, j: 0.0)),
        fragment(NAME, "before_loading", n_types=inputs.n_types, values=pair_matrix(inputs, lambda i, j: mu_r)),
    )
