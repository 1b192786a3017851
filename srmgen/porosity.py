"""Split of an initial porosity into stone and soil phases (the study's Tables 5-7).

The specimen of porosity ``n0`` holds solids of volume fraction ``1 - n0``;
a rock content ``R`` (percent of the solids, by mass, equal to the volume
share for one grain density) puts stone at volume fraction
``b = R/100 * (1 - n0)`` and soil at ``a = 1 - n0 - b``. Seen from each
phase alone, the stone skeleton has porosity ``1 - b`` and the soil
``1 - a``. Specimen preparation generates each phase at its own porosity.
"""
from __future__ import annotations

from dataclasses import dataclass

from .errors import require_range


@dataclass(frozen=True)
class PorositySplit:
    """Volume fractions (of the specimen volume) and phase porosities, all fractions."""

    n0: float
    rock_content_percent: float
    b: float
    a: float
    n_stone: float
    n_soil: float


def split(n0: float, rock_content_percent: float) -> PorositySplit:
    """Stone and soil volume fractions and phase porosities.

    Parameters
    ----------
    n0 : float
        Initial porosity of the specimen, fraction in (0, 1).
    rock_content_percent : float
        Mass share of particles above 5 mm in the solids, percent in [0, 100].
    """
    n0 = require_range("n0", n0, 0, 1, lo_open=True, hi_open=True)
    rock = require_range("rock_content", rock_content_percent, 0, 100)
    b = rock / 100.0 * (1.0 - n0)
    a = 1.0 - n0 - b
    return PorositySplit(n0=n0, rock_content_percent=rock, b=b, a=a, n_stone=1.0 - b, n_soil=1.0 - a)
