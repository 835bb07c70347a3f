"""Oblique binary collision: the tangential contact law an engine runs, measured on two beads and on
a bead and the floor (collide_oblique.in.j2, the same contact and wall blocks as the sink deck).

The relative velocity has a normal part v_n and a tangential part v_t = ratio v_n; the deck prints
the tangential velocity of the contact point, u_t = (v_1 - r w_1 x n) - (v_2 + r w_2 x n) along the
tangent (bead-wall: v_x - r w_y), before and after. The tangential restitution
-u_t(after)/u_t(before) depends on kt/kn and gamma_t/gamma_n while the contact sticks (v_t / v_n
below (7/2) mu (1 + e) for a bead on a wall), so two engines with the same tangential law give the
same value. dt and the run length are those of the head-on check (checks/collide.py).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

from orchestrator import scene as S
from orchestrator.checks.collide import collide_context
from orchestrator.core.errors import EngineError, SpecError
from orchestrator.decks.render import render_deck
from orchestrator.engines.registry import DEFAULT_ENGINE, get_engine
from orchestrator.readers.markers import oblique_speeds


@dataclass
class Oblique:
    backend: str
    speed_m_s: float  # normal relative speed v_n
    tangential_ratio: float  # v_t / v_n
    kt_over_kn: float  # as the runs record it (run.facts.effective_contact)
    gammat_over_gamman: float
    restitution_pair: float  # -v_n(after) / v_n(before)
    restitution_wall: float
    tangential_restitution_pair: float  # -u_t(after) / u_t(before)
    tangential_restitution_wall: float
    run_dir: str

    def to_dict(self) -> dict:
        return asdict(self)


# the SINKDEM_OBLIQUE lines run_oblique needs, in the order _impact_speeds returns them
_IMPACTS = (("pair", "before"), ("pair", "after"), ("wall", "before"), ("wall", "after"))


def _impact_speeds(log_path: Path) -> tuple:
    """(u_t, v_n) of the pair before and after, then of the wall before and after, from the
    SINKDEM_OBLIQUE lines of the log; EngineError when one is missing."""
    vals = oblique_speeds(log_path.read_text(errors="replace"))
    try:
        return tuple(vals[k] for k in _IMPACTS)
    except KeyError as exc:
        raise EngineError(
            f"oblique collision log lacks SINKDEM_OBLIQUE {exc} (log: {log_path})"
        ) from None


def run_oblique(
    scene: S.Scene,
    speed_m_s: float,
    ratio: float,
    run_dir: Path,
    backend: str = DEFAULT_ENGINE,
    templates_dir=None,
) -> Oblique:
    """Run the oblique deck at normal speed `speed_m_s` and tangential speed `ratio` times it."""
    if not (0.01 <= ratio <= 10.0):
        raise SpecError(
            f"--oblique = {ratio!r}: valid: 0.01 to 10 (v_t / v_n)",
            path="--oblique",
            value=ratio,
            valid="0.01..10",
        )
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    ctx = collide_context(scene, speed_m_s, backend)
    ctx["collide_tangential_speed_m_s"] = float(ratio * speed_m_s)
    deck = render_deck("oblique", ctx, backend, templates_dir)
    (run_dir / "collide_oblique.in").write_text(deck.text)
    res = get_engine(backend).run(run_dir / "collide_oblique.in", run_dir, "log.oblique")
    if not res.ok:
        raise EngineError(
            f"oblique collision run failed: {res.error_line} (log: {res.log_path})",
            error_line=res.error_line,
            log_path=str(res.log_path),
        )
    (ut0, vn0), (ut1, vn1), (wt0, wn0), (wt1, wn1) = _impact_speeds(res.log_path)
    from orchestrator.run.facts import effective_contact

    c = effective_contact(S.Target.of(scene, backend, templates_dir))  # what the runs record
    return Oblique(
        backend,
        float(speed_m_s),
        float(ratio),
        c["kt_over_kn"],
        c["gammat_over_gamman"],
        -vn1 / vn0,
        -wn1 / wn0,
        -ut1 / ut0,
        -wt1 / wt0,
        str(run_dir),
    )
