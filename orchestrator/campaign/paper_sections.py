"""The campaigns of a paper report held beside its baseline (campaign/paper_report.py): the
LIGGGHTS study and the one-knob variants, run by run at the same g_eff, with the markdown table
and the results loading they share with the report.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd

from orchestrator.campaign.paper_compare import _f
from orchestrator.run.result import FINISHED
from orchestrator.scene.gravity import describe_g


_SIDE_COLUMNS = [
    "run",
    "g_eff",
    "status",
    "packing",
    "z_sink [cm]",
    "t_sink [s]",
    "v_max [m/s]",
    "kappa [N/m]",
    "baseline z_sink [cm]",
]  # the columns of side_by_side's rows


def _md_table(rows: list[dict], cols: list[str]) -> str:
    out = ["| " + " | ".join(cols) + " |", "|" + "|".join("---" for _ in cols) + "|"]
    for r in rows:
        out.append("| " + " | ".join(str(r.get(c, "")) for c in cols) + " |")
    return "\n".join(out)


def _status_text(r: pd.Series) -> str:
    """ok, or how a run ended without a sink depth: its stop reason and how close to the floor."""
    if r["status"] == "ok":
        return "ok"
    why = r.get("stop_reason") if isinstance(r.get("stop_reason"), str) else None
    gap = r.get("floor_gap_m")
    gap_s = (
        f", {gap * 100:.2f} cm above the floor"
        if gap is not None and math.isfinite(float(gap))
        else ""
    )
    return f"{r['status']}{f' ({why}{gap_s})' if why else ''}"


def side_by_side(base: pd.DataFrame, other: pd.DataFrame, label_of) -> list[dict]:
    """Each run of `other` beside the baseline run at the same g_eff: z_sink and t_sink of an ok
    run; v_max and kappa of any finished run (a reached_floor run keeps the kappa of its penetration
    phase when the bed slowed it, run/sink.py::_kappa_above_floor). Percentages: against the
    baseline."""
    rows = []
    b_ok = base[base["status"] == "ok"]
    for _, r in other.iterrows():
        b = b_ok[np.isclose(b_ok["g_eff_m_s2"], r["g_eff_m_s2"])]
        b0 = b.iloc[0] if len(b) else None

        def d(col, scale=1.0, fmt=".3g", ok_only=True):
            v = (
                r.get(col)
                if r["status"] == "ok" or (not ok_only and r["status"] in FINISHED)
                else None
            )
            v = None if v is None or pd.isna(v) else v
            w = b0.get(col) if b0 is not None else None
            if v is None or w is None or not all(math.isfinite(float(x)) for x in (v, w)):
                return _f(v, fmt, scale)
            return f"{v * scale:{fmt}} ({(v - w) / w * 100:+.1f} %)"

        rows.append(
            {
                "run": label_of(r),
                "g_eff": f"{r['g_eff_m_s2']:.3g}",
                "status": _status_text(r),
                "packing": _f(r.get("packing_fraction"), ".3f"),
                "z_sink [cm]": d("z_sink_m", 100, ".2f"),
                "t_sink [s]": d("t_sink_s", 1, ".3f"),
                "v_max [m/s]": d("v_max_m_s", 1, ".3g", ok_only=False),
                "kappa [N/m]": d("kappa_N_m", 1, ".4g", ok_only=False),
                "baseline z_sink [cm]": _f(b0["z_sink_m"] if b0 is not None else None, ".2f", 100),
            }
        )
    return rows


def _load(cdir: Path) -> tuple[pd.DataFrame, dict]:
    from orchestrator.campaign.results import write_results

    return write_results(cdir)


def _sweep_label(r: pd.Series) -> str:
    keys = [k for k in r.index if k.startswith("sweep.") and k not in ("sweep.g_eff", "sweep.seed")]
    return ", ".join(f"{k[6:]} = {r[k]}" for k in keys if pd.notna(r[k])) or str(r.get("scene"))


def _liggghts_section(df: pd.DataFrame, lig: list[Path], cdir: Path, fig_dir: Path, rel):
    """The LIGGGHTS campaigns beside the baseline runs, with the figure of their depth and
    speed."""
    from orchestrator.campaign.figures import fig_engines

    L = [
        "## LIGGGHTS 3.8 beside LAMMPS",
        "",
        "The same scene through LIGGGHTS (its Hertz model fixes kt/kn and the damping ratio "
        "from "
        "Poisson's ratio; docs/liggghts.md). Percentages: against the LAMMPS run at the same "
        "g_eff.",
        "",
    ]
    groups = [(f"lammps ({cdir.name})", df, cdir)]
    for ldir in lig:
        ldf, _ = _load(ldir)
        doc = json.loads((ldir / "campaign.json").read_text())
        groups.append((f"liggghts ({doc['name']})", ldf, ldir))
        L += [
            f"### {doc['name']}",
            "",
            f"{doc.get('description') or ''}",
            "",
            _md_table(
                side_by_side(df, ldf, lambda r: f"liggghts {describe_g(r['g_eff_m_s2'])}"),
                _SIDE_COLUMNS,
            ),
            *_unfinished(ldir),
            "",
        ]
    f_eng = fig_engines(groups, fig_dir / "fig_engines.png")
    if f_eng:
        L += [
            f"![Depth and speed against time on LAMMPS and LIGGGHTS]({rel(f_eng)})",
            "",
            "Each engine's run at each g_eff that a LIGGGHTS campaign has finished (ok or "
            "reached the floor).",
            "",
        ]
    return L


def _gaps_section(df: pd.DataFrame, gaps: list[Path]) -> list[str]:
    """The one-knob variant campaigns, each beside the baseline runs."""
    L = [
        "## Where the numbers differ from the paper, measured",
        "",
        "One-knob variants of the 1 g run (each its own campaign); percentages against the "
        "baseline run "
        "at the same g_eff.",
        "",
    ]
    for gdir in gaps:
        if not Path(gdir, "campaign.json").exists():
            continue
        gdf, _ = _load(Path(gdir))
        L += [
            f"### {Path(gdir).name}",
            "",
            _md_table(side_by_side(df, gdf, _sweep_label), _SIDE_COLUMNS),
            *_unfinished(Path(gdir)),
            "",
        ]
    return L


def comparison_sections(
    df: pd.DataFrame,
    liggghts: list[Path] | None,
    gaps: list[Path] | None,
    cdir: Path,
    fig_dir: Path,
    rel,
) -> list[str]:
    """The LIGGGHTS study and the one-knob variants, each beside the baseline runs (and a figure of
    the LIGGGHTS runs' depth and speed beside the baseline's)."""
    L: list[str] = []
    lig = [Path(d) for d in liggghts or [] if Path(d, "campaign.json").exists()]
    if lig:
        L += _liggghts_section(df, lig, cdir, fig_dir, rel)
    if gaps:
        L += _gaps_section(df, gaps)
    return L


def _unfinished(cdir: Path) -> list[str]:
    """One line naming the runs of a comparison campaign that have no result yet (none: no line)."""
    from orchestrator.campaign.folder import campaign_status

    open_runs = [r for r in campaign_status(cdir)["runs"] if r["state"] in ("pending", "running")]
    if not open_runs:
        return []

    def named(r: dict) -> str:
        axes = ", ".join(f"{k[6:]} = {v}" for k, v in r.items() if k.startswith("sweep."))
        return f"{axes or r['run_id']} ({r['state']})"

    what = "; ".join(named(r) for r in open_runs)
    return ["", f"Not finished yet: {what}. `sinkdem campaign` on `{cdir.name}` continues it."]
