"""Lumpy soil: small clumps of two to four overlapping spheres for soil grains of 2.5-5 mm."""
from __future__ import annotations

import numpy as np

from .spherefill import Clump, union_mass_properties


def lumpy_soil_clumps(seed: int = 7) -> list[Clump]:
    """Clumps of 2, 3 and 4 overlapping spheres for lumpy soil (2.5-5 mm).

    Spheres of slightly different radii whose centres sit 0.6-0.8 radii
    apart (a dumbbell, a triangle, a tetrahedron), scaled so each clump has
    equivalent diameter 1 m (scaled at use).

    Returns
    -------
    list of Clump
        Three clumps, with 2, 3 and 4 spheres.
    """
    rng = np.random.default_rng(seed)
    layouts = [
        np.array([[-0.5, 0.0, 0.0], [0.5, 0.0, 0.0]]),
        np.array([[1.0, 0.0, 0.0], [-0.5, 0.866, 0.0], [-0.5, -0.866, 0.0]]) / np.sqrt(3.0),
        np.array([[1.0, 1.0, 1.0], [1.0, -1.0, -1.0], [-1.0, 1.0, -1.0], [-1.0, -1.0, 1.0]]) / np.sqrt(8.0),
    ]
    clumps = []
    for unit in layouts:
        radii = rng.uniform(0.85, 1.0, len(unit))
        centres = unit * rng.uniform(0.6, 0.8) * 2.0 * radii.mean()
        props = union_mass_properties(centres, radii, radii.min() / 40.0)
        centres = centres - props.centre_m
        factor = (np.pi / 6.0 / props.volume_m3) ** (1.0 / 3.0)
        clumps.append(Clump(centres * factor, radii * factor, overlapping=True))
    return clumps
