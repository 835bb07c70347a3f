"""The report's figures of the per-run fits, beyond the paper (issue 16; matplotlib, Agg).

fig_eq1.png: z_sink of every run against Eq. 7 and Eq. 1 with the run's own fit, eta and kappa/g
per run; fig_mass.png: z_sink against the intruder mass beside Eq. 7 and Eq. 1 with one alpha and
one eta (only when the campaign varies the mass); fig_lambda.png: lambda fitted free against the
container radius; fig_accel.png: sampled against interval-mean acceleration on one run, and what
it does to kappa. The paper's figures are in campaign/figures.py.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from orchestrator.campaign.figures import plain_log_ticks, save_figure  # selects the Agg backend
import matplotlib.pyplot as plt
from orchestrator.scene.gravity import G_EARTH_M_S2, describe_g


def _ok_refit(df: pd.DataFrame) -> pd.DataFrame:
    """The ok runs that have the Eq. 1 refit (an empty table if none has)."""
    if df.empty or "refit.kappa_eq1_N_m" not in df:
        return df.iloc[0:0]
    return df[(df["status"] == "ok") & df["refit.kappa_eq1_N_m"].notna()]


def _draw_eq1_z_sink(ax, ok: pd.DataFrame) -> None:
    """Panel (A) of fig_eq1: each run's z_sink against Eq. 7 and Eq. 1 with its own fit."""
    zd = ok["z_sink_m"].to_numpy(float) * 100
    ax.plot(
        zd, ok["refit.z_sink_eq7_m"].to_numpy(float) * 100, "s", mfc="none", label="Eq. 7 (eta = 0)"
    )
    ax.plot(zd, ok["refit.z_sink_eq1_m"].to_numpy(float) * 100, "o", label="Eq. 1 (fitted eta)")
    lim = [0, max(np.nanmax(zd), np.nanmax(ok["refit.z_sink_eq7_m"].to_numpy(float) * 100)) * 1.1]
    ax.plot(lim, lim, "k-", lw=0.6, label="prediction = DEM")
    ax.set(
        xlim=lim,
        ylim=lim,
        xlabel="DEM z$_{sink}$ [cm]",
        ylabel="predicted z$_{sink}$ [cm]",
        title="(A) each run's own fit: Eq. 7 vs Eq. 1",
    )


def _draw_eta(ax, g: np.ndarray, ok: pd.DataFrame, summary: dict) -> None:
    """Panel (B) of fig_eq1: eta per run (95 % bootstrap bars) and the campaign's mean eta."""
    ax.errorbar(
        g, ok["refit.eta_kg_m"], yerr=1.96 * ok["refit.eta_se_kg_m"], fmt="o", ms=4, capsize=2
    )
    sk = summary.get("sinking") or {}
    if sk.get("eta_kg_m") is not None:
        ax.axhline(
            sk["eta_kg_m"],
            color="k",
            ls="--",
            label=f"mean eta = {sk['eta_kg_m']:.3g} +- {sk['eta_se_kg_m']:.2g} kg/m",
        )
    ax.axhline(0, color="gray", lw=0.5)
    ax.set(
        xscale="log",
        xlabel="g$_{eff}$ [m/s$^2$]",
        ylabel="eta [kg/m]",
        title="(B) drag coefficient (95 % bootstrap bars)",
    )


def fig_eq1(df: pd.DataFrame, summary: dict, path: Path) -> Path | None:
    """(A) z_sink of each run against Eq. 7 (own Eq. 2 kappa) and Eq. 1 (own kappa, eta);
    (B) eta per run against g_eff; (C) kappa/g (Eq. 2 and Eq. 1) per run against g_eff."""
    ok = _ok_refit(df)
    if ok.empty:
        return None
    fig, ax = plt.subplots(1, 3, figsize=(14, 4.3))
    _draw_eq1_z_sink(ax[0], ok)
    g = ok["g_eff_m_s2"].to_numpy(float)
    _draw_eta(ax[1], g, ok, summary)
    ax[2].plot(g, ok["refit.kappa_eq2_N_m"] / g, "s", mfc="none", label="kappa/g, Eq. 2")
    ax[2].plot(g, ok["refit.kappa_eq1_N_m"] / g, "o", label="kappa/g, Eq. 1")
    ax[2].set(
        xscale="log",
        xlabel="g$_{eff}$ [m/s$^2$]",
        ylabel="kappa / g$_{eff}$ [N s$^2$/m$^2$]",
        title="(C) alpha per run",
    )
    ax[2].set_ylim(bottom=0)
    for a in ax:
        a.grid(alpha=0.3, which="both")
        a.legend(fontsize=7)
    for a in ax[1:]:
        plain_log_ticks(a.xaxis)
    return save_figure(fig, path)


def _mass_curves(sk: dict, lam: float, mm: np.ndarray) -> tuple[list[float], list[float]]:
    """z_sink [cm] of Eq. 7 and of Eq. 1 at each mass of mm [kg] with the campaign's alpha, eta."""
    from orchestrator.analysis.fit import eq1_eq7_predictions

    z7, z1 = [], []
    for mi in mm:
        a, _, b, _ = eq1_eq7_predictions(
            sk["alpha_eq1_N_s2_m2"], sk["eta_kg_m"], sk["alpha_eq2_N_s2_m2"], lam, mi, None
        )
        z1.append(np.nan if a is None else a * 100)
        z7.append(np.nan if b is None else b * 100)
    return z7, z1


def _draw_mass_runs(ax, ok: pd.DataFrame) -> None:
    """The runs of fig_mass, one marker and colour per g_eff: z_sink (A) and kappa/g (B)."""
    for i, (g, grp) in enumerate(ok.groupby("g_eff_m_s2")):
        col = f"C{i % 10}"
        m_g, mark = grp["intruder_mass_kg"] * 1e3, "os^Dv"[i % 5]
        ax[0].plot(
            m_g,
            grp["z_sink_m"] * 100,
            mark,
            mfc="none",
            color=col,
            label=f"DEM, {describe_g(float(g))} ({g:.3g} m/s$^2$)",
        )
        ax[1].plot(
            m_g,
            grp["refit.kappa_eq2_N_m"] / g,
            mark,
            mfc="none",
            color=col,
            label=f"Eq. 2 kappa/g, {describe_g(float(g))}",
        )
        ax[1].plot(
            m_g,
            grp["refit.kappa_eq1_N_m"] / g,
            mark,
            color=col,
            label=f"Eq. 1 kappa/g, {describe_g(float(g))}",
        )


def fig_mass(df: pd.DataFrame, summary: dict, path: Path) -> Path | None:
    """z_sink against intruder mass (DEM, per g_eff) with Eq. 7 (campaign alpha, Eq. 2) and Eq. 1
    (campaign alpha and eta) curves; kappa/g against mass. Only for campaigns with >= 2 masses."""
    ok = _ok_refit(df)
    sk = summary.get("sinking") or {}
    if ok.empty or ok["intruder_mass_kg"].nunique() < 2 or sk.get("alpha_eq1_N_s2_m2") is None:
        return None
    lam = float(ok["lambda_m"].iloc[0])
    m = ok["intruder_mass_kg"].to_numpy(float)
    mm = np.linspace(m.min() * 0.8, m.max() * 1.15, 40)
    z7, z1 = _mass_curves(sk, lam, mm)
    fig, ax = plt.subplots(1, 2, figsize=(10.5, 4.3))
    _draw_mass_runs(ax, ok)
    ax[0].plot(mm * 1e3, z7, "k--", label=f"Eq. 7, one alpha = {sk['alpha_eq2_N_s2_m2']:.3g}")
    ax[0].plot(
        mm * 1e3,
        z1,
        "C3-",
        label=f"Eq. 1, alpha = {sk['alpha_eq1_N_s2_m2']:.3g}, eta = {sk['eta_kg_m']:.3g}",
    )
    ax[0].set(
        xlabel="intruder mass m [g]", ylabel="z$_{sink}$ [cm]", title="(A) sink depth against mass"
    )
    ax[0].set_ylim(bottom=0)
    ax[1].set(
        xlabel="intruder mass m [g]",
        ylabel="kappa / g$_{eff}$ [N s$^2$/m$^2$]",
        title="(B) alpha per run",
    )
    ax[1].set_ylim(bottom=0)
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(fontsize=7)
    return save_figure(fig, path)


def fig_lambda(df: pd.DataFrame, summary: dict, path: Path) -> Path | None:
    """lambda fitted free (95 % bootstrap interval) against the container radius, with the
    lambda = R line."""
    ok = _ok_refit(df)
    if ok.empty or "refit.lambda_free_m" not in ok:
        return None
    R = ok["lambda_m"].to_numpy(float) * 100
    lf = ok["refit.lambda_free_m"].to_numpy(float) * 100
    lo = ok["refit.lambda_free_ci95_low_m"].to_numpy(float) * 100
    hi = ok["refit.lambda_free_ci95_high_m"].to_numpy(float) * 100
    hi_plot = np.where(np.isfinite(hi), hi, np.nanmax(R) * 3)
    jitter = 1 + 0.02 * (np.arange(R.size) % 5 - 2)
    fig, ax = plt.subplots(figsize=(5.5, 4.3))
    ax.errorbar(
        R * jitter,
        lf,
        yerr=[lf - lo, hi_plot - lf],
        fmt="o",
        ms=4,
        capsize=2,
        label="lambda fitted with kappa (Eq. 2), 95 % bootstrap",
    )
    rr = np.array([0, np.nanmax(R) * 1.2])
    ax.plot(rr, rr, "k--", label="lambda = container radius (the paper)")
    ax.set(
        xlabel="container radius [cm]",
        ylabel="lambda [cm]",
        title="Janssen length: free fit vs container",
    )
    ax.set_xlim(left=0)
    ax.set_ylim(bottom=0, top=max(np.nanmax(R) * 1.3, np.nanmax(lf) * 1.3))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return save_figure(fig, path)


def _accel_run(ok: pd.DataFrame) -> pd.Series:
    """The ok run at the g_eff closest to 1 g (log distance), the lowest seed among ties."""
    return ok.iloc[
        int(
            np.argmin(
                np.abs(np.log(ok["g_eff_m_s2"].to_numpy(float) / G_EARTH_M_S2))
                + 1e-6 * ok["seed"].to_numpy(float)
            )
        )
    ]


def _accel_info(r: pd.Series, g: float, ks, ki, t: pd.DataFrame) -> dict:
    """What fig_accel reports: kappa (Eq. 2) and the rms residual from each acceleration."""
    return {
        "run_id": str(r["run_id"]),
        "g_eff_m_s2": g,
        "kappa_sampled_N_m": ks.kappa_az_N_m,
        "kappa_sampled_se_N_m": ks.kappa_az_se_N_m,
        "kappa_interval_mean_N_m": ki.kappa_az_N_m,
        "kappa_interval_mean_se_N_m": ki.kappa_az_se_N_m,
        "rms_residual_sampled_m_s2": ks.rms_residual_a_m_s2,
        "rms_residual_interval_mean_m_s2": ki.rms_residual_a_m_s2,
        "output_interval_s": float(np.median(np.diff(t["t_s"]))),
    }


def _draw_accel(ax, t, tm, g: float, lam: float, ks, ki) -> None:
    """The sampled and the interval-mean a/g against depth, and Eq. 2 with the latter's kappa."""
    ax.plot(
        t["z_m"] * 100,
        t["a_m_s2"] / g,
        lw=0.4,
        color="C0",
        alpha=0.7,
        label=f"sampled force: kappa = {ks.kappa_az_N_m:.4g} +- {ks.kappa_az_se_N_m:.2g} N/m",
    )
    ax.plot(
        tm["z_m"] * 100,
        tm["a_m_s2"] / g,
        lw=0.4,
        color="C1",
        alpha=0.7,
        label=f"interval mean dv/dt: kappa = {ki.kappa_az_N_m:.4g} +- {ki.kappa_az_se_N_m:.2g} N/m",
    )
    zz = np.linspace(0, float(t["z_m"].max()), 200)
    ax.plot(
        zz * 100,
        1 - ki.c_az * (1 - np.exp(-zz / lam)),
        "k--",
        label="Eq. 2 with the interval-mean kappa",
    )


def fig_accel(df: pd.DataFrame, cdir: Path, path: Path) -> tuple[Path, dict] | None:
    """One run (the ok run at the g_eff closest to 1 g, lowest seed): the sampled acceleration
    against the interval mean dv/dt over depth, and kappa (Eq. 2) from each."""
    from orchestrator.analysis.fit import fit_kappa
    from orchestrator.analysis.kinematics import interval_mean_acceleration, load_trajectory

    ok = df[df["status"] == "ok"] if not df.empty else df
    if ok.empty:
        return None
    r = _accel_run(ok)
    f = Path(cdir) / "runs" / str(r["run_id"]) / "trajectory.csv"
    if not f.exists():
        return None
    t = load_trajectory(f)
    tm = interval_mean_acceleration(t)
    g, m, lam = float(r["g_eff_m_s2"]), float(r["intruder_mass_kg"]), float(r["lambda_m"])
    ks = fit_kappa(t, g, m, lam, accel="sampled")
    ki = fit_kappa(t, g, m, lam, accel="interval_mean")
    fig, ax = plt.subplots(figsize=(7, 4.3))
    _draw_accel(ax, t, tm, g, lam, ks, ki)
    ax.set(
        xlabel="z [cm]",
        ylabel="a / g$_{eff}$",
        title=f"Acceleration of run {r['run_id']} ({describe_g(g)})",
    )
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    save_figure(fig, path)
    return path, _accel_info(r, g, ks, ki, t)
