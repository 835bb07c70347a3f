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


def _bed_runs(alphas=(0.40, 0.42, 0.45), gs=(1.62, 9.80665)):
    """(bed, g, kappa_by_method) of beds whose own alpha differs, each at every g."""
    return [
        (f"bed{i}", g, kappa_by_method(_traj_alpha(a, g, seed=10 * i + j), g, MASS, LAM))
        for i, a in enumerate(alphas)
        for j, g in enumerate(gs)
    ]


def _traj_alpha(alpha, g, seed):
    return synthetic_trajectory(alpha, LAM, MASS, g, rate_hz=1e4, noise_a_frac=0.01, seed=seed)


def test_alpha_by_method_with_the_bed_as_unit_against_an_independent_computation():
    import math
    import statistics

    import pandas as pd
    from scipy import stats as sst

    from orchestrator.analysis.alpha_methods import METHOD_COLUMNS
    from orchestrator.analysis.replicates import alpha_methods_by_bed

    runs = _bed_runs()
    table = pd.DataFrame(
        [
            {"bed_key": b, "g_eff_m_s2": g, "z_sink_m": 0.15}
            | {METHOD_COLUMNS[n]: d[n].kappa_N_m for n in d}
            for b, g, d in runs
        ]
    )
    rows = {r["method"]: r for r in alpha_methods_by_bed(table)}
    assert set(rows) == set(METHODS)
    for name, r in rows.items():
        for s in r["by_g"]:
            vals = [d[name].kappa_N_m / g for _, g, d in runs if g == s["g_eff_m_s2"]]
            half = sst.t.ppf(0.975, 2) * statistics.stdev(vals) / math.sqrt(3)
            assert s["n_beds"] == 3
            assert s["mean"] == pytest.approx(statistics.mean(vals), rel=1e-12), name
            assert s["sd"] == pytest.approx(statistics.stdev(vals), rel=1e-12), name
            assert s["ci95_high"] == pytest.approx(statistics.mean(vals) + half, rel=1e-12)
        per_bed = [
            statistics.mean(d[name].kappa_N_m / g for b, g, d in runs if b == bed)
            for bed in ("bed0", "bed1", "bed2")
        ]
        assert r["over_beds"]["sd"] == pytest.approx(statistics.stdev(per_bed), rel=1e-12)
    # each bed's alpha comes back by the verdict's method: the spread is the beds', not noise
    by_bed = rows["az"]["alpha_by_bed"]
    for bed, a in zip(("bed0", "bed1", "bed2"), (0.40, 0.42, 0.45)):
        assert by_bed[bed] == pytest.approx(a, rel=0.01), bed
    true_sd = statistics.stdev((0.40, 0.42, 0.45))
    assert rows["az"]["over_beds"]["sd"] == pytest.approx(true_sd, rel=0.1)
    # a table without the trimmed columns (made before them) leaves those methods out
    old = table.drop(columns=[METHOD_COLUMNS["az_from_1cm"], METHOD_COLUMNS["az_from_2cm"]])
    assert {r["method"] for r in alpha_methods_by_bed(old)} == set(METHODS) - {
        "az_from_1cm",
        "az_from_2cm",
    }


def test_a_replicate_campaign_reports_alpha_by_method_from_its_trajectories(tmp_path):
    import json

    import pandas as pd

    from orchestrator.campaign.report import write_report
    from orchestrator.campaign.results import write_results

    runs, rows = [], []
    for i, (bed, g, _) in enumerate(_bed_runs(gs=(1.62, 9.80665))):
        rid = f"run{i:02d}"
        rd = tmp_path / "runs" / rid
        rd.mkdir(parents=True)
        alpha = (0.40, 0.42, 0.45)[int(bed[-1])]
        traj = _traj_alpha(alpha, g, seed=i)
        traj.to_csv(rd / "trajectory.csv", index=False)
        per = kappa_by_method(traj, g, MASS, LAM)
        k, k_energy = per["az"].kappa_N_m, per["energy"].kappa_N_m
        res = {
            "spec_hash": rid, "backend": "lammps", "run_dir": f"runs/{rid}", "status": "ok",
            "bed_key": bed, "seed": int(bed[-1]) + 1, "g_eff_m_s2": g, "z_sink_m": 0.15,
            "t_sink_s": 0.9 / g**0.5, "v_max_m_s": 0.1 * g**0.5, "kappa_N_m": k,
            "kappa_energy_N_m": k_energy,
            "intruder_mass_kg": MASS, "lambda_m": LAM, "wall_s": 1.0, "particle_steps": 1.0,
            "engine_version": "synthetic",
        }  # fmt: skip
        (rd / "result.json").write_text(json.dumps(res))
        runs.append({"run_id": rid, "sweep": {"g_eff": g, "seed": res["seed"]}, "bed_key": bed})
        rows.append(res)
    (tmp_path / "campaign.json").write_text(
        json.dumps({"name": "reps", "scene": "synthetic", "backend": "lammps", "runs": runs})
    )
    df, summary = write_results(tmp_path)
    (rep,) = summary["replicates"]
    got = {r["method"]: r for r in rep["alpha_by_method"]}
    assert set(got) == set(METHODS)  # the trimmed windows refitted from each trajectory.csv
    direct = pd.DataFrame(rows).query("g_eff_m_s2 == 9.80665")
    for name in ("az", "az_from_1cm"):
        earth = next(s for s in got[name]["by_g"] if s["g_eff_m_s2"] == 9.80665)
        k = [
            # the refit trims at the table's z_sink (0.15 m here)
            kappa_by_method(tmp_path / "runs" / rid / "trajectory.csv", 9.80665, MASS, LAM, 0.15)[
                name
            ]
            for rid in direct["spec_hash"]
        ]
        assert earth["mean"] == pytest.approx(
            sum(x.kappa_N_m for x in k) / len(k) / 9.80665, rel=1e-9
        ), name
    text = write_report(tmp_path, df, summary).read_text()
    assert "alpha = kappa / g_eff by method" in text
    assert text.count("| energy form (Eq. 4), whole penetration |") == 3  # moon, earth, over beds
