"""A run that reached the floor: kappa from its penetration phase when the bed, not the floor,
slowed the intruder (run/sink.py::_kappa_above_floor). Reference: Eq. 2 integrated with a known
alpha (analysis/synthetic.py), followed by a creep at a small constant speed down to the floor, as
LIGGGHTS's full-scale run did (docs/liggghts.md)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from orchestrator import scene as S
from orchestrator.analysis import solver
from orchestrator.analysis.synthetic import synthetic_trajectory
from orchestrator.run.sink import _analysed, _kappa_above_floor

ALPHA = 0.415


def _creeping(d: S.Derived, g: float, creep_m: float) -> pd.DataFrame:
    """Eq. 2 to rest, then a creep at 5 % of v_max over creep_m (a = 0), sampled at 10 kHz."""
    pen = synthetic_trajectory(
        ALPHA, d.lambda_m, d.intruder_mass_kg, g, rate_hz=1e4, noise_a_frac=0.05, seed=3
    )
    pen = pen[pen["v_m_s"] > 0].reset_index(drop=True)
    v_c = 0.05 * float(pen["v_m_s"].max())
    t = np.arange(1, int(creep_m / v_c * 1e4) + 2) / 1e4
    t0, z0 = float(pen["t_s"].iloc[-1]), float(pen["z_m"].iloc[-1])
    creep = pd.DataFrame({"t_s": t0 + t, "z_m": z0 + v_c * t, "v_m_s": v_c, "a_m_s2": 0.0})
    return pd.concat([pen, creep], ignore_index=True)


@pytest.fixture(scope="module")
def ci():
    target = S.Target.of(S.load_scene("ci"))
    return target.scene, target.derived


def test_a_run_that_crept_to_the_floor_keeps_the_kappa_of_its_penetration(ci):
    scene, d = ci
    g = scene.g_eff_m_s2
    traj = _creeping(d, g, creep_m=3 * scene.intruder.radius_m)
    floor_depth_m = float(traj["z_m"].iloc[-1])  # it ends on the floor
    out = _analysed(
        scene, d, traj, floor_depth_m + scene.intruder.radius_m, 2, {}
    )  # stop code 2: floor
    assert out["status"] == "reached_floor" and out["z_sink_m"] is None
    assert out["kappa_N_m"] == pytest.approx(ALPHA * g, rel=0.02)
    assert out["alpha_N_s2_m2"] == pytest.approx(ALPHA, rel=0.02)
    z_sink = solver.integrate_motion(ALPHA, d.lambda_m, d.intruder_mass_kg, g).z_sink_m
    assert out["fit_z_end_m"] < z_sink  # the fit stopped where the bed slowed it


def test_a_run_the_floor_stopped_has_no_kappa(ci):
    scene, d = ci
    g = scene.g_eff_m_s2
    traj = _creeping(d, g, creep_m=0.0)  # no creep: the floor is right below the arrest
    floor_depth_m = float(traj["z_m"].iloc[-1]) + 0.5 * scene.intruder.radius_m
    out = _kappa_above_floor(scene, d, traj, zc0=floor_depth_m + scene.intruder.radius_m)
    assert out["kappa_N_m"] is None
    assert "the floor stopped it" in out["kappa_fit_error"]
