"""The core packing estimators (analysis/bed_core.py) against geometry with a known answer: a
sphere wholly inside, cut through its centre, cut by a plane (the cap formula), cut by the side
(Monte Carlo), and beds whose packing fraction is known exactly (a simple-cubic lattice, pi/6)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from orchestrator.analysis.bed_core import core_packing, lens_area_m2, sphere_in_core_m3
from orchestrator.run import bed_record, beds as B

V1 = 4.0 / 3.0 * math.pi  # unit sphere


def test_lens_area_limits_and_the_symmetric_case():
    # one disc inside the other, apart, and two unit discs one radius apart: 2 pi/3 - sqrt(3)/2
    assert lens_area_m2(np.array([1.0]), 5.0, np.array([2.0]))[0] == pytest.approx(math.pi)
    assert lens_area_m2(np.array([1.0]), 5.0, np.array([6.5]))[0] == 0.0
    assert lens_area_m2(np.array([1.0]), 1.0, np.array([1.0]))[0] == pytest.approx(
        2 * math.pi / 3 - math.sqrt(3) / 2, rel=1e-12
    )


def test_sphere_inside_halved_and_capped():
    whole, half = sphere_in_core_m3([0.0, 0.0], [5.0, 0.0], 1.0, 10.0, 0.0, 10.0)
    assert whole == pytest.approx(V1, rel=1e-9)
    assert half == pytest.approx(V1 / 2, rel=1e-6)
    h = 0.3  # the core's top 0.3 above the centre: all but a cap of height 0.7
    cap = math.pi * (1 - h) ** 2 * (3 - (1 - h)) / 3
    assert sphere_in_core_m3([0.0], [5.0 - h], 1.0, 10.0, 0.0, 5.0)[0] == pytest.approx(
        V1 - cap, rel=1e-6
    )


@pytest.mark.parametrize("core_radius", [5.0, 60.0])
@pytest.mark.parametrize("offset", [-0.5, 0.0, 0.5])
def test_sphere_cut_by_the_side_matches_monte_carlo(core_radius, offset):
    rng = np.random.default_rng(3)
    p = rng.uniform(-1, 1, (2_000_000, 3))
    p = p[(p**2).sum(axis=1) <= 1.0]
    d = core_radius + offset
    mc = np.mean(np.hypot(p[:, 0] + d, p[:, 1]) < core_radius)
    got = sphere_in_core_m3([d], [5.0], 1.0, core_radius, 0.0, 10.0)[0] / V1
    assert got == pytest.approx(mc, abs=1.5e-3)  # Monte-Carlo standard error ~ 3.5e-4


def _cubic_lattice(spacing: float, half_width: float, height: float) -> np.ndarray:
    g = np.arange(-half_width, half_width + 1e-9, spacing)
    z = np.arange(0.5 * spacing, height, spacing)
    return np.array([(x, y, zz) for x in g for y in g for zz in z])


def test_volume_of_a_simple_cubic_lattice_is_pi_over_6():
    """Touching beads on a cubic lattice fill pi/6 of space. Averaged over random shifts of the
    lattice against the core both estimators are unbiased there (no wall orders this bed); the
    volume one varies far less from one shift to the next."""
    rng = np.random.default_rng(5)
    base = _cubic_lattice(2.0, 24.0, 40.0)
    cps = [core_packing(base + rng.uniform(0, 2.0, 3), 1.0, 15.0, 6.0, 34.0) for _ in range(12)]
    vol = np.array([c.volume for c in cps])
    cen = np.array([c.centres for c in cps])
    assert vol.mean() == pytest.approx(math.pi / 6, abs=0.002)
    assert cen.mean() == pytest.approx(math.pi / 6, abs=0.01)
    assert vol.std() < cen.std()


def test_centre_count_misses_the_layer_on_the_boundary():
    """Beads centred 0.2 r outside the core's side lie mostly outside but not wholly: the centre
    count gives 0 and the volume counts what lies inside (the bias docs/scenes.md measures on
    beds)."""
    angles = np.linspace(0, 2 * math.pi, 40, endpoint=False)
    rc = 20.0
    xyz = np.array([((rc + 0.2) * math.cos(a), (rc + 0.2) * math.sin(a), 5.0) for a in angles])
    cp = core_packing(xyz, 1.0, rc, 0.0, 10.0)
    assert cp.centres == 0.0
    share = sphere_in_core_m3([rc + 0.2], [5.0], 1.0, rc, 0.0, 10.0)[0]
    assert cp.volume == pytest.approx(40 * share / (math.pi * rc**2 * 10.0), rel=1e-9)
    assert 0.3 < share / V1 < 0.5


def test_a_bed_of_an_earlier_version_gets_its_volume_measured(tmp_path, monkeypatch):
    """A bed.json written before settle.packing_measure (centres only) loads with its centre count
    kept and its volume measured from its data file, once: the next reuse reads bed.volume.json."""
    xyz = _cubic_lattice(0.005, 0.03, 0.05)
    xyz = xyz[np.hypot(xyz[:, 0], xyz[:, 1]) < 0.035]
    rows = "\n".join(
        f"{i + 1} 1 0.005 14.0 {x:.6f} {y:.6f} {z:.6f}" for i, (x, y, z) in enumerate(xyz)
    )
    (tmp_path / B.BED_DATA_FILE).write_text(
        f"LAMMPS data file\n\n{len(xyz)} atoms\n\nAtoms # sphere\n\n{rows}\n"
    )
    old = {
        "key": "k",
        "backend": "lammps",
        "path": str(tmp_path),
        "bead_count": len(xyz),
        "settle_steps": 1,
        "ke_per_bead_J": 0.0,
        "wall_s": 1.0,
        "engine_version": "x",
        "particle_steps_per_s": 1.0,
        "surface_height_m": 0.05,
        "packing_fraction": 0.5,
        "settle_gravity_m_s2": 9.8,
    }
    (tmp_path / "bed.json").write_text(json.dumps(old))
    from orchestrator import scene as S

    scene = S.load_scene("quick", sets=["container.radius_m=0.04"])
    info = B._with_volume(B._load(tmp_path / "bed.json", reused=True), scene)
    assert info.packing_by("centres") == 0.5
    assert info.packing_by("volume") == pytest.approx(math.pi / 6, abs=0.03)
    assert (tmp_path / bed_record.VOLUME_FILE).exists() and json.loads(
        (tmp_path / "bed.json").read_text()
    ) == old

    def must_not_measure(*a, **k):
        raise AssertionError("the volume of a bed already measured is read from bed.volume.json")

    monkeypatch.setattr(B, "bed_geometry", must_not_measure)
    again = B._with_volume(B._load(tmp_path / "bed.json", reused=True), scene)
    assert again.packing_by("volume") == info.packing_by("volume")
