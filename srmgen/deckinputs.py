"""What a triaxial deck is made of: the inputs of the deck writer (SI units).

:class:`DeckInputs` (every field named with its unit) is everything a run
folder needs: the specimen, its :class:`ParticleClass` populations, the
:class:`ContactPair` table per atom-type pair, the loading, the servo gains
(:class:`ServoGains`) and the effects' fragments.  The numbers derived from
them are :mod:`srmgen.deckplan`'s, the deck text :mod:`srmgen.deck`'s.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Mapping

from .effects import Fragment
from .particlekinds import PARTICLE_KINDS


@dataclass(frozen=True)
class ParticleClass:
    """One population of particles with its own atom type(s).

    ``radii_m`` are discrete radii (bounding radii for non-spheres), with
    either ``number_fractions`` or ``mass_fractions`` (same length, summing to
    1).  ``count`` particles are inserted.  ``kind`` names an entry of
    :data:`srmgen.particlekinds.PARTICLE_KINDS`; ``params`` holds kind-specific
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
    # the study's shape of the class: "stone" (> 5 mm), "lumpy" (2.5-5 mm soil) or "sphere"; a label
    # (not in the repr: preparation keys of the decks made before it stay as they were)
    shape: str = field(default="sphere", repr=False)

    @property
    def atom_types(self) -> tuple[int, ...]:
        return (self.atom_type, *self.extra_atom_types)

    def __post_init__(self) -> None:
        if not self.name.isidentifier():
            raise ValueError(f"particle class name {self.name!r} must be an identifier")
        if self.phase not in ("stone", "soil"):
            raise ValueError(f"phase must be 'stone' or 'soil', got {self.phase!r}")
        if self.shape not in ("stone", "lumpy", "sphere"):
            raise ValueError(f"shape must be 'stone', 'lumpy' or 'sphere', got {self.shape!r}")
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
    :func:`srmgen.deckplan.auto_servo_gains`.  ``dump_cycles``: cycles that also get
    ``frames_per_dump_cycle - 1`` in-cycle particle dumps; ``snapshot_cycles``:
    the cycle ends with full dumps (restarts are written at every one).  ``effects``: verbatim
    fragments at the :data:`srmgen.effects.HOOKS`.  The ``prep_*`` fields steer the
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
    effects: tuple[Fragment, ...] = ()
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
    rolling_lever: float = 0.0              # l of a rolling spring kt (l r)^2 per contact (srmgen.timestep)
    cell: str = "cylinder"                  # "periodic": srmgen.periodic (no lateral walls)
    axial_strain_rate_per_s: float | None = None   # monotonic: the platen moves at this rate x height_m
                                                   # for ``cycles`` stages of 1/frequency_hz; None: cyclic
    prep_stiffness_scale: float = 1.0       # the preparation's contact stiffness over ``contact``'s (below 1:
                                            # prepared softer, loaded at ``contact``; srmgen.deckplan.preparation)

    @property
    def monotonic(self) -> bool:
        """Strain-controlled compression (the sigma1 band is then sigma3 alone)."""
        return self.axial_strain_rate_per_s is not None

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
        if self.monotonic and (self.axial_strain_rate_per_s <= 0 or self.sigma1_max_pa != self.sigma1_min_pa):
            raise ValueError("a monotonic deck needs axial_strain_rate_per_s > 0 and no sigma1 band")
        if not 0 < self.prep_stiffness_scale <= 1:
            raise ValueError("prep_stiffness_scale must be in (0, 1]")
        if self.prep_stiffness_scale != 1 and (self.cell != "cylinder" or self.pair_normal_model != "hooke/stiffness"):
            # the periodic cell's box servo and a normal model of its own take their gains from the contacts
            raise ValueError("prep_stiffness_scale below 1 needs the cylinder cell and hooke/stiffness contacts")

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
