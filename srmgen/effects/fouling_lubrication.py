"""Fouling lubrication: fines and water films at the grain contacts lower their friction."""
from . import Parameter, fragment, pair_matrix, phases, with_fragments

NAME = "fouling_lubrication"
SUMMARY = """
Clay and silt that foul a coarse skeleton, and the water they hold, coat the
grain contacts: a wet clay film shears at a far lower stress than the dry
mineral contact, so the sliding friction of fouled contacts drops (for
clay-fouled ballast the apparent friction angle falls with the fouling level).
Lower friction lets the grains slip at a smaller stress ratio: the specimen
becomes softer and accumulates more plastic and volumetric strain per cycle.
The effect takes a fraction of the Coulomb friction coefficient of every
grain-grain contact away from the start of loading; wall contacts keep theirs
(the cell's platens and membrane are not fouled). The specimen is prepared with
the dry friction, so runs with and without the effect load the same packing.
"""
PARAMETERS = (
    Parameter("friction_loss", 0.2, 0.0, 0.7, "-", "fraction of the dry friction coefficient that fouled grain-grain "
              "contacts lose", neutral=0.0),
)


def apply(inputs, params):
    def friction(i, j):
        law = inputs.contact_pair(i, j)
        grains = "wall" not in phases(inputs, i, j)
        return law.friction * (1.0 - params["friction_loss"]) if grains else law.friction

    return with_fragments(inputs, fragment(NAME, "before_loading", n_types=inputs.n_types,
                                           values=pair_matrix(inputs, friction)))
