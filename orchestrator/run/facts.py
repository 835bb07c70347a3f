"""What a run records about itself before the engine starts: its options, provenance, the derived
numbers and the effective contact model of spec.json, the first keys of result.json, and the disk
space it needs.
"""

from __future__ import annotations

import errno
import math
import os
import shutil
import socket
import sys
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Callable, Optional

from orchestrator import __version__
from orchestrator import scene as S
from orchestrator.core.errors import SpecError
from orchestrator.engines import registry
from orchestrator.engines.registry import engine_version


@dataclass
class RunOptions:
    """How a target is run (`run_scene(target, options)`): where (run_dir: None for
    runs/<name>-<id>), on how many ranks and threads, the bed cache, progress and limits."""

    run_dir: Optional[Path] = None
    np_ranks: int = 1
    threads: int = 1
    bed_cache: Optional[Path] = None
    progress: bool = True
    timeout_s: Optional[float] = None
    engine_mode: str = "module"
    label: Optional[str] = None
    progress_sink: Optional[Callable[[str, str, float, str], None]] = None


def check_options(opts: RunOptions) -> None:
    """The run options a command line gives (--np, --threads, --timeout): SpecError naming the
    option, its value and the valid range, before anything is written."""
    for flag, value in (("--np", opts.np_ranks), ("--threads", opts.threads)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise SpecError(
                f"{flag} = {value!r}: valid: an integer >= 1", path=flag, value=value, valid=">= 1"
            )
    t = opts.timeout_s
    if t is not None and (
        isinstance(t, bool) or not isinstance(t, (int, float)) or not math.isfinite(t) or t <= 0
    ):
        raise SpecError(
            f"--timeout = {t!r}: valid: a wall time in seconds > 0 (or no --timeout)",
            path="--timeout",
            value=t,
            valid="> 0",
        )


def default_run_dir(target: S.Target) -> Path:
    """runs/<name>-<spec hash> of the scene with its own templates entry (not --templates: as
    before): the target's id when it renders from that entry, else that of the scene's own."""
    t = target
    if t.templates != (Path(t.scene.templates) if t.scene.templates is not None else None):
        t = S.Target.of(t.scene, t.backend)
    return Path("runs") / f"{t.scene.name}-{t.spec_hash[:10]}"


def provenance(backend: str, np_ranks: int, threads: int) -> dict:
    """Where and by what a run was made: sinkdem, the engine and its version, ranks and threads,
    Python, host and time (spec.json's `provenance`)."""
    return {
        "sinkdem_version": __version__,
        "backend": backend,
        "engine_version": engine_version(backend),
        "np": np_ranks,
        "omp_threads": threads,
        "python": sys.version.split()[0],
        "host": socket.gethostname(),
        "created_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
    }


def needed_bytes(target: S.Target) -> int:
    """Disk a run needs: the bed data twice (cache + run folder), the intruder rows, logs,
    restarts."""
    d = target.derived
    rows = d.sink.max_steps // max(d.sink.traj_every_steps, 1)
    restarts = 2 * d.bead_count * 400 if d.sink.checkpoint_every_steps else 0
    return 2 * d.bead_count * 120 + rows * 2 * 90 + restarts + 2_000_000


def _existing(folder: Path) -> Path:
    """`folder`, or the nearest of its parents that exists (where a folder not made yet will be)."""
    where = Path(folder)
    while not where.exists() and where != where.parent:
        where = where.parent
    return where


def check_free_space(target: S.Target, run_dir: Path) -> None:
    """Refuse to start a run in a folder that cannot be written (a read-only file system, no
    permission) or on a disk that cannot hold it: a clear error instead of a truncated run."""
    where = _existing(run_dir)
    if not os.access(where, os.W_OK | os.X_OK):
        read_only = bool(os.statvfs(where).f_flag & os.ST_RDONLY)
        code = errno.EROFS if read_only else errno.EACCES
        raise OSError(code, os.strerror(code), str(run_dir))
    need = needed_bytes(target)
    free = shutil.disk_usage(where).free
    if free < need:
        raise OSError(
            errno.ENOSPC,
            f"No space left on device: {free / 1e6:.1f} MB free, a run of scene "
            f"{target.scene.name} needs about {need / 1e6:.1f} MB",
            str(run_dir),
        )


def derived(target: S.Target) -> dict:
    """spec.json's `derived`: the headline numbers of `Derived` (scene/numbers.py)."""
    d = target.derived
    return {
        "bead_mass_kg": d.bead_mass_kg,
        "intruder_mass_kg": d.intruder_mass_kg,
        "bead_count_target": d.bead_count_target,
        "bead_count": d.bead_count,
        "youngs_modulus_used_Pa": d.youngs_modulus_used_Pa,
        "Pi": d.Pi,
        "rayleigh_time_s": d.rayleigh_time_s,
        "timestep_s": d.timestep_s,
        "lambda_m": d.lambda_m,
        "rest_speed_m_s": d.sink.rest_speed_m_s,
        "rest_window_steps": d.sink.rest_window_steps,
        "rest_check_steps": d.sink.rest_check_steps,
        "rest_hold_samples": d.sink.rest_hold_samples,
        "sink_max_steps": d.sink.max_steps,
        "equilibrate_steps": d.sink.equilibrate_steps,
    }


def effective_contact(target: S.Target) -> dict:
    """The contact parameters the engine really uses (its backend's: engines/<name>/backend.py)."""
    return registry.effective_contact(target)


def base_result(target: S.Target, engine_version: str, opts: RunOptions) -> dict:
    """The first keys of result.json: what the run is, before anything ran."""
    scene, backend, d = target.scene, target.backend, target.derived
    return {
        "spec_hash": target.spec_hash,
        "backend": backend,
        "engine_version": engine_version,
        "g_eff_m_s2": scene.g_eff_m_s2,
        "intruder_mass_kg": d.intruder_mass_kg,
        "lambda_m": d.lambda_m,
        "seed": scene.seed,
        "scene": scene.name,
        "label": scene.label,
        "Pi": d.Pi,
        "timestep_s": d.timestep_s,
        "timestep_rayleigh_fraction": d.timestep_s / d.rayleigh_time_s,
        "effective_contact": effective_contact(target),
        "np": opts.np_ranks,
        "omp_threads": opts.threads,
        **({"bed_origin": target.bed_origin.to_dict()} if target.bed_origin else {}),
    }
