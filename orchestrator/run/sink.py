"""The end of a sink run: the sink log and the intruder output turned into trajectory.csv and the
run's record keys (ok or reached_floor), or RunFailed with the stage, the reason and the keys.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Optional

import numpy as np

from orchestrator import scene as S
from orchestrator.core.errors import EngineError, FitError, RunFailed
from orchestrator.core.io import cut_short, no_space, write_atomic
from orchestrator.decks.variables import TRAJ_FILE
from orchestrator.readers.markers import (
    STOP_REASONS,
    end_line,
    loop_stats,
    release_line,
    stop_code,
    timestep_check,
)
from orchestrator.readers.trajectory import raw_to_trajectory
from orchestrator.run.beds import BedInfo
from orchestrator.run.release import depths_from_surface, release_facts
from orchestrator.run.result import _finite

if TYPE_CHECKING:
    from orchestrator.analysis.fit import KappaFit

BLOWUP_REASONS = {
    "guard": "kinetic energy above the potential energy available at release (energy bound)",
    "guard_overlap": "a bead-bead overlap above 0.1 bead radius",
}
RELEASE_CONTACT_TOLERANCE = 0.5  # |a(0) - g_eff| above this fraction of g_eff: released in contact


def finish_sink(
    target: S.Target,
    run_dir: Path,
    res,
    bed: BedInfo,
    total_wall_s: float,
    release_log: Optional[Path] = None,
) -> dict:
    """The sink log and intruder output turned into trajectory.csv; returns the run's record keys
    of an ok or reached_floor sink. RunFailed (the stage, the reason and the keys it had got) when
    the engine failed, the log or trajectory is unusable, or the intruder did not come to rest."""
    scene, d = target.scene, target.derived
    log_text = res.log_path.read_text(errors="replace") if res.log_path.exists() else ""
    full = _cut_by_full_disk(run_dir, res.log_path, log_text)
    if full is not None:
        raise full
    common = _run_facts(scene, res, bed, log_text, total_wall_s)
    if not res.ok:
        raise _engine_failure(scene, d, run_dir, res, common)
    release_text = release_log.read_text(errors="replace") if release_log else log_text
    end, rel = _end_and_release(res, log_text, release_text, common)
    code, halt_fix = stop_code(log_text, end)
    try:
        traj, zc0 = raw_to_trajectory(run_dir / TRAJ_FILE, d.intruder_mass_kg)
    except (OSError, ValueError, EngineError) as exc:
        raise RunFailed("trajectory", str(exc), facts=common) from None
    facts = release_facts(target, run_dir, zc0, release_text)  # the surface, the stresses
    if "release_offset_m" in facts:
        traj["z_surface_m"] = traj["z_m"] - facts["release_offset_m"]
    write_atomic(run_dir / "trajectory.csv", traj.to_csv(index=False, float_format="%.10g"))
    common.update(facts)
    if rel.ke_bed_J is not None:  # a bed packed at another E: how still it was at release
        common["bed_ke_per_bead_at_release_J"] = rel.ke_bed_J / max(bed.bead_count, 1)
    common.update(
        {
            "release_height_m": zc0,
            "stop_code": code,
            "floor_gap_m": zc0 - scene.intruder.radius_m - float(traj["z_m"].max()),
        }
    )
    _check_trajectory(scene, d, run_dir, traj, code, halt_fix, common)
    out = _analysed(scene, d, traj, zc0, code, common)
    return {**out, **depths_from_surface(out)}


def _engine_failure(scene: S.Scene, d, run_dir: Path, res, common: dict) -> RunFailed:
    """The RunFailed of a sink the engine failed: at release when the intruder was released in
    contact (_release_contact), else in the sink."""
    contact = _release_contact(scene, d, run_dir)
    if contact:
        return RunFailed(
            "release", f"{contact}; then the engine failed: {res.error_line}", facts=common
        )
    return RunFailed(
        "sink",
        res.error_line,
        facts=common,
        message=f"engine failed: {res.error_line} (log: {res.log_path})",
    )


def _end_and_release(res, log_text: str, release_text: str, common: dict):
    """The SINKDEM_END line of the sink log and the SINKDEM_RELEASE line of the release log;
    RunFailed when either is missing."""
    end = end_line(log_text)
    rel = release_line(release_text)
    if end is None or rel is None:
        raise RunFailed(
            "sink",
            "sink deck ended without its SINKDEM_RELEASE/SINKDEM_END lines",
            message=f"incomplete sink log {res.log_path}",
            facts=common,
        )
    return end, rel


def _cut_by_full_disk(run_dir: Path, log_path: Path, log_text: str) -> Optional[OSError]:
    """On a full disk (core.io.no_space), the engine output it cut short, as the write that failed
    (`cannot write <file>: No space left on device ...`): the log without its SINKDEM_END line, or
    traj.raw empty or ending mid-line. None when the disk has room or the output is whole."""
    if no_space(run_dir) is None:
        return None
    if end_line(log_text) is None:
        return cut_short(
            log_path, f"the engine's {log_path.name} ends without its SINKDEM_END line"
        )
    raw = run_dir / TRAJ_FILE
    tail = b""
    if raw.is_file() and raw.stat().st_size:
        with open(raw, "rb") as fh:
            fh.seek(-1, 2)
            tail = fh.read(1)
    if tail != b"\n":
        return cut_short(raw, f"the engine's {TRAJ_FILE} is empty or ends mid-line")
    return None


def _run_facts(scene: S.Scene, res, bed: BedInfo, log_text: str, total_wall_s: float) -> dict:
    """The keys of every sink result: cost, bed, packing and the engine's timestep check."""
    steps, loop_s, psteps = loop_stats(log_text)
    ts = timestep_check(log_text)  # LIGGGHTS fix check/timestep/gran, when the deck has it
    out = {"timestep_check": ts} if ts else {}
    if res.version:  # the version line of the engine that ran the sink
        out["engine_version"] = res.version
    return {
        **out,
        "particles": bed.bead_count + 1,
        "bead_count": bed.bead_count,
        "steps": steps,
        "wall_s": res.wall_s,
        "total_wall_s": total_wall_s,
        "loop_s": loop_s,
        "particle_steps": psteps,
        "particle_steps_per_s": psteps / loop_s if loop_s > 0 else None,
        "bed_key": bed.key,
        "bed_reused": bed.reused,
        "bed_wall_s": bed.wall_s,
        "packing_fraction": _finite(bed.packing_by(scene.settle.packing_measure)),
        "packing_measure": scene.settle.packing_measure,
        "packing_fraction_centres": _finite(bed.packing_by("centres")),
        "packing_fraction_volume": _finite(bed.packing_by("volume")),
        "bed_depth_m": bed.surface_height_m,
        "packing_target": bed.target_packing_fraction,
        "packing_protocol": bed.protocol,
        "settle_friction": bed.settle_friction,
        "packing_attempts": len(bed.attempts) or 1,
        "warning": "; ".join(packing_warnings(scene, bed)) or None,
    }


def _check_trajectory(
    scene: S.Scene, d: S.Derived, run_dir: Path, traj, code: int, halt_fix: str, facts: dict
) -> None:
    """RunFailed for a trajectory that cannot be analysed (NaN, blow-up, released in contact)."""
    if not np.isfinite(traj.to_numpy()).all():
        raise RunFailed(
            "sink",
            "non-finite values (NaN) in the intruder trajectory: numerical blow-up",
            facts=facts,
        )
    if code & 4:
        why = BLOWUP_REASONS.get(halt_fix, "energy bound or overlap guard")
        last = traj.iloc[-1]
        raise RunFailed(
            "sink",
            f"numerical blow-up: {why} at t = {last['t_s']:.3g} s, the "
            f"intruder {last['z_m'] * 100:.3g} cm deep at {abs(last['v_m_s']):.2g} "
            f"m/s; reduce the timestep (dt = {d.timestep_s:.4g} s = "
            f"{d.timestep_s / d.rayleigh_time_s:.3g} T_R) or stiffen the beads "
            "(material.youngs_modulus_Pa)",
            facts={**facts, "stop_reason": "blow-up", "blowup_guard": halt_fix or None},
        )
    contact = _release_contact(scene, d, run_dir)
    if contact:
        raise RunFailed("release", contact, facts=facts)


def _analysed(scene: S.Scene, d: S.Derived, traj, zc0: float, code: int, common: dict) -> dict:
    """Kinematics and kappa of a usable trajectory: ok or reached_floor; RunFailed when the
    intruder was not at rest (the time limit, or the engine's own rule)."""
    from orchestrator.analysis.kinematics import sink_kinematics

    kin = sink_kinematics(traj, scene.g_eff_m_s2)
    common = {
        **common,
        "v_max_m_s": kin.v_max_m_s,
        "a_peak_m_s2": kin.a_peak_m_s2,
        "a_min_m_s2": kin.a_min_m_s2,
        "z_final_m": kin.z_final_m,
        "z_max_m": kin.z_max_m,
    }
    if code & 2:
        return {
            **common,
            "status": "reached_floor",
            "stop_reason": "reached floor",
            "z_sink_m": None,
            "t_sink_s": None,
            "message": "the intruder reached the floor: no sink depth",
            **_kappa_above_floor(scene, d, traj, zc0),
        }
    if code == 0 and not scene.stop.fixed_run:
        raise RunFailed(
            "sink",
            f"intruder not at rest at the time limit t = "
            f"{traj['t_s'].iloc[-1]:.4g} s (raise stop.max_time_s)",
            facts={**common, "stop_reason": "time limit"},
        )
    if not kin.at_rest:
        raise RunFailed(
            "sink",
            "the trajectory does not satisfy the kinematic rest rule (engine "
            "stopped on its own rule); see trajectory.csv",
            facts={**common, "stop_reason": STOP_REASONS.get(code, "?")},
        )
    out = {
        **common,
        "status": "ok",
        "stop_reason": STOP_REASONS.get(code, "fixed run"),
        "z_sink_m": kin.z_sink_m,
        "t_sink_s": kin.t_sink_s,
        "z_rest_m": kin.z_rest_m,
        "floor_gap_m": zc0 - scene.intruder.radius_m - (kin.z_rest_m or kin.z_sink_m),
    }
    out.update(_kappa_fit(scene, d, traj)[0])
    return out


def _kappa_fit(scene: S.Scene, d: S.Derived, traj) -> tuple[dict, Optional["KappaFit"]]:
    """(result keys, analysis.fit.KappaFit) of Eq. 2 fitted on the penetration phase; when it
    cannot be fitted, (kappa None and why, None)."""
    from orchestrator.analysis.fit import fit_kappa

    try:
        kf = fit_kappa(traj, scene.g_eff_m_s2, d.intruder_mass_kg, d.lambda_m)
    except (FitError, ValueError) as exc:
        return {"kappa_N_m": None, "kappa_fit_error": str(exc)}, None
    return {
        "kappa_N_m": kf.kappa_az_N_m,
        "kappa_se_N_m": kf.kappa_az_se_N_m,
        "kappa_energy_N_m": kf.kappa_energy_N_m,
        "kappa_energy_se_N_m": kf.kappa_energy_se_N_m,
        "alpha_N_s2_m2": kf.alpha_az_N_s2_m2,
        "fit_points": kf.n_points,
        "fit_z_end_m": kf.z_end_m,
    }, kf


def _kappa_above_floor(scene: S.Scene, d: S.Derived, traj, zc0: float) -> dict:
    """kappa of a run that reached the floor, from its penetration phase (Eq. 2, as for an ok run),
    when that phase ended (v below kinematics.OFF_FRAC v_max) at least one intruder radius R above
    the floor: the bed slowed the intruder and it crept on to the floor afterwards (LIGGGHTS's beds
    that never come to rest, docs/liggghts.md). The floor is at depth z = zc0 - R (the intruder's
    lowest point on it). A phase that ends closer is the floor stopping it: no kappa, and why."""
    keys, kf = _kappa_fit(scene, d, traj)
    if kf is None:
        return keys
    radius_m = scene.intruder.radius_m
    gap_m = zc0 - radius_m - kf.z_end_m
    if gap_m < radius_m:
        return {
            "kappa_N_m": None,
            "kappa_fit_error": f"the penetration phase ended {gap_m * 100:.3g} cm above the "
            f"floor, less than "
            f"the intruder radius ({radius_m * 100:.3g} cm): the floor stopped it, not the bed",
        }
    return keys


def packing_warnings(scene: S.Scene, bed: BedInfo) -> list[str]:
    """A poured bed whose core packing is far from container.packing_fraction says so: that number
    only sized the bead count (settle.protocol = "target" makes it a target)."""
    phi = bed.packing_by(scene.settle.packing_measure)
    target = scene.container.packing_fraction
    packed_to_target = bed.protocol in ("target", "fast")
    if packed_to_target or phi is None or not math.isfinite(phi) or abs(phi - target) <= 0.02:
        return []
    return [
        f"the poured bed packs to {phi:.3f} in its core (by {scene.settle.packing_measure}), not "
        f"container.packing_fraction = {target:g} "
        '(which sized the bead count only); set settle.protocol = "target" to pack to it'
    ]


def _release_contact(scene: S.Scene, d: S.Derived, run_dir: Path) -> Optional[str]:
    """A message if the intruder felt a contact force at release (a(0) far from g_eff), else
    None."""
    try:
        with open(run_dir / TRAJ_FILE) as fh:
            first = next(ln for ln in fh if ln.strip() and not ln.startswith("#"))
        a0 = -float(first.split()[4]) / d.intruder_mass_kg
    except (OSError, StopIteration, IndexError, ValueError):
        return None
    g = scene.g_eff_m_s2
    if abs(a0 - g) <= RELEASE_CONTACT_TOLERANCE * g:
        return None
    return (
        f"intruder released in contact with the bed: its acceleration at release is {a0:.4g} m/s2, "
        f"not g_eff = {g:.4g} m/s2 (the release must be at rest, just touching, with no contact "
        f"force)"
    )
