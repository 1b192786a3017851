"""Deck writer for the dynamic triaxial cell.

:func:`write_deck` renders the Jinja2 templates of ``templates/triaxial/``
for a :class:`~srmgen.deckinputs.DeckInputs` into ``in.triaxial`` and writes
the cell meshes to ``meshes/*.stl``.  All LIGGGHTS syntax lives in the
templates; the numbers they need (geometry, time step, step counts, servo
targets) are :func:`srmgen.deckplan.plan`'s, formatted with a fixed format,
so rendering the same inputs twice gives byte-identical files.

Particle classes
----------------
Each entry of ``DeckInputs.particle_classes`` is rendered by the template
fragment of its kind (:data:`srmgen.particlekinds.PARTICLE_KINDS`, e.g.
``templates/triaxial/particles/sphere.j2``).  A fragment defines four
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

import hashlib
import math
from dataclasses import replace
from pathlib import Path
from typing import Callable

from . import runfolder, walls
from .deckinputs import DeckInputs, ParticleClass
from .deckplan import FOURIER_EVERY, LEAD_MAX, MEAN_COMMAND_MIN_BIAS, Plan, plan, preparation_inputs
from .effects import HOOKS
from .particlekinds import PARTICLE_KINDS
from .templating import environment

DECK_NAME = "in.triaxial"
#: The line of both cells' decks where the preparation ends and the loading begins.
PREPARATION_END = "# " + "=" * 68 + " loading"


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


#: The order in which LIGGGHTS' pair gran reads the sub-models after ``model`` and ``tangential``
#: (pair_gran_base.h: "Unknown argument or wrong keyword order" otherwise): effects add theirs in
#: any order, so rolling resistance and cohesion together once failed at the first step.
PAIR_MODEL_ORDER = ("cohesion", "rolling_friction", "surface")


def _pair_model_rank(fragment: str) -> int:
    word = fragment.split()[0] if fragment.split() else ""
    return PAIR_MODEL_ORDER.index(word) if word in PAIR_MODEL_ORDER else len(PAIR_MODEL_ORDER)


def contact_context(inputs: DeckInputs) -> dict:
    """Template variables of ``inputs``' contact model (``contact.j2``): the per-type-pair tables
    (row-major over all ``n_types``), the effects' texts per hook and the pair style's extra words."""
    n = inputs.n_types

    def table(attr: str) -> list[float]:
        return [getattr(inputs.contact_pair(i, j), attr) for i in range(1, n + 1) for j in range(1, n + 1)]

    hooks = {h: [e.text.rstrip("\n") for e in inputs.effects if e.hook == h] for h in HOOKS}
    hooks["pair_model"].sort(key=_pair_model_rank)
    return {
        "n_types": n, "kn": table("kn_n_per_m"), "kt": table("kt_n_per_m"), "gamman": table("gamman"),
        "gammat": table("gammat"), "friction": table("friction"), "hooks": hooks,
        "pair_model_extra": " ".join(hooks["pair_model"]), "pair_normal_model": inputs.pair_normal_model,
    }


def render_bare(inputs: DeckInputs, restart: str, steps: int) -> str:
    """Benchmark reference deck: the particles of ``restart`` with the same
    contact model and nothing else (templates/triaxial/bare.j2)."""
    return environment().get_template("bare.j2").render(inp=inputs, P=plan(inputs), restart=restart,
                                                 steps=steps, **contact_context(inputs))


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
        **contact_context(inputs),
        "inp": inputs, "plan": p, "classes": classes, "panels": panels,
        "pairs": [(i, j) for i in range(1, n + 1) for j in range(1, n + 1)],
        "kinds": {pc.kind: PARTICLE_KINDS[pc.kind].template for pc in inputs.particle_classes},
        "chord_factor": 2.0 * math.sin(math.pi / g.n_panels),
        "sector_area_factor": math.pi / g.n_panels,
        "fourier_every": FOURIER_EVERY,
        "lead_max": LEAD_MAX,
        "mean_min_bias": MEAN_COMMAND_MIN_BIAS,
        "hist": history_columns(g.n_panels),
        "dump_cycle_condition": " || ".join(f"${{c}} == {c}" for c in sorted(set(inputs.dump_cycles))),
        "snapshot_condition": snapshot_condition(inputs),
        # the softer contacts of a preparation at prep_stiffness_scale below 1
        "prep": contact_context(preparation_inputs(inputs)) if p.stiffening else None,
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


def preparation_key(inputs: DeckInputs) -> str:
    """What makes a deck's prepared specimen, as a short hash: two decks with the same key prepare the
    same packing, so one's cycle-0 restart can start the other's loading (:func:`srmgen.run.load_packing`).

    The deck up to :data:`PREPARATION_END` under one name (a variant's name is not part of its packing),
    the particle classes (the clump files the deck reads) and the cycle count (which sets the files' tags).
    """
    text = deck_text(replace(inputs, name="packing"))
    head, found, _ = text.partition(PREPARATION_END)
    if not found:
        raise ValueError(f"the deck has no {PREPARATION_END!r} line")
    key = f"{head}\n{inputs.particle_classes!r}\ncycles {inputs.cycles}"
    return hashlib.sha256(key.encode()).hexdigest()[:16]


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
    paths = [deck] + walls.write_cell(p.geometry, out / runfolder.MESHES_DIR)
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
