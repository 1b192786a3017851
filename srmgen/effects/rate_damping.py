"""Rate-dependent damping: stronger viscous dissipation at the contacts."""
from dataclasses import replace

from . import Parameter

NAME = "rate_damping"
SUMMARY = """
Viscous contact damping dissipates energy in proportion to the relative
velocity, so its effect grows with the loading rate: at higher frequency the
grains have less time to rearrange and the accumulated strain falls, which is
what the study's 1, 5 and 10 Hz tests show. The effect scales the normal and
tangential damping coefficients of every contact (a damping ratio of 0.3 of
critical by default) by a factor; it changes no deck syntax, only the numbers.
"""
PARAMETERS = (
    Parameter("factor", 2.0, 0.05, 3.3, "-", "multiplier on gamma_n and gamma_t (3.3 x 0.3 is critical)"),
)


def apply(inputs, params):
    k = params["factor"]
    contact = {pair: replace(law, gamman=law.gamman * k, gammat=law.gammat * k) for pair, law in inputs.contact.items()}
    return replace(inputs, contact=contact)
