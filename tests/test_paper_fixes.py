"""Issue 28's corrections to what the tables say: a rescaled copy is counted as one, the linear
spring is named, and a free lambda at the grid's ceiling is flagged and not averaged."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from orchestrator import scene as S
from orchestrator.analysis.synthetic import synthetic_trajectory
from orchestrator.analysis.campaign_fit import stiffness_groups, t_sink_exponent_split
from orchestrator.analysis.fit import fit_kappa_lambda
from orchestrator.campaign.results import _linear_spring_contact
from orchestrator.campaign.sinking import _lambda_by_container
from orchestrator.run.facts import effective_contact

RHO, R_BEAD = 14.0, 0.0025
STUDY_G = np.array([1.62, 3.71, 8.87, 9.80665, 11.15, 24.79])
STUDY_E = np.array([1e6] * 5 + [2.5e6])  # docs/paper-reproduction.md: Jupiter at 2.5e6 Pa


def test_the_study_jupiter_run_is_a_rescaled_copy_of_the_1g_run():
    Pi = STUDY_E / (RHO * STUDY_G * R_BEAD)
    assert abs(Pi[-1] / Pi[3] - 1) < 0.02  # 1.1 % apart: "about the Pi of the 1 g run"
    labels = list(stiffness_groups(STUDY_G, Pi))
    assert labels == ["independent"] * 5 + ["rescaled"]
    t = 0.28 * (STUDY_G / 9.80665) ** -0.5
    split = t_sink_exponent_split(STUDY_G, t, Pi)
    assert split["n_rescaled"] == 1 and split["n_independent"] == 5


def test_constant_pi_runs_stay_rescaled_with_replicates():
    g = np.repeat([1.62, 9.80665, 24.79], 3)  # three seeds per gravity, E scaled with g
    assert set(stiffness_groups(g, np.full(g.size, 2.9e6))) == {"rescaled"}
    # a fixed-E sweep in which two gravities happen to match Pi within 2 % stays independent
    g2 = np.array([3.70, 3.71, 9.80665])
    assert set(stiffness_groups(g2, 1e6 / (RHO * g2 * R_BEAD))) == {"independent"}


def test_linear_history_names_its_spring():
    lin = S.Target.of(S.load_scene("ci", sets=["material.tangential_model=linear_history"]))
    ec = effective_contact(lin)
    assert "linear_history" in ec["model"] and "mindlin" not in ec["model"].split("(")[0]
    assert ec["kt_linear_N_m"] == pytest.approx(lin.derived.sink.kt_linear_N_m)
    assert "mindlin" in effective_contact(S.Target.of(S.load_scene("ci")))["model"]


def test_results_table_names_the_spring_of_a_run_made_before(tmp_path):
    """A linear-history run whose result.json says mindlin (made before the fix) is named right."""
    scene = S.scene_dict(S.load_scene("ci", sets=["material.tangential_model=linear_history"]))
    (tmp_path / "spec.json").write_text(json.dumps({"scene": scene}))
    row = _linear_spring_contact(tmp_path, "lammps")
    assert "linear_history" in row["effective_contact.model"]
    assert row["effective_contact.kt_linear_N_m"] > 0
    (tmp_path / "spec.json").write_text(json.dumps({"scene": S.scene_dict(S.load_scene("ci"))}))
    assert _linear_spring_contact(tmp_path, "lammps") == {}


def test_a_free_lambda_at_the_ceiling_is_flagged_and_not_averaged():
    g, m = 9.80665, 0.023457
    # a resistance linear in z (lambda far beyond the grid), and one that saturates (c = 1.8)
    linear = synthetic_trajectory(0.415, 1000.0, m, g, noise_a_frac=0.01)
    saturating = synthetic_trajectory(0.415, 0.1, m, g, noise_a_frac=0.01)
    top = fit_kappa_lambda(linear, g, m, n_boot=50)
    assert top.at_ceiling and np.isinf(top.lambda_ci95_high_m)
    assert not fit_kappa_lambda(saturating, g, m, n_boot=50).at_ceiling
    d = pd.DataFrame(
        {
            "lambda_m": 0.15,
            "refit.lambda_free_m": [top.lambda_m, 0.5, 0.7],
            "refit.lambda_free_ci95_low_m": [0.3, 0.2, 0.3],
            "refit.lambda_free_ci95_high_m": [np.inf, 2.0, 3.0],
            "refit.lambda_free_at_ceiling": [True, False, False],
        }
    )
    row = _lambda_by_container(d)[0]
    assert row["n_at_ceiling"] == 1 and row["n"] == 3
    assert row["lambda_free_mean_m"] == pytest.approx(0.6)
