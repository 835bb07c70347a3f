"""The steps at release (issue 28): the bed's stress state before release (output.stress_profile),
the walls loaded before release (settle.wall_loading) and the release at the local surface
(intruder.release_at), in sink_release.in.j2.

Off by default, they leave every run id, bed key and deck as they were; on, the deck is the sink
deck line for line plus the steps. On real runs of a small analogue of the study's scene the
stresses are checked against references the engine does not compute from them: the weight of the
beads (the floor carries it all when the walls are frictionless), the force balance of each layer
(its weight less the wall's shear) against the per-bead stresses, and a release into the very bed
the plain run releases into.
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from helpers import ROOT, sinkdem
from orchestrator import scene as S
from orchestrator.analysis.bed_stress import bed_stress_profile, fit_janssen
from orchestrator.analysis.surface import envelope_mean_m, envelope_points, median_cell_top_m
from orchestrator.core.errors import RenderError, SpecError
from orchestrator.decks.render import render_scene, shipped_dir
from orchestrator.readers.markers import surface_line
from orchestrator.run.release import read_release_beads
from orchestrator.run.result import read_result

STRESS = ["output.stress_profile=true"]
LOAD = ["settle.wall_loading=gravity_ramp"]
SURFACE = ["intruder.release_at=surface"]
VARIANTS = [
    [],
    ["material.wall_friction=0.3"],
    ["material.tangential_model=linear_history"],
    ["material.rolling_friction=0.1"],
]


def _wall_lines(text: str) -> list[str]:
    return [ln for ln in text.splitlines() if ln.startswith("fix             walls ")]


# ------------------------------------------------------------------ identity and decks


def test_options_at_their_defaults_keep_every_id_and_deck():
    defaults = [
        "output.stress_profile=false",
        "settle.wall_loading=none",
        "intruder.release_at=touch",
    ]
    for name in S.preset_names():
        plain = S.load_scene(name)
        off = S.load_scene(name, sets=defaults)
        on = S.load_scene(name, sets=STRESS + LOAD + SURFACE)
        for section, key in (
            ("output", "stress_profile"),
            ("settle", "wall_loading"),
            ("intruder", "release_at"),
        ):
            assert key not in S.scene_dict(plain)[section]
        for backend in ("lammps", "liggghts"):
            assert S.spec_hash(off, backend) == S.spec_hash(plain, backend)
            assert S.bed_key(on, backend) == S.bed_key(plain, backend)  # sink-only: the same bed
        assert S.spec_hash(on) != S.spec_hash(plain)
        text = render_scene(off, "sink").text
        assert text == render_scene(plain, "sink").text
        assert "region container contacts" not in text and "SINKDEM_STRESS" not in text


@pytest.mark.parametrize("sets", VARIANTS)
def test_release_deck_is_the_sink_deck_with_its_steps(sets):
    """Without the stress block and the walls' `contacts`, the release deck is the sink deck."""
    plain = render_scene(S.load_scene("ci", sets=sets), "sink").text
    deck = render_scene(S.load_scene("ci", sets=sets + STRESS), "sink").text
    head, rest = deck.split("# ---- the bed's stress state before release", 1)
    block, tail = rest.split("SINKDEM_STRESS step $(step)", 1)
    assert "write_dump      all custom dump.release.gz" in block
    stripped = (head + tail.split("\n", 1)[1]).replace(
        " region container contacts\n", " region container\n"
    )
    body = lambda t: t.split("\n", 1)[1]  # noqa: E731  (line 1 names the spec hash)
    assert body(stripped) == body(plain)
    assert all(ln.endswith(" contacts") for ln in _wall_lines(deck))


@pytest.mark.parametrize("sets", VARIANTS)
def test_loaded_walls_end_with_the_decks_own_wall(sets):
    """The wall loading re-fixes the wall twice: frictionless, then exactly the deck's wall."""
    plain = _wall_lines(render_scene(S.load_scene("ci", sets=sets), "sink").text)
    walls = _wall_lines(render_scene(S.load_scene("ci", sets=sets + LOAD), "sink").text)
    assert walls[-1] == plain[-1] + " contacts"
    mu = S.load_scene("ci", sets=sets).material
    wall_mu = mu.wall_friction if mu.wall_friction is not None else mu.friction
    assert walls[-2] == walls[-1].replace(f" {wall_mu!r} damping", " 0.0 damping")
    assert walls[-2] != walls[-1]


def test_release_steps_are_refused_where_they_cannot_run(tmp_path):
    with pytest.raises(RenderError, match="lammps backend only"):
        render_scene(S.load_scene("ci", sets=STRESS), "sink", "liggghts")
    with pytest.raises(SpecError, match="snapshot_at_rest"):
        S.load_scene("ci", sets=STRESS + ["output.snapshot_at_rest=true"])
    with pytest.raises(SpecError, match="pair_variant"):
        S.load_scene("ci", sets=LOAD + ["numerics.pair_variant=gran_hertz_history"])
    with pytest.raises(SpecError, match="release_at"):
        S.load_scene("ci", sets=["intruder.release_at=middle"])
    p = sinkdem("run", "ci", "--set", "settle.wall_loading=yes", "-o", tmp_path / "r")
    assert p.returncode == 2 and "settle.wall_loading" in p.stderr and not (tmp_path / "r").exists()


def test_the_release_templates_count_only_for_scenes_that_use_them(tmp_path):
    (tmp_path / "lammps").mkdir()
    src = shipped_dir() / "lammps" / "release_stress.j2"
    (tmp_path / "lammps" / "release_stress.j2").write_text(src.read_text() + "# edited\n")
    plain, on = S.load_scene("ci"), S.load_scene("ci", sets=STRESS)
    assert S.spec_hash(plain, "lammps", tmp_path) == S.spec_hash(plain, "lammps")
    assert S.spec_hash(on, "lammps", tmp_path) != S.spec_hash(on, "lammps")


def test_the_estimate_counts_the_wall_loading():
    from orchestrator.campaign.estimate import estimate
    from orchestrator.decks.release_context import wall_load_steps

    plain, loaded = S.load_scene("ci"), S.load_scene("ci", sets=LOAD)
    extra = estimate(S.Target.of(loaded)).sink_steps - estimate(S.Target.of(plain)).sink_steps
    t = S.Target.of(loaded).derived.sink
    assert extra == wall_load_steps(loaded, t.timestep_s) > 0
    deck = render_scene(loaded, "sink").text
    steps = [int(ln.split()[1]) for ln in deck.splitlines() if ln.startswith("run ")]
    assert extra == sum(steps[1:4])  # relax, ramp and hold: the runs after the re-equilibration


# ------------------------------------------------------------------ the analysis, on made-up beds


def test_envelope_of_a_flat_layer_and_of_a_hole():
    r = 0.001
    lattice = np.arange(-9, 10) * 2 * r
    pts = [(x, y, r + 2 * r * k) for x in lattice for y in lattice for k in range(3)]
    flat = np.array([p for p in pts if p[2] > 4 * r])  # the top layer: centres at 5 r
    # a square layer of touching beads: the mean of sqrt(r^2 - s^2) over its discs is 2 r / 3 (the
    # points between four discs, which no bead covers, are left out); a fine grid gets it
    h, n = envelope_mean_m(flat, r, 8 * r, spacing_m=0.05 * r)
    assert h == pytest.approx(5 * r + 2 * r / 3, rel=2e-3) and n > 1000
    # on the grid of spacing r only the points on a centre are covered (the others are r or more
    # from every centre): 9 within 4 r; the hole takes one from the top layer's 6 r to 4 r
    assert envelope_mean_m(flat, r, 4 * r) == (pytest.approx(6 * r, rel=1e-12), 9)
    holed = np.array([p for p in pts if not (p[0] == 0 and p[1] == 0 and p[2] > 4 * r)])
    expected = pytest.approx((8 * 6 * r + 4 * r) / 9, rel=1e-12)
    assert envelope_mean_m(holed, r, 4 * r) == (expected, 9)
    assert len(envelope_points(4 * r, r)) == 45  # i^2 + j^2 < 16
    assert median_cell_top_m(holed, r, 10 * r) == pytest.approx(6 * r)


@pytest.mark.parametrize("c", [12.0, 0.0, -8.0])
def test_janssen_fit_recovers_its_length(c):
    d = np.linspace(0.005, 0.1, 12)
    rho, g = 9.0, 9.80665
    sigma = rho * g * (d if c == 0 else -np.expm1(-c * d) / c)
    fit = fit_janssen(d, sigma, rho, g, container_radius_m=0.05, wall_friction=0.5)
    assert fit.c_per_m == pytest.approx(c, abs=1e-6)
    if c:
        assert fit.lambda_m == pytest.approx(1 / c, rel=1e-6)
        assert fit.K == pytest.approx(0.05 * c / (2 * 0.5), rel=1e-6)


def test_wall_loads_are_counted_once_and_the_corner_from_the_balance():
    """Three beads: one on the floor, one on the side, one in the corner (its side contact is not
    stored); the walls' whole load comes from the total forces, the corner's from what is
    missing."""
    m, g, r = 1e-3, 10.0, 0.001
    rows = pd.DataFrame(
        {
            "x": [0.0, 0.009, 0.009],
            "y": 0.0,
            "z": [r, 0.03, r],
            "mass": m,
            **{f"s_{ab}": 0.0 for ab in ("xx", "yy", "zz", "xy", "xz", "yz")},
            "wall_flag": [1.0, 1.0, 1.0],
            "wall_fx": [0.0, -2e-3, 0.0],
            "wall_fy": 0.0,
            "wall_fz": [6e-3, 3e-3, 5e-3],
            "wall_cz": [0.0, 0.03, 0.0],
        }
    )
    rows["fz"] = [0.0, 0.0, 1e-3]  # the corner bead's unstored side contact holds 1e-3 N more up
    p = bed_stress_profile(
        rows, bead_radius_m=r, container_radius_m=0.01, g_m_s2=g, wall_friction=0.5
    )
    s = p.summary
    assert s["weight_N"] == pytest.approx(3e-2) and s["floor_N"] == pytest.approx(11e-3)
    assert s["side_stored_N"] == pytest.approx(3e-3)
    assert s["side_N"] == pytest.approx(3.1e-2 - 11e-3)
    assert s["side_corner_N"] == pytest.approx(3.1e-2 - 11e-3 - 3e-3)
    wall_area = 2 * np.pi * 0.01 * p.summary["bin_m"]
    assert p.table["sigma_wall_Pa"].sum() * wall_area == pytest.approx(2e-3)


# ------------------------------------------------------------------ real ci runs


SCENE = ROOT / "tests" / "data" / "scenes" / "stress-bed.toml"
RUNS = {
    "plain": [],
    "stress": STRESS,
    # frictionless walls: the bed slides down them as it re-equilibrates: time to stop
    "frictionless": STRESS + ["material.wall_friction=0.0", "settle.equilibrate_time_s=0.1"],
    "loaded": STRESS + LOAD + SURFACE,
}


@pytest.fixture(scope="module")
def release_runs(tmp_path_factory):
    """A small analogue of the study's scene (1300 beads) run plainly and with the steps at release,
    every run on the same bed."""
    runs = {}
    for name, sets in RUNS.items():
        out = tmp_path_factory.mktemp(f"stress-bed-{name}") / "run"
        args = ["run", SCENE, "--json", "--no-progress", "-o", out]
        for s in sets:
            args += ["--set", s]
        p = sinkdem(*args)
        assert p.returncode == 0, p.stderr + p.stdout
        runs[name] = (out, read_result(out).to_dict())  # result.json's flat view
    return runs


@pytest.mark.engine
def test_the_snapshot_is_the_bed_the_intruder_is_released_into(release_runs):
    """With the stress snapshot the intruder is released from the same height into the same bed: the
    two trajectories agree to round-off until the sink's own chaos amplifies it (the snapshot's
    extra `run 0` re-sorts the atoms, which changes the order of the force sums in the last
    digit)."""
    (d0, r0), (d1, r1) = release_runs["plain"], release_runs["stress"]
    assert r1["release_height_m"] == r0["release_height_m"]
    t0, t1 = pd.read_csv(d0 / "trajectory.csv"), pd.read_csv(d1 / "trajectory.csv")
    early = t0["z_m"] < 1e-3  # the first millimetre
    assert early.sum() > 20
    assert np.abs(t0["z_m"][early] - t1["z_m"][early]).max() < 1e-10
    # the plain run's surface is from its bed.data (as packed), the snapshot's from the bed as
    # released
    assert r0["surface_source"] == "bed.data" and r1["surface_source"] == "release"
    r_bead = S.load_scene(str(SCENE)).bead.radius_m
    assert abs(r1["surface_height_m"] - r0["surface_height_m"]) < 0.5 * r_bead
    assert r1["z_sink_surface_m"] == pytest.approx(r1["z_sink_m"] - r1["release_offset_m"])
    assert np.allclose(t1["z_surface_m"], t1["z_m"] - r1["release_offset_m"])
    assert (d1 / "stress_profile.png").stat().st_size > 10_000
    assert (d1 / "stress_profile.csv").exists()


@pytest.mark.engine
@pytest.mark.parametrize("name", ["stress", "frictionless", "loaded"])
def test_floor_and_wall_carry_the_beads_weight_and_the_stresses_balance_it(release_runs, name):
    sp = release_runs[name][1]["stress_profile"]
    w = sp["weight_N"]
    mass = read_release_beads(release_runs[name][0])["mass"].sum()
    assert sp["weight_N"] == pytest.approx(mass * 9.80665)
    assert abs(sp["net_force_N"]) < 0.01 * w  # the bed is at rest
    if sp["wall_friction"] == 0:  # no corner is missed: the wall contacts balance the total forces
        assert sp["floor_N"] + sp["side_stored_N"] == pytest.approx(w + sp["net_force_N"], rel=1e-6)
    assert abs(sp["side_corner_N"]) < 0.15 * w  # the corner's side contacts: bottom layer only
    # stress/atom against the weight of the layers above minus the wall's shear
    assert sp["stress_balance_ratio"] == pytest.approx(1.0, abs=0.03)


@pytest.mark.engine
def test_frictionless_walls_leave_a_hydrostatic_bed(release_runs):
    sp = release_runs["frictionless"][1]["stress_profile"]
    assert sp["wall_friction"] == 0.0
    assert sp["floor_over_weight"] == pytest.approx(1.0, abs=0.01)
    assert abs(sp["side_over_weight"]) < 0.01
    assert sp["hydrostatic_ratio_core"] == pytest.approx(1.0, abs=0.05)
    assert sp["janssen_core"]["K"] is None  # no wall friction, no Janssen K


@pytest.mark.engine
def test_loaded_walls_carry_the_weight_the_plain_bed_leaves_on_the_floor(release_runs):
    plain, loaded = release_runs["stress"][1], release_runs["loaded"][1]
    sp0, sp1 = plain["stress_profile"], loaded["stress_profile"]
    assert sp1["side_over_weight"] > 0.15
    assert sp1["side_over_weight"] > sp0["side_over_weight"] + 0.1
    assert sp1["janssen_section"]["K"] > 0 and sp1["mu_wall_mobilized"] > 0
    assert sp1["hydrostatic_ratio_core"] < 1.0
    # the same bed: the packing moved by its elastic strain only
    assert sp1["packing_volume"] == pytest.approx(sp0["packing_volume"], abs=0.005)
    assert loaded["bed_key"] == plain["bed_key"] and loaded["status"] == "ok"


@pytest.mark.engine
def test_surface_release_puts_the_lowest_point_at_the_local_surface(release_runs):
    d, res = release_runs["loaded"]
    line = surface_line((d / "log.sink").read_text())
    beads = read_release_beads(d)
    scene = S.load_scene(str(SCENE))
    h, n = envelope_mean_m(
        beads[["x", "y", "z"]].to_numpy(), scene.bead.radius_m, scene.intruder.radius_m
    )
    assert line.surface_m == pytest.approx(h, abs=1e-9)  # the deck's rule: analysis/surface.py
    assert line.points == n > 10
    assert res["surface_height_m"] == line.surface_m and res["surface_source"] == "release"
    assert res["release_offset_m"] == pytest.approx(0.0, abs=1e-12)
    assert res["release_height_m"] == pytest.approx(line.surface_m + 0.0075, abs=1e-12)
    assert res["release_beads_removed"] == line.beads_removed >= 0
    assert res["z_sink_surface_m"] == pytest.approx(res["z_sink_m"])


@pytest.mark.engine
def test_sinkdem_stress_draws_the_runs_and_refuses_a_run_without_a_snapshot(release_runs, tmp_path):
    (d0, _), (d1, r1), (d2, r2) = (release_runs[k] for k in ("plain", "stress", "loaded"))
    p = sinkdem("stress", d0)
    assert p.returncode == 2 and "dump.release.gz" in p.stderr
    fig = tmp_path / "profiles.png"
    p = sinkdem("stress", d1, d2, "--label", "as packed", "--label", "loaded", "-o", fig, "--json")
    assert p.returncode == 0, p.stderr
    rows = json.loads(p.stdout)
    assert [r["label"] for r in rows] == ["as packed", "loaded"]
    for row, res in zip(rows, (r1, r2)):  # analysed again: the numbers of the run's own result
        assert row["side_over_weight"] == pytest.approx(res["stress_profile"]["side_over_weight"])
    assert fig.stat().st_size > 10_000


@pytest.mark.engine
def test_a_run_made_before_the_surface_keys_gets_them_from_its_bed_data(release_runs, tmp_path):
    """A campaign's results.csv fills the surface keys of a run whose result.json predates them
    (the study's seed-1 1 g run) from the run folder's bed.data: the values the run measured
    itself."""
    import json
    import shutil

    from orchestrator.campaign.results import collect

    d0, r0 = release_runs["plain"]
    rid = "0123456789abcdef"
    run = tmp_path / "runs" / rid
    shutil.copytree(d0, run)
    res = json.loads((run / "result.json").read_text())
    keys = ("surface_height_m", "surface_source", "release_offset_m", "z_sink_surface_m")
    found = [k for k in keys if _drop_key(res, k)]
    assert found == list(keys)  # the run had each of them, now gone as in an earlier run
    (run / "result.json").write_text(json.dumps(res))
    (tmp_path / "campaign.json").write_text(
        json.dumps({"name": "old", "scene": "x", "backend": "lammps", "runs": [
            {"run_id": rid, "sweep": {}}]})
    )  # fmt: skip
    row = collect(tmp_path).iloc[0]
    assert row["surface_source"] == "bed.data"
    for k in ("surface_height_m", "release_offset_m", "z_sink_surface_m"):
        assert row[k] == pytest.approx(r0[k], abs=1e-9), k
    (run / "bed.data").unlink()  # without the bed the row stays as the run wrote it
    assert "release_offset_m" not in collect(tmp_path)


def _drop_key(d: dict, key: str) -> bool:
    """Remove key wherever it sits in result.json's groups; whether it was there."""
    hit = d.pop(key, None) is not None
    for v in d.values():
        if isinstance(v, dict):
            hit = _drop_key(v, key) or hit
    return hit
