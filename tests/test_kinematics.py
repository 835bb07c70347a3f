"""Stop rule, penetration window and kinematics on synthetic Eq. 2 trajectories, 0.01 g to 10 g."""

from __future__ import annotations

import functools
import json
import math

import numpy as np
import pandas as pd
import pytest

from orchestrator.analysis import kinematics as K
from orchestrator.analysis import solver as S
from orchestrator.analysis.synthetic import synthetic_trajectory
from orchestrator.core.errors import FitError, SpecError

ALPHA, LAM, MASS = 0.415, 0.15, 0.023
G0 = 9.80665
GS = [0.01 * G0, G0, 10 * G0]


@functools.lru_cache(maxsize=None)
def truth(g: float) -> S.MotionResult:
    return S.integrate_motion(ALPHA, LAM, MASS, g)


@functools.lru_cache(maxsize=None)
def _traj(g: float, rate: float, seed: int) -> pd.DataFrame:
    return synthetic_trajectory(ALPHA, LAM, MASS, g, rate_hz=rate, seed=seed)


def traj(g: float, rate: float = 1e4, seed: int = 0) -> pd.DataFrame:
    return _traj(g, rate, seed).copy()


def dem_like(
    df: pd.DataFrame, g: float, *, rebound: float = 0.06, rattle: float = 0.01, seed: int = 1
) -> pd.DataFrame:
    """Add what a DEM arrest looks like, scaled with g: a damped rebound of amplitude
    rebound*sqrt(gL) (period and decay 0.05 sqrt(L/g)) and a bounded rattle of v of
    +-rattle*sqrt(gL) once at rest."""
    r = truth(g)
    L = r.z_sink_m
    V, T = math.sqrt(g * L), math.sqrt(L / g)
    s = (df["t_s"] - r.t_sink_s).to_numpy()
    after = s > 0
    osc = -rebound * V * np.exp(-s / (0.05 * T)) * np.sin(2 * np.pi * s / (0.05 * T))
    noise = np.random.default_rng(seed).uniform(-rattle * V, rattle * V, s.size)
    df.loc[after, "v_m_s"] = (osc + noise)[after]
    return df


@pytest.mark.parametrize("rattle", [0.0, 0.01])
@pytest.mark.parametrize("g", GS)
def test_stop_rule_across_gravity(g, rattle):
    df = dem_like(traj(g), g, rattle=rattle)
    r = truth(g)
    k = K.sink_kinematics(df, g)
    assert k.at_rest and K.came_to_rest(df, g)
    # the rattle blurs the arrival by ~ rattle sqrt(gL) / |a_stop| ~ 0.014 sqrt(L/g)
    tol = 1e-6 * r.t_sink_s if rattle == 0 else 0.02 * math.sqrt(r.z_sink_m / g)
    assert abs(k.t_sink_s - r.t_sink_s) < tol
    assert k.z_sink_m == pytest.approx(r.z_sink_m, rel=1e-6 if rattle == 0 else 1e-4)
    assert k.z_rest_m == pytest.approx(r.z_sink_m, rel=1e-3)
    assert k.v_threshold_m_s == pytest.approx(0.02 * math.sqrt(g * k.length_scale_m))
    assert k.t_hold_s == pytest.approx(0.25 * math.sqrt(k.length_scale_m / g))


@pytest.mark.parametrize("g", [0.38 * G0, G0, 10 * G0])
def test_stop_rule_at_120_hz(g):
    df = traj(g, rate=120.0)
    r = truth(g)
    k = K.sink_kinematics(df, g)
    assert k.at_rest
    assert abs(k.t_sink_s - r.t_sink_s) < 0.05 / 120.0  # a twentieth of a sample
    assert k.z_sink_m == pytest.approx(r.z_sink_m, rel=1e-4)


def insert_pause(df: pd.DataFrame, t_p: float, pause_s: float) -> tuple[pd.DataFrame, float]:
    """Stick-slip: the intruder stalls (v = 0) for pause_s at t_p, then goes on as before."""
    t = df["t_s"].to_numpy()
    dt = t[1] - t[0]
    i = int(np.searchsorted(t, t_p))
    n = int(round(pause_s / dt))
    pause = pd.DataFrame(
        {"t_s": t[i] + dt * np.arange(n), "z_m": df["z_m"].iat[i], "v_m_s": 0.0, "a_m_s2": 0.0}
    )
    tail = df.iloc[i:].copy()
    tail["t_s"] += n * dt
    return pd.concat([df.iloc[:i], pause, tail], ignore_index=True), n * dt


@pytest.mark.parametrize("g", GS)
def test_stick_slip_pause_is_not_rest(g):
    r = truth(g)
    pause = 0.1 * math.sqrt(r.z_sink_m / g)  # shorter than the hold time
    df, shift = insert_pause(traj(g), 0.7 * r.t_sink_s, pause)
    k = K.sink_kinematics(df, g)
    assert k.at_rest
    assert k.t_sink_s == pytest.approx(r.t_sink_s + shift, rel=1e-6)


@pytest.mark.parametrize("g", GS)
def test_runs_that_end_moving(g):
    r = truth(g)
    df = traj(g)
    hold = 0.25 * math.sqrt(r.z_sink_m / g)
    moving = df[df["t_s"] < 0.8 * r.t_sink_s]
    assert not K.came_to_rest(moving, g)
    k = K.sink_kinematics(moving, g)
    assert not k.at_rest and k.t_sink_s is None and k.z_sink_m is None
    d = json.loads(json.dumps(k.to_dict(), allow_nan=False))
    assert d["t_sink_s"] is None and d["at_rest"] is False
    assert not K.came_to_rest(df[df["t_s"] < r.t_sink_s + 0.5 * hold], g)  # hold unverified
    assert K.came_to_rest(df[df["t_s"] < r.t_sink_s + 1.5 * hold], g)


def test_speed_and_acceleration_extremes():
    g = G0
    k = K.sink_kinematics(traj(g), g)
    c = ALPHA * LAM / MASS
    u_star = -math.log1p(-1 / c)
    v_max = math.sqrt(2 * g * LAM * (u_star * (1 - c) - c * math.expm1(-u_star)))
    assert k.v_max_m_s == pytest.approx(v_max, rel=1e-6)
    a_stop = g * (1 - c * -math.expm1(-truth(g).z_sink_m / LAM))  # model a just before arrest
    assert k.a_min_m_s2 == pytest.approx(a_stop, abs=0.05 * g)
    assert k.a_peak_m_s2 == pytest.approx(g, abs=0.05 * g)
    assert k.z_final_m == pytest.approx(truth(g).z_sink_m)


@pytest.mark.parametrize("g", GS)
def test_a_over_g_collapse(g):
    tab = K.a_over_g_vs_z(traj(g), g)
    assert list(tab.columns) == ["t_s", "z_m", "a_over_g", "in_window"]
    w = tab[tab["in_window"]]
    assert w["t_s"].max() < truth(g).t_sink_s
    c = ALPHA * LAM / MASS
    resid = w["a_over_g"] - (1 - c * -np.expm1(-w["z_m"] / LAM))
    assert abs(resid.mean()) < 0.01 and resid.std() == pytest.approx(0.1, rel=0.1)


def test_penetration_window_is_the_same_depth_range_at_every_g():
    wins = [K.penetration_window(traj(g)) for g in GS]
    for w in wins:
        assert w.z_start_m == pytest.approx(wins[1].z_start_m, abs=1e-4 * LAM)
        assert w.z_end_m == pytest.approx(wins[1].z_end_m, abs=1e-4 * LAM)
    for g, w in zip(GS, wins):
        assert w.t_end_s < truth(g).t_sink_s  # the arrest is cut off
        df = traj(g)
        v = df["v_m_s"].to_numpy()
        assert v[w.i_start] >= 0.1 * w.v_max_m_s > v[w.i_start - 1]
        assert v[w.i_end - 1] >= 0.1 * w.v_max_m_s > v[w.i_end]


def test_penetration_window_needs_samples_and_valid_fractions():
    df = traj(10 * G0, rate=120.0)
    coarse = df.iloc[::4].reset_index(drop=True)
    with pytest.raises(FitError, match="samples"):
        K.penetration_window(coarse)
    assert not K.a_over_g_vs_z(coarse, 10 * G0)["in_window"].any()
    with pytest.raises(SpecError):
        K.penetration_window(df, on_frac=1.5)


def test_length_scale_override():
    g = G0
    df = dem_like(traj(g), g, rattle=0.002)
    k = K.sink_kinematics(df, g, length_scale_m=0.02)  # e.g. the intruder radius
    assert k.length_scale_m == 0.02
    assert k.v_threshold_m_s == pytest.approx(0.02 * math.sqrt(g * 0.02))
    assert abs(k.t_sink_s - truth(g).t_sink_s) < 0.02 * math.sqrt(0.02 / g)


def test_load_from_csv_and_validation(tmp_path):
    df = traj(G0, rate=120.0)
    p = tmp_path / "trajectory.csv"
    df.assign(extra=1).to_csv(p, index=False)
    k = K.sink_kinematics(p, G0)
    assert k.t_sink_s == pytest.approx(K.sink_kinematics(df, G0).t_sink_s)
    with pytest.raises(SpecError, match="v_m_s") as ei:
        K.load_trajectory(df.drop(columns="v_m_s"))
    assert ei.value.path == "v_m_s" and ei.value.exit_code == 2
    bad = df.copy()
    bad.loc[5, "t_s"] = bad.loc[4, "t_s"]
    with pytest.raises(SpecError, match="increasing"):
        K.load_trajectory(bad)
    bad = df.copy()
    bad.loc[7, "a_m_s2"] = np.nan
    with pytest.raises(SpecError, match="row 7"):
        K.load_trajectory(bad)
    with pytest.raises(SpecError, match="rows"):
        K.load_trajectory(df.iloc[:2])
    with pytest.raises(SpecError, match="cannot read"):
        K.load_trajectory(tmp_path / "missing.csv")
    with pytest.raises(SpecError, match="g_eff_m_s2"):
        K.sink_kinematics(df, -1.0)


def test_no_motion_is_a_fit_error():
    t = np.linspace(0, 1, 50)
    still = pd.DataFrame({"t_s": t, "z_m": 0.0, "v_m_s": 0.0, "a_m_s2": 0.0})
    with pytest.raises(FitError, match="penetrates"):
        K.sink_kinematics(still, G0)
    creep = still.assign(z_m=1e-3 * t, v_m_s=1e-3)
    with pytest.raises(FitError, match="did not sink"):
        K.came_to_rest(creep, G0)


def test_creep_to_rest_without_zero_crossing():
    # v decays to rest from above without ever reaching 0: t_sink is the v_thr crossing
    g = G0
    df = traj(g)
    k0 = K.sink_kinematics(df, g)
    v = df["v_m_s"].to_numpy().copy()
    t = df["t_s"].to_numpy()
    i_pk = int(np.argmax(v))
    slow = np.flatnonzero((np.arange(v.size) > i_pk) & (v < 0.5 * k0.v_threshold_m_s))
    i1 = slow[0]
    v[i1:] = 0.5 * k0.v_threshold_m_s * np.exp(-(t[i1:] - t[i1]) / 0.01)
    df["v_m_s"] = v
    k = K.sink_kinematics(df, g)
    j = np.flatnonzero(v[:i1] > k0.v_threshold_m_s)[-1]
    expected = np.interp(k0.v_threshold_m_s, v[j : j + 2][::-1], t[j : j + 2][::-1])
    assert k.at_rest and k.t_sink_s == pytest.approx(expected, rel=1e-12)
    assert k.t_sink_s < k0.t_sink_s
