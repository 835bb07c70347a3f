"""One sink run, end to end: spec -> bed (cached) -> sink deck -> engine -> trajectory -> result.

Files written into RUN_DIR (DESIGN.md contract): spec.json (first), bed.in / log.bed /
bed.data (the bed as packed, linked from the cache), sink.in, log.sink, traj.raw,
trajectory.csv, and result.json last and atomically: a run is complete when
result.json exists.
"""
from __future__ import annotations

import json
import math
import os
import re
import socket
import sys
import tempfile
import time
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Callable, Optional

import numpy as np
import pandas as pd

from . import __version__
from . import spec as S
from .beds import BedInfo, ensure_bed, link_bed, loop_stats
from .engines import engine_version, get_engine
from .errors import EngineError, FitError, SinkdemError
from .fit import fit_kappa
from .kinematics import sink_kinematics
from .progress import Progress, ThermoWatcher
from .render import render_scene
from .variables import TRAJ_FILE, contact_constants, deck_context

RELEASE_RE = re.compile(r"^SINKDEM_RELEASE zc0 (\S+) t_release (\S+) energy_bound (\S+)", re.M)
END_RE = re.compile(r"^SINKDEM_END step (\d+) t_rel (\S+) stop_code (\S+)", re.M)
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


def default_run_dir(scene: S.Scene, backend: str) -> Path:
    stamp = f"{scene.name}-{S.spec_hash(scene, backend)[:10]}"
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


def expected_t_sink_s(scene: S.Scene) -> float:
    return S.expected_sink_time_s(scene)


def run_scene(scene: S.Scene, run_dir: Path | str | None = None, opts: RunOptions | None = None,
              on_event: Optional[Callable[[str, dict], None]] = None) -> dict:
    """Run one scene; returns result.json's content. Engine failures give status 'failed'."""
    opts = opts or RunOptions()
    backend = opts.backend
    run_dir = Path(run_dir) if run_dir else default_run_dir(scene, backend)
    run_dir.mkdir(parents=True, exist_ok=True)
    for stale in ("result.json",):
        if (run_dir / stale).exists():
            (run_dir / stale).unlink()
    h = S.spec_hash(scene, backend)
    prov = provenance(scene, backend, opts.np_ranks, opts.threads)
    sink_deck = render_scene(scene, "sink", backend, opts.templates_dir)
    bed_deck = render_scene(scene, "bed", backend, opts.templates_dir)
    templates = {t.name: t for t in bed_deck.templates + sink_deck.templates}
    spec_doc = {
        "spec_hash": h, "bed_key": S.bed_key(scene, backend), "seed": scene.seed,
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
    base = {"spec_hash": h, "backend": backend, "engine_version": prov["engine_version"],
            "g_eff_m_s2": scene.g_eff_m_s2, "intruder_mass_kg": S.intruder_mass_kg(scene),
            "lambda_m": S.lambda_m(scene), "seed": scene.seed, "scene": scene.name,
            "label": scene.label, "Pi": S.stiffness_number_Pi(scene),
            "timestep_s": S.timestep_s(scene),
            "timestep_rayleigh_fraction": S.timestep_s(scene) / S.rayleigh_time_s(scene),
            "effective_contact": effective_contact(scene, backend), "np": opts.np_ranks,
            "omp_threads": opts.threads}
    # ---- bed
    try:
        bed_watch = ThermoWatcher(bar, phase="bed", x_column="Step",
                                  x_total=deck_context(scene, "bed", backend=backend)["settle_min_steps"])
        bed = ensure_bed(scene, backend=backend, cache_dir=opts.bed_cache, np_ranks=opts.np_ranks,
                         threads=opts.threads, templates_dir=opts.templates_dir, on_log=bed_watch.feed)
    except SinkdemError as exc:
        bar.close()
        return _finish(run_dir, {**base, "status": "failed", "stage": "bed",
                                 "error": getattr(exc, "error_line", None) or str(exc),
                                 "message": str(exc), "wall_s": time.perf_counter() - t_start})
    link_bed(bed, run_dir)
    if on_event:
        on_event("bed", {"reused": bed.reused, "key": bed.key})
    # ---- sink
    watch = ThermoWatcher(bar, phase="sink", x_column="v_t_rel", x_total=expected_t_sink_s(scene))
    engine = get_engine(backend, opts.engine_mode)
    res = engine.run(run_dir / "sink.in", run_dir, "log.sink", np=opts.np_ranks, threads=opts.threads,
                     on_log=watch.feed, timeout_s=opts.timeout_s)
    bar.close()
    return finish_sink(scene, run_dir, res, bed, base, time.perf_counter() - t_start)


def finish_sink(scene: S.Scene, run_dir: Path, res, bed: BedInfo, base: dict, total_wall_s: float) -> dict:
    """Turn the sink log and intruder output into trajectory.csv and result.json."""
    log_text = res.log_path.read_text(errors="replace") if res.log_path.exists() else ""
    steps, loop_s, psteps = loop_stats(log_text)
    particles = bed.bead_count + 1
    common = {**base, "particles": particles, "bead_count": bed.bead_count, "steps": steps,
              "wall_s": res.wall_s, "total_wall_s": total_wall_s, "loop_s": loop_s,
              "particle_steps": psteps,
              "particle_steps_per_s": psteps / loop_s if loop_s > 0 else None,
              "bed_key": bed.key, "bed_reused": bed.reused, "bed_wall_s": bed.wall_s,
              "packing_fraction": _finite(bed.packing_fraction), "bed_depth_m": bed.surface_height_m,
              "engine_version": res.version or base["engine_version"]}
    if not res.ok:
        return _finish(run_dir, {**common, "status": "failed", "stage": "sink", "error": res.error_line,
                                 "message": f"engine failed: {res.error_line} (log: {res.log_path})"})
    end = END_RE.search(log_text)
    rel = RELEASE_RE.search(log_text)
    if end is None or rel is None:
        return _finish(run_dir, {**common, "status": "failed", "stage": "sink",
                                 "error": "sink deck ended without its SINKDEM_RELEASE/SINKDEM_END lines",
                                 "message": f"incomplete sink log {res.log_path}"})
    code = int(float(end.group(3)))
    try:
        traj, zc0 = raw_to_trajectory(run_dir / TRAJ_FILE, S.intruder_mass_kg(scene))
    except (OSError, ValueError, EngineError) as exc:
        return _finish(run_dir, {**common, "status": "failed", "stage": "trajectory", "error": str(exc)})
    write_atomic(run_dir / "trajectory.csv", traj.to_csv(index=False, float_format="%.10g"))
    common.update({"release_height_m": zc0, "stop_code": code,
                   "floor_gap_m": zc0 - scene.intruder.radius_m - float(traj["z_m"].max())})
    if not np.isfinite(traj.to_numpy()).all():
        return _finish(run_dir, {**common, "status": "failed", "stage": "sink",
                                 "error": "non-finite values (NaN) in the intruder trajectory: numerical blow-up"})
    if code & 4:
        return _finish(run_dir, {**common, "status": "failed", "stage": "sink", "stop_reason": "blow-up",
                                 "error": "numerical blow-up: kinetic energy above the energy available at "
                                          "release, or a bead-bead overlap above "
                                          f"{0.1:g} r; reduce the timestep"})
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


def _finish(run_dir: Path, result: dict) -> dict:
    result = {k: _finite(v) for k, v in result.items()}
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
    kt_over_kn = 3.0 * (1.0 - nu) / (2.0 - nu)
    return {"model": "liggghts gran model hertz tangential history",
            "kn_Pa": c["kn_Pa"], "kt_over_kn": kt_over_kn, "kt_Pa": kt_over_kn * c["kn_Pa"],
            "gammat_over_gamman": math.sqrt(kt_over_kn), "restitution": scene.material.restitution,
            "restitution_speed_independent": True}
