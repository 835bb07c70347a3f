"""Two sections of the paper report computed from the finished runs' own files (so they apply to a
campaign made before these measures existed): alpha by method (analysis/alpha_methods.py, from each
run's trajectory.csv) and z_sink from release against z_sink below the bed's local surface
(analysis/surface.py, from result.json's surface keys or else the run folder's bed.data).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pandas as pd

from orchestrator.core.io import write_json_atomic

PAPER_ALPHA_N_S2_M2 = 0.415


def _ok(df: pd.DataFrame) -> pd.DataFrame:
    if df.empty or "status" not in df:
        return df.iloc[0:0]
    return df[df["status"] == "ok"].sort_values("g_eff_m_s2")


def alpha_methods(df: pd.DataFrame, cdir: Path) -> list[dict]:
    """alpha by method over the ok runs of a campaign folder (alpha_methods.alpha_by_method)."""
    from orchestrator.analysis.alpha_methods import alpha_by_method, kappa_by_method

    g, per_run = [], []
    for _, r in _ok(df).iterrows():
        traj = Path(cdir) / "runs" / str(r["run_id"]) / "trajectory.csv"
        if not traj.exists():
            continue
        z_sink = r.get("z_sink_m")
        z_sink = float(z_sink) if pd.notna(z_sink) else None
        per_run.append(
            kappa_by_method(
                traj,
                float(r["g_eff_m_s2"]),
                float(r["intruder_mass_kg"]),
                float(r["lambda_m"]),
                z_sink,
            )
        )
        g.append(float(r["g_eff_m_s2"]))
    return alpha_by_method(g, per_run) if per_run else []


def alpha_method_lines(df: pd.DataFrame, cdir: Path, data_dir: Path | None = None) -> list[str]:
    """The report's "alpha by method" section (and DATA/alpha_methods.json)."""
    rows = alpha_methods(df, cdir)
    if not rows:
        return []
    if data_dir is not None:
        write_json_atomic(Path(data_dir) / "alpha_methods.json", rows)
    L = [
        "## alpha by method",
        "",
        "kappa of every ok run fitted in each way (lambda = the container radius), then alpha "
        "from kappa = alpha g_eff through the origin over the runs, with its 95 % t-interval "
        "(analysis/alpha_methods.py; one run: kappa / g and the run's own interval). The first "
        "row is the one the table above judges.",
        "",
        "| method | alpha [N s2/m2] | 95 % interval | runs | against the paper's 0.415 |",
        "|---|---|---|---|---|",
    ]
    for r in rows:
        lo, hi = r["alpha_ci95"]
        gap = (r["alpha_N_s2_m2"] / PAPER_ALPHA_N_S2_M2 - 1) * 100
        L.append(
            f"| {r['label']} | {r['alpha_N_s2_m2']:.4f} | [{lo:.4f}, {hi:.4f}] | "
            f"{r['n_runs']} | {gap:+.1f} % |"
        )
    return L + [""]


def surface_of(r: pd.Series, cdir: Path) -> dict:
    """A run's surface keys: result.json's, else measured now from its bed.data (as packed)."""
    if pd.notna(r.get("release_offset_m")):
        return {k: r.get(k) for k in ("surface_height_m", "surface_source", "release_offset_m")}
    from orchestrator import scene as S
    from orchestrator.run.release import surface_facts

    run_dir = Path(cdir) / "runs" / str(r["run_id"])
    try:
        scene = json.loads((run_dir / "spec.json").read_text())["scene"]
        scene.pop("templates", None)
        return surface_facts(
            S.Scene.model_validate(scene), run_dir, float(r["release_height_m"]), ""
        )
    except (OSError, ValueError, KeyError):
        return {}


def surface_lines(df: pd.DataFrame, cdir: Path) -> list[str]:
    """The report's section on where z is measured from: per ok run, the release offset and z_sink
    from release and below the local surface."""
    from orchestrator.scene.gravity import describe_g

    rows = []
    for _, r in _ok(df).iterrows():
        s = surface_of(r, cdir)
        off = s.get("release_offset_m")
        if off is None or not math.isfinite(off):
            continue
        z = float(r["z_sink_m"])
        rows.append(
            f"| {describe_g(float(r['g_eff_m_s2']))} | {s['surface_height_m'] * 100:.2f} "
            f"({s['surface_source']}) | {off * 1000:.1f} | {z * 100:.2f} | "
            f"{(z - off) * 100:.2f} |"
        )
    if not rows:
        return []
    return [
        "## Where z is measured from",
        "",
        "z_sink as the run measures it (the intruder's travel from release, released resting "
        "on the highest bead under it) and below the bed's local mean surface under it (the "
        "mean of the beads' top envelope within R of the axis: analysis/surface.py), with the "
        "release offset between them (its lowest point's height above that surface at "
        "release). "
        "Source: `release` is the bed as released; `bed.data` is the bed as packed, before its "
        "re-equilibration at g_eff.",
        "",
        "| run | local surface [cm] | release offset [mm] | z_sink from release [cm] | "
        "z_sink below the surface [cm] |",
        "|---|---|---|---|---|",
        *rows,
        "",
    ]
