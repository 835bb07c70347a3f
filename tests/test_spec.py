"""Scene specs: presets, g_eff forms, --set, hashing, and bad inputs with their messages."""

from __future__ import annotations

import math

import pytest

from orchestrator import scene as S
from orchestrator.core.errors import SpecError
from orchestrator.scene.gravity import G_EARTH_M_S2, bodies, parse_g_eff


def test_presets_load_and_paper_matches_the_paper():
    assert set(S.preset_names()) >= {"paper", "standard", "quick", "ci"}
    p = S.load_scene("paper")
    assert p.bead.radius_m == 2.5e-3 and p.bead.density_kg_m3 == 14.0
    assert p.intruder.radius_m == pytest.approx(8 * p.bead.radius_m)
    assert p.intruder.density_kg_m3 == pytest.approx(50 * p.bead.density_kg_m3)
    assert (
        p.material.youngs_modulus_Pa,
        p.material.poisson_ratio,
        p.material.restitution,
        p.material.friction,
    ) == (1e7, 0.3, 0.2, 0.5)
    assert p.material.kt_over_kn == pytest.approx(2 / 7) and p.material.gammat_over_gamman == 0.1
    assert (p.container.radius_m, p.container.bed_depth_m) == (0.15, 0.26)
    assert S.timestep_s(p) == 1e-6
    # the paper's intruder is 23 g and its bucket about 1.7e5 beads
    assert S.intruder_mass_kg(p) == pytest.approx(0.0235, abs=5e-4)
    assert 1.6e5 < S.bead_count(p) < 1.8e5


@pytest.mark.parametrize(
    "text, expected",
    [
        ("3.71", 3.71),
        ("0.38g", 0.38 * G_EARTH_M_S2),
        ("2.5g", 2.5 * G_EARTH_M_S2),
        ("mars", 3.71),
        ("Jupiter", 24.79),
        ("earth", G_EARTH_M_S2),
        ("ceres", 0.28),
        (9.81, 9.81),
        ("1e-3g", 1e-3 * G_EARTH_M_S2),
    ],
)
def test_g_eff_forms(text, expected):
    assert parse_g_eff(text) == pytest.approx(expected)


def test_body_table_has_sources_and_spans_asteroids_to_jupiter():
    b = bodies()
    assert {
        "moon",
        "mars",
        "venus",
        "earth",
        "uranus",
        "neptune",
        "jupiter",
        "ceres",
        "eros",
    } <= set(b)
    assert all(x.source for x in b.values())
    assert min(x.g_m_s2 for x in b.values()) < 0.01 < 20 < max(x.g_m_s2 for x in b.values())


def test_set_overrides_and_g_eff_and_seed():
    s = S.load_scene(
        "ci", sets=["intruder.density_kg_m3=300", "material.friction=0.3"], g_eff="0.5g", seed=7
    )
    assert s.intruder.density_kg_m3 == 300 and s.material.friction == 0.3
    assert s.g_eff_m_s2 == pytest.approx(0.5 * G_EARTH_M_S2) and s.seed == 7


def test_scene_file_with_base(tmp_path):
    f = tmp_path / "my.toml"
    f.write_text('base = "ci"\nname = "mine"\ng_eff = "moon"\n[intruder]\ndensity_kg_m3 = 250.0\n')
    s = S.load_scene(f)
    assert s.name == "mine" and s.g_eff_m_s2 == 1.62 and s.intruder.density_kg_m3 == 250.0
    assert s.container.radius_m == S.load_scene("ci").container.radius_m


def test_hashes_identify_what_shapes_run_and_bed():
    a = S.load_scene("ci")
    b = S.load_scene("ci", g_eff="mars")
    assert S.spec_hash(a) != S.spec_hash(b)
    assert S.bed_key(a) == S.bed_key(b)  # settled at Earth's g: the bed does not depend on g_eff
    c = S.load_scene("ci", g_eff="mars", sets=["settle.gravity=g_eff"])
    assert S.bed_key(c) != S.bed_key(a)
    d = S.load_scene("ci", seed=2)
    assert S.bed_key(d) != S.bed_key(a)
    assert S.spec_hash(a, "lammps") != S.spec_hash(a, "liggghts")
    assert S.spec_hash(a) == S.spec_hash(S.load_scene("ci"))  # stable


def test_derived_quantities():
    s = S.load_scene("ci")
    assert S.bead_mass_kg(s) == pytest.approx(4 / 3 * math.pi * 2.5e-3**3 * 14)
    # Rayleigh time: pi r sqrt(rho/G)/(0.1631 nu + 0.8766)
    G = 1e7 / 2.6
    assert S.rayleigh_time_s(s) == pytest.approx(
        math.pi * 2.5e-3 * math.sqrt(14 / G) / (0.1631 * 0.3 + 0.8766)
    )
    assert S.stiffness_number_Pi(s) == pytest.approx(1e7 / (14 * G_EARTH_M_S2 * 2.5e-3))
    # constant_Pi scales E with g_eff, so Pi is the same at every g
    lo = S.load_scene("ci", g_eff="0.01g", sets=["numerics.stiffness_policy=constant_Pi"])
    assert S.stiffness_number_Pi(lo) == pytest.approx(S.stiffness_number_Pi(s))
    assert S.youngs_modulus_used_Pa(lo) == pytest.approx(1e5)


# at least 15 bad inputs, each with the key path, the value and the valid range in the message
BAD = [
    (["intruder.radius_m=-1"], None, ["intruder.radius_m", "-1", "> 1e-05"]),
    (["bead.radius_m=0"], None, ["bead.radius_m", "0", "> 1e-05"]),
    (["material.restitution=1.5"], None, ["material.restitution", "1.5", "<= 1"]),
    (["material.restitution=0"], None, ["material.restitution", "> 0"]),
    (["material.friction=-0.1"], None, ["material.friction", "-0.1", ">= 0"]),
    (["material.poisson_ratio=0.5"], None, ["material.poisson_ratio", "< 0.5"]),
    (["material.youngs_modulus_Pa=-1e7"], None, ["material.youngs_modulus_Pa", ">= 100"]),
    (["bead.radius_m=abc"], None, ["bead.radius_m", "'abc'", "valid number"]),
    (["intruder.colour=3"], None, ["intruder.colour", "unknown key", "radius_m"]),
    (["nonsense=1"], None, ["nonsense", "unknown key"]),
    (
        ["numerics.timestep_rayleigh_fraction=0.5"],
        None,
        ["Rayleigh time", "0.35", "allow_unstable_timestep"],
    ),
    (["container.radius_m=0.01"], None, ["container.radius_m", "too narrow", "0.0175"]),
    (["settle.gravity=moon"], None, ["settle.gravity", "'moon'", "'earth'", "'g_eff'"]),
    (["seed=0"], None, ["seed", "0", ">= 1"]),
    (["seed=1.5"], None, ["seed", "1.5"]),
    (["name=bad$(rm -rf /)"], None, ["name", "not a valid name"]),
    (["label=x\ny"], None, ["label", "not a valid name"]),
    ([], "pluto2", ["--g-eff", "pluto2", "body name"]),
    ([], "1000", ["--g-eff", "1000", "250 m/s2"]),
    ([], "-1g", ["--g-eff", "-1g"]),
    (["intruder.radius_m=0.001"], None, ["intruder.radius_m", "smaller than bead.radius_m"]),
    (["container.bed_depth_m=0.005"], None, ["container.bed_depth_m", "four bead radii"]),
    (
        ["numerics.stiffness_policy=soft"],
        None,
        ["numerics.stiffness_policy", "'fixed_E'", "'constant_Pi'"],
    ),
    (["intruder.release_gap_m=-0.001"], None, ["intruder.release_gap_m", ">= 0"]),
    (["container.radius_m=5", "container.bed_depth_m=5"], None, ["beads", "5e7"]),
]


@pytest.mark.parametrize("sets, g, fragments", BAD, ids=[" ".join(b[0]) or b[1] for b in BAD])
def test_bad_inputs_name_field_value_and_range(sets, g, fragments):
    with pytest.raises(SpecError) as exc:
        S.load_scene("ci", sets=sets, g_eff=g)
    msg = str(exc.value)
    for frag in fragments:
        assert frag in msg, f"{frag!r} missing from: {msg}"
    assert "\n" not in msg.strip()


def test_unstable_timestep_accepted_only_with_override():
    s = S.load_scene(
        "ci",
        sets=["numerics.timestep_rayleigh_fraction=3", "numerics.allow_unstable_timestep=true"],
    )
    assert S.timestep_s(s) == pytest.approx(3 * S.rayleigh_time_s(s))


def test_missing_file_and_toml_syntax(tmp_path):
    with pytest.raises(SpecError, match="does not exist"):
        S.load_scene(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("name = 'x\n[bead\n")
    with pytest.raises(SpecError, match="TOML syntax error"):
        S.load_scene(bad)


def test_unknown_base(tmp_path):
    f = tmp_path / "b.toml"
    f.write_text('base = "galaxy"\nname = "b"\n')
    with pytest.raises(SpecError, match="unknown preset"):
        S.load_scene(f)
