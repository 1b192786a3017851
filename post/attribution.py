"""Which candidate effect explains the misfit between a model and measurements.

Everything here is plain arithmetic on vectors of *points*: the measured
(quantity, cycle) pairs a diagnosis compares at. The model's value at each
point comes from a run folder (:func:`simulated_at`). With

* ``y_meas`` the measurements, ``y_b`` the baseline model (mean of ``k`` seed
  replicates), ``y_e`` the model with candidate effect ``e`` switched on;
* ``sigma`` the noise of one specimen at each point: the seed-to-seed
  standard deviation of the replicates (pooled per quantity, because a few
  replicates give poor per-point estimates), combined with the measurement
  uncertainty;

the residual is ``r = y_meas - y_b`` and the *signature* of ``e`` is
``s_e = y_e - y_b1``, with ``y_b1`` the replicate at the seed of the effect
run: the same prepared specimen with and without the effect (common random
numbers), so that the signature is the effect's and not that specimen's
deviation from the mean. Both are whitened by ``sigma * sqrt(1 + 1/k)`` (one
measured specimen against a mean of ``k``).

The noise floor is itself estimated from ``k`` replicates, so a whitened
point of a specimen the replicates did not include follows Student's t with
``nu = k - 1`` degrees of freedom, not a normal law: rare specimen events (a
sudden collapse of a small packing) are far likelier than a normal law says,
and the misfit is the t deviance ``D(r) = (nu + 1) sum log(1 + r^2 / nu)``
(twice the negative log likelihood; a point 30 noise units off weighs about
as much as a few points 5 units off, instead of 36 times as much).

Each candidate alone is fitted as ``r ~ a_e s_e`` with ``a_e >= 0`` (an
effect is either present or not; a negative amount is not that effect). Its
``delta = D(r) - D(r - a_e s_e)`` is the misfit it removes and
``explained_fraction = delta / D(r)``. A residual is *above noise* when
``D(r)`` exceeds what ``n`` t-distributed points give with probability
``alpha`` (Monte Carlo, fixed seed); a candidate *explains* it when its
``delta`` (a likelihood-ratio statistic, about chi-square with one degree of
freedom) is significant at ``alpha`` after a Bonferroni correction over the
candidates and it explains at least half of the residual. The confidence of
the leading candidate is its Akaike weight ``exp(delta / 2)`` normalised over
all candidates. A candidate whose signature ``|s_e|`` (whitened) is below 3
cannot be told from noise at the scale the runs were made: it is reported as
not resolvable.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import optimize, stats

from .measurements import QUANTITIES

ALPHA = 0.01
MIN_EXPLAINED = 0.5
RESOLVABLE_SNR = 3.0
NULL_SAMPLES = 20000


@dataclass(frozen=True)
class Points:
    """The measured points, in one order shared by every vector below.

    Attributes
    ----------
    quantity, series : ndarray of str, shape (n,)
    cycle, value, uncertainty : ndarray of float, shape (n,)
        Load cycle N, measured value and its standard deviation (fractions;
        0 where not given).
    """

    series: np.ndarray
    quantity: np.ndarray
    cycle: np.ndarray
    value: np.ndarray
    uncertainty: np.ndarray

    def __len__(self) -> int:
        return len(self.value)

    def subset(self, keep: np.ndarray) -> "Points":
        return Points(*(getattr(self, f)[keep] for f in ("series", "quantity", "cycle", "value", "uncertainty")))


def measured_points(table: pd.DataFrame, quantities=None) -> Points:
    """Points of a loaded measurement table (:func:`post.measurements.load`).

    ``quantities`` restricts them (default: every quantity measured).
    """
    rows = table if quantities is None else table[table["quantity"].isin(list(quantities))]
    rows = rows.sort_values(["series_id", "quantity", "cycle"])
    unc = rows["uncertainty"] if "uncertainty" in rows else pd.Series(0.0, index=rows.index)
    return Points(rows["series_id"].to_numpy(str), rows["quantity"].to_numpy(str),
                  rows["cycle"].to_numpy(float), rows["value"].to_numpy(float),
                  np.nan_to_num(unc.to_numpy(float), nan=0.0))


def simulated_at(points: Points, cycles: pd.DataFrame) -> np.ndarray:
    """A run's value at every point: linear in N between its cycles, NaN outside them.

    Parameters
    ----------
    cycles : pandas.DataFrame
        ``cycle`` and one column per quantity (as ``post.compare.Simulation.cycles``).

    Returns
    -------
    ndarray, shape (n,)
    """
    out = np.full(len(points), np.nan)
    for q in np.unique(points.quantity):
        mask = points.quantity == q
        known = cycles[["cycle", q]].dropna() if q in cycles else cycles.iloc[:0]
        if known.empty:
            continue
        x, y = known["cycle"].to_numpy(float), known[q].to_numpy(float)
        n = points.cycle[mask]
        inside = (n >= x.min()) & (n <= x.max())
        out[np.flatnonzero(mask)[inside]] = np.interp(n[inside], x, y)
    return out


def specimen_noise(points: Points, replicates: np.ndarray) -> np.ndarray:
    """Noise of one specimen at each point (shape (n,)).

    The seed-to-seed variance of the replicates (shape (k, n), k >= 2) is
    pooled over the points of each quantity; the measurement uncertainty
    adds in quadrature. Points where every replicate agrees exactly (e.g.
    plastic strain at N = 0) get the uncertainty alone.
    """
    variance = np.nanvar(replicates, axis=0, ddof=1)
    pooled = np.zeros(len(points))
    for q in np.unique(points.quantity):
        mask = points.quantity == q
        pooled[mask] = np.nanmean(variance[mask])
    return np.sqrt(pooled + points.uncertainty ** 2)


@dataclass(frozen=True)
class Candidate:
    effect: str
    scale: float               # a_e: the amount of the signature in the residual (1 = as run)
    explained_fraction: float
    delta_deviance: float      # misfit (t deviance) the effect removes
    signal_to_noise: float     # |s_e| whitened: how far the effect moves the model, in noise units
    resolvable: bool
    significant: bool
    confidence: float = 0.0
    sample: int = 0            # which of the candidate's runs (parameter values) explains most

    def to_json(self) -> dict:
        return {k: (bool(v) if isinstance(v, (bool, np.bool_)) else v) for k, v in self.__dict__.items()}


@dataclass(frozen=True)
class Attribution:
    ranking: tuple[Candidate, ...]
    deviance: float            # D(r) of the baseline
    chi2: float                # |r|^2 of the baseline (the normal-law misfit, for reference)
    n_points: int
    dof: float                 # nu of the t law
    p_value: float             # P(D_null > D(r)): the baseline's misfit being specimen noise
    above_noise: bool
    alpha: float

    @property
    def missing_effect(self) -> str | None:
        """The leading candidate when it explains the residual, else None."""
        if not (self.above_noise and self.ranking):
            return None
        best = self.ranking[0]
        return best.effect if best.significant and best.explained_fraction >= MIN_EXPLAINED else None


def deviance(z: np.ndarray, dof: float) -> float:
    """Student-t deviance ``(nu + 1) sum log(1 + z^2 / nu)`` of whitened residuals ``z``."""
    return float((dof + 1.0) * np.sum(np.log1p(np.asarray(z) ** 2 / dof)))


def null_deviances(n: int, dof: float, samples: int = NULL_SAMPLES, seed: int = 0) -> np.ndarray:
    """Deviances of ``n`` t-distributed points: the misfit of pure specimen noise."""
    t = np.random.default_rng(seed).standard_t(dof, size=(samples, n))
    return (dof + 1.0) * np.log1p(t ** 2 / dof).sum(axis=1)


def best_scale(r: np.ndarray, s: np.ndarray, dof: float) -> float:
    """The a >= 0 that minimises D(r - a s); 0 when s points away from r."""
    norm2 = float(s @ s)
    if norm2 == 0 or r @ s <= 0:
        return 0.0
    upper = 4.0 * max(float(np.abs(r).max()) / np.sqrt(norm2 / len(s)), float(r @ s) / norm2)
    # the t deviance has several minima in a (each fitting another group of points):
    # the global one from a grid, then polished
    grid = np.linspace(0.0, upper, 401)
    values = (dof + 1.0) * np.log1p((r[None, :] - grid[:, None] * s[None, :]) ** 2 / dof).sum(axis=1)
    k = int(np.argmin(values))
    lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]
    found = optimize.minimize_scalar(lambda a: deviance(r - a * s, dof), bounds=(lo, hi), method="bounded",
                                     options={"xatol": 1e-9 * upper})
    best = float(found.x) if found.fun < values[k] else float(grid[k])
    return best if deviance(r - best * s, dof) < deviance(r, dof) else 0.0


def attribute(residual: np.ndarray, signatures: dict[str, np.ndarray], sigma: np.ndarray, replicates: int,
              alpha: float = ALPHA) -> Attribution:
    """Rank candidate effects by how much of the residual each explains alone.

    Parameters
    ----------
    residual : ndarray, shape (n,)
        ``y_meas - y_b``.
    signatures : dict of str to ndarray, shape (n,) or (m, n)
        ``y_e - y_b1`` per candidate; with ``m`` rows, the effect run at ``m``
        values of its parameter (a signature can change shape with the
        parameter, not only size): the row that explains most counts, and
        :attr:`Candidate.sample` says which.
    sigma : ndarray, shape (n,)
        Noise of one specimen (:func:`specimen_noise`), > 0.
    replicates : int
        ``k`` (>= 2), the number of baseline replicates averaged in ``y_b``.
    """
    dof = float(replicates - 1)
    scale = sigma * np.sqrt(1.0 + 1.0 / replicates)
    r = residual / scale
    d0 = deviance(r, dof)
    n = len(r)
    p_value = float(np.mean(null_deviances(n, dof) >= d0))
    tests = sum(np.atleast_2d(s).shape[0] for s in signatures.values())
    threshold = stats.chi2.isf(2 * alpha / max(tests, 1), 1)
    rows = []
    for name, signature in signatures.items():
        fits = []
        for sample, row in enumerate(np.atleast_2d(signature)):
            s = row / scale
            a = best_scale(r, s, dof)
            fits.append((d0 - deviance(r - a * s, dof), a, sample, float(np.sqrt(s @ s))))
        delta, a, sample, _ = max(fits)
        snr = max(f[3] for f in fits)
        rows.append(Candidate(name, a, delta / d0 if d0 > 0 else 0.0, delta, snr, bool(snr >= RESOLVABLE_SNR),
                              bool(delta > threshold), sample=sample))
    rows.sort(key=lambda c: c.delta_deviance, reverse=True)
    if rows:
        deltas = np.array([c.delta_deviance for c in rows])
        weights = np.exp((deltas - deltas.max()) / 2)
        weights /= weights.sum()
        rows = [Candidate(**{**c.__dict__, "confidence": float(w)}) for c, w in zip(rows, weights)]
    return Attribution(tuple(rows), d0, float(r @ r), n, dof, p_value, p_value < alpha, alpha)


def misfit(points: Points, simulated: np.ndarray, sigma: np.ndarray, dof: float) -> dict:
    """How far a model is from the measurements, overall and per series and quantity.

    Returns ``{"rms": sqrt(mean((sim - meas)^2 / sigma^2)), "deviance": D of those, "per_series":
    {series: {quantity: rmse}}}`` (RMSE in the quantity's own unit, fractions).
    """
    z = (simulated - points.value) / sigma
    per = {}
    for s in np.unique(points.series):
        for q in np.unique(points.quantity[points.series == s]):
            mask = (points.series == s) & (points.quantity == q)
            per.setdefault(str(s), {})[str(q)] = float(np.sqrt(np.mean((simulated[mask] - points.value[mask]) ** 2)))
    return {"rms": float(np.sqrt(np.mean(z ** 2))), "deviance": deviance(z, dof), "per_series": per}


__all__ = ["Points", "measured_points", "simulated_at", "specimen_noise", "Candidate", "Attribution",
           "deviance", "null_deviances", "best_scale", "attribute", "misfit", "QUANTITIES"]
