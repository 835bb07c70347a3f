"""The report.md section on replicates: each bed's runs, the bed-to-bed spread and the paired
equivalence test of z_sink (analysis/replicates.py), for a campaign that sinks one scene into
several independent beds."""

from __future__ import annotations

import math

import pandas as pd

from orchestrator.scene.gravity import describe_g

_UNITS = {
    "z_sink_m": ("z_sink", "cm", 100.0),
    "z_sink_surface_m": ("z_sink below the surface", "cm", 100.0),
    "t_sink_s": ("t_sink", "s", 1.0),
    "v_max_m_s": ("v_max", "m/s", 1.0),
    "kappa_N_m": ("kappa a(z)", "N/m", 1.0),
    "alpha_N_s2_m2": ("alpha = kappa/g", "N s2/m2", 1.0),
}


def _f(x, scale: float = 1.0) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    return f"{x * scale:.4g}"


def replicate_lines(summary: dict, ok: pd.DataFrame) -> list[str]:
    """report.md lines, one section per set of replicates in summary.json's `replicates`."""
    L: list[str] = []
    for rep in summary.get("replicates") or []:
        L += _group_lines(rep, ok[ok["bed_key"].isin(rep["bed_keys"])])
    return L


def _group_lines(rep: dict, ok: pd.DataFrame) -> list[str]:
    """One set of replicates: its runs, the spread table and the paired equivalence line."""
    title = f" ({rep['scene']})" if rep.get("scene") else ""
    L = [
        "",
        f"## Bed to bed (replicates){title}",
        "",
        f"{rep['n_beds']} independent beds; the unit of every statistic below is the bed.",
        "",
        "| bed key | seed | g_eff [m/s2] | z_sink [cm] | t_sink [s] | v_max [m/s] | "
        "kappa [N/m] | alpha [N s2/m2] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for _, r in ok.sort_values(["g_eff_m_s2", "seed"]).iterrows():
        g = float(r["g_eff_m_s2"])
        L.append(
            f"| {r['bed_key']} | {r.get('seed', '-')} | {g:.4g} | {_f(r['z_sink_m'], 100)} | "
            f"{_f(r.get('t_sink_s'))} | {_f(r.get('v_max_m_s'))} | {_f(r.get('kappa_N_m'))} | "
            f"{_f(r.get('kappa_N_m') / g)} |"
        )
    L += [
        "",
        "| quantity | g_eff | beds | mean | bed-to-bed sd | 95 % interval of the mean |",
        "|---|---|---|---|---|---|",
    ]
    for q, part in rep["spread"].items():
        name, unit, k = _UNITS[q]
        for s in part["by_g"] + ([part["over_beds"]] if "over_beds" in part else []):
            g = "all (per bed)" if s["g_eff_m_s2"] is None else describe_g(s["g_eff_m_s2"])
            L.append(
                f"| {name} [{unit}] | {g} | {s['n_beds']} | {_f(s['mean'], k)} | "
                f"{_f(s['sd'], k)} | [{_f(s['ci95_low'], k)}, {_f(s['ci95_high'], k)}] |"
            )
        L.append(
            f"| {name} [{unit}] | pooled sd | {part['pooled_dof']} dof | | "
            f"{_f(part['pooled_sd'], k)} | |"
        )
    L += _alpha_method_lines(rep.get("alpha_by_method") or [])
    L += _paired_lines(rep.get("z_sink_equivalence_paired") or {}, "z_sink")
    surface = rep.get("z_sink_surface_equivalence_paired") or {}
    return L + _paired_lines(surface, "z_sink below the surface")


def _paired_lines(eq: dict, name: str) -> list[str]:
    """A paired equivalence test of a depth, beds as the unit (or why it was not run)."""
    if eq.get("verdict") in ("passed", "failed", "undecided"):
        return [
            "",
            f"- {name} independent of g_eff, beds as the unit (paired TOST, bound "
            f"+-{eq['bound_rel_per_decade'] * 100:.0f} % per decade): **{eq['verdict']}**; "
            f"mean slope {eq['slope_rel_per_decade'] * 100:+.2f} % per decade, 90 % interval "
            f"[{eq['ci90_low_rel_per_decade'] * 100:+.2f}, "
            f"{eq['ci90_high_rel_per_decade'] * 100:+.2f}] % over {eq['n_beds']} beds.",
        ]
    if eq:
        return ["", f"- paired equivalence of {name}: {eq.get('message', 'not tested')}"]
    return []


def _alpha_method_lines(rows: list[dict]) -> list[str]:
    """The replicates' alpha by method (analysis/alpha_methods.alpha_methods_by_bed): per method
    at each g_eff and over beds, the beds' mean, bed-to-bed sd and the mean's 95 % interval."""
    if not rows:
        return []
    L = [
        "",
        "alpha = kappa / g_eff by method (lambda = the container radius; "
        "analysis/alpha_methods.py), the bed as the unit:",
        "",
        "| method | g_eff | beds | alpha mean [N s2/m2] | bed-to-bed sd | "
        "95 % interval of the mean |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        for s in r["by_g"] + ([r["over_beds"]] if len(r["by_g"]) > 1 else []):
            g = "all (per bed)" if s["g_eff_m_s2"] is None else describe_g(s["g_eff_m_s2"])
            L.append(
                f"| {r['label']} | {g} | {s['n_beds']} | {_f(s['mean'])} | {_f(s['sd'])} | "
                f"[{_f(s['ci95_low'])}, {_f(s['ci95_high'])}] |"
            )
    return L


ROUTE_QUANTITIES = (
    ("z_sink_m", "z_sink (cm)", 100.0),
    ("z_sink_surface_m", "z_sink from the surface (cm)", 100.0),
    ("t_sink_s", "t_sink (s)", 1.0),
    ("v_max_m_s", "v_max (m/s)", 1.0),
    ("kappa_N_m", "kappa (N/m)", 1.0),
    ("kappa_energy_N_m", "kappa, energy form (N/m)", 1.0),
)
"""The quantities of a route comparison (route_lines): results.csv column, label, scale."""


def _per_bed(df: pd.DataFrame, col: str) -> "pd.Series":
    return df.groupby("bed_key")[col].mean() if col in df else pd.Series(dtype=float)


def route_lines(ref: pd.DataFrame, other: pd.DataFrame, names=("poured", "fast")) -> list[str]:
    """A markdown table of two bed-preparation routes (analysis/replicates.route_difference) at
    one g_eff: `ref` and `other` are the ok rows of results.csv, one value per bed."""
    from orchestrator.analysis.replicates import route_difference

    a, b = names
    L = [
        f"| | {a}: mean, bed-to-bed sd (beds) | 95 % interval for one more {a} bed | "
        f"{b}: mean, sd (beds) | {b} - {a} mean (95 % interval) | inside |",
        "|---|---:|---:|---:|---:|---|",
    ]
    for col, label, k in ROUTE_QUANTITIES:
        r, o = _per_bed(ref, col).dropna(), _per_bed(other, col).dropna()
        if len(r) < 2 or len(o) < 1:
            continue
        d = route_difference(col, r.to_numpy(), o.to_numpy())
        sd_o = f", {d.sd_other * k:.2g}" if d.n_other >= 2 else ""
        rel = 100 * d.diff / d.mean_ref
        L.append(
            f"| {label} | {d.mean_ref * k:.4g}, {d.sd_ref * k:.2g} ({d.n_ref}) | "
            f"+- {d.one_more_half * k:.2g} | {d.mean_other * k:.4g}{sd_o} ({d.n_other}) | "
            f"{d.diff * k:+.2g} ({rel:+.1f} %) +- {d.diff_half * k:.2g} | "
            f"{'yes' if d.inside else 'no'} |"
        )
    return L


ROUTE_BED_HEADER = (
    "| route | seed | bed key | mu_s | packing, centres | volume | z_sink cm | from the surface cm "
    "| t_sink s | v_max m/s | kappa N/m (a(z)) | alpha |",
    "|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
)
"""The header of route_bed_lines' table."""


def route_bed_lines(df: pd.DataFrame, route: str) -> list[str]:
    """One markdown row per run of `df` (ok rows of results.csv), by seed: its bed and its sink."""

    def f(x, fmt: str, scale: float = 1.0) -> str:
        return "-" if x is None or pd.isna(x) else format(float(x) * scale, fmt)

    L = []
    for _, r in df.sort_values("seed").iterrows():
        L.append(
            f"| {route} | {int(r['seed'])} | {r['bed_key']} | {f(r.get('settle_friction'), '.4f')} "
            f"| {f(r.get('packing_fraction_centres'), '.4f')} "
            f"| {f(r.get('packing_fraction_volume'), '.4f')} | {f(r['z_sink_m'], '.2f', 100)} "
            f"| {f(r.get('z_sink_surface_m'), '.2f', 100)} | {f(r.get('t_sink_s'), '.3f')} "
            f"| {f(r.get('v_max_m_s'), '.3f')} | {f(r.get('kappa_N_m'), '.2f')} +- "
            f"{f(r.get('kappa_se_N_m'), '.2f')} | {f(r.get('alpha_N_s2_m2'), '.3f')} |"
        )
    return L
