"""Rate-dependent damping: stronger viscous dissipation at the contacts."""
from dataclasses import replace

from ..deck import timestep_choice
from . import Parameter, fragment, pair_matrix, with_fragments

NAME = "rate_damping"
SUMMARY = """
Viscous contact damping dissipates energy in proportion to the relative
velocity, so its effect grows with the loading rate: at higher frequency the
grains have less time to rearrange and the accumulated strain falls, which is
what the study's 1, 5 and 10 Hz tests show. The effect scales the normal and
tangential damping coefficients of every contact (a damping ratio of 0.3 of
critical by default) by a factor from the start of loading: the specimen is
prepared with the baseline damping, so runs with and without the effect load
the same packing.
"""
PARAMETERS = (
    Parameter("factor", 2.0, 0.05, 3.3, "-", "multiplier on gamma_n and gamma_t (3.3 x 0.3 is critical)", log=True),
)


def apply(inputs, params):
    k = params["factor"]
    loading = replace(inputs, contact={pair: replace(law, gamman=law.gamman * k, gammat=law.gammat * k)
                                       for pair, law in inputs.contact.items()})
    # stronger dashpots shorten the critical step: keep the baseline's margin during loading
    safety = inputs.timestep_safety * timestep_choice(loading).dt_crit_s / timestep_choice(inputs).dt_crit_s
    inputs = replace(inputs, timestep_safety=min(inputs.timestep_safety, safety))
    return with_fragments(inputs, fragment(
        NAME, "before_loading", n_types=inputs.n_types, absolute_damping=inputs.absolute_damping,
        gamman=pair_matrix(inputs, lambda i, j: k * inputs.contact_pair(i, j).gamman),
        gammat=pair_matrix(inputs, lambda i, j: k * inputs.contact_pair(i, j).gammat)))
