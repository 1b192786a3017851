"""Moisture softening of the fine soil: softer contacts wherever a soil grain touches."""
from dataclasses import replace

from . import Parameter, phase_of

NAME = "soil_softening"
SUMMARY = """
The stiffness of a silty or clayey fine fraction falls steeply with its water
content: wetter soil has weaker bonds and capillary suction, and its
resilient modulus can drop by half between the dry and the wet side of the
optimum. The study's Table 8 stiffnesses are calibrated at one moisture. The
effect lowers kn and kt of every contact in which a soil grain takes part
(soil-soil, soil-stone, soil-wall) by a lost fraction, and its damping
coefficients with the square root of that so the damping ratio stays the
same. The specimen is softer throughout, from its preparation on: the
resilient axial strain of each cycle grows roughly as 1 / (1 - loss), and the
plastic strain follows. Stone-stone contacts keep their stiffness.
"""
PARAMETERS = (
    Parameter("stiffness_loss", 0.3, 0.0, 0.8, "-", "fraction of kn and kt that contacts with a soil grain lose"),
)


def apply(inputs, params):
    keep = 1.0 - params["stiffness_loss"]

    def softened(law):
        return replace(law, kn_n_per_m=law.kn_n_per_m * keep, kt_n_per_m=law.kt_n_per_m * keep,
                       gamman=law.gamman * keep ** 0.5, gammat=law.gammat * keep ** 0.5)

    return replace(inputs, contact={(i, j): softened(law) if "soil" in (phase_of(inputs, i), phase_of(inputs, j))
                                    else law for (i, j), law in inputs.contact.items()})
