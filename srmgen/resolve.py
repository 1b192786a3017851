"""A checked case spec to the numbers a deck needs (the resolved model).

This is where the study's closed-form parts meet: the specimen design
gives particle classes, Table 8 gives a contact law per pair of atom
types, the loading gives the stress band, and the time step follows from
the stiffest contact and the lightest particle.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from . import contact, deck, effects, periodic, specimen, timestep
from .errors import InputError, plain
from .spec import CaseSpec

DAMPING_RATIO = 0.3


@dataclass(frozen=True)
class ResolvedCase:
    spec: CaseSpec
    design: specimen.SpecimenDesign
    inputs: deck.DeckInputs
    timestep: timestep.TimestepChoice


def atom_types(design: specimen.SpecimenDesign, density_kg_m3: float) -> list[contact.AtomType]:
    """One atom type per particle class (1..n), then the wall (n + 1)."""
    types = [contact.AtomType(i + 1, c.phase, c.diameter_mm / 2e3, density_kg_m3) for i, c in enumerate(design.classes)]
    return types + [contact.AtomType(len(types) + 1, "wall")]


def particle_classes(design: specimen.SpecimenDesign, density_kg_m3: float) -> tuple[deck.ParticleClass, ...]:
    return tuple(
        deck.ParticleClass(name=f"{c.phase}{i + 1}", kind="sphere", atom_type=i + 1,
                           radii_m=(c.diameter_mm / 2e3,), density_kg_m3=density_kg_m3, phase=c.phase,
                           count=c.count, number_fractions=(1.0,))
        for i, c in enumerate(design.classes)
    )


def contact_pairs(types: list[contact.AtomType]) -> dict[tuple[int, int], deck.ContactPair]:
    laws = contact.contact_table(types, damping_ratio=DAMPING_RATIO)
    pairs = {key: deck.ContactPair(law.kn_n_per_m, law.kt_n_per_m, law.gamman_per_s, law.gammat_per_s,
                                   law.friction) for key, law in laws.items()}
    wall = types[-1].atom_type
    # LIGGGHTS wants the full matrix; walls never touch walls, so the entry is inert.
    pairs[(wall, wall)] = deck.ContactPair(0.0, 0.0, 0.0, 0.0, 0.0)
    return pairs


def resolve(spec: CaseSpec) -> ResolvedCase:
    """Everything the deck needs, from a checked spec."""
    design = specimen.design(spec)
    types = atom_types(design, spec.density_kg_m3)
    load = spec.loading
    inputs = deck.DeckInputs(
        name=spec.name, diameter_m=spec.diameter_mm / 1e3, height_m=spec.height_mm / 1e3,
        particle_classes=particle_classes(design, spec.density_kg_m3), wall_atom_type=types[-1].atom_type,
        contact=contact_pairs(types), target_porosity=spec.n0,
        sigma3_pa=load.sigma3_kpa * 1e3, sigma1_min_pa=load.sigma1_min_kpa * 1e3,
        sigma1_max_pa=load.sigma1_max_kpa * 1e3, frequency_hz=load.frequency_hz, cycles=spec.cycles,
        timestep_s=spec.resolution.timestep_s, seed=spec.seed, dump_cycles=spec.dump_cycles,
        snapshot_cycles=spec.snapshot_cycles(),
    )
    # Effects act before the packing is built: LIGGGHTS cannot switch to a
    # contact model with other history on a restart.
    inputs = effects.apply_all(inputs, spec.effects, spec.effect_parameters)
    if spec.cell == "periodic":      # after the effects: they may turn stones into clumps
        inputs = periodic.configure(inputs)
    check_deck_limits(spec, inputs)
    return ResolvedCase(spec=spec, design=design, inputs=inputs, timestep=deck.plan(inputs).timestep)


def check_deck_limits(spec: CaseSpec, inputs: deck.DeckInputs) -> None:
    """Refuse a case whose values lie in their documented ranges but give no deck LIGGGHTS can run.

    The time step must lie in :func:`srmgen.deck.timestep_range_s` (stable,
    walls slower than the neighbour skin allows, every ``run`` within
    LIGGGHTS' step limit); a frequency so low that one cycle needs more
    steps than a ``run`` takes (``frequency_hz = 1e-300`` asked for
    ``run 6.69e310``) is named as the frequency.

    Raises
    ------
    InputError
        ``resolution.timestep_s`` or ``loading.frequency_hz``, with the
        range this case allows.
    """
    shortest, longest, why = deck.timestep_range_s(inputs)
    given = spec.resolution.timestep_s
    allowed = f"[{_rounded(shortest, math.ceil)}, {_rounded(longest, math.floor)}) s for this case"
    if given is not None and given >= longest:
        raise InputError("resolution.timestep_s", f"{plain(given)} s is too long: {why} is "
                         f"{_rounded(longest, math.floor)} s", allowed)
    if given is not None and given < shortest:
        raise InputError("resolution.timestep_s", f"{plain(given)} s is too short: a run would need more than "
                         f"{deck.MAX_RUN_STEPS} steps, LIGGGHTS' limit", allowed)
    dt = deck.timestep_choice(inputs).dt_s
    lowest_hz = 1.0 / (dt * (deck.MAX_RUN_STEPS - 4))
    if inputs.frequency_hz < lowest_hz:
        raise InputError("loading.frequency_hz", f"{plain(spec.loading.frequency_hz)} Hz needs more than "
                         f"{deck.MAX_RUN_STEPS} steps per cycle (LIGGGHTS' limit for one run) at the time step "
                         f"{_rounded(dt, math.floor)} s", f">= {_rounded(lowest_hz, math.ceil)} Hz for this case")


def _rounded(value: float, direction) -> str:
    """``value`` to 3 significant digits, rounded toward the inside of a range (``math.floor``/``math.ceil``)."""
    if not value:
        return "0"
    exponent = math.floor(math.log10(abs(value))) - 2
    # via the decimal string, so 7.47e-06 does not come out as 7.4700000000000005e-06
    return plain(float(f"{direction(value / 10.0**exponent)}e{exponent}"))
