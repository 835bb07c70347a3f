"""`Derived` (scene/numbers.py): each number against its equation computed here, independently, and
the scene fields' descriptions against the defaults the code uses (issue 14 found two that
disagreed)."""

from __future__ import annotations

import math

import pytest

from orchestrator import scene as S
from orchestrator.decks.variables import deck_context
from orchestrator.scene.model import Settle, Stop

G = 9.80665


@pytest.fixture(scope="module")
def moon():
    return S.load_scene("ci", g_eff="moon")


def test_sink_time_limit_and_reequilibration(moon):
    d = S.Derived.of(moon)
    R, H, g = moon.intruder.radius_m, moon.container.bed_depth_m, moon.g_eff_m_s2
    assert g < 2.0
    assert d.sink.max_time_s == pytest.approx(
        20 * math.sqrt(R / g) + 6 * math.sqrt(H / g), rel=1e-12
    )
    assert d.sink.equilibrate_time_s == pytest.approx(0.25 * math.sqrt(H / g), rel=1e-12)
    dt = d.sink.timestep_s
    assert d.sink.equilibrate_steps == round(0.25 * math.sqrt(H / g) / dt)
    assert d.sink.max_steps == round(d.sink.max_time_s / dt)
    at_g = S.Derived.of(S.load_scene("ci", g_eff="moon", sets=["settle.gravity=g_eff"]))
    assert at_g.sink.equilibrate_time_s == 0.0 and at_g.sink.equilibrate_steps == 0
    assert at_g.sink.quench_time_s == pytest.approx(
        at_g.sink.timestep_s, rel=1e-12
    )  # max(0, 10 dt) / 10
    assert at_g.sink.quench_gamma_kg_s == pytest.approx(
        at_g.bead_mass_kg / at_g.sink.timestep_s, rel=1e-12
    )


def test_descriptions_say_what_the_code_does():
    assert "20 sqrt(R/g_eff) + 6 sqrt(depth/g_eff)" in Stop.model_fields["max_time_s"].description
    eq = Settle.model_fields["equilibrate_time_s"].description
    assert "0.25 sqrt(depth/g_eff)" in eq and "0 when settled at g_eff" in eq


def test_bed_settling_numbers(moon):
    d = S.Derived.of(moon)
    r = moon.bead.radius_m
    g = G  # the bed settles at Earth's g by default
    h = d.fill.layers * d.fill.spacing_m
    t_fall = math.sqrt(2 * h / g)
    dt = S.bed_timestep_s(moon)
    assert d.bed.gravity_m_s2 == g
    assert d.bed.fall_time_s == pytest.approx(t_fall, rel=1e-12)
    assert d.bed.min_steps == round(t_fall / dt)
    assert d.bed.max_steps == round(20 * t_fall / dt)
    m_b = 4 / 3 * math.pi * r**3 * moon.bead.density_kg_m3
    assert d.bed.ke_per_bead_J == pytest.approx(
        moon.settle.ke_per_bead_threshold * m_b * g * r, rel=1e-12
    )
    assert 0.5 * m_b * d.bed.initial_speed_m_s**2 == pytest.approx(
        1.5 * 1.380649e-23 * d.bed.initial_temperature_K, rel=1e-12
    )  # k_B T = m v^2 / 3 per axis
    lig = S.Derived.of(
        moon, "liggghts"
    )  # LIGGGHTS waits for the fall of its taller random-insertion column
    rho_c = d.fill.insert_radius_m - r
    h_ins = 2.5 * r + d.bead_count * 4 / 3 * math.pi * r**3 / (0.22 * math.pi * rho_c**2)
    assert h_ins > h and lig.bed.liggghts_insert_height_m == pytest.approx(h_ins, rel=1e-12)
    assert lig.bed.min_steps == round(math.sqrt(2 * h_ins / g) / dt) > d.bed.min_steps


def test_rest_window_contact_and_linear_tangential(moon):
    d = S.Derived.of(moon)
    R, r, g = moon.intruder.radius_m, moon.bead.radius_m, moon.g_eff_m_s2
    w, s, c = d.sink.rest_window_steps, d.sink.rest_sample_steps, d.sink.rest_check_steps
    n_traj = d.sink.traj_every_steps
    raw = round(moon.stop.rest_window_factor * math.sqrt(R / g) / d.sink.timestep_s)
    # the tests run every c steps: c a multiple of the sample and of the trajectory's interval,
    # about
    # a tenth of the window; the window a whole number of checks, within half a check of its length
    assert c % s == 0 and c % n_traj == 0 and w % c == 0 and abs(w - raw) <= c / 2
    assert abs(c - raw / 10) <= math.lcm(s, n_traj)
    hold_s = 0.25 * math.sqrt(
        moon.container.bed_depth_m / g
    )  # the kinematic rule's t_hold at L = H
    assert (d.sink.rest_hold_samples - 2) * n_traj * d.sink.timestep_s == pytest.approx(
        hold_s, abs=n_traj * d.sink.timestep_s
    )
    assert d.sink.rest_speed_m_s == pytest.approx(
        moon.stop.rest_speed_fraction * math.sqrt(g * R), rel=1e-12
    )
    E, nu = S.youngs_modulus_used_Pa(moon), moon.material.poisson_ratio
    kn = 4 / 3 * E / (2 * (1 - nu**2))
    assert d.sink.contact.kn_Pa == pytest.approx(kn, rel=1e-12)
    assert d.sink.contact.kt_Pa == pytest.approx(moon.material.kt_over_kn * kn, rel=1e-12)
    force = (
        moon.bead.density_kg_m3
        * moon.container.packing_fraction
        * g
        * moon.container.bed_depth_m
        / 2
        * (2 * r) ** 2
    )
    delta = (force / (kn * math.sqrt(r / 2))) ** (2 / 3)
    assert d.sink.kt_linear_N_m == pytest.approx(
        moon.material.kt_over_kn * kn * math.sqrt(r / 2 * delta), rel=1e-12
    )
    assert d.sink.quench_gamma_kg_s == pytest.approx(
        d.bead_mass_kg / d.sink.quench_time_s, rel=1e-12
    )


@pytest.mark.parametrize("g_eff", ["earth", "moon", "vesta"])
def test_checkpoints_are_the_asked_interval_in_whole_rest_checks(g_eff):
    """output.checkpoint_interval_s in steps, rounded to whole rest checks (a resumed run tests at
    the same steps), not to whole windows: at full scale on the Moon a window (13 020 steps) is
    40 min of one core, which a run stopped just before its next checkpoint lost."""
    scene = S.load_scene("paper-fast", g_eff=g_eff)
    d = S.Derived.of(scene)
    asked = scene.output.checkpoint_interval_s / d.sink.timestep_s
    every, c = d.sink.checkpoint_every_steps, d.sink.rest_check_steps
    assert every % c == 0 and every >= c
    assert abs(every - asked) <= c / 2 or (every == c and asked < c)
    assert every < d.sink.rest_window_steps


def test_the_deck_variables_are_the_derived_numbers(moon):
    t = S.Target.of(moon, "liggghts")
    d = t.derived
    assert d == S.Derived.of(moon, "liggghts")
    bed, sink = (
        deck_context(moon, "bed", backend="liggghts"),
        deck_context(moon, "sink", backend="liggghts"),
    )
    assert (bed["settle_min_steps"], bed["timestep_s"], bed["kn_Pa"]) == (
        d.bed.min_steps,
        d.bed.timestep_s,
        d.bed.contact.kn_Pa,
    )
    assert (
        sink["sink_max_steps"],
        sink["equilibrate_steps"],
        sink["timestep_s"],
        sink["liggghts_box_top_m"],
    ) == (d.sink.max_steps, d.sink.equilibrate_steps, d.timestep_s, d.liggghts_box_top_m)
