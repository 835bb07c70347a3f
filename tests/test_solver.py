"""Eq. 7 root, Eq. 6 quadrature, Eq. 1 ODE: checked against independent evaluations (mpmath)."""

from __future__ import annotations

import json
import math

import mpmath as mp
import numpy as np
import pytest

from orchestrator.analysis import solver as S
from orchestrator.analysis.synthetic import synthetic_trajectory
from orchestrator.core.errors import FitError, SpecError

ALPHA, LAM, MASS = 0.415, 0.15, 0.023  # the paper's numbers
G0 = 9.80665


def eq7_mpmath(c: float, dps: int = 60) -> mp.mpf:
    """Nontrivial root of the paper's Eq. 7 as printed, (1 - c) u = c (exp(-u) - 1), by
    bracketed root finding at high precision. The bracket (1/(c-1), c/(c-1)) excludes u = 0."""
    with mp.workdps(dps):
        cm = mp.mpf(c)

        def f(u):
            return (1 - cm) * u - cm * (mp.exp(-u) - 1)

        return mp.findroot(f, (1 / (cm - 1), cm / (cm - 1)), solver="anderson")


def eq7_lambertw(c: float, dps: int = 60) -> mp.mpf:
    """Closed form u = 1/b + W0(-(1/b) exp(-1/b)), b = (c-1)/c, principal branch."""
    with mp.workdps(dps):
        cm = mp.mpf(c)
        ib = cm / (cm - 1)
        return ib + mp.lambertw(-ib * mp.exp(-ib), 0).real


@pytest.mark.parametrize("c", [1.05, 1.5, 2.0, 2.7065, 10.0, 1e3])
def test_lambertw_closed_form_solves_eq7(c):
    # the closed form is derived, not assumed: it must agree with direct root finding
    with mp.workdps(60):
        assert abs(eq7_lambertw(c) - eq7_mpmath(c)) < mp.mpf(10) ** -45 * eq7_mpmath(c)
        u = eq7_lambertw(c)
        assert u > 0
        assert abs((1 - c) * u - c * (mp.exp(-u) - 1)) < mp.mpf(10) ** -45


def test_paper_numbers():
    r = S.solve_z_sink(ALPHA, LAM, MASS)
    assert r.finite and r.status == "finite"
    assert r.c == pytest.approx(ALPHA * LAM / MASS, rel=1e-15)
    # paper: "z_sink ~ 0.15 m". The exact root is 0.150909... m.
    assert abs(r.z_sink_m - 0.150) < 1e-3
    assert r.z_sink_m == pytest.approx(float(eq7_mpmath(r.c)) * LAM, rel=1e-14)
    assert round(r.z_sink_m, 4) == 0.1509


@pytest.mark.parametrize(
    "c", [1 + 1e-9, 1 + 1e-3, 1 + 2.0**-52, 1.5, 1.999, 2.0, 2.7065, 10.0, 1e3, 1e6, 1e12]
)
def test_hard_cases_against_lambertw(c):
    u = S.solve_u_sink(c)
    ref = eq7_lambertw(c)
    assert u > 0 and math.isfinite(u)
    assert abs(mp.mpf(u) - ref) / ref < 1e-14


def test_asymptotics():
    # c -> 1+: u -> c/(c-1); c -> inf: u = 2/c + 4/(3 c^2) + ... (never the trivial root 0)
    c = 1 + 1e-9
    assert S.solve_u_sink(c) == pytest.approx(c / (c - 1), rel=1e-15)
    c = 1e6
    assert S.solve_u_sink(c) == pytest.approx(2 / c + 4 / (3 * c * c), rel=1e-11)


def test_large_lambda_scales_only():
    lam = 1e3
    r = S.solve_z_sink(ALPHA, lam, MASS)
    ref = float(eq7_mpmath(ALPHA * lam / MASS)) * lam
    assert r.z_sink_m == pytest.approx(ref, rel=1e-13)
    # lambda -> inf: the Janssen term is linear, m g = alpha g z/2 at the stop: z -> 2 m/alpha
    assert r.z_sink_m == pytest.approx(
        2 * MASS / ALPHA + 4 * MASS**2 / (3 * ALPHA**2 * lam), rel=1e-8
    )


@pytest.mark.parametrize(
    "alpha, lam, mass",
    [
        (0.0, LAM, MASS),
        (0.5, 1.0, 1.0),
        (1.0, 1.0, 1.0),
        (1 - 1e-12, 1.0, 1.0),
        (0.5, 0.046, 0.023),
    ],
)
def test_no_finite_root_is_infinite_penetration(alpha, lam, mass):
    r = S.solve_z_sink(alpha, lam, mass)
    assert r.c <= 1
    assert not r.finite and r.status == "infinite_penetration"
    assert r.z_sink_m is None and r.u_sink is None
    assert "infinite penetration" in r.message
    with pytest.raises(FitError, match="infinite penetration") as ei:
        r.require_finite()
    assert ei.value.exit_code == 1
    d = json.loads(json.dumps(r.to_dict(), allow_nan=False))
    assert d["z_sink_m"] is None and d["status"] == "infinite_penetration"


@pytest.mark.parametrize("c", [1.0, 0.5, 0.0])
def test_solve_u_sink_c_le_1(c):
    assert S.solve_u_sink(c) == math.inf


@pytest.mark.parametrize(
    "kw, path",
    [
        ({"alpha_N_s2_m2": -0.1}, "alpha_N_s2_m2"),
        ({"lambda_m": 0.0}, "lambda_m"),
        ({"mass_kg": float("nan")}, "mass_kg"),
    ],
)
def test_invalid_input_names_the_field(kw, path):
    args = {"alpha_N_s2_m2": ALPHA, "lambda_m": LAM, "mass_kg": MASS, **kw}
    with pytest.raises(SpecError) as ei:
        S.solve_z_sink(**args)
    assert ei.value.path == path and ei.value.exit_code == 2


@pytest.mark.parametrize("u", [1e-12, 1e-6, 0.3, 0.4999, 0.5001, 3.0, 40.0, -0.3])
def test_phi_no_cancellation(u):
    with mp.workdps(40):
        ref = mp.mpf(u) + mp.expm1(-mp.mpf(u))
        assert abs(mp.mpf(float(S.phi(u))) - ref) / abs(ref) < 4e-16


# ------------------------------------------------------------------ Eq. 6 quadrature


def eq6_mpmath(c: float, g: float, lam: float = LAM) -> mp.mpf:
    """Eq. 6 (correct integrand 1/v, v from Eq. 4) by tanh-sinh quadrature, which copes with the
    1/sqrt end singularities; the integrand is evaluated at 90 digits so that nodes next to u_s
    keep their digits, the quadrature runs at 25 (split at the decades of u for c -> 1+)."""
    with mp.workdps(90):
        cm = mp.mpf(c)
        u_s = eq7_lambertw(c, 90)

    def inv_v(u):
        with mp.workdps(90):
            r = 1 / mp.sqrt(u * (1 - cm) - cm * mp.expm1(-u))
        return +r

    with mp.workdps(25):
        pts = [mp.mpf(0)] + [mp.mpf(10) ** k for k in range(12) if 10**k < u_s / 2] + [u_s / 2, u_s]
        return mp.sqrt(mp.mpf(lam) / (2 * g)) * mp.quad(inv_v, pts)


@pytest.mark.parametrize("c", [1 + 1e-9, 1.2, 2.7065, 50.0])
def test_quadrature_against_mpmath(c):
    alpha = c * MASS / LAM
    t = S.t_sink_quadrature(alpha, LAM, MASS, G0)
    assert t == pytest.approx(float(eq6_mpmath(c, G0)), rel=1e-13)


def test_quadrature_c_next_to_1():
    # u_s ~ 4.5e15: still finite; for c -> 1+ t_sink -> sqrt(2 lambda/g)/(c-1) (decelerating
    # at (c-1) g from sqrt(2 g lambda)), so it scales as 1/(c-1)
    c = 1 + 2.0**-52
    t = S.t_sink_quadrature(c * MASS / LAM, LAM, MASS, G0)
    t9 = S.t_sink_quadrature((1 + 1e-9) * MASS / LAM, LAM, MASS, G0)
    assert math.isfinite(t) and t / t9 == pytest.approx(1e-9 / 2.0**-52, rel=1e-3)


def test_quadrature_refuses_c_le_1():
    with pytest.raises(FitError, match="infinite penetration"):
        S.t_sink_quadrature(0.5 * MASS / LAM, LAM, MASS, G0)


# ------------------------------------------------------------------ Eq. 1 ODE


@pytest.mark.parametrize("c", [1 + 1e-6, 1.2, 2.7065, 50.0, 1e8])
def test_ode_eta0_reproduces_eq7_and_eq6(c):
    alpha = c * MASS / LAM
    r = S.integrate_motion(alpha, LAM, MASS, G0)
    assert r.status == "stopped"
    assert r.z_sink_m == pytest.approx(S.solve_z_sink(alpha, LAM, MASS).z_sink_m, rel=1e-9)
    assert r.t_sink_s == pytest.approx(S.t_sink_quadrature(alpha, LAM, MASS, G0), rel=1e-9)
    # v_max where a = 0 (Eq. 4 at u* = -ln(1 - 1/c))
    u_star = -math.log1p(-1 / c)
    e = u_star * (1 - c) - c * math.expm1(-u_star)
    assert r.v_max_m_s == pytest.approx(math.sqrt(2 * G0 * LAM * e), rel=1e-8)
    assert r.z_m[-1] == r.z_sink_m and r.v_m_s[-1] == 0.0
    assert np.all(np.diff(r.z_m) >= 0)


def drag_root_mpmath(c: float, beta: float) -> float:
    """z_sink/lambda with drag: v^2 = w solves w' + k w = 2 g (1 - c + c e^{-z/lam}), w(0) = 0,
    k = 2 eta/m, so w/(2 g lam) = (1-c)(1-e^{-K u})/K + c (e^{-u} - e^{-K u})/(K - 1), K = 2
    beta."""
    with mp.workdps(40):
        K = 2 * mp.mpf(beta)

        def w(u):
            return (1 - c) * (1 - mp.exp(-K * u)) / K + c * (mp.exp(-u) - mp.exp(-K * u)) / (K - 1)

        u_eq = -mp.log(1 - mp.mpf(1) / c)  # the intruder passes the force balance depth
        return float(mp.findroot(w, (u_eq, eq7_mpmath(c, 40)), solver="anderson"))


@pytest.mark.parametrize("eta", [0.005, 0.02, 0.2])
def test_ode_with_drag_against_closed_form(eta):
    r = S.integrate_motion(ALPHA, LAM, MASS, G0, eta_kg_m=eta)
    assert r.status == "stopped"
    assert r.z_sink_m / LAM == pytest.approx(drag_root_mpmath(r.c, eta * LAM / MASS), rel=1e-9)


def test_z_sink_falls_as_eta_grows():
    etas = [0.0, 1e-3, 5e-3, 0.01, 0.02, 0.05, 0.1, 0.5]
    z = [S.integrate_motion(ALPHA, LAM, MASS, G0, eta_kg_m=e).z_sink_m for e in etas]
    assert all(b < a for a, b in zip(z, z[1:]))
    # drag cannot stop the intruder before the depth where the static force balances m g
    assert z[-1] > -LAM * math.log1p(-MASS / (ALPHA * LAM))


@pytest.mark.parametrize("eta", [0.0, 0.02])
def test_t_sink_scales_as_g_to_minus_half(eta):
    g = G0 * np.array([0.01, 0.1, 0.38, 1.0, 2.5, 10.0])
    res = [S.integrate_motion(ALPHA, LAM, MASS, gi, eta_kg_m=eta) for gi in g]
    t = np.array([r.t_sink_s for r in res])
    b = np.polyfit(np.log(g), np.log(t), 1)[0]
    assert b == pytest.approx(-0.5, abs=1e-8)
    z = np.array([r.z_sink_m for r in res])
    assert np.ptp(z) < 1e-9 * z.mean()  # z_sink independent of g, with and without drag


def test_infinite_penetration_has_terminal_speed_and_bounded_time():
    c = 0.6
    alpha, eta = c * MASS / LAM, 0.02
    r = S.integrate_motion(alpha, LAM, MASS, G0, eta_kg_m=eta)
    assert r.status == "infinite_penetration" and r.z_sink_m is None and r.t_sink_s is None
    vt = math.sqrt(MASS * G0 * (1 - c) / eta)
    assert r.terminal_speed_m_s == pytest.approx(vt, rel=1e-12)
    assert r.v_m_s[-1] == pytest.approx(vt, rel=1e-3)  # integrated to t_max: close to terminal
    assert math.isfinite(r.t_max_s)
    r0 = S.integrate_motion(alpha, LAM, MASS, G0)  # no drag: no terminal speed
    assert r0.status == "infinite_penetration" and r0.terminal_speed_m_s is None
    assert "infinite penetration" in r0.message


def test_not_stopped_within_t_max():
    r = S.integrate_motion(ALPHA, LAM, MASS, G0, t_max_s=0.1)
    assert r.status == "not_stopped" and r.z_sink_m is None
    with pytest.raises(ValueError):
        r.state_at(0.2)


def test_predict_to_dict_is_json():
    p = S.predict(ALPHA, LAM, MASS, eta_kg_m=0.02, g_eff_m_s2=G0)
    d = json.loads(json.dumps(p.to_dict(), allow_nan=False))
    assert d["status"] == "finite"
    assert d["z_sink_eq7_m"] == pytest.approx(0.150909, rel=1e-5)
    assert d["z_sink_ode_m"] < d["z_sink_eq7_m"]
    assert d["t_sink_eq6_s"] == pytest.approx(S.t_sink_quadrature(ALPHA, LAM, MASS, G0))
    p2 = S.predict(ALPHA, LAM, MASS, eta_kg_m=0.02)  # no g: z_sink with drag still defined
    assert p2.z_sink_ode_m == pytest.approx(d["z_sink_ode_m"], rel=1e-9)
    assert p2.t_sink_ode_s is None and p2.t_sink_eq6_s is None
    inf = S.predict(0.5 * MASS / LAM, LAM, MASS, g_eff_m_s2=G0).to_dict()
    assert inf["status"] == "infinite_penetration" and inf["z_sink_eq7_m"] is None
    json.dumps(inf, allow_nan=False)
    md = S.integrate_motion(ALPHA, LAM, MASS, G0).to_dict(include_trajectory=True)
    assert len(json.loads(json.dumps(md, allow_nan=False))["z_m"]) == 2001


def test_synthetic_trajectory_arrest_and_noise():
    df = synthetic_trajectory(ALPHA, LAM, MASS, G0, rate_hz=1e4, noise_a_frac=0.1, seed=3)
    r = S.integrate_motion(ALPHA, LAM, MASS, G0)
    after = df["t_s"] >= r.t_sink_s
    assert after.sum() > 100
    assert np.all(df.loc[after, "v_m_s"] == 0) and np.all(df.loc[after, "z_m"] == r.z_sink_m)
    assert df.loc[after, "a_m_s2"].std() == pytest.approx(0.1 * G0, rel=0.05)
    assert abs(df.loc[after, "a_m_s2"].mean()) < 0.05 * G0
    # before the stop: a - Eq. 2 is pure noise
    before = ~after
    z = df.loc[before, "z_m"].to_numpy()
    model = G0 * (1 - r.c * -np.expm1(-z / LAM))
    resid = df.loc[before, "a_m_s2"].to_numpy() - model
    assert resid.std() == pytest.approx(0.1 * G0, rel=0.05)
