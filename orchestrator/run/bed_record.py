"""What a cached bed is: its record (bed.json as BedInfo), read back with defaults for an earlier
version's fields, and its geometry measured from the data file (surface height, core packing by
centres and by volume; an earlier version's entry gets its volume figure once, in a side file).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Optional

import numpy as np

from orchestrator import scene as S
from orchestrator.analysis.bed_core import CorePacking, core_packing
from orchestrator.decks.variables import BED_DATA_FILE
from orchestrator.readers.datafile import read_atoms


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
    # added with the target protocol; a bed.json of an earlier version loads with these defaults
    protocol: str = "poured"
    target_packing_fraction: Optional[float] = None
    settle_friction: Optional[float] = None
    youngs_modulus_bed_Pa: Optional[float] = None
    attempts: list = field(default_factory=list)
    particle_steps: Optional[float] = None
    # added with settle.packing_measure: packing_fraction is the measure of record of the scene that
    # packed the bed; a bed.json of an earlier version counted centres and has no volume figure
    packing_measure: str = "centres"
    packing_fraction_centres: Optional[float] = None
    packing_fraction_volume: Optional[float] = None
    # added with the checking cache (run/bedcache.py): bed.data as packed; an earlier version's
    # entry has none (its figures are measured once, into bed.check.json)
    data_sha256: Optional[str] = None
    data_size_bytes: Optional[int] = None
    data_atoms: Optional[int] = None
    repacked_because: Optional[str] = None
    # added with restart points (run/bed_restart.py): their interval while this bed packed (0 =
    # none), and the step of the restart point its packing continued from (None: from step 0)
    restart_every_steps: Optional[int] = None
    resumed_from_step: Optional[int] = None

    def packing_by(self, measure: str) -> Optional[float]:
        """The core packing fraction by `measure` ("centres" or "volume"; analysis/bed_core.py)."""
        if measure == "volume":
            return self.packing_fraction_volume
        return (
            self.packing_fraction_centres
            if self.packing_fraction_centres is not None
            else (self.packing_fraction if self.packing_measure == "centres" else None)
        )

    @property
    def data_file(self) -> Path:
        return Path(self.path) / BED_DATA_FILE


def bed_geometry(
    data_file: Path, container_radius_m: float, bead_radius_m: float
) -> tuple[float, CorePacking]:
    """(surface height, core packing) of a settled bed.

    Surface: the median over lateral cells (side 4r, inside lambda - 2r) of the highest bead top.
    Packing: of the core cylinder (radius lambda - 3r, 3r above the floor to 3r below the surface),
    by bead centres and by solid volume (analysis/bed_core.py); NaN for both when there is no core.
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
        return surface, CorePacking(float("nan"), float("nan"), max(core_r, 0.0), max(hi - lo, 0.0))
    return surface, core_packing(atoms.xyz_m[beads], r, core_r, lo, hi)


def _load(meta: Path, reused: bool) -> BedInfo:
    """The BedInfo of bed.json `meta` (fields it lacks at their defaults, unknown ones dropped)."""
    d = json.loads(meta.read_text())
    d["reused"] = reused
    d["path"] = str(meta.parent)
    known = {f.name for f in fields(BedInfo)}
    return BedInfo(**{k: v for k, v in d.items() if k in known})


VOLUME_FILE = "bed.volume.json"
"""Beside an earlier version's bed.json: its solid-volume packing, measured once on first reuse."""


def _with_volume(info: BedInfo, scene: S.Scene) -> BedInfo:
    """A bed of an earlier version, whose bed.json counted centres only: its volume figure is
    measured from the data file on first reuse and kept in bed.volume.json beside it (bed.json is
    left as it was, so its readers never see it change; the side file is written whole, atomically,
    and a cache that cannot be written only means measuring again next time)."""
    if info.packing_fraction_volume is not None or not info.data_file.exists():
        return info
    if info.packing_fraction_centres is None:
        info.packing_fraction_centres = info.packing_fraction
    side = Path(info.path) / VOLUME_FILE
    try:
        saved = json.loads(side.read_text())
        info.packing_fraction_volume = float(saved["packing_fraction_volume"])
        return info
    except (OSError, ValueError, KeyError, TypeError):
        pass
    _, core = bed_geometry(info.data_file, scene.container.radius_m, scene.bead.radius_m)
    info.packing_fraction_volume = float(core.volume)
    part = side.with_name(f".{VOLUME_FILE}.{os.getpid()}")
    try:
        part.write_text(
            json.dumps(
                {
                    "packing_fraction_volume": info.packing_fraction_volume,
                    "measured_from": BED_DATA_FILE,
                },
                indent=2,
            )
        )
        os.replace(part, side)
    except OSError:
        part.unlink(missing_ok=True)
    return info
