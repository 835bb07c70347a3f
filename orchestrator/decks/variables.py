"""Template variables: the one place that says what a deck template may use.

Every variable handed to a template is declared once, with its unit,
meaning and where it comes from (``VARIABLES``: the tables of decks/variables_bed.py and
decks/variables_sink.py, the engines' own, the fast bed's and the release's); docs/templates.md is
generated from this table (``sinkdem templates doc``) and a test checks that
every variable a shipped template uses is declared here. Values are formatted
from the target's `Derived` numbers (scene/numbers.py, where each is computed
once) and the validated scene: numbers, booleans, and strings that are fixed
tokens of this module (file names, enum values), never free user text.
"""

from __future__ import annotations

from orchestrator import __version__
from orchestrator import scene as S
from orchestrator.decks.fast_context import FAST_VARIABLES, fast_context
from orchestrator.decks.release_context import RELEASE_VARIABLES, release_context
from orchestrator.decks.variables_bed import BED_VARIABLES, Var
from orchestrator.decks.variables_sink import SINK_VARIABLES
from orchestrator.engines import registry
from orchestrator.scene.derived import lattice_fill  # noqa: F401 (re-exported)
from orchestrator.scene.numbers import (
    Contact,
    DeckNumbers,
    Derived,  # noqa: F401 (re-exported)
)

VARIABLES: list[Var] = BED_VARIABLES + SINK_VARIABLES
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
