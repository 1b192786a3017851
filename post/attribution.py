"""Which candidate effect explains the misfit between a model and measurements.

Everything here is arithmetic on vectors of *points*: the measured
(series, quantity, cycle) triples a diagnosis compares at; a run's value at
each point comes from its run folder (:func:`simulated_at`).

The question is one of model choice. The models are *none* (the baseline is
right, the residual is specimen noise), each candidate effect ``e`` alone
with its parameter ``theta`` anywhere in the range its runs cover, and pairs
of effects acting together. With

* ``B`` the baseline at ``k`` seeds (k, n), ``y_b`` their mean;
* ``r = y_meas - y_b`` the residual;
* the *signature* of ``e`` at a design value ``theta_j``: the mean over
  ``m >= 2`` seeds of (run with ``e`` - baseline replicate of the same seed),
  the same prepared specimen with and without the effect (common random
  numbers), with the variance of another specimen's response about that
  mean (the seeds' spread of the paired response, times ``1 + 1/m``: the
  measured specimen responds as one more specimen would, not as the mean of
  ``m``);

the model ``e`` says ``r = s_e(theta) + noise``, with ``s_e`` interpolated
piecewise linearly between the design values (and the *neutral* value, where
the effect is the baseline and the signature is zero): never extrapolated
beyond the outermost run, so a signature near the noise floor is not blown up
until it fits noise. A pair's response is the sum of its two signatures plus
its measured :class:`Interaction` (one effect can mask another), scaled by the
product of both signatures' sizes relative to where it was measured.

**Noise.** One specimen's deviation from the mean of ``k`` replicates is
Gaussian with a covariance estimated from the replicates themselves: per
(series, quantity) block, standard deviations smoothed along ``ln N`` and an
exponential correlation ``exp(-|ln N_i - ln N_j| / l)`` whose length ``l`` is
the maximum-likelihood value for the replicate deviations (a cumulative
quantity such as plastic strain is a random walk in N: ``l = 2``; a per-cycle
quantity of a stiffer specimen stays stiffer: ``l`` large). Points of one
curve are thus not counted as independent evidence. The measurement
uncertainty adds independently; the signature's own variance adds with the
curve's correlation (a specimen that responds more strongly to an effect does
so along the whole curve: measured on the periodic-cell benchmark, a lab
specimen's response to fouling lubrication differed from its 2-specimen
signature by 5-30 times the noise per point, most of it one smooth offset
of the plastic strain curve).

**Evidence.** Each model's marginal likelihood integrates its parameter(s)
over a prior that gives each segment between design values the same mass
(log-spaced design values: a log-uniform prior). What is left of
overconfidence (correlation between quantities, a covariance estimated from
a few replicates) is measured, not assumed: each replicate in turn is taken
as "measurements" of the baseline against the others (leave-one-out: the
truth is *none*), and the largest likelihood ratio any candidate reaches on
them is compared with what the same procedure gives on replicates drawn from
the fitted noise model itself (its 90th percentile: only an excess beyond the
statistic's own scatter counts); their ratio is the tempering ``phi >= 1`` by
which every log-likelihood is divided. Posterior probabilities with prior
:data:`PRIOR` give each effect's probability of being present (summed over the
models that hold it); the verdict is the effects whose probability reaches
:data:`CLAIM_LEVEL` (otherwise none), with that probability as its confidence.

An effect is weighed over the parameter values where the expected ``2 log``
Bayes factor of its signature (its squared whitened size over ``phi``)
reaches :data:`RESOLVABLE_2LOGBF`. It is *resolvable* at a value when
specimens showing its signature there (drawn from the noise model, with the
signature's own spread) get it claimed by that same weighing, priors and Occam
factor included, at least :data:`CLAIM_RATE` of the time (:func:`claimable_range`):
a narrower range than the first, since a signature 20 times likelier than noise
at one value is not yet a claim once its parameter's whole range is weighed.
Both come from the model's runs alone, before any measurement is compared.
"""
from __future__ import annotations

import functools
import itertools
import math
from dataclasses import dataclass, replace

import numpy as np
import pandas as pd
from scipy import special

from .measurements import QUANTITIES

#: Prior mass of the model classes: the baseline is right; one effect is missing; two are.
PRIOR = {"none": 0.4, "single": 0.4, "pair": 0.2}
#: Posterior probability a model of missing effects needs before it is claimed: below it the
#: verdict is none (a false claim sends an engineer after physics that is not there; a miss
#: only asks for more data).
CLAIM_LEVEL = 0.75
#: Expected 2 log Bayes factor an effect needs to be told from noise (about 20:1).
RESOLVABLE_2LOGBF = 2.0 * math.log(20.0)
#: Correlation lengths (in ln N) the noise model chooses from.
CORRELATION_LENGTHS = np.geomspace(0.05, 50.0, 31)
#: Half-width (in ln N) of the smoothing of per-point variances along a curve.
SMOOTHING_LN_N = 0.5
GRID_SINGLE = 41
GRID_PAIR = 17
#: Parameter values per effect at which :func:`claimable_range` weighs specimens showing it.
CLAIM_CHECK_POINTS = 11
#: Specimens :func:`claimable_range` draws at each of those values.
CLAIM_CHECK_DRAWS = 30
#: Share of the specimens showing an effect at a value that must get it claimed for the value
#: to count as resolvable.
CLAIM_RATE = 5.0 / 6.0
#: Degrees of freedom of a curve's scale per replicate beyond the first (None: Gaussian curves).
CURVE_DOF: float | None = 1.0
#: Replicate sets drawn from the fitted noise model to calibrate the tempering.
TEMPERING_DRAWS = 20


# ------------------------------------------------------------------ points
@dataclass(frozen=True)
class Points:
    """The measured points, in one order shared by every vector below.

    Attributes
    ----------
    series, quantity : ndarray of str, shape (n,)
    cycle, value, uncertainty : ndarray of float, shape (n,)
        Load cycle N, measured value and its standard deviation (the
        quantity's unit; 0 where not given).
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

    def blocks(self) -> list[np.ndarray]:
        """Index arrays of the curves: one per (series, quantity), points in cycle order."""
        return list(self._blocks)

    @functools.cached_property
    def _blocks(self) -> tuple[np.ndarray, ...]:
        keys = pd.Series(list(zip(self.series, self.quantity)))
        return tuple(np.asarray(sorted(idx, key=lambda i: self.cycle[i])) for idx in keys.groupby(keys).indices.values())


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
        ``cycle`` and one column per quantity (as ``post.simulated.Simulation.cycles``).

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


def smoothed_variance(points: Points, samples: np.ndarray, ddof: int = 1) -> np.ndarray:
    """Per-point variance over ``samples`` (rows), smoothed along each curve in ln N.

    A few samples give a poor variance at one point; its neighbours on the
    same curve (Gaussian weights of half-width :data:`SMOOTHING_LN_N` in
    ln N) share it. Shape (n,).
    """
    raw = np.nanvar(samples, axis=0, ddof=ddof) if len(samples) > ddof else np.zeros(len(points))
    out = np.zeros(len(points))
    for idx in points.blocks():
        x = np.log(np.maximum(points.cycle[idx], 1e-9))
        w = np.exp(-0.5 * ((x[:, None] - x[None, :]) / SMOOTHING_LN_N) ** 2)
        out[idx] = w @ raw[idx] / w.sum(axis=1)
    return out


def specimen_noise(points: Points, replicates: np.ndarray) -> np.ndarray:
    """Standard deviation of one specimen at each point (shape (n,)): the replicates' spread,
    smoothed along each curve, with the measurement uncertainty in quadrature."""
    return np.sqrt(smoothed_variance(points, replicates) + points.uncertainty ** 2)


# ------------------------------------------------------------------ noise
def _correlation(x: np.ndarray, length: float) -> np.ndarray:
    return np.exp(-np.abs(x[:, None] - x[None, :]) / length)


def _fit_length(x: np.ndarray, sd: np.ndarray, deviations: np.ndarray, dof: int) -> float:
    """The correlation length (ln N) that makes the replicate deviations (k, m) most likely.

    ``exp(-|x_i - x_j| / l)`` on ordered points is the Ornstein-Uhlenbeck
    correlation, a Markov chain: its log-determinant and quadratic form follow
    from the one-step correlations ``rho_i = exp(-(x_{i+1} - x_i) / l)`` in
    O(m), for every candidate length at once.
    """
    if len(x) < 2 or dof < 1 or not np.any(sd > 0):
        return float(CORRELATION_LENGTHS[0])
    z = deviations / np.where(sd > 0, sd, 1.0)                             # (k, m), x ascending
    rho = np.exp(-np.diff(x)[None, :] / CORRELATION_LENGTHS[:, None])      # (L, m-1)
    rho = np.minimum(rho, 1.0 - 1e-9)
    one_minus = 1.0 - rho ** 2
    logdet = np.sum(np.log(one_minus), axis=1)                              # (L,)
    steps = (z[None, :, 1:] - rho[:, None, :] * z[None, :, :-1]) ** 2 / one_minus[:, None, :]
    quad = np.sum(z[:, 0] ** 2) + np.sum(steps, axis=(1, 2))                # (L,)
    loglik = -0.5 * dof * logdet - 0.5 * quad
    return float(CORRELATION_LENGTHS[int(np.argmax(loglik))])


@dataclass(frozen=True)
class NoiseModel:
    """One measured specimen's deviation from the mean of ``replicates`` model specimens.

    Attributes
    ----------
    points : Points
    sd : ndarray, shape (n,)
        Specimen standard deviation per point (smoothed along its curve).
    length : dict of (series, quantity) to float
        Correlation length of each curve, in ln N.
    replicates : int
        How many model specimens the compared model value averages (``k`` for the mean of the
        replicates): that mean is itself uncertain, by 1/k of a specimen's covariance.
    blocks : tuple of ndarray
        Index arrays of the curves (:meth:`Points.blocks`).
    covariances : tuple of ndarray
        Each curve's covariance (specimen, mean of the replicates, measurement uncertainty).
    correlations : tuple of ndarray
        Each curve's correlation along ln N (its specimen part's), which a signature's own
        uncertainty shares (:meth:`log_likelihood`).
    dof : float or None
        Degrees of freedom of each curve's scale (``k - 1`` replicates' worth: :data:`CURVE_DOF`);
        None for a Gaussian.
    """

    points: Points
    sd: np.ndarray
    length: dict
    replicates: int
    blocks: tuple
    covariances: tuple
    correlations: tuple
    dof: float | None = None

    @classmethod
    def from_replicates(cls, points: Points, replicates: np.ndarray, mean_of: int | None = None) -> "NoiseModel":
        """Estimate the model from the replicates' values at the points (shape (k, n), k >= 2).

        ``mean_of``: how many model specimens the compared model value averages (default k, the
        replicates' mean; 1 for a single run), which adds 1/mean_of of a specimen's covariance.
        """
        k = replicates.shape[0]
        averaged = k if mean_of is None else mean_of
        sd = np.sqrt(smoothed_variance(points, replicates))
        sd = np.maximum(sd, np.maximum(1e-6 * np.abs(points.value), 1e-12))
        deviations = replicates - replicates.mean(axis=0)
        blocks = tuple(points.blocks())
        lengths, covariances, correlations = {}, [], []
        for idx in blocks:
            key = (str(points.series[idx[0]]), str(points.quantity[idx[0]]))
            x = np.log(np.maximum(points.cycle[idx], 1e-9))
            lengths[key] = _fit_length(x, sd[idx], deviations[:, idx], k - 1)
            correlations.append(_correlation(x, lengths[key]))
            cov = (1.0 + 1.0 / averaged) * np.outer(sd[idx], sd[idx]) * correlations[-1]
            covariances.append(cov + np.diag(points.uncertainty[idx] ** 2 + 1e-12 * np.max(np.diag(cov))))
        dof = None if CURVE_DOF is None else CURVE_DOF * (k - 1)
        return cls(points, sd, lengths, averaged, blocks, tuple(covariances), tuple(correlations), dof)

    def log_likelihood(self, x: np.ndarray, extra_variance: np.ndarray | None = None) -> np.ndarray | float:
        """Log density of the deviation ``x`` (shape (n,), or (g, n) for g deviations at once), with
        ``extra_variance`` (n,) (a signature's own uncertainty) added with the curve's correlation
        (a specimen that responds more strongly to an effect does so along the whole curve, as its
        baseline deviates along the whole curve; on the diagonal alone a curve-long deviation would
        count as that many independent ones): per curve a multivariate Student t with :attr:`dof`
        degrees of freedom (the curve's scale is estimated from the replicates), Gaussian when
        ``dof`` is None."""
        x = np.atleast_2d(np.asarray(x, float))
        total = np.zeros(len(x))
        for idx, whitener, logdet in self._whiteners(extra_variance):
            quad = np.sum((x[:, idx] @ whitener.T) ** 2, axis=1)
            p = len(idx)
            if self.dof is None:
                total -= 0.5 * (quad + logdet + p * math.log(2.0 * math.pi))
            else:
                nu = self.dof
                total += (special.gammaln(0.5 * (nu + p)) - special.gammaln(0.5 * nu)
                          - 0.5 * p * math.log(nu * math.pi) - 0.5 * logdet - 0.5 * (nu + p) * np.log1p(quad / nu))
        return total if len(total) > 1 else float(total[0])

    def _covariances(self, extra_variance: np.ndarray | None) -> tuple:
        """Each curve's covariance with ``extra_variance`` (n,) added with the curve's correlation."""
        if extra_variance is None:
            return self.covariances
        return tuple(cov + np.sqrt(np.outer(extra_variance[idx], extra_variance[idx])) * corr
                     for idx, cov, corr in zip(self.blocks, self.covariances, self.correlations))

    def _whiteners(self, extra_variance: np.ndarray | None):
        """Per curve: its indices, ``L^-1`` of its covariance ``L L^T`` (``extra_variance`` added as in
        :meth:`log_likelihood`) and the covariance's log-determinant.

        A curve's few points are inverted once, so many deviations at once cost a matrix product,
        not a solve with as many right-hand sides; and with numpy's small-matrix routines, not
        scipy's LAPACK calls, whose thread start-up costs milliseconds a call on a loaded machine.
        """
        for idx, cov in zip(self.blocks, self._covariances(extra_variance)):
            lower = np.linalg.cholesky(cov)
            yield idx, np.linalg.inv(lower), 2.0 * float(np.sum(np.log(np.diag(lower))))

    def whitened_norm2(self, x: np.ndarray, extra_variance: np.ndarray | None = None) -> np.ndarray | float:
        """``x^T C^-1 x``: the squared size of ``x`` (shape (n,), or (n, m) for m vectors at once) in
        noise units, correlations included (``extra_variance`` added as in :meth:`log_likelihood`)."""
        x = np.asarray(x, float)
        total = 0.0
        for idx, whitener, _ in self._whiteners(extra_variance):
            total = total + np.sum((whitener @ x[idx]) ** 2, axis=0)
        return total if x.ndim > 1 else float(total)

    def floor(self) -> dict[str, float]:
        """Median specimen standard deviation per quantity."""
        q = self.points.quantity
        return {str(name): float(np.median(self.sd[q == name])) for name in np.unique(q)}


# ------------------------------------------------------------------ signatures
@dataclass(frozen=True)
class Signature:
    """An effect's paired signature at its design values.

    Attributes
    ----------
    effect, parameter : str
    nodes : ndarray, shape (J,)
        Parameter values, ascending; the neutral value (zero signature) included where known.
    mean : ndarray, shape (J, n)
        Mean over seeds of (effect run - baseline replicate of the same seed).
    variance : ndarray, shape (J, n)
        Variance of another specimen's response about that mean (0 at the neutral node): the
        spread of the paired responses over the seeds, times ``1 + 1/seeds``.
    seeds : int
        Specimens per design value.
    """

    effect: str
    parameter: str
    nodes: np.ndarray
    mean: np.ndarray
    variance: np.ndarray
    seeds: int

    @classmethod
    def from_runs(cls, effect: str, parameter: str, points: Points, values: dict[float, np.ndarray],
                  paired: dict[float, np.ndarray], neutral: float | None,
                  single_variance: np.ndarray) -> "Signature":
        """``values[theta]``: effect runs (m, n); ``paired[theta]``: the baseline replicates of the same seeds;
        ``single_variance`` (n,): the spread given to the response of a signature measured on one
        specimen only (one specimen's variance: a paired difference is rarely noisier)."""
        nodes, means, variances = [], [], []
        seeds = min(len(v) for v in values.values())
        for theta in sorted(values):
            differences = values[theta] - paired[theta]
            nodes.append(theta)
            means.append(differences.mean(axis=0))
            # a new specimen's response scatters about the m specimens' mean by their spread, and
            # the mean itself is uncertain by 1/m of it
            m = len(differences)
            spread = smoothed_variance(points, differences) if m > 1 else np.asarray(single_variance, float)
            variances.append(spread * (1.0 + 1.0 / m))
        if neutral is not None and neutral not in values:
            nodes.append(neutral)
            means.append(np.zeros(len(points)))
            variances.append(np.zeros(len(points)))
        order = np.argsort(nodes)
        nodes = np.asarray(nodes, float)[order]
        return cls(effect, parameter, nodes, np.asarray(means)[order], np.asarray(variances)[order], seeds)

    def _coordinate(self, theta):
        """The node index as a continuous coordinate: segment j..j+1 between nodes j and j+1."""
        return np.interp(theta, self.nodes, np.arange(len(self.nodes), dtype=float))

    def grid(self, size: int) -> np.ndarray:
        """``size`` parameter values spread evenly over the node coordinate: each segment between
        design values gets the same prior mass (log-spaced design values give a log-uniform prior)."""
        if len(self.nodes) == 1:
            return self.nodes.copy()
        u = np.linspace(0.0, len(self.nodes) - 1.0, size)
        return np.interp(u, np.arange(len(self.nodes), dtype=float), self.nodes)

    def at(self, theta: float) -> tuple[np.ndarray, np.ndarray]:
        """Signature and its variance at ``theta`` (linear between nodes; clipped to their range)."""
        mean, variance = self.table(np.array([theta], float))
        return mean[0], variance[0]

    def table(self, thetas: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`at` for many values at once: signatures and variances, shape (g, n) each."""
        if len(self.nodes) == 1:
            return np.repeat(self.mean, len(thetas), axis=0), np.repeat(self.variance, len(thetas), axis=0)
        u = self._coordinate(np.asarray(thetas, float))
        j = np.minimum(np.floor(u).astype(int), len(self.nodes) - 2)
        t = (u - j)[:, None]
        return ((1 - t) * self.mean[j] + t * self.mean[j + 1],
                (1 - t) ** 2 * self.variance[j] + t ** 2 * self.variance[j + 1])


@dataclass(frozen=True)
class Interaction:
    """How two effects acting together depart from the sum of their signatures.

    Measured where both are at the values ``at`` (in srmgen.diagnose each one's largest design
    value whose runs completed), on the signatures' specimens: per specimen, (both effects) -
    (first alone) - (second alone) + baseline, four runs of one prepared packing. Elsewhere it is taken to scale with the product of the two signatures'
    sizes relative to theirs at ``at`` (:func:`_interaction_weights`): zero where either effect is
    absent, the measured value where both are at ``at``.

    Attributes
    ----------
    effects : tuple of str
    at : tuple of float
        Each effect's parameter value in the joint runs (0.0 for an effect without a parameter).
    mean, variance : ndarray, shape (n,)
        The departure's mean over the specimens, and another specimen's variance about it.
    seeds : int
    """

    effects: tuple[str, str]
    at: tuple[float, float]
    mean: np.ndarray
    variance: np.ndarray
    seeds: int

    @classmethod
    def from_runs(cls, effects: tuple[str, str], at: tuple[float, float], points: Points, joint: np.ndarray,
                  first: np.ndarray, second: np.ndarray, baseline: np.ndarray,
                  single_variance: np.ndarray) -> "Interaction":
        """``joint``, ``first``, ``second``, ``baseline``: runs (m, n) of the same m specimens with
        both effects, each alone, and neither; ``single_variance`` (n,) as in
        :meth:`Signature.from_runs`."""
        departures = joint - first - second + baseline
        m = len(departures)
        spread = smoothed_variance(points, departures) if m > 1 else np.asarray(single_variance, float)
        return cls(tuple(effects), tuple(float(a) for a in at), departures.mean(axis=0), spread * (1.0 + 1.0 / m), m)


def _interaction_weights(noise: "NoiseModel", signature: Signature, thetas: np.ndarray, at: float) -> np.ndarray:
    """The size (noise units) of ``signature`` at each of ``thetas`` over its size at ``at``: shape (g,)."""
    size = np.sqrt(np.atleast_1d(noise.whitened_norm2(signature.table(np.asarray(thetas, float))[0].T)))
    ref = math.sqrt(noise.whitened_norm2(signature.at(at)[0]))
    return size / ref if ref > 0 else np.zeros(len(size))


# ------------------------------------------------------------------ evidence
@dataclass(frozen=True)
class ModelFit:
    """One model's fit: which effects, at which parameter values, how likely."""

    effects: tuple[str, ...]
    parameters: tuple[float, ...]       # the most likely value of each effect's parameter
    log_likelihood: float               # untempered, at those values
    log_evidence: float                 # tempered and integrated over the parameters
    prior: float
    posterior: float = 0.0

    @property
    def name(self) -> str:
        return "+".join(self.effects) or "none"


def _grid_table(signatures: tuple[Signature, ...], grids: list[np.ndarray], noise: "NoiseModel | None" = None,
                interaction: Interaction | None = None) -> tuple[list, np.ndarray, np.ndarray]:
    """Every combination of the parameters on their ``grids`` (g of them), and the summed
    signatures (g, n) and variances (g, n) of ``signatures`` there, with the pair's measured
    ``interaction`` (its weights need the ``noise``) added."""
    combos = list(itertools.product(*grids))
    index = np.array(list(itertools.product(*(range(len(g)) for g in grids))))
    tables = [s.table(g) for s, g in zip(signatures, grids)]
    means = np.sum([tab[0][index[:, i]] for i, tab in enumerate(tables)], axis=0)
    variances = np.sum([tab[1][index[:, i]] for i, tab in enumerate(tables)], axis=0)
    if interaction is not None:
        at = dict(zip(interaction.effects, interaction.at))
        weight = np.prod([_interaction_weights(noise, s, g, at[s.effect])[index[:, i]]
                          for i, (s, g) in enumerate(zip(signatures, grids))], axis=0)[:, None]
        means = means + weight * interaction.mean
        variances = variances + weight ** 2 * interaction.variance
    return combos, means, variances


def _grid_fit(noise: NoiseModel, residual: np.ndarray, signatures: tuple[Signature, ...], phi: float,
              grids: list[np.ndarray], exact: bool = True,
              interaction: Interaction | None = None) -> tuple[tuple[float, ...], float, float]:
    """(best parameters, best log-likelihood, tempered log evidence) of ``residual`` explained by the
    sum of ``signatures``, each parameter on its grid in ``grids`` (equal prior mass per grid point).

    ``exact``: the signatures' own variance at every grid point; otherwise its mean over the grid
    (one factorisation for the whole grid: for pairs and the tempering's many fits).
    ``interaction``: a pair's measured departure from the sum (:class:`Interaction`).
    """
    if exact:
        combos, means, variances = _grid_table(signatures, grids, noise, interaction)
        loglik = np.array([noise.log_likelihood(residual - m, v) for m, v in zip(means, variances)])
    else:
        combos, table = _grid_loglik(noise, residual[None, :], signatures, grids, interaction)
        loglik = table[0]
    best = int(np.argmax(loglik))
    evidence = float(special.logsumexp(loglik / phi) - math.log(len(loglik)))
    return tuple(float(t) for t in combos[best]), float(loglik[best]), evidence


def _grid_loglik(noise: NoiseModel, residuals: np.ndarray, signatures: tuple[Signature, ...],
                 grids: list[np.ndarray], interaction: Interaction | None = None) -> tuple[list, np.ndarray]:
    """The grid's combinations (g) and the log-likelihood (m, g) of each of ``residuals`` (m, n)
    explained by the summed ``signatures`` at each, their variance the grid's mean (one
    factorisation for the whole grid)."""
    combos, means, variances = _grid_table(signatures, grids, noise, interaction)
    deviations = (residuals[:, None, :] - means[None, :, :]).reshape(-1, residuals.shape[1])
    loglik = np.atleast_1d(noise.log_likelihood(deviations, variances.mean(axis=0)))
    return combos, loglik.reshape(len(residuals), -1)


def _grid_evidence(noise: NoiseModel, residuals: np.ndarray, signatures: tuple[Signature, ...], phi: float,
                   grids: list[np.ndarray], interaction: Interaction | None = None) -> np.ndarray:
    """The tempered log evidence of :func:`_grid_fit` (``exact=False``) for each of many
    ``residuals`` (m, n) at once: shape (m,)."""
    _, loglik = _grid_loglik(noise, residuals, signatures, grids, interaction)
    return special.logsumexp(loglik / phi, axis=1) - math.log(loglik.shape[1])


def resolvable_grid(noise: NoiseModel, signature: Signature, phi: float, size: int) -> np.ndarray:
    """The points of the signature's grid of ``size`` at which the expected 2 log Bayes factor of the
    signature over noise (its squared whitened size over ``phi``) reaches :data:`RESOLVABLE_2LOGBF`:
    where a claim of the effect means something. An effect weaker than that is, for this
    diagnosis, the baseline."""
    grid = signature.grid(size)
    size2 = noise.whitened_norm2(signature.table(grid)[0].T) / phi
    return grid[np.atleast_1d(size2) >= RESOLVABLE_2LOGBF]


def _max_ratio(noise: NoiseModel, residual: np.ndarray, signatures: tuple[Signature, ...]) -> float:
    """The largest ``2 log`` likelihood ratio (against none) any candidate alone reaches on ``residual``
    within its resolvable range."""
    null = noise.log_likelihood(residual)
    best = null
    for s in signatures:
        grid = resolvable_grid(noise, s, 1.0, GRID_SINGLE)
        if len(grid):
            best = max(best, _grid_fit(noise, residual, (s,), 1.0, [grid], exact=False)[1])
    return 2.0 * max(best - null, 0.0)


def _loo_statistics(points: Points, replicates: np.ndarray, signatures: tuple[Signature, ...]) -> list[float]:
    """For each replicate left out as measurements of the baseline: :func:`_max_ratio` on it, against
    the mean and noise model of the others."""
    stats = []
    for i in range(replicates.shape[0]):
        others = np.delete(replicates, i, axis=0)
        stats.append(_max_ratio(NoiseModel.from_replicates(points, others), replicates[i] - others.mean(axis=0),
                                signatures))
    return stats


def _draw(noise: NoiseModel, size: int, rng: np.random.Generator) -> np.ndarray:
    """``size`` specimens (size, n) drawn from the noise model (its specimen part alone)."""
    out = np.zeros((size, len(noise.points)))
    for idx, cov in zip(noise.blocks, noise.covariances):
        specimen = (cov - np.diag(noise.points.uncertainty[idx] ** 2)) / (1.0 + 1.0 / noise.replicates)
        out[:, idx] = rng.multivariate_normal(np.zeros(len(idx)), specimen, size=size, method="cholesky")
    return out


@dataclass(frozen=True)
class Tempering:
    """By how much every log-likelihood is divided, and why (:func:`tempering`)."""

    phi: float
    estimation: float                 # the inflation from estimating the covariance from k replicates
    misspecification: float           # what the leave-one-out replicates show beyond that
    loo_statistics: tuple[float, ...]


def tempering(points: Points, replicates: np.ndarray, signatures: tuple[Signature, ...],
              draws: int = TEMPERING_DRAWS, seed: int = 0) -> Tempering:
    """``phi = estimation * misspecification >= 1``.

    *Estimation*: specimens drawn from the noise model fitted to the
    replicates, ``k`` of them as replicates and one as measurements of the
    baseline; the mean of :func:`_max_ratio` with the covariance re-estimated
    from the drawn replicates, over the same with the covariance known (each
    plus 1: they are often 0): how far a covariance from ``k`` replicates
    overstates what noise can do.

    *Misspecification*: each real replicate in turn plays the measurements of
    the baseline against the others (:func:`_loo_statistics`); the same on
    replicate sets drawn from the fitted model is the reference (its 90th
    percentile: only an excess beyond the statistic's own scatter counts),
    which catches what the noise model's form misses (quantities that move
    together, say). Needs ``k >= 3`` replicates; with fewer, phi = 1.
    """
    k = replicates.shape[0]
    if k < 3 or not signatures:
        return Tempering(1.0, 1.0, 1.0, ())
    noise = NoiseModel.from_replicates(points, replicates)
    known = replace(noise, dof=None)
    rng = np.random.default_rng(seed)
    estimated, exact = [], []
    for _ in range(2 * draws):
        specimens = _draw(noise, k + 1, rng)
        residual = specimens[k] - specimens[:k].mean(axis=0)
        estimated.append(_max_ratio(NoiseModel.from_replicates(points, specimens[:k]), residual, signatures))
        exact.append(_max_ratio(known, residual, signatures))
    # the statistics are 0 whenever no resolvable signature fits (often, on noise): ratios of
    # (mean + 1), the mean of one chi-square(1), stay finite and near 1 where both are near 0
    estimation = max(1.0, (float(np.mean(estimated)) + 1.0) / (float(np.mean(exact)) + 1.0))
    observed = _loo_statistics(points, replicates, signatures)
    honest = [np.mean(_loo_statistics(points, _draw(noise, k, rng), signatures)) for _ in range(draws)]
    misspecification = max(1.0, (float(np.mean(observed)) + 1.0) / (float(np.quantile(honest, 0.9)) + 1.0))
    return Tempering(estimation * misspecification, estimation, misspecification, tuple(observed))


@dataclass(frozen=True)
class Candidate:
    """One effect's standing in a diagnosis (the ``ranking`` rows of ``srmgen diagnose --json``)."""

    effect: str
    parameter: str
    value: float               # most likely parameter value of the effect alone
    explained_fraction: float  # share of the residual's squared size (noise units) it removes
    delta_deviance: float      # 2 (log L at value - log L of none), untempered
    signal_to_noise: float     # largest whitened size of its signature over its runs
    resolvable: bool           # a specimen showing it would get it claimed somewhere in its range
    resolvable_range: tuple[float, float] | None   # parameter values at which it would (claimable_range)
    confidence: float          # posterior probability that the effect is present (alone or in a pair)
    significant: bool          # the evidence of the effect alone beats that of none

    def to_json(self) -> dict:
        data = dict(self.__dict__)
        data["resolvable_range"] = None if self.resolvable_range is None else list(self.resolvable_range)
        data["scale"] = 1.0        # kept for scripts: the signature is no longer scaled, its parameter is fitted
        return {k: (bool(v) if isinstance(v, (bool, np.bool_)) else v) for k, v in data.items()}


@dataclass(frozen=True)
class Attribution:
    ranking: tuple[Candidate, ...]
    models: tuple[ModelFit, ...]        # every model, most probable first
    chi2: float                         # r^T C^-1 r of the baseline
    n_points: int
    tempering: "Tempering"
    p_value: float                      # P(chi2 of noise >= chi2): the baseline's misfit being specimen noise

    @property
    def best(self) -> ModelFit:
        return self.models[0]

    @property
    def phi(self) -> float:
        return self.tempering.phi

    @property
    def missing_effects(self) -> tuple[str, ...]:
        """The effects whose probability of being present (alone or in a pair: the ranking's
        ``confidence``) reaches :data:`CLAIM_LEVEL`, most probable first; empty: none is missing.

        Claimed by the marginal, not by the single most probable model: when the data say
        "contact plasticity, perhaps with a little of something else", the effect alone, its
        pairs with each weak partner and so on share the mass, no one model reaches the claim
        level, and yet the effect is present with a probability near one."""
        return tuple(c.effect for c in self.ranking if c.confidence >= CLAIM_LEVEL)

    @property
    def claimed(self) -> bool:
        return bool(self.missing_effects)

    @property
    def missing_effect(self) -> str | None:
        """The effect to add first: the most probably present one, if claimed."""
        return self.missing_effects[0] if self.claimed else None

    @property
    def confidence(self) -> float:
        """Posterior probability of the verdict: that every claimed effect is present (at least the
        least probable one's; the claimed pair's model when two are claimed), or that of none."""
        found = self.missing_effects
        if not found:
            return next(m.posterior for m in self.models if not m.effects)
        if len(found) == 1:
            return next(c.confidence for c in self.ranking if c.effect == found[0])
        return sum(m.posterior for m in self.models if set(found) <= set(m.effects))

    @property
    def above_noise(self) -> bool:
        return self.claimed


@dataclass(frozen=True)
class _Domain:
    """Where each model is weighed: the effects' evidence grids, which of them can be claimed at
    all, the pairs, and the pairs' measured interactions (by the frozenset of their effects)."""

    single_grids: dict
    pair_grids: dict
    claimable: tuple[Signature, ...]
    combos: tuple[tuple[Signature, Signature], ...]
    interactions: dict

    def interaction(self, a: Signature, b: Signature) -> Interaction | None:
        return self.interactions.get(frozenset((a.effect, b.effect)))


def _domain(noise: NoiseModel, signatures: tuple[Signature, ...], phi: float, pairs: bool,
            interactions: tuple[Interaction, ...] = ()) -> _Domain:
    # each effect is weighed over the parameter values at which it can be told from noise
    single_grids = {s.effect: resolvable_grid(noise, s, phi, GRID_SINGLE) for s in signatures}
    pair_grids = {s.effect: resolvable_grid(noise, s, phi, GRID_PAIR) for s in signatures}
    claimable = tuple(s for s in signatures if len(single_grids[s.effect]))
    combos = tuple((a, b) for a, b in itertools.combinations(claimable, 2)
                   if len(pair_grids[a.effect]) and len(pair_grids[b.effect])) if pairs else ()
    return _Domain(single_grids, pair_grids, claimable, combos, {frozenset(i.effects): i for i in interactions})


def _priors(domain: _Domain) -> tuple[float, float, float]:
    """Prior of none, of each claimable effect alone, of each pair (the mass of a model class
    nobody can claim goes to none)."""
    unclaimed = (PRIOR["single"] if not domain.claimable else 0.0) + (PRIOR["pair"] if not domain.combos else 0.0)
    return (PRIOR["none"] + unclaimed, PRIOR["single"] / max(len(domain.claimable), 1),
            PRIOR["pair"] / max(len(domain.combos), 1))


def _weigh(noise: NoiseModel, residual: np.ndarray, signatures: tuple[Signature, ...], phi: float,
           domain: _Domain, exact: bool = True) -> tuple[list[ModelFit], dict]:
    """Every model's posterior on ``residual``, most probable first, and each effect's fit alone."""
    none_prior, single_prior, pair_prior = _priors(domain)
    null_ll = noise.log_likelihood(residual)
    models = [ModelFit((), (), null_ll, null_ll / phi, none_prior)]
    singles = {}
    for s in signatures:
        grid = domain.single_grids[s.effect] if len(domain.single_grids[s.effect]) else s.grid(GRID_SINGLE)
        theta, ll, ev = _grid_fit(noise, residual, (s,), phi, [grid], exact=exact)
        singles[s.effect] = ModelFit((s.effect,), theta, ll, ev, single_prior)
        if s in domain.claimable:
            models.append(singles[s.effect])
    for a, b in domain.combos:
        theta, ll, ev = _grid_fit(noise, residual, (a, b), phi, [domain.pair_grids[a.effect],
                                  domain.pair_grids[b.effect]], exact=False, interaction=domain.interaction(a, b))
        models.append(ModelFit((a.effect, b.effect), theta, ll, ev, pair_prior))
    weights = np.array([math.log(m.prior) + m.log_evidence for m in models])
    post = np.exp(weights - special.logsumexp(weights))
    models = sorted((ModelFit(m.effects, m.parameters, m.log_likelihood, m.log_evidence, m.prior, float(p))
                     for m, p in zip(models, post)), key=lambda m: m.posterior, reverse=True)
    return models, singles


def _presence(models: list[ModelFit], effect: str) -> float:
    """Posterior probability that ``effect`` is present, alone or in a pair."""
    return sum(m.posterior for m in models if effect in m.effects)


def _presence_of_many(noise: NoiseModel, residuals: np.ndarray, effect: str, phi: float,
                      domain: _Domain) -> np.ndarray:
    """:func:`_presence` of ``effect`` as :func:`_weigh` (``exact=False``) gives it, on each of
    many ``residuals`` (m, n) at once: shape (m,)."""
    none_prior, single_prior, pair_prior = _priors(domain)
    weights = [math.log(none_prior) + np.atleast_1d(noise.log_likelihood(residuals)) / phi]
    holds = [False]
    for s in domain.claimable:
        weights.append(math.log(single_prior)
                       + _grid_evidence(noise, residuals, (s,), phi, [domain.single_grids[s.effect]]))
        holds.append(s.effect == effect)
    for a, b in domain.combos:
        weights.append(math.log(pair_prior) + _grid_evidence(
            noise, residuals, (a, b), phi, [domain.pair_grids[a.effect], domain.pair_grids[b.effect]],
            domain.interaction(a, b)))
        holds.append(effect in (a.effect, b.effect))
    weights = np.array(weights)                                    # (models, m)
    post = np.exp(weights - special.logsumexp(weights, axis=0))
    return post[np.array(holds)].sum(axis=0)


def _measurement_draws(noise: NoiseModel, size: int, rng: np.random.Generator,
                       extra_variance: np.ndarray, scale: float = 1.0) -> np.ndarray:
    """``size`` residuals (size, n) a measured specimen of the baseline would show: the noise
    model's whole covariance (a specimen, the replicates' mean, the measurement uncertainty), with
    ``extra_variance`` (n,) added as in :meth:`NoiseModel.log_likelihood`, times ``scale``."""
    out = np.zeros((size, len(noise.points)))
    for idx, cov in zip(noise.blocks, noise._covariances(extra_variance)):
        out[:, idx] = rng.multivariate_normal(np.zeros(len(idx)), scale * cov, size=size, method="cholesky")
    return out


def claim_check_values(grid: np.ndarray, size: int = CLAIM_CHECK_POINTS) -> np.ndarray:
    """The (at most ``size``) values of an effect's evidence ``grid`` at which
    :func:`claimable_range` draws specimens, evenly spread over it."""
    return np.unique(grid[np.round(np.linspace(0, len(grid) - 1, min(size, len(grid)))).astype(int)])


def claimable_range(noise: NoiseModel, signature: Signature, phi: float, domain: _Domain,
                    size: int = CLAIM_CHECK_POINTS, draws: int = CLAIM_CHECK_DRAWS,
                    seed: int = 0) -> tuple[float, float] | None:
    """The parameter values at which a specimen showing ``signature`` would get the effect claimed:
    where it is resolvable, before any measurement is compared.

    At each of ``size`` values over the effect's evidence grid, ``draws`` specimens are drawn
    that show the effect there: its signature plus a residual of the noise model, with the
    signature's own variance (another specimen responds as one more specimen would) and the
    covariance scaled by ``phi`` (the noise as large as the tempering found it). Each is weighed
    as a measurement would be (every model, its prior, the Occam factor of the effect's
    parameter range); the value is claimable when the effect's probability reaches
    :data:`CLAIM_LEVEL` on at least :data:`CLAIM_RATE` of them. The range runs from the
    smallest to the largest such value; None where none is.

    (Measured, not approximated: up to 2026-12-25 one specimen at the 16th percentile of the
    evidence stood for all, and rolling resistance at 0.55 was called resolvable and then
    named on 4 of 7 specimens: a claim rate the approximation put at five in six.)
    """
    grid = domain.single_grids[signature.effect]
    if not len(grid):
        return None
    thetas = claim_check_values(grid, size)
    rng = np.random.default_rng(seed)
    ok = []
    for theta, s, v in zip(thetas, *signature.table(thetas)):
        residuals = s[None, :] + _measurement_draws(noise, draws, rng, v, phi)
        claimed = int(np.sum(_presence_of_many(noise, residuals, signature.effect, phi, domain) >= CLAIM_LEVEL))
        if claimed >= CLAIM_RATE * draws:
            ok.append(float(theta))
    return (min(ok), max(ok)) if ok else None


def weighed_pairs(points: Points, replicates: np.ndarray, signatures: tuple[Signature, ...],
                  phi: float) -> tuple[tuple[str, str], ...]:
    """The pairs of effects :func:`attribute` weighs (both can be told from noise somewhere in their
    range), from the model's runs alone: the pairs whose joint runs an :class:`Interaction` needs."""
    noise = NoiseModel.from_replicates(points, replicates)
    return tuple((a.effect, b.effect) for a, b in _domain(noise, signatures, phi, True).combos)


def claim_rates(points: Points, replicates: np.ndarray, signatures: tuple[Signature, ...], acting: dict[str, float],
                interactions: tuple[Interaction, ...] = (), temper: Tempering | None = None, pairs: bool = True,
                draws: int = CLAIM_CHECK_DRAWS, seed: int = 0) -> dict[str, float]:
    """How often a specimen showing the ``acting`` effects (one or two, at their parameter values)
    gets each of them claimed, weighed as a measurement would be: :func:`claimable_range`'s draws
    for a given combination. An effect beside another is resolvable where its rate reaches
    :data:`CLAIM_RATE`; one effect can mask another (their measured :class:`Interaction`), and then
    it is not, though it would be alone.
    """
    if not 1 <= len(acting) <= 2:
        raise ValueError(f"one or two acting effects, not {len(acting)}")
    noise = NoiseModel.from_replicates(points, replicates)
    temper = temper or tempering(points, replicates, signatures)
    domain = _domain(noise, signatures, temper.phi, pairs, interactions)
    by_name = {s.effect: s for s in signatures}
    chosen = tuple(by_name[e] for e in acting)
    joint = domain.interaction(*chosen) if len(chosen) == 2 else None
    _, means, variances = _grid_table(chosen, [np.array([float(acting[s.effect])]) for s in chosen], noise, joint)
    residuals = means[0][None, :] + _measurement_draws(noise, draws, np.random.default_rng(seed), variances[0],
                                                         temper.phi)
    return {e: float(np.mean(_presence_of_many(noise, residuals, e, temper.phi, domain) >= CLAIM_LEVEL))
            for e in acting}


def attribute(points: Points, measured: np.ndarray, replicates: np.ndarray,
              signatures: tuple[Signature, ...], pairs: bool = True, interactions: tuple[Interaction, ...] = (),
              temper: Tempering | None = None) -> Attribution:
    """Rank the candidate effects and choose among none, each alone and (``pairs``) each pair.

    A pair's joint response is the sum of its signatures plus its measured ``interaction`` where
    there is one, the sum alone where not.

    Parameters
    ----------
    points : Points
    measured : ndarray, shape (n,)
        The measurements at the points (``points.value``).
    replicates : ndarray, shape (k, n)
        The baseline at ``k >= 2`` seeds.
    signatures : tuple of Signature
    interactions : tuple of Interaction
    temper : Tempering, optional
        :func:`tempering` of these replicates and signatures, if already computed.
    """
    noise = NoiseModel.from_replicates(points, replicates)
    residual = measured - replicates.mean(axis=0)
    temper = temper or tempering(points, replicates, signatures)
    phi = temper.phi
    null_ll = noise.log_likelihood(residual)
    chi2 = noise.whitened_norm2(residual)
    # with the covariance right, the whitened chi2 of noise alone is chi-square(n)
    n = len(points)
    p_value = float(special.gammaincc(n / 2.0, chi2 / (2.0 * phi))) if n else 1.0
    domain = _domain(noise, signatures, phi, pairs, interactions)
    models, singles = _weigh(noise, residual, signatures, phi, domain)
    none = next(m for m in models if not m.effects)
    ranking = []
    for s in signatures:
        fit = singles[s.effect]
        explained, _ = s.at(fit.parameters[0])
        remaining = noise.whitened_norm2(residual - explained)
        span = claimable_range(noise, s, phi, domain)
        snr = max(math.sqrt(noise.whitened_norm2(row)) for row in s.mean)
        ranking.append(Candidate(
            s.effect, s.parameter, fit.parameters[0], (chi2 - remaining) / chi2 if chi2 > 0 else 0.0,
            2.0 * (fit.log_likelihood - null_ll), snr, span is not None, span, float(_presence(models, s.effect)),
            bool(fit.log_evidence > none.log_evidence)))
    ranking.sort(key=lambda c: (c.confidence, c.delta_deviance), reverse=True)
    return Attribution(tuple(ranking), tuple(models), chi2, n, temper, p_value)


def misfit(points: Points, simulated: np.ndarray, sigma: np.ndarray) -> dict:
    """How far a model is from the measurements, overall and per series and quantity.

    Returns ``{"rms": sqrt(mean((sim - meas)^2 / sigma^2)), "per_series": {series: {quantity: rmse}}}``
    (RMSE in the quantity's own unit).
    """
    z = (simulated - points.value) / sigma
    per = {}
    for s in np.unique(points.series):
        for q in np.unique(points.quantity[points.series == s]):
            mask = (points.series == s) & (points.quantity == q)
            per.setdefault(str(s), {})[str(q)] = float(np.sqrt(np.mean((simulated[mask] - points.value[mask]) ** 2)))
    return {"rms": float(np.sqrt(np.mean(z ** 2))), "per_series": per}


__all__ = ["Points", "measured_points", "simulated_at", "smoothed_variance", "specimen_noise", "NoiseModel",
           "Signature", "Interaction", "ModelFit", "Candidate", "Attribution", "Tempering", "tempering", "claim_check_values",
           "claimable_range", "claim_rates", "weighed_pairs", "attribute", "misfit", "QUANTITIES"]
