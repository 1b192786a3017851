"""The contact check deck: single loaded contacts with a deck's contact model.

:func:`write_contact_check` writes ``in.contact_check`` and
``meshes/floor.stl``: each :class:`ContactProbe` is one contact (two spheres,
or a sphere on the floor) loaded by a constant force, rendered by
``templates/triaxial/contact_check.j2`` with the same ``contact.j2`` macros
and contact tables as the triaxial deck, so a run measures the overlaps and
forces the triaxial cell's contacts have (docs/deck.md, docs/liggghts-notes.md).
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Sequence

import numpy as np

from . import runfolder, walls
from .deck import contact_context
from .deckinputs import DeckInputs
from .deckplan import timestep_choice
from .templating import environment
from .timestep import choose_timestep, sphere_mass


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
        **contact_context(inputs), absolute_damping=inputs.absolute_damping, box=box,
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
    (out / runfolder.MESHES_DIR).mkdir(parents=True, exist_ok=True)
    text, stl = render_contact_check(inputs, probes, steps)
    (out / runfolder.MESHES_DIR / "floor.stl").write_text(stl, encoding="ascii")
    deck = out / "in.contact_check"
    deck.write_text(text, encoding="ascii")
    return deck
