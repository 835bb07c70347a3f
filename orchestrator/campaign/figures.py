"""The figures of a campaign's report.md (matplotlib, Agg), one function per figure.

fig_dynamics.png is the paper's Fig. 2/3: a/g, v and z against t and a/g_eff against z, one
curve per g_eff. fig_scaling.png is its Fig. 4: z_sink against g_eff with the Eq. 7 line from
the fitted alpha, t_sink against g_eff on log axes with the fitted power law, kappa against
g_eff with kappa = alpha g_eff. Beyond the paper (issue 16): fig_eq1.png (z_sink of every run
against Eq. 7 and Eq. 1 with the run's own fit, eta and kappa/g per run), fig_mass.png (z_sink
against the intruder mass beside Eq. 7 and Eq. 1 with one alpha and one eta; only when the
campaign varies the mass), fig_lambda.png (lambda fitted free against the container radius),
fig_accel.png (sampled against interval-mean acceleration on one run, and what it does to kappa)
and fig_engines.png (depth and speed of two engines' runs side by side).
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib
import matplotlib.ticker

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from orchestrator.run.result import FINISHED  # noqa: E402
from orchestrator.scene.gravity import G_EARTH_M_S2, describe_g  # noqa: E402


def _save(fig, path: Path) -> Path:
    """Lay out, write (120 dpi) and close a report figure; returns its path."""
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _smooth(a: np.ndarray, w: int) -> np.ndarray:
    if w <= 1 or a.size < w:
        return a
    cs = np.concatenate(([0.0], np.cumsum(a)))
    out = (cs[w:] - cs[:-w]) / w
    pad = (a.size - out.size) // 2
    return np.concatenate((np.full(pad, np.nan), out, np.full(a.size - out.size - pad, np.nan)))


def _curves(df: pd.DataFrame, cdir: Path) -> list[tuple[float, pd.DataFrame]]:
    """One trajectory per g_eff: the ok run with the lowest seed."""
    ok = df[df["status"] == "ok"].sort_values(["g_eff_m_s2", "seed"])
    out = []
    for g, grp in ok.groupby("g_eff_m_s2"):
        f = Path(cdir) / "runs" / grp.iloc[0]["run_id"] / "trajectory.csv"
        if f.exists():
            out.append((float(g), pd.read_csv(f)))
    return out


def fig_dynamics(df: pd.DataFrame, cdir: Path, path: Path) -> Path | None:
    curves = _curves(df, cdir)
    if not curves:
        return None
    fig, ax = plt.subplots(2, 2, figsize=(10, 7.5))
    gs = [g for g, _ in curves]
    norm = matplotlib.colors.LogNorm(
        vmin=min(gs), vmax=max(gs) * (1.0001 if min(gs) == max(gs) else 1)
    )
    cmap = matplotlib.colormaps["viridis"]
    for g, t in curves:
        c = cmap(norm(g))
        L = max(float(t["z_m"].max()), 1e-6)
        dt = float(np.median(np.diff(t["t_s"]))) if len(t) > 1 else 1.0
        w = max(1, int(round(0.02 * math.sqrt(L / g) / dt)))
        a_s = _smooth(t["a_m_s2"].to_numpy(), w)
        lab = f"{describe_g(g)} ({g:.3g} m/s$^2$)"
        ax[0, 0].plot(t["t_s"], a_s / G_EARTH_M_S2, color=c, lw=1, label=lab)
        ax[0, 1].plot(t["t_s"], t["v_m_s"], color=c, lw=1.2)
        ax[1, 0].plot(t["t_s"], t["z_m"] * 100, color=c, lw=1.2)
        ax[1, 1].plot(t["z_m"] * 100, a_s / g, color=c, lw=1)
    ax[0, 0].set(xlabel="t [s]", ylabel="a / g", title="(A) acceleration")
    ax[0, 1].set(xlabel="t [s]", ylabel="v [m/s]", title="(B) velocity")
    ax[1, 0].set(xlabel="t [s]", ylabel="z [cm]", title="(C) penetration below the free surface")
    ax[1, 1].set(xlabel="z [cm]", ylabel="a / g$_{eff}$", title="(D) normalised acceleration")
    for a in ax.flat:
        a.grid(alpha=0.3)
    ax[0, 0].legend(fontsize=7, loc="upper right")
    ax[1, 1].axhline(0, color="k", lw=0.5)
    fig.suptitle(
        "Sink dynamics, one run per g$_{eff}$ (a smoothed over 0.02 "
        "sqrt(z$_{max}$/g$_{eff}$); positive down)",
        fontsize=10,
    )
    return _save(fig, path)


def fig_engines(groups: list[tuple[str, pd.DataFrame, Path]], path: Path) -> Path | None:
    """Depth and speed against time, several campaigns side by side at each g_eff of the later ones.

    groups: (label, results table, campaign folder), the first the baseline. Columns: each g_eff
    that a later group has a finished run at (ok or reached_floor); rows: z(t) and v(t). Each
    group draws its finished run of lowest seed at that g_eff."""

    def runs_at(df, cdir, g):
        fin = df[df["status"].isin(FINISHED) & np.isclose(df["g_eff_m_s2"], g)]
        for _, r in fin.sort_values("seed").iterrows():
            f = Path(cdir) / "runs" / r["run_id"] / "trajectory.csv"
            if f.exists():
                return pd.read_csv(f)
        return None

    gs = sorted(
        {
            float(g)
            for _, df, _ in groups[1:]
            for g in df[df["status"].isin(FINISHED)]["g_eff_m_s2"]
        },
        reverse=True,
    )
    if not gs:
        return None
    fig, ax = plt.subplots(2, len(gs), figsize=(5.2 * len(gs), 7), squeeze=False)
    styles = ["-", "--", ":", "-."]
    for j, g in enumerate(gs):
        for k, (label, df, cdir) in enumerate(groups):
            t = runs_at(df, cdir, g)
            if t is None:
                continue
            kw = dict(color=f"C{k}", ls=styles[k % len(styles)], lw=1.4, label=label)
            ax[0, j].plot(t["t_s"], t["z_m"] * 100, **kw)
            ax[1, j].plot(t["t_s"], t["v_m_s"], **kw)
        ax[0, j].set(
            xlabel="t [s]", ylabel="z [cm]", title=f"{describe_g(g)} ({g:.3g} m/s$^2$): depth"
        )
        ax[1, j].set(xlabel="t [s]", ylabel="v [m/s]", title=f"{describe_g(g)}: speed")
        ax[0, j].invert_yaxis()
        for a in ax[:, j]:
            a.grid(alpha=0.3)
        ax[0, j].legend(fontsize=7, loc="upper right")
    fig.suptitle(
        "The same scene on each engine: the intruder's depth and speed (positive down)", fontsize=10
    )
    return _save(fig, path)


def fig_scaling(df: pd.DataFrame, summary: dict, path: Path) -> Path | None:
    ok = df[df["status"] == "ok"]
    if ok.empty:
        return None
    g = ok["g_eff_m_s2"].to_numpy(float)
    gg = np.geomspace(g.min() / 1.5, g.max() * 1.5, 100)
    fit = summary.get("fit") or {}
    fig, ax = plt.subplots(1, 3, figsize=(14, 4.3))
    ax[0].semilogx(g, ok["z_sink_m"] * 100, "o", mfc="none", label="DEM runs")
    model = summary.get("model") or {}
    if model.get("z_sink_eq7_m"):
        ax[0].axhline(
            model["z_sink_eq7_m"] * 100,
            ls="--",
            color="k",
            label=f"Eq. 7 with fitted alpha: {model['z_sink_eq7_m'] * 100:.2f} cm",
        )
    zs = fit.get("z_sink") or {}
    if zs.get("z_sink_mean_m"):
        ax[0].axhline(
            zs["z_sink_mean_m"] * 100,
            color="C1",
            lw=0.8,
            label=f"mean {zs['z_sink_mean_m'] * 100:.2f} +- {zs['z_sink_std_m'] * 100:.2f} cm",
        )
    ax[0].set(xlabel="g$_{eff}$ [m/s$^2$]", ylabel="z$_{sink}$ [cm]", title="(A) final sink depth")
    ax[0].set_ylim(bottom=0)
    ax[1].loglog(g, ok["t_sink_s"], "o", mfc="none", label="DEM runs")
    ts = fit.get("t_sink") or {}
    if ts.get("exponent") is not None:
        ax[1].loglog(
            gg,
            ts["prefactor_s"] * gg ** ts["exponent"],
            "k--",
            label=f"fit: exponent {ts['exponent']:.3f} [{ts['exponent_ci95_low']:.3f}, "
            f"{ts['exponent_ci95_high']:.3f}]",
        )
        ax[1].loglog(
            gg,
            ts["t_sink_at_earth_g_s"] * (gg / G_EARTH_M_S2) ** -0.5,
            ":",
            color="gray",
            label="slope -1/2 through the 1 g fit value",
        )
    ax[1].set(xlabel="g$_{eff}$ [m/s$^2$]", ylabel="t$_{sink}$ [s]", title="(B) sink time")
    k = ok["kappa_N_m"].to_numpy(float)
    ax[2].plot(g, k, "o", mfc="none", label="kappa from a(z), Eq. 2")
    if "kappa_energy_N_m" in ok:
        ax[2].plot(g, ok["kappa_energy_N_m"], "x", color="C2", label="kappa from v$^2$(z), Eq. 4")
    al = fit.get("alpha") or {}
    if al.get("alpha_N_s2_m2") is not None:
        ax[2].plot(
            gg,
            al["alpha_N_s2_m2"] * gg,
            "k--",
            label=f"kappa = alpha g, alpha = {al['alpha_N_s2_m2']:.4g} +- "
            f"{al['alpha_se_N_s2_m2']:.2g}",
        )
    ax[2].set(xlabel="g$_{eff}$ [m/s$^2$]", ylabel="kappa [N/m]", title="(C) friction parameter")
    ax[2].set_xscale("log")
    ax[2].set_yscale("log")
    for a in ax:
        a.grid(alpha=0.3, which="both")
        a.legend(fontsize=7)
        for axis, scale in ((a.xaxis, a.get_xscale()), (a.yaxis, a.get_yscale())):
            if scale == "log":  # ticks at 1, 2, 5 x 10^k, written plainly
                axis.set_major_locator(matplotlib.ticker.LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
                axis.set_major_formatter(matplotlib.ticker.FormatStrFormatter("%g"))
                axis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    return _save(fig, path)


def _ok_refit(df: pd.DataFrame) -> pd.DataFrame:
    if df.empty or "refit.kappa_eq1_N_m" not in df:
        return df.iloc[0:0]
    return df[(df["status"] == "ok") & df["refit.kappa_eq1_N_m"].notna()]


def fig_eq1(df: pd.DataFrame, summary: dict, path: Path) -> Path | None:
    """(A) z_sink of each run against Eq. 7 (own Eq. 2 kappa) and Eq. 1 (own kappa, eta);
    (B) eta per run against g_eff; (C) kappa/g (Eq. 2 and Eq. 1) per run against g_eff."""
    ok = _ok_refit(df)
    if ok.empty:
        return None
    fig, ax = plt.subplots(1, 3, figsize=(14, 4.3))
    zd = ok["z_sink_m"].to_numpy(float) * 100
    ax[0].plot(
        zd, ok["refit.z_sink_eq7_m"].to_numpy(float) * 100, "s", mfc="none", label="Eq. 7 (eta = 0)"
    )
    ax[0].plot(zd, ok["refit.z_sink_eq1_m"].to_numpy(float) * 100, "o", label="Eq. 1 (fitted eta)")
    lim = [0, max(np.nanmax(zd), np.nanmax(ok["refit.z_sink_eq7_m"].to_numpy(float) * 100)) * 1.1]
    ax[0].plot(lim, lim, "k-", lw=0.6, label="prediction = DEM")
    ax[0].set(
        xlim=lim,
        ylim=lim,
        xlabel="DEM z$_{sink}$ [cm]",
        ylabel="predicted z$_{sink}$ [cm]",
        title="(A) each run's own fit: Eq. 7 vs Eq. 1",
    )
    g = ok["g_eff_m_s2"].to_numpy(float)
    ax[1].errorbar(
        g, ok["refit.eta_kg_m"], yerr=1.96 * ok["refit.eta_se_kg_m"], fmt="o", ms=4, capsize=2
    )
    sk = summary.get("sinking") or {}
    if sk.get("eta_kg_m") is not None:
        ax[1].axhline(
            sk["eta_kg_m"],
            color="k",
            ls="--",
            label=f"mean eta = {sk['eta_kg_m']:.3g} +- {sk['eta_se_kg_m']:.2g} kg/m",
        )
    ax[1].axhline(0, color="gray", lw=0.5)
    ax[1].set(
        xscale="log",
        xlabel="g$_{eff}$ [m/s$^2$]",
        ylabel="eta [kg/m]",
        title="(B) drag coefficient (95 % bootstrap bars)",
    )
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
        a.xaxis.set_major_locator(matplotlib.ticker.LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
        a.xaxis.set_major_formatter(matplotlib.ticker.FormatStrFormatter("%g"))
        a.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    return _save(fig, path)


def fig_mass(df: pd.DataFrame, summary: dict, path: Path) -> Path | None:
    """z_sink against intruder mass (DEM, per g_eff) with Eq. 7 (campaign alpha, Eq. 2) and Eq. 1
    (campaign alpha and eta) curves; kappa/g against mass. Only for campaigns with >= 2 masses."""
    from orchestrator.analysis.fit import eq1_eq7_predictions

    ok = _ok_refit(df)
    sk = summary.get("sinking") or {}
    if ok.empty or ok["intruder_mass_kg"].nunique() < 2 or sk.get("alpha_eq1_N_s2_m2") is None:
        return None
    lam = float(ok["lambda_m"].iloc[0])
    m = ok["intruder_mass_kg"].to_numpy(float)
    mm = np.linspace(m.min() * 0.8, m.max() * 1.15, 40)
    z7, z1 = [], []
    for mi in mm:
        a, _, b, _ = eq1_eq7_predictions(
            sk["alpha_eq1_N_s2_m2"], sk["eta_kg_m"], sk["alpha_eq2_N_s2_m2"], lam, mi, None
        )
        z1.append(np.nan if a is None else a * 100)
        z7.append(np.nan if b is None else b * 100)
    fig, ax = plt.subplots(1, 2, figsize=(10.5, 4.3))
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
    return _save(fig, path)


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
    return _save(fig, path)


def fig_accel(df: pd.DataFrame, cdir: Path, path: Path) -> tuple[Path, dict] | None:
    """One run (the ok run at the g_eff closest to 1 g, lowest seed): the sampled acceleration
    against the interval mean dv/dt over depth, and kappa (Eq. 2) from each."""
    from orchestrator.analysis.fit import fit_kappa
    from orchestrator.analysis.kinematics import interval_mean_acceleration, load_trajectory

    ok = df[df["status"] == "ok"] if not df.empty else df
    if ok.empty:
        return None
    r = ok.iloc[
        int(
            np.argmin(
                np.abs(np.log(ok["g_eff_m_s2"].to_numpy(float) / G_EARTH_M_S2))
                + 1e-6 * ok["seed"].to_numpy(float)
            )
        )
    ]
    f = Path(cdir) / "runs" / str(r["run_id"]) / "trajectory.csv"
    if not f.exists():
        return None
    t = load_trajectory(f)
    tm = interval_mean_acceleration(t)
    g, m, lam = float(r["g_eff_m_s2"]), float(r["intruder_mass_kg"]), float(r["lambda_m"])
    ks = fit_kappa(t, g, m, lam, accel="sampled")
    ki = fit_kappa(t, g, m, lam, accel="interval_mean")
    fig, ax = plt.subplots(figsize=(7, 4.3))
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
    ax.set(
        xlabel="z [cm]",
        ylabel="a / g$_{eff}$",
        title=f"Acceleration of run {r['run_id']} ({describe_g(g)})",
    )
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    _save(fig, path)
    info = {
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
    return path, info
