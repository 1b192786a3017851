"""Permanent-strain accumulation laws: fit, choose, predict with a band, classify.

A DEM run reaches 10^2-10^3 load cycles, a laboratory test 10^4-10^6.
Engineers bridge the gap with accumulation laws fitted to the cycles they
have; this module does the same, from a stated first cycle on (the first
cycles hold the bedding-in, the seating of the platens and the grains,
which no law of the later cycles describes):

======================  ==================================  =====================================
law                     eps(N)                              source
======================  ==================================  =====================================
``logarithmic``         a + b ln N                          Barksdale (1972)
``power``               A N^b                               Monismith et al. (1975), Sweere (1990)
``shakedown``           eps1 + A (1 - (N / N1)^-B), B > 0   Paute, Hornych & Benaben (1996) type
======================  ==================================  =====================================

The limit form is Paute's: eps tends to eps1 + A, approached as a power of
N, so it is the power family with a limit, and the choice between
``power`` and ``shakedown`` asks exactly whether the data show one. N1 is
the first fitted cycle, so eps1 is the strain there (Paute counts from
N1 = 100; a DEM run has fewer cycles). An exponential approach to a limit
was not taken: permanent strain grows with log N over decades, which an
exponential in N cannot follow.

* :func:`fit` fits one law, or every law and picks the lowest AICc
  (``law="auto"``, among the laws :data:`OFFERED` for the runs' cell), to one run or to seed
  replicates: each replicate is fitted (mean and spread of the parameters
  over the seeds) and all their points together (the pooled fit).
* :func:`predict` gives the pooled law at any N with a band (default 90 %)
  that adds the fit's uncertainty, the spread between seeds and the
  scatter of a run about its own curve (see :func:`predict`).
* :func:`classify` names the response from the per-cycle increments:
  plastic shakedown / plastic creep / incremental collapse, the ranges
  A / B / C of Werkmeister, Dawson & Wellner (2001).

Strains are fractions, cycles are load-cycle numbers N >= 1.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np
from scipy import optimize, stats

from post.rundir import to_json as _plain
from srmgen.errors import InputError

LAWS = ("logarithmic", "power", "shakedown")
#: The first cycle fitted unless told otherwise: cycle 1 holds the bedding-in.
DEFAULT_FIRST_CYCLE = 2
LEVEL = 0.90
#: A law's band is adequate when it held at least this fraction of the later cycles in the benchmark
#: (nominal 0.90; a few seeds of strongly correlated cycles measure a coverage to about +-0.1).
ADEQUATE_COVERAGE = 0.80
#: Laws ``auto`` may choose, per cell type (``[specimen] cell``): those whose 90 % band held at least
#: ADEQUATE_COVERAGE of the later cycles in every scheme of benchmarks/bench_accumulation.py on that cell
#: (docs/post.md). Cylinder, 4 seeds x 200 cycles of the diagnosis specimen: worst coverage 0.71
#: (logarithmic), 0.68 (power), 0.47 (shakedown): none. Periodic cell, 4 seeds x 500 cycles: logarithmic
#: 0.90, shakedown 0.85, power 0.40 (a left-out seed's power law runs away).
OFFERED = {"cylinder": {"logarithmic": False, "power": False, "shakedown": False},
           "periodic": {"logarithmic": True, "power": False, "shakedown": True}}
#: Werkmeister's criterion on eps(5000) - eps(3000) (plastic axial strain): below A_LIMIT range A
#: (plastic shakedown), up to B_LIMIT range B (plastic creep), above it range C (incremental collapse).
WERKMEISTER_A_LIMIT = 0.045e-3
WERKMEISTER_B_LIMIT = 0.4e-3
WERKMEISTER_CYCLES = (3000, 5000)
RESPONSES = {"A": "plastic shakedown", "B": "plastic creep", "C": "incremental collapse"}
_PROFILE_POINTS = 161


# ------------------------------------------------------------------ the laws
@dataclass(frozen=True)
class Law:
    """An accumulation law linear in all its parameters but at most one.

    ``eps = basis(N, theta, N1) @ linear``: ``basis`` gives the design
    matrix (n, m) of the m linear parameters for a value ``theta`` of the
    nonlinear one, ``slope`` its derivative in ``theta`` (n, m); the
    parameters are the linear ones, then the nonlinear one.
    """

    name: str
    parameters: tuple
    formula: str
    basis: Callable
    slope: Callable | None = None
    grid: tuple = ()                   # values of the nonlinear parameter the profile search starts from

    @property
    def nonlinear(self) -> bool:
        return self.slope is not None


def _log_basis(n, _theta, _n1):
    return np.column_stack([np.ones_like(n), np.log(n)])


def _power_basis(n, b, _n1):
    return (n ** b)[:, None]


def _power_slope(n, b, _n1):
    return (np.log(n) * n ** b)[:, None]


def _shakedown_basis(n, big_b, n1):
    return np.column_stack([np.ones_like(n), 1.0 - (n / n1) ** -big_b])


def _shakedown_slope(n, big_b, n1):
    return np.column_stack([np.zeros_like(n), np.log(n / n1) * (n / n1) ** -big_b])


LAW = {
    "logarithmic": Law("logarithmic", ("a", "b"), "eps = a + b ln N", _log_basis),
    "power": Law("power", ("A", "b"), "eps = A N^b", _power_basis, _power_slope,
                 tuple(np.linspace(-4.0, 4.0, _PROFILE_POINTS))),
    "shakedown": Law("shakedown", ("eps1", "A", "B"), "eps = eps1 + A (1 - (N/N1)^-B)", _shakedown_basis,
                     _shakedown_slope, tuple(np.geomspace(1e-3, 10.0, _PROFILE_POINTS))),
}


# ------------------------------------------------------------------ results
@dataclass(frozen=True)
class AccumulationFit:
    """A law fitted to one run or to seed replicates.

    Attributes
    ----------
    law, formula : str
    parameters : dict of str to float
        The fit to all points (for replicates: the pooled fit).
    covariance : tuple of tuple of float, shape (p, p)
        Of ``parameters``: s^2 (J^T J)^-1 at the optimum (J the Jacobian of
        the law in its parameters, s^2 = RSS / (n - p)), times ``inflation``.
    parameter_mean, parameter_spread : dict of str to float
        Mean and standard deviation (ddof 1) of the replicates' parameters;
        the single run's parameters and NaN for one run.
    replicates : tuple of AccumulationFit
        One fit per replicate (empty for one run).
    aicc : float
        n ln(RSS / n) + 2k + 2k(k + 1) / (n - k - 1), k = p + 1 (the
        variance counts), of the pooled fit.
    first_cycle, last_cycle : float
        The cycles fitted; ``first_cycle`` is also N1 of the shakedown law.
    n_points, n_runs : int
    rss : float
        Residual sum of squares (fraction^2).
    noise_sd : float
        Scatter of a run about its own curve: for replicates the root mean of
        the replicates' residual variances, else the run's.
    walk_sd : float
        Random-walk part of that scatter, per sqrt(cycle): a run's strain
        wanders from its curve by steps of this sd each cycle (see
        :func:`random_walk_sd`); for replicates the root mean of theirs.
    autocorrelation : float
        Lag-1 autocorrelation of the residuals within each run.
    inflation : float
        (1 + rho) / (1 - rho) for rho > 0, else 1: the variance factor of an
        AR(1) residual, so serially correlated residuals (a cumulative strain
        wanders about its curve) do not pass for independent information.
    at_bound : bool
        The nonlinear parameter ended on its search bound.
    candidates : dict of str to float
        AICc of every law tried when the law was chosen automatically.
    """

    law: str
    formula: str
    parameters: dict
    covariance: tuple
    parameter_mean: dict
    parameter_spread: dict
    replicates: tuple
    aicc: float
    first_cycle: float
    last_cycle: float
    n_points: int
    n_runs: int
    rss: float
    noise_sd: float
    walk_sd: float
    autocorrelation: float
    inflation: float
    at_bound: bool
    candidates: dict = field(default_factory=dict)

    @property
    def dof(self) -> int:
        return self.n_points - len(self.parameters)

    @property
    def limit(self) -> float | None:
        """The strain the shakedown law tends to (eps1 + A); None for the unbounded laws."""
        if self.law != "shakedown":
            return None
        return self.parameters["eps1"] + self.parameters["A"]

    def value(self, cycles) -> np.ndarray:
        """The pooled law at ``cycles``, shape as given."""
        return _value(LAW[self.law], np.asarray(cycles, dtype=float), self.theta, self.first_cycle)

    @property
    def theta(self) -> np.ndarray:
        return np.array([self.parameters[p] for p in LAW[self.law].parameters])

    def predict(self, cycles, level: float = LEVEL) -> "Prediction":
        return predict(self, cycles, level)

    def to_json(self) -> dict:
        """Plain JSON (NaN -> None): parameters, spreads, the criteria, the replicates' parameters."""
        keys = ("law", "formula", "parameters", "parameter_mean", "parameter_spread", "aicc", "first_cycle",
                "last_cycle", "n_points", "n_runs", "rss", "noise_sd", "walk_sd", "autocorrelation", "inflation",
                "at_bound", "candidates")
        out = {k: getattr(self, k) for k in keys}
        out["limit"] = self.limit
        out["replicate_parameters"] = [r.parameters for r in self.replicates]
        return _plain(out)


@dataclass(frozen=True)
class Prediction:
    """The pooled law at cycles N with its band.

    Attributes
    ----------
    cycles, value, lower, upper : ndarray, shape (m,)
        N, the law's value and the band (fractions).
    sd : ndarray, shape (m,)
        sqrt(fit_sd^2 + seed_sd^2 + noise_sd^2 + walk_sd^2).
    fit_sd, seed_sd : ndarray, shape (m,)
        Uncertainty of the pooled curve, and the spread of the replicates'
        curves about it (0 for one run: not known).
    noise_sd : float
        Scatter of a run about its own curve.
    walk_sd : ndarray, shape (m,)
        Its random walk since the last fitted cycle (0 up to that cycle).
    dof : ndarray, shape (m,)
        Welch-Satterthwaite degrees of freedom of ``sd``.
    level : float
    law : str
    """

    cycles: np.ndarray
    value: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    sd: np.ndarray
    fit_sd: np.ndarray
    seed_sd: np.ndarray
    noise_sd: float
    walk_sd: np.ndarray
    dof: np.ndarray
    level: float
    law: str

    def inside(self, truth) -> np.ndarray:
        """Whether each value of ``truth`` (shape (m,)) lies in the band."""
        truth = np.asarray(truth, dtype=float)
        return (truth >= self.lower) & (truth <= self.upper)


@dataclass(frozen=True)
class Shakedown:
    """The response class from the per-cycle increments.

    Attributes
    ----------
    range : str
        ``A``, ``B`` or ``C`` (Werkmeister, Dawson & Wellner 2001).
    response : str
        ``plastic shakedown`` (A), ``plastic creep`` (B, ratcheting),
        ``incremental collapse`` (C).
    slope, slope_low, slope_high : float
        s of the increment rate d eps / d N ~ c N^s and its interval at
        ``level``: s < -1 sums to a limit (A), -1 <= s <= 0 grows without
        bound but decelerates (B), s > 0 accelerates (C).
    level : float
    certain : bool
        The interval lies in one range.
    werkmeister_increment : float or None
        eps(5000) - eps(3000) when the data reach N = 5000 (interpolated
        linearly in N), else None.
    werkmeister_range : str or None
        Its range by Werkmeister's limits (:data:`WERKMEISTER_A_LIMIT`,
        :data:`WERKMEISTER_B_LIMIT`; they concern plastic axial strain).
    first_cycle, last_cycle : float
    n_increments : int
    """

    range: str
    response: str
    slope: float
    slope_low: float
    slope_high: float
    level: float
    certain: bool
    werkmeister_increment: float | None
    werkmeister_range: str | None
    first_cycle: float
    last_cycle: float
    n_increments: int

    def to_json(self) -> dict:
        return _plain(dict(self.__dict__))


# ------------------------------------------------------------------ fitting
def offered_for(cells) -> dict:
    """The laws ``auto`` may choose for runs of these cell types: those :data:`OFFERED` in every one.

    ``cells``: cell names (``"cylinder"``, ``"periodic"``); an unknown or empty set offers none.
    """
    cells = set(cells)
    return {law: bool(cells) and all(OFFERED.get(c, {}).get(law, False) for c in cells) for law in LAWS}


def fit(runs, law: str = "auto", first_cycle: float = DEFAULT_FIRST_CYCLE, last_cycle: float | None = None,
        offered: dict | None = None) -> AccumulationFit:
    """Fit an accumulation law to one run or to seed replicates.

    Parameters
    ----------
    runs : sequence of (cycles, strain)
        One pair of arrays (shape (n_i,), N and plastic strain, fractions)
        per run; several pairs are replicates (other seeds) of one test.
    law : str
        One of :data:`LAWS`, or ``auto``: every law is fitted and the lowest
        AICc among the laws ``offered`` wins.
    first_cycle, last_cycle : float
        The cycles fitted, first_cycle <= N <= last_cycle (default: all from
        first_cycle on).
    offered : dict of str to bool, optional
        Laws ``auto`` may choose (default: those offered in every cell,
        :func:`offered_for`; a caller that knows its runs' cell passes
        ``offered_for({cell})``).

    Returns
    -------
    AccumulationFit

    Raises
    ------
    InputError
        ``law`` unknown, or ``auto`` with no law offered; ``first_cycle``
        below 1; ``cycles`` with fewer points in the range than the law has
        parameters plus two.
    """
    if law == "auto":
        return _auto(runs, first_cycle, last_cycle, offered_for(OFFERED) if offered is None else offered)
    if law not in LAW:
        raise InputError("law", f"{law!r} is unknown", ", ".join(LAWS + ("auto",)))
    if first_cycle < 1:
        raise InputError("first_cycle", f"{first_cycle:g}", ">= 1 (N = 0 has no log)")
    data = [_window(np.asarray(n, dtype=float), np.asarray(e, dtype=float), first_cycle, last_cycle)
            for n, e in runs]
    if not data:
        raise InputError("runs", "no run given", ">= 1 run of (cycles, strain)")
    pooled = _fit_points(LAW[law], data, first_cycle)
    if len(data) == 1:
        return pooled
    replicates = tuple(_fit_points(LAW[law], [d], first_cycle) for d in data)
    table = np.array([[r.parameters[p] for p in LAW[law].parameters] for r in replicates])
    noise = math.sqrt(np.mean([r.noise_sd ** 2 for r in replicates]))
    walk = math.sqrt(np.mean([r.walk_sd ** 2 for r in replicates]))
    names = LAW[law].parameters
    return _replace(pooled, replicates=replicates, noise_sd=noise, walk_sd=walk,
                    parameter_mean=dict(zip(names, table.mean(axis=0).tolist())),
                    parameter_spread=dict(zip(names, table.std(axis=0, ddof=1).tolist())))


def fit_all(runs, first_cycle: float = DEFAULT_FIRST_CYCLE, last_cycle: float | None = None) -> dict:
    """Every law fitted to ``runs`` (as :func:`fit`): dict of law name to AccumulationFit."""
    return {name: fit(runs, name, first_cycle, last_cycle) for name in LAWS}


def _auto(runs, first_cycle, last_cycle, offered) -> AccumulationFit:
    allowed = [name for name in LAWS if offered.get(name)]
    if not allowed:
        raise InputError("law", "auto: no law is offered (none held its 90 % band in >= "
                         f"{ADEQUATE_COVERAGE:.0%} of the later cycles in benchmarks/bench_accumulation.py)",
                         "a law named explicitly: " + ", ".join(LAWS))
    fits = fit_all(runs, first_cycle, last_cycle)
    best = min(allowed, key=lambda name: fits[name].aicc)
    return _replace(fits[best], candidates={name: f.aicc for name, f in fits.items()})


def _replace(fitted: AccumulationFit, **changes) -> AccumulationFit:
    return AccumulationFit(**{**fitted.__dict__, **changes})


def _window(cycles, strain, first_cycle, last_cycle):
    keep = (cycles >= first_cycle) & np.isfinite(strain) & np.isfinite(cycles)
    if last_cycle is not None:
        keep &= cycles <= last_cycle
    order = np.argsort(cycles[keep])
    return cycles[keep][order], strain[keep][order]


def _value(law: Law, n, theta, n1) -> np.ndarray:
    m = len(theta) - law.nonlinear
    return _design(law, n, theta, n1) @ theta[:m]


def _design(law: Law, n, theta, n1) -> np.ndarray:
    return law.basis(n, theta[-1] if law.nonlinear else None, n1)


def _jacobian(law: Law, n, theta, n1) -> np.ndarray:
    m = len(theta) - law.nonlinear
    basis = _design(law, n, theta, n1)
    if not law.nonlinear:
        return basis
    return np.column_stack([basis, law.slope(n, theta[-1], n1) @ theta[:m]])


def _linear(law: Law, n, eps, weights, theta_nl, n1):
    """Best linear parameters for a value of the nonlinear one: (coefficients, weighted RSS)."""
    basis = law.basis(n, theta_nl, n1) * np.sqrt(weights)[:, None]
    target = eps * np.sqrt(weights)
    coef, *_ = np.linalg.lstsq(basis, target, rcond=None)
    return coef, float(np.sum((target - basis @ coef) ** 2))


def least_squares(law: Law, n, eps, n1, weights=None) -> tuple[np.ndarray, bool]:
    """The law's least-squares parameters (variable projection) and whether they sit on the search bound.

    The nonlinear parameter is found by a grid search over ``law.grid`` of
    the profile RSS (the linear parameters solved exactly at each value),
    refined by Brent's method between the grid neighbours of the best
    point; no starting guess, so no local minimum from a bad one.
    """
    weights = np.ones_like(n) if weights is None else np.asarray(weights, dtype=float)
    if not law.nonlinear:
        return _linear(law, n, eps, weights, None, n1)[0], False
    grid = np.array(law.grid)
    profile = np.array([_linear(law, n, eps, weights, g, n1)[1] for g in grid])
    i = int(np.nanargmin(profile))
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, len(grid) - 1)]
    best = optimize.minimize_scalar(lambda g: _linear(law, n, eps, weights, g, n1)[1], bounds=(lo, hi),
                                    method="bounded", options={"xatol": 1e-10 * max(1.0, abs(grid[i]))})
    theta_nl = float(best.x) if best.fun <= profile[i] else float(grid[i])
    coef = _linear(law, n, eps, weights, theta_nl, n1)[0]
    at_bound = i in (0, len(grid) - 1) and np.isclose(theta_nl, grid[i], rtol=1e-6, atol=1e-9)
    return np.r_[coef, theta_nl], bool(at_bound)


def _fit_points(law: Law, data, first_cycle) -> AccumulationFit:
    n = np.concatenate([d[0] for d in data])
    eps = np.concatenate([d[1] for d in data])
    p = len(law.parameters)
    if len(n) < p + 2:
        raise InputError("cycles", f"{len(n)} point(s) from cycle {first_cycle:g} on for the {law.name} law",
                         f">= {p + 2} cycles (its {p} parameters, the variance and one to spare)")
    theta, at_bound = least_squares(law, n, eps, first_cycle)
    residual = eps - _value(law, n, theta, first_cycle)
    rss = float(residual @ residual)
    per_run = [residual[s] for s in _run_slices([len(d[0]) for d in data])]
    rho = lag_one_autocorrelation(per_run)
    inflation = (1 + rho) / (1 - rho) if rho > 0 else 1.0
    cov = _covariance(_jacobian(law, n, theta, first_cycle), rss / (len(n) - p)) * inflation
    names = law.parameters
    params = dict(zip(names, theta.tolist()))
    nan = dict.fromkeys(names, math.nan)
    return AccumulationFit(law.name, law.formula, params, tuple(map(tuple, cov.tolist())), params, nan, (),
                           aicc(rss, len(n), p), float(first_cycle), float(n.max()), len(n), len(data), rss,
                           math.sqrt(rss / (len(n) - p)), random_walk_sd(per_run, [d[0] for d in data]), rho,
                           inflation, at_bound)


def _run_slices(lengths) -> list[slice]:
    """Slices of each run's points in their concatenation."""
    ends = np.cumsum(lengths)
    return [slice(int(e - k), int(e)) for e, k in zip(ends, lengths)]


def _covariance(jacobian, variance) -> np.ndarray:
    # pinv: a law whose parameters the data cannot separate gets a huge, not a failing, covariance
    return variance * np.linalg.pinv(jacobian.T @ jacobian)


def aicc(rss: float, n: int, p: int) -> float:
    """Corrected Akaike criterion of a least-squares fit with p parameters (k = p + 1 with the variance)."""
    k = p + 1
    if n - k - 1 <= 0:
        return math.inf
    return n * math.log(max(rss, 1e-300) / n) + 2 * k + 2 * k * (k + 1) / (n - k - 1)


def random_walk_sd(residuals: Sequence[np.ndarray], cycles: Sequence[np.ndarray]) -> float:
    """Per-cycle step sd q of the random-walk part of residuals = random walk + white noise.

    In that model (a local-level model) the residual's changes
    d_j = r_j+1 - r_j over dN_j cycles have variance q^2 dN + 2 sigma^2 and
    lag-1 autocovariance -sigma^2 (sigma the white noise's sd); so, by the
    method of moments over the changes of every run, sigma^2 =
    max(0, -gamma_1) and q^2 = max(0, (gamma_0 - 2 sigma^2) / mean dN).
    White noise alone gives q near 0; a strain that wanders from its curve
    (each cycle's permanent increment partly random) gives q > 0, and the
    wander grows as q sqrt(cycles) beyond the fitted range, which no
    covariance of the curve expresses.
    """
    changes = [(np.diff(r), np.diff(n)) for r, n in zip(residuals, cycles) if len(r) > 2]
    if not changes:
        return 0.0
    d = np.concatenate([c for c, _ in changes])
    lag = np.concatenate([c[:-1] * c[1:] for c, _ in changes])
    white = max(0.0, -float(lag.mean())) if len(lag) else 0.0
    steps = float(np.concatenate([dn for _, dn in changes]).mean())
    return math.sqrt(max(0.0, (float(np.mean(d ** 2)) - 2.0 * white) / steps))


def lag_one_autocorrelation(series: Sequence[np.ndarray]) -> float:
    """Lag-1 autocorrelation of residuals, pairs taken within each series only (0 if there are none)."""
    pairs = [(r[:-1], r[1:]) for r in series if len(r) > 2]
    if not pairs:
        return 0.0
    lead, lag = (np.concatenate(side) for side in zip(*pairs))
    denominator = float(np.concatenate(series) @ np.concatenate(series))
    return float(np.clip(lead @ lag / denominator, -0.99, 0.99)) if denominator > 0 else 0.0


# ------------------------------------------------------------------ prediction
def predict(fitted: AccumulationFit, cycles, level: float = LEVEL) -> Prediction:
    """The pooled law at ``cycles`` with a ``level`` band for the strain of a run of this test.

    The band is value +- t_q sd, sd^2 = fit_sd^2 + seed_sd^2 + noise_sd^2 + walk_sd^2:

    * one run: fit_sd^2 = g^T C g (delta method: g the law's gradient in its
      parameters at N, C the fit's covariance, AR(1)-inflated); seed_sd = 0
      (one run cannot show it);
    * replicates (R seeds): with S^2 the variance of the R fitted curves at N
      and v their mean own fit variance (g^T C_s g), the pooled curve is
      uncertain by the standard error of a mean of R curves, fit_sd^2 =
      S^2 / R, and a new seed's curve departs from the mean by seed_sd^2 =
      max(0, S^2 - v) (a method-of-moments random effect). The seeds, not the
      pooled Jacobian, carry this: their offsets are what the pooled fit's
      residuals are not independent of;
    * noise_sd^2: a run's scatter about its own curve in the fitted range;
    * walk_sd^2 = q^2 max(0, N - last fitted cycle): the random walk a run's
      strain makes away from its curve after the fitted range
      (:func:`random_walk_sd`), which grows with the horizon;

    and t_q the Student quantile for Welch-Satterthwaite degrees of freedom
    (R - 1 for the two seed terms together, both being S^2; n - p for the
    others): three seeds give a wide band, as three seeds should.

    The Jacobian covariance was chosen over a residual bootstrap: the
    residuals of a cumulative strain are serially correlated, which breaks
    the bootstrap's exchangeability as much as the covariance's
    independence; the AR(1) inflation corrects the covariance for it at no
    cost, and the seeds bring in what one run cannot show.
    benchmarks/bench_accumulation.py measures whether the band holds.

    Parameters
    ----------
    fitted : AccumulationFit
    cycles : array_like, shape (m,)
    level : float
        Two-sided coverage of the band (0 < level < 1).

    Returns
    -------
    Prediction
    """
    n = np.atleast_1d(np.asarray(cycles, dtype=float))
    law = LAW[fitted.law]
    value = fitted.value(n)
    resid_dof = max(fitted.dof, 1)
    if fitted.replicates:
        r = len(fitted.replicates)
        spread = np.array([f.value(n) for f in fitted.replicates]).var(axis=0, ddof=1)
        own = np.mean([_curve_variance(law, f, n) for f in fitted.replicates], axis=0)
        fit_var, seed_var = spread / r, np.maximum(spread - own, 0.0)
        curve_dof = r - 1                 # both terms come from the one S^2: one term of R - 1 dof
    else:
        fit_var, seed_var = _curve_variance(law, fitted, n), np.zeros_like(n)
        curve_dof = resid_dof
    noise_var = fitted.noise_sd ** 2
    walk_var = fitted.walk_sd ** 2 * np.maximum(n - fitted.last_cycle, 0.0)
    total = fit_var + seed_var + noise_var + walk_var
    denominator = (fit_var + seed_var) ** 2 / curve_dof + (noise_var + walk_var) ** 2 / resid_dof
    dof = np.divide(total ** 2, denominator, out=np.full_like(total, np.inf), where=denominator > 0)
    half = stats.t.ppf(0.5 + level / 2, dof) * np.sqrt(total)
    return Prediction(n, value, value - half, value + half, np.sqrt(total), np.sqrt(fit_var), np.sqrt(seed_var),
                      fitted.noise_sd, np.sqrt(walk_var), dof, level, fitted.law)


def _curve_variance(law: Law, fitted: AccumulationFit, n) -> np.ndarray:
    gradient = _jacobian(law, n, fitted.theta, fitted.first_cycle)
    return np.einsum("ij,jk,ik->i", gradient, np.array(fitted.covariance), gradient)


# ------------------------------------------------------------------ the response class
def classify(runs, first_cycle: float = DEFAULT_FIRST_CYCLE, last_cycle: float | None = None,
             level: float = LEVEL) -> Shakedown:
    """Plastic shakedown, plastic creep or incremental collapse, from the per-cycle increments.

    The increment rate r = (eps_j+1 - eps_j) / (N_j+1 - N_j) of each run,
    at N = sqrt(N_j N_j+1), is fitted by r = c N^s; s < -1: the increments
    sum to a limit (range A, plastic shakedown); -1 <= s <= 0: the strain
    grows without bound but slower and slower (B, plastic creep); s > 0: it
    accelerates (C, incremental collapse).

    Each increment weighs (N_j+1 - N_j) / N: every decade of N counts the
    same, so the few large increments of the first cycles do not decide
    alone a slope that is about the long run (unweighted, a fast early
    settling reads as shakedown while a slow creep goes on). Those weights
    are not inverse variances, so the interval of s comes from the sandwich
    (heteroscedasticity-consistent) covariance, times the AR(1) factor of
    the residuals; the increments of a cumulative strain are close to
    independent where its values are not, so that interval is meaningful.

    When the data reach N = 5000, Werkmeister's own criterion on
    eps(5000) - eps(3000) is given as well (:data:`WERKMEISTER_A_LIMIT`,
    :data:`WERKMEISTER_B_LIMIT`, for plastic axial strain).

    Parameters
    ----------
    runs : sequence of (cycles, strain)
        As for :func:`fit`; replicates' increments are fitted together.
    first_cycle, last_cycle : float
    level : float

    Returns
    -------
    Shakedown
    """
    rates, mids, steps = [], [], []
    for cycles, strain in runs:
        n, eps = _window(np.asarray(cycles, dtype=float), np.asarray(strain, dtype=float), first_cycle, last_cycle)
        dn = np.diff(n)
        rates.append(np.diff(eps) / dn)
        mids.append(np.sqrt(n[:-1] * n[1:]))
        steps.append(dn)
    rate, mid, step = (np.concatenate(x) if x else np.zeros(0) for x in (rates, mids, steps))
    if len(rate) < 4:
        raise InputError("cycles", f"{len(rate)} increment(s) from cycle {first_cycle:g} on",
                         ">= 4 increments (5 cycles)")
    law = LAW["power"]
    weight = step / mid
    theta, _ = least_squares(law, mid, rate, first_cycle, weight)
    residual = rate - _value(law, mid, theta, first_cycle)
    rho = lag_one_autocorrelation([residual[s] for s in _run_slices([len(r) for r in rates])])
    inflation = (1 + rho) / (1 - rho) if rho > 0 else 1.0
    cov = sandwich(_jacobian(law, mid, theta, first_cycle), weight, residual) * inflation
    half = stats.t.ppf(0.5 + level / 2, len(rate) - 2) * math.sqrt(max(cov[1, 1], 0.0))
    slope = float(theta[1])
    low, high = slope - half, slope + half
    werkmeister = _werkmeister(runs)
    return Shakedown(_range_of_slope(slope), RESPONSES[_range_of_slope(slope)], slope, low, high, level,
                     _range_of_slope(low) == _range_of_slope(high), werkmeister,
                     None if werkmeister is None else _werkmeister_range(werkmeister), float(first_cycle),
                     float(mid.max()) if len(mid) else math.nan, len(rate))


def sandwich(jacobian, weights, residual) -> np.ndarray:
    """Heteroscedasticity-consistent covariance of a weighted least-squares fit (HC1).

    B^-1 (sum_i w_i^2 r_i^2 J_i J_i^T) B^-1 n / (n - p), B = sum_i w_i J_i J_i^T.
    """
    n, p = jacobian.shape
    bread = np.linalg.pinv(jacobian.T @ (weights[:, None] * jacobian))
    meat = (jacobian * ((weights * residual) ** 2)[:, None]).T @ jacobian
    return bread @ meat @ bread * n / (n - p)


def _range_of_slope(s: float) -> str:
    return "A" if s < -1 else ("B" if s <= 0 else "C")


def _werkmeister(runs) -> float | None:
    """Mean over the runs of eps(5000) - eps(3000), linear in N; None unless every run reaches 5000."""
    lo, hi = WERKMEISTER_CYCLES
    values = []
    for cycles, strain in runs:
        n, eps = np.asarray(cycles, dtype=float), np.asarray(strain, dtype=float)
        if n.size == 0 or n.min() > lo or n.max() < hi:
            return None
        order = np.argsort(n)
        values.append(float(np.interp(hi, n[order], eps[order]) - np.interp(lo, n[order], eps[order])))
    return float(np.mean(values)) if values else None


def _werkmeister_range(increment: float) -> str:
    return "A" if increment < WERKMEISTER_A_LIMIT else ("B" if increment <= WERKMEISTER_B_LIMIT else "C")
