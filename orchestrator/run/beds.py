"""Beds: packed once per key, cached on disk, shared by every run that needs the same bed.

A bed is keyed by what shapes it (``spec.bed_key``): beads, material, container,
settling, numerics, seed and backend, not g_eff (unless the bed is settled at
g_eff or its stiffness follows g_eff). The cache folder holds one folder per
key with the deck as run, the engine log, the data file and ``bed.json``; it
is built in a temporary folder under a file lock and renamed into place, so
concurrent runs never pack the same bed twice and never see half a bed. bed.json records the
checksum of bed.data, which is checked before each reuse; a damaged entry is set aside and packed
again, and run folders hold their own copy of the bed (run/bedcache.py).
"""

from __future__ import annotations

import functools
import json
import os
import shutil
import threading
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable, Optional

from filelock import FileLock

from orchestrator import scene as S
from orchestrator.core.io import write_text
from orchestrator.core.errors import EngineError, Interrupted
from orchestrator.run import bed_restart, fast_packing
from orchestrator.run.packing import Attempt, first_friction, next_step
from orchestrator.decks.render import render_target
from orchestrator.decks.variables import BED_DATA_FILE
from orchestrator.readers.markers import loop_stats, settle_line
from orchestrator.run import bedcache
from orchestrator.run.bed_attempts import (
    Packed,
    attempts_dir,
    bed_info,
    keep_attempt,
    saved_attempts,
    unreachable_error,
)
from orchestrator.run.bed_record import (
    BedInfo,
    _load,  # noqa: F401
    _with_volume,
    bed_geometry,
)


def default_cache_dir() -> Path:
    env = os.environ.get("SINKDEM_CACHE")
    base = Path(env) if env else Path.home() / ".cache" / "sinkdem"
    return base / "beds"


_SCRATCH = threading.local()


def _scratch(path: Path) -> Path:
    """A fresh temporary folder, removed when the call that made it ends (`_removes_scratch`)."""
    shutil.rmtree(path, ignore_errors=True)
    path.mkdir()
    _SCRATCH.dirs = getattr(_SCRATCH, "dirs", []) + [path]
    return path


def _removes_scratch(fn):
    """However `fn` ends (a result, an error, Interrupted by SIGTERM), its `_scratch` folders are
    gone after it: renamed into place or kept as .failed already, else removed here."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        mark = len(getattr(_SCRATCH, "dirs", []))
        try:
            return fn(*args, **kwargs)
        finally:
            dirs = getattr(_SCRATCH, "dirs", [])
            for d in dirs[mark:]:
                shutil.rmtree(d, ignore_errors=True)
            _SCRATCH.dirs = dirs[:mark]

    return wrapper


@bedcache.names_cache_writes(default_cache_dir)
@_removes_scratch
def ensure_bed(
    target: S.Target,
    *,
    cache_dir: Path | str | None = None,
    np_ranks: int = 1,
    threads: int = 1,
    on_log: Optional[Callable[[str], None]] = None,
    on_attempt: Optional[Callable[[int, float], None]] = None,
    restart_every_steps: Optional[int] = None,
) -> BedInfo:
    """The settled bed of `target` (its scene on its backend with its templates): from the cache, or
    packed now (once, under a lock).

    Protocol `poured`: one settling at settle.friction (or the material's). Protocol `target`: beds
    are packed with the settling friction of the search in packing.py until the core packing
    fraction is container.packing_fraction within settle.target_tolerance; a target the search
    shows unreachable raises PackingError (no bed is cached). Packing writes restart points every
    `restart_every_steps` (None: bed_restart.restart_every_steps) and continues from those a killed
    packing of the same bed left (bed_restart.py)."""
    scene = target.scene
    cache = Path(cache_dir) if cache_dir else default_cache_dir()
    cache.mkdir(parents=True, exist_ok=True)
    key = target.bed_key
    final = cache / key
    meta = final / "bed.json"
    if meta.exists():  # checked (bedcache.damage) before it is reused; a damaged entry: below
        found = _load(meta, reused=True)
        if bedcache.damage(found) is None:
            return _with_volume(found, scene)
    with FileLock(str(cache / f"{key}.lock")):
        damaged = _damaged_entry(meta)
        if damaged is None and meta.exists():
            return _with_volume(_load(meta, reused=True), scene)
        bed_restart.clear_dead(cache, key)
        tmp = _scratch(cache / f".{key}.tmp-{os.getpid()}")
        every = bed_restart.restart_every_steps(target, restart_every_steps)
        job = PackJob(target, tmp, cache, np_ranks, threads, on_log, every)
        try:
            info = _pack_new(job, on_attempt)
            bedcache.stamp(info, tmp / BED_DATA_FILE)
            info.repacked_because = damaged
            write_text(tmp / "bed.json", json.dumps(asdict(info), indent=2))
            tmp.rename(final)
        except Interrupted:  # SIGTERM: the restart points wait in .KEY.restart for the next start
            bed_restart.keep(tmp, cache, key)
            raise
        finally:
            if tmp.exists():
                shutil.rmtree(tmp, ignore_errors=True)
        return info


@dataclass(frozen=True)
class PackJob:
    """One bed's packing: its target, the scratch folder it is packed in, the cache (whose waiting
    restart points it continues), the engine's ranks and threads, the engine-log feed, and restart
    points every `every` steps (0: none). `pack(friction)` packs it once (the protocols below call
    it once per attempt)."""

    target: S.Target
    tmp: Path
    cache: Path
    np_ranks: int
    threads: int
    on_log: Optional[Callable[[str], None]] = None
    every: int = 0

    def pack(self, friction: Optional[float] = None) -> Packed:
        return _pack_once(self, friction)


def _pack_new(job: PackJob, on_attempt) -> BedInfo:
    """Pack the bed of `job` in its scratch folder by its scene's protocol (target: the friction
    search; fast; poured: one settling) and return its record."""
    target = job.target
    scene = target.scene
    if scene.settle.protocol == "target":
        return _pack_to_target(job, on_attempt)
    if scene.settle.protocol == "fast":
        return _pack_fast(job, on_attempt)
    packed = job.pack()
    return bed_info(
        scene, target.bed_key, target.backend, job.cache / target.bed_key, [packed], packed
    )


def _damaged_entry(meta: Path) -> Optional[str]:
    """Under the key's lock: why the entry of bed.json `meta` is damaged, the entry set aside
    (bedcache.set_aside); None when there is no entry or it is sound."""
    if not meta.exists():
        return None
    why = bedcache.damage(_load(meta, reused=True))
    if why is not None:
        moved = bedcache.set_aside(meta.parent, why, locked=True)
        why = f"{why}; the damaged entry is {moved}"
    return why


def _default_settle_friction(scene: S.Scene) -> float:
    """The settling friction of a bed packed without a searched one: settle.friction, else the
    material's."""
    return scene.settle.friction if scene.settle.friction is not None else scene.material.friction


def _checked_bed_log(scene: S.Scene, res, tmp: Path, keep: Path) -> str:
    """The bed log of a packing that ran, ended with its SINKDEM_SETTLE line and bed data, and
    settled; otherwise EngineError (a failed or unsettled bed moved to `keep`)."""
    log_text = res.log_path.read_text(errors="replace") if res.log_path.exists() else ""
    if not res.ok:
        shutil.rmtree(keep, ignore_errors=True)
        tmp.rename(keep)
        raise EngineError(
            f"bed packing failed: {res.error_line} (deck and log in {keep})",
            error_line=res.error_line,
            log_path=str(keep / "log.bed"),
        )
    settle = settle_line(log_text)
    if settle is None or not (tmp / BED_DATA_FILE).exists():
        raise EngineError(
            f"bed deck ended without its SINKDEM_SETTLE line or {BED_DATA_FILE} "
            f"(log in {tmp / 'log.bed'})",
            log_path=str(tmp / "log.bed"),
        )
    if not settle.settled:
        shutil.rmtree(keep, ignore_errors=True)
        tmp.rename(keep)
        threshold = scene.settle.ke_per_bead_threshold
        raise EngineError(
            f"bed did not settle: mean KE per bead {settle.ke_per_bead_J:.3g} J after "
            f"{settle.steps} steps is above "
            f"{threshold:g} m_b g r; raise settle.max_time_s or settle.ke_per_bead_threshold "
            f"(log in {keep / 'log.bed'})",
            error_line="bed did not settle",
            log_path=str(keep / "log.bed"),
        )
    return log_text


@bedcache.names_full_disk
def _pack_once(job: PackJob, friction: Optional[float] = None) -> Packed:
    """Render and run the bed deck in job.tmp (settling friction `friction` if given; restart
    points every job.every steps, continued from a killed packing's: bed_restart.run_bed); a failed
    or unsettled bed is moved to ``.KEY.failed`` and raises EngineError."""
    target, tmp, cache = job.target, job.tmp, job.cache
    scene, key = target.scene, target.bed_key
    extra = {} if friction is None else {"friction": friction}
    deck = render_target(target, "bed", **extra)
    write_text(tmp / "bed.in", deck.text)
    every = job.every if bed_restart.resumable(deck, target.backend) else 0
    run = bed_restart.run_bed(
        target, tmp, cache, deck.text, every, extra, job.np_ranks, job.threads, job.on_log
    )
    bed_restart.drop(tmp, cache, key)
    log_text = _checked_bed_log(scene, run.result, tmp, cache / f".{key}.failed")
    settle = settle_line(log_text)
    settle_steps, ke = settle.steps, settle.ke_per_bead_J
    _, loop, psteps = loop_stats(log_text)
    surface, core = bed_geometry(tmp / BED_DATA_FILE, scene.container.radius_m, scene.bead.radius_m)
    used = friction if friction is not None else _default_settle_friction(scene)
    phi = core.volume if scene.settle.packing_measure == "volume" else core.centres
    return Packed(
        used,
        settle_steps,
        ke,
        run.result.wall_s,
        run.result.version,
        loop,
        psteps,
        surface,
        float(phi),
        float(core.centres),
        float(core.volume),
        bed_restart.piece_facts(run),
    )


def _search_so_far(scene: S.Scene, packed: list[Packed]):
    """(attempts, verdict, next friction) of a target search from its saved attempts `packed`:
    the verdict None and the first friction of packing.first_friction when there are none."""
    phi_target, tol = scene.container.packing_fraction, scene.settle.target_tolerance
    attempts = [Attempt(p.friction, p.packing_fraction) for p in packed]
    if not attempts:
        return attempts, None, first_friction(phi_target, scene.settle.friction)
    verdict = next_step(phi_target, tol, attempts, scene.settle.max_attempts)
    return attempts, verdict, verdict.next_friction


def _pack_to_target(job: PackJob, on_attempt) -> BedInfo:
    """The `target` protocol: the friction search of packing.next_step, one packed bed per attempt.
    Each attempt's deck, log and result are kept in the cache (`attempts_dir`) as soon as it is
    packed, so a stopped search continues with the next attempt; they end in the bed folder
    (attempt-N/), whose bed is the accepted attempt's."""
    target, tmp, cache = job.target, job.tmp, job.cache
    scene, key = target.scene, target.bed_key
    phi_target = scene.container.packing_fraction
    tol = scene.settle.target_tolerance
    adir = attempts_dir(cache, key)
    packed = saved_attempts(adir)
    attempts, verdict, mu = _search_so_far(scene, packed)
    chosen = None
    while verdict is None or not verdict.done:
        if on_attempt is not None:
            on_attempt(len(packed) + 1, mu)
        p = job.pack(mu)
        packed.append(p)
        attempts.append(Attempt(mu, p.packing_fraction))
        keep_attempt(tmp, adir / f"attempt-{len(packed)}", p)
        verdict = next_step(phi_target, tol, attempts, scene.settle.max_attempts)
        chosen = p
        mu = verdict.next_friction
    if verdict.accepted is None:
        shutil.rmtree(adir, ignore_errors=True)
        raise unreachable_error(scene, phi_target, tol, attempts, verdict)
    accepted = packed[attempts.index(verdict.accepted)]
    # an earlier attempt (or one of a stopped search): pack it again (deterministic)
    if accepted is not chosen:
        accepted = job.pack(accepted.friction)
        packed.append(accepted)
    for d in sorted(adir.glob("attempt-*")):
        shutil.move(str(d), str(tmp / d.name))
    shutil.rmtree(adir, ignore_errors=True)
    return bed_info(scene, key, target.backend, cache / key, packed, accepted)


def _pack_fast(job: PackJob, on_attempt) -> BedInfo:
    """The `fast` protocol (run/fast_packing.py): a bed at the predicted friction, another only
    on a miss; restart points every job.every steps, as the other protocols'."""
    scene = job.target.scene
    pack = job.pack

    packed, attempts, verdict = fast_packing.search(scene, pack, on_attempt)
    if verdict.accepted is None:
        raise unreachable_error(
            scene,
            scene.container.packing_fraction,
            scene.settle.target_tolerance,
            attempts,
            verdict,
        )
    accepted = packed[attempts.index(verdict.accepted)]
    if accepted is not packed[-1]:  # an earlier attempt: pack it again (deterministic)
        accepted = pack(accepted.friction)
        packed.append(accepted)
    key = job.target.bed_key
    return bed_info(scene, key, job.target.backend, job.cache / key, packed, accepted)


def link_bed(info: BedInfo, run_dir: Path) -> None:
    """Put the bed's data file, deck and log into a run folder: a copy of its own, checked against
    bed.json (bedcache.place; DamagedBed when the cache entry does not match)."""
    bedcache.place(info, run_dir)
