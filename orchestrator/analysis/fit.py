"""Fits of the equation of motion: kappa per run (Eq. 2, Eq. 4) and across a campaign.

Per run (positive DOWN, SI units): Eq. 2, m a = m g - kappa lambda (1 - exp(-z/lambda)), is
linear in kappa [N/m]; so is its integral Eq. 4, v^2/2 = g z - c g lambda phi(z/lambda) with
c = kappa lambda / (m g) [1] and phi(u) = u + expm1(-u). Both are fitted on the penetration
phase (kinematics.penetration_window) by least squares through the origin (fit_kappa). Eq. 1,
m a = m g - eta v^2 - kappa lambda (1 - exp(-z/lambda)), is linear in kappa and eta [kg/m]
together (fit_kappa_eta); lambda [m] free makes Eq. 2 nonlinear (fit_kappa_lambda, profile least
squares over a lambda grid).

Across a campaign: kappa = alpha g (alpha [N s^2/m^2]); t_sink = A g^b (Eq. 6 predicts b = -1/2);
z_sink flat in g (Eq. 7 has no g). NaN rows (failed runs) are dropped and counted.
Per-run standard errors and intervals: residual circular block bootstrap (stats), because DEM
force noise is correlated over many output intervals. Campaign tests that can fail: alpha as the
mean of kappa/g (relative weights), the exponent s of kappa ~ g^s, and an equivalence test (TOST)
of z_sink against a bound per decade of g_eff (stats).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from orchestrator.core.errors import FitError
from orchestrator.analysis.kinematics import (
    OFF_FRAC,
    ON_FRAC,
    Trajectory,
    acceleration_table,
    jsonable,
    penetration_window,
    positive,
)
from orchestrator.analysis.solver import (
    integrate_motion,
    phi,
    solve_z_sink,
    solve_z_sink_drag,
    t_sink_quadrature,
)
from orchestrator.analysis.stats import block_bootstrap_lstsq, block_length, circular_block_indices


def _origin_lsq(x: np.ndarray, y: np.ndarray) -> tuple[float, float, float, float, int]:
    """y = p x by least squares: (p, block-bootstrap se(p), rms residual, rho, block length).

    rho is the lag-1 autocorrelation of the residuals, kept as a diagnostic only; the SE comes
    from stats.block_bootstrap_lstsq (circular blocks of residuals), not from an AR(1) model."""
    if not float(np.dot(x, x)) > 0:
        raise FitError("degenerate fit: the regressor is zero on every point")
    bf = block_bootstrap_lstsq(x, y)
    p = float(bf.params[0])
    r = y - p * x
    rss = float(np.dot(r, r))
    rho = float(np.dot(r[1:], r[:-1]) / rss) if rss > 0 else 0.0
    return p, float(bf.se[0]), math.sqrt(rss / x.size), rho, bf.block_len


@dataclass(frozen=True)
class KappaFit:
    """kappa [N/m] of one run from a(z) (Eq. 2) and from v^2(z) (Eq. 4), each with its SE."""

    kappa_az_N_m: float
    kappa_az_se_N_m: float  # block bootstrap (stats.block_bootstrap_lstsq)
    kappa_energy_N_m: float
    kappa_energy_se_N_m: float  # block bootstrap
    c_az: float  # kappa lambda / (m g) [1]
    c_energy: float
    alpha_az_N_s2_m2: float  # kappa / g_eff
    alpha_energy_N_s2_m2: float
    rms_residual_a_m_s2: float
    rms_residual_energy_m2_s2: float
    rho_az: float  # lag-1 autocorrelation of the residuals (diagnostic only)
    rho_energy: float
    n_points: int
    t_start_s: float
    t_end_s: float
    z_start_m: float
    z_end_m: float
    g_eff_m_s2: float
    mass_kg: float
    lambda_m: float
    block_len_az: int = 1  # bootstrap block length [samples]
    block_len_energy: int = 1
    accel: str = "sampled"  # which a: 'sampled' or 'interval_mean' (kinematics)

    def to_dict(self) -> dict[str, Any]:
        return {k: jsonable(v) for k, v in self.__dict__.items()}


def _window(
    traj: Trajectory,
    g_eff_m_s2: float,
    mass_kg: float,
    lambda_m: float,
    on_frac: float,
    off_frac: float,
    accel: str,
):
    df = acceleration_table(traj, accel)
    g = positive("g_eff_m_s2", g_eff_m_s2)
    m = positive("mass_kg", mass_kg)
    lam = positive("lambda_m", lambda_m)
    w = penetration_window(df, on_frac=on_frac, off_frac=off_frac)
    sl = slice(w.i_start, w.i_end)
    z, v, a = (df[c].to_numpy()[sl] for c in ("z_m", "v_m_s", "a_m_s2"))
    return g, m, lam, w, z, v, a


def fit_kappa(
    traj: Trajectory,
    g_eff_m_s2: float,
    mass_kg: float,
    lambda_m: float,
    *,
    on_frac: float = ON_FRAC,
    off_frac: float = OFF_FRAC,
    accel: str = "sampled",
) -> KappaFit:
    """Fit kappa [N/m] of Eq. 2 with lambda [m] fixed (the caller passes the container radius).

    Penetration phase only (kinematics.penetration_window: v >= on_frac v_max up to v falling
    below off_frac v_max after the peak). Two estimates:
      a(z), Eq. 2:  g - a = kappa x,  x = -(lambda/m) expm1(-z/lambda)  [m/kg]; a [m/s^2]
      energy, Eq. 4: v^2/2 - g z = c X, X = -g lambda phi(z/lambda)      [m^2/s^2]; kappa = c m
      g/lambda
    The energy form uses v and z only, not the noisy a. accel: 'sampled' (the a_m_s2 column, the
    force at one engine step per output interval) or 'interval_mean' (dv/dt over each interval,
    the force averaged over it: kinematics.interval_mean_acceleration). SEs: block bootstrap.
    """
    g, m, lam, w, z, v, a = _window(traj, g_eff_m_s2, mass_kg, lambda_m, on_frac, off_frac, accel)
    x = -(lam / m) * np.expm1(-z / lam)
    k_az, se_az, rms_az, rho_az, l_az = _origin_lsq(x, g - a)
    X = -g * lam * phi(z / lam)
    c_en, se_c, rms_en, rho_en, l_en = _origin_lsq(X, 0.5 * v * v - g * z)
    to_kappa = m * g / lam
    return KappaFit(
        k_az,
        se_az,
        c_en * to_kappa,
        se_c * to_kappa,
        k_az / to_kappa,
        c_en,
        k_az / g,
        c_en * to_kappa / g,
        rms_az,
        rms_en,
        rho_az,
        rho_en,
        w.n_points,
        w.t_start_s,
        w.t_end_s,
        w.z_start_m,
        w.z_end_m,
        g,
        m,
        lam,
        l_az,
        l_en,
        accel,
    )


@dataclass(frozen=True)
class KappaEtaFit:
    """Eq. 1 fitted on one run: kappa [N/m] and eta [kg/m] together, and what they predict."""

    kappa_N_m: float
    kappa_se_N_m: float  # block bootstrap
    eta_kg_m: float
    eta_se_kg_m: float
    corr_kappa_eta: float  # bootstrap correlation of the two estimates
    alpha_N_s2_m2: float  # kappa / g_eff
    c: float  # kappa lambda / (m g) [1]
    beta: float  # eta lambda / m [1]
    kappa_eq2_N_m: float  # the same window fitted with eta = 0 (Eq. 2)
    rms_residual_a_m_s2: float
    block_len: int
    n_points: int
    z_start_m: float
    z_end_m: float
    g_eff_m_s2: float
    mass_kg: float
    lambda_m: float
    accel: str
    z_sink_eq1_m: float | None  # Eq. 1 with (kappa, eta): independent of g
    t_sink_eq1_s: float | None  # at this g_eff (None if eta < 0)
    z_sink_eq7_m: float | None  # Eq. 7 with kappa_eq2
    t_sink_eq6_s: float | None

    def to_dict(self) -> dict[str, Any]:
        return {k: jsonable(v) for k, v in self.__dict__.items()}


def fit_kappa_eta(
    traj: Trajectory,
    g_eff_m_s2: float,
    mass_kg: float,
    lambda_m: float,
    *,
    on_frac: float = ON_FRAC,
    off_frac: float = OFF_FRAC,
    accel: str = "interval_mean",
    predict: bool = True,
) -> KappaEtaFit:
    """kappa [N/m] and eta [kg/m] of Eq. 1 from a(z, v) on the penetration phase (lambda fixed):

        g - a = kappa x + eta y,   x = -(lambda/m) expm1(-z/lambda) [m/kg],  y = v^2/m [m^2/(s^2
        kg)]

    linear in both, solved by least squares with block-bootstrap errors. With predict, Eq. 1 with
    the fitted pair gives z_sink (solver.solve_z_sink_drag) and t_sink (solver.integrate_motion,
    eta >= 0), beside Eq. 7 and Eq. 6 from the eta = 0 fit of the same window.
    """
    g, m, lam, w, z, v, a = _window(traj, g_eff_m_s2, mass_kg, lambda_m, on_frac, off_frac, accel)
    x = -(lam / m) * np.expm1(-z / lam)
    y = v * v / m
    bf = block_bootstrap_lstsq(np.column_stack([x, y]), g - a)
    kappa, eta = (float(p) for p in bf.params)
    corr = (
        float(bf.cov[0, 1] / math.sqrt(bf.cov[0, 0] * bf.cov[1, 1]))
        if bf.cov[0, 0] * bf.cov[1, 1] > 0
        else 0.0
    )
    k2 = float(np.dot(x, g - a) / np.dot(x, x))
    z1 = t1 = z7 = t6 = None
    if predict:
        z1, t1, z7, t6 = eq1_eq7_predictions(kappa / g, eta, k2 / g, lam, m, g)
    return KappaEtaFit(
        kappa,
        float(bf.se[0]),
        eta,
        float(bf.se[1]),
        corr,
        kappa / g,
        kappa * lam / (m * g),
        eta * lam / m,
        k2,
        bf.rms_residual,
        bf.block_len,
        w.n_points,
        w.z_start_m,
        w.z_end_m,
        g,
        m,
        lam,
        accel,
        z1,
        t1,
        z7,
        t6,
    )


def eq1_eq7_predictions(
    alpha_eq1: float,
    eta_kg_m: float,
    alpha_eq2: float,
    lambda_m: float,
    mass_kg: float,
    g_eff_m_s2: float | None,
) -> tuple[float | None, float | None, float | None, float | None]:
    """(z_sink Eq. 1, t_sink Eq. 1, z_sink Eq. 7, t_sink Eq. 6) [m, s]; None where the model
    does not stop (c <= 1), where t needs g and none is given, or t_sink Eq. 1 for eta < 0."""
    z1 = solve_z_sink_drag(alpha_eq1, lambda_m, mass_kg, eta_kg_m) if alpha_eq1 > 0 else math.inf
    z1 = None if not math.isfinite(z1) else z1
    t1 = None
    if z1 is not None and eta_kg_m >= 0 and g_eff_m_s2 is not None:
        mr = integrate_motion(alpha_eq1, lambda_m, mass_kg, g_eff_m_s2, eta_kg_m=eta_kg_m)
        t1 = mr.t_sink_s if mr.status == "stopped" else None
    z7 = t6 = None
    if alpha_eq2 > 0:
        zr = solve_z_sink(alpha_eq2, lambda_m, mass_kg)
        if zr.finite:
            z7 = zr.z_sink_m
            if g_eff_m_s2 is not None:
                t6 = t_sink_quadrature(alpha_eq2, lambda_m, mass_kg, g_eff_m_s2)
    return z1, t1, z7, t6


@dataclass(frozen=True)
class KappaLambdaFit:
    """lambda [m] fitted with kappa (Eq. 2, or Eq. 1 with eta): profile least squares +
    bootstrap."""

    lambda_m: float
    lambda_ci95_low_m: float
    lambda_ci95_high_m: float  # inf: the data do not bound lambda from above
    kappa_N_m: float  # at the best lambda
    eta_kg_m: float | None  # with_drag only
    rms_residual_a_m_s2: float
    rss_ratio_at_reference: float | None  # RSS(lambda_ref) / RSS(best) [1]
    lambda_ref_m: float | None  # e.g. the container radius
    ref_in_ci95: bool | None
    block_len: int
    n_boot: int
    n_points: int
    z_end_m: float
    g_eff_m_s2: float
    mass_kg: float
    accel: str
    with_drag: bool
    at_ceiling: bool = False  # the best lambda is the grid's top (300 z_end): not a number

    def to_dict(self) -> dict[str, Any]:
        return {k: jsonable(v) for k, v in self.__dict__.items()}


LAMBDA_GRID_LOW, LAMBDA_GRID_HIGH, LAMBDA_GRID_N = 0.05, 300.0, 281  # x z_end, log spaced


def _profile_rss(
    Xg: np.ndarray, yv: np.ndarray | None, Y: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """RSS over the lambda grid for each row of Y (B x n): (rss B x G, kappa B x G, eta B x G)."""
    xx = np.einsum("ij,ij->j", Xg, Xg)
    xy = Y @ Xg  # B x G
    yy = np.einsum("ij,ij->i", Y, Y)[:, None]
    if yv is None:
        k = xy / xx
        return yy - xy * k, k, None
    xv, vv = Xg.T @ yv, float(yv @ yv)  # G, scalar
    vy = (Y @ yv)[:, None]  # B x 1
    det = xx * vv - xv * xv
    k = (vv * xy - xv * vy) / det
    e = (xx * vy - xv * xy) / det
    return yy - (k * xy + e * vy), k, e


def _argmin_refined(rss: np.ndarray, ll: np.ndarray) -> np.ndarray:
    """Per row, the log-lambda of the minimum (parabola through the grid minimum and neighbours)."""
    j = np.argmin(rss, axis=1)
    jc = np.clip(j, 1, ll.size - 2)
    r0, r1, r2 = (rss[np.arange(rss.shape[0]), jc + d] for d in (-1, 0, 1))
    den = r0 - 2 * r1 + r2
    h = ll[1] - ll[0]
    off = np.where(den > 0, 0.5 * (r0 - r2) / np.where(den > 0, den, 1.0), 0.0)
    out = ll[jc] + np.clip(off, -1, 1) * h
    return np.where((j == 0) | (j == ll.size - 1), ll[j], out)


def _eq2_basis(z: np.ndarray, yv: np.ndarray | None, lam: float, m: float) -> np.ndarray:
    """Regressors of Eq. 2 at one lambda: (lambda/m)(1 - exp(-z/lambda)) [, v^2/m with drag]."""
    x = -(lam / m) * np.expm1(-z / lam)
    return np.column_stack([x, yv]) if yv is not None else x[:, None]


def _lambda_interval(
    Xg: np.ndarray,
    yv: np.ndarray | None,
    fitted: np.ndarray,
    r: np.ndarray,
    lams: np.ndarray,
    n_boot: int,
    seed: int,
) -> tuple[float, float, int]:
    """2.5 and 97.5 % percentiles of the best lambda over a residual circular block bootstrap
    (an upper end at the grid's top is inf), and the block length."""
    l_blk = block_length(r)
    rng = np.random.default_rng(seed)
    idx = circular_block_indices(r.size, l_blk, n_boot, rng)
    rss_b, _, _ = _profile_rss(Xg, yv, fitted[None, :] + r[idx])
    lb = np.exp(_argmin_refined(rss_b, np.log(lams)))
    lo, hi = (float(q) for q in np.percentile(lb, [2.5, 97.5]))
    if hi >= lams[-1] * 0.999:
        hi = math.inf
    return lo, hi, l_blk


def _reference_rss_ratio(
    z: np.ndarray, yv: np.ndarray | None, yobs: np.ndarray, r: np.ndarray, lref: float, m: float
) -> float:
    """RSS of the fit with lambda held at lref over the RSS at the best lambda [1]."""
    Xr = _eq2_basis(z, yv, lref, m)
    pr, *_ = np.linalg.lstsq(Xr, yobs, rcond=None)
    rr = yobs - Xr @ pr
    return float(rr @ rr) / float(r @ r)


def fit_kappa_lambda(
    traj: Trajectory,
    g_eff_m_s2: float,
    mass_kg: float,
    *,
    lambda_ref_m: float | None = None,
    with_drag: bool = False,
    on_frac: float = ON_FRAC,
    off_frac: float = OFF_FRAC,
    accel: str = "interval_mean",
    n_boot: int = 400,
    seed: int = 20261215,
) -> KappaLambdaFit:
    """lambda [m] and kappa [N/m] of Eq. 2 (with_drag: Eq. 1, eta too) from a(z) on the
    penetration phase, lambda free:

        g - a = kappa (lambda/m) (1 - exp(-z/lambda)) [+ eta v^2/m]

    For each lambda on a log grid (0.05 to 300 z_end, 281 points) kappa (and eta) follow by linear
    least squares; lambda minimises the RSS (parabolic refinement). Interval: 2.5 and 97.5 %
    percentiles of lambda over a residual circular block bootstrap (stats); an upper end at the
    grid's top is inf (for z << lambda Eq. 2 tends to the linear kappa z), a best lambda there sets
    at_ceiling (not an estimate). lambda_ref_m is tested against that interval.
    """
    df = acceleration_table(traj, accel)
    g = positive("g_eff_m_s2", g_eff_m_s2)
    m = positive("mass_kg", mass_kg)
    w = penetration_window(df, on_frac=on_frac, off_frac=off_frac)
    sl = slice(w.i_start, w.i_end)
    z, v, a = (df[c].to_numpy()[sl] for c in ("z_m", "v_m_s", "a_m_s2"))
    yobs = g - a
    zmax = float(max(w.z_end_m, z.max()))
    lams = np.geomspace(LAMBDA_GRID_LOW * zmax, LAMBDA_GRID_HIGH * zmax, LAMBDA_GRID_N)
    Xg = -(lams[None, :] / m) * np.expm1(-z[:, None] / lams[None, :])
    yv = v * v / m if with_drag else None
    rss, _, _ = _profile_rss(Xg, yv, yobs[None, :])
    lbest = float(np.exp(_argmin_refined(rss, np.log(lams))[0]))
    Xb = _eq2_basis(z, yv, lbest, m)
    p, *_ = np.linalg.lstsq(Xb, yobs, rcond=None)
    fitted = Xb @ p
    r = yobs - fitted
    lo, hi, l_blk = _lambda_interval(Xg, yv, fitted, r, lams, n_boot, seed)
    ratio = ref_in = None
    if lambda_ref_m is not None:
        lref = positive("lambda_ref_m", lambda_ref_m)
        ratio = _reference_rss_ratio(z, yv, yobs, r, lref, m)
        ref_in = bool(lo <= lref <= hi)
    return KappaLambdaFit(
        lbest,
        lo,
        hi,
        float(p[0]),
        float(p[1]) if with_drag else None,
        math.sqrt(float(r @ r) / r.size),
        ratio,
        None if lambda_ref_m is None else float(lambda_ref_m),
        ref_in,
        l_blk,
        n_boot,
        w.n_points,
        w.z_end_m,
        g,
        m,
        accel,
        with_drag,
        bool(lbest >= lams[-1] * 0.999),
    )


# the campaign fits (analysis/campaign_fit.py), importable from here as before
from orchestrator.analysis.campaign_fit import *  # noqa: E402,F401,F403

# noqa: E402,F401
