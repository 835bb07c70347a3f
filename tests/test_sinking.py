"""Issue 16: Eq. 1 (kappa and eta), lambda free, block-bootstrap errors, the de-aliased
acceleration, and the campaign statistics that can fail (relative alpha, kappa ~ g^s, TOST).

References are independent of the fitting code: synthetic trajectories integrated from Eq. 1 with
known kappa, eta, lambda and a noisy force (synthetic.synthetic_trajectory with noise_substeps, a
velocity-Verlet integration of the noisy force, like the engine), the closed-form drag solution,
and synthetic campaigns drawn from kappa = alpha g (1 + e).
"""

from __future__ import annotations

import functools
import json
import math

import numpy as np
import pandas as pd
import pytest

from helpers import sinkdem
from orchestrator.analysis import fit as F
from orchestrator.analysis import kinematics as K
from orchestrator.analysis import solver as S
from orchestrator.analysis import solver_drag as SD
from orchestrator.analysis.synthetic import synthetic_trajectory
from orchestrator.analysis import stats as St
from orchestrator.core.errors import FitError, SpecError

ALPHA, LAM, MASS, G0 = 0.415, 0.15, 0.023, 9.80665


@functools.lru_cache(maxsize=None)
def _noisy(
    eta: float,
    seed: int,
    tau: float = 0.0,
    lam: float = LAM,
    noise: float = 0.3,
    rate: float = 1e4,
    g: float = G0,
) -> pd.DataFrame:
    return synthetic_trajectory(
        ALPHA,
        lam,
        MASS,
        g,
        eta_kg_m=eta,
        rate_hz=rate,
        noise_a_frac=noise,
        seed=seed,
        noise_substeps=4,
        noise_corr_time_s=tau,
    )


def noisy(*a, **k) -> pd.DataFrame:
    return _noisy(*a, **k).copy()


# ------------------------------------------------------------------ Eq. 1 per run


def test_sinkdem_fit_recovers_kappa_and_eta_within_5_percent(tmp_path):
    # force noise of 3 % g correlated over one output interval: eta's relative SE from one run is
    # about half the noise fraction (v^2 and the Janssen term are nearly collinear), ~1.5 % here
    eta = 0.05
    f = tmp_path / "trajectory.csv"
    noisy(eta, 11, tau=1e-4, noise=0.03).to_csv(f, index=False)
    p = sinkdem("fit", f, "--g-eff", G0, "--mass", MASS, "--lambda", LAM, "--json", check=True)
    e = json.loads(p.stdout)["eq1"]
    kappa = ALPHA * G0
    assert abs(e["kappa_N_m"] / kappa - 1) < 0.05
    assert abs(e["eta_kg_m"] / eta - 1) < 0.05
    assert abs(e["kappa_N_m"] - kappa) < 3 * e["kappa_se_N_m"]
    assert abs(e["eta_kg_m"] - eta) < 3 * e["eta_se_kg_m"]
    # Eq. 1 with the fitted pair predicts the trajectory's own stop; Eq. 7 (eta = 0) overshoots
    z_true = SD.solve_z_sink_drag(ALPHA, LAM, MASS, eta)
    assert abs(e["z_sink_eq1_m"] / z_true - 1) < 0.01
    assert e["z_sink_eq7_m"] > 1.01 * z_true


def test_kappa_eta_interval_covers_the_truth_across_seeds():
    eta, kappa = 0.02, ALPHA * G0
    zk, ze = [], []
    for seed in range(12):
        f = F.fit_kappa_eta(noisy(eta, seed, tau=1e-3), G0, MASS, LAM, predict=False)
        zk.append((f.kappa_N_m - kappa) / f.kappa_se_N_m)
        ze.append((f.eta_kg_m - eta) / f.eta_se_kg_m)
    # standardised errors: mean ~ 0, rms ~ 1 if the bootstrap SE is calibrated
    for z in (np.array(zk), np.array(ze)):
        assert abs(z.mean()) < 1.0
        assert 0.5 < math.sqrt(np.mean(z**2)) < 1.6


def test_eq2_fit_of_a_drag_trajectory_is_biased_and_eq1_is_not():
    eta, kappa = 0.05, ALPHA * G0
    df = noisy(eta, 3)
    k2 = F.fit_kappa(df, G0, MASS, LAM, accel="interval_mean")
    k1 = F.fit_kappa_eta(df, G0, MASS, LAM, predict=False)
    assert abs(k1.kappa_N_m / kappa - 1) < 0.01
    assert k2.kappa_az_N_m / kappa - 1 > 0.03  # the drag is absorbed into kappa


def test_block_bootstrap_se_is_calibrated_for_correlated_force_noise():
    # force noise correlated over 10 output intervals (lag-1 rho ~ 0.9)
    kappa = ALPHA * G0
    fits = [F.fit_kappa(noisy(0.0, s, tau=1e-3), G0, MASS, LAM) for s in range(16)]
    err = np.array([f.kappa_az_N_m - kappa for f in fits])
    se = np.mean([f.kappa_az_se_N_m for f in fits])
    assert fits[0].rho_az > 0.8 and fits[0].block_len_az > 20
    assert 0.6 < np.sqrt(np.mean(err**2)) / se < 1.6
    # the ordinary (white-noise) least-squares SE would be several times too small
    df = noisy(0.0, 0, tau=1e-3)
    w = K.penetration_window(df)
    z, a = (df[c].to_numpy()[w.i_start : w.i_end] for c in ("z_m", "a_m_s2"))
    x = -(LAM / MASS) * np.expm1(-z / LAM)
    r = (G0 - a) - fits[0].kappa_az_N_m * x
    se_ols = math.sqrt(float(r @ r) / (x.size - 1) / float(x @ x))
    assert fits[0].kappa_az_se_N_m > 2.5 * se_ols


def test_block_bootstrap_matches_ols_for_white_noise():
    rng = np.random.default_rng(1)
    x = np.linspace(0.1, 2.0, 800)
    X = np.column_stack([x, x * x])
    y = X @ np.array([1.5, -0.3]) + rng.normal(0, 0.2, x.size)
    bf = St.block_bootstrap_lstsq(X, y, n_boot=2000)
    r = y - X @ bf.params
    cov_ols = np.linalg.inv(X.T @ X) * float(r @ r) / (x.size - 2)
    assert bf.block_len <= 4
    assert np.allclose(bf.se, np.sqrt(np.diag(cov_ols)), rtol=0.12)
    with pytest.raises(FitError):
        St.block_bootstrap_lstsq(np.column_stack([x, 2 * x]), y)


# ------------------------------------------------------------------ de-aliased acceleration


def _aliased(df: pd.DataFrame, amp: float, f_hz: float, phase: float) -> pd.DataFrame:
    """Add a force oscillation amp sin(2 pi f t + phase) [m/s^2] with its exact integrals in v,
    z."""
    t = df["t_s"].to_numpy()
    w = 2 * math.pi * f_hz
    out = df.copy()
    out["a_m_s2"] += amp * np.sin(w * t + phase)
    out["v_m_s"] += amp / w * (math.cos(phase) - np.cos(w * t + phase))
    out["z_m"] += amp / w * (math.cos(phase) * t - (np.sin(w * t + phase) - math.sin(phase)) / w)
    return out


def test_interval_mean_acceleration_removes_aliased_contact_noise():
    rate = 1e4
    base = synthetic_trajectory(ALPHA, LAM, MASS, G0, rate_hz=rate, noise_a_frac=0.0)
    kappa = ALPHA * G0
    # a contact oscillation at the output rate aliases to a constant in the samples (here
    # 0.5 g sin 0.7 = 0.32 g); the mean over each interval of a full period is 0
    df = _aliased(base, 0.5 * G0, rate, 0.7)
    ks = F.fit_kappa(df, G0, MASS, LAM, accel="sampled")
    ki = F.fit_kappa(df, G0, MASS, LAM, accel="interval_mean")
    assert abs(ks.kappa_az_N_m / kappa - 1) > 0.02
    assert abs(ki.kappa_az_N_m / kappa - 1) < 0.002
    tm = K.interval_mean_acceleration(base)
    assert len(tm) == len(base) - 1
    assert np.allclose(tm["t_s"], 0.5 * (base["t_s"].to_numpy()[1:] + base["t_s"].to_numpy()[:-1]))
    with pytest.raises(SpecError, match="accel"):
        F.fit_kappa(base, G0, MASS, LAM, accel="smoothed")


# ------------------------------------------------------------------ lambda free


@pytest.mark.parametrize("lam_true", [0.15, 0.08])
def test_lambda_free_recovers_lambda_and_tests_the_reference(lam_true):
    df = noisy(0.0, 5, lam=lam_true, noise=0.1)
    f = F.fit_kappa_lambda(df, G0, MASS, lambda_ref_m=lam_true, n_boot=200)
    assert f.lambda_ci95_low_m <= lam_true <= f.lambda_ci95_high_m
    assert abs(f.lambda_m / lam_true - 1) < 0.1
    assert f.ref_in_ci95 is True
    assert abs(f.kappa_N_m / (ALPHA * G0) - 1) < 0.03
    wrong = F.fit_kappa_lambda(df, G0, MASS, lambda_ref_m=3 * lam_true, n_boot=200)
    assert wrong.ref_in_ci95 is False and wrong.rss_ratio_at_reference > 1.0


# ------------------------------------------------------------------ Eq. 1 closed form


def test_z_sink_with_drag_closed_form_against_the_ode():
    for eta in (0.0, 0.005, 0.02, 0.1):
        z = SD.solve_z_sink_drag(ALPHA, LAM, MASS, eta)
        ode = S.integrate_motion(ALPHA, LAM, MASS, G0, eta_kg_m=eta).z_sink_m
        assert z == pytest.approx(ode, rel=1e-9)
    assert SD.solve_z_sink_drag(ALPHA, LAM, MASS, 0.0) == pytest.approx(
        S.solve_z_sink(ALPHA, LAM, MASS).z_sink_m, rel=1e-12
    )
    assert SD.solve_z_sink_drag(ALPHA, LAM, MASS, -0.01) > S.solve_z_sink(ALPHA, LAM, MASS).z_sink_m
    assert math.isinf(SD.solve_z_sink_drag(0.1, LAM, MASS, 0.0))  # c < 1: never stops
    with pytest.raises(SpecError, match="eta_kg_m"):
        SD.solve_z_sink_drag(ALPHA, LAM, MASS, math.nan)


# ------------------------------------------------------------------ campaign statistics


def _campaign(s_true: float = 1.0, rel: float = 0.1, seed: int = 0, n_g: int = 9, reps: int = 3):
    rng = np.random.default_rng(seed)
    g = np.repeat(np.geomspace(0.006, 25.0, n_g), reps)
    kappa = ALPHA * g**s_true * (1 + rel * rng.standard_normal(g.size))
    return g, kappa


def test_alpha_from_relative_weights_and_exponent_s():
    g, kappa = _campaign()
    a = St.fit_alpha_relative(g, kappa)
    assert abs(a.alpha_N_s2_m2 / ALPHA - 1) < 0.03
    assert a.alpha_ci95_low_N_s2_m2 <= ALPHA <= a.alpha_ci95_high_N_s2_m2
    assert a.rel_scatter == pytest.approx(0.1, rel=0.35)
    s = St.fit_power_law(g, kappa, expected=1.0)
    assert s.consistent and s.exponent_ci95_high - s.exponent_ci95_low < 0.05
    # an exponent of 1.1 is found and 1 excluded
    g2, k2 = _campaign(s_true=1.1, seed=1)
    s2 = St.fit_power_law(g2, k2, expected=1.0)
    assert not s2.consistent and abs(s2.exponent - 1.1) < 3 * s2.exponent_se


def test_relative_weights_see_what_the_unweighted_fit_misses():
    # kappa twice alpha g below 1 m/s2: the unweighted fit through the origin, decided by the
    # high-g runs (Eros weighs ~6e-8 of Jupiter), still finds alpha; relative weights and s do not
    g, kappa = _campaign(rel=0.05, seed=2)
    kappa = np.where(g < 1.0, 2.0 * kappa, kappa)
    ols = F.fit_alpha(g, kappa)
    assert abs(ols.alpha_N_s2_m2 / ALPHA - 1) < 0.03
    rel = St.fit_alpha_relative(g, kappa)
    assert rel.alpha_ci95_low_N_s2_m2 > 1.1 * ALPHA
    assert not St.fit_power_law(g, kappa, expected=1.0).consistent


def test_relative_alpha_needs_positive_kappa():
    with pytest.raises(FitError, match="> 0"):
        St.fit_alpha_relative([1.0, 2.0, 3.0], [0.4, -0.1, 1.2])
    with pytest.raises(SpecError):
        St.fit_alpha_relative([1.0, 2.0, 3.0], [0.4, math.inf, 1.2])
    with pytest.raises(FitError, match="distinct"):
        St.fit_alpha_relative([1.0, 1.0, 1.0], [0.4, 0.5, 0.6])


def _z_campaign(trend: float, seed: int = 0, rel: float = 0.03):
    rng = np.random.default_rng(seed)
    g = np.repeat(np.geomspace(0.006, 25.0, 7), 3)
    z = 0.045 * (1 + trend * np.log10(g / G0)) * (1 + rel * rng.standard_normal(g.size))
    return g, z


def test_z_sink_equivalence_passes_flat_and_fails_a_trend():
    flat = St.equivalence_trend(*_z_campaign(0.0), bound_rel_per_decade=0.05)
    assert flat.verdict == "passed" and flat.p_equivalence < 0.05
    trend = St.equivalence_trend(*_z_campaign(0.10), bound_rel_per_decade=0.05)
    assert trend.verdict == "failed"
    assert trend.ci90_low_rel_per_decade > 0.05
    # three noisy runs over less than a decade decide nothing
    few = St.equivalence_trend([1.6, 3.7, 9.8], [0.040, 0.047, 0.043], bound_rel_per_decade=0.05)
    assert few.verdict == "undecided"
    with pytest.raises(SpecError, match="bound"):
        St.equivalence_trend(*_z_campaign(0.0), bound_rel_per_decade=0.0)


def test_equivalence_with_groups_separates_mass_from_g():
    # two masses with different depths, flat in g: pooled, the mass levels swamp the test;
    # with one level per mass it passes
    g, z = _z_campaign(0.0)
    g2, z2 = _z_campaign(0.0, seed=1)
    gg = np.concatenate([g, g2])
    zz = np.concatenate([z, 2.0 * z2])
    groups = np.array(["m1"] * g.size + ["m2"] * g2.size)
    grouped = St.equivalence_trend(gg, zz, groups=groups)
    assert grouped.verdict == "passed"
    # confound: the heavy intruder only at high g -> pooled shows a trend, grouped does not
    sel = (groups == "m1") & (gg < 1) | (groups == "m2") & (gg >= 0.1)
    pooled = St.equivalence_trend(gg[sel], zz[sel])
    grouped2 = St.equivalence_trend(gg[sel], zz[sel], groups=groups[sel])
    assert pooled.verdict == "failed" and grouped2.verdict != "failed"


def test_fit_campaign_reports_the_new_tests():
    g, kappa = _campaign(n_g=7)
    _, z = _z_campaign(0.0)
    t = 0.3 * (g / G0) ** -0.5
    c = F.fit_campaign(g_eff_m_s2=g, kappa_N_m=kappa, t_sink_s=t, z_sink_m=z)
    d = json.loads(json.dumps(c.to_dict(), allow_nan=False))
    assert d["z_sink_equivalence"]["verdict"] == "passed"
    assert d["kappa_power_law"]["consistent"] is True
    assert abs(d["alpha_relative"]["alpha_N_s2_m2"] / ALPHA - 1) < 0.03


def test_t_sink_exponent_split_by_stiffness():
    g = np.array([0.06, 0.06, 1.6, 1.6, 9.8, 9.8, 24.8, 24.8])
    Pi = np.array([3e6, 3e6, 3e6, 3e6, 2.9e6, 2.9e6, 1.15e6, 1.15e6])
    lab = F.stiffness_groups(g, Pi)
    assert list(lab) == ["rescaled"] * 4 + ["independent"] * 4
    rng = np.random.default_rng(0)
    t = 0.19 * (g / 9.8) ** -0.5 * (1 + 0.01 * rng.standard_normal(g.size))
    t[4:] *= (g[4:] / 9.8) ** 0.1  # the independent runs deviate from -1/2
    sp = F.t_sink_exponent_split(g, t, Pi)
    assert sp["n_rescaled"] == 4 and sp["n_independent"] == 4
    assert sp["rescaled"]["consistent"] is True
    assert sp["independent"]["exponent"] == pytest.approx(-0.4, abs=0.05)


# ------------------------------------------------------------------ CLI error path


def test_sinkdem_fit_without_rest_exits_1_and_says_why(tmp_path):
    df = synthetic_trajectory(ALPHA, LAM, MASS, G0, rate_hz=2e3, noise_a_frac=0.05)
    f = tmp_path / "moving.csv"
    df[df["t_s"] < 0.2].to_csv(f, index=False)
    p = sinkdem("fit", f, "--g-eff", "earth", "--mass", MASS, "--lambda", LAM)
    assert p.returncode == 1
    assert "does not come to rest" in p.stderr and str(f) in p.stderr
    assert "kappa (a(z))" in p.stdout


# ------------------------------------------------------------------ campaign folder end to end


def _fake_campaign(cdir, eta: float, masses=(0.018, 0.023), gs=(0.1 * G0, G0, 10 * G0)):
    """A campaign folder of synthetic runs (Eq. 1 with known alpha, eta, lambda; noisy force)."""
    runs = []
    for i, (m, g) in enumerate((m, g) for m in masses for g in gs):
        rid = f"run{i:02d}"
        rd = cdir / "runs" / rid
        rd.mkdir(parents=True)
        df = synthetic_trajectory(
            ALPHA,
            LAM,
            m,
            g,
            eta_kg_m=eta,
            rate_hz=4e3 * math.sqrt(g / G0),
            noise_a_frac=0.03,
            seed=i,
            noise_substeps=3,
            noise_corr_time_s=2.5e-4 * math.sqrt(G0 / g),
        )
        df.to_csv(rd / "trajectory.csv", index=False)
        kin = K.sink_kinematics(df, g)
        kf = F.fit_kappa(df, g, m, LAM)
        res = {
            "spec_hash": rid,
            "backend": "lammps",
            "run_dir": str(rd),
            "status": "ok",
            "g_eff_m_s2": g,
            "intruder_mass_kg": m,
            "lambda_m": LAM,
            "seed": 1,
            "Pi": 3e6 if g <= G0 else 3e7 / g,
            "z_sink_m": kin.z_sink_m,
            "t_sink_s": kin.t_sink_s,
            "v_max_m_s": kin.v_max_m_s,
            "kappa_N_m": kf.kappa_az_N_m,
            "kappa_energy_N_m": kf.kappa_energy_N_m,
            "wall_s": 1.0,
            "particle_steps": 1.0,
            "engine_version": "synthetic",
        }
        (rd / "result.json").write_text(json.dumps(res))
        runs.append({"run_id": rid, "sweep": {"g_eff": g, "intruder.density_kg_m3": m}})
    (cdir / "campaign.json").write_text(
        json.dumps({"name": "synthetic", "scene": "synthetic", "backend": "lammps", "runs": runs})
    )


def test_campaign_summary_and_report_show_eq1_beside_eq7(tmp_path):
    from orchestrator.campaign.report import write_report
    from orchestrator.campaign.results import write_results

    eta = 0.03
    _fake_campaign(tmp_path, eta)
    df, summary = write_results(tmp_path)
    sk = summary["sinking"]
    assert sk["eta_kg_m"] == pytest.approx(eta, rel=0.1)
    assert sk["alpha_eq1_N_s2_m2"] == pytest.approx(ALPHA, rel=0.02)
    for grp in sk["by_mass"]:
        z_true = SD.solve_z_sink_drag(ALPHA, LAM, grp["mass_kg"], eta)
        assert grp["z_sink_dem_mean_m"] == pytest.approx(z_true, rel=0.005)
        assert abs(grp["gap_eq1_rel"]) < 0.01
        assert grp["gap_eq1_ci95"][0] <= grp["gap_eq1_rel"] <= grp["gap_eq1_ci95"][1]
        assert grp["gap_eq7_rel"] > 0.01  # Eq. 7 overshoots a drag run
    assert summary["fit"]["z_sink_equivalence"]["verdict"] == "passed"
    ts = summary["t_sink_split"]
    # 0.1 g: copies of the 1 g run at the Pi floor; 1 g and 10 g: the fixed-E line (an E shared at
    # two g), independent (campaign_fit.stiffness_groups)
    assert ts["n_rescaled"] == 2 and ts["n_independent"] == 4
    assert ts["independent"]["consistent"] is True
    assert ts["rescaled"] is None and ts["problems"]  # one g only: no exponent
    assert "refit.eta_kg_m" in df and df["refit.eta_kg_m"].notna().all()
    rep = write_report(tmp_path, df, summary).read_text()
    assert "## Eq. 1: kappa and eta fitted together" in rep and "TOST" in rep
    for name in ("fig_eq1.png", "fig_mass.png", "fig_accel.png"):
        assert (tmp_path / "figures" / name).stat().st_size > 10_000


def test_eq7_model_needs_one_mass_and_one_lambda():
    """results.eq7_model: one (m, lambda) gives the solver's Eq. 7 depth; runs of two masses give no
    single line (the first run's mass used to stand for all of them)."""
    from orchestrator.campaign.results import eq7_model

    one = pd.DataFrame({"intruder_mass_kg": [MASS, MASS], "lambda_m": [LAM, LAM]})
    m = eq7_model(ALPHA, one)
    assert m["z_sink_eq7_m"] == pytest.approx(S.solve_z_sink(ALPHA, LAM, MASS).z_sink_m, rel=1e-12)
    assert m["mass_kg"] == pytest.approx(MASS)
    two = pd.DataFrame({"intruder_mass_kg": [MASS, 2 * MASS], "lambda_m": [LAM, LAM]})
    v = eq7_model(ALPHA, two)
    assert (
        v["status"] == "varies"
        and v["z_sink_eq7_m"] is None
        and "2 intruder masses" in v["message"]
    )
