"""The numbers of a triaxial deck, derived from its :class:`~srmgen.deckinputs.DeckInputs`.

Solid and specimen volumes, the time step (:func:`timestep_choice`, the
range a deck can run with), the stress servos' gains and the :class:`Plan`
the templates render: step counts, geometry, box, skin.  No LIGGGHTS syntax
here: :mod:`srmgen.deck` formats these numbers into the templates.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

from . import walls
from .deckinputs import DeckInputs, ServoGains
from .particlekinds import PARTICLE_KINDS
from .timestep import TimestepChoice, choose_timestep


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
                           coordination=inputs.coordination, rolling_lever=inputs.rolling_lever,
                           override_s=inputs.timestep_s)


#: Fraction of a flat wall's area covered by the cross-sections of the
#: particles touching it (dense random layer); sets the contact density.
WALL_CONTACT_COVERAGE = 0.6
#: Servo speed as a fraction of the stability limit of auto_servo_gains().
SERVO_SAFETY = 0.5
#: A preparation stage (friction lowered one step, then four checks) lasts at least the time the
#: slowest servo needs to travel this fraction of the specimen's height at its top speed: the
#: specimen settles by up to about that much per stage, and a servo that cannot follow leaves its
#: wall out of contact when the stage ends (the full-size ballast clumps at 10 kPa: top platen at
#: zero stress after the preparation, sigma3 43 % off in the first loading stage).
PREP_STAGE_TRAVEL = 0.01


def wall_damping_per_area(inputs: DeckInputs, wall_type: int) -> float:
    """Viscous damping (N s/m per m^2 of wall) of a dense particle layer on a
    wall of ``wall_type``: contacts per area ``coverage/(pi r^2)`` times the
    contact dashpot ``gamman * m`` (``gamman_abs`` with absolute damping), ``r`` and ``m``
    the particle behind one contact (``ParticleKind.wall_contacts``: a sphere; a clump's
    volume-equivalent sphere with the clump's mass). The worst (largest) value over the
    classes and sizes is returned."""
    worst = 0.0
    for pc in inputs.particle_classes:
        g = inputs.contact_pair(pc.atom_type, wall_type).gamman
        for r, m in PARTICLE_KINDS[pc.kind].wall_contacts(pc):
            c = g if inputs.absolute_damping else g * m
            worst = max(worst, WALL_CONTACT_COVERAGE * c / (math.pi * r * r))
    return worst


def prep_stage_time_s(inputs: DeckInputs, axial: ServoGains, lateral: ServoGains) -> float:
    """Duration (s) of one preparation stage: ``inputs.prep_stage_time_s``, or longer when the
    slower servo needs more to travel :data:`PREP_STAGE_TRAVEL` of the height (slow servos: large
    specimens at low stress)."""
    slowest = min(axial.kp * axial.vel_max_m_s, lateral.kp * lateral.vel_max_m_s)
    return max(inputs.prep_stage_time_s, PREP_STAGE_TRAVEL * inputs.height_m / slowest)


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
    monotonic_servo: ServoGains | None = None     # monotonic: the platen's gains (vel_max: its constant speed)
    monotonic_force_n: float | None = None        # monotonic: the platen's unreachable force target
    monotonic_lateral_servo: ServoGains | None = None  # monotonic, cylinder: the panels' PI gains
    axial_schedule: AxialSchedule | None = None   # cyclic, cylinder, wide load range: the platen's gain schedule
    cyclic_lateral_servo: ServoGains | None = None  # the same loadings: the panels' PI gains (their command
                                                    # also learns sigma3's first harmonic)
    stiffening: Stiffening | None = None          # prepared at softer contacts than the loading's


@dataclass(frozen=True)
class Stiffening:
    """A preparation at softer contacts than the loading's (``DeckInputs.prep_stiffness_scale`` below 1).

    The preparation's compaction runs at the servos' damping limit, which falls as ``1/sqrt(k)``
    (:func:`auto_servo_gains`: the dashpots grow as ``sqrt(k)``), and its time step falls the same
    way: a packing four times stiffer took four times the steps to prepare (docs/ballast.md). Prepared
    at ``scale`` times the stiffness (dashpots ``sqrt(scale)`` times, the same damping ratio), with that
    stiffness' time step and servo gains, the specimen is switched to the loading's contacts, time step
    and gains when its consolidation has reached the porosity (before full friction comes back), its
    tangential springs cleared (LIGGGHTS stores them as displacements, which would carry ``1/scale``
    times the force), and settles one preparation stage (``Plan.settle_steps``) at them, and again at
    full friction. The
    switch shrinks the overlaps by ``1 - scale``; the packing's fabric is the soft one's.
    """

    scale: float
    prep_dt_s: float
    prep_axial_servo: ServoGains
    prep_lateral_servo: ServoGains


@dataclass(frozen=True)
class AxialSchedule:
    """The platen's gain during a cyclic loading whose stress range is wide.

    The LIGGGHTS servo divides the force error by the moving target, so a constant ``kp`` gives
    the platen a speed per newton of error that falls as the load rises; the damping limit at
    the smallest target then bounds it over the whole cycle (the full-size ballast at 10-240 kPa:
    the platen ran at its 0.073 m/s limit 89 % of the time and reached 96 of 240 kPa). Setting
    ``kp`` anew every ``segment_steps`` to ``kp_per_pa`` times the smallest commanded stress
    over the coming segment keeps the speed per newton of error at the limit's, ``g / (sigma_ref
    A)`` (``g`` the constant-gain servo's ``kp vel_max``), throughout: the loop gain never exceeds
    the constant servo's at its smallest target, and the servo no longer biases the cycle's mean.
    """

    segment_steps: int
    kp_per_pa: float        # kp = kp_per_pa * smallest |commanded sigma1| (Pa) over the segment
    vel_max_m_s: float      # the platen's speed cap during the loading
    reference_pa: float     # sigma_ref: the stress at which the schedule's gain is the constant one
    command_floor_pa: float  # the command is clipped at this stress
    command_amplitude_max_pa: float  # its first harmonic's corrections stay within this amplitude


#: The monotonic platen's force target, in sigma3 times the nominal area: the specimen never pushes
#: back half of it, so the servo (kp = MONOTONIC_KP: kp e / F_target > 1) runs at its speed limit throughout.
MONOTONIC_FORCE_FACTOR = 1000.0
MONOTONIC_KP = 2.0
#: The panels' integral time in a monotonic compression, as axial strain: a P servo lags a
#: dilating specimen by (wall speed needed)/g, and the dense ballast clumps, dilating 20 %
#: over 10 % axial strain, ran sigma3 7 % high at their peak and 17 % after it; the integral
#: term takes that offset out over this much strain.  Any integral time keeps the loop
#: stable (an integrating plant under PI control); a long one only settles slower.
MONOTONIC_LATERAL_INTEGRAL_STRAIN = 0.005

#: A cyclic loading whose largest axial stress is at least this many times its smallest gets the
#: platen's gain schedule (:class:`AxialSchedule`). Below it the constant gain loses at most
#: (1 + ratio)/2 = 2.5x at mid-cycle, which the lead and the per-cycle correction absorb (the
#: study's loadings, ratio 1.3-3); the ballast test's 24 lost the platen 5.6x its speed limit.
AXIAL_SCHEDULE_MIN_RATIO = 4.0

#: A scheduled command is clipped at this fraction of sigma1_min (its per-cycle corrections may
#: then grow its amplitude to what a lagging platen needs, within cycle 1's lead cap): a command
#: below zero pulls the platen off the specimen (the full-size ballast's cycle 1 with an unclipped
#: lead: -110 kPa, contact lost, the specimen dilated from porosity 0.404 to 0.444 in 7 cycles).
AXIAL_COMMAND_FLOOR = 0.2

#: The panels' speed cap in a scheduled cyclic loading, in units of their P speed ``g``, and their
#: integral time in radians of the loading (0.5: the error at the loading frequency falls 2.2x,
#: and the loop keeps 45 degrees of phase margin while the panels' own lag is below it; the
#: smoke specimen's at 10 kPa: 0.4 ms against 4 ms at 20 Hz).
CYCLIC_LATERAL_CAP_FACTOR = 10.0
CYCLIC_LATERAL_INTEGRAL_RADIANS = 0.5

#: Samples of each cycle's first harmonic of the axial stress (the servo's cycle-by-cycle
#: correction) every this many steps: one sample per step cost 9 % of the cylinder's loading.
FOURIER_EVERY = 10

#: Largest lead ``w tau`` cycle 1's axial command may take from the stiffness probe's lag (a guard
#: against a probe that found almost no stiffness). 1 left the study's weak mode (35 Hz, specimen
#: f1 about 2.8 x f) 18 % short of its amplitude in cycle 1 (the lag sat at the cap); 1.5 and 2 both
#: gave 9.9 % (the probe's own lag, not the cap), and every later cycle is corrected from measurement.
LEAD_MAX = 2.0

#: The axial command's mean is corrected (docs/deck.md, "Axial command") only when the probe's lag
#: biases it by more than this fraction of the amplitude: below it (quasi-static loadings, about 1 %
#: at the diagnosis decks' 10 Hz) the measured cycle means would feed their noise back into the load,
#: which moved the twin-experiment diagnoses; above it (the study's 29/35 Hz modes: 12-24 %) it holds.
MEAN_COMMAND_MIN_BIAS = 0.02

#: LIGGGHTS refuses ``run N`` for N above its MAXSMALLINT ("Invalid run command N value").
MAX_RUN_STEPS = 2**31 - 1


#: The neighbour skin, in smallest particle radii. A thinner skin (0.1) made the loading cycle 4-8 %
#: cheaper, but the cylinder's specimens prepared with it held sigma3 less well: 0.76-0.96 % largest
#: error over the loading in three of five (seeds 1-5) against 0.30-0.47 % in all five at 0.5, with the
#: same deck otherwise (2026-12-16). A skin should only change the order of the sums; not adopted
#: until that is understood (docs/liggghts-notes.md, "Performance").
SKIN_FRACTION = 0.5


def preparation_inputs(inputs: DeckInputs) -> DeckInputs:
    """``inputs`` as the preparation runs them: every contact's ``kn``, ``kt`` times
    ``prep_stiffness_scale``, its dashpots times the scale's square root (the damping ratio kept)."""
    scale = inputs.prep_stiffness_scale
    if scale == 1.0:
        return inputs
    root = math.sqrt(scale)
    soft = {key: replace(p, kn_n_per_m=scale * p.kn_n_per_m, kt_n_per_m=scale * p.kt_n_per_m,
                         gamman=root * p.gamman, gammat=root * p.gammat) for key, p in inputs.contact.items()}
    return replace(inputs, contact=soft, prep_stiffness_scale=1.0)


def _skin_m(inputs: DeckInputs) -> float:
    return SKIN_FRACTION * min(min(pc.radii_m) for pc in inputs.particle_classes)


def _servos(inputs: DeckInputs) -> tuple[ServoGains, ServoGains]:
    """Axial and lateral servo gains: as given, else :func:`auto_servo_gains`."""
    s_min = min(inputs.sigma3_pa, inputs.sigma1_min_pa)
    axial = inputs.axial_servo or auto_servo_gains(inputs, inputs.wall_atom_type, s_min)
    lateral = inputs.lateral_servo or auto_servo_gains(inputs, inputs.panel_atom_type, inputs.sigma3_pa)
    return axial, lateral


def _wall_speeds(inputs: DeckInputs, axial: ServoGains, lateral: ServoGains,
                 schedule: AxialSchedule | None) -> list[tuple[str, float]]:
    """The top speeds of the walls: the platen's approach, both servos' ``vel_max``, a
    monotonic platen's constant speed and a scheduled loading's caps, m/s."""
    speeds = [("prep_approach_speed_m_s", inputs.prep_approach_speed_m_s),
              ("axial servo vel_max", axial.vel_max_m_s), ("lateral servo vel_max", lateral.vel_max_m_s)]
    if inputs.monotonic:
        speeds.append(("monotonic platen speed", inputs.axial_strain_rate_per_s * inputs.height_m))
    if schedule is not None:
        speeds += [("scheduled axial servo vel_max", schedule.vel_max_m_s),
                   ("cyclic lateral servo vel_max", cyclic_lateral_servo(inputs, lateral).vel_max_m_s)]
    return speeds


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
    servos = _servos(inputs)
    schedule = axial_schedule(inputs, servos[0], 1)
    name, speed = max(_wall_speeds(inputs, *servos, schedule), key=lambda item: item[1])
    by_speed = skin / (2 * speed)
    longest_run_s = max(1.0 / inputs.frequency_hz, prep_stage_time_s(inputs, *servos),
                        1e-3 / inputs.prep_approach_speed_m_s)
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
    axial, lateral = _servos(inputs)
    schedule = axial_schedule(inputs, axial, every)
    skin = _skin_m(inputs)
    # the preparation's contacts, gains and time step (the loading's unless prepared softer)
    prep = preparation_inputs(inputs)
    prep_axial, prep_lateral = _servos(prep)
    prep_dt = dt if prep is inputs else timestep_choice(prep).dt_s
    _check_wall_speeds(_wall_speeds(inputs, axial, lateral, schedule), skin, dt)
    stiffening = None
    if prep is not inputs:
        _check_wall_speeds(_wall_speeds(prep, prep_axial, prep_lateral, None), skin, prep_dt)
        stiffening = Stiffening(scale=inputs.prep_stiffness_scale, prep_dt_s=prep_dt, prep_axial_servo=prep_axial,
                                prep_lateral_servo=prep_lateral)
    ramp = spc // 2 if abs(inputs.sigma1_min_pa - inputs.sigma3_pa) > 1e-9 * inputs.sigma3_pa else 0
    chunk = max(1, round(prep_stage_time_s(prep, prep_axial, prep_lateral) / prep_dt / 4))
    approach_chunk = max(1, round(1e-3 / (inputs.prep_approach_speed_m_s * prep_dt)))
    return Plan(
        dt_s=dt, timestep=ts, steps_per_cycle=spc, history_every=every, ramp_steps=ramp,
        prep_compaction_chunks=max(4, math.ceil(
            (2.0 * (top_z - inputs.height_m) / prep_axial.vel_max_m_s + inputs.prep_compaction_time_s)
            / (chunk * prep_dt))),
        # a settling is one preparation stage; prepared softer, it runs at the loading's contacts and gains
        prep_chunk_steps=chunk,
        settle_steps=(max(1, round(prep_stage_time_s(inputs, axial, lateral) / dt)) if stiffening else 4 * chunk),
        probe_steps=max(1, spc // 4),
        approach_chunk_steps=approach_chunk,
        approach_chunks=max(1, math.ceil((top_z - 0.5 * inputs.height_m) / 1e-3)),
        radius_m=R, r_max_m=r_max, r_min_m=r_min, skin_m=skin, insertion_top_m=ins_top,
        geometry=geom, box=box, solid_volume_m3=vs, axial_servo=axial, lateral_servo=lateral,
        monotonic_servo=(ServoGains(kp=MONOTONIC_KP, vel_max_m_s=inputs.axial_strain_rate_per_s * inputs.height_m)
                         if inputs.monotonic else None),
        monotonic_force_n=(MONOTONIC_FORCE_FACTOR * inputs.sigma3_pa * math.pi * R ** 2 if inputs.monotonic
                           else None),
        monotonic_lateral_servo=monotonic_lateral_servo(inputs, lateral) if inputs.monotonic else None,
        axial_schedule=schedule,
        cyclic_lateral_servo=cyclic_lateral_servo(inputs, lateral) if schedule is not None else None,
        stiffening=stiffening,
    )


def _check_wall_speeds(speeds: list[tuple[str, float]], skin_m: float, dt_s: float) -> None:
    for name, speed in speeds:
        if speed >= skin_m / (2 * dt_s):
            raise ValueError(f"{name} {speed} m/s must stay below skin/(2 dt) = {skin_m / (2 * dt_s):.4g} m/s "
                             "(LIGGGHTS check)")


def axial_schedule(inputs: DeckInputs, axial: ServoGains, segment_steps: int) -> AxialSchedule | None:
    """The platen's gain schedule of a cyclic loading in the cylinder (the periodic cell keeps
    the constant gain: not measured there) whose ``sigma1_max /
    sigma1_min`` is at least :data:`AXIAL_SCHEDULE_MIN_RATIO`, else None.

    The reference stress is ``sigma1_min``, where the constant gains are at their damping limit
    (:func:`auto_servo_gains`); the speed cap is the constant servo's speed at relative error 1
    scaled to ``sigma1_max`` (``kp`` about 1 at the peak), so only a platen far from its target
    (out of contact) reaches it.
    """
    if (inputs.monotonic or inputs.cell != "cylinder"
            or inputs.sigma1_max_pa < AXIAL_SCHEDULE_MIN_RATIO * inputs.sigma1_min_pa):
        return None
    g = axial.kp * axial.vel_max_m_s
    vel_max = g * inputs.sigma1_max_pa / inputs.sigma1_min_pa
    amplitude = 0.5 * (inputs.sigma1_max_pa - inputs.sigma1_min_pa)
    return AxialSchedule(segment_steps=segment_steps, kp_per_pa=g / (vel_max * inputs.sigma1_min_pa),
                         vel_max_m_s=vel_max, reference_pa=inputs.sigma1_min_pa,
                         command_floor_pa=AXIAL_COMMAND_FLOOR * inputs.sigma1_min_pa,
                         command_amplitude_max_pa=math.hypot(1.0, LEAD_MAX) * amplitude)


def cyclic_lateral_servo(inputs: DeckInputs, lateral: ServoGains) -> ServoGains:
    """The panels' gains during a scheduled cyclic loading (:class:`AxialSchedule`): the same speed
    per relative error ``g = kp vel_max`` as the P servo, a speed cap
    :data:`CYCLIC_LATERAL_CAP_FACTOR` times higher, and an integral term of time
    :data:`CYCLIC_LATERAL_INTEGRAL_RADIANS` / (2 pi f).

    At its damping limit a P panel moves at most ``g`` (``vel_max = g``): the full-size ballast
    bulged 1.7 mm in the 25 ms of its first loading, about ``g``, and sigma3 rose to three times
    its target. The integral term lets the panel go faster than ``g`` where the error persists
    (a bulge at a steady speed) without raising the step-to-step gain that sets the limit.
    """
    kp = lateral.kp / CYCLIC_LATERAL_CAP_FACTOR
    integral_time_s = CYCLIC_LATERAL_INTEGRAL_RADIANS / (2.0 * math.pi * inputs.frequency_hz)
    return ServoGains(kp=kp, ki=kp / integral_time_s, kd=0.0,
                      vel_max_m_s=lateral.vel_max_m_s * CYCLIC_LATERAL_CAP_FACTOR)


def monotonic_lateral_servo(inputs: DeckInputs, lateral: ServoGains) -> ServoGains:
    """The panels' gains during a monotonic compression: the loading's P gains plus an integral
    term of integral time ``kp/ki`` = :data:`MONOTONIC_LATERAL_INTEGRAL_STRAIN` / strain rate (s)."""
    integral_time_s = MONOTONIC_LATERAL_INTEGRAL_STRAIN / inputs.axial_strain_rate_per_s
    return replace(lateral, ki=lateral.kp / integral_time_s)
