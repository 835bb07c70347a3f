"""alpha by method (analysis/alpha_methods.py, campaign/paper_methods.py): on trajectories the
solver integrates from the sinking equation with a known alpha, every method must give that
alpha back (Eq. 1 with its drag too), and the methods must differ where the trajectory is not
Eq. 2's."""

from __future__ import annotations

import pytest

from orchestrator.analysis import solver as S
from orchestrator.analysis.synthetic import synthetic_trajectory
from orchestrator.analysis.alpha_methods import (
    METHODS,
    alpha_by_method,
    kappa_by_method,
    kappa_trimmed,
)
from orchestrator.core.errors import FitError

ALPHA, LAM, MASS = 0.415, 0.15, 0.023457
GS = (1.62, 3.71, 9.80665, 24.79)


def _traj(g, eta=0.0, seed=0, noise=0.02):
    return synthetic_trajectory(
        ALPHA, LAM, MASS, g, eta_kg_m=eta, rate_hz=1e4, noise_a_frac=noise, seed=seed
    )


def test_every_method_gives_back_the_alpha_of_eq2():
    per_run = [kappa_by_method(_traj(g, seed=i), g, MASS, LAM) for i, g in enumerate(GS)]
    assert all(set(d) == set(METHODS) for d in per_run), [sorted(d) for d in per_run]
    rows = {r["method"]: r for r in alpha_by_method(GS, per_run)}
    for name, r in rows.items():
        assert r["alpha_N_s2_m2"] == pytest.approx(ALPHA, rel=0.01), name
        lo, hi = r["alpha_ci95"]
        assert lo < r["alpha_N_s2_m2"] < hi and r["n_runs"] == len(GS)
    # the trimmed windows start where they say and end at 0.8 z_sink
    z_sink = S.solve_z_sink(ALPHA, LAM, MASS).z_sink_m
    d = per_run[2]["az_from_2cm"]
    assert d.z_from_m >= 0.02 and d.z_to_m <= 0.8 * z_sink + 1e-9 and d.z_to_m > 0.75 * z_sink


def test_eq1_gives_back_alpha_with_drag_and_the_eq2_methods_do_not():
    eta = 0.05
    per_run = [
        kappa_by_method(_traj(g, eta=eta, seed=i, noise=0.005), g, MASS, LAM)
        for i, g in enumerate(GS)
    ]
    rows = {r["method"]: r for r in alpha_by_method(GS, per_run)}
    assert rows["eq1"]["alpha_N_s2_m2"] == pytest.approx(ALPHA, rel=0.01)
    assert abs(rows["az"]["alpha_N_s2_m2"] / ALPHA - 1) > 0.03  # the drag is read as resistance
    assert rows["energy"]["alpha_N_s2_m2"] != pytest.approx(rows["eq1"]["alpha_N_s2_m2"], rel=0.01)


def test_one_run_gives_kappa_over_g_and_its_own_interval():
    g = 9.80665
    per = kappa_by_method(_traj(g), g, MASS, LAM)
    row = alpha_by_method([g], [per])[0]
    assert row["alpha_N_s2_m2"] == pytest.approx(per["az"].kappa_N_m / g)
    width = row["alpha_ci95"][1] - row["alpha_ci95"][0]
    assert width == pytest.approx(2 * 1.96 * per["az"].kappa_se_N_m / g)


def test_a_window_without_samples_is_a_fit_error():
    g = 9.80665
    with pytest.raises(FitError, match="holds 0 samples"):
        kappa_trimmed(_traj(g), g, MASS, LAM, z_from_m=0.5, z_to_m=0.6)
