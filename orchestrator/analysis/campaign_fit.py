"""Fits across a campaign: kappa = alpha g (alpha [N s^2/m^2]) with relative weights and the
exponent of kappa ~ g^s, t_sink = A g^b (Eq. 6 predicts b = -1/2) split by stiffness group, and
z_sink flat in g (Eq. 7 has no g) as an equivalence test. NaN rows (failed runs) are dropped and
counted.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np
import pandas as pd

from orchestrator.core.errors import FitError, SpecError
from orchestrator.analysis.kinematics import jsonable
from orchestrator.scene.gravity import G_EARTH_M_S2
from orchestrator.analysis.stats import (
    Equivalence,
    PowerLaw,
    RelativeAlphaFit,
    _t975,
    equivalence_trend,
    fit_alpha_relative,
    fit_power_law,
)

MIN_RUNS = 3


def _columns(what: str, **cols: Any) -> tuple[dict[str, np.ndarray], int, int]:
    """Arrays with NaN rows dropped: (columns, n_used, n_dropped). SpecError for inf, g <= 0,
    t_sink <= 0 or mismatched lengths; FitError when fewer than MIN_RUNS rows or < 2 distinct g."""
    arrs = {k: np.asarray(v, dtype=float).ravel() for k, v in cols.items()}
    sizes = {a.size for a in arrs.values()}
    if len(sizes) != 1:
        raise SpecError(
            f"{what}: columns have different lengths { {k: a.size for k, a in arrs.items()} }",
            path=what,
        )
    n_rows = sizes.pop()
    keep = np.ones(n_rows, dtype=bool)
    for a in arrs.values():
        keep &= ~np.isnan(a)
    for k, a in arrs.items():
        bad = np.isinf(a[keep]) | ((a[keep] <= 0) if k in ("g_eff_m_s2", "t_sink_s") else False)
        if np.any(bad):
            raise SpecError(
                f"{what}: {k} = {a[keep][bad][0]!r} is not a valid value",
                path=k,
                value=float(a[keep][bad][0]),
                valid="> 0" if k in ("g_eff_m_s2", "t_sink_s") else "finite",
            )
    out = {k: a[keep] for k, a in arrs.items()}
    n = int(keep.sum())
    names = " and ".join(arrs)
    if n < MIN_RUNS or np.unique(out["g_eff_m_s2"]).size < 2:
        raise FitError(
            f"{what} needs at least {MIN_RUNS} runs with finite {names} at 2 or more "
            f"distinct g_eff_m_s2; got {n} usable of {n_rows} "
            f"({n_rows - n} dropped: NaN)"
        )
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
    r2: float  # centred: 1 - RSS / sum (kappa - mean)^2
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
    prefactor_s: float  # A: t_sink at g_eff = 1 m/s^2 [s]
    t_sink_at_earth_g_s: float  # A * G_EARTH_M_S2^b [s]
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
    return PowerLawFit(
        b,
        se,
        b - q * se,
        b + q * se,
        math.exp(lnA),
        math.exp(lnA + b * math.log(G_EARTH_M_S2)),
        r2,
        dof,
        n,
        nd,
    )


@dataclass(frozen=True)
class ZSinkStats:
    """z_sink [m] across g_eff: mean, spread, and the slope against log10 g (flat if ~0)."""

    z_sink_mean_m: float
    z_sink_std_m: float  # sample standard deviation (ddof = 1)
    z_sink_rel_spread: float  # std / mean [1]
    slope_m_per_decade: float  # d z_sink / d log10(g_eff)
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
    return ZSinkStats(
        mean, std, std / mean if mean != 0 else math.nan, s, se, s - q * se, s + q * se, n, nd
    )


Z_SINK_BOUND_REL_PER_DECADE = 0.05  # equivalence bound: z_sink changes < 5 % per decade of g


PI_MATCH_RTOL = 0.02
"""Two runs share Pi when their Pi differ by less than 2 %: the Jupiter run of the full-scale study
at E = 2.5e6 Pa (Pi 1.1 % from the 1 g run's) is such a copy (docs/paper-reproduction.md)."""


def stiffness_groups(
    g_eff_m_s2: Sequence[float], Pi: Sequence[float], *, rtol: float = PI_MATCH_RTOL
) -> np.ndarray:
    """Label each run 'rescaled' or 'independent' for the t_sink exponent.

    Pi = E/(rho g r) [1]. Runs at the same Pi (within rtol) and different g_eff are time-rescaled
    copies of each other (docs/physics.md): their t_sink ~ g^-1/2 is built in (the Pi floor below
    1 g, constant_Pi, a run whose E was chosen to match another's Pi). A run of a fixed-E sweep (its
    E, in Pi g = E/(rho r), shared within rtol by runs at two or more g_eff) is an independent test
    even when another run matches its Pi; so is a run whose Pi no run at another g_eff shares.
    NaN Pi counts as independent."""
    g = np.asarray(g_eff_m_s2, dtype=float).ravel()
    P = np.asarray(Pi, dtype=float).ravel()
    e = P * g
    out = np.full(g.size, "independent", dtype=object)
    for i in range(g.size):
        if not np.isfinite(P[i]):
            continue
        other_g = np.abs(g - g[i]) > 1e-6 * g[i]
        shares_pi = np.any((np.abs(P - P[i]) <= rtol * abs(P[i])) & other_g)
        same_e = np.abs(e - e[i]) <= rtol * abs(e[i])
        in_fixed_e_sweep = np.unique(np.round(g[same_e], 9)).size >= 2
        if shares_pi and not in_fixed_e_sweep:
            out[i] = "rescaled"
    return out


def t_sink_exponent_split(
    g_eff_m_s2: Sequence[float],
    t_sink_s: Sequence[float],
    Pi: Sequence[float],
    groups: Sequence[Any] | None = None,
) -> dict[str, Any]:
    """t_sink = A g^b fitted separately on the independent runs (fixed E) and on the rescaled
    copies (same Pi): {'independent': PowerLawFit dict | None, 'rescaled': ... , 'problems': [...]}.
    Only 'independent' is a test of Eq. 6's -1/2; the other is a consistency check of the scaling.
    groups (e.g. intruder mass): one prefactor per group, a common exponent
    (stats.fit_power_law)."""
    labels = np.zeros(np.size(t_sink_s)) if groups is None else np.asarray(groups).ravel()
    groups = stiffness_groups(g_eff_m_s2, Pi)
    g = np.asarray(g_eff_m_s2, dtype=float).ravel()
    t = np.asarray(t_sink_s, dtype=float).ravel()
    out: dict[str, Any] = {
        "problems": [],
        "n_independent": int((groups == "independent").sum()),
        "n_rescaled": int((groups == "rescaled").sum()),
    }
    for name in ("independent", "rescaled"):
        sel = groups == name
        try:
            out[name] = fit_power_law(
                g[sel], t[sel], expected=-0.5, name="t_sink_s", groups=labels[sel]
            ).to_dict()
        except FitError as exc:
            out[name] = None
            out["problems"].append(f"{name}: {exc}")
    return out


@dataclass(frozen=True)
class CampaignFit:
    """The three campaign fits; a part is None when it could not be made (see problems)."""

    alpha: AlphaFit | None
    t_sink: PowerLawFit | None
    z_sink: ZSinkStats | None
    problems: list[str] = field(default_factory=list)
    alpha_relative: RelativeAlphaFit | None = None  # mean of kappa/g (relative weights)
    kappa_power_law: PowerLaw | None = None  # kappa ~ g^s, paper s = 1
    z_sink_equivalence: Equivalence | None = None  # TOST against +-5 % per decade

    def to_dict(self) -> dict[str, Any]:
        def part(x):
            return x.to_dict() if x is not None else None

        return {
            "alpha": part(self.alpha),
            "t_sink": part(self.t_sink),
            "z_sink": part(self.z_sink),
            "alpha_relative": part(self.alpha_relative),
            "kappa_power_law": part(self.kappa_power_law),
            "z_sink_equivalence": part(self.z_sink_equivalence),
            "problems": list(self.problems),
        }


def _campaign_columns(table, g_eff_m_s2, kappa_N_m, t_sink_s, z_sink_m) -> dict[str, Any]:
    """The four per-run columns of fit_campaign: the keyword arrays, else the table's columns."""
    cols = {
        "g_eff_m_s2": g_eff_m_s2,
        "kappa_N_m": kappa_N_m,
        "t_sink_s": t_sink_s,
        "z_sink_m": z_sink_m,
    }
    for k, v in cols.items():
        if v is None and table is not None and k in table.columns:
            cols[k] = table[k].to_numpy()
    if cols["g_eff_m_s2"] is None:
        raise FitError("campaign fit: no g_eff_m_s2 column")
    return cols


def _campaign_parts(groups: Any, bound_rel_per_decade: float) -> tuple:
    """(part name, column, fit of (g_eff, column)) of each part of a CampaignFit."""
    return (
        ("alpha", "kappa_N_m", fit_alpha),
        ("t_sink", "t_sink_s", fit_t_sink_power_law),
        ("z_sink", "z_sink_m", z_sink_stats),
        ("alpha_relative", "kappa_N_m", fit_alpha_relative),
        ("kappa_power_law", "kappa_N_m", lambda g, k: fit_power_law(g, k, groups=groups)),
        (
            "z_sink_equivalence",
            "z_sink_m",
            lambda g, z: equivalence_trend(
                g, z, bound_rel_per_decade=bound_rel_per_decade, groups=groups
            ),
        ),
    )


def fit_campaign(
    table: pd.DataFrame | None = None,
    *,
    g_eff_m_s2: Any = None,
    kappa_N_m: Any = None,
    t_sink_s: Any = None,
    z_sink_m: Any = None,
    strict: bool = True,
    z_sink_bound_rel_per_decade: float = Z_SINK_BOUND_REL_PER_DECADE,
    groups: Any = None,
) -> CampaignFit:
    """alpha, t_sink power law and z_sink statistics of a campaign, and the tests that can fail:
    alpha from kappa/g with relative weights, the exponent s of kappa ~ g^s (paper: 1), and the
    equivalence test of z_sink against +-z_sink_bound_rel_per_decade (stats.equivalence_trend).
    groups: one label per run (e.g. intruder mass): the exponent s and the z_sink equivalence
    test then fit one level per group and a common slope in g_eff.

    Input: a table with columns g_eff_m_s2, kappa_N_m, t_sink_s, z_sink_m (one row per run), or
    the same as arrays (keywords override table columns). strict: raise FitError naming every
    part that could not be fitted and why; otherwise return None for it and list the problem.
    """
    cols = _campaign_columns(table, g_eff_m_s2, kappa_N_m, t_sink_s, z_sink_m)
    parts: dict[str, Any] = {}
    problems: list[str] = []
    for name, col, fn in _campaign_parts(groups, z_sink_bound_rel_per_decade):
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
    return CampaignFit(
        parts["alpha"],
        parts["t_sink"],
        parts["z_sink"],
        problems,
        parts["alpha_relative"],
        parts["kappa_power_law"],
        parts["z_sink_equivalence"],
    )
