"""LIGGGHTS multisphere files and particle classes: sphere files, template reports, deck classes.

* Sphere files (the ``spheres file`` of ``fix particletemplate/multisphere``):
  :func:`template_text`, :func:`write_template`, :func:`read_template`, and
  the committed library in :data:`CLUMPS_DIR` (:func:`write_clump_library`).
* What LIGGGHTS reports of each template: :func:`parse_template_reports`.
* Deck classes: :func:`class_params` (``ParticleClass.params`` of the
  fragment ``templates/multisphere/particle_class.j2``), :func:`class_context`
  and :func:`fragment_environment` for stand-alone decks, and
  :func:`with_stone_clumps`, which turns a deck's stone classes into clumps
  of the committed stone templates (the effects ``real_shape`` and
  ``breakage``).

The clumps themselves (sphere fill of a mesh, mass properties) are
:mod:`srmgen.spherefill`; the lumpy soil clumps :mod:`srmgen.lumpysoil`.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, replace
from functools import cache
from pathlib import Path

import jinja2
import numpy as np
import trimesh

from .lumpysoil import lumpy_soil_clumps
from .spherefill import Clump, SphereFill, bounding_radius, fill, overlap_factor
from .templating import TEMPLATE_DIR, fmt

# Committed clump files and the sphere budget they were made with.
CLUMPS_DIR = TEMPLATE_DIR / "multisphere" / "clumps"
LIBRARY_SPHERES = 20
#: Spheres per stone of the committed overlapping fills (the coarser ones for cheaper clump models).
STONE_FILLS = (5, 10, LIBRARY_SPHERES)


def stone_glob(n_spheres: int = LIBRARY_SPHERES) -> str:
    """File pattern of the committed overlapping fills of the stone templates with ``n_spheres`` each."""
    return f"stone_*_n{n_spheres}.txt"


#: The overlapping fills of the stone templates in CLUMPS_DIR.
STONE_GLOB = stone_glob()


def template_text(clump: Clump, comment: str = "") -> str:
    """Contents of a ``particletemplate/multisphere`` sphere file.

    One ``x y z r`` line per sphere (the ``spheres file`` format of the
    LIGGGHTS manual), preceded by ``#`` comment lines.
    """
    lines = [f"# {line}" for line in comment.splitlines()]
    lines += [f"# {clump.n_spheres} spheres, x y z r in m (scale at use), overlapping={clump.overlapping}"]
    rows = np.column_stack([clump.centres_m, clump.radii_m])
    lines += [" ".join(f"{v:.9e}" for v in row) for row in rows]
    return "\n".join(lines) + "\n"


def fill_comment(fill: SphereFill) -> str:
    """Error report of a fill as comment text for its template file."""
    return (
        f"volume error {100 * fill.volume_error:+.2f} %, radius scale {fill.radius_scale:.4f}\n"
        f"principal moment errors % {np.array2string(100 * fill.moment_error, precision=2)}\n"
        f"surface deviation mean {fill.surface_mean_dev_m:.4g} m, max {fill.surface_max_dev_m:.4g} m"
    )


def write_template(clump: Clump, path: str | Path, comment: str | None = None) -> Path:
    """Write a clump as a LIGGGHTS multisphere sphere file.

    Parameters
    ----------
    clump : Clump or SphereFill
    path : str or Path
    comment : str, optional
        Header text; defaults to the fill's error report for a SphereFill.
    """
    if comment is None:
        comment = fill_comment(clump) if isinstance(clump, SphereFill) else ""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(template_text(clump, comment))
    return path


def read_template(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Read a sphere file back: centres (n, 3) and radii (n,), in file units."""
    data = np.loadtxt(path, comments="#", ndmin=2)
    return data[:, :3], data[:, 3]


def class_params(clumps: list[Clump], files: list[str], diameters_m: list[float],
                 first_ms_type: int = 1, ntry: int = 200000,
                 define_integrator: bool = True, overlap_factors: list[float] | None = None) -> dict:
    """``ParticleClass.params`` of a multisphere class for the deck fragment.

    Parameters
    ----------
    clumps : list of Clump
        Unit clumps (equivalent diameter 1), one per template entry.
    files : list of str
        Path of each clump's sphere file as the deck will see it.
    diameters_m : list of float
        Equivalent diameter (m) each entry is scaled to.
    first_ms_type : int
        Multisphere type of the first entry; types must run 1..N over all
        multisphere classes of a deck.
    ntry : int
        Monte Carlo points for LIGGGHTS' mass and inertia integration.
    define_integrator : bool
        Whether this class's fragment declares the (single) fix multisphere.
    overlap_factors : list of float, optional
        Each clump's :func:`overlap_factor`, when the caller has them (a third of a second each).

    Returns
    -------
    dict
        ``templates`` (list of dicts file, nspheres, scale, ms_type),
        ``ntry``, ``overlap_factor``, ``define_integrator``,
        ``bounding_radii_m`` (the ``ParticleClass.radii_m`` to use) and
        ``volumes_m3`` (union volume of each entry at its size).
    """
    if not (len(clumps) == len(files) == len(diameters_m)) or not clumps:
        raise ValueError("clumps, files, diameters_m: need equal, non-zero lengths")
    if first_ms_type < 1:
        raise ValueError(f"first_ms_type must be >= 1, got {first_ms_type}")
    if min(diameters_m) <= 0:
        raise ValueError("diameters_m must be positive")
    factors = overlap_factors or [overlap_factor(c) for c in clumps]
    unit_volumes = [f * float(np.sum(4.0 / 3.0 * np.pi * c.radii_m**3)) for f, c in zip(factors, clumps)]
    return {
        "templates": [
            {"file": f, "nspheres": c.n_spheres, "scale": d, "ms_type": first_ms_type + k}
            for k, (c, f, d) in enumerate(zip(clumps, files, diameters_m))
        ],
        "ntry": int(ntry),
        "overlap_factor": float(np.mean(factors)),
        "define_integrator": bool(define_integrator),
        "bounding_radii_m": [bounding_radius(c) * d for c, d in zip(clumps, diameters_m)],
        "volumes_m3": [v * d**3 for v, d in zip(unit_volumes, diameters_m)],
    }


def write_clump_library(stones: list[trimesh.Trimesh], names: list[str],
                        directory: str | Path = CLUMPS_DIR,
                        n_spheres: int = LIBRARY_SPHERES) -> list[SphereFill]:
    """Write the sphere files of the stone templates and of the lumpy soil.

    Files: ``<name>_n<N>.txt`` (overlapping fill, also at every other size of
    STONE_FILLS), ``<name>_n<N>_disjoint.txt`` (non-overlapping) for every stone,
    and ``lump_<k>.txt`` for the lumpy soil clumps of k = 2, 3, 4 spheres.

    Returns
    -------
    list of SphereFill
        The overlapping fills, in stone order.
    """
    directory = Path(directory)
    fills = []
    for mesh, name in zip(stones, names):
        fills.append(fill(mesh, n_spheres))
        write_template(fills[-1], directory / f"{name}_n{n_spheres}.txt")
        write_template(fill(mesh, n_spheres, overlapping=False), directory / f"{name}_n{n_spheres}_disjoint.txt")
        for coarser in (k for k in STONE_FILLS if k != n_spheres):
            write_template(fill(mesh, coarser), directory / f"{name}_n{coarser}.txt")
    for lump in lumpy_soil_clumps():
        write_template(lump, directory / f"lump_{lump.n_spheres}.txt",
                       comment="lumpy soil clump (2.5-5 mm), equivalent diameter 1 m")
    return fills


@dataclass(frozen=True)
class LiggghtsTemplateReport:
    """What LIGGGHTS logs after creating a multisphere template (SI units).

    Attributes
    ----------
    mass_kg : float
    bounding_radius_m, equivalent_radius_m : float
    principal_kg_m2 : ndarray, shape (3,)
        Principal moments of inertia, ascending.
    """

    mass_kg: float
    bounding_radius_m: float
    equivalent_radius_m: float
    principal_kg_m2: np.ndarray

    @property
    def volume_m3(self) -> float:
        return 4.0 / 3.0 * np.pi * self.equivalent_radius_m**3


_NUM = r"([-+0-9.eE]+)"
_REPORT_RE = re.compile(
    r"Finished calculating properties of template\s+mass = " + _NUM
    + r", radius of bounding sphere = " + _NUM + r", radius of equivalent sphere = " + _NUM
    + r".*?Principal moments of inertia_: " + _NUM + r", " + _NUM + r", " + _NUM,
    re.S,
)


def parse_template_reports(log_text: str) -> list[LiggghtsTemplateReport]:
    """All multisphere template reports in a LIGGGHTS log, in creation order."""
    return [
        LiggghtsTemplateReport(float(m[0]), float(m[1]), float(m[2]),
                               np.sort(np.array([float(v) for v in m[3:6]])))
        for m in _REPORT_RE.findall(log_text)
    ]


def class_context(name: str, atom_type: int, density_kg_m3: float, clumps: list[Clump],
                  files: list[str], diameters_m: list[float], mass_fractions: list[float],
                  seeds: list[int], cumulative_count: int, first_ms_type: int = 1,
                  define_integrator: bool = True, ntry: int = 200000) -> dict:
    """Render context ``pc`` of one multisphere class for a stand-alone deck.

    Shaped like the class context of :mod:`srmgen.deck` (which builds its
    own), so the fragment ``templates/multisphere/particle_class.j2`` renders
    the same in both. ``seeds`` are len(files) + 2 distinct primes > 10000.
    """
    if len(seeds) != len(files) + 2:
        raise ValueError(f"seeds: need {len(files) + 2} primes, got {len(seeds)}")
    return {
        "name": name, "type": atom_type, "density": density_kg_m3, "seeds": list(seeds),
        "use_number_fractions": False, "mass_fractions": list(mass_fractions),
        "number_fractions": list(mass_fractions), "cumulative_count": cumulative_count,
        "params": class_params(clumps, files, diameters_m, first_ms_type=first_ms_type,
                               ntry=ntry, define_integrator=define_integrator),
    }


def fragment_environment(*extra_dirs: str | Path) -> jinja2.Environment:
    """Jinja2 environment that finds ``multisphere/particle_class.j2``.

    Searches ``templates/`` and then ``extra_dirs``; provides the number
    filter ``g`` the fragment uses.
    """
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader([str(TEMPLATE_DIR), *map(str, extra_dirs)]),
        undefined=jinja2.StrictUndefined, trim_blocks=True, lstrip_blocks=True,
        keep_trailing_newline=True,
    )
    env.filters["g"] = fmt
    return env


@cache
def stone_clumps(n: int, pattern: str = STONE_GLOB, overlapping: bool = True
                 ) -> tuple[tuple[str, ...], tuple[Clump, ...]]:
    """The first ``n`` committed clump files matching ``pattern``: their names and their clumps (m, unit size)."""
    files = sorted(CLUMPS_DIR.glob(pattern))[:n]
    clumps = tuple(Clump(*read_template(f), overlapping=overlapping) for f in files)
    return tuple(f.name for f in files), clumps


@cache
def stone_overlap_factors(n: int, pattern: str = STONE_GLOB, overlapping: bool = True) -> tuple[float, ...]:
    """:func:`overlap_factor` of each of :func:`stone_clumps`' clumps, once per process (every stone
    class of every case uses them)."""
    return tuple(overlap_factor(c) for c in stone_clumps(n, pattern, overlapping)[1])


#: The committed lumpy-soil clumps (2, 3 and 4 spheres, :func:`srmgen.lumpysoil.lumpy_soil_clumps`).
LUMP_GLOB = "lump_*.txt"


def with_stone_clumps(inputs, n: int, pattern: str = STONE_GLOB, overlapping: bool = True,
                      size_factors=None, extra_params=None, integrator_on_last: bool = False):
    """Every stone class as multisphere clumps of the first ``n`` templates matching ``pattern``.

    ``size_factors`` (one per template, default 1) scale each clump's
    equivalent diameter; ``extra_params`` is merged into every stone class's
    params; the one fix multisphere is declared with the first stone class,
    or with the last when ``integrator_on_last`` (after every class's own
    fixes).
    """
    return _with_clumps(inputs, lambda pc: pc.phase == "stone", n, pattern, overlapping, size_factors,
                        extra_params, integrator_on_last)


def with_lumpy_clumps(inputs):
    """Every lumpy-soil class (the study's 2.5-5 mm soil, ``ParticleClass.shape == "lumpy"``) as
    clumps of the three committed lumps of 2, 3 and 4 spheres in equal numbers, after any clump
    classes already there (one fix multisphere for all)."""
    return _with_clumps(inputs, lambda pc: pc.shape == "lumpy" and pc.kind == "sphere", 3, LUMP_GLOB)


def _with_clumps(inputs, selected, n: int, pattern: str, overlapping: bool = True, size_factors=None,
                 extra_params=None, integrator_on_last: bool = False):
    """The classes ``selected(pc)`` picks as clumps of the first ``n`` templates matching ``pattern``,
    their multisphere types after those of the clump classes already there; the fix multisphere
    goes with the first (``integrator_on_last``: the last) of them unless a class declares it."""
    names, clumps = stone_clumps(n, pattern, overlapping)
    files = [f"templates/{name}" for name in names]
    factors = list(size_factors or [1.0] * len(clumps))
    chosen = [k for k, pc in enumerate(inputs.particle_classes) if selected(pc)]
    if not chosen:
        return inputs
    earlier = [pc for pc in inputs.particle_classes if pc.kind == "multisphere"]
    owner = None if any(pc.params["define_integrator"] for pc in earlier) else \
        chosen[-1] if integrator_on_last else chosen[0]
    classes, ms_type = [], 1 + sum(len(pc.params["templates"]) for pc in earlier)
    for k, pc in enumerate(inputs.particle_classes):
        if k not in chosen:
            classes.append(pc)
            continue
        diameter_m = 2.0 * max(pc.radii_m)
        shape = class_params(list(clumps), files, [diameter_m * f for f in factors],
                             first_ms_type=ms_type, define_integrator=k == owner,
                             overlap_factors=list(stone_overlap_factors(n, pattern, overlapping)))
        shape.update(extra_params or {})
        classes.append(replace(pc, kind="multisphere", radii_m=tuple(shape["bounding_radii_m"]),
                               number_fractions=(1.0 / len(clumps),) * len(clumps), mass_fractions=None,
                               params=shape))
        ms_type += len(clumps)
    return replace(inputs, particle_classes=tuple(classes))
