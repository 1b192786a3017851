"""A checked case spec to the numbers a deck needs (the resolved model).

This is where the study's closed-form parts meet: the specimen design
gives particle classes, Table 8 gives a contact law per pair of atom
types, the loading gives the stress band, and the time step follows from
the stiffest contact and the lightest particle.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

from . import contact, deckplan, densityscale, effects, periodic, specimen, timestep
from .deckinputs import ContactPair, DeckInputs, ParticleClass
from .particlekinds import PARTICLE_KINDS
from .errors import InputError, plain
from .spec import CaseSpec

DAMPING_RATIO = 0.3


@dataclass(frozen=True)
class ResolvedCase:
    spec: CaseSpec
    design: specimen.SpecimenDesign
    inputs: DeckInputs
    timestep: timestep.TimestepChoice
    inertia: densityscale.Inertia | None = None    # a cyclic case's natural frequency against its loading


def atom_types(design: specimen.SpecimenDesign, density_kg_m3: float) -> list[contact.AtomType]:
    """One atom type per particle class (1..n), then the wall (n + 1)."""
    types = [contact.AtomType(i + 1, c.phase, c.diameter_mm / 2e3, density_kg_m3) for i, c in enumerate(design.classes)]
    return types + [contact.AtomType(len(types) + 1, "wall")]


def particle_classes(design: specimen.SpecimenDesign, density_kg_m3: float) -> tuple[ParticleClass, ...]:
    return tuple(
        ParticleClass(name=f"{c.phase}{i + 1}", kind="sphere", atom_type=i + 1,
                           radii_m=(c.diameter_mm / 2e3,), density_kg_m3=density_kg_m3, phase=c.phase,
                           count=c.count, number_fractions=(1.0,), shape=c.kind)
        for i, c in enumerate(design.classes)
    )


def contact_pairs(types: list[contact.AtomType],
                  table: dict[tuple[str, str], contact.PairProperties] = contact.TABLE8
                  ) -> dict[tuple[int, int], ContactPair]:
    laws = contact.contact_table(types, damping_ratio=DAMPING_RATIO, table=table)
    pairs = {key: ContactPair(law.kn_n_per_m, law.kt_n_per_m, law.gamman_per_s, law.gammat_per_s,
                                   law.friction) for key, law in laws.items()}
    wall = types[-1].atom_type
    # LIGGGHTS wants the full matrix; walls never touch walls, so the entry is inert.
    pairs[(wall, wall)] = ContactPair(0.0, 0.0, 0.0, 0.0, 0.0)
    return pairs


def resolve(spec: CaseSpec) -> ResolvedCase:
    """Everything the deck needs, from a checked spec."""
    design = specimen.design(spec)
    load = spec.loading
    scale = spec.resolution.density_scale or 1.0
    # the scaled density everywhere the deck uses mass, so the dashpots keep their damping ratio;
    # gravity divided by the scale keeps the weight
    types = atom_types(design, scale * spec.density_kg_m3)
    table = contact.with_rows(spec.contact)
    inputs = DeckInputs(
        name=spec.name, diameter_m=spec.diameter_mm / 1e3, height_m=spec.height_mm / 1e3,
        particle_classes=particle_classes(design, scale * spec.density_kg_m3), wall_atom_type=types[-1].atom_type,
        contact=contact_pairs(types, table), target_porosity=spec.n0,
        sigma3_pa=load.sigma3_kpa * 1e3, sigma1_min_pa=load.sigma1_min_kpa * 1e3,
        sigma1_max_pa=load.sigma1_max_kpa * 1e3, frequency_hz=load.frequency_hz, cycles=spec.cycles,
        timestep_s=spec.resolution.timestep_s, seed=spec.seed, dump_cycles=spec.dump_cycles,
        snapshot_cycles=spec.snapshot_cycles(),
        axial_strain_rate_per_s=load.strain_rate_per_s if load.monotonic else None,
        gravity_m_s2=DeckInputs.gravity_m_s2 / scale,
    )
    # Effects act before the packing is built: LIGGGHTS cannot switch to a
    # contact model with other history on a restart.
    inputs = effects.apply_all(inputs, spec.effects, spec.effect_parameters)
    if spec.cell == "periodic":      # after the effects: they may turn stones into clumps
        inputs = periodic.configure(inputs)
    if spec.resolution.prep_stiffness_scale is not None:
        inputs = prepared_softer(inputs, spec.resolution.prep_stiffness_scale, softest_e_mpa(spec, design))
    if spec.resolution.timestep_margin is not None:     # the case's margin over the cell's default
        inputs = replace(inputs, timestep_safety=1.0 / spec.resolution.timestep_margin)
    check_deck_limits(spec, inputs)
    inertia = None
    if not load.monotonic:    # a monotonic deck's inertia is held by its inertial-number check
        inertia = densityscale.inertia(scale, {c.phase for c in design.classes}, spec.density_kg_m3, spec.n0,
                                       spec.height_mm / 1e3, load.frequency_hz, table)
        densityscale.check(inertia)
    if load.monotonic:
        check_quasi_static(inputs)
    return ResolvedCase(spec=spec, design=design, inputs=inputs, timestep=deckplan.plan(inputs).timestep,
                        inertia=inertia)


#: The smallest stiffness level :func:`stiffness_level` a preparation at softer contacts may run at. The
#: switch to the loading's contacts shrinks every overlap by ``1 - scale``; the packing must not
#: rearrange on the way. Measured on one packing switched to two loading stiffnesses (docs/ballast.md,
#: "Prepared soft, loaded stiff"): at the level 785 (ballast at 10 kPa, softest row 10 MPa) the axial
#: stiffness rose 4.07 times for 4 times stiffer contacts; at 589 (the smoke specimen at 4 kPa) 1.90
#: times for 2, the porosity 0.002-0.003 up at the switch; at 118 (20 kPa) 1.63 times, 0.009-0.014 up;
#: at 12 (200 kPa) the specimen had not come to rest by the stiffness probe.
PREP_STIFFNESS_LEVEL_MIN = 500.0


def softest_e_mpa(spec: CaseSpec, design: specimen.SpecimenDesign) -> float:
    """The smallest effective modulus (MPa) of the contact rows between the case's phases and the walls."""
    phases = {c.phase for c in design.classes} | {"wall"}
    return min(props.e_mpa for key, props in contact.with_rows(spec.contact).items() if set(key) <= phases)


def stiffness_level(e_mpa: float, sigma_pa: float) -> float:
    """``kappa = kn / (sigma d)`` of two equal spheres with the linear law of :mod:`srmgen.contact`:
    ``pi E* / (4 sigma)``, the inverse of their overlap per diameter at the stress ``sigma`` (Pa)
    up to the packing's coordination; large in the rigid-grain limit."""
    return math.pi * e_mpa * 1e6 / (4.0 * sigma_pa)


def prepared_softer(inputs: DeckInputs, scale: float, e_min_mpa: float) -> DeckInputs:
    """``inputs`` prepared at ``scale`` times their contact stiffness (:class:`srmgen.deckplan.Stiffening`).

    Parameters
    ----------
    inputs : DeckInputs
        The resolved case, at the loading's contacts.
    scale : float
        The preparation's stiffness over the loading's, (0, 1].
    e_min_mpa : float
        The smallest effective modulus of the contact rows the case uses, MPa.

    Raises
    ------
    InputError
        ``resolution.prep_stiffness_scale`` below 1 in the periodic cell (its box servo's gain is the
        contacts'), with an effect that sets its own normal model (its stiffness is not a kn table),
        or whose softest contacts at sigma3 fall below :data:`PREP_STIFFNESS_LEVEL_MIN`.
    """
    if scale == 1.0:
        return inputs
    field = "resolution.prep_stiffness_scale"
    if inputs.cell != "cylinder" or inputs.pair_normal_model != "hooke/stiffness":
        why = (f"the {inputs.cell} cell" if inputs.cell != "cylinder"
               else f"the normal model {inputs.pair_normal_model} of an effect")
        raise InputError(field, f"{plain(scale)} cannot be used with {why}",
                         "1 unless cell = \"cylinder\" with Hooke contacts")
    level = stiffness_level(scale * e_min_mpa, inputs.sigma3_pa)
    if level < PREP_STIFFNESS_LEVEL_MIN:
        lowest = PREP_STIFFNESS_LEVEL_MIN / stiffness_level(e_min_mpa, inputs.sigma3_pa)
        allowed = f"[{_rounded(lowest, math.ceil)}, 1] for this case" if lowest < 1 else "1 for this case"
        raise InputError(field, f"{plain(scale)} prepares the softest contacts ({plain(e_min_mpa)} MPa) at the "
                         f"stiffness level pi E / (4 sigma3) = {level:.3g}, below {plain(PREP_STIFFNESS_LEVEL_MIN)}: "
                         "the switch to the loading's contacts would move the packing", allowed)
    return replace(inputs, prep_stiffness_scale=scale)


def check_deck_limits(spec: CaseSpec, inputs: DeckInputs) -> None:
    """Refuse a case whose values lie in their documented ranges but give no deck LIGGGHTS can run.

    The time step (given, or the criterion's over ``resolution.timestep_margin``) must lie in
    :func:`srmgen.deckplan.timestep_range_s` (stable,
    walls slower than the neighbour skin allows, every ``run`` within
    LIGGGHTS' step limit); a frequency so low that one cycle needs more
    steps than a ``run`` takes (``frequency_hz = 1e-300`` asked for
    ``run 6.69e310``) is named as the frequency.

    Raises
    ------
    InputError
        ``resolution.timestep_s``, ``resolution.timestep_margin`` or
        ``loading.frequency_hz``, with the range this case allows.
    """
    shortest, longest, why = deckplan.timestep_range_s(inputs)
    given = spec.resolution.timestep_s
    allowed = f"[{_rounded(shortest, math.ceil)}, {_rounded(longest, math.floor)}) s for this case"
    if given is not None and given >= longest:
        raise InputError("resolution.timestep_s", f"{plain(given)} s is too long: {why} is "
                         f"{_rounded(longest, math.floor)} s", allowed)
    if given is not None and given < shortest:
        raise InputError("resolution.timestep_s", f"{plain(given)} s is too short: a run would need more than "
                         f"{deckplan.MAX_RUN_STEPS} steps, LIGGGHTS' limit", allowed)
    choice = deckplan.timestep_choice(inputs)
    dt = choice.dt_s
    margin = spec.resolution.timestep_margin
    # margin 1 is the criterion's own limit (what the periodic cell runs at); only the skin can be shorter
    if margin is not None and longest < choice.dt_crit_s and dt >= longest:
        raise InputError("resolution.timestep_margin", f"{plain(margin)} gives {_rounded(dt, math.floor)} s, "
                         f"too long: {why} is {_rounded(longest, math.floor)} s",
                         f"[{_rounded(choice.dt_crit_s / longest, math.ceil)}, 100] for this case")
    if inputs.prep_stiffness_scale != 1.0 and not _prep_runs(inputs, inputs.prep_stiffness_scale):
        lowest = _lowest_prep_scale(inputs)
        raise InputError("resolution.prep_stiffness_scale",
                         f"{plain(inputs.prep_stiffness_scale)} gives the preparation a time step at which a wall "
                         f"moves more than half the neighbour skin in one step (LIGGGHTS' check)",
                         f"[{_rounded(lowest, math.ceil)}, 1] for this case")
    lowest_hz = 1.0 / (dt * (deckplan.MAX_RUN_STEPS - 4))
    if inputs.frequency_hz < lowest_hz:
        raise InputError("loading.frequency_hz", f"{plain(spec.loading.frequency_hz)} Hz needs more than "
                         f"{deckplan.MAX_RUN_STEPS} steps per cycle (LIGGGHTS' limit for one run) at the time step "
                         f"{_rounded(dt, math.floor)} s", f">= {_rounded(lowest_hz, math.ceil)} Hz for this case")


def _prep_runs(inputs: DeckInputs, scale: float) -> bool:
    """Whether the preparation at ``scale`` times the contact stiffness keeps every wall within
    LIGGGHTS' skin check at its time step (softer: a longer step and faster servos)."""
    prep = deckplan.preparation_inputs(replace(inputs, prep_stiffness_scale=scale))
    return deckplan.timestep_choice(prep).dt_s < deckplan.timestep_range_s(prep)[1]


def _lowest_prep_scale(inputs: DeckInputs) -> float:
    """The smallest stiffness scale whose preparation passes :func:`_prep_runs` (bisection on log scale)."""
    lo, hi = 1e-6, 1.0
    for _ in range(40):
        mid = math.sqrt(lo * hi)
        lo, hi = (lo, mid) if _prep_runs(inputs, mid) else (mid, hi)
    return hi


#: Largest inertial number of a quasi-static compression (GDR MiDi 2004: below about 1e-3 the
#: stress ratio of a granular flow no longer depends on the rate).
INERTIAL_NUMBER_MAX = 1e-3


def mean_diameter_m(inputs: DeckInputs) -> float:
    """Solid-volume-weighted mean (bounding) diameter of the particles, m: the grains that carry the load."""
    weights, sizes = [], []
    for pc in inputs.particle_classes:
        kind = PARTICLE_KINDS[pc.kind]
        scale = kind.max_radius_m(pc) / max(pc.radii_m)      # clumps: the bounding sphere's share
        for f, r in zip(pc.mass_fraction_list(), pc.radii_m):
            weights.append(pc.count * kind.particle_volume_m3(pc) * f)
            sizes.append(2.0 * r * scale)
    return sum(w * d for w, d in zip(weights, sizes)) / sum(weights)


def inertial_number(inputs: DeckInputs) -> float:
    """``I = rate d sqrt(rho / sigma3)`` of a monotonic deck, with :func:`mean_diameter_m` and the
    densest class (sigma3 is the smallest mean stress of the compression: the worst case)."""
    rho = max(pc.density_kg_m3 for pc in inputs.particle_classes)
    return inputs.axial_strain_rate_per_s * mean_diameter_m(inputs) * math.sqrt(rho / inputs.sigma3_pa)


def check_quasi_static(inputs: DeckInputs) -> None:
    """Refuse a monotonic compression too fast to measure the packing's strength.

    Raises
    ------
    InputError
        ``loading.strain_rate_per_s`` when the inertial number (:func:`inertial_number`) is not
        below :data:`INERTIAL_NUMBER_MAX`, with the fastest rate this case allows.
    """
    i_number = inertial_number(inputs)
    if i_number >= INERTIAL_NUMBER_MAX:
        fastest = inputs.axial_strain_rate_per_s * INERTIAL_NUMBER_MAX / i_number
        raise InputError("loading.strain_rate_per_s",
                         f"{plain(inputs.axial_strain_rate_per_s)} 1/s is not quasi-static: inertial number "
                         f"{i_number:.3g} (mean particle {1e3 * mean_diameter_m(inputs):.3g} mm, sigma3 "
                         f"{plain(inputs.sigma3_pa / 1e3)} kPa) is not below {plain(INERTIAL_NUMBER_MAX)}",
                         f"(0, {_rounded(fastest, math.floor)}) 1/s for this case")


def _rounded(value: float, direction) -> str:
    """``value`` to 3 significant digits, rounded toward the inside of a range (``math.floor``/``math.ceil``)."""
    if not value:
        return "0"
    exponent = math.floor(math.log10(abs(value))) - 2
    # via the decimal string, so 7.47e-06 does not come out as 7.4700000000000005e-06
    return plain(float(f"{direction(value / 10.0**exponent)}e{exponent}"))
