"""A campaign's results: results.csv / results.parquet (one row per run) and summary.json (the
fits).

Rows hold every result.json field (nested dicts flattened as `parent.key`) plus the sweep values
as `sweep.<axis>` and the run id, and `refit.*` columns computed here from each run's
trajectory.csv (refit_runs: Eq. 2 on the interval-mean acceleration, Eq. 1 with kappa and eta,
lambda free, and the per-run Eq. 1 / Eq. 7 predictions). The summary holds alpha (kappa = alpha
g_eff), the t_sink power-law exponent with its 95 % interval, z_sink mean and spread and trend,
the model's z_sink from the fitted alpha (Eq. 7), the tests that can fail (alpha from kappa/g,
kappa ~ g^s, the z_sink equivalence test, t_sink's exponent split by independent and rescaled
runs), the Eq. 1 analysis (`sinking`: campaign alpha and eta, Eq. 7 and Eq. 1 predictions beside
the runs, per mass and per container radius: campaign/sinking.py), the cost of the campaign and
what bed reuse saved.
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from orchestrator.core.errors import FitError, SinkdemError, SpecError
from orchestrator.analysis.alpha_methods import trimmed_kappas
from orchestrator.analysis.fit import (
    fit_campaign,
    fit_kappa,
    fit_kappa_eta,
    fit_kappa_lambda,
    t_sink_exponent_split,
)
from orchestrator.core.io import write_atomic, write_json_atomic
from orchestrator.analysis.replicates import replicate_summary
from orchestrator.analysis.solver import solve_z_sink
from orchestrator.run.release import depths_from_surface
from orchestrator.campaign.sinking import sinking_summary
from orchestrator.core.io import clean_json as _clean
from orchestrator.run.result import read_result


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
        res = read_result(cdir / "runs" / r["run_id"])
        if res is None:
            f = cdir / "runs" / r["run_id"] / "result.json"
            if f.exists():  # said, not silently dropped: a table that misses a run misleads
                print(
                    f"sinkdem: {f}: not a valid result.json (docs/result.md); left out of the "
                    f"results",
                    file=sys.stderr,
                )
            continue
        row = {"run_id": r["run_id"], **{f"sweep.{k}": v for k, v in r["sweep"].items()}}
        row.update(relative_paths(_flat(res.to_dict()), cdir, Path(res.run_dir).parent.parent))
        row["run_dir"] = f"runs/{r['run_id']}"  # relative to the campaign folder, which may move
        row.update(_linear_spring_contact(cdir / "runs" / r["run_id"], res.backend))
        row.update(_surface_backfill(row, cdir))
        rows.append(row)
    df = pd.DataFrame(rows)
    for col in df.columns:  # sweep columns mix numbers and body names: keep them as text
        if col.startswith("sweep.") and df[col].map(type).nunique() > 1:
            df[col] = df[col].astype(str)
    return df


def _surface_backfill(row: dict, cdir: Path) -> dict:
    """The surface keys (release_offset_m, z_sink_surface_m, ...) of an ok run made before runs
    measured them, from its folder's bed.data (paper_methods.surface_of: the bed as packed);
    {} when the run has them or its folder has no bed.data."""
    if row.get("status") != "ok" or row.get("release_offset_m") is not None:
        return {}
    if not (cdir / row["run_dir"] / "bed.data").exists() or row.get("release_height_m") is None:
        return {}
    from orchestrator.campaign.paper_methods import surface_of

    facts = surface_of(pd.Series(row), cdir)
    if facts.get("release_offset_m") is None:
        return {}
    keep = ("surface_height_m", "surface_source", "release_offset_m")
    out = {k: facts[k] for k in keep}
    return out | depths_from_surface(row | out)


def relative_paths(row: dict, cdir: Path, written_in: Path) -> dict:
    """The row with paths relative to the campaign folder, which may move (or be committed to
    docs/data): in every text, the campaign folder as the run wrote it (`written_in`, its
    result.json's run_dir two levels up) or as it is now, so a message naming runs/<id>/log.sink
    says it so; the folder a run's bed came from (`bed_origin.folder`), when absolute still."""
    roots = {
        str(Path(p))
        for p in (written_in, Path(cdir).resolve(), Path(cdir).absolute())
        if Path(p).is_absolute() and str(p) != "/"
    }
    out = {}
    for key, value in row.items():
        if isinstance(value, str):
            for root in sorted(roots, key=len, reverse=True):
                value = value.replace(root + "/", "")
        if key == "bed_origin.folder" and isinstance(value, str) and Path(value).is_absolute():
            value = os.path.relpath(value, Path(cdir).resolve())
        out[key] = value
    return out


def _linear_spring_contact(run_dir: Path, backend: str) -> dict:
    """effective_contact.* of a LAMMPS run with material.tangential_model = linear_history as this
    version names it (result.json of runs made before it said mindlin); {} for every other run
    (engines whose capabilities have no linear tangential spring)."""
    from orchestrator.engines import registry

    if backend not in registry.names():
        return {}
    if not registry.backend(backend).capabilities.linear_tangential_spring:
        return {}
    try:
        scene = json.loads((run_dir / "spec.json").read_text())["scene"]
    except (OSError, ValueError, KeyError):
        return {}
    if (scene.get("material") or {}).get("tangential_model") != "linear_history":
        return {}
    from orchestrator import scene as S
    from orchestrator.run.facts import effective_contact

    scene.pop("templates", None)  # the LAMMPS contact does not depend on template overrides
    try:
        target = S.Target(S.Scene.model_validate(scene), backend)
        return _flat({"effective_contact": effective_contact(target)})
    except ValueError:
        return {}


def bed_savings(df: pd.DataFrame, cdir: Path) -> dict:
    """What packing each bed once saved: measured bed wall times, against one bed per run."""
    if df.empty or "bed_key" not in df:
        return {}
    from orchestrator.campaign.folder import bed_cache_dir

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
    return {
        "beds_packed": len(beds),
        "runs_using_them": int(used[list(beds)].sum()),
        "bed_wall_s": packed_s,
        "bed_wall_without_reuse_s": without_s,
        "saved_s": without_s - packed_s,
        "saved_fraction": (without_s - packed_s) / without_s if without_s else 0.0,
    }


def _refit_one(traj: Path, g: float, m: float, lam: float, z_sink_m: float | None) -> dict:
    """refit.* values of one run (docstring of refit_runs)."""
    out: dict = {}
    k2 = fit_kappa(traj, g, m, lam, accel="interval_mean")
    out.update(
        {
            "refit.kappa_eq2_N_m": k2.kappa_az_N_m,
            "refit.kappa_eq2_se_N_m": k2.kappa_az_se_N_m,
            "refit.block_len": k2.block_len_az,
            "refit.rho_az": k2.rho_az,
        }
    )
    ke = fit_kappa_eta(traj, g, m, lam, accel="interval_mean")
    out.update(
        {
            "refit.kappa_eq1_N_m": ke.kappa_N_m,
            "refit.kappa_eq1_se_N_m": ke.kappa_se_N_m,
            "refit.eta_kg_m": ke.eta_kg_m,
            "refit.eta_se_kg_m": ke.eta_se_kg_m,
            "refit.corr_kappa_eta": ke.corr_kappa_eta,
            "refit.z_sink_eq1_m": ke.z_sink_eq1_m,
            "refit.t_sink_eq1_s": ke.t_sink_eq1_s,
            "refit.z_sink_eq7_m": ke.z_sink_eq7_m,
            "refit.t_sink_eq6_s": ke.t_sink_eq6_s,
        }
    )
    kl = fit_kappa_lambda(traj, g, m, lambda_ref_m=lam, accel="interval_mean", n_boot=200)
    out.update(
        {
            "refit.lambda_free_m": kl.lambda_m,
            "refit.lambda_free_ci95_low_m": kl.lambda_ci95_low_m,
            "refit.lambda_free_ci95_high_m": kl.lambda_ci95_high_m,
            "refit.kappa_lambda_free_N_m": kl.kappa_N_m,
            "refit.rss_ratio_at_container_radius": kl.rss_ratio_at_reference,
            "refit.lambda_free_at_ceiling": kl.at_ceiling,
        }
    )
    # last, so the columns of tables made before them keep their order
    for name, t in trimmed_kappas(traj, g, m, lam, z_sink_m).items():
        out[f"refit.kappa_{name}_N_m"] = t.kappa_N_m
        out[f"refit.kappa_{name}_se_N_m"] = t.kappa_se_N_m
    return out


def refit_runs(df: pd.DataFrame, cdir: Path) -> pd.DataFrame:
    """df with refit.* columns for every ok run, computed from its trajectory.csv:

    refit.kappa_eq2_N_m (+ _se): Eq. 2 with lambda = the container radius on the interval-mean
      acceleration (kinematics.interval_mean_acceleration; result.json's kappa_N_m uses the
      sampled force), block-bootstrap SE;
    refit.kappa_eq1_N_m, refit.eta_kg_m (+ _se, corr): Eq. 1, m a = m g - eta v^2 - kappa lambda
      (1 - exp(-z/lambda)), fitted linearly in both (fit.fit_kappa_eta);
    refit.z_sink_eq1_m, refit.t_sink_eq1_s: Eq. 1 with the run's own pair; refit.z_sink_eq7_m,
      refit.t_sink_eq6_s: Eq. 7 / Eq. 6 with the run's Eq. 2 kappa;
    refit.lambda_free_m (+ ci95 low/high): lambda fitted with kappa (fit.fit_kappa_lambda);
    refit.kappa_az_from_1cm_N_m, refit.kappa_az_from_2cm_N_m (+ _se): Eq. 2 on the sampled force
      from 1 (2) cm to 0.8 z_sink only (alpha_methods.trimmed_kappas).
    A run whose refit fails gets refit.error (the message) and NaN elsewhere.
    """
    if df.empty or "status" not in df:
        return df
    rows = []
    for _, r in df.iterrows():
        out: dict = {}
        traj = Path(cdir) / "runs" / str(r["run_id"]) / "trajectory.csv"
        if r.get("status") == "ok" and traj.exists():
            try:
                z = r.get("z_sink_m")
                out = _refit_one(
                    traj,
                    float(r["g_eff_m_s2"]),
                    float(r["intruder_mass_kg"]),
                    float(r["lambda_m"]),
                    float(z) if pd.notna(z) else None,
                )
            except SinkdemError as exc:
                out = {"refit.error": str(exc)}
        rows.append(out)
    extra = pd.DataFrame(rows, index=df.index)
    if extra.empty:
        return df
    return pd.concat(
        [df.drop(columns=[c for c in extra.columns if c in df.columns]), extra], axis=1
    )


def _groups(ok: pd.DataFrame) -> np.ndarray | None:
    """A label per run of its (intruder mass, container radius) when the campaign varies either;
    None when every run shares them."""
    cols = [c for c in ("intruder_mass_kg", "lambda_m") if c in ok]
    if not cols:
        return None
    lab = ok[cols].astype(float).round(12).astype(str).agg("|".join, axis=1).to_numpy()
    return lab if np.unique(lab).size > 1 else None


def eq7_model(alpha_N_s2_m2: float, ok: pd.DataFrame) -> dict:
    """Eq. 7 with the campaign's alpha: z_sink from c = alpha lambda / m (solver.solve_z_sink).

    One prediction needs one (m, lambda): a campaign whose runs differ in intruder mass or lambda
    gets no single line (status "varies"); its per-mass predictions are in sinking.by_mass.
    """
    masses = np.unique(np.round(ok["intruder_mass_kg"].to_numpy(float), 12))
    lambdas = np.unique(np.round(ok["lambda_m"].to_numpy(float), 12))
    if len(masses) > 1 or len(lambdas) > 1:
        return {
            "alpha_N_s2_m2": alpha_N_s2_m2,
            "lambda_m": None,
            "mass_kg": None,
            "c": None,
            "z_sink_eq7_m": None,
            "status": "varies",
            "message": f"the runs have {len(masses)} intruder masses and {len(lambdas)} values of "
            f"lambda, "
            "so there is no single Eq. 7 line: see the per-mass table (sinking.by_mass)",
        }
    m, lam = float(masses[0]), float(lambdas[0])
    z = solve_z_sink(alpha_N_s2_m2, lam, m)
    return {
        "alpha_N_s2_m2": alpha_N_s2_m2,
        "lambda_m": lam,
        "mass_kg": m,
        "c": z.c,
        "z_sink_eq7_m": z.z_sink_m if z.finite else None,
        "status": z.status,
        "message": z.message,
    }


def summarize(df: pd.DataFrame, cdir: Path) -> dict:
    ok = df[df["status"] == "ok"] if not df.empty else df
    out: dict = {
        "runs_with_result": int(len(df)),
        "status_counts": {k: int(v) for k, v in df["status"].value_counts().items()}
        if not df.empty
        else {},
    }
    if len(ok):
        groups = _groups(ok)
        fit = fit_campaign(
            ok[["g_eff_m_s2", "kappa_N_m", "t_sink_s", "z_sink_m"]].astype(float),
            strict=False,
            groups=groups,
        )
        out["fit"] = fit.to_dict()
        out["fit"]["groups"] = (
            "one level per (intruder mass, container radius) in kappa_power_law and "
            "z_sink_equivalence"
            if groups is not None
            else None
        )
        if "Pi" in ok:
            out["t_sink_split"] = t_sink_exponent_split(
                ok["g_eff_m_s2"].to_numpy(float),
                ok["t_sink_s"].to_numpy(float),
                ok["Pi"].to_numpy(float),
                groups,
            )
        out["sinking"] = sinking_summary(ok)
        rep = replicate_summary(ok)
        if rep is not None:
            out["replicates"] = rep
        if fit.alpha is not None:
            out["model"] = eq7_model(fit.alpha.alpha_N_s2_m2, ok)
    else:
        out["fit"] = None
    cost = {
        "sink_wall_s": float(df["wall_s"].sum()) if "wall_s" in df else 0.0,
        "particle_steps": float(df["particle_steps"].sum()) if "particle_steps" in df else 0.0,
    }
    cost["bed"] = bed_savings(df, cdir)
    cost["total_engine_wall_s"] = cost["sink_wall_s"] + cost["bed"].get("bed_wall_s", 0.0)
    out["cost"] = cost
    return out


def write_results(cdir: Path) -> tuple[pd.DataFrame, dict]:
    """results.csv, results.parquet and summary.json, each written atomically."""
    cdir = Path(cdir)
    df = refit_runs(collect(cdir), cdir)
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


def add_campaign_rows(data_dir: Path, campaign_dirs: list[Path]) -> pd.DataFrame:
    """The data folder's results.csv with the runs of campaign folders added (written back).

    For a campaign finished in parts whose earlier folders are gone (another machine): each
    campaign folder's table is written as `sinkdem report` writes it (write_results); a run
    already in the data table (same run id) is replaced by the campaign's row, a new run is
    appended in the campaign's order; the table's columns keep their order, new ones come last.
    """
    data_dir = Path(data_dir)
    table = data_dir / "results.csv"
    old = pd.read_csv(table) if table.is_file() else pd.DataFrame()
    for cdir in campaign_dirs:
        if not (Path(cdir) / "campaign.json").is_file():
            raise SpecError(
                f"{cdir} is not a campaign folder (no campaign.json): --add-runs takes the "
                f"folder `sinkdem campaign -o` wrote",
                path="add_runs",
                value=str(cdir),
                valid="a campaign folder",
            )
        new, _ = write_results(Path(cdir))
        if new.empty:
            continue
        order = list(dict.fromkeys([*old.get("run_id", []), *new["run_id"]]))
        columns = list(old.columns) + [c for c in new.columns if c not in old.columns]
        kept = old[~old["run_id"].isin(new["run_id"])] if len(old) else old
        both = pd.concat([kept, new], ignore_index=True).set_index("run_id", drop=False)
        old = both.loc[order].reset_index(drop=True).reindex(columns=columns)
    write_atomic(table, old.to_csv(index=False))
    return old


def resummarize_table(data_dir: Path) -> dict:
    """summary.json of a data folder (docs/data/NAME) recomputed from its results.csv alone.

    For a table whose campaign folder is gone: the fits are recomputed from the table's columns
    (refit.* included); the bed reuse (cost.bed), which needs the bed cache, is kept from the
    summary.json already there when no beds/ folder is beside the table.
    """
    data_dir = Path(data_dir)
    table = data_dir / "results.csv"
    if not table.is_file():
        raise SpecError(
            f"{table} does not exist: --table needs a folder holding results.csv",
            path="campaign_dir",
            value=str(data_dir),
            valid="a folder with results.csv",
        )
    df = pd.read_csv(table)
    old_path = data_dir / "summary.json"
    old = json.loads(old_path.read_text()) if old_path.is_file() else {}
    try:
        summary = summarize(df, data_dir)
    except FitError as exc:
        summary = {"fit": None, "error": str(exc)}
    if not summary["cost"].get("bed") and (old.get("cost") or {}).get("bed"):
        summary["cost"]["bed"] = old["cost"]["bed"]
        summary["cost"]["total_engine_wall_s"] = summary["cost"]["sink_wall_s"] + old["cost"][
            "bed"
        ].get("bed_wall_s", 0.0)
    summary = _clean(summary)
    write_json_atomic(old_path, summary)
    return summary
