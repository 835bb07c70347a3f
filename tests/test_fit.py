"""kappa per run (Eq. 2 on a(z), Eq. 4 on v^2(z)) and the campaign fits (alpha, t_sink, z_sink)."""

from __future__ import annotations

import functools
import json
import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from orchestrator.analysis import fit as F
from orchestrator.analysis import kinematics as K
from orchestrator.analysis import solver as S
from orchestrator.analysis.synthetic import synthetic_trajectory
from orchestrator.core.errors import FitError, SpecError

ALPHA, LAM, MASS = 0.415, 0.15, 0.023
G0 = 9.80665
FIVE_G = [0.1 * G0, 0.38 * G0, G0, 2.5 * G0, 10 * G0]


@functools.lru_cache(maxsize=None)
def _traj(g: float, rate: float, seed: int) -> pd.DataFrame:
    return synthetic_trajectory(ALPHA, LAM, MASS, g, rate_hz=rate, noise_a_frac=0.1, seed=seed)


def traj(g: float, rate: float = 1e4, seed: int = 0) -> pd.DataFrame:
    return _traj(g, rate, seed).copy()


def test_kappa_at_10_khz():
    g = G0
    f = F.fit_kappa(traj(g), g, MASS, LAM)
    kappa = ALPHA * g
    assert abs(f.kappa_az_N_m / kappa - 1) < 0.01
    assert abs(f.kappa_az_N_m - kappa) < 4 * f.kappa_az_se_N_m
    assert f.kappa_az_se_N_m / kappa < 0.003
    assert f.kappa_energy_N_m == pytest.approx(kappa, rel=1e-8)  # v, z are exact here
    assert f.c_az == pytest.approx(f.kappa_az_N_m * LAM / (MASS * g))
    assert f.alpha_energy_N_s2_m2 == pytest.approx(ALPHA, rel=1e-8)
    assert f.rms_residual_a_m_s2 == pytest.approx(0.1 * g, rel=0.05)
    assert f.n_points > 2000 and f.rho_az < 0.1
    d = json.loads(json.dumps(f.to_dict(), allow_nan=False))
    assert d["kappa_az_N_m"] == f.kappa_az_N_m


def test_kappa_at_120_hz():
    g = G0
    kappa = ALPHA * g
    f = F.fit_kappa(traj(g, rate=120.0), g, MASS, LAM)
    assert f.n_points >= 30
    assert abs(f.kappa_az_N_m / kappa - 1) < 0.03
    # the a(z) fit at 120 Hz is noise limited: ~34 points with 10 % g noise give ~1.5 % SE
    assert f.kappa_az_se_N_m / kappa < 0.02
    assert f.kappa_energy_N_m == pytest.approx(kappa, rel=1e-6)


def test_kappa_standard_error_is_calibrated():
    # across seeds the scatter of kappa_az matches the reported standard error
    g, kappa = G0, ALPHA * G0
    fits = [F.fit_kappa(traj(g, rate=120.0, seed=s), g, MASS, LAM) for s in range(16)]
    err = np.array([f.kappa_az_N_m - kappa for f in fits])
    se = np.mean([f.kappa_az_se_N_m for f in fits])
    assert 0.6 < np.sqrt(np.mean(err**2)) / se < 1.6


def test_alpha_across_five_g_within_1_percent():
    fits = [F.fit_kappa(traj(g, seed=i), g, MASS, LAM) for i, g in enumerate(FIVE_G)]
    for name in ("kappa_az_N_m", "kappa_energy_N_m"):
        a = F.fit_alpha(FIVE_G, [getattr(f, name) for f in fits])
        assert abs(a.alpha_N_s2_m2 / ALPHA - 1) < 0.01
        assert a.n_used == 5 and a.n_dropped == 0
        assert a.r2 > 0.999
        assert abs(a.kappa0_N_m) < 4 * a.kappa0_se_N_m + 1e-9


def corrupt(df: pd.DataFrame, g: float) -> pd.DataFrame:
    """A release transient (a = 0.3 g while v < 0.05 v_max, like the magnet) and a jamming spike
    (a = -3 g over the last stretch before the arrest, v < 0.05 v_max), on a only."""
    v = df["v_m_s"].to_numpy()
    i_pk = int(np.argmax(v))
    idx = np.arange(v.size)
    slow = v < 0.05 * v[i_pk]
    a = df["a_m_s2"].to_numpy().copy()
    a[slow & (idx < i_pk)] = 0.3 * g
    a[slow & (idx > i_pk) & (v > 0)] = -3 * g
    return df.assign(a_m_s2=a)


@pytest.mark.parametrize("g", [0.01 * G0, G0, 10 * G0])
def test_penetration_window_cuts_release_and_arrest(g):
    df = corrupt(traj(g), g)
    kappa = ALPHA * g
    f = F.fit_kappa(df, g, MASS, LAM)
    assert abs(f.kappa_az_N_m / kappa - 1) < 0.01
    assert f.t_end_s < S.integrate_motion(ALPHA, LAM, MASS, g).t_sink_s
    # without the cut (fractions -> 0) the transients bias the fit
    raw = F.fit_kappa(df, g, MASS, LAM, on_frac=1e-9, off_frac=1e-9)
    assert abs(raw.kappa_az_N_m / kappa - 1) > 0.03


def test_fit_kappa_other_lambda():
    lam = 0.3
    df = synthetic_trajectory(0.2, lam, MASS, G0, rate_hz=1e4, seed=5)
    f = F.fit_kappa(df, G0, MASS, lam)
    assert abs(f.kappa_az_N_m / (0.2 * G0) - 1) < 0.01
    assert f.kappa_energy_N_m == pytest.approx(0.2 * G0, rel=1e-8)
    with pytest.raises(SpecError, match="lambda_m"):
        F.fit_kappa(df, G0, MASS, 0.0)


# ------------------------------------------------------------------ campaign


def test_alpha_exact_and_against_linregress():
    g = np.array(FIVE_G)
    a = F.fit_alpha(g, ALPHA * g)
    assert a.alpha_N_s2_m2 == pytest.approx(ALPHA, rel=1e-14)
    assert a.alpha_se_N_s2_m2 < 1e-12 and a.r2 == pytest.approx(1.0)
    rng = np.random.default_rng(0)
    k = ALPHA * g + rng.normal(0, 0.05, g.size)
    a = F.fit_alpha(g, k)
    lr = stats.linregress(g, k)  # its errors go through 1 - r^2: ~1e-10 relative roundoff
    assert a.alpha_icpt_N_s2_m2 == pytest.approx(lr.slope, rel=1e-12)
    assert a.alpha_icpt_se_N_s2_m2 == pytest.approx(lr.stderr, rel=1e-8)
    assert a.kappa0_N_m == pytest.approx(lr.intercept, rel=1e-10, abs=1e-12)
    assert a.kappa0_se_N_m == pytest.approx(lr.intercept_stderr, rel=1e-8)
    assert a.r2_icpt == pytest.approx(lr.rvalue**2, rel=1e-8)


def test_alpha_standard_error_monte_carlo():
    g = np.array(FIVE_G)
    rng = np.random.default_rng(1)
    sigma = 0.1
    fits = [F.fit_alpha(g, ALPHA * g + rng.normal(0, sigma, g.size)) for _ in range(400)]
    est = np.array([f.alpha_N_s2_m2 for f in fits])
    true_se = sigma / math.sqrt(np.dot(g, g))
    assert np.std(est) == pytest.approx(true_se, rel=0.1)
    assert np.mean([f.alpha_se_N_s2_m2 for f in fits]) == pytest.approx(true_se, rel=0.15)


def test_t_sink_power_law_from_the_ode():
    g = np.array(FIVE_G)
    t = [S.integrate_motion(ALPHA, LAM, MASS, gi).t_sink_s for gi in g]
    p = F.fit_t_sink_power_law(g, t)
    assert p.exponent == pytest.approx(-0.5, abs=1e-9)
    assert p.consistent_with_minus_half
    assert p.t_sink_at_earth_g_s == pytest.approx(
        S.t_sink_quadrature(ALPHA, LAM, MASS, G0), rel=1e-8
    )
    assert p.dof == 3


def test_t_sink_power_law_ci():
    g = np.array(FIVE_G)
    rng = np.random.default_rng(2)
    t = 0.3 * (g / G0) ** -0.5 * np.exp(rng.normal(0, 0.03, g.size))
    p = F.fit_t_sink_power_law(g, t)
    lr = stats.linregress(np.log(g), np.log(t))
    assert p.exponent == pytest.approx(lr.slope, rel=1e-12)
    assert p.exponent_se == pytest.approx(lr.stderr, rel=1e-10)
    half = stats.t.ppf(0.975, 3) * lr.stderr
    assert p.exponent_ci95_high - p.exponent == pytest.approx(half, rel=1e-10)
    assert p.exponent - p.exponent_ci95_low == pytest.approx(half, rel=1e-10)
    # coverage of the 95 % interval
    hits = 0
    for _ in range(400):
        t = 0.3 * (g / G0) ** -0.5 * np.exp(rng.normal(0, 0.03, g.size))
        hits += F.fit_t_sink_power_law(g, t).consistent_with_minus_half
    assert 0.92 < hits / 400 < 0.98


def test_z_sink_stats_flat_and_trend():
    g = np.array(FIVE_G * 2)
    rng = np.random.default_rng(3)
    z = 0.15 + rng.normal(0, 0.002, g.size)
    s = F.z_sink_stats(g, z)
    assert s.z_sink_mean_m == pytest.approx(z.mean())
    assert s.z_sink_std_m == pytest.approx(z.std(ddof=1))
    assert s.z_sink_rel_spread == pytest.approx(z.std(ddof=1) / z.mean())
    assert s.flat and abs(s.slope_m_per_decade) < 3 * s.slope_se_m_per_decade
    lr = stats.linregress(np.log10(g), z)
    assert s.slope_m_per_decade == pytest.approx(lr.slope, rel=1e-10)
    assert s.slope_se_m_per_decade == pytest.approx(lr.stderr, rel=1e-10)
    zt = z + 0.01 * np.log10(g / G0)  # 1 cm per decade of g
    st = F.z_sink_stats(g, zt)
    assert not st.flat
    assert st.slope_m_per_decade == pytest.approx(0.01, abs=3 * st.slope_se_m_per_decade)


def campaign_table() -> pd.DataFrame:
    rows = []
    for i, g in enumerate(FIVE_G):
        df = traj(g, seed=i)
        k = K.sink_kinematics(df, g)
        f = F.fit_kappa(df, g, MASS, LAM)
        rows.append(
            {
                "g_eff_m_s2": g,
                "kappa_N_m": f.kappa_az_N_m,
                "t_sink_s": k.t_sink_s,
                "z_sink_m": k.z_sink_m,
            }
        )
    return pd.DataFrame(rows)


def test_campaign_end_to_end():
    tab = campaign_table()
    c = F.fit_campaign(tab)
    assert not c.problems
    assert abs(c.alpha.alpha_N_s2_m2 / ALPHA - 1) < 0.01
    assert c.t_sink.exponent == pytest.approx(-0.5, abs=1e-6)
    assert c.z_sink.z_sink_rel_spread < 1e-6
    assert abs(c.z_sink.slope_m_per_decade) < 1e-6 * LAM
    assert c.z_sink.z_sink_mean_m == pytest.approx(
        S.solve_z_sink(ALPHA, LAM, MASS).z_sink_m, rel=1e-6
    )
    d = json.loads(json.dumps(c.to_dict(), allow_nan=False))
    assert d["alpha"]["n_used"] == 5 and isinstance(d["t_sink"]["consistent_with_minus_half"], bool)
    assert (
        d["t_sink"]["exponent_ci95_low"]
        < d["t_sink"]["exponent"]
        < d["t_sink"]["exponent_ci95_high"]
    )


def test_nan_rows_dropped_and_counted():
    tab = campaign_table()
    extra = pd.DataFrame(
        {
            "g_eff_m_s2": [G0, 3 * G0],
            "kappa_N_m": [np.nan, np.nan],
            "t_sink_s": [np.nan, 0.2],
            "z_sink_m": [np.nan, 0.15],
        }
    )
    tab = pd.concat([tab, extra], ignore_index=True)
    c = F.fit_campaign(tab)
    assert (c.alpha.n_used, c.alpha.n_dropped) == (5, 2)
    assert (c.t_sink.n_used, c.t_sink.n_dropped) == (6, 1)
    assert (c.z_sink.n_used, c.z_sink.n_dropped) == (6, 1)
    # arrays work as well as a table
    a = F.fit_campaign(
        g_eff_m_s2=tab["g_eff_m_s2"],
        kappa_N_m=tab["kappa_N_m"],
        t_sink_s=tab["t_sink_s"],
        z_sink_m=tab["z_sink_m"],
    )
    assert a.alpha.alpha_N_s2_m2 == c.alpha.alpha_N_s2_m2


def test_too_few_points_name_what_is_missing():
    g = FIVE_G[:4]
    with pytest.raises(FitError, match=r"kappa_N_m.*got 2 usable of 4 \(2 dropped"):
        F.fit_alpha(g, [1.0, np.nan, 3.0, np.nan])
    with pytest.raises(FitError, match="distinct g_eff"):
        F.fit_t_sink_power_law([G0] * 4, [0.3, 0.31, 0.29, 0.3])
    tab = pd.DataFrame(
        {
            "g_eff_m_s2": g,
            "kappa_N_m": [1.0, 2.0, 3.0, 4.0],
            "t_sink_s": [np.nan] * 4,
            "z_sink_m": [0.15] * 4,
        }
    )
    with pytest.raises(FitError, match="t_sink_s") as ei:
        F.fit_campaign(tab)
    assert ei.value.exit_code == 1
    part = F.fit_campaign(tab, strict=False)
    assert part.t_sink is None and part.alpha is not None and part.z_sink is not None
    assert len(part.problems) == 1 and "t_sink_s" in part.problems[0]
    part = F.fit_campaign(tab.drop(columns="z_sink_m"), strict=False)
    assert part.z_sink is None and any("no z_sink_m" in p for p in part.problems)


def test_invalid_campaign_values():
    with pytest.raises(SpecError, match="g_eff_m_s2"):
        F.fit_alpha([G0, -1.0, 2.0], [1.0, 2.0, 3.0])
    with pytest.raises(SpecError, match="t_sink_s"):
        F.fit_t_sink_power_law([1.0, 2.0, 3.0], [0.3, 0.0, 0.2])
    with pytest.raises(SpecError, match="kappa_N_m"):
        F.fit_alpha([1.0, 2.0, 3.0], [1.0, np.inf, 3.0])
    with pytest.raises(SpecError, match="lengths"):
        F.fit_alpha([1.0, 2.0, 3.0], [1.0, 2.0])
