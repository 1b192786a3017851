"""Linear (Hooke) contact parameters from the study's Table 8.

The study calibrates, per contact pair, an effective modulus E*, a
stiffness ratio k* = kn/ks and a friction coefficient. For the linear
model the normal stiffness follows from the contact geometry::

    kn = A * E* / L,   A = pi * r**2
    ball-ball:   r = min(R1, R2),  L = R1 + R2
    ball-facet:  r = R1,           L = R1

and ks = kn / k*. LIGGGHTS ``hooke/stiffness`` takes kn and kt per pair
of atom types, so each atom type stands for one phase and one size class,
and the table is built from each type's representative radius.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .errors import InputError, plain, require_range

PHASES = ("soil", "stone", "wall")


@dataclass(frozen=True)
class PairProperties:
    """Calibrated properties of one contact pair (a row of Table 8)."""

    e_mpa: float
    k_ratio: float
    friction: float
    # the fraction of critical damping of the row's dashpots; None: the case's (srmgen.resolve.DAMPING_RATIO).
    # A wall row's damping bounds the stress servos' speed (srmgen.deckplan.auto_servo_gains)
    damping_ratio: float | None = None


TABLE8: dict[tuple[str, str], PairProperties] = {
    ("soil", "soil"): PairProperties(e_mpa=6.0, k_ratio=0.65, friction=0.65),
    ("soil", "stone"): PairProperties(e_mpa=10.0, k_ratio=3.0, friction=0.55),
    ("stone", "stone"): PairProperties(e_mpa=20.0, k_ratio=3.5, friction=0.4),
    ("soil", "wall"): PairProperties(e_mpa=6.0, k_ratio=0.5, friction=0.45),
    ("stone", "wall"): PairProperties(e_mpa=10.0, k_ratio=3.0, friction=0.3),
}


def with_rows(rows: dict, table: dict[tuple[str, str], PairProperties] = TABLE8
              ) -> dict[tuple[str, str], PairProperties]:
    """``table`` with a case's own rows put in (:attr:`srmgen.spec.CaseSpec.contact`).

    Parameters
    ----------
    rows : dict
        ``{"<phase>_<phase>": {"e_mpa" | "k_ratio" | "friction" | "damping_ratio": value}}``, checked by
        the spec;
        the keys a row leaves out keep ``table``'s values.
    table : dict, optional
        The table to start from (Table 8).

    Returns
    -------
    dict
        A new table; ``table`` itself is left as it is.
    """
    own = dict(table)
    for row, values in rows.items():
        key = pair_key(*row.split("_"))
        own[key] = replace(own[key], **values)
    return own


def pair_key(phase_1: str, phase_2: str) -> tuple[str, str]:
    """Table 8 key for two phases, in canonical order (soil < stone < wall)."""
    for phase in (phase_1, phase_2):
        if phase not in PHASES:
            raise InputError("phase", f"unknown phase {phase!r}", ", ".join(PHASES))
    key = tuple(sorted((phase_1, phase_2), key=PHASES.index))
    if key == ("wall", "wall"):
        raise InputError("phase", "walls do not contact walls", "soil, stone with any phase")
    return key  # type: ignore[return-value]


def normal_stiffness(e_mpa, radius_1_m, radius_2_m=None):
    """Normal stiffness kn = pi r^2 E* / L of a ball-ball or ball-facet contact.

    Parameters
    ----------
    e_mpa : float
        Effective modulus E*, MPa.
    radius_1_m, radius_2_m : float or ndarray
        Ball radii, m. ``radius_2_m=None`` means a ball-facet contact.

    Returns
    -------
    float or ndarray
        kn in N/m, broadcast over the radii.
    """
    r1 = _radii(radius_1_m)
    if radius_2_m is None:
        r, length = r1, r1
    else:
        r2 = _radii(radius_2_m)
        r, length = np.minimum(r1, r2), r1 + r2
    kn = math.pi * r**2 * e_mpa * 1e6 / length
    return float(kn) if kn.ndim == 0 else kn


def _radii(radius_m) -> np.ndarray:
    """Radii as an array, every one a finite number above 0 (NaN and inf refused too)."""
    r = np.asarray(radius_m, dtype=float)
    bad = ~(np.isfinite(r) & (r > 0))
    if np.any(bad):
        raise InputError("radius_m", f"radii must be positive, got {plain(r[bad].ravel()[0])}", "> 0, finite")
    return r


@dataclass(frozen=True)
class ContactLaw:
    """Parameters of one atom-type pair for LIGGGHTS ``hooke/stiffness``.

    ``gamman_per_s``/``gammat_per_s`` are viscous damping coefficients per
    unit effective mass (LIGGGHTS' default, ``absolute_damping off``).
    """

    kn_n_per_m: float
    kt_n_per_m: float
    gamman_per_s: float
    gammat_per_s: float
    friction: float


@dataclass(frozen=True)
class AtomType:
    """An atom type of the deck: a phase, a representative radius and density."""

    atom_type: int
    phase: str
    radius_m: float | None = None      # None for walls
    density_kg_m3: float | None = None


def sphere_mass_kg(radius_m, density_kg_m3):
    return 4.0 / 3.0 * math.pi * np.asarray(radius_m) ** 3 * density_kg_m3


def contact_law(kind_1: AtomType, kind_2: AtomType, damping_ratio: float = 0.3,
                table: dict[tuple[str, str], PairProperties] = TABLE8) -> ContactLaw:
    """Contact law between two atom types.

    Damping is given as a fraction of critical damping of the pair's
    normal spring, gamma = 2 zeta sqrt(kn / m_eff), so it stays the same
    fraction whatever the size class.
    """
    require_range("damping_ratio", damping_ratio, 0, 1)
    key = pair_key(kind_1.phase, kind_2.phase)
    props = table[key]
    if props.damping_ratio is not None:
        damping_ratio = props.damping_ratio
    balls = [k for k in (kind_1, kind_2) if k.phase != "wall"]
    for ball in balls:
        # a mass from a density <= 0 makes the damping sqrt(kn / m) undefined
        require_range("density_kg_m3", ball.density_kg_m3, 0, None, lo_open=True)
    if len(balls) == 2:
        kn = normal_stiffness(props.e_mpa, balls[0].radius_m, balls[1].radius_m)
        m1 = sphere_mass_kg(balls[0].radius_m, balls[0].density_kg_m3)
        m2 = sphere_mass_kg(balls[1].radius_m, balls[1].density_kg_m3)
        m_eff = m1 * m2 / (m1 + m2)
    else:
        kn = normal_stiffness(props.e_mpa, balls[0].radius_m)
        m_eff = sphere_mass_kg(balls[0].radius_m, balls[0].density_kg_m3)
    kt = kn / props.k_ratio
    gamma_n = 2.0 * damping_ratio * math.sqrt(kn / m_eff)
    gamma_t = 2.0 * damping_ratio * math.sqrt(kt / m_eff)
    return ContactLaw(kn, kt, gamma_n, gamma_t, props.friction)


def contact_table(types: list[AtomType], damping_ratio: float = 0.3,
                  table: dict[tuple[str, str], PairProperties] = TABLE8) -> dict[tuple[int, int], ContactLaw]:
    """Contact laws for every pair ``(i, j)``, ``i <= j``, of the given atom types.

    Wall-wall pairs are omitted; a deck writes a zero-stiffness placeholder
    for them because LIGGGHTS needs the full matrix.
    """
    ids = [t.atom_type for t in types]
    if sorted(ids) != list(range(1, len(ids) + 1)):
        raise InputError("atom_type", f"atom types {ids} are not consecutive from 1", "1, 2, ..., n")
    laws = {}
    for i, ti in enumerate(types):
        for tj in types[i:]:
            if ti.phase == "wall" and tj.phase == "wall":
                continue
            a, b = sorted((ti.atom_type, tj.atom_type))
            laws[(a, b)] = contact_law(ti, tj, damping_ratio, table)
    return laws
