"""Helpers shared by the post-processing tests: render a deck from
``tests/decks/post_*.in.j2`` and run it with the real LIGGGHTS binary.

No tests live here; the module only gathers what the test_post_* files share.
"""
from __future__ import annotations

from pathlib import Path

import jinja2
import numpy as np
import trimesh

from post.readers import local_column_names
from srmgen import liggghts

DECKS = Path(__file__).parent / "decks"
#: compute pair/gran/local keywords used by srmgen's decks (22 columns).
STANDARD_KEYWORDS = ["pos", "id", "force", "force_normal", "force_tangential", "contactPoint", "delta"]


def run_deck(template: str, workdir: Path, np_ranks: int = 2, **params) -> liggghts.Completed:
    """Render ``tests/decks/<template>`` into ``workdir/in.deck`` and run it; fail on error."""
    env = jinja2.Environment(loader=jinja2.FileSystemLoader(DECKS), undefined=jinja2.StrictUndefined,
                             keep_trailing_newline=True)
    params.setdefault("keywords", STANDARD_KEYWORDS)
    params.setdefault("ncols", len(local_column_names(params["keywords"])))
    deck = workdir / "in.deck"
    deck.write_text(env.get_template(template).render(**params))
    done = liggghts.run(deck, workdir, np=np_ranks, timeout_s=120)
    assert done.ok, "\n".join(done.error_lines) or done.output[-2000:]
    return done


def write_plate(path: Path, z: float, lo: float, hi: float, normal_up: bool) -> None:
    """Write a square two-triangle ASCII STL plate at height ``z``."""
    vertices = np.array([[lo, lo, z], [hi, lo, z], [hi, hi, z], [lo, hi, z]])
    faces = np.array([[0, 1, 2], [0, 2, 3]]) if normal_up else np.array([[0, 2, 1], [0, 3, 2]])
    trimesh.Trimesh(vertices, faces, process=False).export(path, file_type="stl_ascii")
