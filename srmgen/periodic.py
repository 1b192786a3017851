"""The laterally periodic cell: ``[specimen] cell = "periodic"``.

The cylinder cell confines the specimen by eight servo panels; at the
diagnosis scale (400 particles) four fifths of its time go to the ten meshes'
contact tracking (docs/liggghts-notes.md).  This cell has no lateral wall:
the box is periodic in x and y, z is bounded by a fixed bottom plane at z = 0
(a primitive wall: infinite, so it fits the box whatever its side) and the
cylinder deck's top platen (the axial stress servo with the same sinusoidal
command and per-cycle harmonic correction), and sigma3 is held by ``fix
deform`` on x and y driven by a stress servo on the specimen's lateral stress
measured from the contact virial: the stress-controlled periodic element test
of YADE's PeriTriaxController, with a platen for the axial load.

It is other physics than the cylinder (no membrane, no wall friction at the
sides, a square cross-section whose sides stay straight), so results are
compared with the cylinder over seeds, never claimed equal
(docs/periodic.md).  This module only computes numbers; the LIGGGHTS syntax
is in ``templates/triaxial/in.periodic.j2``.

Numbers
-------
* Cross-section: a square of side ``W = sqrt(pi) R``, the area of the
  cylinder of diameter ``2 R``, so particle counts and porosity targets carry
  over unchanged.
* Lateral servo: the box strains along x and y alike (it stays square) at
  ``rate = g (sigma_lat - sigma3)`` (1/s), ``sigma_lat`` the mean of the
  specimen's xx and yy stresses, evaluated every ``deform_every`` steps
  (``DEFORM_INTERVAL_S``, whatever the time step).  Under the affine remap of
  ``fix deform ... remap x`` an increment of strain ``de`` raises the stress
  at once by ``M de``, ``M`` the affine (Voigt) modulus of the contact
  network, so one update corrects ``g M N dt`` of the error; ``g`` makes that
  ``LATERAL_LOOP_GAIN`` at the stiffest contact (the real packing is softer:
  the loop is slower, never unstable).
* Time step: ``TIMESTEP_SAFETY`` times the criterion of
  :mod:`srmgen.timestep` (the cylinder keeps its 0.5), justified by the
  response at dt and dt/2 (docs/periodic.md).
* Top platen: a mesh cannot follow the box, and where it is smaller than
  the box a gap opens at the periodic seam through which a grain under the
  platen's edge escapes upwards (LIGGGHTS wraps every triangle whose centre
  leaves the box); where it is larger, the strip it overlaps its image by
  presses twice, a small error (docs/periodic.md).  So the platen is never
  smaller than the box: at each cycle end the deck predicts the side the box
  will reach in the next cycle (:data:`PLATEN_PEAK_FACTOR`; cycle 1 from the
  probe's stiffness, :data:`FIRST_CYCLE_POISSON`) and makes the platen anew,
  :data:`REFIT_TOLERANCE` / 2 larger than that, when it is smaller or more
  than :data:`REFIT_TOLERANCE` larger, by starting over from that cycle's
  restart (``clear``, as a resumed run does; a wall contact compute cannot be
  made after the first run, so the walls cannot simply be replaced in place).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from . import deck, deckplan, runfolder, walls
from .deckinputs import DeckInputs
from .errors import InputError
from .templating import environment

CELLS = ("cylinder", "periodic")
TEMPLATE = "in.periodic.j2"

#: Time-step margin of the periodic cell (dt = safety * criterion limit):
#: justified by the dt / dt/2 convergence check of docs/periodic.md.
TIMESTEP_SAFETY = 1.0
#: Box update (and virial) interval: a time, so the servo's bandwidth does not
#: depend on the time step (5 steps at the diagnosis specimen's 7.1 us).
DEFORM_INTERVAL_S = 3.6e-5
#: Fraction of the lateral stress error one box update corrects at the affine
#: modulus (the loop's gain per update; below 1 it cannot overshoot).
LATERAL_LOOP_GAIN = 0.25
#: Largest lateral strain rate the servo commands (1/s): a loose packing far
#: from sigma3 (the start of the consolidation) is squeezed no faster.
MAX_STRAIN_RATE_PER_S = 20.0
#: Squares per side of each platen mesh (two triangles each): one square costs about 4 % less per
#: cycle than 4 x 4 (fewer wall elements to test near the platen; docs/periodic.md, "Cost").
PLATEN_SQUARES = 1
#: How much larger than the side the box will reach in the next cycle the top platen may be
#: before it is made anew at a cycle end (it is made half that larger): the strip it overlaps its
#: periodic image by presses twice.
REFIT_TOLERANCE = 0.005
#: The box's largest side in a loading cycle over its mean side plus this many times the amplitude
#: of the side's first harmonic (and its growth over a cycle or stage times the same): measured
#: 0.98-1.04 times on the campaign's lab loadings (docs/periodic.md, "The platen's side").
PLATEN_PEAK_FACTOR = 1.25
#: Lateral over axial strain swing assumed for cycle 1, before a swing is measured (the lab
#: loadings measured 0.2-0.35 against the probe's predicted axial swing).
FIRST_CYCLE_POISSON = 0.5
#: Lateral over axial strain of a monotonic stage: the box widens as fast as the specimen
#: shortens when it dilates at a dilatancy ratio of one (dilatancy angle about 20 degrees).
MONOTONIC_LATERAL_RATIO = 1.0


@dataclass(frozen=True)
class PeriodicPlan:
    """Derived numbers of a periodic-cell deck.

    ``base`` holds what the cell shares with the cylinder deck (time step,
    steps per cycle, preparation chunks, axial servo gains, radii, skin,
    platen height).  Lengths in m, stresses in Pa.
    """

    base: deckplan.Plan
    width_m: float                       # initial box side (x and y)
    box: tuple[float, float, float, float, float, float]
    insertion_block: tuple[float, float, float, float, float, float]
    deform_every: int                    # box servo interval (steps)
    affine_modulus_pa: float             # M of the stiffest contact (upper bound)
    lateral_gain_per_pa_s: float         # strain rate per Pa of lateral stress error
    max_strain_rate_per_s: float
    history_every: int                   # a multiple of deform_every
    prep_friction_scales: tuple[float, ...]
    refit_tolerance: float               # platen made anew above (1 + this) x the next cycle's side
    platen_peak_factor: float
    first_cycle_poisson: float
    first_cycle_growth: float            # without a cyclic amplitude: the first stage's lateral strain
    fourier_every: int
    lead_max: float
    mean_min_bias: float
    thermo_every: int
    prep_print_every: int


def check(inputs: DeckInputs) -> None:
    """Refuse what this build cannot run in a periodic cell.

    Raises
    ------
    InputError
        On ``specimen.cell`` when a particle class is made of multisphere
        clumps: LIGGGHTS 3.8.0 stops any run with both fixes ("fix deform and
        fix multisphere are incompatible", fix_deform.cpp, whatever the
        remap option).
    """
    clumps = [pc.name for pc in inputs.particle_classes if pc.kind == "multisphere"]
    if clumps:
        raise InputError("specimen.cell", f"'periodic' with multisphere clumps (class {clumps[0]}): this LIGGGHTS "
                         "build refuses fix deform together with fix multisphere",
                         "'cylinder' for clump particle kinds (effects real_shape, breakage)")


def configure(inputs: DeckInputs) -> DeckInputs:
    """``inputs`` for the periodic cell: the cell flag and its time-step margin; checked."""
    periodic = replace(inputs, cell="periodic", timestep_safety=TIMESTEP_SAFETY)
    check(periodic)
    return periodic


def affine_modulus_pa(inputs: DeckInputs) -> float:
    """Upper bound of the stress raised per unit affine strain along one axis.

    Affine strain ``e`` along x shortens a contact of branch length ``d`` and
    normal ``n`` by ``e d n_x^2``; summed over ``Z/2`` contacts per particle
    with ``<n_x^4> = 1/5`` and ``6 phi/(pi d^3)`` particles per volume this
    gives ``M = 3 Z phi kn / (5 pi d)``, here with the stiffest contact, the
    smallest diameter and ``phi = 1 - target porosity``.
    """
    n = inputs.n_types
    particle_types = {t for pc in inputs.particle_classes for t in pc.atom_types}
    kn = max(inputs.contact_pair(i, j).kn_n_per_m for i in range(1, n + 1) for j in range(i, n + 1)
             if i in particle_types and j in particle_types)
    d_min = 2.0 * min(min(pc.radii_m) for pc in inputs.particle_classes)
    phi = 1.0 - inputs.target_porosity
    return 3.0 * inputs.coordination * phi * kn / (5.0 * math.pi * d_min)


def first_stage_growth(inputs: DeckInputs) -> float:
    """Relative widening of the box a loading without a cyclic amplitude may reach in its first stage.

    A monotonic stage lasts one "cycle" of the deck's stage frequency, so its axial strain is the
    strain rate over that frequency; times :data:`MONOTONIC_LATERAL_RATIO` and
    :data:`PLATEN_PEAK_FACTOR`.  Zero for a hold at constant stress.
    """
    if not inputs.monotonic:
        return 0.0
    stage_strain = inputs.axial_strain_rate_per_s / inputs.frequency_hz
    return PLATEN_PEAK_FACTOR * MONOTONIC_LATERAL_RATIO * stage_strain


def plan(inputs: DeckInputs) -> PeriodicPlan:
    base = deckplan.plan(inputs)
    width = math.sqrt(math.pi) * 0.5 * inputs.diameter_m
    half = 0.5 * width
    r_max, r_min = base.r_max_m, base.r_min_m
    # the cylinder deck's z range: room below the bottom platen and above the
    # top one, whose starting height base.geometry.top_z_m is the cylinder's
    top_z = base.geometry.top_z_m
    box = (-half, half, -half, half, -8 * r_max, top_z + 12 * r_max)
    # insertion block: inset so that no two particles overlap across the
    # periodic boundary; as tall as the cylinder's insertion region
    inset = 0.05 * r_min
    area_ins = (width - 2 * inset) ** 2
    ins_top = max(base.solid_volume_m3 / (inputs.insertion_packing_fraction * area_ins), inputs.height_m) + 2 * r_max
    ins_top = min(ins_top, base.insertion_top_m)
    block = (-half + inset, half - inset, -half + inset, half - inset, 0.0, ins_top)
    every = max(1, round(DEFORM_INTERVAL_S / base.dt_s))
    m_aff = affine_modulus_pa(inputs)
    gain = LATERAL_LOOP_GAIN / (m_aff * every * base.dt_s)
    history_every = max(every, every * (base.history_every // every))
    spc = base.steps_per_cycle
    thermo = max(every, every * ((spc // 4) // every))
    prep_print = max(every, every * ((base.prep_chunk_steps // 5) // every))
    return PeriodicPlan(
        base=base, width_m=width, box=box, insertion_block=block, deform_every=every,
        affine_modulus_pa=m_aff, lateral_gain_per_pa_s=gain, max_strain_rate_per_s=MAX_STRAIN_RATE_PER_S,
        history_every=history_every, thermo_every=thermo, prep_print_every=prep_print,
        prep_friction_scales=tuple(inputs.prep_friction_scales),
        refit_tolerance=REFIT_TOLERANCE, platen_peak_factor=PLATEN_PEAK_FACTOR,
        first_cycle_poisson=FIRST_CYCLE_POISSON, first_cycle_growth=first_stage_growth(inputs),
        fourier_every=deckplan.FOURIER_EVERY,
        lead_max=deckplan.LEAD_MAX, mean_min_bias=deckplan.MEAN_COMMAND_MIN_BIAS,
    )


def history_columns() -> list[tuple[str, str]]:
    """``(column name, deck variable)`` of a periodic run's ``history.txt``.

    The cylinder's columns without the panels', plus the box side lengths and
    the two lateral stresses; ``sig_lateral_pa`` is their mean.
    """
    cols = deck.history_columns(0)
    return cols + [("lx_m", "lx_now"), ("ly_m", "ly_now"), ("sig_xx_pa", "sig_xx"), ("sig_yy_pa", "sig_yy"),
                   ("platen_side_m", "L_fit")]


def platen_mesh(width_m: float, z_m: float, normal_up: bool, squares: int | None = None):
    """Square platen spanning the box cross-section ``[-W/2, W/2]^2`` at height ``z_m``.

    ``squares`` x ``squares`` squares of two triangles (default
    :data:`PLATEN_SQUARES`), normal +z or -z.  The deck scales it about the
    axis to the box side when it makes the platen.
    """
    squares = PLATEN_SQUARES if squares is None else squares
    edges = np.linspace(-0.5 * width_m, 0.5 * width_m, squares + 1)
    vertices = np.array([(x, y, z_m) for y in edges for x in edges])
    faces = []
    n = squares + 1
    for j in range(squares):
        for i in range(squares):
            a, b, c, d = j * n + i, j * n + i + 1, (j + 1) * n + i, (j + 1) * n + i + 1
            faces += [(a, b, d), (a, d, c)] if normal_up else [(a, d, b), (a, c, d)]
    return walls._mesh(vertices, np.array(faces, dtype=np.int64))


def render(inputs: DeckInputs) -> tuple[str, PeriodicPlan]:
    """The deck text of the periodic cell and its derived numbers."""
    p = plan(inputs)
    ctx = deck.render_context(inputs, p.base)
    ctx.update(plan=p, hist=history_columns())
    return environment().get_template(TEMPLATE).render(**ctx), p


def write_deck(inputs: DeckInputs, out_dir: str | Path) -> list[Path]:
    """Write ``in.triaxial`` (the periodic deck) and the two platen meshes under ``out_dir``."""
    check(inputs)
    out = Path(out_dir)
    text, p = render(inputs)
    (out / runfolder.MESHES_DIR).mkdir(parents=True, exist_ok=True)
    deck_path = out / deck.DECK_NAME
    deck_path.write_text(text, encoding="ascii")
    paths = [deck_path]
    for name, z, up in (("bottom", 0.0, True), ("top", p.base.geometry.top_z_m, False)):
        path = out / runfolder.MESHES_DIR / f"{name}.stl"
        path.write_text(walls.stl_text(platen_mesh(p.width_m, z, up), name), encoding="ascii")
        paths.append(path)
    return paths + deck.write_extra_files(inputs, out)
