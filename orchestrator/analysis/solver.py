"""Predictions of the equation of motion: z_sink (Eq. 7), t_sink (Eq. 6), the ODE (Eq. 1).

Paper (Altshuler et al., "Extraterrestrial sink dynamics in granular matter"), positive DOWN:

    Eq. 1   m a = m g - eta v^2 - kappa lambda (1 - exp(-z/lambda)),   kappa = alpha g
    Eq. 2   the same with eta = 0
    Eq. 4   v^2/2 = g [z (1 - c) - c lambda (exp(-z/lambda) - 1)],     c = alpha lambda / m
    Eq. 6   t_sink = integral_0^z_sink dz / v(z)                        (see docs/physics.md: the
            printed integrand is [a/g]^(-1/2), a typo; the correct one is 1/v from Eq. 4)
    Eq. 7   (1 - c) z_sink = c lambda (exp(-z_sink/lambda) - 1)

Units: m [kg], g [m/s^2], z, lambda [m], v [m/s], eta [kg/m] (= N s^2/m^2), kappa [N/m],
alpha [N s^2/m^2 = kg/m], c [1], u = z/lambda [1]. The numerics are explained in docs/physics.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from orchestrator.core.errors import FitError, SpecError
from orchestrator.core.io import clean_json as _jsonable
from orchestrator.scene.gravity import G_EARTH_M_S2

_SERIES_MAX = 0.5  # |u| below which phi(u) is summed as a series (no cancellation)
_N_SERIES = 20  # terms: 0.5**22/22! ~ 2e-28, far below one ulp of phi(0.5)


def _check(name: str, value: float, *, allow_zero: bool = False) -> float:
    """Return value as float; SpecError unless finite and > 0 (>= 0 if allow_zero)."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise SpecError(
            f"{name} must be a number, got {value!r}",
            path=name,
            value=value,
            valid="a finite number",
        ) from None
    ok = math.isfinite(x) and (x >= 0.0 if allow_zero else x > 0.0)
    if not ok:
        valid = ">= 0 and finite" if allow_zero else "> 0 and finite"
        raise SpecError(
            f"{name} = {value!r} is out of range ({valid})", path=name, value=value, valid=valid
        )
    return x


def phi(u: Any) -> Any:
    """phi(u) = u - (1 - exp(-u)) = u + expm1(-u) [1], without cancellation at small |u|.

    It is the dimensionless friction work of Eq. 4: int_0^z (1 - exp(-s/lambda)) ds = lambda phi(u).
    """
    u = np.asarray(u, dtype=float)
    out = np.empty_like(u)
    small = np.abs(u) < _SERIES_MAX
    us = u[small]
    s = np.zeros_like(us)
    for k in range(_N_SERIES + 1, 1, -1):  # Horner: sum_{k>=2} (-u)^k / k!
        s = (s + 1.0) * (-us) / k
    out[small] = s * (-us)
    big = u[~small]
    out[~small] = big + np.expm1(-big)
    return out[()] if out.ndim == 0 else out


def c_parameter(alpha_N_s2_m2: float, lambda_m: float, mass_kg: float) -> float:
    """c = alpha lambda / m [1] (Eq. 3-7); equals kappa lambda / (m g) since kappa = alpha g."""
    a = _check("alpha_N_s2_m2", alpha_N_s2_m2, allow_zero=True)
    return a * _check("lambda_m", lambda_m) / _check("mass_kg", mass_kg)


def solve_u_sink(c: float) -> float:
    """Positive root u = z_sink/lambda [1] of Eq. 7, (1 - c) u = c (exp(-u) - 1); inf if c <= 1.

    Equivalent form: 1 - exp(-u) = b u with b = (c-1)/c; the root lies in (1/(c-1), c/(c-1))
    (from u = 1/b + W0(-(1/b) exp(-1/b)), W0 in (-1, 0)). Two well-conditioned formulations:
    c >= 2: phi(u)/u = 1/c, phi from a series at small u (root u ~ 2/c - the trivial root u = 0
    is excluded by the bracket); 1 < c < 2: u = 1/b - exp(s) with s - exp(s) = ln(1/b) - 1/b,
    which keeps every digit as c -> 1+ (u ~ c/(c-1) -> inf). c - 1 is exact there (Sterbenz).
    """
    c = float(c)
    if not math.isfinite(c) or c < 0.0:
        raise SpecError(f"c = {c!r} must be finite and >= 0", path="c", value=c, valid=">= 0")
    if c <= 1.0:
        return math.inf
    lo, hi = 1.0 / (c - 1.0), c / (c - 1.0)
    if c >= 2.0:
        eps = 1.0 / c

        def f(u: float) -> float:
            return float(phi(u)) / u - eps

        from scipy.optimize import brentq  # scipy on first use: `sinkdem run` starts faster

        return brentq(f, lo, hi, xtol=1e-300, rtol=4 * np.finfo(float).eps, maxiter=200)
    inv_b = hi
    L = math.log(inv_b) - inv_b  # < -1

    def g_s(s):
        return s - math.exp(s) - L  # increasing on s < 0, root in (L, min(L + 1, 0))

    from scipy.optimize import brentq

    s = brentq(g_s, L, min(L + 1.0, 0.0), xtol=1e-300, rtol=4 * np.finfo(float).eps)
    return inv_b - math.exp(s)


@dataclass(frozen=True)
class ZSinkResult:
    """Final depth from Eq. 7. status 'finite' or 'infinite_penetration' (then z_sink_m is None)."""

    c: float
    lambda_m: float
    u_sink: float | None
    z_sink_m: float | None
    status: str
    message: str

    @property
    def finite(self) -> bool:
        return self.status == "finite"

    def require_finite(self) -> float:
        """z_sink_m, or FitError (exit code 1) carrying the 'infinite penetration' message."""
        if not self.finite:
            raise FitError(self.message)
        return float(self.z_sink_m)  # type: ignore[arg-type]

    def to_dict(self) -> dict[str, Any]:
        return {k: _jsonable(v) for k, v in self.__dict__.items()}


def _infinite_message(c: float) -> str:
    return (
        f"infinite penetration: c = alpha*lambda/m = {c:.6g} <= 1, so the saturated bed "
        "resistance kappa*lambda never exceeds the weight m*g_eff and the intruder never stops"
    )


def solve_z_sink(alpha_N_s2_m2: float, lambda_m: float, mass_kg: float) -> ZSinkResult:
    """z_sink [m] from Eq. 7: (1 - c) z = c lambda (exp(-z/lambda) - 1), c = alpha lambda/m.

    alpha [N s^2/m^2], lambda [m], m [kg]. Independent of g. z = u lambda with u from
    solve_u_sink (lambda only scales the root, so lambda = 1e3 m costs no digits).
    """
    lam = _check("lambda_m", lambda_m)
    c = c_parameter(alpha_N_s2_m2, lam, mass_kg)
    u = solve_u_sink(c)
    if math.isinf(u):
        return ZSinkResult(c, lam, None, None, "infinite_penetration", _infinite_message(c))
    z = u * lam
    return ZSinkResult(c, lam, u, z, "finite", f"z_sink = {z:.6g} m (c = {c:.6g})")


def _e_over_lambda(u: float, d: float, c: float, u_s: float) -> float:
    """e(u) = v^2/(2 g lambda) [1] of Eq. 4, accurate at both ends of (0, u_s); d = u_s - u is
    passed in (computed without cancellation by the caller)."""
    if u <= 0.5 * u_s:  # near release: e = u - c phi(u)   (c >= 2 form)
        if c >= 2.0:
            return u - c * float(phi(u))
        return -c * math.expm1(-u) - (c - 1.0) * u
    # near the stop, Taylor about the root (e(u_s) = 0): e = |e'(u_s)| d - c e^{-u_s} phi(-d)
    slope = (c - 1.0) * u_s - 1.0 if c >= 2.0 else (c - 1.0) - c * math.exp(-u_s)
    if d < _SERIES_MAX:
        return slope * d - c * math.exp(-u_s) * float(phi(-d))
    return slope * d - c * (math.exp(-u) - math.exp(-u_s) * (1.0 + d))


def t_sink_quadrature(
    alpha_N_s2_m2: float, lambda_m: float, mass_kg: float, g_eff_m_s2: float
) -> float:
    """t_sink [s] by quadrature of Eq. 6 (eta = 0): t = int_0^z_sink dz / v(z), v from Eq. 4.

    = sqrt(lambda/(2 g)) int_0^u_s du / sqrt(e(u)). Both ends are 1/sqrt singularities; with
    u = u_s sin^2(theta) the integral is sqrt(2 lambda/g) int_0^{pi/2} sqrt(u (u_s-u)/e(u)) dtheta,
    a smooth integrand. alpha [N s^2/m^2], lambda [m], m [kg], g [m/s^2]; e(u) = v^2/(2 g lambda)
    [1]. Raises FitError for c <= 1 (the intruder never stops).
    """
    lam = _check("lambda_m", lambda_m)
    g = _check("g_eff_m_s2", g_eff_m_s2)
    c = c_parameter(alpha_N_s2_m2, lam, mass_kg)
    u_s = solve_u_sink(c)
    if math.isinf(u_s):
        raise FitError(_infinite_message(c))

    def integrand(theta: float) -> float:
        sn, cs = math.sin(theta), math.cos(theta)
        u, d = u_s * sn * sn, u_s * cs * cs
        if u == 0.0 or d == 0.0:
            return (
                math.sqrt(u_s) if u == 0.0 else math.sqrt(u_s / abs(1.0 - c + c * math.exp(-u_s)))
            )
        return math.sqrt(u * d / _e_over_lambda(u, d, c, u_s))

    # for c -> 1+ (u_s >> 1) the integrand turns over where u ~ 1 and u_s - u ~ 1, on scales
    # ~ u_s^-1/2 in theta: break the interval at every decade of u and of u_s - u
    ths = [
        math.asin(math.sqrt(10.0**k / u_s))
        for k in range(int(math.log10(u_s / 2)) + 1)
        if 10.0**k < 0.5 * u_s
    ]
    pts = sorted(ths + [0.5 * math.pi - th for th in ths]) or None
    from scipy.integrate import quad

    val, _err = quad(
        integrand,
        0.0,
        0.5 * math.pi,
        epsabs=0.0,
        epsrel=1e-12,
        limit=200 + 50 * len(ths),
        points=pts,
    )
    return math.sqrt(2.0 * lam / g) * val


@dataclass
class MotionResult:
    """Integration of Eq. 1 from rest. status: 'stopped' | 'infinite_penetration' | 'not_stopped'.

    Scalars in SI units; t_s, z_m, v_m_s sample the solution on [0, t_end] (not in to_dict unless
    asked). state_at(t) evaluates the dense solution, holding z = z_sink, v = 0 after the stop.
    """

    status: str
    message: str
    c: float
    beta: float  # eta lambda / m [1]
    g_eff_m_s2: float
    z_sink_m: float | None
    t_sink_s: float | None
    v_max_m_s: float | None
    terminal_speed_m_s: float | None  # only for c < 1 with eta > 0 (c == 1: 0, never reached)
    t_max_s: float
    t_s: np.ndarray = field(repr=False)
    z_m: np.ndarray = field(repr=False)
    v_m_s: np.ndarray = field(repr=False)
    _sol: Any = field(repr=False, default=None)

    def state_at(self, t_s: Any) -> tuple[np.ndarray, np.ndarray]:
        t = np.atleast_1d(np.asarray(t_s, dtype=float))
        t_end = self.t_sink_s if self.t_sink_s is not None else self.t_max_s
        if np.any(t < 0) or (self.t_sink_s is None and np.any(t > t_end)):
            raise ValueError("state_at: t outside the integrated interval")
        y = self._sol(np.minimum(t, t_end))
        z, v = y[0].copy(), y[1].copy()
        if self.t_sink_s is not None:
            after = t >= self.t_sink_s
            z[after], v[after] = self.z_sink_m, 0.0
        return z, v

    def to_dict(self, include_trajectory: bool = False) -> dict[str, Any]:
        d = {
            k: _jsonable(v)
            for k, v in self.__dict__.items()
            if not isinstance(v, np.ndarray) and not k.startswith("_")
        }
        if include_trajectory:
            d.update(t_s=self.t_s.tolist(), z_m=self.z_m.tolist(), v_m_s=self.v_m_s.tolist())
        return d


def integrate_motion(
    alpha_N_s2_m2: float,
    lambda_m: float,
    mass_kg: float,
    g_eff_m_s2: float,
    *,
    eta_kg_m: float = 0.0,
    t_max_s: float | None = None,
    n_out: int = 2001,
    rtol: float = 1e-11,
) -> MotionResult:
    """Integrate Eq. 1, m dv/dt = m g - eta v^2 - alpha g lambda (1 - exp(-z/lambda)), dz/dt = v,
    from z = 0, v = 0 until v returns to 0 from above (terminal event) or t_max_s.

    alpha [N s^2/m^2], lambda [m], m [kg], g [m/s^2], eta [kg/m]. DOP853, rtol 1e-11, absolute
    tolerances scaled by z_scale and sqrt(g z_scale). For c <= 1 the intruder never stops (with
    eta > 0 it tends to the terminal speed sqrt(m g (1-c)/eta)): the result says so
    ('infinite_penetration') after integrating to the bounded t_max_s. Default t_max_s:
    20 (1 + sqrt(beta)) times t_sink of Eq. 6 (c > 1) or sqrt(lambda/g) (c <= 1).
    """
    lam = _check("lambda_m", lambda_m)
    m = _check("mass_kg", mass_kg)
    g = _check("g_eff_m_s2", g_eff_m_s2)
    eta = _check("eta_kg_m", eta_kg_m, allow_zero=True)
    c = c_parameter(alpha_N_s2_m2, lam, m)
    beta = eta * lam / m
    u_s = solve_u_sink(c)
    finite = not math.isinf(u_s)
    z_scale = u_s * lam if finite else lam
    t_ref = t_sink_quadrature(alpha_N_s2_m2, lam, m, g) if finite else math.sqrt(lam / g)
    if t_max_s is None:
        t_max_s = 20.0 * (1.0 + math.sqrt(beta)) * t_ref
    t_max_s = _check("t_max_s", t_max_s)
    sol = _solve_eq1(c, g, lam, eta / m, z_scale, t_ref, t_max_s, rtol)
    if sol.status < 0:
        raise FitError(f"ODE integration of Eq. 1 failed: {sol.message}")
    stopped = sol.t_events[0].size > 0
    t_end = float(sol.t_events[0][0]) if stopped else float(sol.t[-1])
    t = np.linspace(0.0, t_end, n_out)
    y = sol.sol(t)
    v_max = float(sol.y_events[1][0][1]) if sol.t_events[1].size else float(np.max(y[1]))
    status, msg, z_s, t_s, terminal = _outcome(sol, finite, c, eta, m, g, t_max_s)
    if stopped:
        y[:, -1] = [z_s, 0.0]
    return MotionResult(
        status, msg, c, beta, g, z_s, t_s, v_max, terminal, t_max_s, t, y[0], y[1], sol.sol
    )


def _outcome(sol, finite: bool, c: float, eta: float, m: float, g: float, t_max_s: float):
    """(status, message, z_sink [m], t_sink [s], terminal speed [m/s]) of an Eq. 1 integration."""
    if sol.t_events[0].size > 0:
        z_s, t_s = float(sol.y_events[0][0][0]), float(sol.t_events[0][0])
        msg = f"stopped at z_sink = {z_s:.6g} m after t_sink = {t_s:.6g} s"
        return "stopped", msg, z_s, t_s, None
    if finite:
        msg = f"still moving at t_max_s = {t_max_s:.6g} s; integrate longer (t_max_s)"
        return "not_stopped", msg, None, None, None
    msg, terminal = _infinite_message(c), None
    if eta > 0:
        terminal = math.sqrt(m * g * (1.0 - c) / eta)
        msg += f"; with drag it tends to the terminal speed {terminal:.6g} m/s"
    return "infinite_penetration", msg, None, None, terminal


def _solve_eq1(
    c: float,
    g: float,
    lam: float,
    em: float,
    z_scale: float,
    t_ref: float,
    t_max_s: float,
    rtol: float,
):
    """solve_ivp of Eq. 1 in (z, v) from rest, with a terminal event at v = 0 (from above) and an
    event at the speed maximum (a = 0)."""
    cg = c * g

    def rhs(_t: float, y: np.ndarray) -> list[float]:
        # min(): a rejected trial step may wander to z << 0; keep expm1 finite there
        return [y[1], g + cg * math.expm1(min(-y[0] / lam, 50.0)) - em * y[1] * y[1]]

    def ev_stop(_t: float, y: np.ndarray) -> float:
        return y[1]

    ev_stop.terminal, ev_stop.direction = True, -1.0  # type: ignore[attr-defined]

    def ev_vmax(t: float, y: np.ndarray) -> float:
        return rhs(t, y)[1]

    ev_vmax.direction = -1.0  # type: ignore[attr-defined]

    atol = [1e-3 * rtol * z_scale, 1e-3 * rtol * math.sqrt(g * z_scale)]
    from scipy.integrate import solve_ivp

    return solve_ivp(
        rhs,
        (0.0, t_max_s),
        [0.0, 0.0],
        method="DOP853",
        rtol=rtol,
        atol=atol,
        events=[ev_stop, ev_vmax],
        dense_output=True,
        first_step=1e-4 * min(t_ref, math.sqrt(lam / g), t_max_s),
    )


@dataclass(frozen=True)
class Prediction:
    """What Eqs. 1, 4, 6, 7 predict for one intruder/bed (None where not applicable)."""

    status: str  # 'finite' | 'infinite_penetration'
    message: str
    c: float
    alpha_N_s2_m2: float
    lambda_m: float
    mass_kg: float
    eta_kg_m: float
    g_eff_m_s2: float | None
    z_sink_eq7_m: float | None
    t_sink_eq6_s: float | None  # needs g_eff
    v_max_eq4_m_s: float | None  # needs g_eff; eta = 0
    z_sink_ode_m: float | None  # Eq. 1 with eta (independent of g; needs eta > 0)
    t_sink_ode_s: float | None  # needs g_eff and eta > 0
    terminal_speed_m_s: float | None  # c < 1, eta > 0, g_eff given

    def to_dict(self) -> dict[str, Any]:
        return {k: _jsonable(v) for k, v in self.__dict__.items()}


def predict(
    alpha_N_s2_m2: float,
    lambda_m: float,
    mass_kg: float,
    *,
    eta_kg_m: float = 0.0,
    g_eff_m_s2: float | None = None,
) -> Prediction:
    """z_sink from Eq. 7; with g: t_sink (Eq. 6) and v_max (Eq. 4 at a = 0, u* = -ln(1 - 1/c));
    with eta > 0: z_sink and t_sink from the ODE of Eq. 1 (z_sink does not depend on g: v^2 is
    g times a function of z, docs/physics.md; g = G_EARTH_M_S2 is used when none is given).
    """
    eta = _check("eta_kg_m", eta_kg_m, allow_zero=True)
    g = None if g_eff_m_s2 is None else _check("g_eff_m_s2", g_eff_m_s2)
    zr = solve_z_sink(alpha_N_s2_m2, lambda_m, mass_kg)
    c, lam, m = zr.c, zr.lambda_m, float(mass_kg)
    t6 = vmax = z_ode = t_ode = term = None
    msg = zr.message
    if zr.finite and g is not None:
        t6 = t_sink_quadrature(alpha_N_s2_m2, lam, m, g)
        u_star = -math.log1p(-1.0 / c)
        vmax = math.sqrt(2.0 * g * lam * _e_over_lambda(u_star, zr.u_sink - u_star, c, zr.u_sink))
    if eta > 0 and (zr.finite or g is not None):
        mr = integrate_motion(alpha_N_s2_m2, lam, m, G_EARTH_M_S2 if g is None else g, eta_kg_m=eta)
        if mr.status == "stopped":
            z_ode, t_ode = mr.z_sink_m, (mr.t_sink_s if g is not None else None)
            msg += f"; with eta = {eta:.6g} kg/m: z_sink = {z_ode:.6g} m"
        elif mr.status == "not_stopped":
            raise FitError(mr.message)
        else:
            term = mr.terminal_speed_m_s
            msg = mr.message
    return Prediction(
        zr.status,
        msg,
        c,
        float(alpha_N_s2_m2),
        lam,
        m,
        eta,
        g,
        zr.z_sink_m,
        t6,
        vmax,
        z_ode,
        t_ode,
        term,
    )
