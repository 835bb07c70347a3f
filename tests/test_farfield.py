"""The far-field option: beads outside a radius (or below a height) frozen at release.

Frozen beads must not move at all while the intruder sinks (they are not integrated), the beads
inside must, and the intruder must sink as in a run without the option (here only to within a
loose bound: the ladder in docs/benchmarks.md measures the error on paired seeds).
"""

import json

import numpy as np
import pytest

from helpers import sinkdem
from orchestrator import scene as S
from orchestrator.core.errors import RenderError, SpecError
from orchestrator.readers.dump import iter_dump
from orchestrator.decks.render import render_scene

FF = [
    "farfield.frozen_outside_radius_m=0.0175",
    "farfield.frozen_below_m=0.006",
    "output.bed_dump_interval_s=0.05",
]


def test_farfield_deck_and_hash_stability():
    plain = S.load_scene("ci")
    ff = S.load_scene("ci", sets=FF[:2])
    assert "farfield" not in S.scene_dict(plain)  # old scenes keep their dump and hash
    assert S.spec_hash(ff) != S.spec_hash(plain)
    assert S.bed_key(ff) == S.bed_key(plain)  # the bed is the same bed
    deck = render_scene(ff, "sink").text
    assert "neigh_modify    exclude group frozen frozen" in deck
    assert "fix             integrate mobile nve/sphere" in deck
    assert "exclude group" not in render_scene(plain, "sink").text


def test_farfield_is_validated_and_refused_on_liggghts():
    with pytest.raises(SpecError) as exc:
        S.load_scene("ci", sets=["farfield.frozen_outside_radius_m=0.01"])
    assert "frozen_outside_radius_m" in str(exc.value) and "0.0175" in str(exc.value)
    with pytest.raises(SpecError) as exc:
        S.load_scene("ci", sets=["farfield.frozen_below_m=0.03"])
    assert "frozen_below_m" in str(exc.value)
    with pytest.raises(RenderError) as exc:
        render_scene(S.load_scene("ci", sets=FF[:2]), "sink", "liggghts")
    assert "lammps backend only" in str(exc.value)


@pytest.mark.engine
def test_frozen_beads_do_not_move_and_the_intruder_sinks(tmp_path, ci_run):
    proc = sinkdem(
        "run",
        "ci",
        *[a for s in FF for a in ("--set", s)],
        "--json",
        "--no-progress",
        "-o",
        tmp_path / "run",
    )
    assert proc.returncode == 0, proc.stderr
    res = json.loads(proc.stdout)
    assert res["status"] == "ok"
    snaps = list(iter_dump(tmp_path / "run" / "dump.bed.gz", ["id", "type", "x", "y", "z"]))
    assert len(snaps) >= 2
    first, last = (s.atoms.set_index("id").sort_index() for s in (snaps[0], snaps[-1]))
    beads = first[first.type == 1]
    rho = np.hypot(beads.x, beads.y)
    frozen = (rho > 0.0175) | (beads.z < 0.006)
    moved = np.sqrt(
        ((last.loc[beads.index, ["x", "y", "z"]] - beads[["x", "y", "z"]]) ** 2).sum(axis=1)
    )
    assert frozen.sum() > 100 and (~frozen).sum() > 100
    assert moved[frozen].max() == 0.0  # not integrated: exactly still
    assert moved[~frozen].max() > 1e-4  # the beads the intruder pushes do move
    # the intruder still sinks; how much a far field this close (2.3 R, most of the ci bed) changes
    # z_sink is what the far-field ladder measures (here it roughly halves it: the frozen beads are
    # a rigid wall of beads 2.3 R from the axis)
    plain = ci_run("earth")["result"]
    assert 0.0 < res["z_sink_m"] < 1.5 * plain["z_sink_m"]
    assert res["particle_steps"] > 0
