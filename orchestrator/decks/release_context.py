"""Template variables of the opt-in steps at release (sink_release.in.j2; added to
variables.VARIABLES) and their values.

Three steps between the re-equilibration of the bed and the release of the intruder, each off by
default (the sink deck is then sink.in.j2, and no run id changes):

- settle.wall_loading = "gravity_ramp" (release_walls.j2): the bed's weight is taken off with the
  walls frictionless (t_L = 0.25 sqrt(H / g_eff) at g = 0: the overlaps relax and the walls let go
  of what the re-equilibration left on them), then the walls get their friction back with no
  history and g is ramped from 0 to g_eff over 2 t_L and held for 2 t_L, all under viscous damping
  with the time constant t_L / 10. The weight comes on while the beads move down along a
  frictional wall, which is how a silo being filled loads its wall (Janssen's active state).
- output.stress_profile (release_stress.j2): every bead's stress x volume (compute stress/atom, pair
  contacts), its wall contact (the walls' `contacts` array) and its total force, written once.
- intruder.release_at = "surface" (release_surface.j2): the intruder's lowest point at the bed's
  local mean surface, the mean of the beads' top envelope over a grid of spacing r within R of
  the axis (analysis/surface.py is the same rule on the same points), the beads closer than R + r
  to its centre removed.
"""

from __future__ import annotations

import math

from orchestrator.decks.variables_bed import Var as BedVar
from orchestrator import scene as S
from orchestrator.analysis.surface import ENVELOPE_DEPTH_RADII, envelope_points
from orchestrator.scene.numbers import steps_of

STRESS_DUMP_FILE = "dump.release.gz"
"""Every atom just before release (output.stress_profile): stress, wall contact and force."""

LOAD_RAMP_FACTOR, LOAD_HOLD_FACTOR = 2, 2
"""The gravity ramp and the hold after it, in units of the relaxation t_L."""


def Var(name: str, unit: str, meaning: str, source: str, decks: str = "sink") -> BedVar:
    """A template variable (variables_bed.Var) of these decks by default."""
    return BedVar(name, unit, meaning, source, decks)


RELEASE_VARIABLES = [
    Var(
        "stress_dump",
        "-",
        "true when every bead's stress and wall force are written before release",
        "output.stress_profile",
    ),
    Var("stress_dump_file", "-", "file of that dump (release_stress.j2)", "fixed"),
    Var(
        "wall_loading",
        "-",
        "true when the walls are loaded before release (release_walls.j2)",
        "settle.wall_loading",
    ),
    Var(
        "load_relax_steps",
        "steps",
        "wall loading: relaxation at g = 0, frictionless walls: t_L = 0.25 sqrt(H / g_eff)",
        "settle.wall_loading",
    ),
    Var(
        "load_ramp_steps",
        "steps",
        "wall loading: the ramp of g from 0 to g_eff, 2 t_L",
        "settle.wall_loading",
    ),
    Var(
        "load_hold_steps",
        "steps",
        "wall loading: the hold at g_eff after the ramp, 2 t_L",
        "settle.wall_loading",
    ),
    Var(
        "load_gamma_kg_s",
        "kg/s",
        "wall loading: fix viscous gamma, m_b / (t_L / 10)",
        "settle.wall_loading",
    ),
    Var(
        "release_at_surface",
        "-",
        "true when the intruder's lowest point is put at the local mean surface",
        "intruder.release_at",
    ),
    Var(
        "surface_points",
        "m",
        "the (x, y) points of the local surface: a square grid of spacing r "
        "inside the disk of radius R (analysis/surface.py)",
        "intruder.radius_m, bead.radius_m",
    ),
    Var(
        "surface_reach2_m2",
        "m2",
        "(R + r)^2: beads with a centre this close to the axis form the envelope",
        "intruder, bead",
    ),
    Var(
        "surface_depth_m",
        "m",
        "6 r: beads lower than the highest one by more cannot form the envelope",
        "bead.radius_m",
    ),
    Var("bead_radius2_m2", "m2", "r^2", "bead.radius_m"),
    Var(
        "surface_clear_m",
        "m",
        "beads whose centre is closer than R + r to the intruder's are removed",
        "intruder, bead",
    ),
]


def wall_load_time_s(s: S.Scene) -> float:
    """t_L = 0.25 sqrt(H / g_eff) [s]: the wall loading's relaxation (the re-equilibration's)."""
    return 0.25 * math.sqrt(s.container.bed_depth_m / s.g_eff_m_s2)


def wall_load_steps(s: S.Scene, dt_s: float) -> int:
    """Steps the wall loading adds to the sink deck: t_L (1 + ramp + hold) / dt (0 when off)."""
    if s.settle.wall_loading == "none":
        return 0
    return steps_of(wall_load_time_s(s), dt_s) * (1 + LOAD_RAMP_FACTOR + LOAD_HOLD_FACTOR)


def release_context(s: S.Scene, d: S.Derived) -> dict:
    """The variables of the steps at release, for the sink deck."""
    r, R, dt = s.bead.radius_m, s.intruder.radius_m, d.sink.timestep_s
    surface = s.intruder.release_at == "surface"
    t_load = wall_load_time_s(s)
    relax = steps_of(t_load, dt)
    return {
        "stress_dump": s.output.stress_profile,
        "stress_dump_file": STRESS_DUMP_FILE,
        "wall_loading": s.settle.wall_loading == "gravity_ramp",
        "load_relax_steps": relax,
        "load_ramp_steps": LOAD_RAMP_FACTOR * relax,
        "load_hold_steps": LOAD_HOLD_FACTOR * relax,
        "load_gamma_kg_s": d.bead_mass_kg / (t_load / 10.0),
        "release_at_surface": surface,
        "surface_points": [tuple(float(v) for v in p) for p in envelope_points(R, r)]
        if surface
        else [],
        "surface_reach2_m2": (R + r) ** 2,
        "surface_depth_m": ENVELOPE_DEPTH_RADII * r,
        "bead_radius2_m2": r * r,
        "surface_clear_m": R + r,
    }
