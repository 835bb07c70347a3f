"""The `fast` bed protocol (settle.protocol = "fast"): a dense start and a friction predicted from
the scene (scene/fast_bed.py, run/fast_packing.py, templates/lammps/bed_fast.in.j2).

The engine tests pack the tiny scene of test_packing_target.py (the quick container 16 r deep, soft
E = 1e5 Pa, about 1900 beads, the target by solid volume) with real LAMMPS.
"""

import importlib.util
import json
import math
import re

import pytest

from orchestrator import scene as S
from orchestrator.core.errors import RenderError
from orchestrator.decks.render import render_scene
from orchestrator.readers.datafile import read_atoms
from orchestrator.run import fast_packing as F
from orchestrator.run.beds import ensure_bed
from orchestrator.run.packing import Attempt
from orchestrator.scene.fast_bed import START_PACKING_FRACTION, fast_bed_numbers

from helpers import ROOT

TINY = {
    "base": "quick",
    "name": "tiny-fast",
    "container": {"bed_depth_m": 0.04, "packing_fraction": 0.6},
    "settle": {"protocol": "fast", "youngs_modulus_Pa": 1.0e5, "friction": None},
}


def tiny(**settle) -> S.Scene:
    d = json.loads(json.dumps(TINY))
    d["settle"].update(settle)
    return S.load_scene(d)


def test_curve_inverts_and_interpolates_between_calibrated_sizes():
    c = F.Curve(0.05, 0.58, 0.05, 0.1)
    for mu in (0.0, 0.05, 0.3):
        assert c.mu(c.phi(mu)) == pytest.approx(mu, abs=1e-12)
    assert c.mu(0.64) == 0.0 and c.mu(0.5) == F.MU_MAX
    rows = sorted(
        (r for r in F.calibration()["curves"] if r["measure"] == "volume"),
        key=lambda r: r["r_over_lambda"],
    )
    a, b = rows[0], rows[1]
    mid = F.curve_for(0.5 * (a["r_over_lambda"] + b["r_over_lambda"]), "volume")
    assert mid.loose == pytest.approx(0.5 * (a["loose"] + b["loose"]))
    assert F.curve_for(0.0, "volume").loose == a["loose"]  # outside the table: the nearest size
    assert F.curve_for(1.0, "volume").loose == rows[-1]["loose"]


def test_a_miss_is_followed_along_the_curve_shifted_through_it():
    scene = tiny(target_tolerance=0.005)
    c = F.scene_curve(scene)
    mu0 = F.predicted_friction(scene)
    assert c.phi(mu0) == pytest.approx(0.6, abs=1e-3)
    # the bed came out 0.01 too loose: the next friction is where the shifted curve meets 0.6
    v = F.next_friction(scene, [Attempt(mu0, c.phi(mu0) - 0.01)])
    assert not v.done and v.next_friction < mu0
    assert c.phi(v.next_friction) - 0.01 == pytest.approx(0.6, abs=1e-3)
    # within tolerance: accepted at once
    assert F.next_friction(scene, [Attempt(mu0, 0.603)]).accepted == Attempt(mu0, 0.603)


def test_the_start_lattice_holds_the_scenes_beads_without_overlap():
    paper = S.load_scene(
        str(ROOT / "examples/scenes/paper-fast-v1.toml"), sets=["settle.protocol=fast"]
    )
    for scene in (tiny(), paper):
        f = fast_bed_numbers(scene)
        assert f.layers * f.per_layer - f.extra_beads == S.lattice_fill(scene).count
        assert 0 <= f.extra_beads < f.per_layer
        assert f.spacing_m - 2 * f.jitter_m > 2 * scene.bead.radius_m
        phi_0 = 4 / 3 * math.pi * scene.bead.radius_m**3 / f.spacing_m**3
        assert phi_0 == pytest.approx(START_PACKING_FRACTION)
        assert f.insert_height_m < S.lattice_fill(scene).height_m  # shorter than the poured column


def test_only_a_fast_scene_renders_the_fast_deck_and_only_on_lammps():
    text = render_scene(tiny(), "bed").text
    assert "fast bed deck" in text and "delete_atoms    random count" in text
    assert "fast bed deck" not in render_scene(tiny(protocol="target"), "bed").text
    with pytest.raises(RenderError, match="settle.protocol = 'fast'"):
        render_scene(tiny(), "bed", "liggghts")
    assert S.bed_key(tiny()) != S.bed_key(tiny(protocol="target"))


@pytest.mark.engine
def test_fast_bed_reaches_its_target_at_rest(tmp_path):
    scene = tiny()
    attempts = []
    bed = ensure_bed(
        S.Target.of(scene), cache_dir=tmp_path, on_attempt=lambda n, mu: attempts.append(mu)
    )
    assert attempts[0] == F.predicted_friction(scene)
    assert bed.protocol == "fast" and bed.target_packing_fraction == 0.6
    assert abs(bed.packing_fraction_volume - 0.6) <= scene.settle.target_tolerance, bed.attempts
    # at rest by the scene's own rule: mean KE per bead below threshold m_b g r (the engine's log)
    m_b = 4 / 3 * math.pi * scene.bead.radius_m**3 * scene.bead.density_kg_m3
    threshold_J = scene.settle.ke_per_bead_threshold * m_b * 9.80665 * scene.bead.radius_m
    log = (tmp_path / bed.key / "log.bed").read_text()
    m = re.search(r"SINKDEM_SETTLE steps (\d+) ke_per_bead (\S+) settled 1", log)
    assert m and float(m.group(2)) < threshold_J and bed.ke_per_bead_J < threshold_J
    # the beads of the scene, poured from the dense lattice
    atoms = read_atoms(tmp_path / bed.key / "bed.data")
    assert (atoms.type == 1).sum() == S.lattice_fill(scene).count == bed.bead_count
    deck = (tmp_path / bed.key / "bed.in").read_text()
    assert "lattice         sc %r" % fast_bed_numbers(scene).spacing_m in deck


def _bench_bed():
    spec = importlib.util.spec_from_file_location("bench_bed", ROOT / "bench" / "bench_bed.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_bench_bed_sizes_and_routes():
    """bench/bench_bed.py's three sizes are the sizes it says (quick, about 5e4, 1.75e5 beads) and
    its two routes differ only in the protocol."""
    bench = _bench_bed()
    counts = {size: S.lattice_fill(bench.scene_of(size, "fast", [])).count for size in bench.SIZES}
    assert counts["quick"] == 2880 and 4.5e4 < counts["mid"] < 5.5e4 and counts["full"] == 175440
    a, b = (bench.scene_of("mid", r, []) for r in ("target", "fast"))
    assert (a.settle.protocol, b.settle.protocol) == ("target", "fast")
    assert a.model_dump(exclude={"settle"}) == b.model_dump(exclude={"settle"})
    row = {
        "size": "quick",
        "route": "fast",
        "beads": 2880,
        "attempts": 1,
        "frictions": [0.18],
        "settle_steps": [17985],
        "engine_wall_s": 107.8,
        "total_wall_s": 108.0,
        "packing_fraction": 0.5977,
        "measure": "volume",
        "packing_error": -0.0023,
        "at_rest": True,
    }
    assert bench.table([row]).splitlines()[-1] == (
        "| quick | fast | 2880 | 1 (0.18) | 17985 | 107.8 | 108.0 | 0.5977 (volume) | -0.0023 | "
        "yes |"
    )
