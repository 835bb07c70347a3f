"""Statistics that can fail: block-bootstrap errors of linear fits, alpha with relative weights,
power-law exponents with intervals, and an equivalence test (TOST) for "independent of g".

Everything here is plain numpy (scipy only for Student-t quantiles, loaded on first use) and
deterministic: bootstraps use a fixed seed unless one is passed.

* Block bootstrap (`block_bootstrap_lstsq`). DEM force noise in a(z) is correlated over many
  output intervals (at 10 kHz the lag-1 autocorrelation is ~0.99, where a clipped AR(1) inflation
  saturates). The residuals of the least-squares fit y = X p are resampled in circular blocks of
  length l and added back to the fitted values; the spread of the refitted p over B resamples is
  its standard error. l is twice the first lag at which the residuals' autocorrelation drops
  below 0 (`block_length`), at least 1 and at most n/5 (so at least five blocks).
* Relative weights (`fit_alpha_relative`). With kappa_i = alpha g_i (1 + e_i), e_i of constant
  relative spread, the weighted least squares of kappa = alpha g with weights 1/g_i^2 is the mean
  of r_i = kappa_i / g_i; its SE is sd(r)/sqrt(n) and the interval uses Student t (n-1 dof).
* Power law (`fit_power_law`): ln y = ln A + s ln g by OLS, s with a Student-t interval.
* Equivalence (`equivalence_trend`): the change of y per decade of g, relative (the slope of
  ln y against log10 g). Two one-sided tests at level 5 % each: the 90 % interval of the slope
  inside (-bound, +bound) -> "passed" (equivalence shown); the 90 % interval entirely outside
  -> "failed" (a trend larger than the bound shown); otherwise "undecided" (too few or too noisy
  runs to tell).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from orchestrator.core.errors import FitError, SpecError
from orchestrator.analysis.kinematics import jsonable

N_BOOT = 400
BOOT_SEED = 20261215


def t_quantile(p: float, dof: float) -> float:
    """Quantile p of Student's t with dof degrees of freedom."""
    from scipy import stats

    return float(stats.t.ppf(p, dof))


def block_length(resid: np.ndarray) -> int:
    """Block length [samples] for the bootstrap: 2 x the first lag where the residuals'
    autocorrelation is <= 0, clipped to [1, n // 5]."""
    r = np.asarray(resid, dtype=float) - float(np.mean(resid))
    n = r.size
    cap = max(1, n // 5)
    if n < 10:
        return 1
    f = np.fft.rfft(r, 2 * n)
    acf = np.fft.irfft(f * np.conj(f))[:n]
    if not acf[0] > 0:
        return 1
    neg = np.flatnonzero(acf[1:] <= 0)
    lag = int(neg[0]) + 1 if neg.size else n
    return int(min(max(1, 2 * lag), cap))


def circular_block_indices(n: int, block: int, n_boot: int, rng: np.random.Generator) -> np.ndarray:
    """(n_boot, n) indices of a circular block bootstrap with block length `block`."""
    k = -(-n // block)
    starts = rng.integers(0, n, size=(n_boot, k))
    idx = (starts[:, :, None] + np.arange(block)[None, None, :]).reshape(n_boot, k * block)[:, :n]
    return idx % n


@dataclass(frozen=True)
class BootFit:
    """y = X p by least squares, with block-bootstrap standard errors and covariance."""

    params: np.ndarray
    se: np.ndarray
    cov: np.ndarray
    rms_residual: float
    block_len: int
    n_boot: int
    n: int
    boot: np.ndarray  # (n_boot, n_params) refitted parameters


def block_bootstrap_lstsq(
    X: np.ndarray,
    y: np.ndarray,
    *,
    n_boot: int = N_BOOT,
    block_len: int | None = None,
    seed: int = BOOT_SEED,
) -> BootFit:
    """Least squares y = X p (X: n x k, no intercept unless a column of ones is passed) with the
    residual circular block bootstrap described in the module docstring."""
    X = np.asarray(X, dtype=float)
    if X.ndim == 1:
        X = X[:, None]
    y = np.asarray(y, dtype=float)
    n, k = X.shape
    if n < k + 2:
        raise FitError(
            f"least squares with {k} parameter(s) needs at least {k + 2} points, got {n}"
        )
    G = X.T @ X
    if not np.all(np.isfinite(G)) or np.linalg.cond(G) > 1e14:
        raise FitError("degenerate fit: the regressors are zero or collinear on the fit window")
    P = np.linalg.solve(G, X.T)  # k x n: p = P y
    p = P @ y
    r = y - X @ p
    blk = block_length(r) if block_len is None else int(block_len)
    rng = np.random.default_rng(seed)
    idx = circular_block_indices(n, blk, n_boot, rng)
    boot = p[None, :] + (r[idx] @ P.T)  # p* = P (X p + r*) = p + P r*
    cov = np.atleast_2d(np.cov(boot, rowvar=False))
    return BootFit(p, np.sqrt(np.diag(cov)), cov, math.sqrt(float(r @ r) / n), blk, n_boot, n, boot)


def _arrays(
    what: str, g: Any, y: Any, y_name: str, min_n: int = 3, groups: Any = None
) -> tuple[np.ndarray, np.ndarray, int, int] | tuple[np.ndarray, np.ndarray, int, int, np.ndarray]:
    g = np.asarray(g, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    if g.size != y.size:
        raise SpecError(f"{what}: g_eff_m_s2 has {g.size} values, {y_name} {y.size}", path=y_name)
    grp = None if groups is None else np.asarray(groups).ravel()
    if grp is not None and grp.size != g.size:
        raise SpecError(f"{what}: groups has {grp.size} values, g_eff_m_s2 {g.size}", path="groups")
    keep = ~(np.isnan(g) | np.isnan(y))
    g, y = g[keep], y[keep]
    grp = None if grp is None else grp[keep]
    for name, a in (("g_eff_m_s2", g), (y_name, y)):
        if not np.all(np.isfinite(a)):
            bad = a[~np.isfinite(a)][0]
            raise SpecError(
                f"{what}: {name} = {bad!r} must be finite",
                path=name,
                value=float(bad),
                valid="finite",
            )
        if np.any(a <= 0):  # a fitted kappa can come out <= 0: the fit fails, the input is valid
            raise FitError(
                f"{what}: {name} = {a[a <= 0][0]!r}; this fit needs every value > 0 "
                "(it works on ratios or logarithms)"
            )
    if g.size < min_n or np.unique(g).size < 2:
        raise FitError(
            f"{what} needs at least {min_n} runs with finite {y_name} at 2 or more distinct "
            f"g_eff_m_s2; got {g.size} usable ({int((~keep).sum())} dropped: NaN)"
        )
    if groups is not None:
        return g, y, int(g.size), int((~keep).sum()), grp
    return g, y, int(g.size), int((~keep).sum())


@dataclass(frozen=True)
class RelativeAlphaFit:
    """alpha [N s^2/m^2] = mean of kappa/g (WLS of kappa = alpha g with weights 1/g^2)."""

    alpha_N_s2_m2: float
    alpha_se_N_s2_m2: float
    alpha_ci95_low_N_s2_m2: float
    alpha_ci95_high_N_s2_m2: float
    rel_scatter: float  # sd(kappa/g) / alpha [1]
    n_used: int
    n_dropped: int

    def to_dict(self) -> dict[str, Any]:
        return {k: jsonable(v) for k, v in self.__dict__.items()}


def fit_alpha_relative(g_eff_m_s2: Sequence[float], kappa_N_m: Sequence[float]) -> RelativeAlphaFit:
    """alpha from kappa = alpha g (1 + e), e of constant relative spread: alpha = mean(kappa/g)."""
    g, k, n, nd = _arrays("relative alpha fit", g_eff_m_s2, kappa_N_m, "kappa_N_m")
    r = k / g
    a = float(r.mean())
    sd = float(r.std(ddof=1))
    se = sd / math.sqrt(n)
    q = t_quantile(0.975, n - 1)
    return RelativeAlphaFit(a, se, a - q * se, a + q * se, sd / a, n, nd)


@dataclass(frozen=True)
class PowerLaw:
    """ln y = ln A + s ln g_eff: exponent s with its 95 % interval (Student t, n - 2 dof)."""

    exponent: float
    exponent_se: float
    exponent_ci95_low: float
    exponent_ci95_high: float
    prefactor: float  # y at g_eff = 1 m/s^2
    expected: float  # the exponent the theory predicts
    n_used: int
    n_dropped: int

    @property
    def consistent(self) -> bool:
        """True if the expected exponent lies in the 95 % interval."""
        return self.exponent_ci95_low <= self.expected <= self.exponent_ci95_high

    def to_dict(self) -> dict[str, Any]:
        d = {k: jsonable(v) for k, v in self.__dict__.items()}
        d["consistent"] = self.consistent
        return d


def _ols(
    x: np.ndarray, y: np.ndarray, groups: np.ndarray | None = None
) -> tuple[float, float, float, int]:
    """y = p0 + p1 x (one intercept per group if groups is given, a common slope): (p1, se(p1),
    p0 of the pooled means, dof = n - n_groups - 1)."""
    if groups is None:
        groups = np.zeros(x.size)
    xd, yd = x.astype(float).copy(), y.astype(float).copy()
    labels = np.unique(groups)
    for lab in labels:
        sel = groups == lab
        xd[sel] -= xd[sel].mean()
        yd[sel] -= yd[sel].mean()
    sxx = float(xd @ xd)
    dof = x.size - labels.size - 1
    if not sxx > 0 or dof < 1:
        raise FitError(
            f"slope fit: {x.size} runs in {labels.size} group(s) leave {dof} degrees of "
            "freedom or no spread in g_eff within a group; need more runs or g values"
        )
    p1 = float(xd @ yd) / sxx
    r = yd - p1 * xd
    p0 = float(y.mean() - p1 * x.mean())
    return p1, math.sqrt(float(r @ r) / dof / sxx), p0, dof


def fit_power_law(
    g_eff_m_s2: Sequence[float],
    y: Sequence[float],
    *,
    expected: float = 1.0,
    name: str = "kappa_N_m",
    groups: Sequence[Any] | None = None,
) -> PowerLaw:
    """Exponent s of y = A g_eff^s (kappa: the paper's s = 1; t_sink: -1/2). groups (e.g. the
    intruder mass of each run): one prefactor per group, a common exponent."""
    g, yy, n, nd, grp = _arrays(
        f"power law of {name}",
        g_eff_m_s2,
        y,
        name,
        groups=np.zeros(np.size(y)) if groups is None else groups,
    )
    s, se, lnA, dof = _ols(np.log(g), np.log(yy), grp)
    q = t_quantile(0.975, dof)
    return PowerLaw(s, se, s - q * se, s + q * se, math.exp(lnA), float(expected), n, nd)


@dataclass(frozen=True)
class Equivalence:
    """TOST of "y does not depend on g_eff": relative change per decade within +-bound."""

    verdict: str  # passed | failed | undecided
    bound_rel_per_decade: float  # the stated bound (e.g. 0.05 = 5 % per decade)
    slope_rel_per_decade: float  # d ln y / d log10 g_eff
    slope_se_rel_per_decade: float
    ci90_low_rel_per_decade: float
    ci90_high_rel_per_decade: float
    p_equivalence: float  # TOST p-value (max of the two one-sided p's)
    decades: float  # log10(g_max / g_min)
    n_used: int
    n_dropped: int

    def to_dict(self) -> dict[str, Any]:
        return {k: jsonable(v) for k, v in self.__dict__.items()}


def equivalence_trend(
    g_eff_m_s2: Sequence[float],
    y: Sequence[float],
    *,
    bound_rel_per_decade: float = 0.05,
    name: str = "z_sink_m",
    groups: Sequence[Any] | None = None,
) -> Equivalence:
    """Two one-sided tests (5 % each) of |d ln y / d log10 g_eff| < bound [1 per decade].

    passed: the 90 % interval lies inside (-bound, bound); failed: it lies entirely outside;
    undecided: otherwise. Needs 3 runs at 2 or more distinct g_eff. groups (e.g. intruder mass):
    one level per group, a common slope (a mass sweep's z_sink differs by mass, not by g).
    """
    b = float(bound_rel_per_decade)
    if not (math.isfinite(b) and b > 0):
        raise SpecError(
            f"bound_rel_per_decade = {bound_rel_per_decade!r} must be finite and > 0",
            path="bound_rel_per_decade",
            value=bound_rel_per_decade,
            valid="> 0",
        )
    g, yy, n, nd, grp = _arrays(
        f"equivalence test of {name}",
        g_eff_m_s2,
        y,
        name,
        groups=np.zeros(np.size(y)) if groups is None else groups,
    )
    x = np.log10(g)
    s, se, _, dof = _ols(x, np.log(yy), grp)
    from scipy import stats

    if se > 0:
        p_lo = float(stats.t.sf((s + b) / se, dof))  # H0: s <= -b
        p_hi = float(stats.t.cdf((s - b) / se, dof))  # H0: s >= +b
    else:
        p_lo = p_hi = 0.0 if abs(s) < b else 1.0
    q = t_quantile(0.95, dof)
    lo, hi = s - q * se, s + q * se
    if -b < lo and hi < b:
        verdict = "passed"
    elif lo >= b or hi <= -b:
        verdict = "failed"
    else:
        verdict = "undecided"
    return Equivalence(verdict, b, s, se, lo, hi, max(p_lo, p_hi), float(x.max() - x.min()), n, nd)


def _t975(dof: float) -> float:
    """Two-sided 95 % quantile of Student's t with `dof` degrees of freedom (scipy loaded on first
    use)."""
    from scipy import stats

    return float(stats.t.ppf(0.975, dof))
