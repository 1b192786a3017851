"""Contact plasticity: grain contacts that unload stiffer than they load and keep a permanent overlap."""
import math
from dataclasses import replace

from ..timestep import sphere_mass
from . import Parameter, fragment, pair_matrix, with_fragments

NAME = "contact_plasticity"
SUMMARY = """
Real grain contacts crush their asperities: the first loading is soft and
irrecoverable, unloading and reloading follow a stiffer branch, so every load
cycle leaves a permanent indentation and dissipates energy even without
sliding. LIGGGHTS' hooke/hysteresis model (Walton-Braun, Luding) loads with
k1, unloads along k2 = k1 + (k2max - k1) * delta_max / delta_lim, reaching
k2max = stiffness_ratio * k1 at the overlap delta_lim = k2max / (k2max - k1) *
plasticity_depth * 2 r_eff. A small plasticity_depth makes contacts plastic at
small overlaps: the resilient strain falls (stiffer unloading), the plastic
strain of the first cycles grows. Only grain-grain contacts change; walls stay
elastic. k1 matches the baseline hooke/stiffness kn of each type's mean grain
(hooke/hysteresis derives k1 from a Young's modulus, and sets kt = k1).
The model is in place from the start (LIGGGHTS cannot switch contact models
on a packing), but the specimen is prepared nearly elastic (plasticity depth
0.5) and the chosen depth acts from the start of loading.
"""
PARAMETERS = (
    Parameter("plasticity_depth", 0.05, 0.002, 0.5, "-",
              "phiF: overlap, per effective diameter, at which unloading reaches stiffness_ratio * k1", log=True),
    Parameter("stiffness_ratio", 2.0, 1.05, 5.0, "-", "k2max / k1: the stiffest unloading branch"),
)
POISSON = 0.3
#: hooke/hysteresis scales k1 with (m v^2)^0.2; any value works once the moduli are matched to it.
CHARACTERISTIC_VELOCITY_M_S = 1.0
MIN_RESTITUTION = 0.0501
#: phiF while the specimen is prepared: k2 stays within about 1 % of k1 at the prepared overlaps
PREP_DEPTH = 0.5


def _mean_grain(pc) -> tuple[float, float]:
    """Number-mean radius (m) of a class and the mass (kg) of a sphere of that radius."""
    radius = sum(f * r for f, r in zip(pc.number_fraction_list(), pc.radii_m))
    return radius, sphere_mass(radius, pc.density_kg_m3)


def hooke_kn(e_star_pa: float, r_eff_m: float, m_eff_kg: float, velocity_m_s: float) -> float:
    """LIGGGHTS' Hooke stiffness k1 (N/m) for an effective modulus, radius and mass."""
    root = math.sqrt(r_eff_m)
    return 16.0 / 15.0 * root * e_star_pa * (15.0 * m_eff_kg * velocity_m_s ** 2 / (16.0 * root * e_star_pa)) ** 0.2


def matched_moduli(inputs, velocity_m_s: float = CHARACTERISTIC_VELOCITY_M_S) -> dict[int, float]:
    """Young's modulus (Pa) per grain atom type whose like-pair Hooke k1 equals the baseline kn.

    For two equal grains r_eff = r/2, m_eff = m/2 and E* = E / (2 (1 - nu^2));
    k1 = c E*^0.8 is inverted for E*.
    """
    moduli = {}
    for pc in inputs.particle_classes:
        radius, mass = _mean_grain(pc)
        for t in pc.atom_types:
            kn = inputs.contact_pair(t, t).kn_n_per_m
            c = hooke_kn(1.0, radius / 2, mass / 2, velocity_m_s)
            moduli[t] = 2.0 * (1.0 - POISSON ** 2) * (kn / c) ** 1.25
    return moduli


def restitution(inputs, i: int, j: int, grains: dict[int, tuple[float, float]]) -> float:
    """Restitution coefficient with the baseline damping ratio of pair (i, j)."""
    if i not in grains or j not in grains:
        return 0.5                                   # wall pairs: the walls keep hooke/stiffness
    pair = inputs.contact_pair(i, j)
    (ri, mi), (rj, mj) = grains[i], grains[j]
    m_eff = mi * mj / (mi + mj)
    ratio = min(0.99, pair.gamman * math.sqrt(m_eff / pair.kn_n_per_m) / 2.0)
    # LIGGGHTS refuses e <= 0.05, i.e. damping above 0.69 of critical
    return max(MIN_RESTITUTION, math.exp(-math.pi * ratio / math.sqrt(1.0 - ratio ** 2)))


def apply(inputs, params):
    if inputs.absolute_damping:
        raise ValueError("contact_plasticity needs relative damping (hooke/hysteresis has no absolute_damping)")
    moduli = matched_moduli(inputs)
    grains = {t: _mean_grain(pc) for pc in inputs.particle_classes for t in pc.atom_types}
    n = inputs.n_types
    youngs = [moduli.get(t, max(moduli.values())) for t in range(1, n + 1)]
    ratio, depth = params["stiffness_ratio"], params["plasticity_depth"]
    changed = replace(inputs, pair_normal_model="hooke/hysteresis",
                      # unloading runs at up to stiffness_ratio * k1: shorten the step to match
                      timestep_safety=inputs.timestep_safety / math.sqrt(ratio))
    common = dict(n_types=n, youngs=youngs, poisson=[POISSON] * n,
                  restitution=pair_matrix(inputs, lambda i, j: restitution(inputs, i, j, grains)),
                  velocity=CHARACTERISTIC_VELOCITY_M_S, ratio=[ratio] * n * n, adhesion=[0.0] * n * n)
    return with_fragments(
        changed,
        fragment(NAME, "materials", **common, depth=[PREP_DEPTH] * n * n),
        fragment(NAME, "before_loading", **common, depth=[depth] * n * n),
    )
