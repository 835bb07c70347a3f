"""The paper's numbers and the rows of docs/paper-reproduction.md's table that hold this tool's
against them (quantity, paper, tool, verdict): z_sink, t_sink, kappa, alpha, Eq. 7 and Eq. 1.
"""

from __future__ import annotations

import math
from typing import Optional

import numpy as np
import pandas as pd

from orchestrator.scene.gravity import describe_g

PAPER = {
    "z_sink_m": (0.140, 0.006),
    "t_sink_exponent": (-0.5, 0.0),
    "alpha_N_s2_m2": (0.415, 0.004),
    "z_sink_eq7_m": (0.15, 0.0),
    "lambda_m": 0.15,
    "packing_fraction": (0.62, 0.02),
}


def _f(x, fmt=".3g", scale=1.0) -> str:
    """x * scale in format fmt; "-" for None, NaN or inf."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    return f"{x * scale:{fmt}}"


def verdict(
    tool: Optional[float], tool_err: Optional[float], paper: float, paper_err: float
) -> str:
    """`agrees` when |tool - paper| <= the combined error bar (tool_err and paper_err added in
    quadrature, at least 1 % of the paper's value for numbers quoted without one), else `gap`."""
    if tool is None or not math.isfinite(tool):
        return "no value"
    bar = math.hypot(tool_err or 0.0, paper_err) or 0.01 * abs(paper)
    bar = max(bar, 0.01 * abs(paper))
    if abs(tool - paper) <= bar:
        return "agrees"
    return f"gap ({(tool - paper) / abs(paper) * 100:+.0f} %)"


def _slope(x: np.ndarray, y: np.ndarray) -> Optional[float]:
    """s of y ~ x^s by least squares in log-log over the finite positive points (None if < 2)."""
    m = np.isfinite(x) & np.isfinite(y) & (x > 0) & (y > 0)
    if m.sum() < 2:
        return None
    return float(np.polyfit(np.log(x[m]), np.log(y[m]), 1)[0])


def comparison_rows(df: pd.DataFrame, summary: dict) -> list[dict]:
    """The table's rows: quantity, paper, tool, verdict."""
    ok = df[df["status"] == "ok"].sort_values("g_eff_m_s2") if not df.empty else df
    fit = summary.get("fit") or {}
    return (
        _depth_time_rows(ok, fit)
        + _kappa_rows(ok, fit, summary)
        + _eq1_rows(summary)
        + _kinematics_rows(ok)
    )


def _depth_time_rows(ok: pd.DataFrame, fit: dict) -> list[dict]:
    """z_sink per run, its mean and trend over g_eff, and the t_sink exponent."""
    rows = []
    zp, zpe = PAPER["z_sink_m"]
    paper_z = f"{zp * 100:.1f} ± {zpe * 100:.1f}"
    for _, r in ok.iterrows():
        g = r["g_eff_m_s2"]
        rows.append(
            {
                "quantity": f"z_sink at {describe_g(g)} ({g:.3g} m/s2) [cm]",
                "paper": paper_z,
                "tool": _f(r["z_sink_m"], ".2f", 100),
                "verdict": verdict(r["z_sink_m"], None, zp, zpe),
            }
        )
    zs = fit.get("z_sink") or {}
    if zs:
        n = len(ok)
        sem = zs["z_sink_std_m"] / math.sqrt(n) if n > 1 else None
        rows.append(
            {
                "quantity": "z_sink, mean over g_eff [cm] (± spread)",
                "paper": paper_z,
                "tool": f"{zs['z_sink_mean_m'] * 100:.2f} ± {zs['z_sink_std_m'] * 100:.2f}",
                "verdict": verdict(zs["z_sink_mean_m"], sem, zp, zpe),
            }
        )
        lo, hi = zs["slope_ci95_low_m_per_decade"], zs["slope_ci95_high_m_per_decade"]
        rows.append(
            {
                "quantity": "z_sink trend [cm per decade of g_eff] (95 % interval)",
                "paper": "0 (independent)",
                "tool": f"{zs['slope_m_per_decade'] * 100:+.2f} [{lo * 100:+.2f}, {hi * 100:+.2f}]",
                "verdict": "agrees" if zs.get("flat") else "gap",
            }
        )
    return rows + _t_sink_rows(fit.get("t_sink") or {})


def _t_sink_rows(ts: dict) -> list[dict]:
    """The t_sink exponent b of t_sink ~ g_eff^b against the paper's -1/2 (none without a fit)."""
    if not ts:
        return []
    lo, hi = ts["exponent_ci95_low"], ts["exponent_ci95_high"]
    half = 0.5 * (hi - lo)
    return [
        {
            "quantity": "t_sink ~ g_eff^b: b (95 % interval)",
            "paper": "-1/2",
            "tool": f"{ts['exponent']:.3f} [{lo:.3f}, {hi:.3f}]",
            "verdict": "agrees"
            if lo <= -0.5 <= hi
            else verdict(ts["exponent"], half / 1.96, -0.5, 0.0),
        }
    ]


def _kappa_rows(ok: pd.DataFrame, fit: dict, summary: dict) -> list[dict]:
    """kappa per run, alpha, and Eq. 7 with the fitted alpha."""
    rows = []
    ap, ape = PAPER["alpha_N_s2_m2"]
    for _, r in ok.iterrows():
        k = r.get("kappa_N_m")
        kse = r.get("kappa_se_N_m")
        kse = kse if kse is not None and math.isfinite(kse) else None
        g = r["g_eff_m_s2"]
        rows.append(
            {
                "quantity": f"kappa at {describe_g(g)} [N/m] (a(z), lambda = "
                f"{r['lambda_m']:.3g} m)",
                "paper": f"{ap * g:.3g} ± {ape * g:.2g} (alpha g)",
                "tool": _f(k, ".4g") + (f" ± {kse:.2g}" if kse is not None else ""),
                "verdict": verdict(k, kse, ap * g, ape * g),
            }
        )
    al = fit.get("alpha") or {}
    if al.get("alpha_N_s2_m2") is not None:
        rows.append(
            {
                "quantity": "alpha [N s2/m2] (kappa = alpha g_eff)",
                "paper": f"{ap} ± {ape}",
                "tool": f"{al['alpha_N_s2_m2']:.4g} ± {al['alpha_se_N_s2_m2']:.2g}",
                "verdict": verdict(al["alpha_N_s2_m2"], al["alpha_se_N_s2_m2"], ap, ape),
            }
        )
    model = summary.get("model") or {}
    if model:
        z7 = model.get("z_sink_eq7_m")
        rows.append(
            {
                "quantity": "Eq. 7 with the fitted alpha [cm]",
                "paper": "15 (with alpha = 0.415)",
                "tool": _f(z7, ".2f", 100) if z7 else str(model.get("message")),
                "verdict": verdict(z7, None, *PAPER["z_sink_eq7_m"]),
            }
        )
    return rows


def _eq1_rows(summary: dict) -> list[dict]:
    """Eq. 1 with the campaign's fitted alpha and eta beside Eq. 7 and the DEM mean (one mass
    only)."""
    rows: list[dict] = []
    sk = summary.get("sinking") or {}
    grp = (sk.get("by_mass") or [None])[0] if len(sk.get("by_mass") or []) == 1 else None
    if grp and grp.get("z_sink_eq1_m") is not None:
        zd = grp["z_sink_dem_mean_m"]
        z1, z7 = grp["z_sink_eq1_m"], grp.get("z_sink_eq7_m")
        rows.append(
            {
                "quantity": "Eq. 1 with the fitted alpha and drag eta [cm] (the paper drops "
                "eta v^2)",
                "paper": "- (the paper puts its 15 against 14 cm down to the dropped drag)",
                "tool": f"{z1 * 100:.2f} (eta = {sk['eta_kg_m']:.3g} ± "
                f"{sk['eta_se_kg_m']:.2g} kg/m; Eq. 7 with the same fits "
                f"{_f(z7, '.2f', 100)}; DEM mean {_f(zd, '.2f', 100)})",
                "verdict": (
                    f"Eq. 1 {(z1 / zd - 1) * 100:+.1f} %, Eq. 7 "
                    f"{(grp['z_sink_eq7_m'] / zd - 1) * 100:+.1f} % from the DEM mean"
                )
                if zd and z7 is not None
                else "-",
            }
        )
    return rows


def _kinematics_rows(ok: pd.DataFrame) -> list[dict]:
    """v_max and the deepest a/g_eff per run with their trends over g_eff, and the packing
    fraction."""
    rows = []
    if len(ok) >= 2:
        g = ok["g_eff_m_s2"].to_numpy(float)
        s_v = _slope(g, ok["v_max_m_s"].to_numpy(float))
        # the peak of a is the release itself (a = g_eff, free fall at rest): the dynamics are in
        # the deceleration before the arrest, the minimum of a (Figs. 2A, 3A)
        amin = (
            (ok["a_min_m_s2"].abs() / ok["g_eff_m_s2"]).to_numpy(float)
            if "a_min_m_s2" in ok
            else None
        )
        s_a = _slope(g, amin) if amin is not None else None
        for _, r in ok.iterrows():
            a_rel = r.get("a_min_m_s2", math.nan) / r["g_eff_m_s2"]
            rows.append(
                {
                    "quantity": f"v_max, deepest a/g_eff at {describe_g(r['g_eff_m_s2'])}",
                    "paper": "Figs. 2B, 3B; 2A, 3A",
                    "tool": f"{_f(r['v_max_m_s'], '.3g')} m/s, {_f(a_rel, '.3g')}",
                    "verdict": "-",
                }
            )
        rows.append(
            {
                "quantity": "v_max ~ g_eff^s: s",
                "paper": "v_max rises with g_eff (1/2 if the dynamics only rescale time)",
                "tool": _f(s_v, ".3f"),
                "verdict": "agrees" if s_v is not None and s_v > 0 else "gap",
            }
        )
        if s_a is not None:
            rows.append(
                {
                    "quantity": "deepest deceleration, abs(a_min)/g_eff ~ g_eff^s: s",
                    "paper": "the minimum of a/g gets shallower as g_eff falls (Fig. 2A): s > -1",
                    "tool": _f(s_a, ".3f"),
                    "verdict": "agrees" if s_a > -1 else "gap",
                }
            )
    return rows + _packing_rows(ok)


def _packing_rows(ok: pd.DataFrame) -> list[dict]:
    """The mean packing fraction of the bed core against the paper's (none without ok runs)."""
    if "packing_fraction" not in ok or not len(ok):
        return []
    phi = float(ok["packing_fraction"].mean())
    pp, ppe = PAPER["packing_fraction"]
    return [
        {
            "quantity": "packing fraction (bed core)",
            "paper": f"{pp} ± {ppe}",
            "tool": f"{phi:.3f}",
            "verdict": verdict(phi, None, pp, ppe),
        }
    ]
