"""The bed of a run, and a run on a bed packed elsewhere (scene.bed_from; scene/bed_origin.py).

`bed_of_run` finds the bed: the target's own (beds.ensure_bed), the one the scene packs on the
backend `bed_from` names (packed there when not cached), a bed of the cache by key, or the bed of a
bed folder or run folder; a bed that is not this scene's (bead count, bead size, inside the
container) is refused. `link_run_bed` puts it into the run folder: linked when the run's engine
packed it, else rewritten in the run's engine's data format (`write_bed_data`), positions exact.
"""

from __future__ import annotations

import json
import math
import os
import shutil
from dataclasses import fields
from pathlib import Path
from typing import Callable, Optional

import numpy as np

from orchestrator import scene as S
from orchestrator.core.errors import SpecError
from orchestrator.core.io import write_atomic
from orchestrator.decks.variables import BED_DATA_FILE
from orchestrator.engines import registry
from orchestrator.readers.datafile import Atoms, read_atoms
from orchestrator.scene.bed_origin import BED_FROM_RULE, folder_bed
from orchestrator.run.beds import BedInfo, bed_geometry, default_cache_dir, ensure_bed, link_bed
from orchestrator.run.result import result_doc

ATOM_TYPES = 2  # beads and the intruder: both engines' decks create a box of two atom types
DIAMETER_RTOL = 1e-9


def bed_of_run(
    target: S.Target,
    *,
    cache_dir: Path | str | None = None,
    np_ranks: int = 1,
    threads: int = 1,
    on_log: Optional[Callable[[str], None]] = None,
    on_attempt: Optional[Callable[[int, float], None]] = None,
) -> BedInfo:
    """The settled bed the run of `target` sinks into (module docstring); SpecError when the bed it
    names is not there or is not this scene's."""
    origin = target.bed_origin
    if origin is None or origin.packs:
        packer = target.bed_packer
        info = ensure_bed(
            packer,
            cache_dir=cache_dir,
            np_ranks=np_ranks,
            threads=threads,
            on_log=on_log,
            on_attempt=on_attempt,
        )
        if origin is None:
            return info
    else:
        info = given_bed(target, cache_dir)
    check_bed_fits(target, info)
    return info


def given_bed(target: S.Target, cache_dir: Path | str | None = None) -> BedInfo:
    """The bed a bed key (from the cache) or a folder names; SpecError when it is not there."""
    origin = target.bed_origin
    if origin.folder is None:
        cache = Path(cache_dir) if cache_dir else default_cache_dir()
        meta = cache / origin.bed_key / "bed.json"
        if not meta.is_file():
            raise SpecError(
                f"bed_from = {origin.asked!r}: no bed of that key in the bed cache {cache}; valid: "
                f"{BED_FROM_RULE}",
                path="bed_from",
                value=origin.asked,
                valid="a bed key of the bed cache",
            )
        return _load(meta.parent)
    if (origin.folder / "bed.json").is_file():
        return _load(origin.folder)
    return _run_folder_bed(origin.folder, target)


def check_given_bed(scene: S.Scene, backend: str, templates_dir=None, cache_dir=None) -> None:
    """Before a run starts: the bed `bed_from` names by key or folder is there and is this scene's
    (SpecError otherwise, so that nothing is written); a bed named by backend is packed if
    needed."""
    target = S.Target.of(scene, backend, templates_dir)
    if target.bed_origin is not None and not target.bed_origin.packs:
        check_bed_fits(target, given_bed(target, cache_dir))


def _load(folder: Path) -> BedInfo:
    """A bed folder's BedInfo (as beds.ensure_bed reads a cached one)."""
    d = json.loads((folder / "bed.json").read_text())
    d.update(reused=True, path=str(folder))
    known = {f.name for f in fields(BedInfo)}
    return BedInfo(**{k: v for k, v in d.items() if k in known})


def _run_folder_bed(folder: Path, target: S.Target) -> BedInfo:
    """The bed of a run folder: its key and engine (scene.bed_origin.folder_bed), what its
    result.json says of the bed, and its geometry measured from its bed.data."""
    key, backend = folder_bed(folder)
    res = result_doc(folder) or {}  # result.json's flat view (grouped, or flat as earlier)
    surface, core = bed_geometry(
        folder / BED_DATA_FILE, target.scene.container.radius_m, target.scene.bead.radius_m
    )
    measure = target.scene.settle.packing_measure
    return BedInfo(
        key=key,
        backend=backend,
        path=str(folder),
        bead_count=len(read_atoms(folder / BED_DATA_FILE).id),
        settle_steps=0,
        ke_per_bead_J=math.nan,
        wall_s=res.get("bed_wall_s") or 0.0,
        engine_version=res.get("engine_version") or "",
        particle_steps_per_s=0.0,
        surface_height_m=surface,
        packing_fraction=core.volume if measure == "volume" else core.centres,
        settle_gravity_m_s2=S.settle_gravity_m_s2(target.scene),
        reused=True,
        settle_friction=res.get("settle_friction"),
        packing_measure=measure,
        packing_fraction_centres=core.centres,
        packing_fraction_volume=core.volume,
    )


def check_bed_fits(target: S.Target, info: BedInfo) -> Atoms:
    """The bed's atoms when it is a bed of this scene: as many beads as the scene makes, all of the
    scene's diameter, every centre inside the container and above the floor; else SpecError."""
    s = target.scene
    atoms = read_atoms(info.data_file)
    n = target.derived.bead_count
    r = s.bead.radius_m
    rho = np.hypot(atoms.xyz_m[:, 0], atoms.xyz_m[:, 1])
    problems = [
        f"{len(atoms.id)} beads, the scene makes {n}" if len(atoms.id) != n else "",
        "a bead diameter other than 2 bead.radius_m"
        if not np.allclose(atoms.diameter_m, 2 * r, rtol=DIAMETER_RTOL, atol=0)
        else "",
        "beads outside the container" if len(rho) and rho.max() >= s.container.radius_m else "",
        "beads below the floor" if len(rho) and atoms.xyz_m[:, 2].min() <= 0 else "",
    ]
    problems = [p for p in problems if p]
    if problems:
        raise SpecError(
            f"bed_from = {target.bed_origin.asked!r}: bed {info.key} is not a bed of scene "
            f"{s.name} "
            f"({'; '.join(problems)}); valid: a bed packed from this scene (same beads and "
            f"container)",
            path="bed_from",
            value=target.bed_origin.asked,
            valid="a bed of this scene",
        )
    return atoms


def link_run_bed(target: S.Target, info: BedInfo, run_dir: Path) -> None:
    """Put the run's bed into its folder: linked when the run's engine packed it, else rewritten in
    the run's engine's format (write_bed_data); bed.in and log.bed as the bed's own engine ran
    them."""
    if target.bed_origin is None or info.backend == target.backend:
        if all((Path(info.path) / f).exists() for f in (BED_DATA_FILE, "bed.in", "log.bed")):
            link_bed(info, run_dir)
            return
    for name in ("bed.in", "log.bed"):
        src, dst = Path(info.path) / name, run_dir / name
        if src.exists():
            dst.unlink(missing_ok=True)
            shutil.copy2(src, dst)
    write_bed_data(
        target,
        read_atoms(info.data_file),
        run_dir / BED_DATA_FILE,
        f"bed {info.key} packed by {info.backend}",
    )


def _box(target: S.Target) -> tuple[tuple[float, float], ...]:
    """The box the run's own bed deck creates (its engine's box top: LIGGGHTS's is taller, room
    for its insertion column)."""
    d = target.derived
    top = registry.backend(target.backend).box_top_m(d)
    return (
        (-d.box_half_width_m, d.box_half_width_m),
        (-d.box_half_width_m, d.box_half_width_m),
        (d.box_bottom_m, top),
    )


def write_bed_data(target: S.Target, atoms: Atoms, path: Path, note: str) -> None:
    """A data file read_data reads on the run's engine: LAMMPS atom_style sphere and LIGGGHTS
    atom_style granular both take `id type diameter density x y z` (density, not mass); the box is
    the run's own bed deck's; no Velocities (the sink deck zeroes them). Numbers in shortest
    round-trip form: the engine reads back the positions exactly."""
    box = _box(target)
    lo = atoms.xyz_m.min(axis=0)
    hi = atoms.xyz_m.max(axis=0)
    if any(lo[i] <= box[i][0] or hi[i] >= box[i][1] for i in range(3)):
        raise SpecError(
            f"bed_from: {note} does not fit the {target.backend} box of scene {target.scene.name}",
            path="bed_from",
            value=target.bed_origin.asked if target.bed_origin else None,
            valid="a bed of this scene",
        )
    style = registry.backend(target.backend).capabilities.data_atoms_comment
    lines = [
        f"LAMMPS data file written by sinkdem for {target.backend}: {note}",
        "",
        f"{len(atoms.id)} atoms",
        f"{ATOM_TYPES} atom types",
        "",
    ]
    lines += [f"{_num(a)} {_num(b)} {ax}lo {ax}hi" for (a, b), ax in zip(box, "xyz")]
    lines += ["", f"Atoms{style}", ""]
    for i in np.argsort(atoms.id, kind="stable"):
        x, y, z = atoms.xyz_m[i]
        lines.append(
            f"{int(atoms.id[i])} {int(atoms.type[i])} {_num(atoms.diameter_m[i])} "
            f"{_num(atoms.density_kg_m3[i])} {_num(x)} {_num(y)} {_num(z)}"
        )
    write_atomic(path, "\n".join(lines) + "\n")
    os.chmod(path, 0o644)


def _num(v) -> str:
    """The shortest text that reads back as the same double."""
    return repr(float(v))
