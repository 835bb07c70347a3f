"""lambda [m] fitted with kappa: Eq. 2 (or Eq. 1 with eta) with lambda free, by profile least
squares over a log grid of lambda and a residual circular block bootstrap (stats) for its
interval. For z << lambda Eq. 2 tends to the linear kappa z, so the data may not bound lambda
from above.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from orchestrator.analysis.kinematics import (
    OFF_FRAC,
    ON_FRAC,
    Trajectory,
    acceleration_table,
    jsonable,
    penetration_window,
    positive,
)
from orchestrator.analysis.stats import block_length, circular_block_indices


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


class _Profile(NamedTuple):
    """The best lambda of a profile fit with its interval, coefficients and residuals."""

    lambda_m: float
    low_m: float
    high_m: float
    params: np.ndarray  # kappa [, eta] at the best lambda
    resid: np.ndarray  # observed - fitted g - a [m/s^2]
    block_len: int
    at_ceiling: bool


def _window_arrays(traj: Trajectory, g_eff_m_s2, mass_kg, accel, on_frac, off_frac):
    """(g, m, window, z, v, a) of the penetration phase, inputs checked."""
    df = acceleration_table(traj, accel)
    g = positive("g_eff_m_s2", g_eff_m_s2)
    m = positive("mass_kg", mass_kg)
    w = penetration_window(df, on_frac=on_frac, off_frac=off_frac)
    sl = slice(w.i_start, w.i_end)
    z, v, a = (df[c].to_numpy()[sl] for c in ("z_m", "v_m_s", "a_m_s2"))
    return g, m, w, z, v, a


def _profile_fit(
    z: np.ndarray,
    yv: np.ndarray | None,
    yobs: np.ndarray,
    m: float,
    zmax: float,
    n_boot: int,
    seed: int,
) -> _Profile:
    """Best lambda over the log grid (LAMBDA_GRID_* x zmax), its bootstrap interval and fit."""
    lams = np.geomspace(LAMBDA_GRID_LOW * zmax, LAMBDA_GRID_HIGH * zmax, LAMBDA_GRID_N)
    Xg = -(lams[None, :] / m) * np.expm1(-z[:, None] / lams[None, :])
    rss, _, _ = _profile_rss(Xg, yv, yobs[None, :])
    lbest = float(np.exp(_argmin_refined(rss, np.log(lams))[0]))
    Xb = _eq2_basis(z, yv, lbest, m)
    p, *_ = np.linalg.lstsq(Xb, yobs, rcond=None)
    fitted = Xb @ p
    r = yobs - fitted
    lo, hi, l_blk = _lambda_interval(Xg, yv, fitted, r, lams, n_boot, seed)
    return _Profile(lbest, lo, hi, p, r, l_blk, bool(lbest >= lams[-1] * 0.999))


def _reference_test(
    z: np.ndarray,
    yv: np.ndarray | None,
    yobs: np.ndarray,
    pr: _Profile,
    lambda_ref_m: float | None,
    m: float,
) -> tuple[float | None, bool | None]:
    """(RSS ratio at lambda_ref, lambda_ref inside the 95 % interval); None without a ref."""
    if lambda_ref_m is None:
        return None, None
    lref = positive("lambda_ref_m", lambda_ref_m)
    ratio = _reference_rss_ratio(z, yv, yobs, pr.resid, lref, m)
    return ratio, bool(pr.low_m <= lref <= pr.high_m)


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
    g, m, w, z, v, a = _window_arrays(traj, g_eff_m_s2, mass_kg, accel, on_frac, off_frac)
    yv = v * v / m if with_drag else None
    pr = _profile_fit(z, yv, g - a, m, float(max(w.z_end_m, z.max())), n_boot, seed)
    ratio, ref_in = _reference_test(z, yv, g - a, pr, lambda_ref_m, m)
    r = pr.resid
    return KappaLambdaFit(
        pr.lambda_m,
        pr.low_m,
        pr.high_m,
        float(pr.params[0]),
        float(pr.params[1]) if with_drag else None,
        math.sqrt(float(r @ r) / r.size),
        ratio,
        None if lambda_ref_m is None else float(lambda_ref_m),
        ref_in,
        pr.block_len,
        n_boot,
        w.n_points,
        w.z_end_m,
        g,
        m,
        accel,
        with_drag,
        pr.at_ceiling,
    )
