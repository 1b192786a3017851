"""A made-up but valid two-class sphere deck, for tests and benchmarks without a case spec."""
from __future__ import annotations

import math

from .deckinputs import ContactPair, DeckInputs, ParticleClass
from .deckplan import count_for_porosity
from .timestep import sphere_mass


def example_inputs(scale: str = "smoke") -> DeckInputs:
    """A valid two-class sphere deck (soil type 1, stone type 2, wall type 3).

    Made-up but sensible values; the spec resolver replaces this for real
    cases.  Stiffness ``kn = A E*/L`` (A = pi r^2 with r the smaller radius,
    L = R1 + R2, or R1 against a wall) with E* = 6/10/20/6/10 MPa as in the
    study's Table 8, evaluated at each class's mean radius; ``kt = kn/k*``.
    Damping ``gamman = 2 zeta sqrt(kn/m_eff)`` (1/s, LIGGGHTS multiplies by
    m_eff) with zeta = 0.3, ``gammat = gamman / 2``.
    ``scale``: ``"smoke"`` (427 particles in a 30 x 60 mm cell, 2 cycles at
    20 Hz) or ``"bench"`` (11,500 particles in a 90 x 180 mm cell, 1 cycle
    at 40 Hz).
    """
    rho = 2650.0
    if scale == "smoke":
        d, h = 0.030, 0.060
        soil_r, soil_nf = (0.002, 0.0025), (0.5, 0.5)
        stone_r = (0.003,)
        cycles, freq, porosity = 2, 20.0, 0.40
    elif scale == "bench":
        d, h = 0.090, 0.180
        soil_r, soil_nf = (0.002, 0.0025), (0.5, 0.5)
        stone_r = (0.003,)
        cycles, freq, porosity = 1, 40.0, 0.40
    else:
        raise ValueError(f"unknown scale {scale!r}")
    stone_share = 0.30                          # rock content by volume (= by mass: one density)
    v_soil = sum(f * 4 / 3 * math.pi * r ** 3 for f, r in zip(soil_nf, soil_r))
    v_stone = 4 / 3 * math.pi * stone_r[0] ** 3
    n_soil = count_for_porosity(d, h, porosity, 1 - stone_share, v_soil)
    n_stone = count_for_porosity(d, h, porosity, stone_share, v_stone)
    soil = ParticleClass("soil", "sphere", 1, soil_r, rho, "soil", n_soil, number_fractions=soil_nf)
    stone = ParticleClass("stone", "sphere", 2, stone_r, rho, "stone", n_stone, number_fractions=(1.0,))
    r_mean = {1: sum(f * r for f, r in zip(soil_nf, soil_r)), 2: stone_r[0]}
    table8 = {  # (E* MPa, k* = kn/ks, friction)
        (1, 1): (6.0, 0.65, 0.65), (1, 2): (10.0, 3.0, 0.55), (2, 2): (20.0, 3.5, 0.4),
        (1, 3): (6.0, 0.5, 0.45), (2, 3): (10.0, 3.0, 0.3), (3, 3): (6.0, 1.0, 0.0),
    }
    zeta = 0.3
    contact = {}
    for (i, j), (e_mpa, kstar, mu) in table8.items():
        if j == 3 and i == 3:
            ri = rj = r_mean[1]
            kn = math.pi * ri ** 2 * e_mpa * 1e6 / ri     # unused (no wall-wall contacts)
            m_eff = sphere_mass(ri, rho)
        elif j == 3:
            ri = r_mean[i]
            kn = math.pi * ri ** 2 * e_mpa * 1e6 / ri
            m_eff = sphere_mass(ri, rho)
        else:
            ri, rj = r_mean[i], r_mean[j]
            kn = math.pi * min(ri, rj) ** 2 * e_mpa * 1e6 / (ri + rj)
            mi, mj = sphere_mass(ri, rho), sphere_mass(rj, rho)
            m_eff = mi * mj / (mi + mj)
        gam = 2 * zeta * math.sqrt(kn / m_eff)
        contact[(i, j)] = ContactPair(kn, kn / kstar, gam, 0.5 * gam, mu)
    return DeckInputs(
        name=f"example-{scale}", diameter_m=d, height_m=h, particle_classes=(stone, soil),
        wall_atom_type=3, contact=contact, target_porosity=porosity,
        sigma3_pa=200e3, sigma1_min_pa=200e3, sigma1_max_pa=320e3,
        frequency_hz=freq, cycles=cycles, seed=1234, dump_cycles=(cycles,) if scale == "smoke" else (),
    )
