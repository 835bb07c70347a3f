"""Every number of one run, computed once: `Derived.of(scene, backend)` (or `Target.derived`).

The deck layer formats its template variables from this object; the run, the cost estimate and the
checks read it, never the template table. Each field is named with its unit and says its equation.
Symbols: r, R bead and intruder radius, rho bead density, m_b bead mass, H bed depth, g the deck's
gravity (bed: settling gravity, sink: g_eff), dt the deck's timestep, steps(t) = max(1, round(t /
dt)).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

from orchestrator.engines.contact import hertz_kn_Pa
from orchestrator.engines.liggghts.context import LIGGGHTS_INSERT_FRACTION
from orchestrator.engines.registry import backend as engine_backend
from orchestrator.scene import derived as D
from orchestrator.scene.cost import (
    PROGRESS_WALL_S,
    bed_particle_step_s as bed_particle_step_s,
    expected_bed_steps,
    progress_cap_steps,
    settle_factor,
    throughput,
    throughput_table,
)
from orchestrator.scene.gravity import G_EARTH_M_S2
from orchestrator.scene.sink_steps import sink_output_steps, sink_times, steps_of

BOLTZMANN_J_K = 1.380649e-23


@dataclass(frozen=True)
class Contact:
    """Stiffness constants of the LAMMPS Hertz/Mindlin model and of the legacy gran/hertz/history at
    one stiffness E and gravity g (R_eff = r/2, m_eff = m_b/2)."""

    youngs_modulus_Pa: float  # E of the deck (after the stiffness policy)
    kn_Pa: float  # kn = 4/3 E / (2 (1 - nu^2)) (F = kn a delta, a = sqrt(R_eff delta))
    kt_Pa: float  # kt = kt_over_kn kn (Mindlin)
    legacy_gamman_1_ms: (
        float  # gamma_n = gamma_lin / sqrt(R_eff d_max): restitution e at v = sqrt(g R)
    )
    legacy_gammat_1_ms: float  # gamma_t = gammat_over_gamman gamma_n
    kt_over_kn: (
        float  # kt / kn of this deck (material.kt_over_kn; the sink: sink_tangential_ratios)
    )
    gammat_over_gamman: float  # gamma_t / gamma_n of this deck (the same)

    def with_ratios(self, kt_over_kn: float, gammat_over_gamman: float) -> "Contact":
        """The same normal contact with other tangential ratios (kt = kt_over_kn kn): an engine
        whose law fixes them (LIGGGHTS's effective contact)."""
        return Contact(
            self.youngs_modulus_Pa,
            self.kn_Pa,
            kt_over_kn * self.kn_Pa,
            self.legacy_gamman_1_ms,
            gammat_over_gamman * self.legacy_gamman_1_ms,
            kt_over_kn,
            gammat_over_gamman,
        )

    @classmethod
    def of(cls, s, g_m_s2: float, youngs_modulus_Pa: float, sink: bool = False) -> "Contact":
        """gran/hertz/history: F = sqrt(delta) sqrt(Reff) (kn delta - meff gamma_n v_n); e depends
        on speed, so gamma_n gives restitution e at the expected impact speed v = sqrt(g R): the
        Hertz peak overlap d_max = (15 m_eff v^2 / (16 (3/4 kn) sqrt(R_eff)))^(2/5), the linear
        stiffness there k = kn sqrt(R_eff d_max), gamma_lin = -2 ln e sqrt(k / m_eff) / sqrt(pi^2 +
        ln^2 e)."""
        E = youngs_modulus_Pa
        nu = s.material.poisson_ratio
        # the sink's tangential law (material.tangential_law); the bed packs with the paper's
        kt_kn, gt_gn = (
            D.sink_tangential_ratios(s)
            if sink
            else (s.material.kt_over_kn, s.material.gammat_over_gamman)
        )
        kn = hertz_kn_Pa(E, nu)
        kt = kt_kn * kn
        r = s.bead.radius_m
        m_eff = D.bead_mass_kg(s) / 2.0
        r_eff = r / 2.0
        v_imp = math.sqrt(g_m_s2 * s.intruder.radius_m)
        d_max = (15.0 * m_eff * v_imp**2 / (16.0 * (kn * 0.75) * math.sqrt(r_eff))) ** 0.4
        k_lin = kn * math.sqrt(r_eff * d_max)  # effective linear stiffness at the peak overlap
        ln_e = math.log(s.material.restitution)
        gamma_lin = -2.0 * ln_e * math.sqrt(k_lin / m_eff) / math.sqrt(math.pi**2 + ln_e**2)  # 1/s
        gamma_n = gamma_lin / math.sqrt(
            r_eff * d_max
        )  # per (m s) in the sqrt(Reff delta) convention
        return cls(E, kn, kt, gamma_n, gt_gn * gamma_n, kt_kn, gt_gn)


@dataclass(frozen=True, kw_only=True)
class DeckNumbers:
    """What every deck kind has at its own gravity, stiffness and timestep (the collision check's
    deck uses the sink's)."""

    gravity_m_s2: float  # g: bed settle.gravity (Earth or g_eff), sink g_eff
    timestep_s: (
        float  # dt: bed scene.derived.bed_timestep_s, sink scene.derived.timestep_s at g_eff
    )
    contact: Contact  # kn, kt, legacy damping at (E, g) of this deck
    timestep_check_every_steps: (
        int  # LIGGGHTS check/timestep/gran: max(1, round(1e-3 sqrt(g_E / g_eff) / dt))
    )


@dataclass(frozen=True, kw_only=True)
class BedNumbers(DeckNumbers):
    """The bed deck: insertion, settling and the rest test."""

    friction: float  # settling friction: settle.friction, else material.friction
    fall_time_s: float  # t_fall = sqrt(2 h_lattice / g) (h_lattice = layers x spacing)
    max_time_s: float  # settle.max_time_s, else 20 t_fall
    min_steps: (
        int  # steps(t_fall); LIGGGHTS: min(max_steps, max(that, round(sqrt(2 h_ins / g) / dt)))
    )
    max_steps: int  # steps(max_time_s)
    check_steps: int  # steps(t_fall / 20): rest test interval
    ke_per_bead_J: float  # settle.ke_per_bead_threshold m_b g r
    thermo_every_steps: int  # min(steps(t_fall / 10), progress_cap_steps(N + 1))
    jitter_m: float  # 0.45 (a - 2 r), a the lattice spacing
    initial_speed_m_s: float  # 0.1 sqrt(g r)
    initial_temperature_K: float  # m_b 0.01 g r / (3 k_B): k_B T = m_b v^2 / 3
    liggghts_insert_bottom_m: float  # 0.5 r
    liggghts_insert_height_m: float  # max(h_lattice, 0.5 r + 2 r + N V_b / (0.22 pi (R_ins - r)^2))
    settle_steps_fraction: float = 1.0  # fast protocol: its settling steps / a pour's (measured)


@dataclass(frozen=True, kw_only=True)
class SinkNumbers(DeckNumbers):
    """The sink deck: re-equilibration, outputs, the stop rule and its guards, the far field."""

    equilibrate_time_s: (
        float  # settle.equilibrate_time_s, else 0 settled at g_eff, else 0.25 sqrt(H / g_eff)
    )
    equilibrate_steps: int  # max(0, round(equilibrate_time_s / dt))
    max_time_s: float  # stop.max_time_s, else 20 sqrt(R / g_eff) + 6 sqrt(H / g_eff)
    max_steps: int  # max(rest_window_steps, round(max_time_s / dt))
    trajectory_interval_s: float  # output.trajectory_interval_s, else 1e-4 sqrt(g_E / g_eff)
    traj_every_steps: int  # steps(trajectory_interval_s)
    thermo_interval_s: float  # output.thermo_interval_s, else expected t_sink / 100
    thermo_every_steps: (
        int  # steps(thermo_interval_s), capped by progress_cap_steps(N + 1) unless given
    )
    rest_window_steps: (
        int  # c (w // c), w = max(10, round(rest_window_factor sqrt(R / g_eff) / dt))
    )
    rest_sample_steps: int  # s = max(1, w // 200)
    rest_check_steps: (
        int  # c = l max(1, round(w / (REST_CHECKS_PER_WINDOW l))), l = lcm(s, traj_every_steps)
    )
    rest_hold_samples: (
        int  # 2 + ceil(REST_HOLD_FRAC sqrt(H / g_eff) / (traj_every_steps dt)), H bed depth
    )
    rest_hold_speed_fraction: (
        float  # REST_V_FRAC: hold rule |v| <= REST_V_FRAC sqrt(g_eff z), z depth reached
    )
    guard_every_steps: int  # max(1, rest_window_steps // 20)
    rest_speed_m_s: float  # rest_speed_fraction sqrt(g_eff R)
    floor_margin_m: float  # stop.floor_margin_m, else 2 r
    bed_dump_every_steps: int  # steps(output.bed_dump_interval_s), 0 without
    checkpoint_every_steps: int  # max(1, round(steps(checkpoint_interval_s) / c)) c, 0 without
    wall_friction: float  # material.wall_friction, else material.friction
    # kt sqrt(R_eff delta), delta = (F / (kn sqrt(R_eff)))^(2/3), F = rho phi g_eff H/2 (2r)^2
    kt_linear_N_m: float
    quench_time_s: float  # max(equilibrate_time_s, 10 dt) / 10
    quench_gamma_kg_s: float  # m_b / quench_time_s
    farfield_radius_m: float  # farfield.frozen_outside_radius_m, else lambda + 4 r
    farfield_floor_m: float  # farfield.frozen_below_m, else -4 r


@dataclass(frozen=True, kw_only=True)
class Derived:
    """Every derived number of one scene on one backend (sink values at g_eff unless the field
    says)."""

    backend: str
    bead_mass_kg: float  # m_b = 4/3 pi r^3 rho
    intruder_mass_kg: float  # m = 4/3 pi R^3 rho_int
    bead_count_target: int  # phi pi lambda^2 H / (4/3 pi r^3)
    fill: D.LatticeFill  # the insertion lattice (scene.derived.lattice_fill)
    bead_count: int  # beads the lattice creates: per_layer x layers
    youngs_modulus_used_Pa: float  # E at g_eff after the stiffness policy
    bed_youngs_modulus_Pa: (
        float  # E the bed packs with (settle.youngs_modulus_Pa or the policy at the settling g)
    )
    Pi: float  # E / (rho g_eff r)
    rayleigh_time_s: float  # T_R = pi r sqrt(rho / G) / (0.1631 nu + 0.8766) at g_eff
    lambda_m: float  # lambda of Eq. 2: fit.lambda_m, else the container radius
    sink_time_scale_s: float  # sqrt(R / g_eff)
    expected_sink_time_s: float  # 5 sqrt(R / g_eff)
    box_half_width_m: float  # lambda_c + 4 r
    box_bottom_m: float  # -4 r
    box_top_m: float  # h_lattice + 2 R + release_gap + 8 r
    liggghts_box_top_m: float  # max(box_top_m, h_ins + 8 r): room for LIGGGHTS's taller column
    neighbor_skin_m: float  # neighbor_skin_over_radius r
    timestep_check_vmax_m_s: float  # sqrt(2 g_eff R): LIGGGHTS's floor for the Hertz time estimate
    bed: BedNumbers
    sink: SinkNumbers

    @property
    def timestep_s(self) -> float:
        """dt of the sink (the run's timestep)."""
        return self.sink.timestep_s

    @classmethod
    def of(cls, s, backend: str = "lammps") -> "Derived":
        """All numbers of scene `s` on `backend`."""
        r, R = s.bead.radius_m, s.intruder.radius_m
        fill = D.lattice_fill(s)
        box_top = fill.height_m + 2 * R + s.intruder.release_gap_m + 8 * r
        bed = _bed_numbers(s, backend, fill)
        return cls(
            backend=backend,
            bead_mass_kg=D.bead_mass_kg(s),
            intruder_mass_kg=D.intruder_mass_kg(s),
            bead_count_target=D.bead_count(s),
            fill=fill,
            bead_count=fill.count,
            youngs_modulus_used_Pa=D.youngs_modulus_used_Pa(s),
            bed_youngs_modulus_Pa=D.bed_youngs_modulus_Pa(s),
            Pi=D.stiffness_number_Pi(s),
            rayleigh_time_s=D.rayleigh_time_s(s),
            lambda_m=D.lambda_m(s),
            sink_time_scale_s=D.sink_time_scale_s(s),
            expected_sink_time_s=D.expected_sink_time_s(s),
            box_half_width_m=s.container.radius_m + 4 * r,
            box_bottom_m=-4 * r,
            box_top_m=box_top,
            liggghts_box_top_m=max(box_top, bed.liggghts_insert_height_m + 8 * r),
            neighbor_skin_m=s.numerics.neighbor_skin_over_radius * r,
            timestep_check_vmax_m_s=math.sqrt(2.0 * s.g_eff_m_s2 * R),
            bed=bed,
            sink=_sink_numbers(s, backend, fill),
        )


def _deck_numbers(s, g: float, E: float, dt: float, sink: bool = False) -> dict:
    return {
        "gravity_m_s2": g,
        "timestep_s": dt,
        "contact": Contact.of(s, g, E, sink=sink),
        "timestep_check_every_steps": max(
            1, int(round(1e-3 * math.sqrt(G_EARTH_M_S2 / s.g_eff_m_s2) / dt))
        ),
    }


def liggghts_insert_height_m(s, fill: D.LatticeFill) -> float:
    """Top of LIGGGHTS's insert/pack cylinder: with all_in the centres live in (R_ins - r) x
    (height - 2r), sized so that N beads fill LIGGGHTS_INSERT_FRACTION of it, at least the
    lattice's."""
    r = s.bead.radius_m
    v_bead = 4.0 / 3.0 * math.pi * r**3
    rho_c = fill.insert_radius_m - r
    height = 0.5 * r + 2 * r + fill.count * v_bead / (LIGGGHTS_INSERT_FRACTION * math.pi * rho_c**2)
    return max(height, fill.height_m)


def _bed_numbers(s, backend: str, fill: D.LatticeFill) -> BedNumbers:
    r = s.bead.radius_m
    g = D.settle_gravity_m_s2(s)
    dt = D.bed_timestep_s(s)
    m_b = D.bead_mass_kg(s)
    t_fall = math.sqrt(2.0 * fill.height_m / g)
    t_max = s.settle.max_time_s if s.settle.max_time_s is not None else 20.0 * t_fall
    height = liggghts_insert_height_m(s, fill)
    min_steps, max_steps = steps_of(t_fall, dt), steps_of(t_max, dt)
    # the engine's hook: LIGGGHTS waits for the free fall of its (taller) random insertion column
    column_steps = int(round(math.sqrt(2.0 * height / g) / dt))
    min_steps = engine_backend(backend).settle_min_steps(min_steps, max_steps, column_steps)
    return BedNumbers(
        **_deck_numbers(s, g, D.bed_youngs_modulus_Pa(s), dt),
        friction=s.settle.friction if s.settle.friction is not None else s.material.friction,
        fall_time_s=t_fall,
        max_time_s=t_max,
        min_steps=min_steps,
        max_steps=max_steps,
        check_steps=steps_of(t_fall / 20.0, dt),
        ke_per_bead_J=s.settle.ke_per_bead_threshold * m_b * g * r,
        thermo_every_steps=min(
            steps_of(t_fall / 10.0, dt), progress_cap_steps(fill.count + 1, backend)
        ),
        jitter_m=0.45 * (fill.spacing_m - 2 * r),
        initial_speed_m_s=0.1 * math.sqrt(g * r),
        initial_temperature_K=m_b * 0.01 * g * r / (3.0 * BOLTZMANN_J_K),
        liggghts_insert_bottom_m=0.5 * r,
        liggghts_insert_height_m=height,
        settle_steps_fraction=fast_settle_fraction(s, backend),
    )


def fast_settle_fraction(s, backend: str) -> float:
    """Settling steps of a fast bed (settle.protocol = "fast") over those of a pour of the same
    beads at the same friction: the backend's measured `fast_settle_fraction`
    (data/throughput.json); 1 for every other protocol."""
    if s.settle.protocol != "fast":
        return 1.0
    return float(throughput(backend).get("fast_settle_fraction", 1.0))


def _sink_numbers(s, backend: str, fill: D.LatticeFill) -> SinkNumbers:
    """The sink deck's numbers (SinkNumbers) at g_eff."""
    r, R, g = s.bead.radius_m, s.intruder.radius_m, s.g_eff_m_s2
    dt = D.timestep_s(s, g)
    t_eq, t_max, traj_dt, thermo_dt = sink_times(s)
    steps = sink_output_steps(s, backend, fill, dt)
    window = steps["rest_window_steps"]
    deck = _deck_numbers(s, g, D.youngs_modulus_used_Pa(s, g), dt, sink=True)
    ff = s.farfield
    return SinkNumbers(
        **deck,
        **steps,
        equilibrate_time_s=t_eq,
        equilibrate_steps=steps_of(t_eq, dt, minimum=0),
        max_time_s=t_max,
        max_steps=steps_of(t_max, dt, minimum=window),
        trajectory_interval_s=traj_dt,
        thermo_interval_s=thermo_dt,
        rest_hold_speed_fraction=D.REST_V_FRAC,
        guard_every_steps=max(1, window // 20),
        rest_speed_m_s=s.stop.rest_speed_fraction * math.sqrt(g * R),
        floor_margin_m=s.stop.floor_margin_m if s.stop.floor_margin_m is not None else 2 * r,
        bed_dump_every_steps=steps_of(s.output.bed_dump_interval_s, dt)
        if s.output.bed_dump_interval_s
        else 0,
        wall_friction=s.material.wall_friction
        if s.material.wall_friction is not None
        else s.material.friction,
        kt_linear_N_m=linear_tangential_N_m(s, deck["contact"]),
        quench_time_s=max(t_eq, 10 * dt) / 10.0,
        quench_gamma_kg_s=D.bead_mass_kg(s) / (max(t_eq, 10 * dt) / 10.0),
        farfield_radius_m=(
            ff.frozen_outside_radius_m
            if ff.frozen_outside_radius_m is not None
            else s.container.radius_m + 4 * r
        ),
        farfield_floor_m=ff.frozen_below_m if ff.frozen_below_m is not None else -4 * r,
    )


def linear_tangential_N_m(s, contact: Optional[Contact] = None) -> float:
    """Constant k_t [N/m] equal to Mindlin's k_t a at a typical bead contact: a = sqrt(R_eff delta),
    with delta the Hertz overlap (F = kn sqrt(R_eff) delta^3/2) under the weight of half the bed's
    depth on one bead, F = rho phi g_eff (H/2) (2 r)^2 (R_eff = r/2; kn, kt of the sink's
    contact)."""
    c = contact or Contact.of(s, s.g_eff_m_s2, D.youngs_modulus_used_Pa(s), sink=True)
    r = s.bead.radius_m
    r_eff = r / 2.0
    force_N = (
        s.bead.density_kg_m3
        * s.container.packing_fraction
        * s.g_eff_m_s2
        * 0.5
        * s.container.bed_depth_m
        * (2 * r) ** 2
    )
    delta = (force_N / (c.kn_Pa * math.sqrt(r_eff))) ** (2.0 / 3.0)
    return c.kt_Pa * math.sqrt(r_eff * delta)


__all__ = [
    "Derived",
    "DeckNumbers",
    "BedNumbers",
    "SinkNumbers",
    "Contact",
    "throughput_table",
    "progress_cap_steps",
    "PROGRESS_WALL_S",
    "steps_of",
    "liggghts_insert_height_m",
    "LIGGGHTS_INSERT_FRACTION",
    "throughput",
    "settle_factor",
    "expected_bed_steps",
]
