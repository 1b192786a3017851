"""Cohesion of the fine soil: an attractive force over the contact area of soil grains."""
from . import Parameter, fragment, pair_matrix, phase_of, with_fragments

NAME = "cohesion"
SUMMARY = """
The fine fraction of a soil-rock mixture is a silt near its optimum moisture:
capillary bridges and clay bonds hold its grains together. The simplified JKR
model (sjkr) adds an attractive normal force k_c * A between touching grains,
with A the contact area and k_c the cohesion energy density (J/m^3). Here it acts
between soil grains only (stone-stone, stone-soil and wall contacts stay dry), so
it stiffens and strengthens the matrix that fills the stone skeleton. With the
study's soft contacts values below about 1e5 J/m^3 are invisible. The
cohesion acts from the start of loading (the specimen is prepared dry), so
runs with and without it load the same packing.
"""
PARAMETERS = (
    Parameter("energy_density_j_m3", 3e5, 0.0, 1e8, "J/m^3", "cohesion energy density of soil-soil contacts", log=True,
              neutral=0.0),
)


def apply(inputs, params):
    k_c = params["energy_density_j_m3"]

    def value(i, j):
        return k_c if phase_of(inputs, i) == phase_of(inputs, j) == "soil" else 0.0

    return with_fragments(
        inputs,
        fragment(NAME, "pair_model"),
        fragment(NAME, "materials", n_types=inputs.n_types, values=pair_matrix(inputs, lambda i, j: 0.0)),
        fragment(NAME, "before_loading", n_types=inputs.n_types, values=pair_matrix(inputs, value)),
    )
