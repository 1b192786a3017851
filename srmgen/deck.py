"""Deck writer for the dynamic triaxial cell.

``DeckInputs`` (SI units, every field named with its unit) is everything a
run folder needs; :func:`write_deck` renders the Jinja2 templates of
``templates/triaxial/`` into ``in.triaxial`` and writes the cell meshes to
``meshes/*.stl``.  All LIGGGHTS syntax lives in the templates; this module
only computes the numbers they need (geometry, time step, step counts,
servo targets) and formats them with a fixed format, so rendering the same
inputs twice gives byte-identical files.

Particle classes
----------------
Each entry of ``DeckInputs.particle_classes`` is rendered by the template
fragment ``templates/triaxial/particles/<kind>.j2`` and described by a
:class:`ParticleKind` registered under that name.  ``sphere`` is built in;
another kind (``multisphere``) plugs in with :func:`register_kind` and its
own fragment, without touching this module.  A fragment defines four
macros, each called with the class's render context ``pc``:

``templates(pc)``   particle templates and the distribution ``pdd_<name>``;
``insert(pc)``      the insertion fix ``ins_<name>`` into region ``ins``, group
                    ``g_<name>`` (``particles_in_region`` is the running
                    total ``pc.cumulative_count``);
``integrate(pc)``   the time integration fix(es) of group ``g_<name>``;
``solid_volume(pc)`` an equal-style variable ``vsolid_<name>`` (m^3);

and optionally ``kind_setup()``, rendered once per kind before its classes
(e.g. ``fix multisphere``; it may redefine the per-atom variable ``mol``, the
body id written to the particle dumps).

Effects
-------
``DeckInputs.effects`` are verbatim template fragments placed at named hooks
(see :data:`HOOKS`); the content is the caller's (e.g. a rolling-resistance
model), the hook positions are this module's.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Callable, Mapping, Sequence

import numpy as np

from . import walls
from .templating import environment, fmt  # noqa: F401  (fmt: the deck's number format)
from .timestep import TimestepChoice, choose_timestep, sphere_mass

DECK_NAME = "in.triaxial"

#: Hook name -> where its fragments go.
HOOKS = {
    "pair_model": "appended to the model list of pair_style gran and fix wall/gran "
                  "(e.g. 'rolling_friction cdt'), on the same line",
    "materials": "after the material property/global fixes (add coefficients the "
                 "pair_model fragment needs)",
    "walls": "after the wall meshes and fix wall/gran are defined",
    "before_prep": "after insertion, before the specimen is compacted",
    "before_settle": "once the target porosity is reached and the full friction restored, before the "
                     "specimen settles at sigma3 (condition it: soak, soften)",
    "before_loading": "after preparation and the cycle-0 output, before the axial ramp; a resumed "
                      "run executes it too (e.g. switch an effect on for the loading only)",
    "every_history_point": "one command run between chunks of the cycles' run, at every history point "
                           "(LIGGGHTS run ... every), e.g. to refresh a per-atom property",
}


# --------------------------------------------------------------------- inputs
@dataclass(frozen=True)
class ParticleClass:
    """One population of particles with its own atom type(s).

    ``radii_m`` are discrete radii (bounding radii for non-spheres), with
    either ``number_fractions`` or ``mass_fractions`` (same length, summing to
    1).  ``count`` particles are inserted.  ``params`` holds kind-specific
    data (e.g. clump templates) that the kind's fragment reads.
    """

    name: str
    kind: str
    atom_type: int
    radii_m: tuple[float, ...]
    density_kg_m3: float
    phase: str
    count: int
    number_fractions: tuple[float, ...] | None = None
    mass_fractions: tuple[float, ...] | None = None
    params: Mapping[str, object] = field(default_factory=dict)
    extra_atom_types: tuple[int, ...] = ()   # further types of this class (e.g. per clump template)

    @property
    def atom_types(self) -> tuple[int, ...]:
        return (self.atom_type, *self.extra_atom_types)

    def __post_init__(self) -> None:
        if not self.name.isidentifier():
            raise ValueError(f"particle class name {self.name!r} must be an identifier")
        if self.phase not in ("stone", "soil"):
            raise ValueError(f"phase must be 'stone' or 'soil', got {self.phase!r}")
        if self.count < 1:
            raise ValueError(f"class {self.name}: count must be >= 1")
        if not self.radii_m or min(self.radii_m) <= 0:
            raise ValueError(f"class {self.name}: radii must be positive")
        if (self.number_fractions is None) == (self.mass_fractions is None):
            raise ValueError(f"class {self.name}: give exactly one of number_fractions, mass_fractions")
        fr = self.number_fractions if self.number_fractions is not None else self.mass_fractions
        if len(fr) != len(self.radii_m) or min(fr) < 0 or abs(sum(fr) - 1.0) > 1e-6:
            raise ValueError(f"class {self.name}: fractions must match radii and sum to 1")

    def number_fraction_list(self) -> tuple[float, ...]:
        if self.number_fractions is not None:
            return tuple(self.number_fractions)
        w = [m / r ** 3 for m, r in zip(self.mass_fractions, self.radii_m)]
        s = sum(w)
        return tuple(x / s for x in w)

    def mass_fraction_list(self) -> tuple[float, ...]:
        if self.mass_fractions is not None:
            return tuple(self.mass_fractions)
        w = [n * r ** 3 for n, r in zip(self.number_fractions, self.radii_m)]
        s = sum(w)
        return tuple(x / s for x in w)


@dataclass(frozen=True)
class ContactPair:
    """Linear contact between atom types i <= j.

    ``gamman``/``gammat``: viscous damping; in 1/s (LIGGGHTS multiplies by the
    effective mass) unless ``DeckInputs.absolute_damping`` is set, then in
    N s/m.
    """

    kn_n_per_m: float
    kt_n_per_m: float
    gamman: float
    gammat: float
    friction: float


@dataclass(frozen=True)
class ServoGains:
    """PID gains of a LIGGGHTS stress servo wall.

    The wall velocity is ``vel_max * (kp e + ki int(e) + kd de/dt) / |F_target|``
    clipped to ``vel_max``, with ``e`` the force error in N: ``kp * vel_max``
    is the wall speed per unit relative force error.
    """

    kp: float
    ki: float = 0.0
    kd: float = 0.0
    vel_max_m_s: float = 0.5


@dataclass(frozen=True)
class Effect:
    hook: str
    text: str
    name: str = "effect"

    def __post_init__(self) -> None:
        if self.hook not in HOOKS:
            raise ValueError(f"unknown hook {self.hook!r}; hooks: {', '.join(HOOKS)}")


@dataclass(frozen=True)
class DeckInputs:
    """Everything a triaxial run folder needs (SI units).

    Specimen ``diameter_m`` x ``height_m`` at ``target_porosity`` (within
    ``porosity_tolerance``) made of ``particle_classes``; platens of
    ``wall_atom_type``, lateral panels of their own frictionless type unless
    ``panel_friction`` is None; ``contact`` per atom-type pair ``(i, j)``,
    ``i <= j`` (the panel type's rows are derived).  Loading: ``sigma3_pa``
    on every panel, axial stress between ``sigma1_min_pa`` and
    ``sigma1_max_pa`` at ``frequency_hz`` for ``cycles``.  ``timestep_s``
    overrides the criterion (the step is then shortened to a whole number of
    steps per cycle, as is the criterion's); servo gains default to
    :func:`auto_servo_gains`.  ``dump_cycles``: cycles that also get
    ``frames_per_dump_cycle - 1`` in-cycle particle dumps; ``snapshot_cycles``:
    the cycle ends with full dumps (restarts are written at every one).  ``effects``: verbatim
    fragments at the :data:`HOOKS`.  The ``prep_*`` fields steer the
    preparation (docs/deck.md).
    """

    name: str
    diameter_m: float
    height_m: float
    particle_classes: tuple[ParticleClass, ...]
    wall_atom_type: int
    contact: Mapping[tuple[int, int], ContactPair]
    target_porosity: float
    sigma3_pa: float
    sigma1_min_pa: float
    sigma1_max_pa: float
    frequency_hz: float
    cycles: int
    timestep_s: float | None = None          # None: srmgen.timestep criterion
    seed: int = 5489
    dump_cycles: tuple[int, ...] = ()        # cycles with extra in-cycle particle dumps
    frames_per_dump_cycle: int = 8
    snapshot_cycles: tuple[int, ...] | None = None   # cycle ends with full dumps (None: every one)
    n_panels: int = 8
    axial_servo: ServoGains | None = None    # None: auto_servo_gains()
    lateral_servo: ServoGains | None = None
    panel_friction: float | None = 0.0       # lateral panels (the membrane) get their own
                                             # atom type with this friction; None: wall type
    effects: tuple[Effect, ...] = ()
    gravity_m_s2: float = 9.81
    absolute_damping: bool = False
    pair_normal_model: str = "hooke/stiffness"   # grain-grain contacts; walls stay hooke/stiffness
    history_points_per_cycle: int = 50
    porosity_tolerance: float = 0.02
    prep_friction_scales: tuple[float, ...] = (1.0, 0.7, 0.5, 0.35, 0.25, 0.18, 0.12, 0.08, 0.05, 0.02, 0.0)
    prep_stage_time_s: float = 0.01         # per friction stage (checked in 4 chunks)
    prep_compaction_time_s: float = 0.02    # extra time allowed to the first (axial) compaction
    prep_approach_speed_m_s: float = 3.0    # top platen speed until the loose packing resists
    insertion_packing_fraction: float = 0.30
    timestep_safety: float = 0.5
    coordination: float = 6.0
    cell: str = "cylinder"                  # "periodic": srmgen.periodic (no lateral walls)

    def __post_init__(self) -> None:
        if not self.name or any(c.isspace() for c in self.name):
            raise ValueError("name must be non-empty without whitespace")
        if self.diameter_m <= 0 or self.height_m <= 0:
            raise ValueError("diameter_m and height_m must be positive")
        if not self.particle_classes:
            raise ValueError("at least one particle class is needed")
        types = [t for pc in self.particle_classes for t in pc.atom_types]
        if len(set(types)) != len(types):
            raise ValueError("each particle class needs its own atom type")
        if self.wall_atom_type in types:
            raise ValueError("wall_atom_type must differ from the particle atom types")
        all_types = sorted(types + [self.wall_atom_type])
        if all_types != list(range(1, len(all_types) + 1)):
            raise ValueError(f"atom types must be 1..N without gaps, got {all_types}")
        names = [pc.name for pc in self.particle_classes]
        if len(set(names)) != len(names):
            raise ValueError("particle class names must be unique")
        for pc in self.particle_classes:
            if pc.kind not in PARTICLE_KINDS:
                raise ValueError(f"class {pc.name}: unknown kind {pc.kind!r}; known: {', '.join(PARTICLE_KINDS)}")
        n = len(all_types)
        if self.panel_friction is not None and self.panel_friction < 0:
            raise ValueError("panel_friction must be >= 0")
        for i in range(1, n + 1):
            for j in range(i, n + 1):
                if (i, j) not in self.contact and (j, i) not in self.contact:
                    raise ValueError(f"contact table misses the pair ({i}, {j})")
        if not 0 < self.target_porosity < 1:
            raise ValueError("target_porosity must be in (0, 1)")
        if self.sigma3_pa <= 0 or self.sigma1_min_pa <= 0 or self.sigma1_max_pa < self.sigma1_min_pa:
            raise ValueError("need sigma3 > 0 and 0 < sigma1_min <= sigma1_max")
        if self.frequency_hz <= 0 or self.cycles < 1:
            raise ValueError("frequency_hz > 0 and cycles >= 1 required")
        if any(c < 1 or c > self.cycles for c in self.dump_cycles):
            raise ValueError("dump_cycles must lie in 1..cycles")
        if self.snapshot_cycles is not None and (0 not in self.snapshot_cycles or self.cycles not in self.snapshot_cycles
                                                 or any(c < 0 or c > self.cycles for c in self.snapshot_cycles)):
            raise ValueError("snapshot_cycles must lie in 0..cycles and hold 0 and the last cycle")
        if self.n_panels < 3:
            raise ValueError("n_panels must be >= 3")
        if not self.prep_friction_scales or self.prep_friction_scales[0] != 1.0:
            raise ValueError("prep_friction_scales must start at 1.0")
        if self.cell not in ("cylinder", "periodic"):
            raise ValueError(f"cell must be 'cylinder' or 'periodic', got {self.cell!r}")

    def pair(self, i: int, j: int) -> ContactPair:
        return self.contact[(i, j)] if (i, j) in self.contact else self.contact[(j, i)]

    @property
    def panel_atom_type(self) -> int:
        """Atom type of the lateral panels: a type of their own (the last) when
        ``panel_friction`` is set, else the wall type."""
        return self.n_types if self.panel_friction is not None else self.wall_atom_type

    @property
    def n_types(self) -> int:
        n = sum(len(pc.atom_types) for pc in self.particle_classes)
        return n + 1 + (self.panel_friction is not None)

    def contact_pair(self, i: int, j: int) -> ContactPair:
        """Contact of types i and j including the panel type (a copy of the
        wall rows with ``panel_friction``)."""
        if self.panel_friction is None:
            return self.pair(i, j)
        pt, wt = self.panel_atom_type, self.wall_atom_type
        if i == pt or j == pt:
            other = j if i == pt else i
            base = self.pair(wt if other == pt else other, wt)
            return replace(base, friction=self.panel_friction)
        return self.pair(i, j)


# --------------------------------------------------------------- kinds
@dataclass(frozen=True)
class ParticleKind:
    """What the generator needs to know about a kind of particle."""

    template: str                                        # fragment under templates/triaxial/
    particle_volume_m3: Callable[[ParticleClass], float]  # mean solid volume of one particle
    min_mass_kg: Callable[[ParticleClass], float]
    max_radius_m: Callable[[ParticleClass], float]        # bounding radius
    extra_files: Callable[[ParticleClass], Mapping[str, str]] = lambda pc: {}


def _sphere_volume(pc: ParticleClass) -> float:
    return sum(f * 4.0 / 3.0 * math.pi * r ** 3 for f, r in zip(pc.number_fraction_list(), pc.radii_m))


PARTICLE_KINDS: dict[str, ParticleKind] = {
    "sphere": ParticleKind(
        template="particles/sphere.j2",
        particle_volume_m3=_sphere_volume,
        min_mass_kg=lambda pc: sphere_mass(min(pc.radii_m), pc.density_kg_m3),
        max_radius_m=lambda pc: max(pc.radii_m),
    ),
}


def register_kind(kind: str, spec: ParticleKind) -> None:
    """Make ``kind`` usable in ``ParticleClass.kind`` (e.g. ``multisphere``)."""
    PARTICLE_KINDS[kind] = spec


# --------------------------------------------------------------- numbers
def solid_volume_m3(inputs: DeckInputs) -> float:
    return sum(pc.count * PARTICLE_KINDS[pc.kind].particle_volume_m3(pc) for pc in inputs.particle_classes)


def specimen_volume_m3(inputs: DeckInputs) -> float:
    return math.pi * (0.5 * inputs.diameter_m) ** 2 * inputs.height_m


def count_for_porosity(diameter_m: float, height_m: float, porosity: float,
                       volume_share: float, particle_volume_m3: float) -> int:
    """Particles of one class whose solid volume, at ``porosity``, is the
    share ``volume_share`` of the solids filling the specimen."""
    v = math.pi * (0.5 * diameter_m) ** 2 * height_m * (1.0 - porosity) * volume_share
    return max(1, round(v / particle_volume_m3))


def timestep_choice(inputs: DeckInputs) -> TimestepChoice:
    """:func:`srmgen.timestep.choose_timestep` with the lightest particle,
    the stiffest contact and the strongest dashpot of ``inputs``."""
    kinds = [PARTICLE_KINDS[pc.kind] for pc in inputs.particle_classes]
    m_min = min(k.min_mass_kg(pc) for k, pc in zip(kinds, inputs.particle_classes))
    n = inputs.n_types
    pairs = [inputs.contact_pair(i, j) for i in range(1, n + 1) for j in range(i, n + 1)]
    kn = max(p.kn_n_per_m for p in pairs)
    kt = max(p.kt_n_per_m for p in pairs)
    # relative damping: the dashpot is gamma * m_eff, at most gamma * m_min (wall)
    scale = 1.0 if inputs.absolute_damping else m_min
    cn = scale * max(p.gamman for p in pairs)
    ct = scale * max(p.gammat for p in pairs)
    return choose_timestep(m_min, kn, kt, cn_max=cn, ct_max=ct, safety=inputs.timestep_safety,
                           coordination=inputs.coordination, override_s=inputs.timestep_s)


#: Fraction of a flat wall's area covered by the cross-sections of the
#: particles touching it (dense random layer); sets the contact density.
WALL_CONTACT_COVERAGE = 0.6
#: Servo speed as a fraction of the stability limit of auto_servo_gains().
SERVO_SAFETY = 0.5


def wall_damping_per_area(inputs: DeckInputs, wall_type: int) -> float:
    """Viscous damping (N s/m per m^2 of wall) of a dense particle layer on a
    wall of ``wall_type``: contacts per area ``coverage/(pi r^2)`` times the
    contact dashpot ``gamman * m`` (``gamman_abs`` with absolute damping).
    The worst (largest) value over the classes and radii is returned."""
    worst = 0.0
    for pc in inputs.particle_classes:
        g = inputs.contact_pair(pc.atom_type, wall_type).gamman
        kind = PARTICLE_KINDS[pc.kind]
        for r in pc.radii_m:
            m = sphere_mass(r, pc.density_kg_m3) if pc.kind == "sphere" else kind.min_mass_kg(pc)
            c = g if inputs.absolute_damping else g * m
            worst = max(worst, WALL_CONTACT_COVERAGE * c / (math.pi * r * r))
    return worst


def auto_servo_gains(inputs: DeckInputs, wall_type: int, sigma_min_pa: float) -> ServoGains:
    """Gains of a stress servo that stays stable on damped contacts.

    The LIGGGHTS servo sets the wall speed ``v = g e / F_t`` (``g = kp *
    vel_max``, ``e`` the force error).  The contact dashpots answer a wall
    speed at once with a force ``c v`` (``c`` the summed damping of the
    wall's contacts), so one step feeds back ``v' = -(g c / F_t) v``: the
    loop oscillates from step to step (a period-2 limit cycle, seen on this
    build) once ``g c / F_t > 1``.  With ``F_t = sigma A`` and ``c = A *
    wall_damping_per_area``, the limit ``g < sigma / c_area`` does not depend
    on the wall's size.  ``g`` is ``SERVO_SAFETY`` times the limit at the
    smallest stress the wall targets, with ``kp = 1`` (``vel_max = g``: the
    free approach speed is ``g`` too).
    """
    c_area = wall_damping_per_area(inputs, wall_type)
    g = SERVO_SAFETY * sigma_min_pa / c_area if c_area > 0 else 1.0
    return ServoGains(kp=1.0, ki=0.0, kd=0.0, vel_max_m_s=g)


@dataclass(frozen=True)
class Plan:
    """Derived numbers of a deck (also returned for the runner and tests)."""

    dt_s: float
    timestep: TimestepChoice
    steps_per_cycle: int
    history_every: int
    ramp_steps: int
    prep_compaction_chunks: int
    approach_chunk_steps: int
    approach_chunks: int
    probe_steps: int
    prep_chunk_steps: int
    settle_steps: int
    radius_m: float
    r_max_m: float
    r_min_m: float
    skin_m: float
    insertion_top_m: float
    geometry: walls.CellGeometry
    box: tuple[float, float, float, float, float, float]
    solid_volume_m3: float
    axial_servo: ServoGains
    lateral_servo: ServoGains


#: LIGGGHTS refuses ``run N`` for N above its MAXSMALLINT ("Invalid run command N value").
MAX_RUN_STEPS = 2**31 - 1


def _skin_m(inputs: DeckInputs) -> float:
    return 0.5 * min(min(pc.radii_m) for pc in inputs.particle_classes)


def _servos(inputs: DeckInputs) -> tuple[ServoGains, ServoGains]:
    """Axial and lateral servo gains: as given, else :func:`auto_servo_gains`."""
    s_min = min(inputs.sigma3_pa, inputs.sigma1_min_pa)
    axial = inputs.axial_servo or auto_servo_gains(inputs, inputs.wall_atom_type, s_min)
    lateral = inputs.lateral_servo or auto_servo_gains(inputs, inputs.panel_atom_type, inputs.sigma3_pa)
    return axial, lateral


def _wall_speeds(inputs: DeckInputs, axial: ServoGains, lateral: ServoGains) -> list[tuple[str, float]]:
    """The top speeds of the walls: the platen's approach and both servos' ``vel_max``, m/s."""
    return [("prep_approach_speed_m_s", inputs.prep_approach_speed_m_s),
            ("axial servo vel_max", axial.vel_max_m_s), ("lateral servo vel_max", lateral.vel_max_m_s)]


def timestep_range_s(inputs: DeckInputs) -> tuple[float, float, str]:
    """The time steps this deck can run with: ``(shortest, longest, what limits the longest)``.

    The longest is the smaller of the stability limit of the criterion
    (:func:`timestep_choice`, ``dt_crit``) and LIGGGHTS' check that no wall
    moves half the neighbour skin in one step (``vel_max < skin / (2 dt)``);
    it is exclusive. The shortest keeps every ``run`` of the deck (a whole
    cycle, a settling stage of four preparation chunks, a millimetre of
    approach) within :data:`MAX_RUN_STEPS`.
    """
    crit = timestep_choice(inputs).dt_crit_s
    skin = _skin_m(inputs)
    name, speed = max(_wall_speeds(inputs, *_servos(inputs)), key=lambda item: item[1])
    by_speed = skin / (2 * speed)
    longest_run_s = max(1.0 / inputs.frequency_hz, inputs.prep_stage_time_s, 1e-3 / inputs.prep_approach_speed_m_s)
    # a few steps of margin for the rounding to whole steps per cycle and per chunk
    shortest = longest_run_s / (MAX_RUN_STEPS - 4)
    if crit <= by_speed:
        return shortest, crit, "the stability limit of the time-step criterion"
    return shortest, by_speed, f"LIGGGHTS' neighbour-skin limit for the {name} of {speed:.4g} m/s"


def plan(inputs: DeckInputs) -> Plan:
    ts = timestep_choice(inputs)
    # An integer number of steps per cycle, so that cycle ends fall on steps
    # and the load clock (steps * dt) is exact at every cycle boundary.
    spc = max(20, math.ceil(1.0 / (inputs.frequency_hz * ts.dt_s)))
    dt = 1.0 / (inputs.frequency_hz * spc)
    ts = replace(ts, dt_s=dt, margin=ts.dt_crit_s / dt)
    every = max(1, spc // inputs.history_points_per_cycle)
    kinds = {pc.name: PARTICLE_KINDS[pc.kind] for pc in inputs.particle_classes}
    r_max = max(kinds[pc.name].max_radius_m(pc) for pc in inputs.particle_classes)
    r_min = min(min(pc.radii_m) for pc in inputs.particle_classes)
    R = 0.5 * inputs.diameter_m
    vs = solid_volume_m3(inputs)
    r_ins = R - 0.05 * r_min
    h_ins = vs / (inputs.insertion_packing_fraction * math.pi * r_ins ** 2)
    ins_top = max(h_ins, inputs.height_m) + 2 * r_max
    top_z = ins_top + 0.5 * r_max
    panel_top = top_z + 4 * r_max
    geom = walls.CellGeometry(
        radius_m=R, panel_z_min_m=-4 * r_max, panel_z_max_m=panel_top, top_z_m=top_z,
        n_panels=inputs.n_panels, facets_per_panel=3, rows=2, overlap=0.15,
    )
    half = 1.2 * geom.platen_radius + 2 * r_max
    box = (-half, half, -half, half, -8 * r_max, panel_top + 8 * r_max)
    skin = _skin_m(inputs)
    ramp = spc // 2 if abs(inputs.sigma1_min_pa - inputs.sigma3_pa) > 1e-9 * inputs.sigma3_pa else 0
    chunk = max(1, round(inputs.prep_stage_time_s / dt / 4))
    approach_chunk = max(1, round(1e-3 / (inputs.prep_approach_speed_m_s * dt)))
    axial, lateral = _servos(inputs)
    for name, speed in _wall_speeds(inputs, axial, lateral):
        if speed >= skin / (2 * dt):
            raise ValueError(f"{name} {speed} m/s must stay below skin/(2 dt) = {skin / (2 * dt):.4g} m/s "
                             "(LIGGGHTS check)")
    return Plan(
        dt_s=dt, timestep=ts, steps_per_cycle=spc, history_every=every, ramp_steps=ramp,
        prep_compaction_chunks=max(4, math.ceil(
            (2.0 * (top_z - inputs.height_m) / axial.vel_max_m_s + inputs.prep_compaction_time_s)
            / (chunk * dt))),
        prep_chunk_steps=chunk, settle_steps=4 * chunk, probe_steps=max(1, spc // 4),
        approach_chunk_steps=approach_chunk,
        approach_chunks=max(1, math.ceil((top_z - 0.5 * inputs.height_m) / 1e-3)),
        radius_m=R, r_max_m=r_max, r_min_m=r_min, skin_m=skin, insertion_top_m=ins_top,
        geometry=geom, box=box, solid_volume_m3=vs, axial_servo=axial, lateral_servo=lateral,
    )


# --------------------------------------------------------------- rendering
def history_columns(n_panels: int) -> list[tuple[str, str]]:
    """``(column name, deck variable)`` of ``history.txt``, in file order."""
    cols = [
        ("step", "stp"), ("time_s", "tl"), ("cycle", "cyc"), ("atoms", "n_atoms"),
        ("z_top_m", "z_top"), ("z_bottom_m", "z_bot"), ("F_top_n", "F_top_meas"),
        ("F_bottom_n", "F_bot_meas"), ("height_m", "h"), ("area_m2", "area"),
        ("volume_m3", "volume"), ("porosity", "porosity"), ("sig_axial_pa", "sig_ax"),
        ("sig_axial_bottom_pa", "sig_ax_bot"), ("sig1_target_pa", "sig1"),
        ("sig1_command_pa", "sig1_cmd"), ("F_top_target_n", "F_top"), ("sig_lateral_pa", "sig_lat"), ("sig3_target_pa", "sig3"),
    ]
    for i in range(n_panels):
        pid = f"p{i:02d}"
        cols += [(f"r_{pid}_m", f"r_{pid}"), (f"F_{pid}_n", f"Fm_{pid}"), (f"sig_{pid}_pa", f"s_{pid}")]
    return cols


def _class_context(pc: ParticleClass, index: int, seeds: Callable[[], int],
                   cumulative: int) -> dict:
    nf = pc.number_fraction_list()
    mf = pc.mass_fraction_list()
    return {
        "name": pc.name, "kind": pc.kind, "type": pc.atom_type, "types": list(pc.atom_types),
        "phase": pc.phase,
        "count": pc.count, "cumulative_count": cumulative, "density": pc.density_kg_m3,
        "radii": list(pc.radii_m), "number_fractions": list(nf), "mass_fractions": list(mf),
        "use_number_fractions": pc.number_fractions is not None,
        "seeds": [seeds() for _ in range(len(pc.radii_m) + 2)],
        "params": dict(pc.params), "index": index,
    }


def _seed_stream(seed: int) -> Callable[[], int]:
    """Deterministic distinct primes > 10000 (LIGGGHTS wants prime seeds)."""
    state = {"n": 10007 + (seed * 7919) % 900000}

    def is_prime(k: int) -> bool:
        if k % 2 == 0:
            return False
        f = 3
        while f * f <= k:
            if k % f == 0:
                return False
            f += 2
        return True

    def nxt() -> int:
        k = state["n"]
        while not is_prime(k):
            k += 1
        state["n"] = k + 1
        return k

    return nxt


def _contact_context(inputs: DeckInputs) -> dict:
    n = inputs.n_types

    def table(attr: str) -> list[float]:
        return [getattr(inputs.contact_pair(i, j), attr) for i in range(1, n + 1) for j in range(1, n + 1)]

    hooks = {h: [e.text.rstrip("\n") for e in inputs.effects if e.hook == h] for h in HOOKS}
    return {
        "n_types": n, "kn": table("kn_n_per_m"), "kt": table("kt_n_per_m"), "gamman": table("gamman"),
        "gammat": table("gammat"), "friction": table("friction"), "hooks": hooks,
        "pair_model_extra": " ".join(hooks["pair_model"]), "pair_normal_model": inputs.pair_normal_model,
    }


def render_bare(inputs: DeckInputs, restart: str, steps: int) -> str:
    """Benchmark reference deck: the particles of ``restart`` with the same
    contact model and nothing else (templates/triaxial/bare.j2)."""
    return environment().get_template("bare.j2").render(inp=inputs, P=plan(inputs), restart=restart,
                                                 steps=steps, **_contact_context(inputs))


def render_context(inputs: DeckInputs, p: Plan) -> dict:
    """Template variables of a cell deck: contact tables, classes, panels, hooks."""
    seeds = _seed_stream(inputs.seed)
    # Stones first, then soil: the soil fills the voids between stones.
    ordered = sorted(inputs.particle_classes, key=lambda pc: (pc.phase != "stone",))
    classes, cum = [], 0
    for k, pc in enumerate(ordered):
        cum += pc.count
        classes.append(_class_context(pc, k, seeds, cum))
    n = inputs.n_types
    g = p.geometry
    panels = []
    for i in range(g.n_panels):
        phi = g.panel_azimuth(i)
        c, s = math.cos(phi), math.sin(phi)
        panels.append({
            "id": f"p{i:02d}", "file": f"meshes/{walls.panel_name(i)}.stl",
            "cos": 0.0 if abs(c) < 1e-15 else c, "sin": 0.0 if abs(s) < 1e-15 else s,
            "com": (g.radius_m * c, g.radius_m * s, g.panel_z_mid_m),
        })
    return {
        **_contact_context(inputs),
        "inp": inputs, "plan": p, "classes": classes, "panels": panels,
        "pairs": [(i, j) for i in range(1, n + 1) for j in range(1, n + 1)],
        "kinds": {pc.kind: PARTICLE_KINDS[pc.kind].template for pc in inputs.particle_classes},
        "chord_factor": 2.0 * math.sin(math.pi / g.n_panels),
        "sector_area_factor": math.pi / g.n_panels,
        "hist": history_columns(g.n_panels),
        "dump_cycle_condition": " || ".join(f"${{c}} == {c}" for c in sorted(set(inputs.dump_cycles))),
        "snapshot_condition": snapshot_condition(inputs),
    }


def snapshot_condition(inputs: DeckInputs) -> str:
    """The deck's test for a cycle end with full dumps (on the output tag ``co``); '' for every one."""
    if inputs.snapshot_cycles is None or set(inputs.snapshot_cycles) >= set(range(inputs.cycles + 1)):
        return ""
    return " || ".join(f"${{co}} == {c}" for c in sorted(set(inputs.snapshot_cycles)))


def render(inputs: DeckInputs) -> tuple[str, Plan]:
    """The deck text and its derived numbers (the cylinder cell)."""
    p = plan(inputs)
    text = environment().get_template("in.triaxial.j2").render(**render_context(inputs, p))
    return text, p


def deck_text(inputs: DeckInputs) -> str:
    """The deck ``write_deck`` writes for ``inputs``, whatever the cell."""
    if inputs.cell == "periodic":
        from . import periodic
        return periodic.render(inputs)[0]
    return render(inputs)[0]


def write_deck(inputs: DeckInputs, out_dir: str | Path) -> list[Path]:
    """Write ``in.triaxial`` and ``meshes/*.stl`` under ``out_dir``.

    Returns the written paths (deck first).  Only ``out_dir`` is touched;
    the output folders the run fills (``dumps/``, ``restart/``) are made by
    the deck itself.  A periodic cell (``inputs.cell``) is written by
    :func:`srmgen.periodic.write_deck`.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if inputs.cell == "periodic":
        from . import periodic
        return periodic.write_deck(inputs, out)
    text, p = render(inputs)
    deck = out / DECK_NAME
    deck.write_text(text, encoding="ascii")
    paths = [deck] + walls.write_cell(p.geometry, out / "meshes")
    return paths + write_extra_files(inputs, out)


def write_extra_files(inputs: DeckInputs, out: Path) -> list[Path]:
    """The data files the particle kinds need (e.g. clump sphere lists) under ``out``."""
    paths = []
    for pc in inputs.particle_classes:
        for rel, content in PARTICLE_KINDS[pc.kind].extra_files(pc).items():
            path = out / rel
            if out.resolve() not in path.resolve().parents:
                raise ValueError(f"extra file {rel!r} of class {pc.name} leaves the run folder")
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(content, encoding="ascii")
            paths.append(path)
    return paths


# --------------------------------------------------------------- contact check
@dataclass(frozen=True)
class ContactProbe:
    """One loaded contact of :func:`render_contact_check`.

    ``kind``: ``"pair"`` (a sphere of type ``j`` pressed on a fixed sphere of
    type ``i``), ``"wall"`` (a sphere of type ``i`` pressed on the floor of
    type ``j``) or ``"tangential"`` (as ``wall`` plus a tangential force).
    """

    kind: str
    i: int
    j: int
    radius_i_m: float
    radius_j_m: float
    force_n: float
    tangential_n: float = 0.0
    density_kg_m3: float = 2650.0


def render_contact_check(inputs: DeckInputs, probes: Sequence[ContactProbe], steps: int = 40000
                         ) -> tuple[str, str]:
    """Deck text and floor STL of a contact check with ``inputs``' contact
    model (the same ``contact.j2`` macros as the triaxial deck)."""
    n = inputs.n_types
    floors = {p.j for p in probes if p.kind != "pair"}
    if len(floors) > 1:
        raise ValueError("all wall probes must use the same floor type")
    floor_type = floors.pop() if floors else inputs.wall_atom_type
    spacing = 4 * max(max(p.radius_i_m, p.radius_j_m) for p in probes)
    rows, next_id = [], 1
    for k, p in enumerate(probes):
        if p.kind not in ("pair", "wall", "tangential"):
            raise ValueError(f"unknown probe kind {p.kind!r}")
        row = {"kind": p.kind, "i": p.i, "j": p.j, "force_n": p.force_n,
               "tangential_n": p.tangential_n if p.kind == "tangential" else 0.0,
               "x": (k + 0.5) * spacing}
        if p.kind == "pair":
            z_a = 10 * spacing           # far above the floor
            row.update(anchor_id=next_id, mover_id=next_id + 1, z_anchor=z_a,
                       z_mover=z_a + p.radius_i_m + p.radius_j_m, r_anchor=p.radius_i_m,
                       r_mover=p.radius_j_m, rho_anchor=p.density_kg_m3, rho_mover=p.density_kg_m3)
            next_id += 2
        else:
            row.update(mover_id=next_id, z_mover=p.radius_i_m, r_mover=p.radius_i_m,
                       rho_mover=p.density_kg_m3)
            next_id += 1
        rows.append(row)
    length = spacing * len(probes)
    box = (-spacing, length + spacing, -spacing, spacing, -spacing, 12 * spacing)
    masses = [sphere_mass(min(p.radius_i_m, p.radius_j_m), p.density_kg_m3) for p in probes]
    pairs = [inputs.contact_pair(i, j) for i in range(1, n + 1) for j in range(i, n + 1)]
    ts = timestep_choice(replace(inputs, timestep_s=None))
    dt_probe = min(ts.dt_s, choose_timestep(min(masses), max(q.kn_n_per_m for q in pairs),
                                            max(q.kt_n_per_m for q in pairs),
                                            safety=inputs.timestep_safety).dt_s)
    text = environment().get_template("contact_check.j2").render(
        **_contact_context(inputs), absolute_damping=inputs.absolute_damping, box=box,
        skin=0.25 * min(min(p.radius_i_m, p.radius_j_m) for p in probes), dt=dt_probe,
        floor_type=floor_type, probes=rows, steps=steps,
    )
    # a square floor of two facets at z = 0, normal +z
    half = 2 * spacing
    verts = np.array([[-spacing, -half, 0], [length + spacing, -half, 0],
                      [length + spacing, half, 0], [-spacing, half, 0]], dtype=float)
    floor = walls._mesh(verts, np.array([[0, 1, 2], [0, 2, 3]]))
    return text, walls.stl_text(floor, "floor")


def write_contact_check(inputs: DeckInputs, probes: Sequence[ContactProbe], out_dir: str | Path,
                        steps: int = 40000) -> Path:
    out = Path(out_dir)
    (out / "meshes").mkdir(parents=True, exist_ok=True)
    text, stl = render_contact_check(inputs, probes, steps)
    (out / "meshes" / "floor.stl").write_text(stl, encoding="ascii")
    deck = out / "in.contact_check"
    deck.write_text(text, encoding="ascii")
    return deck


# --------------------------------------------------------------- example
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
