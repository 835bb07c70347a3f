"""Sink-only contact variants (material.wall_friction, material.tangential_model): the bed is the
same bed, the sink deck changes, and the engine accepts it."""

import json

import pytest

from helpers import sinkdem
from orchestrator import scene as S
from orchestrator.core.errors import RenderError
from orchestrator.decks.render import render_scene
from orchestrator.decks.variables import deck_context
from orchestrator.scene.numbers import linear_tangential_N_m

VARIANTS = ["material.wall_friction=0", "material.tangential_model=linear_history"]


def test_variants_keep_the_bed_and_change_the_sink_deck():
    base = S.load_scene("ci")
    for v in VARIANTS:
        s = S.load_scene("ci", sets=[v])
        assert S.bed_key(s) == S.bed_key(base)
        assert S.spec_hash(s) != S.spec_hash(base)
        assert render_scene(s, "bed").text == render_scene(base, "bed").text
    wall = render_scene(S.load_scene("ci", sets=VARIANTS[:1]), "sink").text
    assert (
        "region container" in wall.split("unfix           walls", 1)[1] and " 0.0 damping" in wall
    )
    lin = render_scene(S.load_scene("ci", sets=VARIANTS[1:]), "sink").text
    assert (
        "tangential linear_history" in lin and "tangential mindlin" in lin
    )  # bed-deck walls, then replaced
    assert "sink only" not in render_scene(base, "sink").text
    assert "wall_friction" not in json.dumps(S.scene_dict(base))  # hash-stable dump


def test_linear_tangential_stiffness_is_mindlin_at_a_typical_contact():
    s = S.load_scene("paper-fast")
    ctx = deck_context(s, "sink")
    k = linear_tangential_N_m(s)
    # F = kn sqrt(R/2) delta^1.5 under rho phi g (H/2) (2r)^2; k = kt sqrt(R/2 delta)
    r = 0.0025
    f = 14.0 * 0.62 * 9.80665 * 0.13 * (2 * r) ** 2
    delta = (f / (ctx["kn_Pa"] * (r / 2) ** 0.5)) ** (2 / 3)
    assert k == pytest.approx(ctx["kt_Pa"] * (r / 2 * delta) ** 0.5, rel=1e-12)
    assert 1.0 < k < 100.0


def test_variants_refused_on_liggghts():
    for v in VARIANTS:
        with pytest.raises(RenderError, match="lammps backend only"):
            render_scene(S.load_scene("ci", sets=[v]), "sink", "liggghts")


@pytest.mark.engine
def test_variant_run_ends_ok(tmp_path):
    p = sinkdem(
        "run",
        "ci",
        "--g-eff",
        "jupiter",
        *[a for v in VARIANTS for a in ("--set", v)],
        "--json",
        "--no-progress",
        "-o",
        tmp_path / "run",
    )
    assert p.returncode == 0, p.stderr
    res = json.loads(p.stdout)
    assert res["status"] == "ok" and res["z_sink_m"] > 0
    assert "tangential linear_history" in (tmp_path / "run" / "sink.in").read_text()


def test_a_blow_up_says_where_the_intruder_was(tmp_path):
    """The full-scale run at phi = 0.585 stopped on the overlap guard 26 cm deep, 8.8 mm above the
    floor at 0.70 m/s: the error says so (it used to name only the timestep)."""
    import pandas as pd
    from orchestrator import scene as S
    from orchestrator.core.errors import RunFailed
    from orchestrator.run.sink import _check_trajectory

    traj = pd.DataFrame(
        {"t_s": [0.0, 0.3139], "z_m": [0.0, 0.2603], "v_m_s": [0.0, 0.7018], "a_m_s2": [9.8, -11.2]}
    )
    scene = S.load_scene("ci")
    with pytest.raises(RunFailed) as raised:  # the sink stage raises it; the runner records it
        _check_trajectory(
            scene, S.Derived.of(scene), tmp_path, traj, 4, "guard_overlap", {"steps": 10}
        )
    out = raised.value.record()
    assert out["stop_reason"] == "blow-up" and out["blowup_guard"] == "guard_overlap"
    assert out["status"] == "failed" and out["stage"] == "sink" and out["steps"] == 10
    assert "at t = 0.314 s, the intruder 26 cm deep at 0.7 m/s" in out["error"], out["error"]
