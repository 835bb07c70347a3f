"""alpha by method: kappa of one trajectory by each way of fitting it, and alpha = kappa / g_eff
over a campaign by each, with its interval (issue 28: the verdict uses one of them).

Per run (lambda fixed, positive down, SI units), on the penetration phase (kinematics.
penetration_window) or a part of it:

- az: a(z), Eq. 2, g - a = kappa (lambda/m)(1 - exp(-z/lambda)), the sampled force (result.json's
  kappa_N_m, the paper report's verdict);
- az_mean: the same with the interval-mean acceleration (results.py refit.kappa_eq2_N_m);
- az_from_1cm, az_from_2cm: az on z from 1 cm (2 cm) to 0.8 z_sink only: without the entry, where
  the intruder is not yet immersed, and without the arrest;
- energy: Eq. 4, v^2/2 = g z - (kappa lambda / m) lambda phi(z/lambda) (result.json's
  kappa_energy_N_m);
- eq1: Eq. 1, g - a = kappa x + eta v^2 / m, kappa and eta together (interval-mean a;
  refit.kappa_eq1_N_m).

Over the runs: alpha = sum(g kappa) / sum(g^2), kappa = alpha g through the origin (campaign_fit.
fit_alpha), with the 95 % t-interval alpha +- t(n-1) se. With one run: alpha = kappa / g and the
run's own 95 % interval.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, Sequence

import numpy as np

from orchestrator.analysis.fit import fit_alpha, fit_kappa, fit_kappa_eta
from orchestrator.analysis.kinematics import (
    Trajectory,
    acceleration_table,
    penetration_window,
    positive,
    sink_kinematics,
)
from orchestrator.analysis.stats import block_bootstrap_lstsq
from orchestrator.core.errors import FitError

METHODS = {
    "az": "a(z), whole penetration (sampled force: result.json kappa_N_m, the verdict)",
    "az_mean": "a(z), whole penetration, interval-mean acceleration",
    "az_from_1cm": "a(z), from 1 cm to 0.8 z_sink (sampled force)",
    "az_from_2cm": "a(z), from 2 cm to 0.8 z_sink (sampled force)",
    "energy": "energy form (Eq. 4), whole penetration",
    "eq1": "Eq. 1 with the drag eta v^2 (interval-mean acceleration)",
}
TRIMS = {"az_from_1cm": 0.01, "az_from_2cm": 0.02}
METHOD_COLUMNS = {
    "az": "kappa_N_m",
    "az_mean": "refit.kappa_eq2_N_m",
    "az_from_1cm": "refit.kappa_az_from_1cm_N_m",
    "az_from_2cm": "refit.kappa_az_from_2cm_N_m",
    "energy": "kappa_energy_N_m",
    "eq1": "refit.kappa_eq1_N_m",
}
"""Each method's kappa column in a campaign's results.csv (result.json keys and the refit.*
columns of campaign/results.refit_runs), so a committed table gives alpha by method alone."""
TRIM_END_FRACTION = 0.8


@dataclass(frozen=True)
class MethodKappa:
    """kappa [N/m] of one run by one method, its SE, and the depth window fitted."""

    method: str
    kappa_N_m: float
    kappa_se_N_m: float
    z_from_m: float
    z_to_m: float
    n_points: int


def kappa_trimmed(
    traj: Trajectory,
    g_eff_m_s2: float,
    mass_kg: float,
    lambda_m: float,
    *,
    z_from_m: float,
    z_to_m: float,
    accel: str = "sampled",
) -> MethodKappa:
    """Eq. 2's kappa from a(z) on the penetration phase's samples with z_from <= z <= z_to."""
    g, m, lam = (
        positive(n, v)
        for n, v in (("g_eff_m_s2", g_eff_m_s2), ("mass_kg", mass_kg), ("lambda_m", lambda_m))
    )
    df = acceleration_table(traj, accel)
    w = penetration_window(df)
    z, a = (df[c].to_numpy()[w.i_start : w.i_end] for c in ("z_m", "a_m_s2"))
    sel = (z >= z_from_m) & (z <= z_to_m)
    if np.count_nonzero(sel) < 5:
        raise FitError(
            f"a(z) from {z_from_m:.3g} m to {z_to_m:.3g} m holds "
            f"{np.count_nonzero(sel)} samples of the penetration phase (need >= 5)"
        )
    x = -(lam / m) * np.expm1(-z[sel] / lam)
    bf = block_bootstrap_lstsq(x, g - a[sel])
    return MethodKappa(
        "",
        float(bf.params[0]),
        float(bf.se[0]),
        float(z[sel].min()),
        float(z[sel].max()),
        int(np.count_nonzero(sel)),
    )


def kappa_by_method(
    traj: Trajectory,
    g_eff_m_s2: float,
    mass_kg: float,
    lambda_m: float,
    z_sink_m: float | None = None,
) -> dict[str, MethodKappa]:
    """kappa of one trajectory by every method of METHODS that can be fitted (module docstring);
    z_sink (for the trimmed windows' end) from the trajectory's kinematics when not given."""
    out: dict[str, MethodKappa] = {}
    try:
        k = fit_kappa(traj, g_eff_m_s2, mass_kg, lambda_m)
        km = fit_kappa(traj, g_eff_m_s2, mass_kg, lambda_m, accel="interval_mean")
        ke = fit_kappa_eta(traj, g_eff_m_s2, mass_kg, lambda_m, predict=False)
        for name, kappa, se, fit in (
            ("az", k.kappa_az_N_m, k.kappa_az_se_N_m, k),
            ("energy", k.kappa_energy_N_m, k.kappa_energy_se_N_m, k),
            ("az_mean", km.kappa_az_N_m, km.kappa_az_se_N_m, km),
            ("eq1", ke.kappa_N_m, ke.kappa_se_N_m, ke),
        ):
            out[name] = MethodKappa(name, kappa, se, fit.z_start_m, fit.z_end_m, fit.n_points)
    except FitError:
        return out
    return out | trimmed_kappas(traj, g_eff_m_s2, mass_kg, lambda_m, z_sink_m)


def trimmed_kappas(
    traj: Trajectory,
    g_eff_m_s2: float,
    mass_kg: float,
    lambda_m: float,
    z_sink_m: float | None = None,
) -> dict[str, MethodKappa]:
    """The trimmed a(z) windows of TRIMS (from z0 to TRIM_END_FRACTION z_sink) that can be fitted;
    z_sink from the trajectory's kinematics when not given."""
    if z_sink_m is None:
        z_sink_m = sink_kinematics(traj, g_eff_m_s2).z_sink_m
    out: dict[str, MethodKappa] = {}
    for name, z0 in TRIMS.items():
        if z_sink_m is None or not z_sink_m > z0:
            continue
        try:
            t = kappa_trimmed(
                traj,
                g_eff_m_s2,
                mass_kg,
                lambda_m,
                z_from_m=z0,
                z_to_m=TRIM_END_FRACTION * z_sink_m,
            )
        except FitError:
            continue
        out[name] = replace(t, method=name)
    return out


def _t975(dof: int) -> float:
    from scipy.stats import t as student_t

    return float(student_t.ppf(0.975, dof))


def alpha_by_method(
    g_eff_m_s2: Sequence[float], per_run: Sequence[dict[str, MethodKappa]]
) -> list[dict[str, Any]]:
    """One row per method: alpha [N s^2/m^2] over the runs, its SE and 95 % interval, runs used."""
    g = np.asarray(g_eff_m_s2, dtype=float)
    rows = []
    for name, label in METHODS.items():
        have = [i for i, d in enumerate(per_run) if name in d and math.isfinite(d[name].kappa_N_m)]
        if not have:
            continue
        gg = g[have]
        kk = np.array([per_run[i][name].kappa_N_m for i in have])
        if len(have) >= 2:
            fa = fit_alpha(gg, kk)
            alpha, se, q = fa.alpha_N_s2_m2, fa.alpha_se_N_s2_m2, _t975(len(have) - 1)
        else:
            alpha, se, q = kk[0] / gg[0], per_run[have[0]][name].kappa_se_N_m / gg[0], 1.96
        runs = [
            {
                "g_eff_m_s2": float(gg[j]),
                "kappa_N_m": float(kk[j]),
                "kappa_se_N_m": per_run[i][name].kappa_se_N_m,
            }
            for j, i in enumerate(have)
        ]
        rows.append(
            {
                "method": name,
                "label": label,
                "alpha_N_s2_m2": float(alpha),
                "alpha_se_N_s2_m2": float(se),
                "alpha_ci95": [float(alpha - q * se), float(alpha + q * se)],
                "n_runs": len(have),
                "runs": runs,
            }
        )
    return rows
