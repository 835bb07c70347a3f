"""What a run knows about the bed at release: the local surface under the intruder (every run) and
the stress profile (output.stress_profile): the result keys, stress_profile.csv and its figure.

The surface (analysis/surface.py) is taken from the bed as released when the deck wrote it (the
stress snapshot, dump.release.gz, or the surface release's own SINKDEM_SURFACE line), else from
bed.data, the bed as packed, before its re-equilibration at g_eff (source "bed.data").
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Optional

import numpy as np

from orchestrator import scene as S
from orchestrator.decks.release_context import STRESS_DUMP_FILE
from orchestrator.decks.variables import BED_DATA_FILE
from orchestrator.engines import registry
from orchestrator.readers.markers import surface_line

PROFILE_CSV = "stress_profile.csv"
PROFILE_PNG = "stress_profile.png"
_STRESS = ("xx", "yy", "zz", "xy", "xz", "yz")
_WALL = ("flag", "fx", "fy", "fz", "cx", "cy", "cz")
DUMP_COLUMNS = {
    **{f"c_release_stress[{i + 1}]": f"s_{ab}" for i, ab in enumerate(_STRESS)},
    **{f"f_walls[{i + 1}]": f"wall_{q}" for i, q in enumerate(_WALL)},
}
"""dump.release.gz's columns (release_stress.j2) -> the names of analysis/bed_stress.py."""


def read_release_beads(run_dir: Path):
    """The beads of RUN_DIR/dump.release.gz with bed_stress's column names, or None without it."""
    f = Path(run_dir) / STRESS_DUMP_FILE
    if not f.is_file():
        return None
    from orchestrator.readers.dump import read_dump

    df = read_dump(f).rename(columns=DUMP_COLUMNS)
    return df[df["type"] == 1].reset_index(drop=True)


def _bed_data_xyz(run_dir: Path) -> Optional[np.ndarray]:
    f = Path(run_dir) / BED_DATA_FILE
    if not f.exists():
        return None
    from orchestrator.readers.datafile import read_atoms

    atoms = read_atoms(f)
    return atoms.xyz_m[atoms.type == 1]


def surface_facts(scene: S.Scene, run_dir: Path, zc0_m: float, log_text: str, beads=None) -> dict:
    """result.json's surface keys: surface_height_m (the mean of the beads' top envelope over the
    disk of radius R about the axis, analysis/surface.py), surface_points, surface_source,
    release_offset_m (the intruder's lowest point above it at release) and, for a surface release,
    release_beads_removed. {} when neither the deck nor bed.data gives the bed."""
    from orchestrator.analysis.surface import envelope_mean_m

    r, R = scene.bead.radius_m, scene.intruder.radius_m
    surf = surface_line(log_text)
    xyz = beads[["x", "y", "z"]].to_numpy(float) if beads is not None else _bed_data_xyz(run_dir)
    if xyz is None and surf is None:
        return {}
    h, n = envelope_mean_m(xyz, r, R) if xyz is not None else (math.nan, 0)
    out = {
        "surface_height_m": h,
        "surface_points": n,
        "surface_source": "release" if beads is not None else "bed.data",
    }
    if surf is not None:  # the deck's own value at release is the one of record
        out.update(
            {
                "surface_height_m": surf.surface_m,
                "surface_points": surf.points,
                "surface_source": "release",
                "release_beads_removed": surf.beads_removed,
            }
        )
    out["release_offset_m"] = zc0_m - R - out["surface_height_m"]
    return {k: v for k, v in out.items() if not (isinstance(v, float) and not math.isfinite(v))}


def _profile(target: S.Target, beads):
    from orchestrator.analysis.bed_stress import bed_stress_profile

    s = target.scene
    prof = bed_stress_profile(
        beads,
        bead_radius_m=s.bead.radius_m,
        container_radius_m=s.container.radius_m,
        g_m_s2=s.g_eff_m_s2,
        wall_friction=target.derived.sink.wall_friction,
    )
    prof.summary.update(_packing_at_release(beads, s.bead.radius_m, s.container.radius_m))
    return prof


def stress_facts(target: S.Target, run_dir: Path, beads) -> dict:
    """result.json's stress_profile (analysis/bed_stress.py summary) from the snapshot before
    release; writes stress_profile.csv and stress_profile.png beside it. {} without a snapshot."""
    if beads is None:
        return {}
    from orchestrator.core.io import write_atomic

    s = target.scene
    prof = _profile(target, beads)
    write_atomic(Path(run_dir) / PROFILE_CSV, prof.table.to_csv(index=False, float_format="%.8g"))
    try:
        from orchestrator.run.stress_figure import plot_stress_profiles

        plot_stress_profiles(
            [(s.label or s.name, prof.table, prof.summary)], Path(run_dir) / PROFILE_PNG
        )
    except ImportError:  # matplotlib missing: the numbers are in the table and result.json
        pass
    return {"stress_profile": prof.summary}


def _packing_at_release(beads, bead_radius_m: float, container_radius_m: float) -> dict:
    """The core packing of the bed as released, by run/beds.py's rule (its surface, its core), to
    set against the bed as packed (packing_fraction_centres / _volume of result.json)."""
    from orchestrator.analysis.bed_core import core_packing
    from orchestrator.analysis.surface import median_cell_top_m

    r, rc = bead_radius_m, container_radius_m
    xyz = beads[["x", "y", "z"]].to_numpy(float)
    top = median_cell_top_m(xyz, r, rc - 2 * r)
    if not (math.isfinite(top) and top - 3 * r > 3 * r):
        return {}
    cp = core_packing(xyz, r, rc - 3 * r, 3 * r, top - 3 * r)
    return {
        "bed_surface_median_m": top,
        "packing_centres": float(cp.centres),
        "packing_volume": float(cp.volume),
    }


def release_facts(target: S.Target, run_dir: Path, zc0_m: float, log_text: str) -> dict:
    """The surface keys and, with output.stress_profile, the stress profile of one run."""
    try:
        beads = read_release_beads(run_dir)
    except (OSError, ValueError, KeyError) as exc:  # the run stands; the problem is named
        return {"stress_profile_error": f"{STRESS_DUMP_FILE}: {exc}"}
    out = surface_facts(target.scene, run_dir, zc0_m, log_text, beads)
    try:
        out.update(stress_facts(target, run_dir, beads))
    except (OSError, ValueError, KeyError, ZeroDivisionError) as exc:
        out["stress_profile_error"] = str(exc)
    return out


def depths_from_surface(result: dict) -> dict:
    """z_sink_surface_m = z_sink - release_offset (and z_max_surface_m): below the surface."""
    off = result.get("release_offset_m")
    if off is None:
        return {}
    out = {}
    for key, new in (("z_sink_m", "z_sink_surface_m"), ("z_max_m", "z_max_surface_m")):
        if result.get(key) is not None:
            out[new] = result[key] - off
    return out


def run_stress_profile(run_dir: Path):
    """(label, profile table, summary) of a run folder's dump.release.gz, analysed again with this
    version (`sinkdem stress`). SpecError when the folder has no spec.json or no snapshot."""
    import json
    from orchestrator.core.errors import SpecError

    run_dir = Path(run_dir)
    try:
        spec = json.loads((run_dir / "spec.json").read_text())
        scene = spec["scene"]
        backend = spec.get("provenance", {}).get("backend", registry.DEFAULT_ENGINE)
    except (OSError, ValueError, KeyError):
        raise SpecError(
            f"{run_dir}: no readable spec.json; valid: a run folder", path=str(run_dir)
        ) from None
    beads = read_release_beads(run_dir)
    if beads is None:
        raise SpecError(
            f"{run_dir}: no {STRESS_DUMP_FILE}; valid: a run made with "
            "output.stress_profile = true",
            path=str(run_dir),
        )
    scene.pop("templates", None)
    try:
        sc = S.Scene.model_validate(scene)
    except ValueError as exc:
        raise SpecError(
            f"{run_dir}/spec.json: its scene does not validate here: {exc}", path=str(run_dir)
        ) from None
    known = backend if backend in registry.names() else registry.DEFAULT_ENGINE
    prof = _profile(S.Target(sc, known), beads)
    label = sc.label or (sc.name + (" (walls loaded)" if sc.settle.wall_loading != "none" else ""))
    return label, prof.table, prof.summary
