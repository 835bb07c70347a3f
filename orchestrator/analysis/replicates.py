"""The tool's own error bar: the spread of a result between independent beds (replicates).

A replicate campaign sinks the same scene into several beds (one per seed, each its own bed
key) at each g_eff. Two statistics follow, with the bed as the unit:

* Bed-to-bed spread (`bed_spread`). For each quantity y (z_sink from release and below the
  bed's local surface, t_sink, v_max, kappa and
  alpha = kappa / g_eff) and each g_eff: the mean over beds, the sample standard deviation
  sd = sqrt(sum (y_b - mean)^2 / (n - 1)), and the 95 % interval of the mean, mean +- t(0.975,
  n-1) sd / sqrt(n). The pooled sd over the g_eff levels is sqrt(sum_g (n_g - 1) sd_g^2 /
  sum_g (n_g - 1)): the error bar of one run on one bed.
* Paired equivalence (`paired_equivalence`). For each bed b with runs at two or more g_eff, its
  own trend s_b = d ln y / d log10 g_eff (least squares over that bed's runs). The beds' mean
  slope with a Student-t interval (n_beds - 1 degrees of freedom) is tested against +-bound per
  decade by two one-sided tests at 5 % each, as stats.equivalence_trend does over runs: 90 %
  interval inside (-bound, bound) -> passed, entirely outside -> failed, else undecided. With the
  bed as the unit, the bed-to-bed offset cancels in each s_b.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from orchestrator.analysis.alpha_methods import METHOD_COLUMNS, METHODS
from orchestrator.analysis.kinematics import jsonable
from orchestrator.analysis.stats import t_quantile
from orchestrator.core.errors import FitError

QUANTITIES = (
    "z_sink_m",
    "z_sink_surface_m",
    "t_sink_s",
    "v_max_m_s",
    "kappa_N_m",
    "alpha_N_s2_m2",
)
Z_SINK_BOUND_REL_PER_DECADE = 0.05  # as analysis.campaign_fit: < 5 % per decade of g
PAIRED_TESTS = (
    ("z_sink_m", "z_sink_equivalence_paired"),
    ("z_sink_surface_m", "z_sink_surface_equivalence_paired"),
)
"""The paired equivalence tests of summary.json's replicates: z_sink from release, and below the
bed's local surface (the paper's z is the distance travelled below the surface) where the table
has it."""


def _replicate_rows(ok: pd.DataFrame) -> pd.DataFrame:
    """The ok runs with a bed key, one row each, alpha = kappa / g_eff added."""
    need = ["g_eff_m_s2", "bed_key", "z_sink_m"]
    missing = [c for c in need if c not in ok]
    if missing:
        raise FitError(f"replicates need the columns {missing} in results.csv")
    d = ok.dropna(subset=need).copy()
    d["g_eff_m_s2"] = d["g_eff_m_s2"].astype(float)
    if "kappa_N_m" in d:
        d["alpha_N_s2_m2"] = d["kappa_N_m"].astype(float) / d["g_eff_m_s2"]
    return d


def _seed_column(ok: pd.DataFrame) -> str | None:
    return next((c for c in ("sweep.seed", "seed") if c in ok), None)


def replicate_groups(ok: pd.DataFrame) -> list[tuple[str, pd.DataFrame]]:
    """The sets of runs that differ only in seed (and g_eff), with two or more beds of
    different seeds at some g_eff: a campaign's other sweep axes (sweep.* columns) are held
    equal inside a set. Each with a label naming those axes' values ("" when there are none)."""
    seed = _seed_column(ok)
    if ok.empty or seed is None or "bed_key" not in ok or "g_eff_m_s2" not in ok:
        return []
    d = ok.dropna(subset=["bed_key", "g_eff_m_s2"])
    axes = [c for c in d if c.startswith("sweep.") and c not in ("sweep.seed", "sweep.g_eff")]
    parts = (
        [("", d)]
        if not axes
        else [
            (
                ", ".join(
                    f"{a[6:]} = {v}"
                    for a, v in zip(axes, key if isinstance(key, tuple) else (key,))
                ),
                grp,
            )
            for key, grp in d.groupby(axes, dropna=False)
        ]
    )
    out = []
    for label, grp in parts:
        per_g = grp.groupby("g_eff_m_s2").agg(beds=("bed_key", "nunique"), seeds=(seed, "nunique"))
        if ((per_g["beds"] >= 2) & (per_g["seeds"] >= 2)).any():
            out.append((label, grp))
    return out


@dataclass(frozen=True)
class Spread:
    """One quantity at one g_eff (or pooled): mean, bed-to-bed sd and the mean's 95 % interval."""

    quantity: str
    g_eff_m_s2: float | None  # None: pooled over the g_eff levels
    n_beds: int
    mean: float
    sd: float
    ci95_low: float
    ci95_high: float

    def to_dict(self) -> dict[str, Any]:
        return {k: jsonable(v) for k, v in self.__dict__.items()}


def spread_over_beds(quantity: str, g: float | None, y: np.ndarray) -> Spread:
    """mean, sd and mean +- t(0.975, n-1) sd / sqrt(n) of one value per bed (NaNs dropped)."""
    y = y[np.isfinite(y)]
    n = int(y.size)
    if n == 0:
        return Spread(quantity, g, 0, math.nan, math.nan, math.nan, math.nan)
    mean = float(y.mean())
    if n < 2:
        return Spread(quantity, g, n, mean, math.nan, math.nan, math.nan)
    sd = float(y.std(ddof=1))
    h = t_quantile(0.975, n - 1) * sd / math.sqrt(n)
    return Spread(quantity, g, n, mean, sd, mean - h, mean + h)


def _pooled_sd(levels: list[Spread]) -> tuple[float, int]:
    """sqrt(sum (n_g - 1) sd_g^2 / sum (n_g - 1)) over levels with n_g >= 2, and its dof."""
    use = [s for s in levels if s.n_beds >= 2 and math.isfinite(s.sd)]
    dof = sum(s.n_beds - 1 for s in use)
    if dof == 0:
        return math.nan, 0
    return math.sqrt(sum((s.n_beds - 1) * s.sd**2 for s in use) / dof), dof


def bed_spread(ok: pd.DataFrame) -> dict[str, Any]:
    """Per quantity: the spread at each g_eff and the pooled bed-to-bed sd (see module doc).

    For alpha (no g in it, Eq. 2 kappa = alpha g) the pooled entry is also over beds: each
    bed's alpha is the mean of kappa/g over its runs, and the spread is taken over beds.
    """
    d = _replicate_rows(ok)
    out: dict[str, Any] = {}
    for q in QUANTITIES:
        if q not in d:
            continue
        levels = []
        for g, grp in d.groupby("g_eff_m_s2"):
            per_bed = grp.groupby("bed_key")[q].mean().to_numpy(float)
            levels.append(spread_over_beds(q, float(g), per_bed))
        sd, dof = _pooled_sd(levels)
        out[q] = {
            "by_g": [s.to_dict() for s in levels],
            "pooled_sd": jsonable(sd),
            "pooled_dof": dof,
        }
    if "alpha_N_s2_m2" in d:
        per_bed = d.groupby("bed_key")["alpha_N_s2_m2"].mean().to_numpy(float)
        over = spread_over_beds("alpha_N_s2_m2", None, per_bed)
        out["alpha_N_s2_m2"]["over_beds"] = over.to_dict()
    return out


def alpha_methods_by_bed(ok: pd.DataFrame) -> list[dict[str, Any]]:
    """alpha by method with the bed as the unit (issue 28, items 1 and 7), from the table's
    kappa column of each method (alpha_methods.METHOD_COLUMNS; a method whose column the table
    lacks is left out). For each method, every run's alpha = kappa / g_eff; at each g_eff one
    value per bed (the mean of its runs there), and over beds one per bed (the mean of kappa / g
    over its runs), each summarised as spread_over_beds does.
    """
    d = _replicate_rows(ok)
    rows = []
    for name, col in METHOD_COLUMNS.items():
        if col not in d or not d[col].notna().any():
            continue
        a = d[col].astype(float) / d["g_eff_m_s2"]
        by_g = [
            spread_over_beds(name, float(g), a[grp.index].groupby(grp["bed_key"]).mean().to_numpy())
            for g, grp in d.groupby("g_eff_m_s2")
        ]
        per_bed = a.groupby(d["bed_key"]).mean()
        rows.append(
            {
                "method": name,
                "label": METHODS[name],
                "kappa_column": col,
                "by_g": [s.to_dict() for s in by_g],
                "over_beds": spread_over_beds(name, None, per_bed.to_numpy(float)).to_dict(),
                "alpha_by_bed": {str(b): jsonable(v) for b, v in per_bed.items()},
            }
        )
    return rows


@dataclass(frozen=True)
class PairedEquivalence:
    """The beds' mean trend of ln y per decade of g_eff, tested against +-bound (TOST)."""

    quantity: str
    verdict: str  # passed | failed | undecided
    bound_rel_per_decade: float
    slope_rel_per_decade: float
    slope_sd_rel_per_decade: float
    ci90_low_rel_per_decade: float
    ci90_high_rel_per_decade: float
    n_beds: int
    slopes_by_bed: dict[str, float] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {k: jsonable(v) for k, v in self.__dict__.items()}


def _bed_slope(grp: pd.DataFrame, q: str) -> float | None:
    """d ln y / d log10 g over one bed's runs (None with fewer than two distinct g_eff)."""
    x = np.log10(grp["g_eff_m_s2"].to_numpy(float))
    y = grp[q].to_numpy(float)
    keep = np.isfinite(y) & (y > 0)
    x, y = x[keep], np.log(y[keep])
    if np.unique(x).size < 2:
        return None
    return float(np.polyfit(x, y, 1)[0])


def paired_equivalence(
    ok: pd.DataFrame,
    quantity: str = "z_sink_m",
    *,
    bound_rel_per_decade: float = Z_SINK_BOUND_REL_PER_DECADE,
) -> PairedEquivalence:
    """TOST of the beds' mean slope s = mean_b s_b against +-bound (see module doc).

    Needs at least two beds with runs at two or more g_eff; raises FitError otherwise.
    """
    d = _replicate_rows(ok)
    slopes = {}
    for key, grp in d.groupby("bed_key"):
        s = _bed_slope(grp, quantity)
        if s is not None:
            slopes[str(key)] = s
    n = len(slopes)
    if n < 2:
        raise FitError(
            f"the paired equivalence test of {quantity} needs two or more beds with "
            f"runs at two or more g_eff; {n} bed(s) have them"
        )
    s_b = np.array(list(slopes.values()))
    mean, sd = float(s_b.mean()), float(s_b.std(ddof=1))
    h = t_quantile(0.95, n - 1) * sd / math.sqrt(n)
    lo, hi = mean - h, mean + h
    b = float(bound_rel_per_decade)
    if -b < lo and hi < b:
        verdict = "passed"
    elif lo >= b or hi <= -b:
        verdict = "failed"
    else:
        verdict = "undecided"
    return PairedEquivalence(quantity, verdict, b, mean, sd, lo, hi, n, slopes)


def replicate_summary(ok: pd.DataFrame) -> list[dict[str, Any]] | None:
    """summary.json's `replicates` part, one entry per set of replicates (replicate_groups);
    None when the campaign has none."""
    groups = replicate_groups(ok)
    if not groups:
        return None
    out = []
    for label, grp in groups:
        entry: dict[str, Any] = {
            "unit": "bed (one bed key per seed)",
            "scene": label,
            "n_beds": int(grp["bed_key"].nunique()),
            "bed_keys": sorted(str(k) for k in grp["bed_key"].unique()),
            "spread": bed_spread(grp),
        }
        for q, key in PAIRED_TESTS:
            if q not in grp:
                continue
            try:
                entry[key] = paired_equivalence(grp, q).to_dict()
            except FitError as exc:
                entry[key] = {"verdict": "not tested", "message": str(exc)}
        methods = alpha_methods_by_bed(grp)
        if methods:
            entry["alpha_by_method"] = methods
        out.append(entry)
    return out


@dataclass(frozen=True)
class RouteDifference:
    """One quantity on the beds of two preparation routes at one g_eff (issue 29: fast beds against
    poured ones), each bed one value (its runs' mean).

    The reference route: mean m_r, sd s_r over n_r beds, and the half-width for one more of its
    beds, t(0.975, n_r - 1) s_r sqrt(1 + 1/n_r). The other route: m_o, s_o over n_o beds. The
    difference d = m_o - m_r with its 95 % half-width: with n_o = 1, that of one more reference bed;
    with n_o >= 2, Welch's, t(0.975, nu) sqrt(s_r^2/n_r + s_o^2/n_o), nu = (s_r^2/n_r +
    s_o^2/n_o)^2 / ((s_r^2/n_r)^2/(n_r - 1) + (s_o^2/n_o)^2/(n_o - 1)). `inside`: |d| <= half."""

    quantity: str
    n_ref: int
    mean_ref: float
    sd_ref: float
    one_more_half: float
    n_other: int
    mean_other: float
    sd_other: float
    diff: float
    diff_half: float

    @property
    def inside(self) -> bool:
        return abs(self.diff) <= self.diff_half


def route_difference(quantity: str, ref: np.ndarray, other: np.ndarray) -> RouteDifference:
    """The RouteDifference of `quantity` from the per-bed values of the two routes (finite ones);
    FitError when the reference has fewer than two beds or the other none."""
    r = np.asarray(ref, float)
    o = np.asarray(other, float)
    r, o = r[np.isfinite(r)], o[np.isfinite(o)]
    if r.size < 2 or o.size < 1:
        raise FitError(
            f"{quantity}: a route comparison needs at least 2 reference beds and 1 other "
            f"(got {r.size} and {o.size})"
        )
    nr, no = int(r.size), int(o.size)
    sr = float(r.std(ddof=1))
    one_more = t_quantile(0.975, nr - 1) * sr * math.sqrt(1 + 1 / nr)
    so = float(o.std(ddof=1)) if no >= 2 else math.nan
    if no >= 2:
        vr, vo = sr**2 / nr, so**2 / no
        nu = (vr + vo) ** 2 / (vr**2 / (nr - 1) + vo**2 / (no - 1))
        half = t_quantile(0.975, nu) * math.sqrt(vr + vo)
    else:
        half = one_more
    mr, mo = float(r.mean()), float(o.mean())
    return RouteDifference(quantity, nr, mr, sr, one_more, no, mo, so, mo - mr, half)
