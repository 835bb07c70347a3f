"""Beds: packed once per key, cached on disk, shared by every run that needs the same bed.

A bed is keyed by what shapes it (``spec.bed_key``): beads, material, container,
settling, numerics, seed and backend, not g_eff (unless the bed is settled at
g_eff or its stiffness follows g_eff). The cache folder holds one folder per
key with the deck as run, the engine log, the data file and ``bed.json``; it
is built in a temporary folder under a file lock and renamed into place, so
concurrent runs never pack the same bed twice and never see half a bed.
"""
from __future__ import annotations

import functools
import json
import math
import os
import re
import shutil
import threading
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable, Optional

import numpy as np
from filelock import FileLock

from . import spec as S
from .datafile import read_atoms
from .engines import get_engine
from .errors import EngineError
from .render import render_scene
from .variables import BED_DATA_FILE, lattice_fill

SETTLE_RE = re.compile(r"^SINKDEM_SETTLE steps (\d+) ke_per_bead (\S+) settled (\S+)", re.M)
LOOP_RE = re.compile(r"^Loop time of (\S+) on (\d+) procs for (\d+) steps with (\d+) atoms"
                     r"[^\n]*\n\s*\n?(?:(\S+)% CPU use)?", re.M)
"""A `Loop time` line (LIGGGHTS adds ", finish time ...") and LAMMPS's `% CPU use` line after it."""


def default_cache_dir() -> Path:
    env = os.environ.get("SINKDEM_CACHE")
    base = Path(env) if env else Path.home() / ".cache" / "sinkdem"
    return base / "beds"


@dataclass
class BedInfo:
    key: str
    backend: str
    path: str
    bead_count: int
    settle_steps: int
    ke_per_bead_J: float
    wall_s: float
    engine_version: str
    particle_steps_per_s: float
    surface_height_m: float
    packing_fraction: float
    settle_gravity_m_s2: float
    reused: bool = False

    @property
    def data_file(self) -> Path:
        return Path(self.path) / BED_DATA_FILE


def loop_stats(log_text: str) -> tuple[int, float, float]:
    """(steps, loop seconds, particle-steps) summed over every run section of a log."""
    steps = 0
    loop = 0.0
    psteps = 0.0
    for m in LOOP_RE.finditer(log_text):
        t, _, n, atoms = float(m.group(1)), int(m.group(2)), int(m.group(3)), int(m.group(4))
        steps += n
        loop += t
        psteps += n * atoms
    return steps, loop, psteps


def bed_geometry(data_file: Path, container_radius_m: float, bead_radius_m: float) -> tuple[float, float]:
    """(surface height, bulk packing fraction) of a settled bed.

    Surface: the median over lateral cells (side 4r, inside lambda - 2r) of the highest bead top.
    Packing: bead centres in the core cylinder (radius lambda - 3r, 3r above the floor to 3r below
    the surface) times the bead volume, over the core volume.
    """
    atoms = read_atoms(data_file)
    beads = atoms.type == 1
    x, y, z = atoms.xyz_m[beads].T
    r = bead_radius_m
    rho = np.hypot(x, y)
    cell = 4.0 * r
    inside = rho < container_radius_m - 2 * r
    ix = np.floor(x[inside] / cell).astype(int)
    iy = np.floor(y[inside] / cell).astype(int)
    tops: dict[tuple[int, int], float] = {}
    for a, b, h in zip(ix, iy, z[inside] + r):
        if h > tops.get((a, b), -np.inf):
            tops[(a, b)] = h
    surface = float(np.median(list(tops.values()))) if tops else float(z.max() + r)
    core_r = container_radius_m - 3 * r
    lo, hi = 3 * r, surface - 3 * r
    if core_r <= 0 or hi <= lo:
        return surface, float("nan")
    n_core = np.count_nonzero((rho < core_r) & (z > lo) & (z < hi))
    phi = n_core * (4.0 / 3.0 * math.pi * r ** 3) / (math.pi * core_r ** 2 * (hi - lo))
    return surface, float(phi)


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


@_removes_scratch
def ensure_bed(scene: S.Scene, *, backend: str = "lammps", cache_dir: Path | str | None = None,
               np_ranks: int = 1, threads: int = 1, templates_dir=None,
               on_log: Optional[Callable[[str], None]] = None) -> BedInfo:
    """The settled bed of `scene`: from the cache, or packed now (once, under a lock)."""
    cache = Path(cache_dir) if cache_dir else default_cache_dir()
    cache.mkdir(parents=True, exist_ok=True)
    key = S.bed_key(scene, backend, templates_dir)
    final = cache / key
    meta = final / "bed.json"
    if meta.exists():
        return _load(meta, reused=True)
    with FileLock(str(cache / f"{key}.lock")):
        if meta.exists():
            return _load(meta, reused=True)
        tmp = cache / f".{key}.tmp-{os.getpid()}"
        _scratch(tmp)
        deck = render_scene(scene, "bed", backend, templates_dir)  # (templates_dir None: the scene's own)
        (tmp / "bed.in").write_text(deck.text)
        engine = get_engine(backend)
        res = engine.run(tmp / "bed.in", tmp, "log.bed", np=np_ranks, threads=threads, on_log=on_log)
        log_text = res.log_path.read_text(errors="replace") if res.log_path.exists() else ""
        if not res.ok:
            keep = cache / f".{key}.failed"
            shutil.rmtree(keep, ignore_errors=True)
            tmp.rename(keep)
            raise EngineError(f"bed packing failed: {res.error_line} (deck and log in {keep})",
                              error_line=res.error_line, log_path=str(keep / "log.bed"))
        m = SETTLE_RE.search(log_text)
        if m is None or not (tmp / BED_DATA_FILE).exists():
            raise EngineError(f"bed deck ended without its SINKDEM_SETTLE line or {BED_DATA_FILE} "
                              f"(log in {tmp / 'log.bed'})", log_path=str(tmp / "log.bed"))
        settle_steps, ke, settled = int(m.group(1)), float(m.group(2)), m.group(3).startswith("1")
        if not settled:
            keep = cache / f".{key}.failed"
            shutil.rmtree(keep, ignore_errors=True)
            tmp.rename(keep)
            threshold = scene.settle.ke_per_bead_threshold
            raise EngineError(
                f"bed did not settle: mean KE per bead {ke:.3g} J after {settle_steps} steps is above "
                f"{threshold:g} m_b g r; raise settle.max_time_s or settle.ke_per_bead_threshold "
                f"(log in {keep / 'log.bed'})", error_line="bed did not settle",
                log_path=str(keep / "log.bed"))
        steps, loop, psteps = loop_stats(log_text)
        surface, phi = bed_geometry(tmp / BED_DATA_FILE, scene.container.radius_m, scene.bead.radius_m)
        info = BedInfo(key=key, backend=backend, path=str(final), bead_count=lattice_fill(scene).count,
                       settle_steps=settle_steps, ke_per_bead_J=ke, wall_s=res.wall_s,
                       engine_version=res.version, particle_steps_per_s=psteps / loop if loop else 0.0,
                       surface_height_m=surface, packing_fraction=phi,
                       settle_gravity_m_s2=S.settle_gravity_m_s2(scene))
        (tmp / "bed.json").write_text(json.dumps(asdict(info), indent=2))
        tmp.rename(final)
        return info


def _load(meta: Path, reused: bool) -> BedInfo:
    d = json.loads(meta.read_text())
    d["reused"] = reused
    d["path"] = str(meta.parent)
    return BedInfo(**d)


def link_bed(info: BedInfo, run_dir: Path) -> None:
    """Put the bed's data file, deck and log into a run folder (hard link, else copy)."""
    for name in (BED_DATA_FILE, "bed.in", "log.bed"):
        src = Path(info.path) / name
        dst = run_dir / name
        if dst.exists():
            dst.unlink()
        try:
            os.link(src, dst)
        except OSError:
            shutil.copy2(src, dst)


