"""The engines and the contact laws on one bed (issue 26, item 4): one table of the runs of several
campaign folders (engine, contact law, bed, g_eff), each set against LAMMPS with the paper's law on
the same bed at the same g_eff, and the difference judged against the bed-to-bed spread.

The spread comes from a replicate campaign's summary.json (analysis/replicates.py): for quantity
q, the pooled bed-to-bed sd s_q with its dof. Two single runs on two independent beds differ by
chance with sd s_q sqrt(2), so a difference is `inside` when

    |y - y_ref| <= t(0.975, dof) s_q sqrt(2),

the 95 % interval of the difference between runs on two independent beds: what another bed could
do. A difference outside it is one the engine or the law makes, beyond the bed. A run gets a
difference only where exactly one reference run shares its bed and g_eff (the campaigns of
examples/paper_full_engines*.toml are made so).

Only results.csv and summary.json are read, so committed data folders (docs/data/NAME) work as
well as campaign folders.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Sequence

import pandas as pd

from orchestrator.analysis.stats import t_quantile
from orchestrator.core.errors import SpecError
from orchestrator.scene.gravity import describe_g

QUANTITIES = (
    ("z_sink_m", "z_sink [cm]", 100.0, ".2f"),
    ("t_sink_s", "t_sink [s]", 1.0, ".3f"),
    ("v_max_m_s", "v_max [m/s]", 1.0, ".3f"),
    ("kappa_N_m", "kappa [N/m]", 1.0, ".2f"),
    ("alpha_N_s2_m2", "alpha [N s2/m2]", 1.0, ".3f"),
)
PAPER_KT_OVER_KN, PAPER_GAMMAT_OVER_GAMMAN = 2.0 / 7.0, 0.1


def two_bed_halfwidths(summary: dict) -> dict[str, float]:
    """t(0.975, dof) s_q sqrt(2) per quantity from summary.json's first set of replicates (module
    docstring); SpecError when the summary holds no replicates."""
    reps = summary.get("replicates") or []
    if not reps:
        raise SpecError("the spread needs a replicate campaign's summary.json (no `replicates`)")
    out = {}
    for q, *_ in QUANTITIES:
        part = reps[0]["spread"].get(q) or {}
        sd, dof = part.get("pooled_sd"), part.get("pooled_dof") or 0
        if sd is not None and dof > 0 and math.isfinite(sd):
            out[q] = t_quantile(0.975, dof) * sd * math.sqrt(2.0)
    return out


def _tangential(model: str) -> str:
    """The tangential model named in effective_contact.model (LAMMPS "granular hertz/material +
    mindlin + ...", LIGGGHTS "... tangential history")."""
    if " + " in model:
        return model.split(" + ")[1].split(" ")[0]
    words = model.split()
    return words[words.index("tangential") + 1] if "tangential" in words[:-1] else "?"


def _law(r: pd.Series) -> str:
    """The tangential law of a run: its model, kt/kn and gamma_t/gamma_n, "(the paper's)" for the
    study's LAMMPS law (Mindlin, kt/kn = 2/7, gamma_t/gamma_n = 0.1)."""
    kt, gt = r.get("effective_contact.kt_over_kn"), r.get("effective_contact.gammat_over_gamman")
    model = r.get("effective_contact.model")
    if pd.isna(kt) or pd.isna(gt) or not isinstance(model, str):
        return "?"
    tang = _tangential(model)
    paper = (
        tang == "mindlin"
        and math.isclose(kt, PAPER_KT_OVER_KN, rel_tol=1e-6)
        and math.isclose(gt, PAPER_GAMMAT_OVER_GAMMAN, rel_tol=1e-6)
    )
    return f"{tang}, kt/kn {kt:.3g}, gamma_t/gamma_n {gt:.2g}" + (" (the paper's)" if paper else "")


def engine_runs(frames: Sequence[pd.DataFrame]) -> pd.DataFrame:
    """The ok runs of the tables, one row each: engine, law, bed (key and the engine that packed
    it), g_eff and the quantities (alpha = kappa / g_eff)."""
    rows = []
    for df in frames:
        for _, r in df[df.get("status") == "ok"].iterrows():
            bed_engine = r.get("bed_origin.backend")
            row = {
                "engine": str(r["backend"]),
                "law": _law(r),
                "bed_key": str(r["bed_key"]),
                "bed_engine": str(bed_engine) if pd.notna(bed_engine) else str(r["backend"]),
                "g_eff_m_s2": float(r["g_eff_m_s2"]),
                "run_id": str(r["run_id"]),
            }
            for q, *_ in QUANTITIES[:-1]:
                row[q] = float(r[q]) if q in r and pd.notna(r[q]) else math.nan
            row["alpha_N_s2_m2"] = row["kappa_N_m"] / row["g_eff_m_s2"]
            rows.append(row)
    return pd.DataFrame(rows).drop_duplicates("run_id") if rows else pd.DataFrame()


def _is_reference(r) -> bool:
    """A run with the paper's law (Mindlin, 2/7, 0.1): only LAMMPS sets it (LIGGGHTS's kt/kn and
    gamma_t/gamma_n are fixed by its model, docs/liggghts.md), and the law is read from
    result.json's effective_contact, not from the engine's name."""
    return r["law"].endswith("(the paper's)")


def engine_table_lines(frames: Sequence[pd.DataFrame], summary: dict) -> list[str]:
    """The table (module docstring): per run its values, and for each run beside a reference
    the difference, marked `*` where it is outside the two-bed interval."""
    runs = engine_runs(frames)
    if runs.empty:
        return []
    h = two_bed_halfwidths(summary)
    runs = runs.sort_values(
        ["bed_key", "g_eff_m_s2", "engine", "law"], ascending=[True, False, True, False]
    )
    head = "| engine | contact law | bed (packed by) | g_eff | " + " | ".join(
        lab for _, lab, *_ in QUANTITIES
    )
    L = [head + " |", "|---|---|---|---|" + "---:|" * len(QUANTITIES)]
    is_ref = runs.apply(_is_reference, axis=1)
    for i, r in runs.iterrows():
        ref = runs[
            (runs["bed_key"] == r["bed_key"]) & (runs["g_eff_m_s2"] == r["g_eff_m_s2"]) & is_ref
        ]
        cells = []
        for q, _, k, fmt in QUANTITIES:
            v = r[q]
            cell = "-" if not math.isfinite(v) else f"{v * k:{fmt}}"
            if len(ref) == 1 and not is_ref[i] and math.isfinite(v):
                d = v - float(ref.iloc[0][q])
                out = q in h and abs(d) > h[q]
                cell += f" ({d * k:+{fmt}}{'*' if out else ''})"
            cells.append(cell)
        bed = f"{r['bed_key']} ({r['bed_engine']})"
        L.append(
            f"| {r['engine']} | {r['law']} | {bed} | {describe_g(r['g_eff_m_s2'])} | "
            + " | ".join(cells)
            + " |"
        )
    widths = ", ".join(f"{lab} +- {h[q] * k:{fmt}}" for q, lab, k, fmt in QUANTITIES if q in h)
    return L + [
        "",
        "In brackets: the difference from LAMMPS with the paper's law on the same bed at the "
        "same g_eff; `*`: outside the 95 % interval of the difference between runs on two "
        f"independent beds, t(0.975, dof) sd sqrt(2) from the replicates' pooled sd ({widths}).",
    ]


def read_table(folder: Path) -> pd.DataFrame:
    """results.csv of a campaign or data folder (SpecError naming it when absent)."""
    f = Path(folder) / "results.csv"
    if not f.exists():
        raise SpecError(f"{folder}: no results.csv (a campaign folder or docs/data/NAME)")
    return pd.read_csv(f)


def read_summary(folder: Path) -> dict:
    """summary.json of a replicate campaign or data folder."""
    f = Path(folder) / "summary.json"
    if not f.exists():
        raise SpecError(f"{folder}: no summary.json (the replicates' campaign or data folder)")
    return json.loads(f.read_text())
