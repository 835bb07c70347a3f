"""report.md of a campaign folder: header, results by g_eff, fits, cost, failed runs and the
figures (drawn by campaign/figures.py) with their captions.
"""

from __future__ import annotations

import json
from typing import Optional
from pathlib import Path

import pandas as pd

from orchestrator.campaign.earlier import earlier_lines
from orchestrator.campaign.figures import (
    fig_dynamics,
    fig_engines,  # noqa: F401
    fig_scaling,
)
from orchestrator.campaign.figures_fits import fig_accel, fig_eq1, fig_lambda, fig_mass
from orchestrator.campaign.report_replicates import replicate_lines
from orchestrator.campaign.report_sinking import sinking_lines
from orchestrator.scene.gravity import describe_g


def _pm(series: Optional[pd.Series], scale: float = 1.0, fmt: str = ".3g") -> str:
    """mean +- sample std of a column ("-" when it is absent: no run got that far)."""
    if series is None:
        return "-"
    s = series.dropna().astype(float) * scale
    if s.empty:
        return "-"
    if len(s) == 1:
        return f"{s.iloc[0]:{fmt}}"
    return f"{s.mean():{fmt}} +- {s.std(ddof=1):.2g}"


def templates_used(df: pd.DataFrame, cdir: Path) -> dict:
    origins: dict[str, set] = {}
    for rid in df.get("run_id", []):
        f = Path(cdir) / "runs" / rid / "spec.json"
        if f.exists():
            for t in json.loads(f.read_text()).get("templates", []):
                origins.setdefault(t["name"], set()).add(t["origin"] + ":" + t["sha256"][:12])
    user = sorted(n for n, o in origins.items() if any(x.startswith("user") for x in o))
    return {
        "user_templates": user,
        "mixed": bool(user) and len(user) < len(origins),
        "all": {n: sorted(o) for n, o in origins.items()},
    }


def write_report(cdir: Path, df: pd.DataFrame, summary: dict) -> Path:
    cdir = Path(cdir)
    fig_dir = cdir / "figures"
    fig_dir.mkdir(exist_ok=True)
    f1 = fig_dynamics(df, cdir, fig_dir / "fig_dynamics.png") if not df.empty else None
    f2 = fig_scaling(df, summary, fig_dir / "fig_scaling.png") if not df.empty else None
    doc = json.loads((cdir / "campaign.json").read_text())
    L = _header_lines(doc, df, summary, cdir) + _results_table(df) + _fit_lines(summary)
    f3 = fig_eq1(df, summary, fig_dir / "fig_eq1.png") if not df.empty else None
    f4 = fig_mass(df, summary, fig_dir / "fig_mass.png") if not df.empty else None
    multi_r = not df.empty and "lambda_m" in df and df["lambda_m"].nunique() > 1
    f5 = fig_lambda(df, summary, fig_dir / "fig_lambda.png") if multi_r else None
    acc = fig_accel(df, cdir, fig_dir / "fig_accel.png") if not df.empty else None
    L += sinking_lines(summary, acc[1] if acc else None)
    L += replicate_lines(summary, df[df["status"] == "ok"] if not df.empty else df)
    L += _cost_lines(df, summary) + _failed_lines(df) + _figure_lines(f1, f2, f3, f4, f5, acc)
    L += rest_slice_lines(cdir, fig_dir, "figures") + earlier_lines(cdir)
    out = cdir / "report.md"
    out.write_text("\n".join(L) + "\n")
    return out


def _header_lines(doc: dict, df: pd.DataFrame, summary: dict, cdir: Path) -> list[str]:
    L = [f"# Campaign {doc['name']}", ""]
    if doc.get("description"):
        L += [doc["description"], ""]
    L += [
        f"Scene `{Path(doc['scene']).name}` on `{doc['backend']}`; {len(doc['runs'])} runs "
        f"({summary.get('status_counts', {})}).",
        "",
    ]
    if not df.empty:
        versions = sorted(df["engine_version"].dropna().unique()) if "engine_version" in df else []
        L += [f"Engine: {', '.join(versions) or '?'}.", ""]
        tu = templates_used(df, cdir)
        if tu["user_templates"]:
            L += [
                f"**Templates: mixed** - user templates {', '.join(tu['user_templates'])} "
                f"override the shipped "
                "ones (hashes in each run's spec.json).",
                "",
            ]
        else:
            L += ["Templates: all shipped (hashes in each run's spec.json).", ""]
    return L


def _results_table(df: pd.DataFrame) -> list[str]:
    L = []
    L += [
        "## Results by g_eff",
        "",
        "| g_eff [m/s2] | body | runs ok | z_sink [cm] | t_sink [s] | v_max [m/s] | kappa a(z) "
        "[N/m] | kappa energy [N/m] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    if not df.empty:
        for g, grp in df.groupby("g_eff_m_s2"):
            o = grp[grp["status"] == "ok"]
            L.append(
                f"| {g:.4g} | {describe_g(float(g))} | {len(o)}/{len(grp)} | "
                f"{_pm(o.get('z_sink_m'), 100)} | "
                f"{_pm(o.get('t_sink_s'))} | {_pm(o.get('v_max_m_s'))} | "
                f"{_pm(o.get('kappa_N_m'))} | "
                f"{_pm(o.get('kappa_energy_N_m'))} |"
            )
    return L


def _fit_lines(summary: dict) -> list[str]:
    fit = summary.get("fit") or {}
    L = []
    L += ["", "## Fits", ""]
    zs, ts, al = fit.get("z_sink"), fit.get("t_sink"), fit.get("alpha")
    if zs:
        L.append(
            f"- z_sink: mean {zs['z_sink_mean_m'] * 100:.3g} cm, spread "
            f"{zs['z_sink_std_m'] * 100:.2g} cm "
            f"({zs['z_sink_rel_spread'] * 100:.1f} %); trend "
            f"{zs['slope_m_per_decade'] * 100:+.3g} cm per decade "
            f"of g_eff, 95 % interval [{zs['slope_ci95_low_m_per_decade'] * 100:.3g}, "
            f"{zs['slope_ci95_high_m_per_decade'] * 100:.3g}] "
            f"({'flat' if zs['flat'] else 'not flat'} within it)."
        )
    if ts:
        L.append(
            f"- t_sink ~ g_eff^b with b = {ts['exponent']:.3f}, 95 % interval "
            f"[{ts['exponent_ci95_low']:.3f}, "
            f"{ts['exponent_ci95_high']:.3f}] "
            f"({'contains' if ts['consistent_with_minus_half'] else 'excludes'} "
            f"the paper's -1/2); t_sink at 1 g {ts['t_sink_at_earth_g_s']:.3g} s."
        )
    if al:
        L.append(
            f"- kappa = alpha g_eff: alpha = {al['alpha_N_s2_m2']:.4g} +- "
            f"{al['alpha_se_N_s2_m2']:.2g} N s2/m2 "
            f"(R^2 {al['r2']:.3f}); with an intercept: alpha {al['alpha_icpt_N_s2_m2']:.4g} +- "
            f"{al['alpha_icpt_se_N_s2_m2']:.2g}, kappa0 {al['kappa0_N_m']:.3g} +- "
            f"{al['kappa0_se_N_m']:.2g} N/m."
        )
    model = summary.get("model")
    if model:
        if model.get("z_sink_eq7_m"):
            L.append(
                f"- Eq. 7 with the fitted alpha (c = alpha lambda / m = {model['c']:.3g}): z_sink "
                f"= "
                f"{model['z_sink_eq7_m'] * 100:.3g} cm, against the measured mean above."
            )
        else:
            L.append(f"- Eq. 7 with the fitted alpha: {model['message']}")
    for p in fit.get("problems", []) if fit else []:
        L.append(f"- fit problem: {p}")
    return L


def _cost_lines(df: pd.DataFrame, summary: dict) -> list[str]:
    ok = df[df["status"] == "ok"] if not df.empty else df
    L = []
    cost = summary.get("cost", {})
    bed = cost.get("bed", {})
    L += [
        "",
        "## Cost",
        "",
        f"- engine wall time: {cost.get('total_engine_wall_s', 0):.0f} s "
        f"(sink runs {cost.get('sink_wall_s', 0):.0f} s, bed packing "
        f"{bed.get('bed_wall_s', 0):.0f} s); "
        f"{cost.get('particle_steps', 0):.3g} particle-steps in the sink runs",
    ]
    if bed:
        L.append(
            f"- bed reuse: {bed['beds_packed']} bed(s) packed for {bed['runs_using_them']} runs; "
            f"packing one "
            f"per run would have cost {bed['bed_wall_without_reuse_s']:.0f} s, so reuse saved "
            f"{bed['saved_s']:.0f} s ({bed['saved_fraction'] * 100:.0f} % of bed packing)."
        )
    if "particle_steps_per_s" in ok and not ok.empty:
        L.append(f"- throughput: {ok['particle_steps_per_s'].mean():.3g} particle-steps/s per run")
    return L


def _failed_lines(df: pd.DataFrame) -> list[str]:
    L = []
    failed = df[~df["status"].isin(["ok"])] if not df.empty else df
    if not failed.empty:
        L += [
            "",
            "## Runs without a sink depth",
            "",
            "| run | g_eff | status | error |",
            "|---|---|---|---|",
        ]
        for _, r in failed.iterrows():
            L.append(
                f"| {r['run_id']} | {r['g_eff_m_s2']:.4g} | {r['status']} | "
                f"{str(r.get('error') or r.get('message') or '')[:200]} |"
            )
    return L


def _figure_lines(f1, f2, f3, f4, f5, acc) -> list[str]:
    L = []
    L += ["", "## Figures", ""]
    if f1:
        L += [
            "![dynamics](figures/fig_dynamics.png)",
            "",
            "Fig. 2/3 style: acceleration, velocity and depth against time and a/g_eff against "
            "depth.",
            "",
        ]
    if f2:
        L += [
            "![scaling](figures/fig_scaling.png)",
            "",
            "Fig. 4 style: z_sink, t_sink and kappa against g_eff with the fits above.",
            "",
        ]
    for fpath, caption in (
        (f3, "Eq. 1 against Eq. 7, run by run; eta and kappa/g per run."),
        (
            f4,
            "z_sink against the intruder mass with one alpha (Eq. 7) and one alpha and eta (Eq. "
            "1).",
        ),
        (f5, "lambda fitted free against the container radius."),
        (
            acc[0] if acc else None,
            "Sampled force against the interval-mean acceleration on one run.",
        ),
    ):
        if fpath:
            L += [f"![{fpath.stem}](figures/{fpath.name})", "", caption, ""]
    return L


def rest_slice_lines(cdir: Path, fig_dir: Path, rel_dir: str) -> list[str]:
    """report.md lines: one slice through the axis at rest per g_eff
    (snapshot.campaign_rest_slices), the PNGs in fig_dir, linked as rel_dir/NAME. A slice that
    cannot be drawn is named, not fatal."""
    from orchestrator.run.snapshot import campaign_rest_slices

    try:
        slices = campaign_rest_slices(cdir, fig_dir)
    except Exception as exc:  # a picture must not cost the report: say what went wrong instead
        return [
            "",
            "## Inside the bed at rest",
            "",
            f"- no slices drawn: {type(exc).__name__}: {exc}",
        ]
    if not slices:
        return []
    L = [
        "",
        "## Inside the bed at rest",
        "",
        "A vertical slice through the axis of one run per g_eff once the intruder is at rest "
        "(`sinkdem snapshot`; docs/snapshot.md). Without `output.snapshot_at_rest` the beads are "
        "the "
        "bed as packed and the intruder is drawn at its trajectory's rest depth.",
        "",
    ]
    for sl in slices:
        g = sl.path.stem.removeprefix("slice_g")
        L += [
            f"![slice at rest, g_eff = {g} m/s2]({rel_dir}/{sl.path.name})",
            "",
            f"g_eff = {g} m/s2, {sl.label}: intruder centre at z = {sl.intruder_z_m * 100:.2f} "
            f"cm; {sl.beads_drawn} beads cut"
            + (f", {sl.contacts_drawn} contacts" if sl.contacts_drawn else "")
            + f" ({sl.source}).",
            "",
        ]
    return L
