"""How often a diagnosis' stated confidence was right: the accuracy benchmark's reliability table.

``benchmarks/bench_diagnose_accuracy.py`` diagnoses twin cases whose truth is known and scores
each verdict (:func:`is_right`); :func:`table` bins the verdicts by their stated confidence and
counts the right ones. The table pooled over the benchmark's draws
(``srmgen/data/diagnose_reliability.json``, written by ``benchmarks/pool_reliability.py`` with its
provenance) is what a diagnosis quotes beside its own confidence: the stated confidence is the
posterior of the models weighed, the measured one how often such statements held on cases like
the benchmark's. Neither replaces the other; on cases unlike the benchmark's (another specimen,
other candidates) only the first is about the case at hand.
"""
from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from scipy import stats

#: Bin edges of stated confidence; the last bin holds 1.
BINS = (0.0, 0.5, 0.75, 0.9, 0.97, 1.0)
#: Probability of the interval quoted around a bin's hit rate.
INTERVAL = 0.9


def is_right(verdicts, truth, resolvable_truth) -> bool:
    """Whether a verdict is right: every effect acting at a resolvable strength is named, and
    nothing named is absent (an effect acting below its resolvable range may be named or not:
    ``none`` is a right answer for a strength the method calls unresolvable)."""
    return set(resolvable_truth) <= set(verdicts) <= set(truth)


@dataclass(frozen=True)
class Bin:
    """Verdicts whose stated confidence lies in ``[lo, hi)`` (``hi = 1``: up to 1 inclusive)."""

    lo: float
    hi: float
    verdicts: int
    right: int
    stated: float           # mean stated confidence of the bin's verdicts

    @property
    def hit_rate(self) -> float:
        return self.right / self.verdicts

    def interval(self, level: float = INTERVAL) -> tuple[float, float]:
        """Jeffreys interval of the hit rate (Beta(right + 1/2, wrong + 1/2) quantiles; 0 and 1 at
        the ends where every verdict was right or every one wrong)."""
        a, b = self.right + 0.5, self.verdicts - self.right + 0.5
        tail = 0.5 * (1.0 - level)
        lo = 0.0 if self.right == 0 else float(stats.beta.ppf(tail, a, b))
        hi = 1.0 if self.right == self.verdicts else float(stats.beta.ppf(1.0 - tail, a, b))
        return lo, hi

    def contains(self, confidence: float) -> bool:
        return self.lo <= confidence < self.hi or (self.hi == BINS[-1] and confidence == self.hi)

    def label(self) -> str:
        return f"{100 * self.lo:.0f}-{100 * self.hi:.0f} %"


def table(rows, edges=BINS) -> tuple[Bin, ...]:
    """The reliability table of scored verdicts.

    Parameters
    ----------
    rows : iterable of dict
        Each with ``confidence`` (stated, 0..1) and ``right`` (bool).
    edges : sequence of float
        Bin edges, increasing from 0 to 1.

    Returns
    -------
    tuple of Bin
        The bins that hold a verdict, in increasing confidence.
    """
    rows = list(rows)
    conf = np.array([r["confidence"] for r in rows], dtype=float)
    right = np.array([bool(r["right"]) for r in rows])
    # the last bin is closed at 1: np.digitize puts 1.0 past the last edge otherwise
    index = np.minimum(np.digitize(conf, edges[1:-1], right=False), len(edges) - 2)
    out = []
    for k in range(len(edges) - 1):
        inside = index == k
        if inside.any():
            out.append(Bin(float(edges[k]), float(edges[k + 1]), int(inside.sum()), int(right[inside].sum()),
                           float(conf[inside].mean())))
    return tuple(out)


@dataclass(frozen=True)
class Measured:
    """A pooled reliability table with where it was measured."""

    bins: tuple[Bin, ...]
    provenance: dict

    def bin_for(self, confidence: float) -> Bin | None:
        return next((b for b in self.bins if b.contains(confidence)), None)

    def to_json(self) -> dict:
        return {"provenance": self.provenance, "bins": [asdict(b) for b in self.bins]}

    @classmethod
    def from_json(cls, data: dict) -> Measured:
        return cls(tuple(Bin(**b) for b in data["bins"]), data["provenance"])


def load(path: str | Path) -> Measured | None:
    """The table at ``path``, None where there is none (a checkout without the benchmark's file)."""
    path = Path(path)
    return Measured.from_json(json.loads(path.read_text())) if path.exists() else None


def held_out(draws: dict[str, list[dict]], edges=BINS) -> list[dict]:
    """Each draw's verdicts with the hit rate the other draws measured for their bin as their
    confidence: how the pooled table would have served a draw it had not seen.

    Parameters
    ----------
    draws : dict of str to list of dict
        Scored verdicts (``confidence``, ``right``) per benchmark draw.

    Returns
    -------
    list of dict
        Every verdict with ``confidence`` replaced by the held-out hit rate (Jeffreys mean where
        the others have no verdict in its bin: 1/2) and ``stated`` keeping its own.
    """
    out = []
    for name, rows in draws.items():
        others = Measured(table([r for k, v in draws.items() if k != name for r in v], edges), {})
        for r in rows:
            b = others.bin_for(r["confidence"])
            rate = 0.5 if b is None else (b.right + 0.5) / (b.verdicts + 1.0)
            out.append({**r, "stated": r["confidence"], "confidence": rate})
    return out
