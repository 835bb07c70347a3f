"""A real ci run on LAMMPS at 1 g, 0.1 g and 2.5 g: the files of the contract and a physical
result."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from orchestrator import scene as S

pytestmark = pytest.mark.engine

RESULT_KEYS = {
    "status",
    "z_sink_m",
    "t_sink_s",
    "v_max_m_s",
    "a_peak_m_s2",
    "g_eff_m_s2",
    "intruder_mass_kg",
    "lambda_m",
    "kappa_N_m",
    "particles",
    "steps",
    "wall_s",
    "particle_steps_per_s",
    "backend",
    "engine_version",
    "spec_hash",
    "error",
}


def test_ci_run_at_earth_gravity(ci_run):
    run = ci_run("earth")
    r, d = run["result"], run["dir"]
    assert r["status"] == "ok", r
    assert RESULT_KEYS <= set(r)
    for name in (
        "spec.json",
        "bed.in",
        "sink.in",
        "log.bed",
        "log.sink",
        "trajectory.csv",
        "result.json",
    ):
        assert (d / name).is_file(), name
    spec = json.loads((d / "spec.json").read_text())
    assert spec["spec_hash"] == r["spec_hash"] and spec["scene"]["seed"] == 1
    assert spec["provenance"]["engine_version"].startswith("LAMMPS python module 2025.7.22")
    assert r["engine_version"].startswith("LAMMPS (22 Jul 2025")
    assert any(
        t["name"] == "lammps/contact.j2" and t["origin"] == "shipped" for t in spec["templates"]
    )
    traj = pd.read_csv(d / "trajectory.csv")
    # the depth trace from release, and from the bed's local surface (docs/release.md)
    assert list(traj.columns) == ["t_s", "z_m", "v_m_s", "a_m_s2", "z_surface_m"]
    assert np.allclose(traj["z_surface_m"], traj["z_m"] - r["release_offset_m"])
    assert traj["t_s"].iloc[0] == 0 and traj["z_m"].iloc[0] == 0 and traj["v_m_s"].iloc[0] == 0
    assert traj["a_m_s2"].iloc[0] == pytest.approx(
        S.G_EARTH_M_S2 if hasattr(S, "G_EARTH_M_S2") else 9.80665, rel=0.05
    )
    # z rises from 0 and settles: the last 10 % of the record moves less than 1 % of z_sink
    tail = traj["z_m"].iloc[int(0.9 * len(traj)) :]
    assert r["z_sink_m"] > 0.005 and tail.max() - tail.min() < 0.01 * r["z_sink_m"]
    assert np.all(np.diff(traj["t_s"]) > 0)
    # well above the floor: more than an intruder diameter of beads below it
    scene = S.load_scene("ci")
    assert r["floor_gap_m"] > 2 * scene.intruder.radius_m
    assert 0.02 < r["t_sink_s"] < 1.0 and r["v_max_m_s"] > 0 and r["particles"] > 500
    # cost is recorded, not timed here (speed targets live in bench/ and docs/benchmarks.md)
    assert r["particle_steps_per_s"] > 0 and r["wall_s"] > 0 and r["particle_steps"] > 0
    assert r["Pi"] == pytest.approx(S.stiffness_number_Pi(scene))


@pytest.mark.parametrize("g", ["0.1g", "2.5g"])
def test_ci_run_low_and_high_gravity_end_ok(ci_run, g):
    r = ci_run(g)["result"]
    assert r["status"] == "ok", r
    assert r["stop_reason"] == "at rest"
    assert r["z_sink_m"] > 0.005


def test_sink_time_falls_with_gravity_and_depth_does_not_depend_much_on_it(ci_run):
    t = {g: ci_run(g)["result"]["t_sink_s"] for g in ("0.1g", "earth", "2.5g")}
    z = {g: ci_run(g)["result"]["z_sink_m"] for g in ("0.1g", "earth", "2.5g")}
    assert t["0.1g"] > t["earth"] > t["2.5g"]
    # the paper: z_sink independent of g_eff; one seed of a 700-bead bed scatters, allow 35 %
    assert max(z.values()) / min(z.values()) < 1.35
    # t_sink ~ g^-1/2: 0.1 g vs 2.5 g is a factor 25 in g, 5 in t; allow a wide band for one seed
    assert 3.0 < t["0.1g"] / t["2.5g"] < 8.0


def test_two_mpi_ranks_share_the_beads(ci_run, tmp_path):
    """`--np 2` runs two ranks, and both hold beads (the domain is split across the bed, not
    along z, where one rank would hold the whole bed and the run would gain nothing)."""
    import re

    from orchestrator.ladder.execution import NLOCAL_RE

    ci_run("earth")  # the bed of seed 1 is in the session cache
    from helpers import sinkdem

    p = sinkdem("run", "ci", "--np", "2", "--json", "--no-progress", "-o", tmp_path / "np2")
    assert p.returncode == 0, p.stderr
    r = json.loads(p.stdout)
    assert r["status"] == "ok", r
    log = (tmp_path / "np2" / "log.sink").read_text()
    assert re.search(r"^Loop time of \S+ on 2 procs for [1-9]\d* steps", log, re.M)
    nlocal = [tuple(map(float, m)) for m in NLOCAL_RE.findall(log)]
    assert nlocal, "no Nlocal line in the log"
    for ave, mx, mn in nlocal:
        assert mn > 0.25 * ave, f"a rank holds {mn:g} of the {2 * ave:g} atoms"
