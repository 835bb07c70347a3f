"""The figures of a campaign's report.md (matplotlib, Agg), one function per figure.

fig_dynamics.png is the paper's Fig. 2/3: a/g, v and z against t and a/g_eff against z, one
curve per g_eff. fig_scaling.png is its Fig. 4: z_sink against g_eff with the Eq. 7 line from
the fitted alpha, t_sink against g_eff on log axes with the fitted power law, kappa against
g_eff with kappa = alpha g_eff. Beyond the paper (issue 16): fig_eq1.png (z_sink of every run
against Eq. 7 and Eq. 1 with the run's own fit, eta and kappa/g per run), fig_mass.png (z_sink
against the intruder mass beside Eq. 7 and Eq. 1 with one alpha and one eta; only when the
campaign varies the mass), fig_lambda.png (lambda fitted free against the container radius),
fig_accel.png (sampled against interval-mean acceleration on one run, and what it does to kappa)
and fig_engines.png (depth and speed of two engines' runs side by side). fig_eq1, fig_mass,
fig_lambda and fig_accel (the per-run fits) are drawn by campaign/figures_fits.py.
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


def save_figure(fig, path: Path) -> Path:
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
    return save_figure(fig, path)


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
    return save_figure(fig, path)


def plain_log_ticks(axis) -> None:
    """Ticks at 1, 2, 5 x 10^k on a log axis, written plainly (no minor labels)."""
    axis.set_major_locator(matplotlib.ticker.LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
    axis.set_major_formatter(matplotlib.ticker.FormatStrFormatter("%g"))
    axis.set_minor_formatter(matplotlib.ticker.NullFormatter())


def _draw_z_sink(ax, g: np.ndarray, ok: pd.DataFrame, summary: dict) -> None:
    """Panel (A) of fig_scaling: z_sink per run, the Eq. 7 line and the campaign mean."""
    ax.semilogx(g, ok["z_sink_m"] * 100, "o", mfc="none", label="DEM runs")
    model = summary.get("model") or {}
    if model.get("z_sink_eq7_m"):
        ax.axhline(
            model["z_sink_eq7_m"] * 100,
            ls="--",
            color="k",
            label=f"Eq. 7 with fitted alpha: {model['z_sink_eq7_m'] * 100:.2f} cm",
        )
    zs = (summary.get("fit") or {}).get("z_sink") or {}
    if zs.get("z_sink_mean_m"):
        ax.axhline(
            zs["z_sink_mean_m"] * 100,
            color="C1",
            lw=0.8,
            label=f"mean {zs['z_sink_mean_m'] * 100:.2f} +- {zs['z_sink_std_m'] * 100:.2f} cm",
        )
    ax.set(xlabel="g$_{eff}$ [m/s$^2$]", ylabel="z$_{sink}$ [cm]", title="(A) final sink depth")
    ax.set_ylim(bottom=0)


def _draw_t_sink(ax, g: np.ndarray, gg: np.ndarray, ok: pd.DataFrame, fit: dict) -> None:
    """Panel (B) of fig_scaling: t_sink per run, the fitted power law and slope -1/2."""
    ax.loglog(g, ok["t_sink_s"], "o", mfc="none", label="DEM runs")
    ts = fit.get("t_sink") or {}
    if ts.get("exponent") is not None:
        ax.loglog(
            gg,
            ts["prefactor_s"] * gg ** ts["exponent"],
            "k--",
            label=f"fit: exponent {ts['exponent']:.3f} [{ts['exponent_ci95_low']:.3f}, "
            f"{ts['exponent_ci95_high']:.3f}]",
        )
        ax.loglog(
            gg,
            ts["t_sink_at_earth_g_s"] * (gg / G_EARTH_M_S2) ** -0.5,
            ":",
            color="gray",
            label="slope -1/2 through the 1 g fit value",
        )
    ax.set(xlabel="g$_{eff}$ [m/s$^2$]", ylabel="t$_{sink}$ [s]", title="(B) sink time")


def _draw_kappa(ax, g: np.ndarray, gg: np.ndarray, ok: pd.DataFrame, fit: dict) -> None:
    """Panel (C) of fig_scaling: kappa per run (Eq. 2, Eq. 4) and kappa = alpha g."""
    ax.plot(g, ok["kappa_N_m"].to_numpy(float), "o", mfc="none", label="kappa from a(z), Eq. 2")
    if "kappa_energy_N_m" in ok:
        ax.plot(g, ok["kappa_energy_N_m"], "x", color="C2", label="kappa from v$^2$(z), Eq. 4")
    al = fit.get("alpha") or {}
    if al.get("alpha_N_s2_m2") is not None:
        ax.plot(
            gg,
            al["alpha_N_s2_m2"] * gg,
            "k--",
            label=f"kappa = alpha g, alpha = {al['alpha_N_s2_m2']:.4g} +- "
            f"{al['alpha_se_N_s2_m2']:.2g}",
        )
    ax.set(xlabel="g$_{eff}$ [m/s$^2$]", ylabel="kappa [N/m]", title="(C) friction parameter")
    ax.set_xscale("log")
    ax.set_yscale("log")


def fig_scaling(df: pd.DataFrame, summary: dict, path: Path) -> Path | None:
    """The paper's Fig. 4: z_sink, t_sink and kappa of the ok runs against g_eff, with fits."""
    ok = df[df["status"] == "ok"]
    if ok.empty:
        return None
    g = ok["g_eff_m_s2"].to_numpy(float)
    gg = np.geomspace(g.min() / 1.5, g.max() * 1.5, 100)
    fit = summary.get("fit") or {}
    fig, ax = plt.subplots(1, 3, figsize=(14, 4.3))
    _draw_z_sink(ax[0], g, ok, summary)
    _draw_t_sink(ax[1], g, gg, ok, fit)
    _draw_kappa(ax[2], g, gg, ok, fit)
    for a in ax:
        a.grid(alpha=0.3, which="both")
        a.legend(fontsize=7)
        for axis, scale in ((a.xaxis, a.get_xscale()), (a.yaxis, a.get_yscale())):
            if scale == "log":
                plain_log_ticks(axis)
    return save_figure(fig, path)
