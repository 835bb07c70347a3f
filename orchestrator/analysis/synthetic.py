"""Synthetic trajectories of Eq. 1 with a known answer: the input of the fit and kinematics tests.

The clean motion is solver.integrate_motion sampled at an output rate, held at rest after the
stop; the noise is either white noise on the a column or, as in a DEM run, a noisy force on a
finer engine step that v and z integrate (velocity Verlet). Units as in solver: SI, positive DOWN.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from orchestrator.analysis.solver import MotionResult, integrate_motion
from orchestrator.core.errors import FitError


def _force_noise(
    rng: np.random.Generator, sigma: float, n: int, dt_s: float, corr_time_s: float
) -> list[float]:
    """n noise samples [m/s^2] of standard deviation sigma on a step dt_s [s]: an AR(1) with
    correlation exp(-dt_s / corr_time_s) between steps (white noise if corr_time_s = 0)."""
    white = rng.normal(0.0, sigma, n)
    if corr_time_s <= 0:
        return white.tolist()
    rho = math.exp(-dt_s / float(corr_time_s))
    from scipy.signal import lfilter

    return lfilter([math.sqrt(1.0 - rho * rho)], [1.0, -rho], white).tolist()


def _verlet_with_noise(
    res: MotionResult, lam: float, em: float, noise: list[float], n_out: int, k: int, dt_s: float
) -> pd.DataFrame:
    """Eq. 1 plus a noisy force, integrated by velocity Verlet on steps dt_s [s] up to the stop
    (v <= 0 past half of z_sink); every k-th step is one output sample (t, z, v, a)."""
    g, c_g = res.g_eff_m_s2, res.c * res.g_eff_m_s2
    zs, vs, acs = np.zeros(n_out), np.zeros(n_out), np.zeros(n_out)
    zf = vf = 0.0
    af = g + noise[0]
    z_half = 0.5 * res.z_sink_m
    stopped = False
    for j in range(n_out * k):  # velocity Verlet with the noisy force, as in the engine
        if j % k == 0:
            q = j // k
            zs[q], vs[q], acs[q] = zf, vf, (0.0 if stopped else af)
        if stopped:
            continue
        vh = vf + 0.5 * dt_s * af
        zf += dt_s * vh
        af = g + c_g * math.expm1(min(-zf / lam, 50.0)) - em * vh * vh + noise[j + 1]
        vf = vh + 0.5 * dt_s * af
        if vf <= 0.0 and zf > z_half:
            stopped, vf, af = True, 0.0, 0.0
    return pd.DataFrame({"z_m": zs, "v_m_s": vs, "a_m_s2": acs})


def synthetic_trajectory(
    alpha_N_s2_m2: float,
    lambda_m: float,
    mass_kg: float,
    g_eff_m_s2: float,
    *,
    eta_kg_m: float = 0.0,
    rate_hz: float = 1e4,
    noise_a_frac: float = 0.1,
    seed: int = 0,
    t_after_s: float | None = None,
    noise_substeps: int = 0,
    noise_corr_time_s: float = 0.0,
) -> pd.DataFrame:
    """Trajectory table (t_s, z_m, v_m_s, a_m_s2) from Eq. 1 (Eq. 2 if eta = 0) with arrest.

    Sampled at rate_hz [Hz] from t = 0 to t_sink + t_after_s (default t_after_s = t_sink). After
    the stop the intruder stays (z = z_sink, v = 0, a = 0). Noise of standard deviation
    noise_a_frac * g [m/s^2] (seeded):
      noise_substeps = 0: white noise added to the a column only (v, z exact);
      noise_substeps = k > 0: a noisy force, as in a DEM run: the noise lives on an engine step of
        1/(k rate_hz) s (an AR(1) with correlation time noise_corr_time_s [s], white if 0); v and z
        carry its integrals (trapezoid, like velocity Verlet) up to the stop, and the a column
        samples it at one engine step per output interval (so it aliases, as the deck's a does).
    """
    res = integrate_motion(alpha_N_s2_m2, lambda_m, mass_kg, g_eff_m_s2, eta_kg_m=eta_kg_m)
    if res.status != "stopped":
        raise FitError(f"synthetic trajectory: {res.message}")
    t_end = res.t_sink_s + (res.t_sink_s if t_after_s is None else float(t_after_s))
    t = np.arange(0.0, t_end, 1.0 / float(rate_hz))
    z, v = res.state_at(t)
    g, lam, em = res.g_eff_m_s2, float(lambda_m), float(eta_kg_m) / float(mass_kg)
    a = g + res.c * g * np.expm1(-z / lam) - em * v * v
    a[t >= res.t_sink_s] = 0.0
    rng = np.random.default_rng(seed)
    sigma = noise_a_frac * g
    k = int(noise_substeps)
    if k <= 0:
        a = a + rng.normal(0.0, sigma, t.size)
        return pd.DataFrame({"t_s": t, "z_m": z, "v_m_s": v, "a_m_s2": a})
    dt_f = 1.0 / (float(rate_hz) * k)
    noise = _force_noise(rng, sigma, t.size * k + 1, dt_f, noise_corr_time_s)
    out = _verlet_with_noise(res, lam, em, noise, t.size, k, dt_f)
    out.insert(0, "t_s", t)
    return out
