"""z_sink of Eq. 1 with drag in closed form (docs/physics.md), positive DOWN:

    m a = m g - eta v^2 - kappa lambda (1 - exp(-z/lambda)),  kappa = alpha g,

so w = v^2 solves a linear first-order equation in z; z_sink = u lambda with u the first root
of drag_energy. c = alpha lambda / m [1], beta = eta lambda / m [1] (any sign). Independent of
g, like Eq. 7 of the paper (solver.solve_z_sink), to which it reduces at eta = 0.
"""

from __future__ import annotations

import math

import numpy as np

from orchestrator.analysis.solver import _check, c_parameter
from orchestrator.core.errors import SpecError


def _h(x: float, u: float) -> float:
    """(1 - exp(-x u)) / x [1], = u at x = 0, without cancellation (expm1)."""
    return u if x == 0.0 else -math.expm1(-x * u) / x


def drag_energy(u: float, c: float, beta: float) -> float:
    """w / (2 g lambda) [1] of Eq. 1 from rest, w = v^2, K = 2 beta, any real beta:

        w/(2 g lambda) = (1 - c) (1 - e^{-K u})/K + c e^{-u} (1 - e^{-(K-1) u})/(K - 1)

    (the solution of w' + (2 eta/m) w = 2 g [1 - c + c e^{-z/lambda}], docs/physics.md; the
    K -> 0 and K -> 1 limits are continuous through _h)."""
    K = 2.0 * beta
    # c (e^{-u} - e^{-K u})/(K - 1) = c e^{-min(1, K) u} h(|K - 1|, u): no overflow for K < 1
    return (1.0 - c) * _h(K, u) + c * math.exp(-min(1.0, K) * u) * _h(abs(K - 1.0), u)


def solve_u_sink_drag(c: float, beta: float) -> float:
    """Smallest root u > 0 of drag_energy (the stop of Eq. 1); inf if the intruder never stops.

    beta = eta lambda / m may be negative (a fitted eta can be): the root is bracketed by a
    geometric scan from u = 1e-12 (where w > 0) and refined by brentq."""
    c, beta = float(c), float(beta)
    if not (math.isfinite(c) and c >= 0 and math.isfinite(beta)):
        raise SpecError(
            f"c = {c!r}, beta = {beta!r} must be finite (c >= 0)",
            path="c",
            value=c,
            valid="c >= 0, beta finite",
        )

    def f(u):
        return drag_energy(u, c, beta)

    u_prev, u = 1e-12, 1e-9
    while u < 1e9:
        try:
            fu = f(u)
        except OverflowError:  # exponentials beyond 1e308 at u > 700/|K|: no stop there
            return math.inf
        if fu <= 0:
            from scipy.optimize import brentq

            return brentq(f, u_prev, u, xtol=1e-300, rtol=4 * np.finfo(float).eps, maxiter=300)
        u_prev, u = u, u * 1.05
    return math.inf


def solve_z_sink_drag(
    alpha_N_s2_m2: float, lambda_m: float, mass_kg: float, eta_kg_m: float
) -> float:
    """z_sink [m] of Eq. 1 (with drag eta [kg/m], any sign) from the closed form: u lambda, with
    u the first root of drag_energy; c = alpha lambda/m, beta = eta lambda/m. inf if no stop.
    Independent of g, like Eq. 7 (to which it reduces at eta = 0)."""
    lam = _check("lambda_m", lambda_m)
    m = _check("mass_kg", mass_kg)
    c = c_parameter(alpha_N_s2_m2, lam, m)
    try:
        eta = float(eta_kg_m)
    except (TypeError, ValueError):
        eta = math.nan
    if not math.isfinite(eta):
        raise SpecError(
            f"eta_kg_m = {eta_kg_m!r} must be finite",
            path="eta_kg_m",
            value=eta_kg_m,
            valid="finite",
        )
    return solve_u_sink_drag(c, eta * lam / m) * lam
