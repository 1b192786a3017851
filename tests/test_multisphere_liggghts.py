"""Multisphere clumps checked in the real LIGGGHTS binary.

1. LIGGGHTS' own Monte Carlo mass, volume and principal moments of every
   shipped clump file (the stone fills at 5, 10 and 20 spheres too) agree with srmgen's union integration within 2 %.
2. Stones, lumpy-soil clumps and free spheres settle on 2 ranks with no
   lost atoms; every body is rigid and has exactly its template's geometry.
"""
from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.distance import pdist

from srmgen import liggghts, multisphere, shapes, spherefill
from srmgen.deck import _seed_stream

pytestmark = pytest.mark.liggghts      # every test here runs the LIGGGHTS binary

DECKS = Path(__file__).parent / "decks"
DENSITY = 2650.0
STONE_D_M = 0.010
LUMP_D_M = 0.004


def render(name: str, **variables) -> str:
    return multisphere.fragment_environment(DECKS).get_template(name).render(**variables)


def class_context(name, atom_type, files, diameters_m, fractions, seeds, first_ms_type,
                  define_integrator, cumulative_count=0):
    clumps = [spherefill.Clump(*multisphere.read_template(f), overlapping=True) for f in files]
    pc = multisphere.class_context(name, atom_type, DENSITY, clumps, [Path(f).name for f in files],
                                   diameters_m, fractions, [seeds() for _ in range(len(files) + 2)],
                                   cumulative_count, first_ms_type, define_integrator)
    return pc, clumps


def run_deck(tmp_path: Path, name: str, files, np_: int, **variables):
    for f in files:
        shutil.copy(f, tmp_path / Path(f).name)
    deck = tmp_path / name.removesuffix(".j2")
    deck.write_text(render(name, **variables))
    done = liggghts.run(deck, cwd=tmp_path, np=np_, timeout_s=300)
    assert done.ok, done.output[-3000:]
    return done


def read_dump(path: Path) -> np.ndarray:
    """First snapshot of a dump: columns id type mol x y z radius, sorted by id."""
    n_atoms = int(path.read_text().split("\n", 4)[3])
    data = np.loadtxt(path, skiprows=9, max_rows=n_atoms, ndmin=2)
    return data[np.argsort(data[:, 0])]


STONE_FILES = [multisphere.CLUMPS_DIR / f"{shapes.template_name(i)}_n{k}.txt"
               for k in multisphere.STONE_FILLS for i in range(shapes.N_TEMPLATES)]
DISJOINT_FILE = multisphere.CLUMPS_DIR / f"{shapes.template_name(0)}_n{multisphere.LIBRARY_SPHERES}_disjoint.txt"
LUMP_FILES = [multisphere.CLUMPS_DIR / f"lump_{k}.txt" for k in (2, 3, 4)]


def test_liggghts_template_mass_and_inertia_match_converter(tmp_path):
    seeds = _seed_stream(3)
    files = STONE_FILES + [DISJOINT_FILE] + LUMP_FILES
    diameters = [STONE_D_M] * (len(STONE_FILES) + 1) + [LUMP_D_M] * len(LUMP_FILES)
    pc, clumps = class_context("all_clumps", 1, files, diameters, [1.0 / len(files)] * len(files),
                               seeds, 1, False)
    run_deck(tmp_path, "shapes_templates.in.j2", files, 1, classes=[pc])
    reports = multisphere.parse_template_reports((tmp_path / "log.liggghts").read_text(errors="replace"))
    assert len(reports) == len(files)
    for clump, d, rep in zip(clumps, diameters, reports):
        mine = spherefill.union_mass_properties(clump.centres_m * d, clump.radii_m * d,
                                                 d / spherefill.INTEGRATION_RESOLUTION)
        assert rep.volume_m3 == pytest.approx(mine.volume_m3, rel=0.02)
        assert rep.mass_kg == pytest.approx(DENSITY * mine.volume_m3, rel=0.02)
        np.testing.assert_allclose(rep.principal_kg_m2, DENSITY * mine.principal_m5, rtol=0.02)
        # a bounding sphere is at least half as wide as the clump's widest chord
        c, r = clump.centres_m * d, clump.radii_m * d
        reach = np.linalg.norm(c[:, None] - c[None], axis=2) + r[:, None] + r[None]
        assert rep.bounding_radius_m >= 0.5 * reach.max() * (1 - 1e-6)


def test_clumps_and_spheres_settle_rigidly_on_two_ranks(tmp_path):
    seeds = _seed_stream(11)
    n_stones, n_lumps, n_free = 12, 16, 120
    stone_files = [f for f in STONE_FILES if f.name.endswith(f"_n{multisphere.LIBRARY_SPHERES}.txt")][:3]
    stones, stone_clumps = class_context("stone", 1, stone_files, [STONE_D_M] * 3, [0.4, 0.3, 0.3],
                                         seeds, 1, True, cumulative_count=n_stones)
    lumps, lump_clumps = class_context("lump", 2, LUMP_FILES, [LUMP_D_M] * 3, [0.3, 0.3, 0.4],
                                       seeds, 4, False, cumulative_count=n_stones + n_lumps)
    free = {"seeds": [seeds() for _ in range(3)], "density": DENSITY, "radius_m": 0.0012,
            "cumulative_count": n_stones + n_lumps + n_free}
    done = run_deck(tmp_path, "shapes_settle.in.j2", stone_files + LUMP_FILES, 2,
                    classes=[stones, lumps], free=free, processors="2 1 1",
                    box_m=(0.08, 0.04, 0.08), margin_m=0.008, skin_m=0.001,
                    kn_n_per_m=2.0e4, gamman=50.0, dt_s=1.0e-5, steps=12000)
    start, end = read_dump(tmp_path / "dump_start.txt"), read_dump(tmp_path / "dump_end.txt")

    # no lost atoms: the same ids at start and end (thermo_modify lost error also aborts)
    np.testing.assert_array_equal(start[:, 0], end[:, 0])
    mol = end[:, 2].astype(int)
    bodies = np.unique(mol[mol >= 0])
    assert len(bodies) == n_stones + n_lumps
    assert np.count_nonzero(mol < 0) == n_free
    np.testing.assert_array_equal(start[:, 2], end[:, 2])

    for body in bodies:
        rows = mol == body
        d_start, d_end = pdist(start[rows, 3:6]), pdist(end[rows, 3:6])
        # rigid: dump precision is 6 significant digits of ~0.05 m coordinates
        assert np.max(np.abs(d_end - d_start)) < 2e-6
        # ... and exactly the template geometry, scaled
        n = int(rows.sum())
        diameter = STONE_D_M if n == multisphere.LIBRARY_SPHERES else LUMP_D_M
        candidates = [c for c in stone_clumps + lump_clumps if c.n_spheres == n]
        assert any(np.allclose(np.sort(d_end), np.sort(pdist(c.centres_m * diameter)), atol=3e-6)
                   for c in candidates)

    # everything fell and came to rest inside the box, above the floor
    assert np.mean(end[:, 5]) < np.mean(start[:, 5]) - 0.01
    assert np.min(end[:, 5] - end[:, 6]) > -0.1 * end[:, 6].max()
    counts = liggghts_atoms(done.output)
    assert len(counts) > 4 and set(counts) == {len(end)}

    # solid volume of the fragment: sphere volumes times the union/sum factor
    solid = dict(line.split()[1:3] for line in done.output.splitlines() if line.startswith("SOLID "))
    lump_volume = np.mean([spherefill.union_mass_properties(c.centres_m, c.radii_m, 0.01).volume_m3
                           for c in lump_clumps]) * LUMP_D_M**3
    assert float(solid["lump"]) == pytest.approx(n_lumps * lump_volume, rel=0.05)
    assert float(solid["stone"]) == pytest.approx(n_stones * np.pi / 6 * STONE_D_M**3, rel=0.02)


def liggghts_atoms(output: str) -> list[int]:
    """Atom counts of the thermo lines after insertion (columns: step atoms ...)."""
    counts = []
    for line in output.splitlines():
        parts = line.split()
        if len(parts) >= 3 and parts[0].isdigit() and parts[1].isdigit() and int(parts[0]) > 0:
            counts.append(int(parts[1]))
    return counts
