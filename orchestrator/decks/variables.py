"""Template variables: the one place that says what a deck template may use.

Every variable handed to a template is declared here once, with its unit,
meaning and where it comes from (``VARIABLES``); docs/templates.md is
generated from this table (``sinkdem templates doc``) and a test checks that
every variable a shipped template uses is declared here. Values are formatted
from the target's `Derived` numbers (scene/numbers.py, where each is computed
once) and the validated scene: numbers, booleans, and strings that are fixed
tokens of this module (file names, enum values), never free user text.
"""

from __future__ import annotations

from dataclasses import dataclass

from orchestrator import __version__
from orchestrator import scene as S
from orchestrator.engines import registry
from orchestrator.scene.derived import lattice_fill  # noqa: F401 (re-exported)
from orchestrator.scene.numbers import (
    Contact,
    DeckNumbers,
    Derived,  # noqa: F401 (re-exported)
)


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
    _v(
        "seed_primes",
        "-",
        "three derived primes > 10000 for LIGGGHTS insertion fixes",
        "seed",
        "bed,sink",
    ),
    # beads and material
    _v("bead_radius_m", "m", "bead radius r", "bead.radius_m"),
    _v("bead_diameter_m", "m", "bead diameter 2r", "bead.radius_m"),
    _v("bead_density_kg_m3", "kg/m3", "bead density rho", "bead.density_kg_m3"),
    _v("bead_mass_kg", "kg", "bead mass 4/3 pi r^3 rho", "bead"),
    _v(
        "bead_count",
        "-",
        "beads the insertion lattice creates (exact)",
        "container, settle",
        "bed,sink",
    ),
    _v(
        "youngs_modulus_Pa",
        "Pa",
        "Young's modulus E used (after the stiffness policy)",
        "material, numerics",
    ),
    _v("poisson_ratio", "-", "Poisson's ratio nu", "material.poisson_ratio"),
    _v("restitution", "-", "normal coefficient of restitution e", "material.restitution"),
    _v(
        "friction",
        "-",
        "Coulomb friction of this deck (bed: settle.friction or material.friction)",
        "material, settle",
    ),
    _v(
        "kt_over_kn",
        "-",
        "tangential/normal stiffness ratio of this deck (sink, collide: of "
        "material.tangential_law)",
        "material.kt_over_kn, material.tangential_law",
    ),
    _v(
        "gammat_over_gamman",
        "-",
        "tangential/normal damping ratio of this deck (sink, collide: of material.tangential_law)",
        "material.gammat_over_gamman, material.tangential_law",
    ),
    _v(
        "rolling_friction",
        "-",
        "rolling-resistance coefficient (0 = none emitted)",
        "material.rolling_friction",
    ),
    _v(
        "kn_Pa",
        "Pa",
        "LAMMPS Hertz normal stiffness 4/3 E/(2(1-nu^2)) (F = kn a delta, a = sqrt(R_eff delta))",
        "material",
    ),
    _v("kt_Pa", "Pa", "Mindlin tangential stiffness kt_over_kn * kn_Pa", "material"),
    _v(
        "pair_variant",
        "-",
        "LAMMPS pair style: granular or gran_hertz_history",
        "numerics.pair_variant",
    ),
    _v(
        "legacy_kn_N_m",
        "N/m",
        "kn of gran/hertz/history: 4/3 E/(2(1-nu^2)) in its sqrt(R_eff) convention",
        "material",
    ),
    _v("legacy_kt_N_m", "N/m", "kt of gran/hertz/history", "material"),
    _v(
        "legacy_gamman_1_ms",
        "1/(m s)",
        "gamma_n of gran/hertz/history giving restitution e at the expected impact speed",
        "material",
    ),
    _v("legacy_gammat_1_ms", "1/(m s)", "gamma_t of gran/hertz/history", "material"),
    # container and box
    _v("container_radius_m", "m", "container radius lambda", "container.radius_m"),
    _v("box_half_width_m", "m", "half width of the simulation box in x and y", "container"),
    _v("box_bottom_m", "m", "box bottom (below the floor at z = 0)", "bead"),
    _v("box_top_m", "m", "box top", "container, intruder"),
    _v("neighbor_skin_m", "m", "neighbour-list skin", "numerics.neighbor_skin_over_radius"),
    _v(
        "neighbor_every_steps",
        "steps",
        "neighbour-list rebuild test interval (neigh_modify every)",
        "numerics.neighbor_every_steps",
    ),
    _v(
        "neighbor_delay_steps",
        "steps",
        "no neighbour-list rebuild within this many steps of the last (neigh_modify delay)",
        "numerics.neighbor_delay_steps",
    ),
    _v("timestep_s", "s", "integration timestep dt", "numerics"),
    # insertion
    _v(
        "lattice_spacing_m",
        "m",
        "spacing of the simple-cubic insertion lattice",
        "settle.insert_packing_fraction",
        "bed",
    ),
    _v("insert_radius_m", "m", "radius of the insertion cylinder", "container", "bed"),
    _v(
        "insert_height_m",
        "m",
        "top of the insertion column (layers x spacing)",
        "container, settle",
        "bed",
    ),
    _v("insert_layers", "-", "lattice layers in the insertion column", "container, settle", "bed"),
    _v(
        "jitter_m", "m", "random displacement amplitude of inserted beads per axis", "settle", "bed"
    ),
    _v(
        "initial_speed_m_s",
        "m/s",
        "rms of the random initial bead velocities: 0.1 sqrt(g r)",
        "settle",
        "bed",
    ),
    _v(
        "initial_temperature_K",
        "K",
        "velocity-create temperature giving initial_speed_m_s: k_B T = m v^2 / 3",
        "settle",
        "bed",
    ),
    # settling
    _v("settle_gravity_m_s2", "m/s2", "gravity while the bed settles", "settle.gravity", "bed"),
    _v(
        "gravity_m_s2",
        "m/s2",
        "gravity of this deck (bed: settling gravity, sink: g_eff)",
        "settle.gravity, g_eff_m_s2",
        "bed,sink",
    ),
    _v(
        "settle_min_steps",
        "steps",
        "no rest test before this step (free-fall time of the column)",
        "settle",
        "bed",
    ),
    _v("settle_max_steps", "steps", "settling step limit", "settle.max_time_s", "bed"),
    _v("settle_check_steps", "steps", "rest test interval while settling", "settle", "bed"),
    _v(
        "settle_ke_per_bead_J",
        "J",
        "bed at rest below this mean KE per bead",
        "settle.ke_per_bead_threshold",
        "bed",
    ),
    _v(
        "bed_data_file",
        "-",
        "file the settled bed is handed over in (write_data / read_data)",
        "fixed",
        "bed,sink",
    ),
    # sink
    _v("g_eff_m_s2", "m/s2", "effective gravity of the sink run", "g_eff_m_s2", "sink"),
    _v(
        "equilibrate_steps",
        "steps",
        "re-equilibration at g_eff before release",
        "settle.equilibrate_time_s",
        "sink",
    ),
    _v("intruder_radius_m", "m", "intruder radius R", "intruder.radius_m", "sink"),
    _v("intruder_diameter_m", "m", "intruder diameter 2R", "intruder.radius_m", "sink"),
    _v("intruder_density_kg_m3", "kg/m3", "intruder density", "intruder.density_kg_m3", "sink"),
    _v("intruder_mass_kg", "kg", "intruder mass m", "intruder", "sink"),
    _v(
        "release_gap_m",
        "m",
        "gap between the intruder and the highest bead under it at release",
        "intruder.release_gap_m",
        "sink",
    ),
    _v(
        "touch_reach_m",
        "m",
        "R + r: lateral reach of beads the intruder can touch",
        "bead, intruder",
        "sink",
    ),
    _v(
        "traj_every_steps",
        "steps",
        "intruder output interval",
        "output.trajectory_interval_s",
        "sink",
    ),
    _v("traj_file", "-", "raw intruder output file (step t_rel zc vz fz)", "fixed", "sink"),
    _v(
        "thermo_every_steps",
        "steps",
        "thermo output interval",
        "output.thermo_interval_s",
        "sink,bed",
    ),
    _v(
        "rest_window_steps",
        "steps",
        "window of the at-rest test (its mean speed)",
        "stop.rest_window_factor",
        "sink",
    ),
    _v(
        "rest_check_steps",
        "steps",
        "interval of the at-rest tests: the window slides on by this",
        "stop.rest_window_factor",
        "sink",
    ),
    _v(
        "rest_hold_samples",
        "samples",
        "hold test: trajectory samples that must all be slow",
        "bed depth",
        "sink",
    ),
    _v(
        "rest_hold_speed_fraction",
        "1",
        "hold test: slow is speed <= this sqrt(g_eff z)",
        "fixed",
        "sink",
    ),
    _v(
        "resume_zc0_m",
        "m",
        "intruder's release height, carried over to a resumed run",
        "runner",
        "sink",
    ),
    _v(
        "guard_every_steps",
        "steps",
        "overlap blow-up guard interval",
        "stop.rest_window_factor",
        "sink",
    ),
    _v("energy_guard_every_steps", "steps", "energy-bound blow-up guard interval", "fixed", "sink"),
    _v(
        "rest_sample_steps",
        "steps",
        "sampling interval of the speed inside the window",
        "stop",
        "sink",
    ),
    _v(
        "rest_speed_m_s",
        "m/s",
        "at rest below this window-mean speed: rest_speed_fraction sqrt(g_eff R)",
        "stop.rest_speed_fraction",
        "sink",
    ),
    _v(
        "floor_margin_m",
        "m",
        "reached_floor when the intruder's lowest point is this close to the floor",
        "stop.floor_margin_m",
        "sink",
    ),
    _v("sink_max_steps", "steps", "sink-phase step limit", "stop.max_time_s", "sink"),
    _v(
        "fixed_run", "-", "ignore the at-rest test and run sink_max_steps", "stop.fixed_run", "sink"
    ),
    _v(
        "max_overlap_fraction",
        "-",
        "blow-up when a bead-bead overlap exceeds this fraction of r",
        "fixed",
        "sink",
    ),
    _v(
        "bed_dump_every_steps",
        "steps",
        "full-bed dump interval (0 = no dump)",
        "output.bed_dump_interval_s",
        "sink",
    ),
    _v(
        "checkpoint_every_steps",
        "steps",
        "restart-point interval (0 = none)",
        "output.checkpoint_interval_s",
        "sink",
    ),
    _v(
        "rest_dump",
        "-",
        "true when the sink deck ends with a snapshot of every atom (sink_rest.in.j2)",
        "output.snapshot_at_rest, output.contact_forces",
        "sink",
    ),
    _v(
        "contact_dump",
        "-",
        "true when that snapshot also writes every contact (ids, distance, normal force)",
        "output.contact_forces",
        "sink",
    ),
    _v(
        "rest_dump_file",
        "-",
        "file of the snapshot of every atom at the end of the sink",
        "fixed",
        "sink",
    ),
    _v("contacts_dump_file", "-", "file of the contacts at the end of the sink", "fixed", "sink"),
    _v(
        "wall_friction",
        "-",
        "friction of the container wall during the sink (material.wall_friction or friction)",
        "material",
        "sink",
    ),
    _v(
        "wall_friction_override",
        "-",
        "true when the sink's wall friction differs from the bead friction",
        "material.wall_friction",
        "sink",
    ),
    _v(
        "tangential_model",
        "-",
        "tangential spring of the sink: mindlin or linear_history",
        "material.tangential_model",
        "sink",
    ),
    _v(
        "kt_linear_N_m",
        "N/m",
        "constant tangential stiffness of linear_history: kt_Pa sqrt(R_eff delta) at the overlap "
        "of a bead under half the bed's depth",
        "material",
        "sink",
    ),
    _v(
        "quench_bed",
        "-",
        "true when the bed was packed at another E (settle.youngs_modulus_Pa): damped "
        "re-equilibration",
        "settle.youngs_modulus_Pa",
        "sink",
    ),
    _v(
        "bed_youngs_modulus_Pa",
        "Pa",
        "E the bed was packed with",
        "settle.youngs_modulus_Pa",
        "sink",
    ),
    _v(
        "quench_time_s",
        "s",
        "per-bead time constant m_b / gamma of the damped re-equilibration: equilibrate time / 10",
        "settle",
        "sink",
    ),
    _v(
        "quench_gamma_kg_s",
        "kg/s",
        "fix viscous gamma of the damped re-equilibration: m_b / quench_time_s",
        "settle",
        "sink",
    ),
    _v(
        "farfield",
        "-",
        "true when beads far from the intruder's path are frozen at release",
        "farfield",
        "sink",
    ),
    _v(
        "farfield_radius_m",
        "m",
        "beads farther than this from the axis at release are frozen",
        "farfield.frozen_outside_radius_m",
        "sink",
    ),
    _v(
        "farfield_floor_m",
        "m",
        "beads below this height at release are frozen",
        "farfield.frozen_below_m",
        "sink",
    ),
    _v("resume", "-", "true when the deck continues from a restart point", "runner", "sink"),
    _v(
        "resume_file",
        "-",
        "restart file to continue from (empty unless resume)",
        "runner",
        "sink,bed_resume",
    ),
    _v(
        "bed_restart_every_steps",
        "steps",
        "steps between the bed packing's restart points (run/bed_restart.py; 0 = none)",
        "runner",
        "bed_restart,bed_resume",
    ),
    _v(
        "bed_deck_file",
        "-",
        "the bed deck the restart wrapper includes (bed.in)",
        "runner",
        "bed_restart",
    ),
    _v(
        "resume_t_release_s",
        "s",
        "engine time of the release, carried over to a resumed run",
        "runner",
        "sink",
    ),
    _v(
        "resume_energy_bound_J",
        "J",
        "blow-up energy bound of the original run, carried over",
        "runner",
        "sink",
    ),
    # collision check
    _v(
        "collide_speed_m_s",
        "m/s",
        "impact speed of the binary-collision check",
        "--speed",
        "collide",
    ),
    _v(
        "collide_tangential_speed_m_s",
        "m/s",
        "tangential relative speed of the oblique collision check (collide_oblique.in.j2)",
        "--oblique",
        "collide",
    ),
    _v("collide_steps", "steps", "length of the collision run", "--speed", "collide"),
    _v("collide_gap_m", "m", "initial surface gap of the colliding beads", "fixed", "collide"),
    _v("collide_box_m", "m", "half width of the collision box", "bead", "collide"),
]

from orchestrator.decks.fast_context import FAST_VARIABLES, fast_context  # noqa: E402
from orchestrator.decks.release_context import RELEASE_VARIABLES, release_context  # noqa: E402

# each engine's own variables (engines/<name>/backend.py deck_variables), in registry order
VARIABLES += [Var(v.name, v.unit, v.meaning, v.source, v.decks) for v in registry.deck_variables()]
VARIABLES += FAST_VARIABLES + RELEASE_VARIABLES
VAR_NAMES = {v.name for v in VARIABLES}

BED_DATA_FILE = "bed.data"
TRAJ_FILE = "traj.raw"
REST_DUMP_FILE = "dump.rest.gz"  # every atom at the end of the sink (output.snapshot_at_rest)
CONTACTS_DUMP_FILE = (
    "dump.contacts.gz"  # every contact at the end of the sink (output.contact_forces)
)
MAX_OVERLAP_FRACTION = 0.1
ENERGY_GUARD_EVERY_STEPS = 10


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
    return {
        "seed_jitter": 1 + (seed * 2654435761) % 900_000_000,
        "seed_velocity": 1 + (seed * 40503 + 12345) % 900_000_000,
        "seed_primes": primes,
    }


def contact_vars(c: Contact) -> dict:
    """The contact constants of one deck as template variables."""
    return {
        "youngs_modulus_Pa": c.youngs_modulus_Pa,
        "kn_Pa": c.kn_Pa,
        "kt_Pa": c.kt_Pa,
        "kt_over_kn": c.kt_over_kn,
        "gammat_over_gamman": c.gammat_over_gamman,
        "legacy_kn_N_m": c.kn_Pa,
        "legacy_kt_N_m": c.kt_Pa,
        "legacy_gamman_1_ms": c.legacy_gamman_1_ms,
        "legacy_gammat_1_ms": c.legacy_gammat_1_ms,
    }


def deck_context(
    s: S.Scene, kind: str, *, backend: str = registry.DEFAULT_ENGINE, templates_dir=None, **extra
) -> dict:
    """All variables of one deck of a scene (thin form of `target_context`: tests, the collide
    check)."""
    return target_context(S.Target.of(s, backend, templates_dir), kind, **extra)


def target_context(target: S.Target, kind: str, **extra) -> dict:
    """All variables of one deck, formatted from the target's `Derived` numbers."""
    s, backend, d = target.scene, target.backend, target.derived
    deck = (
        d.bed if kind == "bed" else d.sink
    )  # the collide deck has the sink's stiffness and timestep
    ctx = _geometry_context(s, kind, backend, d, deck)
    ctx.update(contact_vars(deck.contact))
    if kind in ("bed", "sink"):
        ctx.update(
            {
                "spec_hash": target.spec_hash,
                "bed_key": target.bed_key,
                "seed": s.seed,
                "bead_count": d.bead_count,
                "bed_data_file": BED_DATA_FILE,
                **derived_seeds(s.seed),
            }
        )
    if kind == "bed":
        ctx.update(_bed_context(s, d))
        ctx.update(fast_context(s, kind))  # settle.protocol = "fast" only (decks/fast_context.py)
    elif kind == "sink":
        ctx.update(_sink_context(s, d))
    # kind "collide": filled by collide.collide_context
    ctx.update(registry.backend(backend).deck_context(s, kind, d))  # the engine's own variables
    ctx.update(extra)
    unknown = set(ctx) - VAR_NAMES
    if unknown:
        raise KeyError(
            f"undeclared template variables {sorted(unknown)}: declare them in VARIABLES"
        )
    return ctx


def _geometry_context(s: S.Scene, kind: str, backend: str, d: Derived, deck: DeckNumbers) -> dict:
    """Variables of every deck: beads, material, box, neighbour lists and the timestep."""
    r = s.bead.radius_m
    return {
        "sinkdem_version": __version__,
        "deck": kind,
        "backend": backend,
        "scene_name": s.name,
        "bead_radius_m": r,
        "bead_diameter_m": 2 * r,
        "bead_density_kg_m3": s.bead.density_kg_m3,
        "bead_mass_kg": d.bead_mass_kg,
        "poisson_ratio": s.material.poisson_ratio,
        "restitution": s.material.restitution,
        "friction": s.material.friction,
        "rolling_friction": s.material.rolling_friction,
        "pair_variant": s.numerics.pair_variant,
        "container_radius_m": s.container.radius_m,
        "box_half_width_m": d.box_half_width_m,
        "box_bottom_m": d.box_bottom_m,
        "box_top_m": d.box_top_m,
        "neighbor_skin_m": d.neighbor_skin_m,
        "neighbor_every_steps": s.numerics.neighbor_every_steps,
        "neighbor_delay_steps": s.numerics.neighbor_delay_steps,
        "timestep_s": deck.timestep_s,
    }


def _bed_context(s: S.Scene, d: Derived) -> dict:
    """Variables of the bed deck: insertion lattice, settling gravity and the settle rule."""
    b = d.bed
    return {
        "friction": b.friction,
        "lattice_spacing_m": d.fill.spacing_m,
        "insert_radius_m": d.fill.insert_radius_m,
        "insert_height_m": d.fill.height_m,
        "insert_layers": d.fill.layers,
        "jitter_m": b.jitter_m,
        "initial_speed_m_s": b.initial_speed_m_s,
        "initial_temperature_K": b.initial_temperature_K,
        "gravity_m_s2": b.gravity_m_s2,
        "settle_gravity_m_s2": b.gravity_m_s2,
        "settle_min_steps": b.min_steps,
        "settle_max_steps": b.max_steps,
        "settle_check_steps": b.check_steps,
        "settle_ke_per_bead_J": b.ke_per_bead_J,
        "thermo_every_steps": b.thermo_every_steps,
    }


def _sink_contact_and_snapshot(s: S.Scene, d: Derived) -> dict:
    """The sink's own contact options (wall friction, tangential law) and the opt-in snapshot at
    rest."""
    return {
        "rest_dump": s.output.rest_snapshot,
        "contact_dump": s.output.contact_forces,
        "rest_dump_file": REST_DUMP_FILE,
        "contacts_dump_file": CONTACTS_DUMP_FILE,
        "wall_friction": d.sink.wall_friction,
        "wall_friction_override": s.material.wall_friction is not None,
        "tangential_model": s.material.tangential_model,
        "kt_linear_N_m": d.sink.kt_linear_N_m,
    }


def _sink_context(s: S.Scene, d: Derived) -> dict:
    """Variables of the sink deck: re-equilibration, intruder, outputs, stop rule, guards, far
    field."""
    k = d.sink
    R = s.intruder.radius_m
    return {
        "g_eff_m_s2": k.gravity_m_s2,
        "gravity_m_s2": k.gravity_m_s2,
        "equilibrate_steps": k.equilibrate_steps,
        "intruder_radius_m": R,
        "intruder_diameter_m": 2 * R,
        "intruder_density_kg_m3": s.intruder.density_kg_m3,
        "intruder_mass_kg": d.intruder_mass_kg,
        "release_gap_m": s.intruder.release_gap_m,
        "touch_reach_m": R + s.bead.radius_m,
        "traj_every_steps": k.traj_every_steps,
        "traj_file": TRAJ_FILE,
        "thermo_every_steps": k.thermo_every_steps,
        "rest_window_steps": k.rest_window_steps,
        "rest_sample_steps": k.rest_sample_steps,
        "rest_check_steps": k.rest_check_steps,
        "rest_hold_samples": k.rest_hold_samples,
        "rest_hold_speed_fraction": k.rest_hold_speed_fraction,
        "guard_every_steps": k.guard_every_steps,
        "energy_guard_every_steps": ENERGY_GUARD_EVERY_STEPS,
        "rest_speed_m_s": k.rest_speed_m_s,
        "floor_margin_m": k.floor_margin_m,
        "sink_max_steps": k.max_steps,
        "fixed_run": s.stop.fixed_run,
        "max_overlap_fraction": MAX_OVERLAP_FRACTION,
        "bed_dump_every_steps": k.bed_dump_every_steps,
        "checkpoint_every_steps": k.checkpoint_every_steps,
        **_sink_contact_and_snapshot(s, d),
        **release_context(s, d),
        "quench_bed": S.bed_has_own_numerics(s),
        "bed_youngs_modulus_Pa": d.bed_youngs_modulus_Pa,
        "quench_time_s": k.quench_time_s,
        "quench_gamma_kg_s": k.quench_gamma_kg_s,
        "farfield": s.farfield.active,
        "farfield_radius_m": k.farfield_radius_m,
        "farfield_floor_m": k.farfield_floor_m,
        "resume": False,
        "resume_file": "",
        "resume_t_release_s": 0.0,
        "resume_energy_bound_J": 0.0,
        "resume_zc0_m": 0.0,
    }


def templates_doc() -> str:
    """docs/templates.md, generated from VARIABLES and the scene fields (so it cannot drift)."""
    lines = [
        "# Template variables",
        "",
        "Generated by `sinkdem templates doc` from `orchestrator/decks/variables.py`; a test "
        "checks",
        "that this file is current and that every variable a shipped template uses is listed.",
        "Values are computed from the validated scene; numbers are written in exact shortest",
        "round-trip form, strings are fixed tokens. Override any template by putting a file of",
        "the same relative name (for example `lammps/contact.j2`) in a folder given with",
        "`--templates DIR` or a `templates` entry of a campaign file.",
        "",
        "| variable | unit | meaning | from | decks |",
        "|---|---|---|---|---|",
    ]
    for v in VARIABLES:
        lines.append(f"| `{v.name}` | {v.unit} | {v.meaning} | {v.source} | {v.decks} |")
    lines += [
        "",
        "Template globals: `refuse(message)` stops rendering with a clear error "
        "(a template may refuse an input combination).",
        "",
        "## Scene fields",
        "",
        "| field | default | valid | meaning |",
        "|---|---|---|---|",
    ]
    for row in S.field_docs():
        lines.append(f"| `{row['path']}` | {row['default']} | {row['range']} | {row['meaning']} |")
    return "\n".join(lines) + "\n"
