"""Compaction advice from campaigns: which roller mode compacts a soil-rock mixture in fewer cycles.

The study's practical conclusion (its section 6.4) asked of measured campaigns: for a rock content
R and an initial porosity n0, each roller mode's porosity after the campaign's cycles and the
cycles it needs to reach a target porosity, mean +- sd over seeds, interpolated bilinearly
between the campaign points that surround (R, n0). A query outside the points a mode was run at
is refused (one line naming the field and the covered range): the advice never extrapolates.

The points are the roller-mode runs of one or more campaign records (:mod:`post.trends` reads
them); the campaign's n0 is the *target* porosity of the preparation, as the study's tables give
it (the achieved porosity is reported beside it).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from srmgen.errors import InputError

from .trends import RESOLVED, Run, Stat


@dataclass(frozen=True)
class ModeAdvice:
    """One mode's answer at the query point.

    ``final_porosity`` is at ``cycles`` (the last cycle every run reached); ``cycles_to_target``
    is None without a target, or when the target was not reached at every surrounding point
    (``reached`` says at how many of them it was).
    """

    mode: str
    cycles: int
    final_porosity_mean: float
    final_porosity_sd: float
    initial_porosity_mean: float
    reduction_mean: float              # porosity at cycle 0 minus at ``cycles``: the compaction the mode did
    reduction_sd: float
    cycles_to_target_mean: float | None
    cycles_to_target_sd: float | None
    reached: str
    corners: tuple[str, ...]
    seeds: int


def cycles_to(run: Run, porosity: float) -> float | None:
    """First (linearly interpolated) cycle at which ``run``'s porosity falls to ``porosity``; None if never."""
    p, n = run.porosity, run.cycles
    below = np.nonzero(p <= porosity)[0]
    if not below.size:
        return None
    k = below[0]
    if k == 0:
        return 0.0
    return float(n[k - 1] + (p[k - 1] - porosity) / (p[k - 1] - p[k]) * (n[k] - n[k - 1]))


def _bracket(values: list[float], x: float, field: str, mode: str) -> tuple[float, float]:
    """The campaign values either side of ``x`` (the same twice when ``x`` is one of them)."""
    lo, hi = min(values), max(values)
    if not lo - 1e-9 <= x <= hi + 1e-9:
        shown = f"[{lo:g}, {hi:g}]" if lo != hi else f"{lo:g} only"
        raise InputError(field, f"{x:g} is outside the campaign points of the {mode} mode",
                         f"{shown} (the advice interpolates between campaign points, never beyond)")
    below = max(v for v in values if v <= x + 1e-9)
    above = min(v for v in values if v >= x - 1e-9)
    return below, above


def _weights(a: float, b: float, x: float) -> tuple[float, float]:
    return (1.0, 0.0) if b == a else ((b - x) / (b - a), (x - a) / (b - a))


def advise(runs: list[Run], rock_content_percent: float, n0: float,
           target_porosity: float | None = None) -> list[ModeAdvice]:
    """Each roller mode's advice at (R, n0), interpolated between the campaign points around it.

    Raises
    ------
    InputError
        No roller-mode runs, or (R, n0) outside a mode's campaign points, or a surrounding point
        without a complete run.
    """
    modes = sorted({r.mode for r in runs if r.mode and r.complete})
    if not modes:
        raise InputError("campaign", "has no complete roller-mode run", "a campaign record with strong/weak runs")
    if target_porosity is not None and not 0 < target_porosity < 1:
        raise InputError("--target-porosity", f"{target_porosity:g}", "(0, 1)")
    return [_advise_mode([r for r in runs if r.mode == mode and r.complete], mode, rock_content_percent, n0,
                         target_porosity) for mode in modes]


def _advise_mode(runs: list[Run], mode: str, rock: float, n0: float, target: float | None) -> ModeAdvice:
    points = {(r.rock_content_percent, r.n0) for r in runs}
    r_lo, r_hi = _bracket(sorted({p[0] for p in points}), rock, "--rock-content", mode)
    n_lo, n_hi = _bracket(sorted({p[1] for p in points}), n0, "--n0", mode)
    (wr0, wr1), (wn0, wn1) = _weights(r_lo, r_hi, rock), _weights(n_lo, n_hi, n0)
    corners = [((r, n), wr * wn) for r, wr in ((r_lo, wr0), (r_hi, wr1)) for n, wn in ((n_lo, wn0), (n_hi, wn1))
               if wr * wn > 0]
    missing = [c for c, _ in corners if c not in points]
    if missing:
        raise InputError("--n0", f"the campaign has no {mode} run at R {missing[0][0]:g} %, n0 {missing[0][1]:g}, "
                         "a corner of the query's cell", "a point inside a rectangle of campaign points")
    at = {c: [r for r in runs if (r.rock_content_percent, r.n0) == c] for c, _ in corners}
    cycles = int(min(r.cycles[-1] for group in at.values() for r in group))

    def blend(quantity) -> tuple[float, float, int]:
        """Weighted mean and sd over the corners of a per-run quantity that every seed of a corner has
        (NaN when a corner lacks it), and the number of corners that have it."""
        mean = sd = 0.0
        have = 0
        for corner, weight in corners:
            values = {r.seed: quantity(r) for r in at[corner]}
            if any(v is None for v in values.values()):
                mean = sd = math.nan
                continue
            s = Stat(values)
            have += 1
            mean += weight * s.mean
            sd += weight * (0.0 if s.n < 2 else s.sd)
        return mean, sd, have

    final_mean, final_sd, _ = blend(lambda r: r.at("porosity", cycles))
    initial_mean, _, _ = blend(lambda r: r.at("porosity", 0))
    reduction_mean, reduction_sd, _ = blend(lambda r: r.at("porosity", 0) - r.at("porosity", cycles))
    to_mean = to_sd = None
    reached = "no target"
    if target is not None:
        m, s, k = blend(lambda r: cycles_to(r, target))
        reached = f"reached by every seed at {k} of the {len(corners)} surrounding campaign points"
        if k == len(corners):
            to_mean, to_sd = m, s
    return ModeAdvice(mode, cycles, final_mean, final_sd, initial_mean, reduction_mean, reduction_sd, to_mean, to_sd,
                      reached,
                      tuple(f"R{c[0]:g} n0={c[1]:g} (weight {w:.2f})" for c, w in corners),
                      min(len(group) for group in at.values()))


def verdict(advice: list[ModeAdvice], target: float | None) -> str:
    """Which mode to use, in a sentence, with the seed spread that makes it certain or not."""
    if len(advice) < 2:
        return f"only the {advice[0].mode} mode was run: nothing to choose between"
    if target is not None and all(x.cycles_to_target_mean is not None for x in advice):
        a, b = sorted(advice, key=lambda x: x.cycles_to_target_mean)[:2]
        gap = b.cycles_to_target_mean - a.cycles_to_target_mean
        spread = math.hypot(a.cycles_to_target_sd or 0.0, b.cycles_to_target_sd or 0.0)
        what = f"{a.mode} reaches porosity {target:g} in {a.cycles_to_target_mean:.0f} cycles against " \
               f"{b.mode}'s {b.cycles_to_target_mean:.0f}"
    else:
        # the compaction each mode did: the prepared porosities differ with the modes' confining stress
        a, b = sorted(advice, key=lambda x: -x.reduction_mean)[:2]
        if a.reduction_mean <= RESOLVED * a.reduction_sd / math.sqrt(a.seeds):
            return (f"neither mode lowered the porosity by more than its seed spread over the campaign's "
                    f"{min(x.cycles for x in advice)} cycles (the most: {a.mode}, {a.reduction_mean:+.4f} +- "
                    f"{a.reduction_sd:.4f}): this campaign gives no advice here")
        gap = a.reduction_mean - b.reduction_mean
        spread = math.hypot(a.reduction_sd, b.reduction_sd)
        what = (f"{a.mode} lowers the porosity by {a.reduction_mean:+.4f} over {a.cycles} cycles "
                f"(to {a.final_porosity_mean:.4f}) against {b.mode}'s {b.reduction_mean:+.4f} "
                f"(to {b.final_porosity_mean:.4f})")
        if target is not None:
            what = f"the target porosity {target:g} is not reached by every mode within the campaign's cycles; " + what
    # the trend table's rule: a difference counts above RESOLVED standard errors of the seed means
    se = spread / math.sqrt(min(x.seeds for x in advice))
    if gap <= RESOLVED * se:
        return (f"{what}: a difference within {RESOLVED:g} standard errors of the seed means ({RESOLVED * se:.3g}), "
                "so the campaign cannot tell the modes apart")
    return f"{what}: use {a.mode} (the difference is {gap / se if se else math.inf:.1f} standard errors)"
