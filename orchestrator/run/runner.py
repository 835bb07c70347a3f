"""One sink run, end to end: spec -> bed (cached) -> sink deck -> engine -> trajectory -> result.

Files written into RUN_DIR (DESIGN.md contract): spec.json (first), bed.in / log.bed /
bed.data (the bed as packed, linked from the cache), sink.in, log.sink, traj.raw,
trajectory.csv, and result.json last and atomically: a run is complete when
result.json exists.
"""
from __future__ import annotations

import errno
import json
import math
import os
import re
import shutil
import socket
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, replace
from datetime import datetime, timezone
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Optional

import numpy as np

from orchestrator import __version__
from orchestrator import scene as S
from orchestrator.run.beds import BedInfo, ensure_bed, link_bed, loop_stats
from orchestrator.engines.capabilities import liggghts_ratios
from orchestrator.engines.process import engine_version, get_engine
from orchestrator.core.errors import EngineError, FitError, Interrupted, SinkdemError
from orchestrator.run.progress import Progress, ThermoWatcher
from orchestrator.decks.render import render_scene
from orchestrator.decks.variables import TRAJ_FILE, contact_constants, deck_context

if TYPE_CHECKING:
    import pandas as pd

RELEASE_RE = re.compile(r"^SINKDEM_RELEASE zc0 (\S+) t_release (\S+) energy_bound (\S+)"
                        r"(?: ke_bed_before_release (\S+))?", re.M)
END_RE = re.compile(r"^SINKDEM_END step (\d+) t_rel (\S+)(?: stop_code (\S+))?", re.M)
TIMESTEP_RE = re.compile(r"^SINKDEM_TIMESTEP (\w+) step (\d+) rayleigh_fraction (\S+) hertz_fraction (\S+) "
                         r"skin_fraction (\S+)$", re.M)
HALT_RE = re.compile(r"^Fix halt condition for fix-id (\S+) met on step (\d+) with value (\S+)", re.M)


BLOWUP_REASONS = {
    "guard": "kinetic energy above the potential energy available at release (energy bound)",
    "guard_overlap": "a bead-bead overlap above 0.1 bead radius",
}
RELEASE_CONTACT_TOLERANCE = 0.5  # |a(0) - g_eff| above this fraction of g_eff: released in contact


def stop_code(log_text: str, end) -> tuple[int, str]:
    """(code, fix id): 1 at rest, 2 floor, 4 blow-up, 0 time limit; from the engine's halt message
    (LAMMPS fix halt) or the END line's stop_code (decks without fix halt)."""
    halts = HALT_RE.findall(log_text)
    if halts:
        fix_id, _, value = halts[-1]
        return (4 if fix_id.startswith("guard") else int(float(value))), fix_id
    return (int(float(end.group(3))) if end is not None and end.group(3) else 0), ""
TRAJ_COLUMNS = ["t_s", "z_m", "v_m_s", "a_m_s2"]
STOP_REASONS = {0: "time limit", 1: "at rest", 2: "reached floor", 4: "blow-up"}


def write_atomic(path: Path, text: str) -> None:
    """Write `text` to `path` via a temporary file and rename: readers never see a partial file."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def write_json_atomic(path: Path, obj: Any) -> None:
    write_atomic(path, json.dumps(obj, indent=2, sort_keys=False, allow_nan=False, default=_jsonify) + "\n")


def _jsonify(x):
    if isinstance(x, (np.floating,)):
        return float(x)
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, Path):
        return str(x)
    raise TypeError(f"not JSON serialisable: {type(x).__name__}")


def _finite(x: Any) -> Any:
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def needed_bytes(scene: S.Scene, backend: str) -> int:
    """Disk a run needs: the bed data twice (cache + run folder), the intruder rows, logs, restarts."""
    ctx = deck_context(scene, "sink", backend=backend)
    rows = ctx["sink_max_steps"] // max(ctx["traj_every_steps"], 1)
    restarts = 2 * ctx["bead_count"] * 400 if ctx["checkpoint_every_steps"] else 0
    return 2 * ctx["bead_count"] * 120 + rows * 2 * 90 + restarts + 2_000_000


def check_free_space(scene: S.Scene, run_dir: Path, backend: str) -> None:
    """Refuse to start a run the disk cannot hold (a clear error instead of a truncated run)."""
    need = needed_bytes(scene, backend)
    free = shutil.disk_usage(run_dir).free
    if free < need:
        raise OSError(errno.ENOSPC, f"No space left on device: {free / 1e6:.1f} MB free, a run of scene "
                                    f"{scene.name} needs about {need / 1e6:.1f} MB", str(run_dir))


def default_run_dir(scene: S.Scene, backend: str) -> Path:
    stamp = f"{scene.name}-{S.spec_hash(scene, backend, scene.templates)[:10]}"
    return Path("runs") / stamp


def provenance(scene: S.Scene, backend: str, np_ranks: int, threads: int) -> dict:
    return {
        "sinkdem_version": __version__, "backend": backend, "engine_version": engine_version(backend),
        "np": np_ranks, "omp_threads": threads, "python": sys.version.split()[0],
        "host": socket.gethostname(), "created_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
    }


def raw_to_trajectory(raw_path: Path, mass_kg: float) -> tuple[pd.DataFrame, float]:
    """traj.raw (step t_rel zc vz fz) -> trajectory (t_s, z_m, v_m_s, a_m_s2), down positive.

    z = zc(0) - zc(t): the intruder's lowest point below its release height, which is the free
    surface under it; v = -vz; a = -fz / m from the total force on the intruder (contacts +
    gravity), not from differencing positions.
    """
    import pandas as pd
    raw = np.loadtxt(raw_path, comments="#", ndmin=2)
    if raw.size == 0:
        raise EngineError(f"{raw_path}: no intruder output")
    _, idx = np.unique(raw[:, 0], return_index=True)  # a resumed run may repeat a step
    raw = raw[np.sort(idx)]
    zc0 = raw[0, 2]
    df = pd.DataFrame({"t_s": raw[:, 1], "z_m": zc0 - raw[:, 2], "v_m_s": -raw[:, 3],
                       "a_m_s2": -raw[:, 4] / mass_kg})
    return df, float(zc0)


@dataclass
class RunOptions:
    backend: str = "lammps"
    np_ranks: int = 1
    threads: int = 1
    templates_dir: Optional[Path] = None
    bed_cache: Optional[Path] = None
    progress: bool = True
    timeout_s: Optional[float] = None
    engine_mode: str = "module"
    label: Optional[str] = None
    progress_sink: Optional[Callable[[str, str, float, str], None]] = None


def _warm_imports() -> None:
    """Import what the analysis after the engine needs (pandas, scipy.stats: about 1 s) while the
    engine runs, so that it is not added to the run's wall time (docs/benchmarks.md, overhead)."""
    try:
        import scipy.stats  # noqa: F401

        from orchestrator.analysis import fit

        from orchestrator.analysis import kinematics  # noqa: F401
    except Exception:       # the analysis imports them again and reports the error there
        pass


def run_scene(scene: S.Scene, run_dir: Path | str | None = None, opts: RunOptions | None = None) -> dict:
    """Run one scene; returns result.json's content. Engine failures give status 'failed'."""
    opts = opts or RunOptions()
    threading.Thread(target=_warm_imports, name="sinkdem-warm-imports", daemon=True).start()
    if opts.templates_dir is None and scene.templates is not None:
        opts = replace(opts, templates_dir=Path(scene.templates))
    backend = opts.backend
    run_dir = Path(run_dir) if run_dir else default_run_dir(scene, backend)
    run_dir.mkdir(parents=True, exist_ok=True)
    if (run_dir / "result.json").exists():  # a rerun: the old result must not outlive the new run
        (run_dir / "result.json").unlink()
    check_free_space(scene, run_dir, backend)
    h = S.spec_hash(scene, backend, opts.templates_dir)
    resume = resume_point(run_dir, h)
    if resume is not None:
        return _resume(scene, run_dir, resume, opts)
    prov = provenance(scene, backend, opts.np_ranks, opts.threads)
    sink_deck = render_scene(scene, "sink", backend, opts.templates_dir)
    bed_deck = render_scene(scene, "bed", backend, opts.templates_dir)
    templates = {t.name: t for t in bed_deck.templates + sink_deck.templates}
    spec_doc = {
        "spec_hash": h, "bed_key": S.bed_key(scene, backend, opts.templates_dir), "seed": scene.seed,
        "scene": S.scene_dict(scene), "derived": derived(scene, backend), "provenance": prov,
        "templates": [vars(t) for t in sorted(templates.values(), key=lambda t: t.name)],
        "templates_mixed": len({t.origin for t in templates.values()}) > 1 or
                           any(t.origin == "user" for t in templates.values()),
    }
    write_json_atomic(run_dir / "spec.json", spec_doc)
    (run_dir / "sink.in").write_text(sink_deck.text)
    bar = Progress(enabled=opts.progress, label=opts.label or f"{scene.name} {backend}",
                   sink=opts.progress_sink)
    t_start = time.perf_counter()
    base = _base_result(scene, h, prov["engine_version"], opts)
    # ---- bed
    try:
        bed_watch = ThermoWatcher(bar, phase="bed", x_column="Step", x_total=expected_bed_steps(scene, backend))

        def on_attempt(n: int, friction: float) -> None:  # target protocol: one bar per packed bed
            bed_watch.restart(phase=f"bed#{n}" if n > 1 else "bed")

        bed = ensure_bed(scene, backend=backend, cache_dir=opts.bed_cache, np_ranks=opts.np_ranks,
                         threads=opts.threads, templates_dir=opts.templates_dir, on_log=bed_watch.feed,
                         on_attempt=on_attempt)
    except Interrupted as exc:
        bar.close()
        return _interrupted(run_dir, base, "bed", exc, time.perf_counter() - t_start)
    except SinkdemError as exc:
        bar.close()
        return _finish(run_dir, {**base, "status": "failed", "stage": "bed",
                                 "error": getattr(exc, "error_line", None) or str(exc),
                                 "message": str(exc), "wall_s": time.perf_counter() - t_start})
    link_bed(bed, run_dir)
    # ---- sink
    watch = ThermoWatcher(bar, phase="sink", x_column="v_t_rel", x_total=S.expected_sink_time_s(scene))
    engine = get_engine(backend, opts.engine_mode)
    try:
        res = engine.run(run_dir / "sink.in", run_dir, "log.sink", np=opts.np_ranks, threads=opts.threads,
                         on_log=watch.feed, timeout_s=opts.timeout_s)
    except Interrupted as exc:
        return _interrupted(run_dir, base, "sink", exc, time.perf_counter() - t_start)
    finally:
        bar.close()
    return finish_sink(scene, run_dir, res, bed, base, time.perf_counter() - t_start)


def expected_bed_steps(scene: S.Scene, backend: str) -> int:
    """Steps a bed is expected to settle in (the estimator's settle_factor x the free-fall steps)."""
    from orchestrator.decks.variables import throughput_table
    factor = throughput_table().get(backend, {}).get("settle_factor", 1.8)
    return int(factor * deck_context(scene, "bed", backend=backend)["settle_min_steps"])


def _base_result(scene: S.Scene, h: str, engine_version: str, opts: RunOptions) -> dict:
    backend = opts.backend
    return {"spec_hash": h, "backend": backend, "engine_version": engine_version,
            "g_eff_m_s2": scene.g_eff_m_s2, "intruder_mass_kg": S.intruder_mass_kg(scene),
            "lambda_m": S.lambda_m(scene), "seed": scene.seed, "scene": scene.name,
            "label": scene.label, "Pi": S.stiffness_number_Pi(scene),
            "timestep_s": S.timestep_s(scene),
            "timestep_rayleigh_fraction": S.timestep_s(scene) / S.rayleigh_time_s(scene),
            "effective_contact": effective_contact(scene, backend), "np": opts.np_ranks,
            "omp_threads": opts.threads}


RESTART_RE = re.compile(r"^sink\.restart\.(\d+)$")


@dataclass
class ResumePoint:
    restart_files: list  # newest first: (step, path)
    t_release_s: float
    energy_bound_J: float
    attempt: int


def resume_point(run_dir: Path, spec_hash_: str) -> Optional[ResumePoint]:
    """A run folder to continue: same spec, no result, a release line and restart points on disk."""
    spec_f, log = run_dir / "spec.json", run_dir / "log.sink"
    if (run_dir / "result.json").exists() or not spec_f.exists() or not log.exists():
        return None
    try:
        if json.loads(spec_f.read_text()).get("spec_hash") != spec_hash_:
            return None
    except (OSError, json.JSONDecodeError):
        return None
    rel = RELEASE_RE.search(log.read_text(errors="replace"))
    files = sorted(((int(m.group(1)), p) for p in run_dir.iterdir() if (m := RESTART_RE.match(p.name))),
                   reverse=True)
    if rel is None or not files:
        return None
    attempt = 1 + len(list(run_dir.glob("log.sink.resume*")))
    return ResumePoint(files, float(rel.group(2)), float(rel.group(3)), attempt)


def _resume(scene: S.Scene, run_dir: Path, rp: ResumePoint, opts: RunOptions) -> dict:
    """Continue a killed sink run from its newest readable restart point."""
    backend = opts.backend
    spec_doc = json.loads((run_dir / "spec.json").read_text())
    base = _base_result(scene, spec_doc["spec_hash"], spec_doc["provenance"]["engine_version"], opts)
    t_start = time.perf_counter()
    try:
        bed = ensure_bed(scene, backend=backend, cache_dir=opts.bed_cache, np_ranks=opts.np_ranks,
                         threads=opts.threads, templates_dir=opts.templates_dir)
    except Interrupted as exc:
        return _interrupted(run_dir, base, "bed", exc, time.perf_counter() - t_start)
    res = None
    for step, path in rp.restart_files:
        raw = run_dir / TRAJ_FILE
        if raw.exists():  # drop rows written after the restart point: they are written again
            lines = raw.read_text().splitlines(keepends=True)
            keep = [ln for ln in lines if ln.startswith("#") or (ln.split() and int(float(ln.split()[0])) <= step)]
            write_atomic(raw, "".join(keep))
        deck = render_scene(scene, "sink", backend, opts.templates_dir, resume=True, resume_file=path.name,
                            resume_t_release_s=rp.t_release_s, resume_energy_bound_J=rp.energy_bound_J)
        name = f"sink.resume{rp.attempt}.in"
        (run_dir / name).write_text(deck.text)
        log_name = f"log.sink.resume{rp.attempt}"
        bar = Progress(enabled=opts.progress, label=opts.label or f"{scene.name} {backend} (resumed)",
                       sink=opts.progress_sink)
        watch = ThermoWatcher(bar, phase="sink", x_column="v_t_rel", x_total=S.expected_sink_time_s(scene))
        try:
            res = get_engine(backend, opts.engine_mode).run(run_dir / name, run_dir, log_name, np=opts.np_ranks,
                                                            threads=opts.threads, on_log=watch.feed,
                                                            timeout_s=opts.timeout_s)
        except Interrupted as exc:
            return _interrupted(run_dir, {**base, "resumed_from_step": step}, "sink", exc,
                                time.perf_counter() - t_start)
        finally:
            bar.close()
        if res.ok or "read_restart" not in (res.error_line or "") and "restart" not in (res.error_line or ""):
            break
        path.unlink()  # a restart file cut by the kill: fall back to the previous one
    spec_doc.setdefault("resumed", []).append({"from_step": step, "restart_file": path.name, "deck": name,
                                               "log": log_name, "utc": datetime.now(timezone.utc).isoformat(
                                                   timespec="seconds")})
    write_json_atomic(run_dir / "spec.json", spec_doc)
    base["resumed_from_step"] = step
    return finish_sink(scene, run_dir, res, bed, base, time.perf_counter() - t_start, release_log=run_dir / "log.sink")


def finish_sink(scene: S.Scene, run_dir: Path, res, bed: BedInfo, base: dict, total_wall_s: float,
                release_log: Optional[Path] = None) -> dict:
    """Turn the sink log and intruder output into trajectory.csv and result.json."""
    log_text = res.log_path.read_text(errors="replace") if res.log_path.exists() else ""
    steps, loop_s, psteps = loop_stats(log_text)
    particles = bed.bead_count + 1
    ts = TIMESTEP_RE.search(log_text)  # LIGGGHTS fix check/timestep/gran, when the deck has it
    if ts:
        base = {**base, "timestep_check": {"phase": ts.group(1), "step": int(ts.group(2)),
                                           "rayleigh_fraction": float(ts.group(3)),
                                           "hertz_fraction": float(ts.group(4)),
                                           "skin_fraction": float(ts.group(5))}}
    common = {**base, "particles": particles, "bead_count": bed.bead_count, "steps": steps,
              "wall_s": res.wall_s, "total_wall_s": total_wall_s, "loop_s": loop_s,
              "particle_steps": psteps,
              "particle_steps_per_s": psteps / loop_s if loop_s > 0 else None,
              "bed_key": bed.key, "bed_reused": bed.reused, "bed_wall_s": bed.wall_s,
              "packing_fraction": _finite(bed.packing_fraction), "bed_depth_m": bed.surface_height_m,
              "packing_target": bed.target_packing_fraction, "packing_protocol": bed.protocol,
              "settle_friction": bed.settle_friction, "packing_attempts": len(bed.attempts) or 1,
              "warning": "; ".join(packing_warnings(scene, bed)) or None,
              "engine_version": res.version or base["engine_version"]}
    if not res.ok:
        contact = _release_contact(scene, run_dir)
        if contact:
            return _finish(run_dir, {**common, "status": "failed", "stage": "release",
                                     "error": f"{contact}; then the engine failed: {res.error_line}"})
        return _finish(run_dir, {**common, "status": "failed", "stage": "sink", "error": res.error_line,
                                 "message": f"engine failed: {res.error_line} (log: {res.log_path})"})
    end = END_RE.search(log_text)
    rel = RELEASE_RE.search(release_log.read_text(errors="replace") if release_log else log_text)
    if end is None or rel is None:
        return _finish(run_dir, {**common, "status": "failed", "stage": "sink",
                                 "error": "sink deck ended without its SINKDEM_RELEASE/SINKDEM_END lines",
                                 "message": f"incomplete sink log {res.log_path}"})
    code, halt_fix = stop_code(log_text, end)
    try:
        traj, zc0 = raw_to_trajectory(run_dir / TRAJ_FILE, S.intruder_mass_kg(scene))
    except (OSError, ValueError, EngineError) as exc:
        return _finish(run_dir, {**common, "status": "failed", "stage": "trajectory", "error": str(exc)})
    write_atomic(run_dir / "trajectory.csv", traj.to_csv(index=False, float_format="%.10g"))
    if rel.group(4) is not None:  # a bed packed at another E: how still it was when the intruder was released
        common["bed_ke_per_bead_at_release_J"] = float(rel.group(4)) / max(bed.bead_count, 1)
    common.update({"release_height_m": zc0, "stop_code": code,
                   "floor_gap_m": zc0 - scene.intruder.radius_m - float(traj["z_m"].max())})
    if not np.isfinite(traj.to_numpy()).all():
        return _finish(run_dir, {**common, "status": "failed", "stage": "sink",
                                 "error": "non-finite values (NaN) in the intruder trajectory: numerical blow-up"})
    if code & 4:
        why = BLOWUP_REASONS.get(halt_fix, "energy bound or overlap guard")
        return _finish(run_dir, {**common, "status": "failed", "stage": "sink", "stop_reason": "blow-up",
                                 "blowup_guard": halt_fix or None,
                                 "error": f"numerical blow-up: {why}; reduce the timestep "
                                          f"(dt = {S.timestep_s(scene):.4g} s = "
                                          f"{S.timestep_s(scene) / S.rayleigh_time_s(scene):.3g} T_R)"})
    contact = _release_contact(scene, run_dir)
    if contact:
        return _finish(run_dir, {**common, "status": "failed", "stage": "release", "error": contact})
    from orchestrator.analysis.fit import fit_kappa
    from orchestrator.analysis.kinematics import sink_kinematics
    kin = sink_kinematics(traj, scene.g_eff_m_s2)
    common.update({"v_max_m_s": kin.v_max_m_s, "a_peak_m_s2": kin.a_peak_m_s2,
                   "a_min_m_s2": kin.a_min_m_s2, "z_final_m": kin.z_final_m, "z_max_m": kin.z_max_m})
    if code & 2:
        return _finish(run_dir, {**common, "status": "reached_floor", "stop_reason": "reached floor",
                                 "z_sink_m": None, "t_sink_s": None,
                                 "message": "the intruder reached the floor: no sink depth"})
    if code == 0 and not scene.stop.fixed_run:
        return _finish(run_dir, {**common, "status": "failed", "stop_reason": "time limit",
                                 "error": f"intruder not at rest at the time limit t = {traj['t_s'].iloc[-1]:.4g} s "
                                          "(raise stop.max_time_s)",
                                 "z_sink_m": None, "t_sink_s": None})
    if not kin.at_rest:
        return _finish(run_dir, {**common, "status": "failed", "stop_reason": STOP_REASONS.get(code, "?"),
                                 "error": "the trajectory does not satisfy the kinematic rest rule "
                                          "(engine stopped on its own rule); see trajectory.csv",
                                 "z_sink_m": None, "t_sink_s": None})
    out = {**common, "status": "ok", "stop_reason": STOP_REASONS.get(code, "fixed run"),
           "z_sink_m": kin.z_sink_m, "t_sink_s": kin.t_sink_s, "z_rest_m": kin.z_rest_m,
           "floor_gap_m": zc0 - scene.intruder.radius_m - (kin.z_rest_m or kin.z_sink_m)}
    try:
        kf = fit_kappa(traj, scene.g_eff_m_s2, S.intruder_mass_kg(scene), S.lambda_m(scene))
        out.update({"kappa_N_m": kf.kappa_az_N_m, "kappa_se_N_m": kf.kappa_az_se_N_m,
                    "kappa_energy_N_m": kf.kappa_energy_N_m, "kappa_energy_se_N_m": kf.kappa_energy_se_N_m,
                    "alpha_N_s2_m2": kf.alpha_az_N_s2_m2, "fit_points": kf.n_points})
    except (FitError, ValueError) as exc:
        out.update({"kappa_N_m": None, "kappa_fit_error": str(exc)})
    return _finish(run_dir, out)


def packing_warnings(scene: S.Scene, bed: BedInfo) -> list[str]:
    """A poured bed whose core packing is far from container.packing_fraction says so: that number
    only sized the bead count (settle.protocol = "target" makes it a target)."""
    phi = bed.packing_fraction
    target = scene.container.packing_fraction
    if bed.protocol == "target" or phi is None or not math.isfinite(phi) or abs(phi - target) <= 0.02:
        return []
    return [f"the poured bed packs to {phi:.3f} in its core, not container.packing_fraction = {target:g} "
            "(which sized the bead count only); set settle.protocol = \"target\" to pack to it"]


def _release_contact(scene: S.Scene, run_dir: Path) -> Optional[str]:
    """A message if the intruder felt a contact force at release (a(0) far from g_eff), else None."""
    try:
        with open(run_dir / TRAJ_FILE) as fh:
            first = next(ln for ln in fh if ln.strip() and not ln.startswith("#"))
        a0 = -float(first.split()[4]) / S.intruder_mass_kg(scene)
    except (OSError, StopIteration, IndexError, ValueError):
        return None
    g = scene.g_eff_m_s2
    if abs(a0 - g) <= RELEASE_CONTACT_TOLERANCE * g:
        return None
    return (f"intruder released in contact with the bed: its acceleration at release is {a0:.4g} m/s2, "
            f"not g_eff = {g:.4g} m/s2 (the release must be at rest, just touching, with no contact force)")


def _interrupted(run_dir: Path, base: dict, stage: str, exc: Interrupted, wall_s: float) -> dict:
    """result.json of a run stopped by a signal or a cancelled Slurm step: where it stopped and
    where running it again continues (the newest restart point of the sink, else the stage's start)."""
    rp = resume_point(run_dir, base["spec_hash"]) if stage == "sink" else None
    if stage == "bed":
        resume = {"stage": "bed", "from_step": 0, "restart_file": None,
                  "from": "bed packing starts again (a bed has no restart points)"}
    elif rp is not None:
        step, path = rp.restart_files[0]
        resume = {"stage": "sink", "from_step": step, "restart_file": path.name,
                  "from": f"the sink continues from its restart point at step {step}"}
    else:
        resume = {"stage": "sink", "from_step": 0, "restart_file": None,
                  "from": "the sink starts again on the cached bed (no restart point yet: "
                          "output.checkpoint_interval_s sets their interval)"}
    return _finish(run_dir, {**base, "status": "interrupted", "stage": stage, "signal": exc.signal_name,
                             "message": f"interrupted: {exc}; run it again to continue ({resume['from']})",
                             "resume": resume, "wall_s": wall_s})


def _finish(run_dir: Path, result: dict) -> dict:
    result = {k: _finite(v) for k, v in result.items()}
    if result.get("status") in ("ok", "reached_floor"):  # restart points are only for unfinished runs
        for p in Path(run_dir).glob("sink.restart.*"):
            p.unlink()
    result.setdefault("z_sink_m", None)
    result.setdefault("t_sink_s", None)
    result.setdefault("kappa_N_m", None)
    result.setdefault("error", None)
    result["run_dir"] = str(run_dir)
    write_json_atomic(Path(run_dir) / "result.json", result)
    return result


def derived(scene: S.Scene, backend: str) -> dict:
    ctx = deck_context(scene, "sink", backend=backend)
    return {"bead_mass_kg": S.bead_mass_kg(scene), "intruder_mass_kg": S.intruder_mass_kg(scene),
            "bead_count_target": S.bead_count(scene), "bead_count": ctx["bead_count"],
            "youngs_modulus_used_Pa": S.youngs_modulus_used_Pa(scene),
            "Pi": S.stiffness_number_Pi(scene), "rayleigh_time_s": S.rayleigh_time_s(scene),
            "timestep_s": S.timestep_s(scene), "lambda_m": S.lambda_m(scene),
            "rest_speed_m_s": ctx["rest_speed_m_s"], "rest_window_steps": ctx["rest_window_steps"],
            "sink_max_steps": ctx["sink_max_steps"], "equilibrate_steps": ctx["equilibrate_steps"]}


def effective_contact(scene: S.Scene, backend: str) -> dict:
    """The contact parameters the engine really uses (LIGGGHTS fixes the ratios from nu)."""
    c = contact_constants(scene)
    nu = scene.material.poisson_ratio
    if backend == "lammps":
        if scene.numerics.pair_variant == "granular":
            return {"model": "granular hertz/material + mindlin + coeff_restitution",
                    "kn_Pa": c["kn_Pa"], "kt_Pa": c["kt_Pa"], "kt_over_kn": scene.material.kt_over_kn,
                    "gammat_over_gamman": scene.material.gammat_over_gamman,
                    "restitution": scene.material.restitution, "restitution_speed_independent": True}
        return {"model": "gran/hertz/history (damping ~ delta^1/2: restitution depends on speed)",
                "kn_Pa": c["legacy_kn_N_m"], "kt_Pa": c["legacy_kt_N_m"],
                "kt_over_kn": scene.material.kt_over_kn,
                "gammat_over_gamman": scene.material.gammat_over_gamman,
                "restitution_speed_independent": False}
    # LIGGGHTS hertz: kn = 4/3 Y* sqrt(R* d), kt = 8 G* sqrt(R* d); gamma ~ sqrt(S m*) for each
    kt_over_kn, gt_over_gn = liggghts_ratios(nu)
    return {"model": "liggghts gran model hertz tangential history",
            "kn_Pa": c["kn_Pa"], "kt_over_kn": kt_over_kn, "kt_Pa": kt_over_kn * c["kn_Pa"],
            "gammat_over_gamman": gt_over_gn, "restitution": scene.material.restitution,
            "restitution_speed_independent": True}
