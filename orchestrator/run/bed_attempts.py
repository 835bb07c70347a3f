"""The attempts of a bed's packing: one settling's record (`Packed`), where a friction search
keeps its attempts until the bed is accepted, the `BedInfo` (bed.json) the attempts make, and the
error of a target packing the search did not reach. Used by run/beds.py.
"""

from __future__ import annotations

import json
import shutil
from dataclasses import asdict, dataclass, field
from pathlib import Path

from orchestrator import scene as S
from orchestrator.core.errors import PackingError
from orchestrator.run.bed_record import BedInfo
from orchestrator.run.packing import MU_MAX, Attempt
from orchestrator.scene.derived import lattice_fill

TARGET_PROTOCOLS = ("target", "fast")
"""The bed protocols that pack to container.packing_fraction."""


@dataclass
class Packed:
    """One settling of the bed deck: its friction, cost and the bed geometry it gave."""

    friction: float
    settle_steps: int
    ke_per_bead_J: float
    wall_s: float
    version: str
    loop_s: float
    particle_steps: float
    surface_height_m: float
    packing_fraction: float  # by the scene's settle.packing_measure (what the search reaches)
    packing_fraction_centres: float
    packing_fraction_volume: float
    restart: dict = field(default_factory=dict)  # bed_restart.piece_facts: interval, continued from


def attempts_dir(cache: Path, key: str) -> Path:
    """Where a target search keeps its attempts until the bed is accepted: a search stopped by any
    signal (SIGKILL included) resumes from them instead of packing them again."""
    return cache / f".{key}.attempts"


def saved_attempts(adir: Path) -> list[Packed]:
    """The attempts of an interrupted search, in order (attempt-N/attempt.json)."""
    out = []
    for n in range(1, 1000):
        f = adir / f"attempt-{n}" / "attempt.json"
        if not f.exists():
            break
        out.append(Packed(**json.loads(f.read_text())))
    return out


def keep_attempt(tmp: Path, dest: Path, p: Packed) -> None:
    """Copy one attempt's deck and log, with its result, out of the scratch folder (atomically)."""
    part = dest.with_name(dest.name + ".part")
    shutil.rmtree(part, ignore_errors=True)
    part.mkdir(parents=True)
    for name in ("bed.in", "log.bed"):
        shutil.copy2(tmp / name, part / name)
    (part / "attempt.json").write_text(json.dumps(asdict(p), indent=2))
    shutil.rmtree(dest, ignore_errors=True)
    part.rename(dest)


def unreachable_error(
    scene: S.Scene, target: float, tol: float, attempts: list[Attempt], verdict
) -> PackingError:
    """The error of a target the search did not reach: the achieved value, the reachable range the
    attempts show (the packing at the lowest and at the highest friction tried, and whether those
    are the ends of the search's range, 0 and MU_MAX), the closest reachable value, the attempts."""
    best = min(attempts, key=lambda a: abs(a.packing_fraction - target))
    reach = (verdict.reachable_min, verdict.reachable_max)
    closest = min(max(target, reach[0]), reach[1])
    tried = ", ".join(f"mu {a.friction:g} -> {a.packing_fraction:.4f}" for a in attempts)
    lo = min(attempts, key=lambda a: a.friction)
    hi = max(attempts, key=lambda a: a.friction)
    lo_end, hi_end = verdict.tried_lowest, verdict.tried_highest
    rng = (
        f"{reach[0]:.4f} to {reach[1]:.4f}"
        if lo_end and hi_end
        else f"at most {reach[1]:.4f}"
        if lo_end
        else f"at least {reach[0]:.4f}"
        if hi_end
        else f"{reach[0]:.4f} to {reach[1]:.4f} measured so far"
    )
    ends = (
        f"settling friction {lo.friction:g} -> {lo.packing_fraction:.4f}, {hi.friction:g} -> "
        f"{hi.packing_fraction:.4f}; the search's range is 0 to {MU_MAX:g}"
    )
    why = (
        f"no settling friction from 0 to {MU_MAX:g} reaches it"
        if verdict.unreachable
        else "the search stopped short"
    )
    return PackingError(
        f"container.packing_fraction = {target:g} (core packing by {scene.settle.packing_measure}, "
        f"settle.packing_measure) not reached within {tol:g} ({why}, {len(attempts)} attempt(s)): "
        f"achieved "
        f"{best.packing_fraction:.4f} (settling friction {best.friction:g}); the closest "
        f"reachable is "
        f"{closest:.4f} ({verdict.reason}); reachable: {rng} ({ends}); attempts: {tried}; valid: a "
        f"target within {tol:g} of what this scene packs to ({rng})",
        target=target,
        achieved=best.packing_fraction,
        reachable=reach,
    )


def bed_info(
    scene: S.Scene, key: str, backend: str, final: Path, packed: list[Packed], chosen: Packed
) -> BedInfo:
    """The bed.json record of a packing: the chosen attempt's bed, the cost summed over all."""
    wall = sum(p.wall_s for p in packed)
    loop = sum(p.loop_s for p in packed)
    psteps = sum(p.particle_steps for p in packed)
    return BedInfo(
        key=key,
        backend=backend,
        path=str(final),
        bead_count=lattice_fill(scene).count,
        settle_steps=chosen.settle_steps,
        ke_per_bead_J=chosen.ke_per_bead_J,
        wall_s=wall,
        engine_version=chosen.version,
        particle_steps_per_s=psteps / loop if loop else 0.0,
        surface_height_m=chosen.surface_height_m,
        packing_fraction=chosen.packing_fraction,
        settle_gravity_m_s2=S.settle_gravity_m_s2(scene),
        protocol=scene.settle.protocol,
        target_packing_fraction=(
            scene.container.packing_fraction if scene.settle.protocol in TARGET_PROTOCOLS else None
        ),
        settle_friction=chosen.friction,
        youngs_modulus_bed_Pa=S.bed_youngs_modulus_Pa(scene),
        attempts=[
            {
                "friction": p.friction,
                "packing_fraction": p.packing_fraction,
                "packing_fraction_centres": p.packing_fraction_centres,
                "packing_fraction_volume": p.packing_fraction_volume,
                "settle_steps": p.settle_steps,
                "wall_s": p.wall_s,
                **(
                    {"resumed_from_step": p.restart["resumed_from_step"]}
                    if p.restart.get("resumed_from_step") is not None
                    else {}
                ),
            }
            for p in packed
        ],
        particle_steps=psteps,
        packing_measure=scene.settle.packing_measure,
        packing_fraction_centres=chosen.packing_fraction_centres,
        packing_fraction_volume=chosen.packing_fraction_volume,
        restart_every_steps=chosen.restart.get("restart_every_steps"),
        resumed_from_step=chosen.restart.get("resumed_from_step"),
    )
