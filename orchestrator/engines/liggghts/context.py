"""LIGGGHTS-only template variables (added to decks.variables.VARIABLES) and their values.

LIGGGHTS-PUBLIC 3.8.0 differs from LAMMPS in what a deck can say, not in the physics the
decks ask for; these variables carry the differences (docs/liggghts.md has the mapping):

- material: `fix property/global` takes E, nu, e and mu per type; the hertz model derives
  kn = 4/3 Y* sqrt(R* d), kt = 8 G* sqrt(R* d) and the damping
  gamma_{n,t} = 2 sqrt(5/6) |beta| sqrt(S_{n,t} m*), S_n = 2 Y* sqrt(R* d), S_t = kt,
  beta = ln e / sqrt(ln^2 e + pi^2). With that d^(1/4) damping the restitution is exactly e at any
  impact speed (Antypov & Elliott 2011; `restitution_of_hertz_damping` integrates the
  dimensionless contact and the collision check measures it), so `liggghts_restitution` is the
  asked e. E < 5e6 Pa needs `soft_particles yes`, E > 1e9 Pa `hard_particles yes`.
- insertion: `fix insert/pack` places beads at random without overlap, which cannot reach the
  LAMMPS lattice's 0.35 packing; the LIGGGHTS column is taller (`liggghts_insert_height_m`), and
  `settle_min_steps` is the free-fall time of that column (scene/numbers.py computes both, the
  latter through this engine's hook `settle_min_steps`, backend.py).
- time-step check: `fix check/timestep/gran` reports dt as fractions of the Rayleigh and Hertz
  times; the decks print them on `SINKDEM_TIMESTEP` lines.
"""

from __future__ import annotations

import math
from functools import lru_cache

from orchestrator.engines.backend import DeckVariable
from orchestrator.engines.liggghts.contact import LIGGGHTS_MAX_E_PA, LIGGGHTS_MIN_E_PA

LIGGGHTS_INSERT_FRACTION = 0.22  # random (overlap-checked) insertion: well below RSA jamming ~0.38


# (name, unit, meaning, scene section, deck kinds) of each LIGGGHTS-only variable
_VARIABLE_ROWS = (
    (
        "liggghts_restitution",
        "-",
        "coefficientRestitution handed to LIGGGHTS (equals the asked e: "
        "its hertz damping gives exactly e, see docs/liggghts.md)",
        "material.restitution",
        "all",
    ),
    (
        "liggghts_beta",
        "-",
        "LIGGGHTS damping parameter ln e / sqrt(ln^2 e + pi^2) (for the record)",
        "material.restitution",
        "all",
    ),
    (
        "soft_particles",
        "-",
        "emit `soft_particles yes` (E below LIGGGHTS's 5e6 Pa SI floor)",
        "material, numerics",
        "all",
    ),
    (
        "hard_particles",
        "-",
        "emit `hard_particles yes` (E above LIGGGHTS's 1e9 Pa SI ceiling)",
        "material, numerics",
        "all",
    ),
    (
        "liggghts_box_top_m",
        "m",
        "box top of LIGGGHTS bed and sink decks (room for the taller insertion column)",
        "container, intruder",
        "bed,sink",
    ),
    ("liggghts_insert_bottom_m", "m", "bottom of the insert/pack cylinder", "bead", "bed"),
    (
        "liggghts_insert_height_m",
        "m",
        "top of the insert/pack cylinder: bead_count at a volume fraction of 0.22 of the region",
        "container, settle",
        "bed",
    ),
    (
        "liggghts_insert_fraction",
        "-",
        "volume fraction of the insert/pack region at insertion",
        "fixed",
        "bed",
    ),
    (
        "liggghts_insert_vel_sigma_m_s",
        "m/s",
        "std of the Gaussian velocity components at insertion (initial_speed_m_s / sqrt 3)",
        "settle",
        "bed",
    ),
    ("liggghts_insert_attempts", "-", "maxattempt of insert/pack", "fixed", "bed"),
    (
        "timestep_check_every_steps",
        "steps",
        "interval of fix check/timestep/gran",
        "numerics",
        "all",
    ),
    (
        "timestep_check_vmax_m_s",
        "m/s",
        "smallest impact speed check/timestep/gran assumes for the Hertz time",
        "g_eff, intruder",
        "all",
    ),
    (
        "rayleigh_warn_fraction",
        "-",
        "check/timestep/gran warns above this dt / T_Rayleigh",
        "fixed",
        "all",
    ),
    (
        "hertz_warn_fraction",
        "-",
        "check/timestep/gran warns above this dt / T_Hertz",
        "fixed",
        "all",
    ),
)

LIGGGHTS_VARIABLES: tuple[DeckVariable, ...] = tuple(
    DeckVariable(n, u, m, s, d) for n, u, m, s, d in _VARIABLE_ROWS
)


def beta_of_restitution(e: float) -> float:
    """LIGGGHTS's damping parameter beta = ln e / sqrt(ln^2 e + pi^2) (global_properties.cpp)."""
    le = math.log(e)
    return le / math.sqrt(le * le + math.pi * math.pi)


@lru_cache(maxsize=64)
def restitution_of_hertz_damping(beta: float, steps: int = 20000) -> float:
    """Restitution of LIGGGHTS's hertz contact with damping parameter beta, by integration.

    In units of the overlap scale and the contact time the normal contact is
    x'' = -x^(3/2) - sqrt(5) |beta| x^(1/4) x', x(0) = 0, x'(0) = 1 (2 sqrt(5/6) sqrt(3/2) =
    sqrt(5)), independent of E, R*, m* and the impact speed; the contact ends when x returns to 0
    (limitForce off). Classical RK4, fixed step (about 6400 steps per contact). Returns -x'(end).
    """
    c = math.sqrt(5.0) * abs(beta)

    def acc(x, v):
        xp = max(x, 0.0)
        return -(xp**1.5) - c * xp**0.25 * v

    h = 10.0 / steps
    t, x, v = 0.0, 0.0, 1.0
    for _ in range(50 * steps):
        k1x, k1v = v, acc(x, v)
        k2x, k2v = v + 0.5 * h * k1v, acc(x + 0.5 * h * k1x, v + 0.5 * h * k1v)
        k3x, k3v = v + 0.5 * h * k2v, acc(x + 0.5 * h * k2x, v + 0.5 * h * k2v)
        k4x, k4v = v + h * k3v, acc(x + h * k3x, v + h * k3v)
        xn = x + h / 6.0 * (k1x + 2 * k2x + 2 * k3x + k4x)
        vn = v + h / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v)
        if xn <= 0.0 and t > 0.0:
            # linear interpolation of the velocity at x = 0
            f = x / (x - xn)
            return -(v + f * (vn - v))
        t, x, v = t + h, xn, vn
    return 0.0


def liggghts_context(scene, kind: str, d) -> dict:
    """Extra variables of a LIGGGHTS deck, formatted from the scene and its `Derived` numbers
    `d`."""
    e = scene.material.restitution
    deck = d.bed if kind == "bed" else d.sink
    E = deck.contact.youngs_modulus_Pa
    out = {
        "liggghts_restitution": e,
        "liggghts_beta": beta_of_restitution(e) if e < 1.0 else 0.0,
        "soft_particles": E < LIGGGHTS_MIN_E_PA,
        "hard_particles": E > LIGGGHTS_MAX_E_PA,
        "timestep_check_every_steps": deck.timestep_check_every_steps,
        # the intruder's free-fall speed over one intruder radius: a floor for the Hertz estimate
        "timestep_check_vmax_m_s": d.timestep_check_vmax_m_s,
        "rayleigh_warn_fraction": 0.5,
        "hertz_warn_fraction": 0.1,
    }
    if kind in ("bed", "sink"):
        out["liggghts_box_top_m"] = d.liggghts_box_top_m
    if (
        kind == "bed"
    ):  # settle_min_steps (Derived.bed.min_steps) already waits for the taller column's fall
        out.update(
            {
                "liggghts_insert_bottom_m": d.bed.liggghts_insert_bottom_m,
                "liggghts_insert_height_m": d.bed.liggghts_insert_height_m,
                "liggghts_insert_fraction": LIGGGHTS_INSERT_FRACTION,
                "liggghts_insert_vel_sigma_m_s": d.bed.initial_speed_m_s / math.sqrt(3.0),
                "liggghts_insert_attempts": 1000,
            }
        )
    return out
