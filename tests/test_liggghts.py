"""The LIGGGHTS backend (Debian's liggghts 3.8.0): real runs of the collision, bed and sink decks.

Engine tests skip only when the binary is missing and the environment variable CI is unset;
with CI set a missing LIGGGHTS is a failure. The pure tests below them check the rendered decks
and the contact formulas against the LIGGGHTS source without running the engine.
"""

from __future__ import annotations

import json
import math
import os
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from orchestrator import scene as S
from orchestrator.engines.liggghts.contact import liggghts_ratios
from orchestrator.checks.collide import run_collision
from orchestrator.readers.datafile import read_atoms
from orchestrator.engines.liggghts.process import LIGGGHTS_INSTALL_HINT, Liggghts, liggghts_path
from orchestrator.engines.registry import get_engine
from orchestrator.engines.liggghts.context import beta_of_restitution, restitution_of_hertz_damping
from orchestrator.decks.render import list_templates, render_deck, render_scene
from orchestrator.decks.variables import VAR_NAMES, deck_context, lattice_fill


TIMESTEP_RE = re.compile(
    r"^SINKDEM_TIMESTEP (\w+) step (\d+) rayleigh_fraction (\S+) "
    r"hertz_fraction (\S+) skin_fraction (\S+)$",
    re.M,
)


def require_liggghts() -> str:
    """The LIGGGHTS binary, or skip (no binary, CI unset) / fail (no binary, CI set)."""
    liggghts_path.cache_clear()
    path = liggghts_path()
    if path is None:
        reason = f"LIGGGHTS binary not found: {LIGGGHTS_INSTALL_HINT}"
        if os.environ.get("CI"):
            pytest.fail(f"CI is set, so a missing engine is an error. {reason}")
        print(f"skipping: {reason} (set CI=1 to make this a failure)")
        pytest.skip(f"{reason} (set CI=1 to make this a failure)")
    return path


@pytest.fixture(scope="module")
def liggghts():
    return require_liggghts()


@pytest.fixture(scope="module")
def ci_liggghts(liggghts, ci_run):
    """`sinkdem run ci --backend liggghts --g-eff earth --json` (real LIGGGHTS), once per
    session."""
    return ci_run("earth", backend="liggghts")


# ---------------------------------------------------------------- real LIGGGHTS runs


@pytest.mark.engine
@pytest.mark.liggghts
@pytest.mark.parametrize("speed", [0.1, 1.0])
def test_restitution_is_0_2_bead_bead_and_bead_wall(liggghts, speed, tmp_path):
    c = run_collision(S.load_scene("ci"), speed, tmp_path, backend="liggghts")
    assert c.restitution_pair == pytest.approx(0.200, abs=0.002)
    assert c.restitution_wall == pytest.approx(0.200, abs=0.002)
    # honest: the engine is given the asked restitution itself, no calibrated stand-in
    log = (tmp_path / "log.collide").read_text()
    assert "coefficientRestitution peratomtypepair 2 0.2 0.2 0.2 0.2" in log
    assert "LIGGGHTS-PUBLIC 3.8.0" in log.splitlines()[0]


@pytest.mark.engine
@pytest.mark.liggghts
def test_restitution_holds_for_another_e_and_a_soft_material(liggghts, tmp_path):
    """e = 0.5 with E = 1e6 Pa (below LIGGGHTS's 5e6 floor: the deck must say soft_particles
    yes)."""
    scene = S.load_scene("ci", sets=["material.restitution=0.5", "material.youngs_modulus_Pa=1e6"])
    c = run_collision(scene, 0.5, tmp_path, backend="liggghts")
    assert c.restitution_pair == pytest.approx(0.500, abs=0.003)
    assert c.restitution_wall == pytest.approx(0.500, abs=0.003)
    assert "soft_particles  yes" in (tmp_path / "collide.in").read_text()


@pytest.mark.engine
@pytest.mark.liggghts
def test_a_short_insertion_is_refused_with_an_error_line(liggghts, tmp_path):
    """insert/pack only warns when the region is too small; the deck turns it into an ERROR."""
    scene = S.load_scene("ci")
    ctx = deck_context(scene, "bed", backend="liggghts")
    ctx["liggghts_insert_height_m"] = ctx["liggghts_insert_bottom_m"] + 6 * scene.bead.radius_m
    (tmp_path / "bed.in").write_text(render_deck("bed", ctx, "liggghts").text)
    res = get_engine("liggghts").run(tmp_path / "bed.in", tmp_path, "log.bed", timeout_s=120)
    assert not res.ok
    assert res.error_line.startswith("ERROR: insert/pack placed "), res.error_line
    assert res.error_line.endswith(f"of {ctx['bead_count']} beads (raise the insertion column)")
    assert not (tmp_path / "bed.data").exists()


@pytest.mark.engine
@pytest.mark.liggghts
def test_ci_run_on_liggghts_at_earth_gravity(ci_liggghts):
    r, d = ci_liggghts["result"], ci_liggghts["dir"]
    scene = S.load_scene("ci")
    assert r["status"] == "ok", r
    assert r["backend"] == "liggghts" and r["stop_reason"] == "at rest"
    assert r["engine_version"].startswith("LIGGGHTS (Version LIGGGHTS-PUBLIC 3.8.0")
    for name in (
        "spec.json",
        "bed.in",
        "sink.in",
        "log.bed",
        "log.sink",
        "bed.data",
        "traj.raw",
        "trajectory.csv",
        "result.json",
    ):
        assert (d / name).is_file(), name
    spec = json.loads((d / "spec.json").read_text())
    assert any(
        t["name"] == "liggghts/contact.j2" and t["origin"] == "shipped" for t in spec["templates"]
    )
    # the bed: exactly the asked bead count, all inside the container, above the floor
    atoms = read_atoms(d / "bed.data")
    n = lattice_fill(scene).count
    assert len(atoms.id) == n == r["bead_count"] and r["particles"] == n + 1
    assert np.all(atoms.type == 1) and np.allclose(atoms.diameter_m, 2 * scene.bead.radius_m)
    rho = np.hypot(atoms.xyz_m[:, 0], atoms.xyz_m[:, 1])
    assert (
        rho.max() < scene.container.radius_m and atoms.xyz_m[:, 2].min() > 0.9 * scene.bead.radius_m
    )
    assert 0.5 < r["packing_fraction"] < 0.65
    # the trajectory: same format as the LAMMPS run, starting at the release row
    raw = np.loadtxt(d / "traj.raw", comments="#", ndmin=2)
    assert raw[0, 0] == 0 and raw[0, 1] == 0 and raw[0, 3] == 0
    assert raw[0, 4] == pytest.approx(
        -S.intruder_mass_kg(scene) * 9.80665, rel=1e-3
    )  # fz includes gravity
    traj = pd.read_csv(d / "trajectory.csv")
    # the depth trace from release, and from the bed's local surface (docs/release.md)
    assert list(traj.columns) == ["t_s", "z_m", "v_m_s", "a_m_s2", "z_surface_m"]
    assert np.allclose(traj["z_surface_m"], traj["z_m"] - r["release_offset_m"])
    assert (
        traj["t_s"].iloc[0] == 0 and traj["z_m"].iloc[0] == 0 and np.all(np.diff(traj["t_s"]) > 0)
    )
    tail = traj["z_m"].iloc[int(0.9 * len(traj)) :]
    assert r["z_sink_m"] > 0.005 and tail.max() - tail.min() < 0.01 * r["z_sink_m"]
    assert r["floor_gap_m"] > 2 * scene.intruder.radius_m
    assert 0.02 < r["t_sink_s"] < 1.0 and r["particle_steps_per_s"] > 1e5
    # what the engine really used
    kt_kn, gt_gn = liggghts_ratios(scene.material.poisson_ratio)
    assert r["effective_contact"]["kt_over_kn"] == pytest.approx(kt_kn)
    assert r["effective_contact"]["gammat_over_gamman"] == 0.0  # the shipped decks: damping off
    assert "tangential damping" not in ci_liggghts["stderr"]


@pytest.mark.engine
@pytest.mark.liggghts
def test_check_timestep_gran_fractions_are_in_the_logs(ci_liggghts):
    """LIGGGHTS's own Rayleigh estimate must agree with the scene's dt = 0.3 T_R."""
    d = ci_liggghts["dir"]
    scene = S.load_scene("ci")
    for log, phase in (("log.bed", "bed"), ("log.sink", "sink")):
        rows = TIMESTEP_RE.findall((d / log).read_text())
        assert [p for p, *_ in rows] == [phase], rows
        _, step, f_r, f_h, f_skin = rows[0]
        assert float(f_r) == pytest.approx(scene.numerics.timestep_rayleigh_fraction, rel=1e-6)
        assert 0 < float(f_h) < 0.1 and 0 < float(f_skin) < 0.5
    text = (d / "log.sink").read_text()
    assert "WARNING: time-step" not in text and "ERROR" not in text


@pytest.mark.engine
@pytest.mark.liggghts
def test_blow_up_guard_stops_the_sink_within_one_piece(ci_liggghts, tmp_path):
    """With an overlap limit no bed can meet, the guard (code 4) must stop the run after the
    first piece of guard_every_steps, long before the rest window."""
    import shutil

    ctx = deck_context(S.load_scene("ci"), "sink", backend="liggghts")
    ctx["max_overlap_fraction"] = 1e-9
    shutil.copy(ci_liggghts["dir"] / "bed.data", tmp_path / "bed.data")
    (tmp_path / "sink.in").write_text(render_deck("sink", ctx, "liggghts").text)
    res = get_engine("liggghts").run(tmp_path / "sink.in", tmp_path, "log.sink", timeout_s=300)
    assert res.ok, res.error_line
    end = re.findall(
        r"^SINKDEM_END step (\d+) t_rel \S+ stop_code (\S+)$", res.log_path.read_text(), re.M
    )
    assert end == [(str(ctx["guard_every_steps"]), "4")]
    assert ctx["guard_every_steps"] < ctx["rest_window_steps"]


@pytest.mark.engine
@pytest.mark.liggghts
def test_a_bed_packed_soft_is_quenched_and_released_on_liggghts(liggghts, tmp_path):
    """A bed packed at its own E (settle.youngs_modulus_Pa, as paper-fast's is) takes the sink
    deck's quench path: viscous damping while its overlaps relax to the sink's E, then the bed's KE
    is read for the release line. The first full-scale LIGGGHTS run stopped there on `$(c_ke:%.6e)`,
    a format LIGGGHTS 3.8 has not got."""
    from helpers import sinkdem

    p = sinkdem(
        "run",
        "ci",
        "--backend",
        "liggghts",
        "--set",
        "settle.youngs_modulus_Pa=2e6",
        "--json",
        "--no-progress",
        "-o",
        tmp_path / "run",
        timeout=900,
    )
    assert p.returncode == 0, p.stderr + p.stdout
    r = json.loads(p.stdout)
    assert r["status"] == "ok", r
    assert (
        r["bed_ke_per_bead_at_release_J"] is not None and r["bed_ke_per_bead_at_release_J"] >= 0.0
    )
    assert "fix             quench all viscous" in (tmp_path / "run" / "sink.in").read_text()


DAMPING_ON = (
    Path(__file__).resolve().parents[1]
    / "examples"
    / "templates"
    / "liggghts-tangential-damping-on"
)


@pytest.mark.engine
@pytest.mark.liggghts
def test_the_shipped_decks_bring_a_frictional_bed_and_its_intruder_to_rest(liggghts, tmp_path):
    """LIGGGHTS's Hertz model damps the tangential spring with gamma_t = 0.91 gamma_n by default. At
    dt = 0.3 T_R that keeps a bed poured at friction 0.5 moving: on this 1 360-bead bed its KE per
    bead stays at ~2e-4 m_b g r from step ~9 000 on, above the scene's 1e-4, and the bed never
    settles (the templates as shipped before, examples/templates/liggghts-tangential-damping-on).
    The shipped templates switch the damping off: the same bed settles, the intruder comes to rest,
    and nothing warns of the damping (docs/liggghts.md, "Tangential damping")."""
    from helpers import sinkdem

    root = Path(__file__).resolve().parents[1]
    scene = [
        str(root / "examples" / "scenes" / "paper-fast-v1.toml"),
        "--backend",
        "liggghts",
        "--set",
        "container.radius_m=0.03",
        "--set",
        "container.bed_depth_m=0.05",
        "--set",
        "intruder.radius_m=0.01",
        "--set",
        "intruder.density_kg_m3=210",
        "--set",
        "settle.protocol=poured",
        "--set",
        "settle.friction=0.5",
        "--set",
        "settle.max_time_s=0.8",
        "--set",
        "stop.max_time_s=0.6",
        "--json",
        "--no-progress",
    ]
    shipped = sinkdem("run", *scene, "-o", tmp_path / "shipped", timeout=900)
    r = json.loads(shipped.stdout)
    assert r["status"] == "ok" and r["stop_reason"] == "at rest" and r["particles"] == 1361, r
    assert r["floor_gap_m"] > 0.01 and 0.01 < r["z_sink_m"] < 0.04
    assert re.search(
        r"^SINKDEM_SETTLE steps \d+ ke_per_bead \S+ settled 1$",
        (tmp_path / "shipped" / "log.bed").read_text(),
        re.M,
    )
    assert (
        "tangential damping" not in shipped.stderr
        and r["effective_contact"]["gammat_over_gamman"] == 0.0
    )
    assert (tmp_path / "shipped" / "sink.in").read_text().count("tangential_damping off") == 3
    damped = sinkdem(
        "run",
        *scene,
        "--set",
        "stop.fixed_run=true",
        "--set",
        "stop.max_time_s=0.01",
        "--templates",
        DAMPING_ON,
        "-o",
        tmp_path / "damped",
        timeout=900,
    )
    r = json.loads(damped.stdout)
    assert r["status"] == "failed" and r["stage"] == "bed" and "did not settle" in r["error"], r
    assert "tangential damping (gamma_t = 0.91 gamma_n)" in damped.stderr


@pytest.mark.engine
@pytest.mark.liggghts
def test_a_liggghts_campaign_folder_made_before_keeps_its_runs(liggghts, tmp_path):
    """A LIGGGHTS campaign folder made with the templates as shipped before (damping on: the folder
    holds them byte for byte, so its run has the id it had then), started again with the shipped
    templates: a new id to run, and the finished run stays in runs/, named by `sinkdem status` and
    by the report as made by earlier templates."""
    from helpers import sinkdem
    from orchestrator.campaign.model import load_campaign, write_campaign_json

    (tmp_path / "c.toml").write_text(
        'name = "before"\nscene = "ci"\nbackend = "liggghts"\n[set]\n'
        '"container.radius_m" = 0.02\n"container.bed_depth_m" = 0.02\n'
        '[sweep]\ng_eff = ["earth"]\n'
    )
    out = tmp_path / "out"
    p = sinkdem(
        "campaign",
        tmp_path / "c.toml",
        "-o",
        out,
        "--templates",
        DAMPING_ON,
        "--no-progress",
        "--no-report",
        timeout=900,
    )
    assert p.returncode == 0, p.stderr
    old = load_campaign(tmp_path / "c.toml", templates=DAMPING_ON).runs[0].run_id
    new = load_campaign(tmp_path / "c.toml").runs[0].run_id
    assert old != new and (out / "runs" / old / "result.json").exists()
    write_campaign_json(
        load_campaign(tmp_path / "c.toml"), out
    )  # what `sinkdem campaign` does first
    st = json.loads(sinkdem("status", out, "--json").stdout)
    assert [r["run_id"] for r in st["runs"]] == [new] and st["pending"] == 1
    assert st["earlier_done"] == [old]
    assert [(r["run_id"], r["made_by"], r["status"]) for r in st["earlier"]] == [
        (old, "earlier templates", "ok")
    ]
    assert "made by earlier templates (not in this version)" in sinkdem("status", out).stdout
    assert sinkdem("report", out).returncode == 0
    report = (out / "report.md").read_text()
    assert "## Finished runs of an earlier version of this campaign" in report
    assert f"| {old} | liggghts | 9.807 | ok |" in report and "| earlier templates |" in report


# ---------------------------------------------------------------- no engine needed


@pytest.mark.liggghts
def test_the_version_probe_leaves_no_log_behind(liggghts, tmp_path, monkeypatch):
    """`liggghts -h` writes log.liggghts into the folder it is called from (the user's): the probe
    that names the engine in every result.json must not."""
    monkeypatch.chdir(tmp_path)
    assert Liggghts.version().startswith("LIGGGHTS (Version LIGGGHTS-PUBLIC 3.8.0")
    assert list(tmp_path.iterdir()) == []


def test_missing_binary_skips_locally_and_fails_in_ci(monkeypatch):
    monkeypatch.setenv("SINKDEM_LIGGGHTS", "/nonexistent/liggghts")
    try:
        monkeypatch.delenv("CI", raising=False)
        with pytest.raises(pytest.skip.Exception, match="LIGGGHTS binary not found"):
            require_liggghts()
        monkeypatch.setenv("CI", "true")
        with pytest.raises(pytest.fail.Exception, match="CI is set"):
            require_liggghts()
    finally:
        liggghts_path.cache_clear()


@pytest.mark.liggghts
def test_engine_command_never_uses_screen_none(liggghts):
    """`-screen none` segfaults LIGGGHTS 3.8.0 in fix insert/pack (Region::reset_random)."""
    cmd = Liggghts().command("bed.in", "log.bed", 1, 1)
    assert cmd[cmd.index("-screen") + 1] == os.devnull
    assert cmd[:3] == [liggghts, "-in", "bed.in"]


def test_every_variable_a_liggghts_template_uses_is_declared():
    rows = [r for r in list_templates() if r["name"].startswith("liggghts/")]
    assert {r["name"] for r in rows} >= {
        f"liggghts/{n}.j2"
        for n in (
            "bed.in",
            "sink.in",
            "collide.in",
            "header",
            "box",
            "neighbor",
            "contact",
            "walls",
            "insertion",
            "gravity",
            "integrate",
            "intruder",
            "outputs",
            "stop",
        )
    }
    for r in rows:
        assert set(r["variables"]) <= VAR_NAMES, (r["name"], set(r["variables"]) - VAR_NAMES)
    s = S.load_scene("ci")
    for kind in ("bed", "sink", "collide"):
        assert set(deck_context(s, kind, backend="liggghts")) <= VAR_NAMES


def _is_prime(n: int) -> bool:
    return n > 1 and all(n % k for k in range(2, int(n**0.5) + 1))


def test_liggghts_decks_avoid_the_known_traps():
    s = S.load_scene("ci", g_eff="mars")
    bed = render_scene(s, "bed", "liggghts").text
    sink = render_scene(s, "sink", "liggghts").text
    for text in (bed, sink):
        commands = [ln for ln in text.splitlines() if ln and not ln.startswith("#")]
        assert [ln.split()[-1] for ln in commands if ln.startswith("neighbor ")] == ["bin"]
        assert not any("multi" in ln for ln in commands if ln.startswith(("neighbor", "comm")))
        assert not any(
            re.match(r"fix\s+\S+\s+\S+\s+halt\b", ln) for ln in commands
        )  # no fix halt in 3.8
        assert "soft_particles" not in text and "hard_particles" not in text  # E = 1e7 Pa
        assert (
            "wall/gran model hertz tangential history primitive type 1 zcylinder 0.025 0 0" in text
        )
        assert "wall/gran model hertz tangential history primitive type 1 zplane 0" in text
        assert "pair_style      gran model hertz tangential history" in text
        assert text.count("tangential_damping off") == 3  # the pair and both walls
    n = lattice_fill(s).count
    assert f"particles_in_region {n}" in bed and "write_data      bed.data" in bed
    assert (
        "gravity 9.80665" in bed
        and "fix             gravity all gravity 3.71 vector 0 0 -1" in sink
    )
    bed_commands = "\n".join(ln for ln in bed.splitlines() if not ln.startswith("#"))
    seeds = [
        int(x) for x in re.findall(r"(?:particletemplate/sphere|discrete|seed) (\d+)", bed_commands)
    ]
    assert len(seeds) == 3 and all(p > 10000 and _is_prime(p) for p in seeds)
    assert (
        "read_data       bed.data" in sink
        and "SINKDEM_END" in sink
        and "check/timestep/gran" in sink
    )
    # no `$(expr:%fmt)`: LIGGGHTS 3.8 stops on it ("Invalid syntax in variable formula"), in every
    # path of the decks: a bed packed at its own E, the paper's scene, a soft and a hard material
    for variant in (
        S.load_scene("ci", g_eff="mars"),
        S.load_scene("ci", sets=["settle.youngs_modulus_Pa=2e6"]),
        S.load_scene("paper-fast"),
        S.load_scene("ci", sets=["material.youngs_modulus_Pa=1e6"]),
    ):
        for kind in ("bed", "sink"):
            deck = render_scene(variant, kind, "liggghts").text
            assert not re.search(r"\$\([^)]*:%", deck), (
                variant.name,
                kind,
                re.findall(r"\$\([^)]*:%[^)]*\)", deck),
            )
    soft = render_scene(
        S.load_scene("ci", sets=["material.youngs_modulus_Pa=1e6"]), "sink", "liggghts"
    ).text
    assert "soft_particles  yes" in soft
    hard = render_scene(
        S.load_scene("ci", sets=["material.youngs_modulus_Pa=5e9"]), "sink", "liggghts"
    ).text
    assert "hard_particles  yes" in hard


@pytest.mark.parametrize("nu", [0.0, 0.25, 0.3, 0.45])
def test_liggghts_ratios_follow_its_hertz_source(nu):
    """normal_model_hertz.h / global_properties.cpp: kn = 4/3 Y* a, kt = 8 G* a, S_n = 2 Y* a,
    gamma ~ sqrt(S m*); Y* = 1/(2(1-nu^2)/E), G* = 1/(2 * 2(2-nu)(1+nu)/E) for one material."""
    E = 1e7
    y_eff = 1.0 / (2 * (1 - nu**2) / E)
    g_eff = 1.0 / (2 * 2 * (2 - nu) * (1 + nu) / E)
    kt_kn, gt_gn = liggghts_ratios(nu)
    assert kt_kn == pytest.approx((8 * g_eff) / (4 / 3 * y_eff), rel=1e-12)
    assert gt_gn == pytest.approx(math.sqrt((8 * g_eff) / (2 * y_eff)), rel=1e-12)


@pytest.mark.parametrize("e", [0.06, 0.2, 0.5, 0.9])
def test_hertz_damping_of_liggghts_gives_exactly_the_asked_restitution(e):
    """The dimensionless contact x'' = -x^1.5 - sqrt(5)|beta| x^0.25 x' returns e for beta(e)."""
    assert restitution_of_hertz_damping(beta_of_restitution(e)) == pytest.approx(e, abs=1e-5)


def test_a_frictional_liggghts_scene_above_the_damped_timestep_is_warned():
    """The trap of the full-scale LIGGGHTS run (its intruder crept to the floor) is named before a
    run with the templates as shipped before (damping on), and not when the scene or the shipped
    templates avoid it."""
    from orchestrator.engines.registry import engine_warnings

    root = Path(__file__).resolve().parents[1]
    path = root / "examples" / "scenes" / "paper-fast-v1.toml"

    def warned(*sets, templates=DAMPING_ON):
        scene = S.load_scene(path, sets=list(sets))
        return any(
            "tangential damping" in w
            for w in engine_warnings(S.Target.of(scene, "liggghts", templates))
        )

    assert warned()  # 0.3 T_R, friction 0.5
    assert not warned(templates=None)  # the shipped templates
    assert not warned(
        "numerics.timestep_rayleigh_fraction=0.15", "settle.timestep_rayleigh_fraction=0.15"
    )
    assert not warned(
        "numerics.timestep_rayleigh_fraction=0.15"
    )  # the bed takes the sink's fraction
    assert warned(
        "numerics.timestep_rayleigh_fraction=0.15", "settle.timestep_rayleigh_fraction=0.3"
    )
    assert not warned("material.friction=0", "settle.friction=0")
    assert not any(
        "tangential damping" in w
        for w in engine_warnings(S.Target.of(S.load_scene(path), "lammps"))
    )
    for preset in S.preset_names():  # every preset, as shipped
        assert not any(
            "tangential damping" in w
            for w in engine_warnings(S.Target.of(S.load_scene(preset), "liggghts"))
        )


def test_the_damping_the_templates_set_is_what_the_run_records():
    """A run with the shipped templates records gamma_t = 0 in result.json's effective_contact and
    its warning says so; with the templates as shipped before, LIGGGHTS's 0.91."""
    from orchestrator.engines.liggghts.contact import LIGGGHTS_GAMMAT_OVER_GAMMAN
    from orchestrator.engines.registry import engine_warnings
    from orchestrator.run.facts import effective_contact

    root = Path(__file__).resolve().parents[1]
    scene = S.load_scene(root / "examples" / "scenes" / "paper-fast-v1.toml")
    shipped = effective_contact(S.Target.of(scene, "liggghts"))
    damped = effective_contact(S.Target.of(scene, "liggghts", DAMPING_ON))
    assert damped["gammat_over_gamman"] == pytest.approx(0.9075, abs=1e-4)
    assert shipped["gammat_over_gamman"] == 0.0 and shipped["model"].endswith(
        "tangential_damping off"
    )
    # LAMMPS's tangential_law "liggghts"
    assert shipped["gammat_over_gamman"] == LIGGGHTS_GAMMAT_OVER_GAMMAN
    assert damped["kt_over_kn"] == shipped["kt_over_kn"]
    assert any("gamma_t = 0)" in w for w in engine_warnings(S.Target.of(scene, "liggghts")))


def test_a_campaign_names_the_damping_trap_once_before_it_runs():
    """`sinkdem estimate` (and `sinkdem campaign`, which shares the call) of a LIGGGHTS campaign
    print each engine warning once, whatever the number of runs; the undamped campaign has none."""
    from helpers import sinkdem

    root = Path(__file__).resolve().parents[1]
    p = sinkdem("estimate", root / "examples" / "paper_full_liggghts.toml", "--json")
    assert p.returncode == 0, p.stderr
    json.loads(p.stdout)  # the warnings stay off stdout
    assert p.stderr.count("tangential damping (gamma_t = 0.91 gamma_n)") == 1
    p = sinkdem("estimate", root / "examples" / "paper_full_liggghts_nodamp.toml")  # two runs
    assert p.returncode == 0, p.stderr
    assert "keeps frictional beds moving" not in p.stderr
    assert p.stderr.count("tangential_damping off (gamma_t = 0)") == 1


def test_the_templates_as_shipped_before_differ_by_the_damping_only():
    """examples/templates/liggghts-tangential-damping-on holds the contact.j2 and walls.j2 shipped
    before issue 26, byte for byte (so that the bed keys of LIGGGHTS runs made then are found):
    their commands are the shipped ones without `tangential_damping off`, and a change to the
    shipped commands must reach them."""
    root = Path(__file__).resolve().parents[1]
    for name in ("contact.j2", "walls.j2"):

        def commands(text):
            return [ln for ln in text.splitlines() if ln.strip() and not ln.startswith("#")]

        shipped = (root / "templates" / "liggghts" / name).read_text()
        before = commands((DAMPING_ON / "liggghts" / name).read_text())
        assert [ln.replace(" tangential_damping off", "") for ln in commands(shipped)] == before, (
            name
        )
        assert shipped.count("tangential_damping off") == (1 if name == "contact.j2" else 2)
        assert "tangential_damping" not in "\n".join(before)
    from orchestrator.campaign.model import load_campaign

    c = load_campaign(root / "examples" / "paper_full_liggghts.toml")
    assert (
        S.bed_key(c.runs[0].scene, c.backend, c.templates) == "95f56bc103b16d07"
    )  # its full-scale bed
