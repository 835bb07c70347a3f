"""The report.md sections on the sinking equation: the tests that can fail, Eq. 1 with kappa and
eta, lambda fitted free, and the acceleration sampled against its interval mean."""

from __future__ import annotations

import math


def _fmt(x, scale: float = 1.0, fmt: str = ".3g") -> str:
    return (
        "-"
        if x is None or (isinstance(x, float) and not math.isfinite(x))
        else f"{x * scale:{fmt}}"
    )


def sinking_lines(summary: dict, accel_info: dict | None = None) -> list[str]:
    """report.md lines: the tests that can fail and the Eq. 1 / mass / lambda analysis."""
    L = _tests_lines(summary)
    sk = summary.get("sinking") or {}
    if sk.get("alpha_eq1_N_s2_m2") is not None:
        L += _eq1_lines(sk) + _lambda_lines(sk)
    if accel_info:
        L += _accel_lines(accel_info)
    return L


def _tests_lines(summary: dict) -> list[str]:
    L: list[str] = []
    fit = summary.get("fit") or {}
    ar, kp, eq = (
        fit.get("alpha_relative"),
        fit.get("kappa_power_law"),
        fit.get("z_sink_equivalence"),
    )
    L += ["", "## Tests that can fail", ""]
    if ar:
        L.append(
            f"- alpha = mean of kappa/g (relative weights): {ar['alpha_N_s2_m2']:.4g} N s2/m2, 95 "
            f"% interval "
            f"[{ar['alpha_ci95_low_N_s2_m2']:.4g}, {ar['alpha_ci95_high_N_s2_m2']:.4g}]; relative "
            f"scatter of "
            f"kappa/g {ar['rel_scatter'] * 100:.1f} %."
        )
    if kp:
        L.append(
            f"- kappa ~ g^s: s = {kp['exponent']:.3f}, 95 % interval "
            f"[{kp['exponent_ci95_low']:.3f}, "
            f"{kp['exponent_ci95_high']:.3f}] ({'contains' if kp['consistent'] else 'excludes'} "
            f"the paper's 1)."
        )
    if eq:
        L.append(
            f"- z_sink independent of g_eff (TOST, bound +-{eq['bound_rel_per_decade'] * 100:.0f} "
            f"% per decade): "
            f"**{eq['verdict']}**; slope {eq['slope_rel_per_decade'] * 100:+.2f} % per decade, 90 "
            f"% interval "
            f"[{eq['ci90_low_rel_per_decade'] * 100:+.2f}, "
            f"{eq['ci90_high_rel_per_decade'] * 100:+.2f}] % over "
            f"{eq['decades']:.2f} decades."
        )
    if fit.get("groups"):
        L.append(f"- ({fit['groups']}.)")
    ts = summary.get("t_sink_split") or {}
    for name, what in (
        ("independent", "independent runs (fixed E: a test of Eq. 6)"),
        ("rescaled", "rescaled copies (same Pi: -1/2 built in, a consistency check only)"),
    ):
        p = ts.get(name)
        if p:
            L.append(
                f"- t_sink exponent, {what}: {p['exponent']:.3f} [{p['exponent_ci95_low']:.3f}, "
                f"{p['exponent_ci95_high']:.3f}], n = {p['n_used']}."
            )
        elif ts:
            L.append(f"- t_sink exponent, {what}: not fitted ({ts.get('n_' + name, 0)} runs).")
    return L


def _gap(v: float | None, ci) -> str:
    """A relative gap and its 95 % interval in percent ("-" when there is none)."""
    return "-" if v is None else f"{v * 100:+.1f} % [{ci[0] * 100:+.1f}, {ci[1] * 100:+.1f}]"


def _by_mass_row(r: dict) -> str:
    """One row of the z_sink table of _eq1_lines: DEM, Eq. 7 and Eq. 1 at one mass."""
    return (
        f"| {r['mass_kg'] * 1e3:.4g} | {r['lambda_m'] * 100:.3g} | {r['n']} | "
        f"{_fmt(r['z_sink_dem_mean_m'], 100, '.3f')} +- "
        f"{_fmt(r['z_sink_dem_se_m'], 100, '.2f')} | "
        f"{_fmt(r['z_sink_eq7_m'], 100, '.3f')} | {_gap(r['gap_eq7_rel'], r['gap_eq7_ci95'])} | "
        f"{_fmt(r['z_sink_eq1_m'], 100, '.3f')} | {_gap(r['gap_eq1_rel'], r['gap_eq1_ci95'])} | "
        f"{_fmt(r['z_sink_eq7_per_run_mean_m'], 100, '.3f')} | "
        f"{_fmt(r['z_sink_eq1_per_run_mean_m'], 100, '.3f')} |"
    )


def _eq1_lines(sk: dict) -> list[str]:
    L: list[str] = []
    L += [
        "",
        "## Eq. 1: kappa and eta fitted together",
        "",
        f"Per run, g - a = kappa x + eta v^2/m on the interval-mean acceleration (block-bootstrap "
        f"errors). "
        f"Campaign: alpha(Eq. 2) = {sk['alpha_eq2_N_s2_m2']:.4g} +- "
        f"{sk['alpha_eq2_se_N_s2_m2']:.2g}, "
        f"alpha(Eq. 1) = {sk['alpha_eq1_N_s2_m2']:.4g} +- {sk['alpha_eq1_se_N_s2_m2']:.2g} N "
        f"s2/m2, "
        f"eta = {sk['eta_kg_m']:.4g} +- {sk['eta_se_kg_m']:.2g} kg/m (run-to-run sd "
        f"{sk['eta_sd_kg_m']:.2g}).",
        "",
        "| mass [g] | lambda [cm] | runs | DEM z_sink [cm] | Eq. 7 [cm] | gap | Eq. 1 [cm] | gap "
        "| own-fit Eq. 7 | own-fit Eq. 1 |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    L += [_by_mass_row(r) for r in sk.get("by_mass", [])]
    L += [
        "",
        "Gaps are (model - DEM)/DEM with 95 % intervals from a bootstrap over runs. The own-fit "
        "columns "
        "average each run's prediction from its own kappa (and eta).",
        "",
        "| g_eff [m/s2] | mass [g] | runs | DEM t_sink [s] | Eq. 6 [s] | Eq. 1 [s] |",
        "|---|---|---|---|---|---|",
    ]
    for r in sk.get("t_sink_by_g", []):
        L.append(
            f"| {r['g_eff_m_s2']:.4g} | {r['mass_kg'] * 1e3:.4g} | {r['n']} | "
            f"{_fmt(r['t_sink_dem_mean_s'])} | "
            f"{_fmt(r['t_sink_eq6_s'])} | {_fmt(r['t_sink_eq1_s'])} |"
        )
    return L


def _lambda_lines(sk: dict) -> list[str]:
    L: list[str] = []
    lb = sk.get("lambda_by_container") or []
    if lb:
        L += [
            "",
            "## lambda fitted free (Eq. 2, with kappa)",
            "",
            "| container radius [cm] | runs | at the grid's ceiling (no number) "
            "| lambda free [cm] (the others) | lambda / radius "
            "| runs whose 95 % interval holds the radius |",
            "|---|---|---|---|---|---|",
        ]
        for r in lb:
            L.append(
                f"| {r['container_radius_m'] * 100:.3g} | {r['n']} | "
                f"{r.get('n_at_ceiling', 0)} | {_fmt(r['lambda_free_mean_m'], 100)} +- "
                f"{_fmt(r['lambda_free_se_m'], 100, '.2g')} | "
                f"{_fmt(r['lambda_free_over_radius'])} | "
                f"{r['runs_with_radius_in_ci95']}/{r['n']} |"
            )
    return L


def _accel_lines(accel_info: dict) -> list[str]:
    L: list[str] = []
    d = accel_info
    L += [
        "",
        "## Acceleration: sampled force against the interval mean",
        "",
        f"Run {d['run_id']} (g_eff {d['g_eff_m_s2']:.4g} m/s2, output every "
        f"{d['output_interval_s']:.3g} s): kappa "
        f"(Eq. 2) {d['kappa_sampled_N_m']:.5g} +- {d['kappa_sampled_se_N_m']:.2g} N/m from the "
        f"sampled force, "
        f"{d['kappa_interval_mean_N_m']:.5g} +- {d['kappa_interval_mean_se_N_m']:.2g} N/m from "
        f"dv/dt over each "
        f"interval (change "
        f"{(d['kappa_interval_mean_N_m'] / d['kappa_sampled_N_m'] - 1) * 100:+.3f} %); rms "
        f"residual "
        f"{d['rms_residual_sampled_m_s2']:.4g} against {d['rms_residual_interval_mean_m_s2']:.4g} "
        f"m/s2.",
    ]
    return L
