"""Template variables: the one place that says what a deck template may use.

Every variable handed to a template is declared here once, with its unit,
meaning and where it comes from (``VARIABLES``); docs/templates.md is
generated from this table (``sinkdem templates doc``) and a test checks that
every variable a shipped template uses is declared here. Values are computed
from the validated scene only: numbers, booleans, and strings that are fixed
tokens of this module (file names, enum values), never free user text.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources

from orchestrator import __version__
from orchestrator import scene as S
from orchestrator.scene.derived import lattice_fill  # noqa: F401 (re-exported)


@dataclass(frozen=True)
class Var:
    name: str
    unit: str
    meaning: str
    source: str
    decks: str = "all"  # which decks get it: all | bed | sink | collide | bed,sink


def _v(name, unit, meaning, source, decks="all"):
    return Var(name, unit, meaning, source, decks)


VARIABLES: list[Var] = [
    _v("sinkdem_version", "-", "sinkdem version that rendered the deck", "package"),
    _v("deck", "-", "which deck this is: bed, sink or collide", "renderer"),
    _v("backend", "-", "engine the deck is for: lammps or liggghts", "--backend"),
    _v("scene_name", "-", "scene name (a checked identifier)", "name"),
    _v("spec_hash", "-", "hash of the resolved scene and backend", "spec.spec_hash", "bed,sink"),
    _v("bed_key", "-", "hash of what shapes the bed", "spec.bed_key", "bed,sink"),
    _v("seed", "-", "user seed (positive integer)", "seed", "bed,sink"),
    _v("seed_jitter", "-", "derived seed for the lattice jitter (LAMMPS)", "seed", "bed,sink"),
    _v("seed_velocity", "-", "derived seed for the initial bead velocities", "seed", "bed,sink"),
    _v("seed_primes", "-", "three derived primes > 10000 for LIGGGHTS insertion fixes", "seed", "bed,sink"),
    # beads and material
    _v("bead_radius_m", "m", "bead radius r", "bead.radius_m"),
    _v("bead_diameter_m", "m", "bead diameter 2r", "bead.radius_m"),
    _v("bead_density_kg_m3", "kg/m3", "bead density rho", "bead.density_kg_m3"),
    _v("bead_mass_kg", "kg", "bead mass 4/3 pi r^3 rho", "bead"),
    _v("bead_count", "-", "beads the insertion lattice creates (exact)", "container, settle", "bed,sink"),
    _v("youngs_modulus_Pa", "Pa", "Young's modulus E used (after the stiffness policy)", "material, numerics"),
    _v("poisson_ratio", "-", "Poisson's ratio nu", "material.poisson_ratio"),
    _v("restitution", "-", "normal coefficient of restitution e", "material.restitution"),
    _v("friction", "-", "Coulomb friction of this deck (bed: settle.friction or material.friction)", "material, settle"),
    _v("kt_over_kn", "-", "tangential/normal stiffness ratio", "material.kt_over_kn"),
    _v("gammat_over_gamman", "-", "tangential/normal damping ratio", "material.gammat_over_gamman"),
    _v("rolling_friction", "-", "rolling-resistance coefficient (0 = none emitted)", "material.rolling_friction"),
    _v("kn_Pa", "Pa", "LAMMPS Hertz normal stiffness 4/3 E/(2(1-nu^2)) (F = kn a delta, a = sqrt(R_eff delta))", "material"),
    _v("kt_Pa", "Pa", "Mindlin tangential stiffness kt_over_kn * kn_Pa", "material"),
    _v("pair_variant", "-", "LAMMPS pair style: granular or gran_hertz_history", "numerics.pair_variant"),
    _v("legacy_kn_N_m", "N/m", "kn of gran/hertz/history: 4/3 E/(2(1-nu^2)) in its sqrt(R_eff) convention", "material"),
    _v("legacy_kt_N_m", "N/m", "kt of gran/hertz/history", "material"),
    _v("legacy_gamman_1_ms", "1/(m s)", "gamma_n of gran/hertz/history giving restitution e at the expected impact speed", "material"),
    _v("legacy_gammat_1_ms", "1/(m s)", "gamma_t of gran/hertz/history", "material"),
    # container and box
    _v("container_radius_m", "m", "container radius lambda", "container.radius_m"),
    _v("box_half_width_m", "m", "half width of the simulation box in x and y", "container"),
    _v("box_bottom_m", "m", "box bottom (below the floor at z = 0)", "bead"),
    _v("box_top_m", "m", "box top", "container, intruder"),
    _v("neighbor_skin_m", "m", "neighbour-list skin", "numerics.neighbor_skin_over_radius"),
    _v("neighbor_every_steps", "steps", "neighbour-list rebuild test interval (neigh_modify every)", "numerics.neighbor_every_steps"),
    _v("neighbor_delay_steps", "steps", "no neighbour-list rebuild within this many steps of the last (neigh_modify delay)", "numerics.neighbor_delay_steps"),
    _v("timestep_s", "s", "integration timestep dt", "numerics"),
    # insertion
    _v("lattice_spacing_m", "m", "spacing of the simple-cubic insertion lattice", "settle.insert_packing_fraction", "bed"),
    _v("insert_radius_m", "m", "radius of the insertion cylinder", "container", "bed"),
    _v("insert_height_m", "m", "top of the insertion column (layers x spacing)", "container, settle", "bed"),
    _v("insert_layers", "-", "lattice layers in the insertion column", "container, settle", "bed"),
    _v("jitter_m", "m", "random displacement amplitude of inserted beads per axis", "settle", "bed"),
    _v("initial_speed_m_s", "m/s", "rms of the random initial bead velocities: 0.1 sqrt(g r)", "settle", "bed"),
    _v("initial_temperature_K", "K", "velocity-create temperature giving initial_speed_m_s: k_B T = m v^2 / 3", "settle", "bed"),
    # settling
    _v("settle_gravity_m_s2", "m/s2", "gravity while the bed settles", "settle.gravity", "bed"),
    _v("gravity_m_s2", "m/s2", "gravity of this deck (bed: settling gravity, sink: g_eff)", "settle.gravity, g_eff_m_s2", "bed,sink"),
    _v("settle_min_steps", "steps", "no rest test before this step (free-fall time of the column)", "settle", "bed"),
    _v("settle_max_steps", "steps", "settling step limit", "settle.max_time_s", "bed"),
    _v("settle_check_steps", "steps", "rest test interval while settling", "settle", "bed"),
    _v("settle_ke_per_bead_J", "J", "bed at rest below this mean KE per bead", "settle.ke_per_bead_threshold", "bed"),
    _v("bed_data_file", "-", "file the settled bed is handed over in (write_data / read_data)", "fixed", "bed,sink"),
    # sink
    _v("g_eff_m_s2", "m/s2", "effective gravity of the sink run", "g_eff_m_s2", "sink"),
    _v("equilibrate_steps", "steps", "re-equilibration at g_eff before release", "settle.equilibrate_time_s", "sink"),
    _v("intruder_radius_m", "m", "intruder radius R", "intruder.radius_m", "sink"),
    _v("intruder_diameter_m", "m", "intruder diameter 2R", "intruder.radius_m", "sink"),
    _v("intruder_density_kg_m3", "kg/m3", "intruder density", "intruder.density_kg_m3", "sink"),
    _v("intruder_mass_kg", "kg", "intruder mass m", "intruder", "sink"),
    _v("release_gap_m", "m", "gap between the intruder and the highest bead under it at release", "intruder.release_gap_m", "sink"),
    _v("touch_reach_m", "m", "R + r: lateral reach of beads the intruder can touch", "bead, intruder", "sink"),
    _v("traj_every_steps", "steps", "intruder output interval", "output.trajectory_interval_s", "sink"),
    _v("traj_file", "-", "raw intruder output file (step t_rel zc vz fz)", "fixed", "sink"),
    _v("thermo_every_steps", "steps", "thermo output interval", "output.thermo_interval_s", "sink,bed"),
    _v("rest_window_steps", "steps", "window of the at-rest test; also the stop-check interval", "stop.rest_window_factor", "sink"),
    _v("guard_every_steps", "steps", "overlap blow-up guard interval", "stop.rest_window_factor", "sink"),
    _v("energy_guard_every_steps", "steps", "energy-bound blow-up guard interval", "fixed", "sink"),
    _v("rest_sample_steps", "steps", "sampling interval of the speed inside the window", "stop", "sink"),
    _v("rest_speed_m_s", "m/s", "at rest below this window-mean speed: rest_speed_fraction sqrt(g_eff R)", "stop.rest_speed_fraction", "sink"),
    _v("floor_margin_m", "m", "reached_floor when the intruder's lowest point is this close to the floor", "stop.floor_margin_m", "sink"),
    _v("sink_max_steps", "steps", "sink-phase step limit", "stop.max_time_s", "sink"),
    _v("fixed_run", "-", "ignore the at-rest test and run sink_max_steps", "stop.fixed_run", "sink"),
    _v("max_overlap_fraction", "-", "blow-up when a bead-bead overlap exceeds this fraction of r", "fixed", "sink"),
    _v("bed_dump_every_steps", "steps", "full-bed dump interval (0 = no dump)", "output.bed_dump_interval_s", "sink"),
    _v("checkpoint_every_steps", "steps", "restart-point interval (0 = none)", "output.checkpoint_interval_s", "sink"),
    _v("rest_dump", "-", "true when the sink deck ends with a snapshot of every atom (sink_rest.in.j2)", "output.snapshot_at_rest, output.contact_forces", "sink"),
    _v("contact_dump", "-", "true when that snapshot also writes every contact (ids, distance, normal force)", "output.contact_forces", "sink"),
    _v("rest_dump_file", "-", "file of the snapshot of every atom at the end of the sink", "fixed", "sink"),
    _v("contacts_dump_file", "-", "file of the contacts at the end of the sink", "fixed", "sink"),
    _v("wall_friction", "-", "friction of the container wall during the sink (material.wall_friction or friction)", "material", "sink"),
    _v("wall_friction_override", "-", "true when the sink's wall friction differs from the bead friction", "material.wall_friction", "sink"),
    _v("tangential_model", "-", "tangential spring of the sink: mindlin or linear_history", "material.tangential_model", "sink"),
    _v("kt_linear_N_m", "N/m", "constant tangential stiffness of linear_history: kt_Pa sqrt(R_eff delta) at the overlap of a bead under half the bed's depth", "material", "sink"),
    _v("quench_bed", "-", "true when the bed was packed at another E (settle.youngs_modulus_Pa): damped re-equilibration", "settle.youngs_modulus_Pa", "sink"),
    _v("bed_youngs_modulus_Pa", "Pa", "E the bed was packed with", "settle.youngs_modulus_Pa", "sink"),
    _v("quench_time_s", "s", "per-bead time constant m_b / gamma of the damped re-equilibration: equilibrate time / 10", "settle", "sink"),
    _v("quench_gamma_kg_s", "kg/s", "fix viscous gamma of the damped re-equilibration: m_b / quench_time_s", "settle", "sink"),
    _v("farfield", "-", "true when beads far from the intruder's path are frozen at release", "farfield", "sink"),
    _v("farfield_radius_m", "m", "beads farther than this from the axis at release are frozen", "farfield.frozen_outside_radius_m", "sink"),
    _v("farfield_floor_m", "m", "beads below this height at release are frozen", "farfield.frozen_below_m", "sink"),
    _v("resume", "-", "true when the deck continues from a restart point", "runner", "sink"),
    _v("resume_file", "-", "restart file to continue from (empty unless resume)", "runner", "sink"),
    _v("resume_t_release_s", "s", "engine time of the release, carried over to a resumed run", "runner", "sink"),
    _v("resume_energy_bound_J", "J", "blow-up energy bound of the original run, carried over", "runner", "sink"),
    # collision check
    _v("collide_speed_m_s", "m/s", "impact speed of the binary-collision check", "--speed", "collide"),
    _v("collide_steps", "steps", "length of the collision run", "--speed", "collide"),
    _v("collide_gap_m", "m", "initial surface gap of the colliding beads", "fixed", "collide"),
    _v("collide_box_m", "m", "half width of the collision box", "bead", "collide"),
]

from orchestrator.decks.liggghts_context import LIGGGHTS_VARIABLES, liggghts_context  # noqa: E402

VARIABLES += LIGGGHTS_VARIABLES
VAR_NAMES = {v.name for v in VARIABLES}

BED_DATA_FILE = "bed.data"
TRAJ_FILE = "traj.raw"
REST_DUMP_FILE = "dump.rest.gz"          # every atom at the end of the sink (output.snapshot_at_rest)
CONTACTS_DUMP_FILE = "dump.contacts.gz"  # every contact at the end of the sink (output.contact_forces)
MAX_OVERLAP_FRACTION = 0.1
ENERGY_GUARD_EVERY_STEPS = 10
BOLTZMANN_J_K = 1.380649e-23


def _is_prime(n: int) -> bool:
    if n < 2:
        return False
    if n % 2 == 0:
        return n == 2
    f = 3
    while f * f <= n:
        if n % f == 0:
            return False
        f += 2
    return True


def _next_prime(n: int) -> int:
    while not _is_prime(n):
        n += 1
    return n


def derived_seeds(seed: int) -> dict:
    """Deterministic per-purpose seeds from the user seed (LIGGGHTS wants primes > 10000)."""
    primes = [_next_prime(10007 + (seed * 7919 + k * 104729) % 9_000_000) for k in range(3)]
    return {"seed_jitter": 1 + (seed * 2654435761) % 900_000_000,
            "seed_velocity": 1 + (seed * 40503 + 12345) % 900_000_000,
            "seed_primes": primes}


PROGRESS_WALL_S = 4.0
"""Thermo lines (the progress feed) at least every this many seconds of wall time, predicted."""


@lru_cache(maxsize=1)
def throughput_table() -> dict:
    """Measured cost per particle-step of each backend on this machine (data/throughput.json)."""
    return json.loads(resources.files("orchestrator").joinpath("data/throughput.json").read_text())


def progress_cap_steps(particles: int, backend: str = "lammps") -> int:
    """Most steps between two thermo lines so that progress refreshes every PROGRESS_WALL_S of wall
    time on one core: PROGRESS_WALL_S / (per_step_s + per_particle_step_s N), at least 10.
    Small scenes never reach the cap (their thermo interval is set by simulated time)."""
    tab = throughput_table().get(backend, throughput_table()["lammps"])
    per_step = tab["per_step_s"] + tab.get("sink_per_particle_step_s", tab["per_particle_step_s"]) * particles
    return max(10, int(PROGRESS_WALL_S / max(per_step, 1e-12)))


def _steps(t_s: float, dt: float, minimum: int = 1) -> int:
    return max(minimum, int(round(t_s / dt)))


def contact_constants(s: S.Scene, g_m_s2: float | None = None, youngs_modulus_Pa: float | None = None) -> dict:
    """Stiffness constants of the LAMMPS Hertz/Mindlin model and the legacy gran/hertz/history,
    with the stiffness used at gravity g (default g_eff) unless E is given."""
    E = S.youngs_modulus_used_Pa(s, g_m_s2) if youngs_modulus_Pa is None else youngs_modulus_Pa
    nu = s.material.poisson_ratio
    kn = 4.0 / 3.0 * E / (2.0 * (1.0 - nu * nu))
    kt = s.material.kt_over_kn * kn
    # gran/hertz/history: F = sqrt(delta) sqrt(Reff) (kn delta - meff gamma_n v_n); e depends on speed.
    # Pick gamma_n so that a bead-bead impact at the expected speed sqrt(g R) has restitution e
    # (linear-damping estimate for the Hertz spring at that impact).
    r = s.bead.radius_m
    m_eff = S.bead_mass_kg(s) / 2.0
    r_eff = r / 2.0
    v_imp = math.sqrt((s.g_eff_m_s2 if g_m_s2 is None else g_m_s2) * s.intruder.radius_m)
    d_max = (15.0 * m_eff * v_imp ** 2 / (16.0 * (kn * 0.75) * math.sqrt(r_eff))) ** 0.4
    k_lin = kn * math.sqrt(r_eff * d_max)  # effective linear stiffness at the peak overlap
    ln_e = math.log(s.material.restitution)
    gamma_lin = -2.0 * ln_e * math.sqrt(k_lin / m_eff) / math.sqrt(math.pi ** 2 + ln_e ** 2)  # 1/s
    gamma_n = gamma_lin / math.sqrt(r_eff * d_max)  # per (m s) in the sqrt(Reff delta) convention
    return {"kn_Pa": kn, "kt_Pa": kt, "legacy_kn_N_m": kn, "legacy_kt_N_m": kt,
            "legacy_gamman_1_ms": gamma_n,
            "legacy_gammat_1_ms": s.material.gammat_over_gamman * gamma_n}


def linear_tangential_N_m(s: S.Scene) -> float:
    """Constant k_t [N/m] equal to Mindlin's k_t a at a typical bead contact: a = sqrt(R_eff delta), with
    delta the Hertz overlap (F = kn sqrt(R_eff) delta^3/2) under the weight of half the bed's depth
    on one bead, F = rho phi g (H/2) (2 r)^2 (R_eff = r/2, kn and kt of contact_constants)."""
    c = contact_constants(s)
    r = s.bead.radius_m
    r_eff = r / 2.0
    force_N = s.bead.density_kg_m3 * s.container.packing_fraction * s.g_eff_m_s2 * 0.5 * \
        s.container.bed_depth_m * (2 * r) ** 2
    delta = (force_N / (c["kn_Pa"] * math.sqrt(r_eff))) ** (2.0 / 3.0)
    return c["kt_Pa"] * math.sqrt(r_eff * delta)


def deck_context(s: S.Scene, kind: str, *, backend: str = "lammps", templates_dir=None, **extra) -> dict:
    """All variables of one deck, computed from a validated scene."""
    g_deck = S.settle_gravity_m_s2(s) if kind == "bed" else s.g_eff_m_s2  # the bed settles with its own stiffness
    E_deck = S.bed_youngs_modulus_Pa(s) if kind == "bed" else S.youngs_modulus_used_Pa(s, g_deck)
    dt = S.bed_timestep_s(s) if kind == "bed" else S.timestep_s(s, g_deck)
    fill = lattice_fill(s)
    ctx = _geometry_context(s, kind, backend, E_deck, dt, fill)
    ctx.update(contact_constants(s, g_deck, E_deck))
    if kind in ("bed", "sink"):
        target = S.Target.of(s, backend, templates_dir)
        ctx.update({"spec_hash": target.spec_hash, "bed_key": target.bed_key,
                    "seed": s.seed, "bead_count": fill.count, "bed_data_file": BED_DATA_FILE,
                    **derived_seeds(s.seed)})
    if kind == "bed":
        ctx.update(_bed_context(s, fill, dt, backend))
    elif kind == "sink":
        ctx.update(_sink_context(s, fill, dt, backend))
    # kind "collide": filled by collide.collide_context
    if backend == "liggghts":
        ctx.update(liggghts_context(s, kind, ctx))
    ctx.update(extra)
    unknown = set(ctx) - VAR_NAMES
    if unknown:
        raise KeyError(f"undeclared template variables {sorted(unknown)}: declare them in VARIABLES")
    return ctx


def _geometry_context(s: S.Scene, kind: str, backend: str, E_deck: float, dt: float, fill) -> dict:
    """Variables of every deck: beads, material, box, neighbour lists and the timestep."""
    r = s.bead.radius_m
    R = s.intruder.radius_m
    return {
        "sinkdem_version": __version__, "deck": kind, "backend": backend, "scene_name": s.name,
        "bead_radius_m": r, "bead_diameter_m": 2 * r, "bead_density_kg_m3": s.bead.density_kg_m3,
        "bead_mass_kg": S.bead_mass_kg(s),
        "youngs_modulus_Pa": E_deck, "poisson_ratio": s.material.poisson_ratio,
        "restitution": s.material.restitution, "friction": s.material.friction,
        "kt_over_kn": s.material.kt_over_kn, "gammat_over_gamman": s.material.gammat_over_gamman,
        "rolling_friction": s.material.rolling_friction, "pair_variant": s.numerics.pair_variant,
        "container_radius_m": s.container.radius_m,
        "box_half_width_m": s.container.radius_m + 4 * r,
        "box_bottom_m": -4 * r,
        "box_top_m": fill.height_m + 2 * R + s.intruder.release_gap_m + 8 * r,
        "neighbor_skin_m": s.numerics.neighbor_skin_over_radius * r,
        "neighbor_every_steps": s.numerics.neighbor_every_steps,
        "neighbor_delay_steps": s.numerics.neighbor_delay_steps,
        "timestep_s": dt,
    }


def _bed_context(s: S.Scene, fill, dt: float, backend: str) -> dict:
    """Variables of the bed deck: insertion lattice, settling gravity and the settle rule."""
    r = s.bead.radius_m
    ctx = {}
    g_settle = S.settle_gravity_m_s2(s)
    t_fall = math.sqrt(2.0 * fill.height_m / g_settle)
    t_max = s.settle.max_time_s if s.settle.max_time_s is not None else 20.0 * t_fall
    if s.settle.friction is not None:
        ctx["friction"] = s.settle.friction
    ctx.update({
        "lattice_spacing_m": fill.spacing_m, "insert_radius_m": fill.insert_radius_m,
        "insert_height_m": fill.height_m, "insert_layers": fill.layers,
        "jitter_m": 0.45 * (fill.spacing_m - 2 * r),
        "initial_speed_m_s": 0.1 * math.sqrt(g_settle * r),
        "initial_temperature_K": S.bead_mass_kg(s) * 0.01 * g_settle * r / (3.0 * BOLTZMANN_J_K),
        "gravity_m_s2": g_settle,
        "settle_gravity_m_s2": g_settle,
        "settle_min_steps": _steps(t_fall, dt),
        "settle_max_steps": _steps(t_max, dt),
        "settle_check_steps": _steps(t_fall / 20.0, dt),
        "settle_ke_per_bead_J": s.settle.ke_per_bead_threshold * S.bead_mass_kg(s) * g_settle * r,
        "thermo_every_steps": min(_steps(t_fall / 10.0, dt), progress_cap_steps(fill.count + 1, backend)),
    })
    return ctx


def _sink_contact_and_snapshot(s: S.Scene) -> dict:
    """The sink's own contact options (wall friction, tangential law) and the opt-in snapshot at rest."""
    return {
        "rest_dump": s.output.rest_snapshot, "contact_dump": s.output.contact_forces,
        "rest_dump_file": REST_DUMP_FILE, "contacts_dump_file": CONTACTS_DUMP_FILE,
        "wall_friction": (s.material.wall_friction if s.material.wall_friction is not None
                          else s.material.friction),
        "wall_friction_override": s.material.wall_friction is not None,
        "tangential_model": s.material.tangential_model,
        "kt_linear_N_m": linear_tangential_N_m(s),
    }


def _sink_context(s: S.Scene, fill, dt: float, backend: str) -> dict:
    """Variables of the sink deck: re-equilibration, intruder, outputs, stop rule, guards, far field."""
    r = s.bead.radius_m
    R = s.intruder.radius_m
    g = s.g_eff_m_s2
    t_expect = S.expected_sink_time_s(s)
    ctx = {}
    t_scale = S.sink_time_scale_s(s)
    depth = s.container.bed_depth_m
    if s.settle.equilibrate_time_s is not None:
        t_eq = s.settle.equilibrate_time_s
    else:
        t_eq = 0.0 if s.settle.gravity == "g_eff" else 0.25 * math.sqrt(depth / g)
    t_max = (s.stop.max_time_s if s.stop.max_time_s is not None
             else 20.0 * t_scale + 6.0 * math.sqrt(depth / g))
    traj_dt = (s.output.trajectory_interval_s if s.output.trajectory_interval_s is not None
               else 1e-4 * math.sqrt(9.80665 / g))
    window = _steps(s.stop.rest_window_factor * t_scale, dt, minimum=10)
    sample = max(1, window // 200)
    window = sample * (window // sample)  # fix ave/time wants a whole number of samples
    thermo_dt = (s.output.thermo_interval_s if s.output.thermo_interval_s is not None
                 else t_expect / 100.0)
    ctx.update({
        "g_eff_m_s2": g, "gravity_m_s2": g, "equilibrate_steps": _steps(t_eq, dt, minimum=0),
        "intruder_radius_m": R, "intruder_diameter_m": 2 * R,
        "intruder_density_kg_m3": s.intruder.density_kg_m3, "intruder_mass_kg": S.intruder_mass_kg(s),
        "release_gap_m": s.intruder.release_gap_m, "touch_reach_m": R + r,
        "traj_every_steps": _steps(traj_dt, dt), "traj_file": TRAJ_FILE,
        "thermo_every_steps": (_steps(thermo_dt, dt) if s.output.thermo_interval_s is not None
                               else min(_steps(thermo_dt, dt), progress_cap_steps(fill.count + 1, backend))),
        "rest_window_steps": window, "rest_sample_steps": sample,
        "guard_every_steps": max(1, window // 20), "energy_guard_every_steps": ENERGY_GUARD_EVERY_STEPS,
        "rest_speed_m_s": s.stop.rest_speed_fraction * math.sqrt(g * R),
        "floor_margin_m": s.stop.floor_margin_m if s.stop.floor_margin_m is not None else 2 * r,
        "sink_max_steps": _steps(t_max, dt, minimum=window),
        "fixed_run": s.stop.fixed_run,
        "max_overlap_fraction": MAX_OVERLAP_FRACTION,
        "bed_dump_every_steps": (_steps(s.output.bed_dump_interval_s, dt)
                                 if s.output.bed_dump_interval_s else 0),
        "checkpoint_every_steps": (_steps(s.output.checkpoint_interval_s, dt)
                                   if s.output.checkpoint_interval_s else 0),
        **_sink_contact_and_snapshot(s),
        "quench_bed": S.bed_has_own_numerics(s),
        "bed_youngs_modulus_Pa": S.bed_youngs_modulus_Pa(s),
        "quench_time_s": max(t_eq, 10 * dt) / 10.0,
        "quench_gamma_kg_s": S.bead_mass_kg(s) / (max(t_eq, 10 * dt) / 10.0),
        "farfield": s.farfield.active,
        "farfield_radius_m": (s.farfield.frozen_outside_radius_m if s.farfield.frozen_outside_radius_m
                              is not None else s.container.radius_m + 4 * r),
        "farfield_floor_m": s.farfield.frozen_below_m if s.farfield.frozen_below_m is not None else -4 * r,
        "resume": False, "resume_file": "", "resume_t_release_s": 0.0, "resume_energy_bound_J": 0.0,
    })
    # the check interval must divide the checkpoint interval so a resumed run checks at the same steps
    if ctx["checkpoint_every_steps"]:
        ctx["checkpoint_every_steps"] = max(1, round(ctx["checkpoint_every_steps"] / window)) * window
    return ctx


def templates_doc() -> str:
    """docs/templates.md, generated from VARIABLES and the scene fields (so it cannot drift)."""
    lines = ["# Template variables", "",
             "Generated by `sinkdem templates doc` from `orchestrator/decks/variables.py`; a test checks",
             "that this file is current and that every variable a shipped template uses is listed.",
             "Values are computed from the validated scene; numbers are written in exact shortest",
             "round-trip form, strings are fixed tokens. Override any template by putting a file of",
             "the same relative name (for example `lammps/contact.j2`) in a folder given with",
             "`--templates DIR` or a `templates` entry of a campaign file.", "",
             "| variable | unit | meaning | from | decks |", "|---|---|---|---|---|"]
    for v in VARIABLES:
        lines.append(f"| `{v.name}` | {v.unit} | {v.meaning} | {v.source} | {v.decks} |")
    lines += ["", "Template globals: `refuse(message)` stops rendering with a clear error "
              "(a template may refuse an input combination).", "",
              "## Scene fields", "", "| field | default | valid | meaning |", "|---|---|---|---|"]
    for row in S.field_docs():
        lines.append(f"| `{row['path']}` | {row['default']} | {row['range']} | {row['meaning']} |")
    return "\n".join(lines) + "\n"
