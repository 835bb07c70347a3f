"""The contact check: measured restitution of the very contact blocks the runs use (real LAMMPS)."""

from __future__ import annotations

import pytest

from orchestrator import scene as S
from orchestrator.checks.collide import run_collision
from orchestrator.readers.parse import parse_log

from helpers import ROOT

pytestmark = pytest.mark.engine

REF = ROOT / "tests" / "reference" / "lammps-examples" / "log.4Feb25.restitution.g++.1"


@pytest.mark.parametrize("speed", [0.1, 1.0])
def test_restitution_is_0_2_bead_bead_and_bead_wall(speed, tmp_path):
    c = run_collision(S.load_scene("ci"), speed, tmp_path)
    assert c.restitution_pair == pytest.approx(0.200, abs=0.002)
    assert c.restitution_wall == pytest.approx(0.200, abs=0.002)


def test_same_deck_reproduces_the_lammps_restitution_example(tmp_path):
    """log.4Feb25.restitution: two 4 mm beads (rho 2500, E 1e6, nu 0.4, e 0.8) at +-1 m/s end at
    -+0.79999999."""
    ref = parse_log(REF)
    last = ref.runs[-1].table.iloc[-1]
    first = ref.runs[-1].table.iloc[0]
    e_ref = -(last["c_v2"] - last["c_v1"]) / (first["c_v2"] - first["c_v1"])  # -(after)/(before)
    assert e_ref == pytest.approx(0.8, abs=1e-6)
    scene = S.load_scene(
        "ci",
        sets=[
            "material.youngs_modulus_Pa=1e6",
            "material.restitution=0.8",
            "material.poisson_ratio=0.4",
            "bead.radius_m=0.002",
            "bead.density_kg_m3=2500.0",
        ],
    )
    c = run_collision(scene, 2.0, tmp_path)
    assert c.restitution_pair == pytest.approx(0.800, abs=0.002)
    assert c.restitution_pair == pytest.approx(e_ref, abs=0.002)
    assert c.restitution_wall == pytest.approx(0.800, abs=0.002)
