"""Numerical stability and physical hard cases, on real LAMMPS runs of the ci scene."""

from __future__ import annotations

import json
import math

import pandas as pd
import pytest

from orchestrator import scene as S
from orchestrator.core.errors import SpecError
from orchestrator.analysis.kinematics import sink_kinematics

from helpers import sinkdem

pytestmark = pytest.mark.engine


def run(tmp_path, *args, name="run"):
    p = sinkdem("run", "ci", *args, "--json", "--no-progress", "-o", tmp_path / name, timeout=900)
    return (
        p.returncode,
        (json.loads(p.stdout) if p.stdout.strip().startswith("{") else {}),
        p.stderr,
    )


def test_timestep_above_the_stable_limit_is_refused_with_the_limit():
    with pytest.raises(SpecError) as exc:
        S.load_scene("ci", sets=["numerics.timestep_rayleigh_fraction=0.5"])
    assert "0.35 of it" in str(exc.value) and "5.66654e-06 s" in str(exc.value)


def test_forced_unstable_timestep_in_the_sink_fails_with_the_reason(tmp_path):
    """Bed stable (dt = 0.48 T_R at 1 g), sink at 10 g with E scaled x10 (dt = 1.5 T_R): the run
    blows up after release and fails, caught by the energy guard or by LAMMPS's lost-atom check."""
    code, r, err = run(
        tmp_path,
        "--g-eff",
        "10g",
        "--set",
        "numerics.stiffness_policy=constant_Pi",
        "--set",
        "numerics.timestep_s=7.7e-6",
        "--set",
        "numerics.allow_unstable_timestep=true",
    )
    assert code == 1, err
    assert r["status"] == "failed" and r["stage"] == "sink" and r["z_sink_m"] is None
    assert r.get("stop_reason") == "blow-up" or r["error"].startswith("ERROR: Lost atoms"), r[
        "error"
    ]


def _override(tmp_path, name, old, new):
    from orchestrator.decks.render import shipped_dir

    tpl = tmp_path / "tpl" / "lammps"
    tpl.mkdir(parents=True, exist_ok=True)
    text = (shipped_dir() / "lammps" / name).read_text()
    assert old in text
    (tpl / name).write_text(text.replace(old, new))
    return tmp_path / "tpl"


def test_energy_guard_stops_a_run_that_gains_energy_from_nowhere(tmp_path):
    """An intruder block that throws the intruder down at 30 m/s puts more kinetic energy in the
    system than gravity can release: the energy-bound guard stops the run as a blow-up."""
    tdir = _override(
        tmp_path,
        "intruder.j2",
        "velocity        intruder set 0 0 0",
        "velocity        intruder set 0 0 -30",
    )
    code, r, err = run(tmp_path, "--g-eff", "jupiter", "--templates", tdir)
    assert code == 1, err
    assert (
        r["status"] == "failed" and r["stop_reason"] == "blow-up" and r["blowup_guard"] == "guard"
    )
    assert "energy bound" in r["error"] and r["z_sink_m"] is None


def test_forced_very_unstable_timestep_fails_with_lost_atoms(tmp_path):
    code, r, _ = run(
        tmp_path,
        "--set",
        "numerics.timestep_rayleigh_fraction=3",
        "--set",
        "numerics.allow_unstable_timestep=true",
    )
    assert code == 1
    assert (
        r["status"] == "failed"
        and r["stage"] == "bed"
        and r["error"].startswith("ERROR: Lost atoms")
    )
    assert r["z_sink_m"] is None


@pytest.mark.parametrize("g", ["0.001g", "10g"])
def test_gravity_from_a_thousandth_of_g_to_ten_g(tmp_path, ci_run, g):
    """Both ends end at rest and the stop rule holds. At 0.001 g, Pi is held at the 1 g value
    (Pi_floor just above it, so the 1 g bed is shared): the run is a time-rescaled copy of the
    1 g run, the same up to the release (release heights within 1e-6 m), after which round-off grows
    chaotically in the granular flow, so z_sink and t_sink sqrt(g) agree only to the run-to-run
    scatter of this 750-bead scene (measured up to ~30 % for t_sink)."""
    args = ["--g-eff", g]
    if g == "0.001g":
        args += [
            "--set",
            "numerics.stiffness_policy=Pi_floor",
            "--set",
            f"numerics.Pi_target={1.000001 * S.stiffness_number_Pi(S.load_scene('ci')):.17g}",
        ]
    code, r, err = run(tmp_path, *args)
    assert code == 0, err
    assert r["status"] == "ok" and r["stop_reason"] == "at rest"
    traj = pd.read_csv(tmp_path / "run" / "trajectory.csv")
    kin = sink_kinematics(traj, r["g_eff_m_s2"])
    assert kin.at_rest and kin.t_sink_s == pytest.approx(r["t_sink_s"])
    ref = ci_run("earth")["result"]
    scale = math.sqrt(r["g_eff_m_s2"] / ref["g_eff_m_s2"])
    if g == "0.001g":
        assert r["bed_key"] == ref["bed_key"]
        assert r["release_height_m"] == pytest.approx(ref["release_height_m"], abs=1e-6)  # 4e-4 r
        assert r["steps"] > 0 and r["t_sink_s"] > 10 * ref["t_sink_s"]
        assert r["t_sink_s"] * scale == pytest.approx(ref["t_sink_s"], rel=0.5)
        assert r["z_sink_m"] == pytest.approx(ref["z_sink_m"], rel=0.3)
    else:
        assert r["t_sink_s"] < ref["t_sink_s"]


def test_heavy_intruder_reaches_the_floor(tmp_path):
    code, r, err = run(tmp_path, "--set", "intruder.density_kg_m3=7000.0")  # 500 x the bead density
    assert code == 0, err
    assert r["status"] == "reached_floor" and r["z_sink_m"] is None and r["t_sink_s"] is None
    # it was still fast when it met the floor: no kappa, since the floor, not the bed, stopped it
    assert r["kappa_N_m"] is None and "the floor stopped it" in r["kappa_fit_error"]


def test_intruder_released_overlapping_the_bed_is_failed_not_a_number(tmp_path):
    """A user intruder block that releases the intruder 2 mm into the bed: the run sees a contact
    force at release and fails instead of reporting a depth."""
    tdir = _override(
        tmp_path, "intruder.j2", "$(c_touch+{{ release_gap_m }}:%.15g)", "$(c_touch-0.002:%.15g)"
    )
    code, r, err = run(tmp_path, "--g-eff", "jupiter", "--templates", tdir)
    assert code == 1, err
    assert (
        r["status"] == "failed"
        and r["stage"] == "release"
        and "in contact with the bed" in r["error"]
    )
    assert r["z_sink_m"] is None


def test_negative_release_gap_is_refused():
    with pytest.raises(SpecError, match="intruder.release_gap_m"):
        S.load_scene("ci", sets=["intruder.release_gap_m=-0.001"])


def test_bed_that_never_settles_fails_clearly(tmp_path):
    code, r, _ = run(
        tmp_path, "--set", "settle.max_time_s=0.02", "--set", "settle.ke_per_bead_threshold=1e-9"
    )
    assert code == 1
    assert r["status"] == "failed" and r["stage"] == "bed" and "did not settle" in r["error"]
    assert "settle.max_time_s" in r["message"]


def test_container_narrower_than_the_intruder_is_refused():
    with pytest.raises(SpecError, match="too narrow"):
        S.load_scene("ci", sets=["container.radius_m=0.006"])
