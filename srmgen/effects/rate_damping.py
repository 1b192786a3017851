"""Rate-dependent damping: stronger viscous dissipation at the contacts."""
from dataclasses import replace

from ..deckplan import timestep_choice
from . import Parameter, fragment, pair_matrix, phases, with_fragments

NAME = "rate_damping"
SUMMARY = """
Viscous contact damping dissipates energy in proportion to the relative
velocity, so its effect grows with the loading rate: at higher frequency the
grains have less time to rearrange and the accumulated strain falls, which is
what the study's 1, 5 and 10 Hz tests show. The effect scales the normal and
tangential damping coefficients of every grain-grain contact (a damping ratio
of 0.3 of critical by default) by a factor from the start of loading. Wall
contacts keep theirs: a stiff dashpot on a moving servo wall pulls grains
along as it retreats and the lateral servo loses sigma3. The specimen is
prepared with the baseline damping, so runs with and without the effect load
the same packing.
"""
PARAMETERS = (
    Parameter("factor", 2.0, 0.05, 3.3, "-", "multiplier on gamma_n and gamma_t (3.3 x 0.3 is critical)", log=True,
              neutral=1.0),
)


def apply(inputs, params):
    def factor(i, j):
        return params["factor"] if "wall" not in phases(inputs, i, j) else 1.0

    loading = replace(inputs, contact={(i, j): replace(law, gamman=law.gamman * factor(i, j),
                                                       gammat=law.gammat * factor(i, j))
                                       for (i, j), law in inputs.contact.items()})
    # stronger dashpots shorten the critical step: keep the baseline's margin during loading
    safety = inputs.timestep_safety * timestep_choice(loading).dt_crit_s / timestep_choice(inputs).dt_crit_s
    inputs = replace(inputs, timestep_safety=min(inputs.timestep_safety, safety))
    return with_fragments(inputs, fragment(
        NAME, "before_loading", n_types=inputs.n_types, absolute_damping=inputs.absolute_damping,
        gamman=pair_matrix(loading, lambda i, j: loading.contact_pair(i, j).gamman),
        gammat=pair_matrix(loading, lambda i, j: loading.contact_pair(i, j).gammat)))
