"""Beds packed to a target packing fraction (settle.protocol = "target"), on tiny real LAMMPS beds.

The tiny scene is the quick preset's container (radius 16 r) 16 r deep, about 1900 beads, packed
soft (E = 1e5 Pa) so that an attempt takes seconds, to a target by solid volume in the core (the
quick preset's settle.packing_measure), the first friction from the search's prior. Its densest bed
(settling friction 0) is about 0.59 by centre count but above 0.62 by volume (docs/scenes.md).
"""

import json

import pytest

from helpers import sinkdem
from orchestrator import scene as S
from orchestrator.run.beds import _load, ensure_bed
from orchestrator.core.errors import PackingError
from orchestrator.run.runner import RunOptions, run_scene

pytestmark = pytest.mark.engine

TINY = {
    "base": "quick",
    "name": "tiny-target",
    "container": {"bed_depth_m": 0.04},
    "settle": {"protocol": "target", "youngs_modulus_Pa": 1.0e5, "friction": None},
}


def tiny(target: float, **settle) -> S.Scene:
    d = json.loads(json.dumps(TINY))
    d["container"]["packing_fraction"] = target
    d["settle"].update(settle)
    return S.load_scene(d)


@pytest.fixture(scope="module")
def module_cache(tmp_path_factory):
    return tmp_path_factory.mktemp("target-beds")


@pytest.mark.parametrize("target", [0.58, 0.60, 0.62])
def test_target_packing_is_reached(target, module_cache):
    tmp_path = module_cache
    attempts = []
    bed = ensure_bed(
        S.Target.of(tiny(target)),
        cache_dir=tmp_path,
        on_attempt=lambda n, mu: attempts.append((n, mu)),
    )
    assert abs(bed.packing_fraction - target) <= 0.02, bed.attempts
    assert bed.packing_measure == "volume" and bed.packing_fraction == bed.packing_fraction_volume
    # the centre count of the same core reads lower next to the ordered wall (both are recorded)
    assert bed.packing_fraction_centres < bed.packing_fraction_volume
    assert bed.protocol == "target" and bed.target_packing_fraction == target
    assert bed.settle_friction == bed.attempts[-1]["friction"]
    assert [n for n, _ in attempts] == list(range(1, len(attempts) + 1))
    meta = json.loads((tmp_path / bed.key / "bed.json").read_text())
    assert meta["target_packing_fraction"] == target and meta["attempts"]
    assert (tmp_path / bed.key / "attempt-1" / "log.bed").exists()
    # the cached bed is reused, not packed again
    assert ensure_bed(S.Target.of(tiny(target)), cache_dir=tmp_path).reused


def test_soft_bed_is_still_when_the_intruder_is_released(module_cache, tmp_path):
    """The bed packed at E = 1e5 Pa is stiffened to the sink's 1e6 Pa: without the damped
    re-equilibration it is released agitated (about 300x the settled kinetic energy)."""
    scene = S.load_scene(tiny(0.58).model_dump(mode="json"), sets=["g_eff=jupiter"])
    res = run_scene(
        S.Target.of(scene),
        RunOptions(run_dir=tmp_path / "run", bed_cache=module_cache, progress=False),
    ).to_dict()
    assert res["bed_reused"] and res["status"] == "ok", res.get("error")
    threshold = (
        scene.settle.ke_per_bead_threshold
        * S.bead_mass_kg(scene)
        * scene.g_eff_m_s2
        * scene.bead.radius_m
    )
    assert res["bed_ke_per_bead_at_release_J"] < threshold
    assert "fix             quench all viscous" in (tmp_path / "run" / "sink.in").read_text()
    assert res["packing_target"] == 0.58 and res["packing_protocol"] == "target"
    assert (
        res["packing_measure"] == "volume"
        and res["packing_fraction"] == res["packing_fraction_volume"]
    )


def test_unreachable_target_fails_with_the_achieved_and_closest_value(tmp_path):
    with pytest.raises(PackingError) as exc:
        ensure_bed(S.Target.of(tiny(0.70)), cache_dir=tmp_path)
    msg = str(exc.value)
    assert (
        "container.packing_fraction = 0.7" in msg
        and "achieved" in msg
        and "closest reachable" in msg
    )
    assert exc.value.achieved is not None and exc.value.achieved < 0.66
    # the prior's first friction for 0.70 is 0, the densest end: one bed shows it out of reach
    assert "(no settling friction from 0 to 1 reaches it, 1 attempt(s))" in msg
    assert f"reachable: at most {exc.value.achieved:.4f}" in msg
    assert exc.value.reachable == (exc.value.achieved, exc.value.achieved)
    assert not any(p.name.startswith(".") and "tmp" in p.name for p in tmp_path.iterdir())
    assert not any((p / "bed.json").exists() for p in tmp_path.iterdir() if p.is_dir())


def test_unreachable_target_exits_1_from_the_cli(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text(
        'base = "quick"\nname = "tiny-unreachable"\n[container]\nbed_depth_m = 0.04\n'
        'packing_fraction = 0.70\n[settle]\nprotocol = "target"\nyoungs_modulus_Pa = 1.0e5\n'
    )
    proc = sinkdem("run", f, "--no-progress", "--json", "-o", tmp_path / "run")
    assert proc.returncode == 1, proc.stderr
    res = json.loads((tmp_path / "run" / "result.json").read_text())
    assert res["status"] == "failed" and res["stage"] == "bed"
    assert "closest reachable" in res["message"] and "achieved" in res["message"]


def test_bed_key_carries_target_and_protocol():
    a = tiny(0.58)
    assert S.bed_key(a) != S.bed_key(tiny(0.60))  # another target
    poured = S.load_scene(
        {
            **json.loads(json.dumps(TINY)),
            "settle": {"protocol": "poured", "youngs_modulus_Pa": 1.0e5},
        },
        sets=["container.packing_fraction=0.58"],
    )
    assert S.bed_key(a) != S.bed_key(poured)  # another protocol
    assert S.bed_key(a) != S.bed_key(tiny(0.58, target_tolerance=0.01))
    assert S.bed_key(a) != S.bed_key(tiny(0.58, packing_measure="centres"))  # another measure
    # a poured bed is the same bed whichever measure reports it
    assert S.bed_key(poured) == S.bed_key(
        S.load_scene(poured.model_dump(mode="json"), sets=['settle.packing_measure="centres"'])
    )
    # the bed's own E: the sink's E and dt do not shape it
    assert S.bed_key(a) == S.bed_key(
        S.load_scene(
            a.model_dump(mode="json"),
            sets=["material.youngs_modulus_Pa=3e6", "numerics.timestep_s=1e-6"],
        )
    )
    own = tiny(0.58, timestep_rayleigh_fraction=0.3)
    assert S.bed_key(own) == S.bed_key(
        S.load_scene(own.model_dump(mode="json"), sets=["numerics.timestep_rayleigh_fraction=0.2"])
    )
    assert S.bed_key(a) != S.bed_key(tiny(0.58, youngs_modulus_Pa=3e5))


def test_bed_json_of_an_earlier_version_loads(tmp_path):
    old = {
        "key": "k",
        "backend": "lammps",
        "path": "x",
        "bead_count": 10,
        "settle_steps": 5,
        "ke_per_bead_J": 1e-12,
        "wall_s": 1.0,
        "engine_version": "v",
        "particle_steps_per_s": 1.0,
        "surface_height_m": 0.01,
        "packing_fraction": 0.55,
        "settle_gravity_m_s2": 9.8,
    }
    (tmp_path / "bed.json").write_text(json.dumps(old))
    info = _load(tmp_path / "bed.json", reused=True)
    assert (
        info.protocol == "poured" and info.target_packing_fraction is None and info.attempts == []
    )


class _Stop(Exception):
    pass


def test_a_stopped_search_continues_from_its_attempts(tmp_path):
    """A target search stopped between attempts (here by an exception from the attempt callback; a
    SIGKILL leaves the same files) keeps what it measured: started again it packs attempt 2, not
    attempt 1 again, and its error or bed names both."""
    scene = tiny(0.62, friction=0.05, target_tolerance=0.001, max_attempts=2)

    def stop_at_2(n, mu):
        if n == 2:
            raise _Stop()

    with pytest.raises(_Stop):
        ensure_bed(S.Target.of(scene), cache_dir=tmp_path, on_attempt=stop_at_2)
    key = S.bed_key(scene)
    saved = json.loads((tmp_path / f".{key}.attempts" / "attempt-1" / "attempt.json").read_text())
    assert saved["friction"] == 0.05
    seen = []
    # attempt 2 may land within the 0.001 (it did once: 0.6204) or not: either way it is attempt 2
    try:
        bed = ensure_bed(
            S.Target.of(scene), cache_dir=tmp_path, on_attempt=lambda n, mu: seen.append(n)
        )
        assert [a["friction"] for a in bed.attempts][0] == 0.05 and len(bed.attempts) >= 2
        assert (tmp_path / key / "attempt-1" / "log.bed").exists() and (
            tmp_path / key / "attempt-2"
        ).exists()
    except PackingError as exc:
        assert "mu 0.05 -> " in str(exc) and "2 attempts (settle.max_attempts) used" in str(exc)
    assert seen == [2]
    assert not (tmp_path / f".{key}.attempts").exists()
