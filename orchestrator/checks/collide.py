"""Binary-collision check of the contact model: measured restitution of bead-bead and bead-wall.

The collision deck uses the same contact and wall blocks as the sink deck, so it checks the
model the runs really use. The timestep is 1/500 of the Hertz contact time at the impact speed,
t_c = 2.87 (m_eff^2 / (R_eff E_eff^2 v))^(1/5) (Poschel & Schwager 2005), so the check measures
the contact law, not the integrator.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from pathlib import Path

from orchestrator import scene as S
from orchestrator.engines.contact import effective_modulus_Pa
from orchestrator.engines.registry import DEFAULT_ENGINE, get_engine
from orchestrator.core.errors import EngineError, SpecError
from orchestrator.decks.render import render_deck
from orchestrator.decks.variables import target_context
from orchestrator.readers.markers import collide_speeds

STEPS_PER_CONTACT = 500


def hertz_contact_time_s(
    mass_eff_kg: float, radius_eff_m: float, e_eff_Pa: float, speed_m_s: float
) -> float:
    """t_c = 2.868 (m_eff^2 / (R_eff E_eff^2 v))^(1/5): elastic Hertz contact duration."""
    return 2.868 * (mass_eff_kg**2 / (radius_eff_m * e_eff_Pa**2 * speed_m_s)) ** 0.2


@dataclass(frozen=True)
class CollideNumbers:
    """The collision run of one impact speed (the contact itself is the sink's:
    `Derived.sink.contact`)."""

    # dt = t_c / STEPS_PER_CONTACT, t_c the shorter Hertz contact (pair: m/2, r/2; wall: m, r)
    timestep_s: float
    steps: int  # ceil((gap / v + 6 t_c) / dt)
    gap_m: float  # 0.01 r: initial surface gap


def collide_numbers(scene: S.Scene, speed_m_s: float, backend: str) -> CollideNumbers:
    if not (1e-4 <= speed_m_s <= 100.0):
        raise SpecError(
            f"--speed = {speed_m_s!r}: valid: 1e-4 to 100 m/s",
            path="--speed",
            value=speed_m_s,
            valid="1e-4..100 m/s",
        )
    d = S.Derived.of(scene, backend)
    r = scene.bead.radius_m
    m = d.bead_mass_kg
    e_eff = effective_modulus_Pa(d.sink.contact.youngs_modulus_Pa, scene.material.poisson_ratio)
    # the shorter of the two contacts (pair: m/2, r/2 at the relative speed; wall: m, r)
    t_c = min(
        hertz_contact_time_s(m / 2, r / 2, e_eff, speed_m_s),
        hertz_contact_time_s(m, r, e_eff, speed_m_s),
    )
    dt = t_c / STEPS_PER_CONTACT
    gap = 0.01 * r
    return CollideNumbers(dt, int(math.ceil((gap / speed_m_s + 6.0 * t_c) / dt)), gap)


def collide_context(scene: S.Scene, speed_m_s: float, backend: str) -> dict:
    """The collision deck's variables: the sink's contact in a box of two beads and a wall."""
    c = collide_numbers(scene, speed_m_s, backend)
    r = scene.bead.radius_m
    return target_context(
        S.Target.of(scene, backend),
        "collide",
        timestep_s=c.timestep_s,
        collide_speed_m_s=float(speed_m_s),
        collide_steps=c.steps,
        collide_gap_m=c.gap_m,
        collide_box_m=40 * r,
        container_radius_m=20 * r,
        box_half_width_m=24 * r,
        box_bottom_m=-4 * r,
        box_top_m=40 * r,
        seed_primes=[10007, 10009, 10037],
    )


@dataclass
class Collision:
    backend: str
    speed_m_s: float
    restitution_asked: float
    restitution_pair: float
    restitution_wall: float
    timestep_s: float
    steps: int
    run_dir: str

    def to_dict(self) -> dict:
        return asdict(self)


def run_collision(
    scene: S.Scene,
    speed_m_s: float,
    run_dir: Path,
    backend: str = DEFAULT_ENGINE,
    templates_dir=None,
) -> Collision:
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    numbers = collide_numbers(scene, speed_m_s, backend)
    deck = render_deck(
        "collide", collide_context(scene, speed_m_s, backend), backend, templates_dir
    )
    (run_dir / "collide.in").write_text(deck.text)
    res = get_engine(backend).run(run_dir / "collide.in", run_dir, "log.collide")
    if not res.ok:
        raise EngineError(
            f"collision run failed: {res.error_line} (log: {res.log_path})",
            error_line=res.error_line,
            log_path=str(res.log_path),
        )
    vals = collide_speeds(res.log_path.read_text(errors="replace"))
    try:
        e_pair = -vals[("pair", "after")] / vals[("pair", "before")]
        e_wall = -vals[("wall", "after")] / vals[("wall", "before")]
    except KeyError as exc:
        raise EngineError(
            f"collision log lacks SINKDEM_COLLIDE {exc} (log: {res.log_path})"
        ) from None
    return Collision(
        backend,
        float(speed_m_s),
        scene.material.restitution,
        e_pair,
        e_wall,
        numbers.timestep_s,
        numbers.steps,
        str(run_dir),
    )
