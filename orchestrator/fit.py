"""Fits of the equation of motion: kappa per run (Eq. 2, Eq. 4) and across a campaign.

Per run (positive DOWN, SI units): Eq. 2, m a = m g - kappa lambda (1 - exp(-z/lambda)), is
linear in kappa [N/m]; so is its integral Eq. 4, v^2/2 = g z - c g lambda phi(z/lambda) with
c = kappa lambda / (m g) [1] and phi(u) = u + expm1(-u). Both are fitted on the penetration
phase (kinematics.penetration_window) by least squares through the origin.

Across a campaign: kappa = alpha g (alpha [N s^2/m^2]); t_sink = A g^b (Eq. 6 predicts b = -1/2);
z_sink flat in g (Eq. 7 has no g). NaN rows (failed runs) are dropped and counted.
Standard errors: ordinary least squares, inflated by sqrt((1 + rho)/(1 - rho)) where rho >= 0 is
the lag-1 autocorrelation of the residuals (serially correlated DEM noise, or smooth model error
in v, would otherwise give a too small error).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np
import pandas as pd

from .errors import FitError, SpecError
from .kinematics import (OFF_FRAC, ON_FRAC, Trajectory, jsonable, load_trajectory,
                         penetration_window, positive)
from .solver import phi

MIN_RUNS = 3


def _t975(dof: float) -> float:
    """Two-sided 95 % quantile of Student's t with `dof` degrees of freedom (scipy loaded on first use)."""
    from scipy import stats
    return float(stats.t.ppf(0.975, dof))


def _origin_lsq(x: np.ndarray, y: np.ndarray) -> tuple[float, float, float, float]:
    """y = p x by least squares: (p, se(p) with the autocorrelation inflation, rms residual, rho)."""
    sxx = float(np.dot(x, x))
    if not sxx > 0:
        raise FitError("degenerate fit: the regressor is zero on every point")
    p = float(np.dot(x, y)) / sxx
    r = y - p * x
    n = x.size
    rss = float(np.dot(r, r))
    rho = float(np.dot(r[1:], r[:-1]) / rss) if rss > 0 else 0.0
    rho = min(max(rho, 0.0), 0.99)
    se = math.sqrt(rss / (n - 1) / sxx) * math.sqrt((1 + rho) / (1 - rho))
    return p, se, math.sqrt(rss / n), rho


@dataclass(frozen=True)
class KappaFit:
    """kappa [N/m] of one run from a(z) (Eq. 2) and from v^2(z) (Eq. 4), each with its SE."""

    kappa_az_N_m: float
    kappa_az_se_N_m: float
    kappa_energy_N_m: float
    kappa_energy_se_N_m: float
    c_az: float                   # kappa lambda / (m g) [1]
    c_energy: float
    alpha_az_N_s2_m2: float       # kappa / g_eff
    alpha_energy_N_s2_m2: float
    rms_residual_a_m_s2: float
    rms_residual_energy_m2_s2: float
    rho_az: float                 # lag-1 autocorrelation of the residuals (>= 0, clipped)
    rho_energy: float
    n_points: int
    t_start_s: float
    t_end_s: float
    z_start_m: float
    z_end_m: float
    g_eff_m_s2: float
    mass_kg: float
    lambda_m: float

    def to_dict(self) -> dict[str, Any]:
        return {k: jsonable(v) for k, v in self.__dict__.items()}


def fit_kappa(traj: Trajectory, g_eff_m_s2: float, mass_kg: float, lambda_m: float, *,
              on_frac: float = ON_FRAC, off_frac: float = OFF_FRAC) -> KappaFit:
    """Fit kappa [N/m] of Eq. 2 with lambda [m] fixed (the caller passes the container radius).

    Penetration phase only (kinematics.penetration_window: v >= on_frac v_max up to v falling
    below off_frac v_max after the peak). Two estimates:
      a(z), Eq. 2:  g - a = kappa x,  x = -(lambda/m) expm1(-z/lambda)  [m/kg]; a [m/s^2]
      energy, Eq. 4: v^2/2 - g z = c X, X = -g lambda phi(z/lambda)      [m^2/s^2]; kappa = c m g/lambda
    The energy form uses v and z only, not the noisy a.
    """
    df = load_trajectory(traj)
    g = positive("g_eff_m_s2", g_eff_m_s2)
    m = positive("mass_kg", mass_kg)
    lam = positive("lambda_m", lambda_m)
    w = penetration_window(df, on_frac=on_frac, off_frac=off_frac)
    sl = slice(w.i_start, w.i_end)
    z, v, a = (df[c].to_numpy()[sl] for c in ("z_m", "v_m_s", "a_m_s2"))
    x = -(lam / m) * np.expm1(-z / lam)
    k_az, se_az, rms_az, rho_az = _origin_lsq(x, g - a)
    X = -g * lam * phi(z / lam)
    c_en, se_c, rms_en, rho_en = _origin_lsq(X, 0.5 * v * v - g * z)
    to_kappa = m * g / lam
    return KappaFit(k_az, se_az, c_en * to_kappa, se_c * to_kappa, k_az / to_kappa, c_en,
                    k_az / g, c_en * to_kappa / g, rms_az, rms_en, rho_az, rho_en, w.n_points,
                    w.t_start_s, w.t_end_s, w.z_start_m, w.z_end_m, g, m, lam)


# ---------------------------------------------------------------------------- campaign


def _columns(what: str, **cols: Any) -> tuple[dict[str, np.ndarray], int, int]:
    """Arrays with NaN rows dropped: (columns, n_used, n_dropped). SpecError for inf, g <= 0,
    t_sink <= 0 or mismatched lengths; FitError when fewer than MIN_RUNS rows or < 2 distinct g."""
    arrs = {k: np.asarray(v, dtype=float).ravel() for k, v in cols.items()}
    sizes = {a.size for a in arrs.values()}
    if len(sizes) != 1:
        raise SpecError(f"{what}: columns have different lengths "
                        f"{ {k: a.size for k, a in arrs.items()} }", path=what)
    n_rows = sizes.pop()
    keep = np.ones(n_rows, dtype=bool)
    for a in arrs.values():
        keep &= ~np.isnan(a)
    for k, a in arrs.items():
        bad = np.isinf(a[keep]) | ((a[keep] <= 0) if k in ("g_eff_m_s2", "t_sink_s") else False)
        if np.any(bad):
            raise SpecError(f"{what}: {k} = {a[keep][bad][0]!r} is not a valid value", path=k,
                            value=float(a[keep][bad][0]),
                            valid="> 0" if k in ("g_eff_m_s2", "t_sink_s") else "finite")
    out = {k: a[keep] for k, a in arrs.items()}
    n = int(keep.sum())
    names = " and ".join(arrs)
    if n < MIN_RUNS or np.unique(out["g_eff_m_s2"]).size < 2:
        raise FitError(f"{what} needs at least {MIN_RUNS} runs with finite {names} at 2 or more "
                       f"distinct g_eff_m_s2; got {n} usable of {n_rows} "
                       f"({n_rows - n} dropped: NaN)")
    return out, n, n_rows - n


def _line(x: np.ndarray, y: np.ndarray) -> tuple[float, float, float, float, float, int]:
    """OLS y = p0 + p1 x: (p1, se1, p0, se0, R^2, dof)."""
    n = x.size
    xm, ym = x.mean(), y.mean()
    sxx = float(np.dot(x - xm, x - xm))
    p1 = float(np.dot(x - xm, y - ym)) / sxx
    p0 = float(ym - p1 * xm)
    r = y - p0 - p1 * x
    dof = n - 2
    s2 = float(np.dot(r, r)) / dof
    syy = float(np.dot(y - ym, y - ym))
    r2 = 1.0 - float(np.dot(r, r)) / syy if syy > 0 else 1.0
    return p1, math.sqrt(s2 / sxx), p0, math.sqrt(s2 * (1.0 / n + xm * xm / sxx)), r2, dof


@dataclass(frozen=True)
class AlphaFit:
    """kappa = alpha g_eff through the origin, and kappa = alpha g + kappa0 as a check."""

    alpha_N_s2_m2: float
    alpha_se_N_s2_m2: float
    r2: float                          # centred: 1 - RSS / sum (kappa - mean)^2
    alpha_icpt_N_s2_m2: float
    alpha_icpt_se_N_s2_m2: float
    kappa0_N_m: float
    kappa0_se_N_m: float
    r2_icpt: float
    n_used: int
    n_dropped: int

    def to_dict(self) -> dict[str, Any]:
        return {k: jsonable(v) for k, v in self.__dict__.items()}


def fit_alpha(g_eff_m_s2: Sequence[float], kappa_N_m: Sequence[float]) -> AlphaFit:
    """alpha [N s^2/m^2] from kappa [N/m] = alpha g_eff [m/s^2] (paper: alpha = 0.415 +- 0.004)."""
    d, n, nd = _columns("alpha fit", g_eff_m_s2=g_eff_m_s2, kappa_N_m=kappa_N_m)
    g, k = d["g_eff_m_s2"], d["kappa_N_m"]
    sgg = float(np.dot(g, g))
    alpha = float(np.dot(g, k)) / sgg
    r = k - alpha * g
    se = math.sqrt(float(np.dot(r, r)) / (n - 1) / sgg)
    skk = float(np.dot(k - k.mean(), k - k.mean()))
    r2 = 1.0 - float(np.dot(r, r)) / skk if skk > 0 else 1.0
    a1, se1, k0, se0, r2i, _ = _line(g, k)
    return AlphaFit(alpha, se, r2, a1, se1, k0, se0, r2i, n, nd)


@dataclass(frozen=True)
class PowerLawFit:
    """ln t_sink = ln A + b ln g_eff (g in m/s^2): exponent b with its 95 % t-interval."""

    exponent: float
    exponent_se: float
    exponent_ci95_low: float
    exponent_ci95_high: float
    prefactor_s: float            # A: t_sink at g_eff = 1 m/s^2 [s]
    t_sink_at_earth_g_s: float    # A * 9.80665^b [s]
    r2: float
    dof: int
    n_used: int
    n_dropped: int

    @property
    def consistent_with_minus_half(self) -> bool:
        return self.exponent_ci95_low <= -0.5 <= self.exponent_ci95_high

    def to_dict(self) -> dict[str, Any]:
        d = {k: jsonable(v) for k, v in self.__dict__.items()}
        d["consistent_with_minus_half"] = self.consistent_with_minus_half
        return d


def fit_t_sink_power_law(g_eff_m_s2: Sequence[float], t_sink_s: Sequence[float]) -> PowerLawFit:
    """Exponent b of t_sink [s] = A g_eff^b (Eq. 6: b = -1/2), CI from Student t with n-2 dof."""
    d, n, nd = _columns("t_sink power law", g_eff_m_s2=g_eff_m_s2, t_sink_s=t_sink_s)
    b, se, lnA, _, r2, dof = _line(np.log(d["g_eff_m_s2"]), np.log(d["t_sink_s"]))
    q = _t975(dof)
    return PowerLawFit(b, se, b - q * se, b + q * se, math.exp(lnA),
                       math.exp(lnA + b * math.log(9.80665)), r2, dof, n, nd)


@dataclass(frozen=True)
class ZSinkStats:
    """z_sink [m] across g_eff: mean, spread, and the slope against log10 g (flat if ~0)."""

    z_sink_mean_m: float
    z_sink_std_m: float               # sample standard deviation (ddof = 1)
    z_sink_rel_spread: float          # std / mean [1]
    slope_m_per_decade: float         # d z_sink / d log10(g_eff)
    slope_se_m_per_decade: float
    slope_ci95_low_m_per_decade: float
    slope_ci95_high_m_per_decade: float
    n_used: int
    n_dropped: int

    @property
    def flat(self) -> bool:
        """True if the 95 % interval of the slope contains 0."""
        return self.slope_ci95_low_m_per_decade <= 0.0 <= self.slope_ci95_high_m_per_decade

    def to_dict(self) -> dict[str, Any]:
        d = {k: jsonable(v) for k, v in self.__dict__.items()}
        d["flat"] = self.flat
        return d


def z_sink_stats(g_eff_m_s2: Sequence[float], z_sink_m: Sequence[float]) -> ZSinkStats:
    """Mean, std, relative spread of z_sink [m]; OLS slope vs log10 g_eff (Eq. 7: slope 0)."""
    d, n, nd = _columns("z_sink trend", g_eff_m_s2=g_eff_m_s2, z_sink_m=z_sink_m)
    z = d["z_sink_m"]
    s, se, _, _, _, dof = _line(np.log10(d["g_eff_m_s2"]), z)
    q = _t975(dof)
    mean, std = float(z.mean()), float(z.std(ddof=1))
    return ZSinkStats(mean, std, std / mean if mean != 0 else math.nan, s, se, s - q * se,
                      s + q * se, n, nd)


@dataclass(frozen=True)
class CampaignFit:
    """The three campaign fits; a part is None when it could not be made (see problems)."""

    alpha: AlphaFit | None
    t_sink: PowerLawFit | None
    z_sink: ZSinkStats | None
    problems: list[str] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        return {"alpha": self.alpha.to_dict() if self.alpha else None,
                "t_sink": self.t_sink.to_dict() if self.t_sink else None,
                "z_sink": self.z_sink.to_dict() if self.z_sink else None,
                "problems": list(self.problems)}


def fit_campaign(table: pd.DataFrame | None = None, *, g_eff_m_s2: Any = None,
                 kappa_N_m: Any = None, t_sink_s: Any = None, z_sink_m: Any = None,
                 strict: bool = True) -> CampaignFit:
    """alpha, t_sink power law and z_sink statistics of a campaign.

    Input: a table with columns g_eff_m_s2, kappa_N_m, t_sink_s, z_sink_m (one row per run), or
    the same as arrays (keywords override table columns). strict: raise FitError naming every
    part that could not be fitted and why; otherwise return None for it and list the problem.
    """
    cols = {"g_eff_m_s2": g_eff_m_s2, "kappa_N_m": kappa_N_m, "t_sink_s": t_sink_s,
            "z_sink_m": z_sink_m}
    for k, v in cols.items():
        if v is None and table is not None and k in table.columns:
            cols[k] = table[k].to_numpy()
    if cols["g_eff_m_s2"] is None:
        raise FitError("campaign fit: no g_eff_m_s2 column")
    parts: dict[str, Any] = {}
    problems: list[str] = []
    for name, col, fn in (("alpha", "kappa_N_m", fit_alpha),
                          ("t_sink", "t_sink_s", fit_t_sink_power_law),
                          ("z_sink", "z_sink_m", z_sink_stats)):
        if cols[col] is None:
            parts[name] = None
            problems.append(f"{name}: no {col} column")
            continue
        try:
            parts[name] = fn(cols["g_eff_m_s2"], cols[col])
        except FitError as exc:
            parts[name] = None
            problems.append(str(exc))
    if strict and problems:
        raise FitError("campaign fit incomplete: " + "; ".join(problems))
    return CampaignFit(parts["alpha"], parts["t_sink"], parts["z_sink"], problems)
