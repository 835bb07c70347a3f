"""The template variables of every deck and of the bed deck (identity and seeds, beads and material,
container and box, insertion, settling): the first part of decks/variables.py VARIABLES.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Var:
    """One template variable: its name, unit, meaning, where it comes from and its decks."""

    name: str
    unit: str
    meaning: str
    source: str
    decks: str = "all"  # which decks get it: all | bed | sink | collide | bed,sink


BED_VARIABLES: list[Var] = [
    Var("sinkdem_version", "-", "sinkdem version that rendered the deck", "package"),
    Var("deck", "-", "which deck this is: bed, sink or collide", "renderer"),
    Var("backend", "-", "engine the deck is for: lammps or liggghts", "--backend"),
    Var("scene_name", "-", "scene name (a checked identifier)", "name"),
    Var("spec_hash", "-", "hash of the resolved scene and backend", "spec.spec_hash", "bed,sink"),
    Var("bed_key", "-", "hash of what shapes the bed", "spec.bed_key", "bed,sink"),
    Var("seed", "-", "user seed (positive integer)", "seed", "bed,sink"),
    Var("seed_jitter", "-", "derived seed for the lattice jitter (LAMMPS)", "seed", "bed,sink"),
    Var("seed_velocity", "-", "derived seed for the initial bead velocities", "seed", "bed,sink"),
    Var(
        "seed_primes",
        "-",
        "three derived primes > 10000 for LIGGGHTS insertion fixes",
        "seed",
        "bed,sink",
    ),
    # beads and material
    Var("bead_radius_m", "m", "bead radius r", "bead.radius_m"),
    Var("bead_diameter_m", "m", "bead diameter 2r", "bead.radius_m"),
    Var("bead_density_kg_m3", "kg/m3", "bead density rho", "bead.density_kg_m3"),
    Var("bead_mass_kg", "kg", "bead mass 4/3 pi r^3 rho", "bead"),
    Var(
        "bead_count",
        "-",
        "beads the insertion lattice creates (exact)",
        "container, settle",
        "bed,sink",
    ),
    Var(
        "youngs_modulus_Pa",
        "Pa",
        "Young's modulus E used (after the stiffness policy)",
        "material, numerics",
    ),
    Var("poisson_ratio", "-", "Poisson's ratio nu", "material.poisson_ratio"),
    Var("restitution", "-", "normal coefficient of restitution e", "material.restitution"),
    Var(
        "friction",
        "-",
        "Coulomb friction of this deck (bed: settle.friction or material.friction)",
        "material, settle",
    ),
    Var(
        "kt_over_kn",
        "-",
        "tangential/normal stiffness ratio of this deck (sink, collide: of "
        "material.tangential_law)",
        "material.kt_over_kn, material.tangential_law",
    ),
    Var(
        "gammat_over_gamman",
        "-",
        "tangential/normal damping ratio of this deck (sink, collide: of material.tangential_law)",
        "material.gammat_over_gamman, material.tangential_law",
    ),
    Var(
        "rolling_friction",
        "-",
        "rolling-resistance coefficient (0 = none emitted)",
        "material.rolling_friction",
    ),
    Var(
        "kn_Pa",
        "Pa",
        "LAMMPS Hertz normal stiffness 4/3 E/(2(1-nu^2)) (F = kn a delta, a = sqrt(R_eff delta))",
        "material",
    ),
    Var("kt_Pa", "Pa", "Mindlin tangential stiffness kt_over_kn * kn_Pa", "material"),
    Var(
        "pair_variant",
        "-",
        "LAMMPS pair style: granular or gran_hertz_history",
        "numerics.pair_variant",
    ),
    Var(
        "legacy_kn_N_m",
        "N/m",
        "kn of gran/hertz/history: 4/3 E/(2(1-nu^2)) in its sqrt(R_eff) convention",
        "material",
    ),
    Var("legacy_kt_N_m", "N/m", "kt of gran/hertz/history", "material"),
    Var(
        "legacy_gamman_1_ms",
        "1/(m s)",
        "gamma_n of gran/hertz/history giving restitution e at the expected impact speed",
        "material",
    ),
    Var("legacy_gammat_1_ms", "1/(m s)", "gamma_t of gran/hertz/history", "material"),
    # container and box
    Var("container_radius_m", "m", "container radius lambda", "container.radius_m"),
    Var("box_half_width_m", "m", "half width of the simulation box in x and y", "container"),
    Var("box_bottom_m", "m", "box bottom (below the floor at z = 0)", "bead"),
    Var("box_top_m", "m", "box top", "container, intruder"),
    Var("neighbor_skin_m", "m", "neighbour-list skin", "numerics.neighbor_skin_over_radius"),
    Var(
        "neighbor_every_steps",
        "steps",
        "neighbour-list rebuild test interval (neigh_modify every)",
        "numerics.neighbor_every_steps",
    ),
    Var(
        "neighbor_delay_steps",
        "steps",
        "no neighbour-list rebuild within this many steps of the last (neigh_modify delay)",
        "numerics.neighbor_delay_steps",
    ),
    Var("timestep_s", "s", "integration timestep dt", "numerics"),
    # insertion
    Var(
        "lattice_spacing_m",
        "m",
        "spacing of the simple-cubic insertion lattice",
        "settle.insert_packing_fraction",
        "bed",
    ),
    Var("insert_radius_m", "m", "radius of the insertion cylinder", "container", "bed"),
    Var(
        "insert_height_m",
        "m",
        "top of the insertion column (layers x spacing)",
        "container, settle",
        "bed",
    ),
    Var("insert_layers", "-", "lattice layers in the insertion column", "container, settle", "bed"),
    Var(
        "jitter_m", "m", "random displacement amplitude of inserted beads per axis", "settle", "bed"
    ),
    Var(
        "initial_speed_m_s",
        "m/s",
        "rms of the random initial bead velocities: 0.1 sqrt(g r)",
        "settle",
        "bed",
    ),
    Var(
        "initial_temperature_K",
        "K",
        "velocity-create temperature giving initial_speed_m_s: k_B T = m v^2 / 3",
        "settle",
        "bed",
    ),
    # settling
    Var("settle_gravity_m_s2", "m/s2", "gravity while the bed settles", "settle.gravity", "bed"),
    Var(
        "gravity_m_s2",
        "m/s2",
        "gravity of this deck (bed: settling gravity, sink: g_eff)",
        "settle.gravity, g_eff_m_s2",
        "bed,sink",
    ),
    Var(
        "settle_min_steps",
        "steps",
        "no rest test before this step (free-fall time of the column)",
        "settle",
        "bed",
    ),
    Var("settle_max_steps", "steps", "settling step limit", "settle.max_time_s", "bed"),
    Var("settle_check_steps", "steps", "rest test interval while settling", "settle", "bed"),
    Var(
        "settle_ke_per_bead_J",
        "J",
        "bed at rest below this mean KE per bead",
        "settle.ke_per_bead_threshold",
        "bed",
    ),
    Var(
        "bed_data_file",
        "-",
        "file the settled bed is handed over in (write_data / read_data)",
        "fixed",
        "bed,sink",
    ),
]
