"""A campaign's results: results.csv / results.parquet (one row per run) and summary.json (the fits).

Rows hold every result.json field (nested dicts flattened as `parent.key`) plus the sweep values
as `sweep.<axis>` and the run id. The summary holds alpha (kappa = alpha g_eff), the t_sink
power-law exponent with its 95 % interval, z_sink mean and spread and trend, the model's z_sink
from the fitted alpha (Eq. 7), the cost of the campaign and what bed reuse saved.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd

from .errors import FitError
from .fit import fit_campaign
from .runner import write_atomic, write_json_atomic
from .solver import solve_z_sink


def _flat(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def collect(cdir: Path) -> pd.DataFrame:
    """One row per run that has a result.json."""
    cdir = Path(cdir)
    doc = json.loads((cdir / "campaign.json").read_text())
    rows = []
    for r in doc["runs"]:
        res = cdir / "runs" / r["run_id"] / "result.json"
        if not res.exists():
            continue
        row = {"run_id": r["run_id"], **{f"sweep.{k}": v for k, v in r["sweep"].items()}}
        row.update(_flat(json.loads(res.read_text())))
        rows.append(row)
    df = pd.DataFrame(rows)
    for col in df.columns:  # sweep columns mix numbers and body names: keep them as text
        if col.startswith("sweep.") and df[col].map(type).nunique() > 1:
            df[col] = df[col].astype(str)
    return df


def bed_savings(df: pd.DataFrame, cdir: Path) -> dict:
    """What packing each bed once saved: measured bed wall times, against one bed per run."""
    if df.empty or "bed_key" not in df:
        return {}
    from .campaign import bed_cache_dir
    beds = {}
    for key in df["bed_key"].dropna().unique():
        meta = bed_cache_dir(cdir) / key / "bed.json"
        if meta.exists():
            beds[key] = json.loads(meta.read_text())["wall_s"]
    if not beds:
        return {}
    used = df["bed_key"].value_counts()
    packed_s = float(sum(beds.values()))
    without_s = float(sum(beds[k] * int(used[k]) for k in beds))
    return {"beds_packed": len(beds), "runs_using_them": int(used[list(beds)].sum()),
            "bed_wall_s": packed_s, "bed_wall_without_reuse_s": without_s,
            "saved_s": without_s - packed_s, "saved_fraction": (without_s - packed_s) / without_s if without_s else 0.0}


def summarize(df: pd.DataFrame, cdir: Path) -> dict:
    ok = df[df["status"] == "ok"] if not df.empty else df
    out: dict = {"runs_with_result": int(len(df)),
                 "status_counts": {k: int(v) for k, v in df["status"].value_counts().items()} if not df.empty else {}}
    if len(ok):
        fit = fit_campaign(ok[["g_eff_m_s2", "kappa_N_m", "t_sink_s", "z_sink_m"]].astype(float), strict=False)
        out["fit"] = fit.to_dict()
        if fit.alpha is not None:
            m = float(ok["intruder_mass_kg"].iloc[0])
            lam = float(ok["lambda_m"].iloc[0])
            z = solve_z_sink(fit.alpha.alpha_N_s2_m2, lam, m)
            out["model"] = {"alpha_N_s2_m2": fit.alpha.alpha_N_s2_m2, "lambda_m": lam, "mass_kg": m,
                            "c": z.c, "z_sink_eq7_m": z.z_sink_m if z.finite else None,
                            "status": z.status, "message": z.message}
    else:
        out["fit"] = None
    cost = {"sink_wall_s": float(df["wall_s"].sum()) if "wall_s" in df else 0.0,
            "particle_steps": float(df["particle_steps"].sum()) if "particle_steps" in df else 0.0}
    cost["bed"] = bed_savings(df, cdir)
    cost["total_engine_wall_s"] = cost["sink_wall_s"] + cost["bed"].get("bed_wall_s", 0.0)
    out["cost"] = cost
    return out


def _clean(x):
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_clean(v) for v in x]
    if isinstance(x, (np.floating,)):
        return _clean(float(x))
    if isinstance(x, (np.integer,)):
        return int(x)
    return x


def write_results(cdir: Path) -> tuple[pd.DataFrame, dict]:
    """results.csv, results.parquet and summary.json, each written atomically."""
    cdir = Path(cdir)
    df = collect(cdir)
    write_atomic(cdir / "results.csv", df.to_csv(index=False))
    tmp = cdir / ".results.parquet.tmp"
    df.to_parquet(tmp, index=False)
    tmp.replace(cdir / "results.parquet")
    try:
        summary = summarize(df, cdir)
    except FitError as exc:
        summary = {"fit": None, "error": str(exc)}
    summary = _clean(summary)
    write_json_atomic(cdir / "summary.json", summary)
    return df, summary
