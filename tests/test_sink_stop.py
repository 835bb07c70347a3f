"""The sink ends at rest, not windows later (issue 29): the engine stops the run soon after the
trajectory's own rest rule (analysis/kinematics.py) is met, and never before it (the record then
holds the rest window the rule needs). Measured on the real `ci` run of each engine, against the
trajectory it wrote; the deck's rest window and timestep come from the run's spec.json."""

from __future__ import annotations

import json

import pandas as pd
import pytest

from orchestrator.analysis import kinematics as K
from orchestrator.readers.markers import end_line

pytestmark = pytest.mark.engine


def _rule_met_s(df: pd.DataFrame, g_eff_m_s2: float) -> float:
    """Time at which the kinematic rest rule is first satisfied: the start of rest plus t_hold."""
    _, v_thr, t_hold = K._scales(df, g_eff_m_s2, None)
    i_rest, _ = K._find_stop(df["t_s"].to_numpy(), df["v_m_s"].to_numpy(), v_thr, t_hold)
    assert i_rest is not None, "the record does not satisfy the kinematic rest rule"
    return float(df["t_s"].iat[i_rest]) + t_hold


@pytest.mark.parametrize(
    "backend", ["lammps", pytest.param("liggghts", marks=pytest.mark.liggghts)]
)
def test_the_run_stops_within_half_a_rest_window_of_the_rest_rule(backend, ci_run):
    if backend == "liggghts":
        from test_liggghts import require_liggghts

        require_liggghts()
    run = ci_run("earth", backend)
    assert run["result"]["status"] == "ok", run["result"]
    spec = json.loads((run["dir"] / "spec.json").read_text())
    dt_s = run["result"]["timestep_s"]
    derived = spec["derived"]
    window_s = derived["rest_window_steps"] * dt_s
    df = pd.read_csv(run["dir"] / "trajectory.csv")
    end = end_line((run["dir"] / "log.sink").read_text(errors="replace"))
    assert end is not None and end.stop_code in (None, 1)
    if backend == "lammps":  # fix halt tests every check; LIGGGHTS between its pieces (finer)
        assert end.step % derived["rest_check_steps"] == 0
    late_s = float(df["t_s"].iat[-1]) - _rule_met_s(df, run["result"]["g_eff_m_s2"])
    # at least the rule's own record; at most the hold's margin (bed depth over depth reached) and
    # one check interval (a tenth of the window): measured 0.4 window on ci, 1.7 before issue 29
    assert 0.0 <= late_s <= 0.5 * window_s, (late_s, window_s)
