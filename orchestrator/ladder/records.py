"""The record of one ladder run, read from its folder: results (result.json), costs (the engine
logs), its bed and the load of the machine (bench.json); the cost of a packed bed."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from orchestrator.ladder.definition import Ladder, Rung
from orchestrator.readers.markers import loop_sections, neighbor_builds


def log_costs(path: Path) -> dict:
    """Loop seconds, CPU seconds (loop x CPU use), steps, particle-steps, neighbour builds of a
    log."""
    try:
        text = Path(path).read_text(errors="replace")
    except OSError:
        return {}
    secs = loop_sections(text)
    loop = sum(s["loop_s"] for s in secs)
    cpu = sum(
        s["loop_s"] * (s["cpu_pct"] if s["cpu_pct"] is not None else 100.0) / 100.0 for s in secs
    )
    steps = sum(s["steps"] for s in secs)
    psteps = float(sum(s["steps"] * s["atoms"] for s in secs))
    builds, dangerous = neighbor_builds(text)
    return {
        "loop_s": loop,
        "cpu_s": cpu,
        "steps": steps,
        "particle_steps": psteps,
        "cpu_use": cpu / loop if loop > 0 else None,
        "neighbor_builds": builds,
        "dangerous_builds": dangerous,
    }


def templates_digest(spec_json: Path) -> str:
    """Short hash of the templates a run used (their sha256 in spec.json)."""
    try:
        doc = json.loads(Path(spec_json).read_text())
    except (OSError, json.JSONDecodeError):
        return ""
    parts = sorted(f"{t['name']}:{t.get('sha256', '')}" for t in doc.get("templates", []))
    return hashlib.sha256("\n".join(parts).encode()).hexdigest()[:10]


def run_dir_of(out: Path, rung: Rung, seed: int) -> Path:
    """The folder of seed `seed` of rung `rung` under the ladder's output folder."""
    return Path(out) / "runs" / rung.id / f"s{seed}"


def _aliases_file(out: Path) -> Path:
    """The file mapping each paired bed key to the bed it aliases."""
    return Path(out) / "bed_aliases.json"


def _bed_cost_record(rung: Rung, seed: int, bdir: Path) -> dict:
    """The cost record of a packed bed: its key, wall and loop time, steps, packing."""
    info = json.loads((bdir / "bed.json").read_text())
    c = log_costs(bdir / "log.bed")
    return {
        "rung": rung.id,
        "seed": seed,
        "bed_key": info["key"],
        "bed_wall_s": info["wall_s"],
        "bed_loop_s": c.get("loop_s"),
        "bed_cpu_s": c.get("cpu_s"),
        "bed_steps": c.get("steps"),
        "bed_particle_steps": c.get("particle_steps"),
        "bed_cpu_use": c.get("cpu_use"),
        "packing_fraction": info["packing_fraction"],
        "bed_surface_m": info["surface_height_m"],
        "settle_steps": info["settle_steps"],
    }


# result.json fields a ladder record copies as they are (records.csv columns, in order)
_RESULT_KEYS = (
    "status",
    "stop_reason",
    "z_sink_m",
    "t_sink_s",
    "kappa_N_m",
    "kappa_energy_N_m",
    "Pi",
    "timestep_s",
    "g_eff_m_s2",
    "particles",
)
# bench.json fields a ladder record copies (jobs, defaulting to 1, follows them)
_BENCH_KEYS = ("load1_start", "load1_end", "elapsed_s", "batch_elapsed_s")


def record_of(ladder: Ladder, rung: Rung, seed: int, out: Path, res: dict) -> dict:
    """The record (row of records.csv) of one seed of one rung: results, costs, bed, load."""
    rdir = run_dir_of(out, rung, seed)
    bench = {}
    if (rdir / "bench.json").exists():
        bench = json.loads((rdir / "bench.json").read_text())
    rec = {
        "ladder": ladder.name,
        "rung": rung.id,
        "group": rung.group,
        "seed": seed,
        **{k: res.get(k) for k in _RESULT_KEYS},
        "np": rung.np,
        "threads": rung.threads,
        "concurrent": rung.concurrent,
        **_sink_costs(log_costs(rdir / "log.sink"), res),
        **_bed_fields(out, rdir, res),
        **{k: bench.get(k) for k in _BENCH_KEYS},
        "jobs": bench.get("jobs", 1),
        "error": res.get("error"),
    }
    if rung.bed == "own":  # the bed this run packed (or reused from an earlier run of the same key)
        bc = log_costs(rdir / "log.bed")
        rec.update(
            {
                "bed_loop_s": bc.get("loop_s"),
                "bed_cpu_s": bc.get("cpu_s"),
                "bed_steps": bc.get("steps"),
                "bed_particle_steps": bc.get("particle_steps"),
            }
        )
    return rec


def _sink_costs(sink: dict, res: dict) -> dict:
    """The sink's cost fields of a record: loop, CPU, steps (log.sink), wall times (result)."""
    return {
        "sink_loop_s": sink.get("loop_s"),
        "sink_cpu_s": sink.get("cpu_s"),
        "sink_cpu_use": sink.get("cpu_use"),
        "sink_steps": sink.get("steps"),
        "sink_particle_steps": sink.get("particle_steps"),
        "sink_wall_s": res.get("wall_s"),
        "total_wall_s": res.get("total_wall_s"),
        "neighbor_builds": sink.get("neighbor_builds"),
        "dangerous_builds": sink.get("dangerous_builds"),
    }


def _bed_fields(out: Path, rdir: Path, res: dict) -> dict:
    """The bed fields of a record: its key, the bed it aliases, its packing, the templates used."""
    aliases = json.loads(_aliases_file(out).read_text()) if _aliases_file(out).exists() else {}
    bed_key = res.get("bed_key")
    return {
        "bed_key": bed_key,
        "bed_origin": aliases.get(bed_key, bed_key),
        "packing_fraction": res.get("packing_fraction"),
        "bed_depth_m": res.get("bed_depth_m"),
        "templates": templates_digest(rdir / "spec.json"),
    }
