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
    t_sink_quadrature,
)
from orchestrator.analysis.solver_drag import solve_z_sink_drag
from orchestrator.analysis.stats import block_bootstrap_lstsq

# the lambda-free fit (analysis/fit_lambda.py), importable from here as before
from orchestrator.analysis.fit_lambda import LAMBDA_GRID_HIGH as LAMBDA_GRID_HIGH
from orchestrator.analysis.fit_lambda import LAMBDA_GRID_LOW as LAMBDA_GRID_LOW
from orchestrator.analysis.fit_lambda import LAMBDA_GRID_N as LAMBDA_GRID_N
from orchestrator.analysis.fit_lambda import KappaLambdaFit as KappaLambdaFit
from orchestrator.analysis.fit_lambda import fit_kappa_lambda as fit_kappa_lambda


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
    az = _origin_lsq(x, g - a)
    X = -g * lam * phi(z / lam)
    energy = _origin_lsq(X, 0.5 * v * v - g * z)
    return _kappa_fit(az, energy, w, g, m, lam, accel)


def _kappa_fit(az, energy, w, g: float, m: float, lam: float, accel: str) -> KappaFit:
    """KappaFit of the a(z) and energy origin fits (each _origin_lsq's tuple) on window w."""
    k_az, se_az, rms_az, rho_az, l_az = az
    c_en, se_c, rms_en, rho_en, l_en = energy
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
    the fitted pair gives z_sink (solver_drag.solve_z_sink_drag) and t_sink
    (solver.integrate_motion, eta >= 0), beside Eq. 7 and Eq. 6 from the eta = 0 fit of the same
    window.
    """
    g, m, lam, w, z, v, a = _window(traj, g_eff_m_s2, mass_kg, lambda_m, on_frac, off_frac, accel)
    x = -(lam / m) * np.expm1(-z / lam)
    bf = block_bootstrap_lstsq(np.column_stack([x, v * v / m]), g - a)
    kappa, eta = (float(p) for p in bf.params)
    k2 = float(np.dot(x, g - a) / np.dot(x, x))
    preds = eq1_eq7_predictions(kappa / g, eta, k2 / g, lam, m, g) if predict else (None,) * 4
    return KappaEtaFit(
        kappa,
        float(bf.se[0]),
        eta,
        float(bf.se[1]),
        _correlation(bf.cov),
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
        *preds,
    )


def _correlation(cov: np.ndarray) -> float:
    """Correlation of the two estimates of a 2 x 2 covariance (0 if a variance is 0)."""
    if cov[0, 0] * cov[1, 1] > 0:
        return float(cov[0, 1] / math.sqrt(cov[0, 0] * cov[1, 1]))
    return 0.0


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


# the campaign fits (analysis/campaign_fit.py), importable from here as before
from orchestrator.analysis.campaign_fit import *  # noqa: E402,F401,F403

# noqa: E402,F401
