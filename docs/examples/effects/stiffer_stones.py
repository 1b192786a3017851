"""An effect defined outside srmgen: stone-stone contacts stiffer by a factor.

Put this file in a folder on SRMGEN_EFFECT_PATH and name it in a case:
    effects = ["stiffer_stones"]
    [effect_parameters.stiffer_stones]
    factor = 2.0
"""
from dataclasses import replace

from srmgen.effects import Parameter, phase_of

NAME = "stiffer_stones"
SUMMARY = """
Crushed granite is stiffer than the calibrated Table 8 value suggests when the
stones touch face to face. This scales kn and kt of stone-stone contacts.
"""
PARAMETERS = (Parameter("factor", 2.0, 0.1, 10.0, "-", "multiplier on stone-stone kn and kt"),)


def apply(inputs, params):
    k = params["factor"]
    contact = {}
    for (i, j), law in inputs.contact.items():
        both_stone = phase_of(inputs, i) == phase_of(inputs, j) == "stone"
        contact[(i, j)] = replace(law, kn_n_per_m=law.kn_n_per_m * k, kt_n_per_m=law.kt_n_per_m * k) if both_stone else law
    return replace(inputs, contact=contact)
