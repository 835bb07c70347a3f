"""The `sinking` section of a campaign's summary.json: Eq. 1 across the campaign.

From the ok runs' refit.* columns (campaign/results.py refit_runs): the campaign's alpha of
Eq. 2 and of Eq. 1 and its eta, Eq. 7 and Eq. 1 predictions of z_sink beside the DEM runs per
(mass, container radius) with bootstrap intervals over runs, t_sink per g_eff against Eq. 6 and
Eq. 1, and the free lambda per container radius.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from orchestrator.analysis.fit import eq1_eq7_predictions

REFIT_SEED = 20261215


def _mean_se(x: np.ndarray) -> tuple[float, float]:
    """Mean and standard error of the finite values of x (NaN where there are too few)."""
    x = x[np.isfinite(x)]
    if x.size == 0:
        return math.nan, math.nan
    return float(x.mean()), (float(x.std(ddof=1) / math.sqrt(x.size)) if x.size > 1 else math.nan)


def _eta_by_g(d: pd.DataFrame) -> list[dict]:
    """eta [kg/m] mean +- SE of the runs at each g_eff (Eq. 1's eta should not depend on g)."""
    return [
        {
            "g_eff_m_s2": float(gg),
            "eta_kg_m": _mean_se(grp["refit.eta_kg_m"].to_numpy(float))[0],
            "eta_se_kg_m": _mean_se(grp["refit.eta_kg_m"].to_numpy(float))[1],
            "n": int(len(grp)),
        }
        for gg, grp in d.groupby("g_eff_m_s2")
    ]


def sinking_summary(ok: pd.DataFrame, *, n_boot: int = 200, seed: int = REFIT_SEED) -> dict:
    """Campaign-level Eq. 1 analysis of the ok runs' refit.* columns.

    alpha_eq2 = mean(kappa_eq2/g), alpha_eq1 = mean(kappa_eq1/g) (relative weights), eta = mean of
    the per-run eta [kg/m] (Eq. 1's eta has no g in it: eta v^2 and m g both scale with g). For
    every (mass, container radius) group: the DEM z_sink mean +- SE, Eq. 7 with alpha_eq2, Eq. 1
    with (alpha_eq1, eta), and their relative gaps to the DEM mean with 95 % intervals from a
    bootstrap over runs (the campaign constants re-estimated on each resample). Per g_eff: t_sink
    from the runs, Eq. 6 and Eq. 1. Per container radius: the free lambda's mean over runs.
    """
    need = ["refit.kappa_eq2_N_m", "refit.kappa_eq1_N_m", "refit.eta_kg_m"]
    if ok.empty or any(c not in ok for c in need):
        return {"problems": ["no refit columns (no ok run with a trajectory.csv)"]}
    d = ok.dropna(subset=need + ["z_sink_m"])
    if len(d) < 2:
        return {"problems": [f"{len(d)} run(s) with refit values; need 2"]}
    g = d["g_eff_m_s2"].to_numpy(float)
    r2 = d["refit.kappa_eq2_N_m"].to_numpy(float) / g
    r1 = d["refit.kappa_eq1_N_m"].to_numpy(float) / g
    eta = d["refit.eta_kg_m"].to_numpy(float)
    a2, a2_se = _mean_se(r2)
    a1, a1_se = _mean_se(r1)
    e, e_se = _mean_se(eta)
    out: dict = {
        "n_runs": int(len(d)),
        "alpha_eq2_N_s2_m2": a2,
        "alpha_eq2_se_N_s2_m2": a2_se,
        "alpha_eq1_N_s2_m2": a1,
        "alpha_eq1_se_N_s2_m2": a1_se,
        "eta_kg_m": e,
        "eta_se_kg_m": e_se,
        "eta_sd_kg_m": float(np.std(eta, ddof=1)),
        "acceleration": "interval_mean",
        "problems": [],
    }
    out["eta_by_g"] = _eta_by_g(d)
    rng = np.random.default_rng(seed)
    boots = rng.integers(0, len(d), size=(n_boot, len(d)))
    out["by_mass"] = _z_sink_by_mass(d, r1, r2, eta, a1, a2, e, boots)
    out["t_sink_by_g"] = _t_sink_by_g(d, a1, a2, e)
    if "refit.lambda_free_m" in d:
        out["lambda_by_container"] = _lambda_by_container(d)
    return out


def _z_sink_by_mass(
    d: pd.DataFrame, r1, r2, eta, a1: float, a2: float, e: float, boots
) -> list[dict]:
    """Per (mass, container radius): the DEM z_sink against Eq. 7 and Eq. 1, gaps with bootstrap
    intervals."""
    groups = []
    zall = d["z_sink_m"].to_numpy(float)
    for (m, lam), grp in d.groupby(["intruder_mass_kg", "lambda_m"]):
        m, lam = float(m), float(lam)
        zd, zd_se = _mean_se(grp["z_sink_m"].to_numpy(float))
        in_grp = np.isin(np.arange(len(d)), [d.index.get_loc(i) for i in grp.index])
        z1, _, z7, _ = eq1_eq7_predictions(a1, e, a2, lam, m, None)
        bz1, bz7, bzd = [], [], []
        for b in boots:  # resample runs: the campaign constants and the group's DEM mean
            zz1, _, zz7, _ = eq1_eq7_predictions(
                float(r1[b].mean()), float(eta[b].mean()), float(r2[b].mean()), lam, m, None
            )
            bz1.append(math.nan if zz1 is None else zz1)
            bz7.append(math.nan if zz7 is None else zz7)
            mine = b[in_grp[b]]
            bzd.append(float(zall[mine].mean()) if mine.size else zd)

        def gap(z, bz):
            if z is None or not math.isfinite(zd):
                return None, None, None
            gz = np.asarray(bz) / np.asarray(bzd) - 1.0
            gz = gz[np.isfinite(gz)]
            lo, hi = np.percentile(gz, [2.5, 97.5]) if gz.size else (math.nan, math.nan)
            return z / zd - 1.0, float(lo), float(hi)

        g7, g7lo, g7hi = gap(z7, bz7)
        g1, g1lo, g1hi = gap(z1, bz1)
        groups.append(
            {
                "mass_kg": m,
                "lambda_m": lam,
                "n": int(len(grp)),
                "z_sink_dem_mean_m": zd,
                "z_sink_dem_se_m": zd_se,
                "z_sink_eq7_m": z7,
                "z_sink_eq1_m": z1,
                "gap_eq7_rel": g7,
                "gap_eq7_ci95": [g7lo, g7hi],
                "gap_eq1_rel": g1,
                "gap_eq1_ci95": [g1lo, g1hi],
                "z_sink_eq1_per_run_mean_m": _mean_se(grp["refit.z_sink_eq1_m"].to_numpy(float))[0],
                "z_sink_eq7_per_run_mean_m": _mean_se(grp["refit.z_sink_eq7_m"].to_numpy(float))[0],
            }
        )
    return groups


def _t_sink_by_g(d: pd.DataFrame, a1: float, a2: float, e: float) -> list[dict]:
    """Per (g_eff, mass, radius): the DEM t_sink against Eq. 6 and Eq. 1."""
    tg = []
    for (gg, m, lam), grp in d.groupby(["g_eff_m_s2", "intruder_mass_kg", "lambda_m"]):
        t_d, t_se = _mean_se(grp["t_sink_s"].to_numpy(float))
        _, t1, _, t6 = eq1_eq7_predictions(a1, max(e, 0.0), a2, float(lam), float(m), float(gg))
        tg.append(
            {
                "g_eff_m_s2": float(gg),
                "mass_kg": float(m),
                "lambda_m": float(lam),
                "n": int(len(grp)),
                "t_sink_dem_mean_s": t_d,
                "t_sink_dem_se_s": t_se,
                "t_sink_eq6_s": t6,
                "t_sink_eq1_s": t1,
            }
        )
    return tg


CEILING_NEAR = 0.98
"""A table made before `refit.lambda_free_at_ceiling`: a free lambda above CEILING_NEAR x the
grid's top (fit_lambda.LAMBDA_GRID_HIGH x z_max_m) is at the ceiling. The grid's top is 300 times
the fit window's end, within 1 % of z_max, and its next point down is 3 % lower."""


def _at_ceiling(grp: pd.DataFrame) -> np.ndarray:
    """Per run: the free-lambda fit ended at the grid's ceiling (not a number): the table's own
    column, else inferred for a table made before it (CEILING_NEAR)."""
    if "refit.lambda_free_at_ceiling" in grp:
        return grp["refit.lambda_free_at_ceiling"].fillna(False).astype(bool).to_numpy()
    if "z_max_m" not in grp:
        return np.zeros(len(grp), bool)
    from orchestrator.analysis.fit_lambda import LAMBDA_GRID_HIGH

    top = LAMBDA_GRID_HIGH * grp["z_max_m"].to_numpy(float)
    with np.errstate(invalid="ignore"):
        return grp["refit.lambda_free_m"].to_numpy(float) >= CEILING_NEAR * top


def _lambda_by_container(d: pd.DataFrame) -> list[dict]:
    """Per container radius: the mean of the free lambda over the runs whose fit is a number (a
    fit at the grid's ceiling is counted in n_at_ceiling, not averaged: `_at_ceiling`), and how
    many intervals hold the radius."""
    lg = []
    for lam, grp in d.groupby("lambda_m"):
        ceiling = _at_ceiling(grp)
        lf = grp["refit.lambda_free_m"].to_numpy(float)[~ceiling]
        lm, lse = _mean_se(lf) if lf.size else (None, None)
        lg.append(
            {
                "container_radius_m": float(lam),
                "n": int(len(grp)),
                "n_at_ceiling": int(ceiling.sum()),
                "lambda_free_mean_m": lm,
                "lambda_free_se_m": lse,
                "lambda_free_over_radius": lm / float(lam) if lm is not None else None,
                "runs_with_radius_in_ci95": int(
                    (
                        (grp["refit.lambda_free_ci95_low_m"] <= lam)
                        & (grp["refit.lambda_free_ci95_high_m"].fillna(np.inf) >= lam)
                    ).sum()
                ),
            }
        )
    return lg
