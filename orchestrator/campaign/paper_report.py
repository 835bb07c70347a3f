"""docs/paper-reproduction.md: a campaign of the paper's scene held against the paper's numbers.

`sinkdem report CAMPAIGN_DIR --paper OUT.md` writes, besides the campaign's own report.md:

- OUT.md: one row per quantity, the paper's value against this tool's (z_sink per g_eff and its
  mean, the t_sink exponent, kappa per g_eff from a(z) with lambda = 0.15 m, alpha, Eq. 7 with the
  fitted alpha, the deepest deceleration a/g_eff and v_max against g_eff), each marked `agrees` or
  `gap` (the difference is larger than the combined error bar); the paper's Figs. 2-4 redrawn from
  the runs; engine, versions, settings, packing fraction, machine, wall time and particle-steps;
  and, for each `--gaps DIR` campaign (one-knob variants at 1 g) and each `--liggghts DIR` campaign,
  its runs side by side with the baseline run at the same g_eff;
- DATA/results.csv and DATA/summary.json (copies of the campaign's), FIGURES/*.png.

The paper's numbers (Altshuler et al., PNAS; fitted from its experiments, its DEM drawn in the same
figures): z_sink = 14.0 +- 0.6 cm at every g_eff; t_sink ~ g_eff^-1/2; kappa = alpha g_eff with
alpha = 0.415 +- 0.004 N s2/m2 (a(z) fits with lambda = 0.15 m); Eq. 7 with that alpha: z_sink ~
0.15 m; packing 0.62 +- 0.02.
"""

from __future__ import annotations

import json
import math
import platform
import shutil
from pathlib import Path
from typing import Optional

import numpy as np
import pandas as pd

from orchestrator.campaign.paper_compare import PAPER, _f, comparison_rows, verdict  # noqa: F401
from orchestrator.campaign.paper_causes import Cause, attach_causes, load_causes
from orchestrator.campaign.paper_methods import alpha_method_lines, surface_lines
from orchestrator.campaign.paper_sections import _load, _md_table, comparison_sections
from orchestrator.campaign.paper_sections import side_by_side as side_by_side
from orchestrator.core.errors import SpecError
from orchestrator.scene.gravity import describe_g


def _settings_line(spec: dict) -> str:
    """The scene's settings of a run's spec.json on one line: stiffness, dt, friction, sizes."""
    sc, dv = spec["scene"], spec.get("derived", {})
    e_bed = sc["settle"].get("youngs_modulus_Pa") or sc["material"]["youngs_modulus_Pa"]
    return (
        f"- settings: E = {sc['material']['youngs_modulus_Pa']:.3g} Pa (sink), bed packed at "
        f"E = {e_bed:.3g} Pa, "
        f"dt = {dv.get('timestep_s', float('nan')):.3g} s, policy "
        f"{sc['numerics']['stiffness_policy']}, "
        f"e = {sc['material']['restitution']}, mu = {sc['material']['friction']}, "
        f"R = {sc['intruder']['radius_m']} m, rho_int = {sc['intruder']['density_kg_m3']} "
        f"kg/m3, "
        f"lambda = {sc['container']['radius_m']} m, bed {sc['container']['bed_depth_m']} m, "
        f"target packing {sc['container']['packing_fraction']} "
        f"({sc['settle'].get('protocol', 'poured')})"
    )


def _ok_run_lines(ok: pd.DataFrame, cdir: Path, spec: dict | None) -> list[str]:
    """Particles, packing achieved (by centres or volume) and wall time of the ok runs."""
    vol = bed_volume_fraction(ok, cdir, spec["scene"] if spec is not None else None)
    by = (
        "by centre count"
        if (ok.get("packing_measure", pd.Series(dtype=object)).fillna("centres") == "centres").all()
        else "by volume"
    )
    return [
        f"- particles: {int(ok['particles'].iloc[0])}; packing fraction achieved "
        f"{ok['packing_fraction'].mean():.4f} (bed core, {by})"
        + (f"; by solid volume {vol:.4f} (docs/scenes.md)" if vol is not None else ""),
        f"- wall time: {ok['wall_s'].sum() / 3600:.2f} h of sink runs, bed "
        f"{ok['bed_wall_s'].iloc[0] / 60:.1f} min "
        f"(packed once); {ok['particle_steps'].sum():.3g} particle-steps, "
        f"{ok['particle_steps_per_s'].mean():.3g} particle-steps/s per run",
    ]


def provenance_lines(df: pd.DataFrame, cdir: Path) -> list[str]:
    """The report's provenance: campaign, engine and versions, settings, machine, packing, cost."""
    doc = json.loads((cdir / "campaign.json").read_text())
    ok = df[df["status"] == "ok"]
    lines = []
    versions = sorted(df["engine_version"].dropna().unique()) if "engine_version" in df else []
    lines.append(
        f"- campaign `{doc['name']}` (scene `{Path(doc['scene']).name}`, backend "
        f"`{doc['backend']}`), "
        f"{len(doc['runs'])} runs, {int((df['status'] == 'ok').sum())} ok"
    )
    spec_f = cdir / "runs" / df["run_id"].iloc[0] / "spec.json" if len(df) else None
    spec = json.loads(spec_f.read_text()) if spec_f is not None and spec_f.exists() else None
    sv = (spec or {}).get("provenance", {}).get("sinkdem_version", "?")
    lines.append(f"- engine: {', '.join(versions) or '?'}; sinkdem {sv}")
    if spec is not None:
        lines.append(_settings_line(spec))
        prov = spec.get("provenance", {})
        lines.append(
            f"- machine: {prov.get('host', platform.node())}, np = {prov.get('np')}, python "
            f"{prov.get('python')}"
        )
    if len(ok):
        lines += _ok_run_lines(ok, cdir, spec)
    return lines


def bed_volume_fraction(ok: pd.DataFrame, cdir: Path, scene: Optional[dict]) -> Optional[float]:
    """Mean core packing by solid volume of the ok runs: results.csv's packing_fraction_volume, or
    for runs made before it was recorded, measured from each run folder's bed.data."""
    if "packing_fraction_volume" in ok and ok["packing_fraction_volume"].notna().all():
        return float(ok["packing_fraction_volume"].mean())
    if scene is None:
        return None
    from orchestrator.run.beds import bed_geometry

    by_bed: dict = {}  # runs that share a bed (its key) are measured once: 1 s a bed at full scale
    vols = []
    for run_id, key in zip(ok["run_id"], ok.get("bed_key", ok["run_id"])):
        data = cdir / "runs" / run_id / "bed.data"
        if not data.exists():
            return None
        if key not in by_bed:
            by_bed[key] = bed_geometry(
                data, scene["container"]["radius_m"], scene["bead"]["radius_m"]
            )[1].volume
        vols.append(by_bed[key])
    return float(np.mean(vols)) if vols else None


def int_or_zero(x) -> int:
    """A results.csv count that may be missing: None or NaN (a run that was not resumed) is 0."""
    return 0 if x is None or (isinstance(x, float) and not math.isfinite(x)) else int(x)


def cost_rows(df: pd.DataFrame, cdir: Path) -> list[dict]:
    """Per ok run: `sinkdem estimate` of its scene (estimate.estimate_scene, stated before the run)
    against what the run measured. A run continued from a restart point logs only its last piece, so
    the measured one-core time is total steps x particles / (measured particle-steps/s / the MPI
    speed-up of its np): the last piece's throughput applied to every step."""
    from orchestrator import scene as S
    from orchestrator.campaign.estimate import estimate_scene, mpi_speedup

    rows = []
    for _, r in df[df["status"] == "ok"].iterrows():
        spec_f = Path(cdir) / "runs" / str(r["run_id"]) / "spec.json"
        if not spec_f.exists():
            continue
        doc = json.loads(spec_f.read_text())
        try:
            est = estimate_scene(S.load_scene(doc["scene"], seed=int(r["seed"])), str(r["backend"]))
        except (
            Exception
        ) as exc:  # an old spec the estimator cannot read: say so, do not fail the report
            rows.append({"run": describe_g(r["g_eff_m_s2"]), "predicted [min]": f"- ({exc})"})
            continue
        np_r = int(r.get("np") or 1)
        steps = int(r["steps"]) + int_or_zero(r.get("resumed_from_step"))
        pss_rank = float(r["particle_steps_per_s"]) / mpi_speedup(np_r, str(r["backend"]))
        measured_s = steps * float(r["particles"]) / pss_rank
        rows.append(
            {
                "run": describe_g(r["g_eff_m_s2"]),
                "np": np_r,
                "sink steps (estimate / run)": f"{est.sink_steps} / {steps}",
                "one core [min] (estimate / run)": f"{est.sink_wall_s / 60:.1f} / "
                f"{measured_s / 60:.1f}",
                "run / estimate": f"{measured_s / est.sink_wall_s:.2f}",
                "particle-steps/s": f"{float(r['particle_steps_per_s']):.3g}",
            }
        )
    return rows


def _relative_to(out_md: Path):
    """A function giving a path relative to OUT.md's folder (as the report's links need it)."""

    def rel(p: Path) -> str:
        try:
            return str(p.resolve().relative_to(out_md.resolve().parent))
        except ValueError:
            return str(p)

    return rel


def _header_lines(cdir: Path, out_md: Path, data_dir: Path, rel) -> list[str]:
    """The title, where the report comes from, and a note when the campaign is not finished."""
    from orchestrator.campaign.folder import campaign_status

    L = [
        "# The paper's study, reproduced",
        "",
        f"Generated by `sinkdem report CAMPAIGN_DIR --paper {out_md}` from the campaign folder "
        f"`{cdir.name}`; the campaign's results.csv and summary.json are in `{rel(data_dir)}/`. "
        "Paper: Altshuler et al., *Extraterrestrial sink dynamics in granular matter* (PNAS), "
        "DEM section.",
        "",
    ]
    st = campaign_status(cdir)
    if st["done"] < st["total"]:
        L += [
            f"**In progress:** {st['done']} of {st['total']} runs of the campaign are done "
            f"({st['running']} running, {st['failed']} failed, {st['pending']} pending); the "
            "numbers below are those of the finished runs. `sinkdem campaign` on the same folder "
            "continues it.",
            "",
        ]
    return L


def _comparison_table_lines(
    df: pd.DataFrame, summary: dict, gaps, notes, causes: list[Cause] | None = None
) -> list[str]:
    """The section "Paper against this tool": the table of comparison_rows, each gap with its
    measured cause or "not explained" (paper_causes.py), and what it reads."""
    rows, cause_lines = attach_causes(comparison_rows(df, summary), causes or [])
    problems = (summary.get("fit") or {}).get("problems") or (
        [summary["error"]] if summary.get("error") else []
    )
    L = [
        "## Paper against this tool",
        "",
        "The paper's z_sink (14.0 +- 0.6 cm, the mean of its Fig. 2C) and alpha (0.415 +- 0.004 "
        "N s2/m2, from a(z) fits to its Fig. 2D) are the values fitted from its experiments; its "
        "DEM is drawn in the same figures (Fig. 4: open diamonds) without numbers of its own. So "
        "the column `paper` holds experimental values, which its DEM was shown to match.",
        "",
        "`agrees`: the difference is within the combined error bar (the paper's and this tool's, "
        "in quadrature; at least 1 % of the paper's value where neither is quoted); `gap`: it is "
        "not. A gap's cause is one measured by a run that moved the number by more than the "
        "bed-to-bed interval, stated with its interval; else it is `not explained`.",
        "",
        _md_table(rows, ["quantity", "paper", "tool", "verdict", "cause"]),
        "",
        *cause_lines,
    ]
    L += _gap_pointer(rows, gaps, notes)
    return L + [f"- not fitted: {p}" for p in problems] + ([""] if problems else [])


def _figure_lines(f_dyn: Path | None, f_sca: Path | None, rel) -> list[str]:
    """The section "Figures": the paper's Figs. 2-4 redrawn, each with its caption."""
    L = ["## Figures", ""]
    if f_dyn:
        L += [
            f"![Figs. 2-3: a/g, v and z against t; a/g_eff against z]({rel(f_dyn)})",
            "",
            "The paper's Fig. 3 (DEM): acceleration, velocity and depth against time, and "
            "a/g_eff against depth, one run per g_eff.",
            "",
        ]
    if f_sca:
        L += [
            f"![Fig. 4: z_sink, t_sink and kappa against g_eff]({rel(f_sca)})",
            "",
            "The paper's Fig. 4 and kappa = alpha g_eff: z_sink with Eq. 7 from the fitted "
            "alpha, t_sink with its power law, kappa from a(z).",
            "",
        ]
    return L


def write_paper_report(
    cdir: Path,
    out_md: Path,
    data_dir: Path,
    fig_dir: Path,
    gaps: list[Path] | None = None,
    liggghts: list[Path] | None = None,
    notes: Optional[Path] = None,
    causes: Optional[Path] = None,
    results: Optional[tuple[pd.DataFrame, dict]] = None,
) -> Path:
    """Write OUT.md, DATA/results.csv, DATA/summary.json and FIGURES/*.png (see the module doc).
    results: the campaign's (table, summary) when the caller has just written them
    (campaign.results.write_results), so they are not computed twice."""
    from orchestrator.campaign.figures import fig_dynamics, fig_scaling
    from orchestrator.campaign.report import rest_slice_lines

    cdir, out_md, data_dir, fig_dir = Path(cdir), Path(out_md), Path(data_dir), Path(fig_dir)
    df, summary = results if results is not None else _load(cdir)
    data_dir.mkdir(parents=True, exist_ok=True)
    fig_dir.mkdir(parents=True, exist_ok=True)
    shutil.copy2(cdir / "results.csv", data_dir / "results.csv")
    shutil.copy2(cdir / "summary.json", data_dir / "summary.json")
    f_dyn = fig_dynamics(df, cdir, fig_dir / "fig_dynamics.png") if not df.empty else None
    f_sca = fig_scaling(df, summary, fig_dir / "fig_scaling.png") if not df.empty else None
    rel = _relative_to(out_md)
    L = _header_lines(cdir, out_md, data_dir, rel)
    L += _comparison_table_lines(
        df, summary, gaps, notes, load_causes(causes) if causes is not None else None
    )
    L += _figure_lines(f_dyn, f_sca, rel)
    L += (
        alpha_method_lines(df, cdir, data_dir)
        + surface_lines(df, cdir)
        + rest_slice_lines(cdir, fig_dir, rel(fig_dir))[1:]
        + [""]
    )
    L += ["## Provenance", ""] + provenance_lines(df, cdir) + [""]
    L += _cost_section(df, cdir)
    L += comparison_sections(df, liggghts, gaps, cdir, fig_dir, rel)
    if notes is not None and Path(notes).exists():
        L += [Path(notes).read_text().rstrip(), ""]
    out_md.parent.mkdir(parents=True, exist_ok=True)
    out_md.write_text("\n".join(L) + "\n")
    return out_md


def rewrite_comparison_section(
    out_md: Path, data_dir: Path, gaps=None, notes=None, causes: Optional[Path] = None
) -> Path:
    """`sinkdem report DATA --table --paper OUT.md`: the section "Paper against this tool" of an
    existing OUT.md written again from a data folder's results.csv and summary.json (for a study
    whose campaign folder is gone; the other sections stay as they are)."""
    out_md, data_dir = Path(out_md), Path(data_dir)
    doc = out_md.read_text() if out_md.exists() else ""
    head, nxt = "## Paper against this tool", "\n## "
    if head not in doc:
        raise SpecError(f"{out_md}: no section {head!r} to rewrite (write it from a campaign)")
    df = pd.read_csv(data_dir / "results.csv")
    summary = json.loads((data_dir / "summary.json").read_text())
    lines = _comparison_table_lines(
        df, summary, gaps, notes, load_causes(causes) if causes is not None else None
    )
    pre, rest = doc.split(head, 1)
    post = rest[rest.index(nxt) + 1 :] if nxt in rest else ""
    out_md.write_text(pre + "\n".join(lines) + "\n" + post)
    return out_md


def _gap_pointer(rows: list[dict], gaps, notes) -> list[str]:
    """Where a `gap` of the table is taken up: the one-knob runs and the notes, when the report has
    them."""
    if not any(str(r.get("verdict", "")).startswith("gap") for r in rows) or not (gaps or notes):
        return []
    return [
        'Each `gap` is taken up by measurement below: the one-knob runs ("Where the numbers '
        "differ from "
        'the paper, measured") and what they explain ("Status of this study and of its gaps").',
        "",
    ]


def _cost_section(df: pd.DataFrame, cdir: Path) -> list[str]:
    """The estimate of each run against the run (cost_rows), as a section."""
    L: list[str] = []
    cost = cost_rows(df, cdir)
    if cost:
        L += [
            "## Cost: the estimate against the runs",
            "",
            "`sinkdem estimate` of each run's scene (what it predicts before the run, sink phase "
            "on one core) "
            "against the run: its steps, and its one-core time from the measured particle-steps/s "
            "divided "
            "by the MPI speed-up of its np (estimate.mpi_speedup). The bed is priced and measured "
            "once "
            "(Provenance).",
            "",
            _md_table(
                cost,
                [
                    "run",
                    "np",
                    "sink steps (estimate / run)",
                    "one core [min] (estimate / run)",
                    "run / estimate",
                    "particle-steps/s",
                ],
            ),
            "",
        ]
    return L
