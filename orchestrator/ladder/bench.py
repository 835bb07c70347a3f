"""`sinkdem bench`: the fidelity ladder, speed against error of every setting that costs time.

A ladder is a reference setting and a list of rungs; each rung changes one knob (timestep as a
fraction of the Rayleigh time, Young's modulus, bead size, container, neighbour lists, outputs,
stop rule, pair style, ranks/threads/concurrent runs, stiffness policy at low g) and runs a few
seeds. For each rung it reports the cost (engine loop time of the sink and of packing the bed,
particle-steps, particle-steps/s) and the error of the seed means of z_sink, t_sink and kappa
against its reference rung, with standard errors from the seeds:

    paired rungs (bed = another rung): seed k sinks on the very bed that rung's seed k sank on
        (the bed cache entry is aliased), so the bed, the dominant noise, cancels; the error is
        mean(x_k - r_k) +- sd(x_k - r_k)/sqrt(n); the rung's own bed is still packed once
        (seed 1) to measure what packing it at this setting costs.
    own-bed rungs: every seed packs its own bed at the rung's setting (the full pipeline); the
        error is mean(x) - mean(r) +- sqrt(se_x^2 + se_r^2) (unpaired).

An error is marked significant when it exceeds two of its standard errors. Costs of two rungs
are compared as ratios of runs made in the same benchmark, one engine process at a time (jobs=1)
except where concurrency is what is measured. Outputs (OUT = -o): runs/<rung>/s<seed>/ (the
runner's run folders), beds/ and beds-paired/ (bed caches), records.csv (one row per run),
beds.csv, ladder.csv (one row per rung), ladder.md and pareto.png. Re-running skips finished runs.
"""
from __future__ import annotations

import concurrent.futures as cf
import datetime as dt
import hashlib
import json
import math
import os
import platform
import re
import shutil
import sys
import time
import uuid
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Iterable, Optional

from orchestrator import scene as S
from orchestrator.run.beds import LOOP_RE  # one regex for every `Loop time` line, both engines

NLOCAL_RE = re.compile(r"^Nlocal:\s+(\S+) ave\s+(\S+) max\s+(\S+) min", re.M)   # atoms per MPI rank
DANGEROUS_RE = re.compile(r"^Dangerous builds = (\d+)", re.M)
BUILDS_RE = re.compile(r"^Neighbor list builds = (\d+)", re.M)
METRICS = ("z_sink_m", "t_sink_s", "kappa_N_m")
SIGNIFICANCE = 2.0   # an error is significant when |error| > SIGNIFICANCE standard errors


# ---------------------------------------------------------------- the ladder


@dataclass(frozen=True)
class Rung:
    """One setting of the ladder."""
    id: str                          # file-name safe
    group: str                       # which knob
    label: str                       # what it changes, for the table
    sets: tuple = ()                 # ((dotted field, value), ...) on top of the ladder's scene
    g_eff: Optional[str] = None      # None: the scene's g_eff
    bed: str = "own"                 # "own": beds packed at this setting; else the rung whose beds it sinks on
    ref: str = "ref"                 # the rung its errors are measured against
    seeds: tuple = (1, 2, 3)
    np: int = 1
    threads: int = 1
    concurrent: int = 1              # runs started at once (the concurrency rung)
    note: str = ""

    def scene(self, base: str | dict, seed: int) -> S.Scene:
        """The rung's scene: `base` (preset name or raw scene dict) with the rung's sets, g_eff, seed."""
        sets = [f"{k}={_toml(v)}" for k, v in self.sets]
        return S.load_scene(base, sets=sets, g_eff=self.g_eff, seed=seed)


@dataclass(frozen=True)
class Ladder:
    name: str
    scene: str
    rungs: tuple
    description: str = ""
    base: Optional[dict] = None      # frozen raw scene the rungs start from (None: the preset `scene`)

    @property
    def source(self) -> str | dict:
        return self.base if self.base is not None else self.scene

    def rung(self, rid: str) -> Rung:
        for r in self.rungs:
            if r.id == rid:
                return r
        raise KeyError(rid)


def _toml(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v)
    return repr(v)


PAPER = (("numerics.timestep_s", 1.0e-6),)           # the paper's dt at the paper's E = 1e7 Pa

# The standard scene as the full ladder measured it, frozen here so that the ladder's runs stay valid
# when the preset moves (the preset now carries the ladder's recommendation, E = 1e6 Pa and a Pi floor).
STANDARD_AS_MEASURED = {
    "name": "standard", "description": "standard scene as the ladder measured it (E = 1e7 Pa, fixed E)",
    "bead": {"radius_m": 0.0025, "density_kg_m3": 14.0},
    "intruder": {"radius_m": 0.015, "density_kg_m3": 140.0},
    "container": {"radius_m": 0.05, "bed_depth_m": 0.08, "packing_fraction": 0.6},
    "settle": {"ke_per_bead_threshold": 1e-4},
    "material": {"youngs_modulus_Pa": 1.0e7},
    "numerics": {"timestep_rayleigh_fraction": 0.3, "stiffness_policy": "fixed_E"},
}


def _knob_rungs(base: tuple, base_id: str, bed: str, ref: str, seeds=(1, 2, 3)) -> list[Rung]:
    """Rungs that change one cheap knob on top of `base` (a candidate setting)."""
    b = tuple(base)
    return [
        Rung("skin-0.1", "neighbour", "skin 0.1 r", b + (("numerics.neighbor_skin_over_radius", 0.1),), bed=bed, ref=ref, seeds=seeds),
        Rung("skin-0.5", "neighbour", "skin 0.5 r", b + (("numerics.neighbor_skin_over_radius", 0.5),), bed=bed, ref=ref, seeds=seeds),
        Rung("skin-1.0", "neighbour", "skin 1.0 r", b + (("numerics.neighbor_skin_over_radius", 1.0),), bed=bed, ref=ref, seeds=seeds),
        Rung("neigh-every5", "neighbour", "rebuild check every 5 steps", b + (("numerics.neighbor_every_steps", 5),), bed=bed, ref=ref, seeds=seeds),
        Rung("neigh-delay10", "neighbour", "rebuild delay 10 steps", b + (("numerics.neighbor_delay_steps", 10),), bed=bed, ref=ref, seeds=seeds),
        Rung("traj-1e-3", "output", "intruder output every 1e-3 s (10x sparser)", b + (("output.trajectory_interval_s", 1e-3),), bed=bed, ref=ref, seeds=seeds),
        Rung("traj-1e-5", "output", "intruder output every 1e-5 s (10x denser)", b + (("output.trajectory_interval_s", 1e-5),), bed=bed, ref=ref, seeds=seeds),
        Rung("dump-1e-3", "output", "full-bed dump every 1e-3 s (opt-in)", b + (("output.bed_dump_interval_s", 1e-3),), bed=bed, ref=ref, seeds=seeds),
        Rung("fixed-run", "stop", "fixed run to stop.max_time_s (no early stop)", b + (("stop.fixed_run", True),), bed=bed, ref=ref, seeds=seeds),
        Rung("rolling-0.1", "physics", "rolling resistance 0.1 (opt-in physics)", b + (("material.rolling_friction", 0.1),), bed=bed, ref=ref, seeds=seeds),
        Rung("pair-legacy", "pair", "pair gran/hertz/history (damping ~ delta^1/2)", b + (("numerics.pair_variant", "gran_hertz_history"),), bed=bed, ref=ref, seeds=seeds),
        Rung("np2", "parallel", "2 MPI ranks", b, bed=bed, ref=ref, seeds=seeds, np=2),
        Rung("omp2", "parallel", "2 OpenMP threads (-sf omp; pair granular has no omp style)", b, bed=bed, ref=ref, seeds=seeds, threads=2),
        Rung("pair-legacy-omp2", "parallel", "gran/hertz/history/omp, 2 threads", b + (("numerics.pair_variant", "gran_hertz_history"),), bed=bed, ref=ref, seeds=seeds, threads=2),
        Rung("concurrent2", "parallel", "2 runs at once, 1 rank each", b, bed=bed, ref=ref, seeds=(1, 2), concurrent=2),
    ]


def full_ladder() -> Ladder:
    """The ladder on the `standard` scene (~5800 beads); reference: the paper's dt = 1e-6 s, E = 1e7 Pa."""
    F = "numerics.timestep_rayleigh_fraction"
    E = "material.youngs_modulus_Pa"
    base = ((E, 1.0e6), (F, 0.3))                       # the candidate the knob rungs vary (see docs)
    rungs = [
        Rung("ref", "reference", "paper: dt = 1e-6 s (0.062 T_R), E = 1e7 Pa", PAPER, bed="own", ref="ref"),
        Rung("dt-0.2", "timestep", "dt = 0.2 T_R, E = 1e7", ((F, 0.2),), bed="ref"),
        Rung("dt-0.3", "timestep", "dt = 0.3 T_R, E = 1e7 (the standard preset before this ladder)", ((F, 0.3),), bed="ref"),
        Rung("dt-0.35", "timestep", "dt = 0.35 T_R (stability limit), E = 1e7", ((F, 0.35),), bed="ref"),
        Rung("E3e6-0.3", "stiffness", "E = 3e6 (Pi = 8.7e6), dt = 0.3 T_R", ((E, 3.0e6), (F, 0.3)), bed="ref"),
        Rung("E1e6-0.2", "stiffness", "E = 1e6 (Pi = 2.9e6), dt = 0.2 T_R", ((E, 1.0e6), (F, 0.2)), bed="ref"),
        Rung("E1e6-0.3", "stiffness", "E = 1e6 (Pi = 2.9e6), dt = 0.3 T_R", base, bed="ref"),
        Rung("E1e5-0.3", "stiffness", "E = 1e5 (Pi = 2.9e5), dt = 0.3 T_R", ((E, 1.0e5), (F, 0.3)), bed="ref"),
        Rung("dt-0.3-own", "pipeline", "dt = 0.3 T_R, E = 1e7, beds packed at it", ((F, 0.3),), bed="own"),
        Rung("E1e6-0.3-own", "pipeline", "E = 1e6, dt = 0.3 T_R, beds packed at it", base, bed="own"),
        Rung("r-3mm", "geometry", "beads r = 3 mm (R/r = 5 instead of 6)", base + (("bead.radius_m", 0.003),), bed="own", ref="E1e6-0.3-own"),
        Rung("lambda-40mm", "geometry", "container radius 40 mm (16 r instead of 20 r)", base + (("container.radius_m", 0.04),), bed="own", ref="E1e6-0.3-own"),
        Rung("depth-60mm", "geometry", "bed depth 60 mm instead of 80", base + (("container.bed_depth_m", 0.06),), bed="own", ref="E1e6-0.3-own"),
        Rung("moon-fixedE", "gravity", "Moon, fixed E = 1e7 (Pi = 1.8e8), dt = 0.3 T_R", ((F, 0.3),), g_eff="moon", bed="ref", ref="moon-fixedE"),
        Rung("moon-Pifloor", "gravity", "Moon, Pi_floor 3e6 (E = 1.7e5), dt = 0.3 T_R",
             ((F, 0.3), ("numerics.stiffness_policy", "Pi_floor"), ("numerics.Pi_target", 3.0e6)),
             g_eff="moon", bed="ref", ref="moon-fixedE"),
    ]
    rungs += _knob_rungs(base, "E1e6-0.3", bed="ref", ref="E1e6-0.3")
    return Ladder("standard", "standard", tuple(rungs),
                  "standard scene with E = 1e7 Pa; reference = the paper's settings (dt = 1e-6 s, E = 1e7 Pa)",
                  base=STANDARD_AS_MEASURED)


def quick_ladder() -> Ladder:
    """A reduced ladder on the `ci` scene (~750 beads): under 20 minutes with a cold bed cache."""
    F = "numerics.timestep_rayleigh_fraction"
    E = "material.youngs_modulus_Pa"
    base = ((E, 1.0e6), (F, 0.3))
    rungs = [
        Rung("ref", "reference", "paper: dt = 1e-6 s, E = 1e7 Pa", PAPER, bed="own", ref="ref"),
        Rung("dt-0.3", "timestep", "dt = 0.3 T_R, E = 1e7 (ci preset)", ((F, 0.3),), bed="ref"),
        Rung("E1e6-0.3", "stiffness", "E = 1e6, dt = 0.3 T_R", base, bed="ref"),
        Rung("E1e5-0.3", "stiffness", "E = 1e5, dt = 0.3 T_R", ((E, 1.0e5), (F, 0.3)), bed="ref"),
        Rung("E1e6-0.3-own", "pipeline", "E = 1e6, dt = 0.3 T_R, beds packed at it", base, bed="own"),
        Rung("skin-0.5", "neighbour", "skin 0.5 r", base + (("numerics.neighbor_skin_over_radius", 0.5),), bed="ref", ref="E1e6-0.3"),
        Rung("traj-1e-3", "output", "intruder output every 1e-3 s", base + (("output.trajectory_interval_s", 1e-3),), bed="ref", ref="E1e6-0.3"),
        Rung("dump-1e-3", "output", "full-bed dump every 1e-3 s", base + (("output.bed_dump_interval_s", 1e-3),), bed="ref", ref="E1e6-0.3"),
        Rung("fixed-run", "stop", "fixed run (no early stop)", base + (("stop.fixed_run", True),), bed="ref", ref="E1e6-0.3"),
        Rung("pair-legacy", "pair", "pair gran/hertz/history", base + (("numerics.pair_variant", "gran_hertz_history"),), bed="ref", ref="E1e6-0.3"),
        Rung("np2", "parallel", "2 MPI ranks", base, bed="ref", ref="E1e6-0.3", np=2),
        Rung("moon-Pifloor", "gravity", "Moon, Pi_floor 3e6, dt = 0.3 T_R",
             ((F, 0.3), ("numerics.stiffness_policy", "Pi_floor"), ("numerics.Pi_target", 3.0e6)),
             g_eff="moon", bed="ref", ref="moon-fixedE"),
        Rung("moon-fixedE", "gravity", "Moon, fixed E = 1e7, dt = 0.3 T_R", ((F, 0.3),), g_eff="moon", bed="ref", ref="moon-fixedE"),
    ]
    return Ladder("quick", "ci", tuple(rungs), "ci scene; reference = the paper's settings (dt = 1e-6 s, E = 1e7 Pa)")


def check_ladder(ladder: Ladder) -> None:
    """Every bed and ref names a rung; a rung sinks on a bed that is packed (no chains of aliases)."""
    ids = [r.id for r in ladder.rungs]
    if len(set(ids)) != len(ids):
        raise ValueError(f"duplicate rung ids in ladder {ladder.name}")
    for r in ladder.rungs:
        if r.ref not in ids:
            raise ValueError(f"rung {r.id}: ref {r.ref!r} is not a rung")
        if r.bed != "own":
            src = ladder.rung(r.bed) if r.bed in ids else None
            if src is None or src.bed != "own":
                raise ValueError(f"rung {r.id}: bed {r.bed!r} must name a rung with bed = 'own'")
            if not set(r.seeds) <= set(src.seeds):
                raise ValueError(f"rung {r.id}: seeds {r.seeds} not all in rung {src.id}")


# ---------------------------------------------------------------- logs


def loop_sections(log_text: str) -> list[dict]:
    """Every `Loop time` section of a LAMMPS log: seconds, procs, steps, atoms, CPU use [%]."""
    out = []
    for m in LOOP_RE.finditer(log_text):
        out.append({"loop_s": float(m.group(1)), "procs": int(m.group(2)), "steps": int(m.group(3)),
                    "atoms": int(m.group(4)), "cpu_pct": float(m.group(5)) if m.group(5) else None})
    return out


def log_costs(path: Path) -> dict:
    """Loop seconds, CPU seconds (loop x CPU use), steps, particle-steps, neighbour builds of a log."""
    try:
        text = Path(path).read_text(errors="replace")
    except OSError:
        return {}
    secs = loop_sections(text)
    loop = sum(s["loop_s"] for s in secs)
    cpu = sum(s["loop_s"] * (s["cpu_pct"] if s["cpu_pct"] is not None else 100.0) / 100.0 for s in secs)
    steps = sum(s["steps"] for s in secs)
    psteps = float(sum(s["steps"] * s["atoms"] for s in secs))
    return {"loop_s": loop, "cpu_s": cpu, "steps": steps, "particle_steps": psteps,
            "cpu_use": cpu / loop if loop > 0 else None,
            "neighbor_builds": sum(int(x) for x in BUILDS_RE.findall(text)),
            "dangerous_builds": sum(int(x) for x in DANGEROUS_RE.findall(text))}


def templates_digest(spec_json: Path) -> str:
    """Short hash of the templates a run used (their sha256 in spec.json)."""
    try:
        doc = json.loads(Path(spec_json).read_text())
    except (OSError, json.JSONDecodeError):
        return ""
    parts = sorted(f"{t['name']}:{t.get('sha256', '')}" for t in doc.get("templates", []))
    return hashlib.sha256("\n".join(parts).encode()).hexdigest()[:10]


# ---------------------------------------------------------------- running


@dataclass
class BenchConfig:
    out: Path
    templates: Optional[Path] = None  # frozen copy of the templates every run of the ladder renders from
    jobs: int = 1
    only: Optional[tuple] = None     # rung ids to run (None: all)
    dry_run: bool = False
    progress: bool = True


def _log(cfg: BenchConfig, msg: str) -> None:
    if cfg.progress:
        stamp = dt.datetime.now().strftime("%H:%M:%S")
        print(f"[bench {stamp}] {msg}", file=sys.stderr, flush=True)


def run_dir_of(out: Path, rung: Rung, seed: int) -> Path:
    return Path(out) / "runs" / rung.id / f"s{seed}"


def _scene_key(d: dict) -> dict:
    d = dict(d)
    for k in ("description", "label", "templates"):
        d.pop(k, None)
    return d


def template_shas(tdir: Optional[Path], backend: str = "lammps") -> dict:
    """name -> sha256 of every template a run rendering from `tdir` (over the shipped ones) loads."""
    from orchestrator.scene.fingerprint import template_file_shas
    return {f"{backend}/{name}": sha for name, sha in template_file_shas(backend, tdir).items()}


def _done(run_dir: Path, scene: S.Scene, tdir: Optional[Path] = None) -> Optional[dict]:
    """result.json of a finished run of this scene rendered from these templates, else None.

    Compared by content (the scene's fields and the sha256 of every template spec.json lists), not by
    spec_hash, so that a run stays valid when only the way hashes are formed changes."""
    f, sf = run_dir / "result.json", run_dir / "spec.json"
    if not (f.exists() and sf.exists()):
        return None
    try:
        res, spec_doc = json.loads(f.read_text()), json.loads(sf.read_text())
    except (OSError, json.JSONDecodeError):
        return None
    if _scene_key(spec_doc.get("scene", {})) != _scene_key(S.scene_dict(scene)):
        return None
    now = template_shas(tdir)
    used = {x["name"]: x.get("sha256") for x in spec_doc.get("templates", [])}
    if any(now.get(name) != sha for name, sha in used.items()):
        return None
    return res


def snapshot_templates(out: Path) -> Path:
    """OUT/templates: a copy of the shipped templates made when the ladder first runs; every run of
    the ladder renders from it, so that edits to the shipped templates during a long benchmark do not
    mix template versions (ladder.md names its fingerprint and the shipped one)."""
    from orchestrator.decks.render import shipped_dir
    dst = Path(out) / "templates"
    if not dst.is_dir():
        tmp = Path(out) / f".templates-{uuid.uuid4().hex[:8]}"
        shutil.copytree(shipped_dir(), tmp, ignore=shutil.ignore_patterns("__pycache__", "*.py", "*.pyc"))
        os.replace(tmp, dst)
    return dst


def _alias_bed(src_dir: Path, dst_cache: Path, key: str) -> None:
    """Make `dst_cache/key` the bed in `src_dir` (hard links): a paired rung sinks on that bed."""
    from orchestrator.run.beds import _load
    dst = Path(dst_cache) / key
    if (dst / "bed.json").exists():
        return
    dst_cache.mkdir(parents=True, exist_ok=True)
    tmp = Path(dst_cache) / f".{key}.alias-{os.getpid()}-{uuid.uuid4().hex[:8]}"
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir()
    for name in os.listdir(src_dir):
        if name == "bed.json":
            continue
        try:
            os.link(Path(src_dir) / name, tmp / name)
        except OSError:
            shutil.copy2(Path(src_dir) / name, tmp / name)
    info = asdict(_load(Path(src_dir) / "bed.json", reused=False))
    info.update({"key": key, "path": str(dst), "reused": False})
    (tmp / "bed.json").write_text(json.dumps(info, indent=2))
    os.replace(tmp, dst) if not dst.exists() else shutil.rmtree(tmp)


def _aliases_file(out: Path) -> Path:
    return Path(out) / "bed_aliases.json"


def _record_alias(out: Path, key: str, src_key: str) -> None:
    f = _aliases_file(out)
    d = json.loads(f.read_text()) if f.exists() else {}
    if d.get(key) != src_key:
        d[key] = src_key
        tmp = f.with_suffix(".tmp")
        tmp.write_text(json.dumps(d, indent=2, sort_keys=True))
        os.replace(tmp, f)


def source_bed_dir(ladder: Ladder, rung: Rung, seed: int, cfg: BenchConfig) -> Path:
    """The bed seed `seed` of rung `rung.bed` sank on (its result.json's bed_key in OUT/beds)."""
    src = ladder.rung(rung.bed)
    res = _done(run_dir_of(cfg.out, src, seed), src.scene(ladder.source, seed), cfg.templates)
    if res is None:
        raise RuntimeError(f"rung {rung.id} seed {seed} sinks on the bed of rung {src.id}, which has not run")
    d = Path(cfg.out) / "beds" / res["bed_key"]
    if not (d / "bed.json").exists():
        raise RuntimeError(f"bed {res['bed_key']} of rung {src.id} seed {seed} is not in {d.parent}")
    return d


def run_one(ladder: Ladder, rung: Rung, seed: int, cfg: BenchConfig, alone: bool = False) -> dict:
    """Run (or reuse) one seed of one rung; returns its record (the row of records.csv).

    alone: no other ladder run shares the machine with this one (recorded as jobs = 1)."""
    from orchestrator.run.runner import RunOptions, run_scene
    scene = rung.scene(ladder.source, seed)
    rdir = run_dir_of(cfg.out, rung, seed)
    res = _done(rdir, scene, cfg.templates)
    t0 = time.time()
    load0 = os.getloadavg()[0]
    if res is None:
        if rung.bed == "own":
            cache = Path(cfg.out) / "beds"
        else:
            src = source_bed_dir(ladder, rung, seed, cfg)
            cache = Path(cfg.out) / "beds-paired"
            key = S.bed_key(scene, "lammps", cfg.templates)
            if (cache / key / "bed.json").exists():
                old = json.loads(_aliases_file(cfg.out).read_text()).get(key) if _aliases_file(cfg.out).exists() else None
                if old != src.name:   # an alias to another bed (a source run was redone): replace it
                    shutil.rmtree(cache / key)
            _alias_bed(src, cache, key)
            _record_alias(cfg.out, key, src.name)
        _log(cfg, f"run {rung.id} seed {seed} (bed {rung.bed})")
        if rdir.exists():
            shutil.rmtree(rdir)
        rdir.mkdir(parents=True)
        opts = RunOptions(np_ranks=rung.np, threads=rung.threads, bed_cache=cache, progress=False,
                          label=f"{rung.id} s{seed}", templates_dir=cfg.templates)
        res = run_scene(scene, rdir, opts)
        (rdir / "bench.json").write_text(json.dumps({"load1_start": load0, "load1_end": os.getloadavg()[0],
                                                      "started": t0, "elapsed_s": time.time() - t0,
                                                      "jobs": 1 if alone else cfg.jobs}))
        _log(cfg, f"  -> {res.get('status')} z_sink {res.get('z_sink_m')} t_sink {res.get('t_sink_s')} "
                  f"loop {res.get('loop_s')}")
    return record_of(ladder, rung, seed, cfg.out, res)


def _bed_cost_record(rung: Rung, seed: int, bdir: Path) -> dict:
    info = json.loads((bdir / "bed.json").read_text())
    c = log_costs(bdir / "log.bed")
    return {"rung": rung.id, "seed": seed, "bed_key": info["key"], "bed_wall_s": info["wall_s"],
            "bed_loop_s": c.get("loop_s"), "bed_cpu_s": c.get("cpu_s"), "bed_steps": c.get("steps"),
            "bed_particle_steps": c.get("particle_steps"), "bed_cpu_use": c.get("cpu_use"),
            "packing_fraction": info["packing_fraction"], "bed_surface_m": info["surface_height_m"],
            "settle_steps": info["settle_steps"]}


def own_bed_cost(ladder: Ladder, rung: Rung, cfg: BenchConfig, seed: int = 1) -> dict:
    """Pack (or reuse) seed `seed`'s bed at this rung's own setting: its cost and packing."""
    from orchestrator.run.beds import ensure_bed
    scene = rung.scene(ladder.source, seed)
    cache = Path(cfg.out) / "beds"
    key = S.bed_key(scene, "lammps", cfg.templates)
    if not (cache / key / "bed.json").exists():
        _log(cfg, f"pack the own bed of {rung.id} seed {seed}")
    info = ensure_bed(scene, cache_dir=cache, np_ranks=1, templates_dir=cfg.templates)
    return _bed_cost_record(rung, seed, Path(info.path))


def record_of(ladder: Ladder, rung: Rung, seed: int, out: Path, res: dict) -> dict:
    rdir = run_dir_of(out, rung, seed)
    sink = log_costs(rdir / "log.sink")
    aliases = json.loads(_aliases_file(out).read_text()) if _aliases_file(out).exists() else {}
    bed_key = res.get("bed_key")
    bench = {}
    if (rdir / "bench.json").exists():
        bench = json.loads((rdir / "bench.json").read_text())
    rec = {"ladder": ladder.name, "rung": rung.id, "group": rung.group, "seed": seed,
           "status": res.get("status"), "stop_reason": res.get("stop_reason"),
           "z_sink_m": res.get("z_sink_m"), "t_sink_s": res.get("t_sink_s"),
           "kappa_N_m": res.get("kappa_N_m"), "kappa_energy_N_m": res.get("kappa_energy_N_m"),
           "Pi": res.get("Pi"), "timestep_s": res.get("timestep_s"), "g_eff_m_s2": res.get("g_eff_m_s2"),
           "particles": res.get("particles"), "np": rung.np, "threads": rung.threads,
           "concurrent": rung.concurrent,
           "sink_loop_s": sink.get("loop_s"), "sink_cpu_s": sink.get("cpu_s"),
           "sink_cpu_use": sink.get("cpu_use"), "sink_steps": sink.get("steps"),
           "sink_particle_steps": sink.get("particle_steps"), "sink_wall_s": res.get("wall_s"),
           "total_wall_s": res.get("total_wall_s"),
           "neighbor_builds": sink.get("neighbor_builds"), "dangerous_builds": sink.get("dangerous_builds"),
           "bed_key": bed_key, "bed_origin": aliases.get(bed_key, bed_key),
           "packing_fraction": res.get("packing_fraction"), "bed_depth_m": res.get("bed_depth_m"),
           "templates": templates_digest(rdir / "spec.json"),
           "load1_start": bench.get("load1_start"), "load1_end": bench.get("load1_end"),
           "elapsed_s": bench.get("elapsed_s"), "batch_elapsed_s": bench.get("batch_elapsed_s"),
           "jobs": bench.get("jobs", 1),
           "error": res.get("error")}
    if rung.bed == "own":   # the bed this run packed (or reused from an earlier run of the same key)
        bc = log_costs(rdir / "log.bed")
        rec.update({"bed_loop_s": bc.get("loop_s"), "bed_cpu_s": bc.get("cpu_s"), "bed_steps": bc.get("steps"),
                    "bed_particle_steps": bc.get("particle_steps")})
    return rec


def _run_concurrent(ladder: Ladder, rung: Rung, cfg: BenchConfig) -> list[dict]:
    """The seeds of a concurrency rung in batches of `rung.concurrent`, started together."""
    recs = []
    seeds = list(rung.seeds)
    for i in range(0, len(seeds), rung.concurrent):
        batch = seeds[i:i + rung.concurrent]
        todo = [s for s in batch
                if _done(run_dir_of(cfg.out, rung, s), rung.scene(ladder.source, s), cfg.templates) is None]
        t0 = time.time()
        with cf.ThreadPoolExecutor(len(batch)) as ex:
            got = list(ex.map(lambda s: run_one(ladder, rung, s, cfg), batch))
        if todo:
            elapsed = time.time() - t0
            for s in batch:
                f = run_dir_of(cfg.out, rung, s) / "bench.json"
                d = json.loads(f.read_text())
                d["batch_elapsed_s"] = elapsed
                f.write_text(json.dumps(d))
            got = [record_of(ladder, rung, s, cfg.out, json.loads(
                (run_dir_of(cfg.out, rung, s) / "result.json").read_text())) for s in batch]
        recs += got
    return recs


def plan_of(ladder: Ladder, only: Optional[tuple] = None) -> list[Rung]:
    """The rungs to run, in ladder order: the selected ones and every rung they need (ref, bed)."""
    want = {r.id for r in ladder.rungs if only is None or r.id in only}
    grew = True
    while grew:
        need = {x for r in ladder.rungs if r.id in want for x in (r.ref, r.bed) if x != "own"}
        grew = not need <= want
        want |= need
    return [r for r in ladder.rungs if r.id in want]


def run_ladder(ladder: Ladder, cfg: BenchConfig) -> tuple[list[dict], list[dict]]:
    """Run every rung: first the rungs whose beds others sink on, then the rest in ladder order, then
    the own-bed cost of each paired rung (seed 1), concurrency rungs last and alone."""
    check_ladder(ladder)
    plan = plan_of(ladder, cfg.only)
    if cfg.dry_run:
        for r in plan:
            print(f"{r.id:18s} group={r.group:10s} bed={r.bed:10s} ref={r.ref:12s} seeds={r.seeds} np={r.np} "
                  f"threads={r.threads} concurrent={r.concurrent} g_eff={r.g_eff} sets={dict(r.sets)}")
        return [], []
    records, beds = [], []
    serial = [r for r in plan if r.concurrent == 1 and r.np == 1 and r.threads == 1]
    sources = {r.bed for r in plan if r.bed != "own"}
    for batch in ([(r, s) for r in serial if r.id in sources for s in r.seeds],     # beds others sink on
                  [(r, s) for r in serial if r.id not in sources for s in r.seeds]):  # ladder order
        if cfg.jobs <= 1:
            records += [run_one(ladder, r, s, cfg, alone=True) for r, s in batch]
        else:
            with cf.ThreadPoolExecutor(cfg.jobs) as ex:
                records += list(ex.map(lambda rs: run_one(ladder, rs[0], rs[1], cfg), batch))
    for r in plan:      # MPI ranks and OpenMP threads use the cores themselves: one run at a time
        if r.concurrent == 1 and (r.np > 1 or r.threads > 1):
            records += [run_one(ladder, r, s, cfg, alone=True) for s in r.seeds]
    for r in plan:
        if r.bed != "own" and r.np == 1 and r.threads == 1 and r.concurrent == 1:
            beds.append(own_bed_cost(ladder, r, cfg, seed=r.seeds[0]))
    for r in plan:
        if r.concurrent > 1:
            records += _run_concurrent(ladder, r, cfg)
    return records, beds


# ---------------------------------------------------------------- statistics


def mean_se(xs: Iterable[float]) -> tuple[float, float, int]:
    """(mean, standard error of the mean, n) of the finite values; se = nan for n < 2."""
    v = [float(x) for x in xs if x is not None and math.isfinite(float(x))]
    n = len(v)
    if n == 0:
        return math.nan, math.nan, 0
    m = sum(v) / n
    if n < 2:
        return m, math.nan, n
    var = sum((x - m) ** 2 for x in v) / (n - 1)
    return m, math.sqrt(var / n), n


def compare(x: dict, r: dict, paired: bool) -> dict:
    """Relative error of the mean of x (seed -> value) against r, with its standard error.

    paired: mean and se of the per-seed differences over the seeds both have (same beds);
    else the difference of the means with the combined standard error sqrt(se_x^2 + se_r^2).
    Both relative to the reference mean."""
    mr, ser, nr = mean_se(r.values())
    if not (nr and mr):
        return {"err": math.nan, "se": math.nan, "n": 0, "paired": paired, "significant": False}
    if paired:
        common = [k for k in x if k in r and x[k] is not None and r[k] is not None]
        d, sed, n = mean_se([x[k] - r[k] for k in common])
    else:
        mx, sex, n = mean_se(x.values())
        d = mx - mr
        sed = math.sqrt(sex ** 2 + ser ** 2) if n > 1 and nr > 1 else math.nan
    err, se = d / mr, sed / abs(mr)
    return {"err": err, "se": se, "n": n, "paired": paired,
            "significant": bool(math.isfinite(se) and abs(err) > SIGNIFICANCE * se)}


def is_paired(rung: Rung, ref: Rung) -> bool:
    """Seed k of both sinks on the same bed: the rung on the ref's beds, or both on one rung's beds."""
    if rung.bed == "own":
        return False
    return rung.bed == ref.id or (ref.bed != "own" and ref.bed == rung.bed)


def _vals(recs: list[dict], rung: str, key: str) -> dict:
    return {r["seed"]: r[key] for r in recs if r["rung"] == rung and r.get("status") == "ok"
            and r.get(key) is not None}


def summarize(ladder: Ladder, records: list[dict], beds: list[dict], tdir: Optional[Path] = None) -> list[dict]:
    """One row per rung: cost (means over seeds) and errors against its reference rung."""
    rows = []
    bed_cost: dict[str, dict] = {}      # bed key -> cost of packing it
    for b in beds:
        bed_cost.setdefault(b["bed_key"], b)
    for r in records:
        if r.get("bed_loop_s") is not None and r.get("bed_key") == r.get("bed_origin"):
            bed_cost.setdefault(r["bed_key"], r)
    for rung in ladder.rungs:
        recs = [r for r in records if r["rung"] == rung.id]
        if not recs:
            continue
        ok = [r for r in recs if r.get("status") == "ok"]
        row = {"rung": rung.id, "group": rung.group, "label": rung.label, "ref": rung.ref, "bed": rung.bed,
               "seeds": len(recs), "ok": len(ok), "np": rung.np, "threads": rung.threads,
               "concurrent": rung.concurrent, "note": rung.note,
               "jobs": max(int(r.get("jobs") or 1) for r in recs)}
        for key in ("timestep_s", "Pi", "particles", "sink_loop_s", "sink_cpu_s", "sink_steps",
                    "sink_particle_steps", "sink_cpu_use", "dangerous_builds", "neighbor_builds",
                    "packing_fraction", "load1_start"):
            row[key] = mean_se(r.get(key) for r in recs)[0]
        row["sink_psps"] = (row["sink_particle_steps"] / row["sink_loop_s"]
                            if row["sink_loop_s"] else math.nan)
        if rung.concurrent > 1:   # throughput: wall of a batch shared by its runs
            per = [r["batch_elapsed_s"] / rung.concurrent for r in recs if r.get("batch_elapsed_s")]
            row["sink_loop_s_per_run"] = mean_se(per)[0] if per else math.nan
        if rung.bed == "own":
            own = [r for r in recs if r.get("bed_loop_s") is not None]
        else:
            key = S.bed_key(rung.scene(ladder.source, rung.seeds[0]), "lammps", tdir)
            own = [bed_cost[key]] if key in bed_cost else []
            if own:
                row["own_bed_packing_fraction"] = own[0].get("packing_fraction")
        for key in ("bed_loop_s", "bed_cpu_s", "bed_steps", "bed_particle_steps"):
            row[key] = mean_se(b.get(key) for b in own)[0] if own else math.nan
        sink_cost = row.get("sink_loop_s_per_run", row["sink_loop_s"])
        bed_s = row["bed_loop_s"] if math.isfinite(row["bed_loop_s"]) else 0.0
        row["cost_s"] = sink_cost + bed_s
        row["particle_steps"] = row["sink_particle_steps"] + (
            row["bed_particle_steps"] if math.isfinite(row["bed_particle_steps"]) else 0.0)
        ref = ladder.rung(rung.ref)
        paired = is_paired(rung, ref)
        for m in METRICS + ("kappa_energy_N_m",):
            c = compare(_vals(records, rung.id, m), _vals(records, ref.id, m), paired)
            mm, se, _ = mean_se(_vals(records, rung.id, m).values())
            row[f"{m}_mean"], row[f"{m}_se"] = mm, se
            row[f"{m}_err"], row[f"{m}_err_se"] = c["err"], c["se"]
            row[f"{m}_sig"] = c["significant"]
            row["paired"] = c["paired"]
        rows.append(row)
    by_id = {r["rung"]: r for r in rows}
    for row in rows:   # cost ratios against the reference rung of the ladder
        base = by_id.get("ref") if row["group"] not in ("gravity",) else by_id.get(row["ref"])
        own_ref = by_id.get(row["ref"])
        for name, b in (("speedup", base), ("speedup_vs_ref", own_ref)):
            row[name] = b["cost_s"] / row["cost_s"] if b and row["cost_s"] else math.nan
        row["sink_speedup"] = (base["sink_loop_s"] / row.get("sink_loop_s_per_run", row["sink_loop_s"])
                               if base and row["sink_loop_s"] else math.nan)
    return rows


def pareto_front(points: list[tuple[float, float]]) -> list[int]:
    """Indices of the non-dominated points (lower cost and lower error are better), by cost."""
    idx = sorted(range(len(points)), key=lambda i: (points[i][0], points[i][1]))
    front, best = [], math.inf
    for i in idx:
        c, e = points[i]
        if not (math.isfinite(c) and math.isfinite(e)):
            continue
        if e < best:
            front.append(i)
            best = e
    return front


def recommend(rows: list[dict], min_speedup: float = 5.0, max_err: float = 0.03,
              groups: tuple = ("timestep", "stiffness", "pipeline")) -> Optional[dict]:
    """The cheapest rung of the numerics groups with speedup >= min_speedup and |error| of z_sink and
    t_sink <= max_err (point estimate); None if none qualifies."""
    ok = [r for r in rows if r["group"] in groups and r.get("speedup", 0) >= min_speedup
          and all(abs(r.get(f"{m}_err", math.inf)) <= max_err for m in ("z_sink_m", "t_sink_s"))]
    return max(ok, key=lambda r: r["speedup"]) if ok else None


# ---------------------------------------------------------------- table and plot


def _pct(err: float, se: float, sig: bool) -> str:
    if not math.isfinite(err):
        return "-"
    s = f"{100 * err:+.1f}"
    s += f" ± {100 * se:.1f}" if math.isfinite(se) else " ± ?"
    return s + (" *" if sig else "")


def _num(x: Any, fmt: str) -> str:
    try:
        return format(float(x), fmt) if x is not None and math.isfinite(float(x)) else "-"
    except (TypeError, ValueError):
        return "-"


def ladder_table(rows: list[dict]) -> str:
    """The ladder as a markdown table."""
    head = ("| rung | setting | vs | seeds | dt [s] | Pi | sink loop [s] | bed loop [s] | particle-steps "
            "| p-steps/s | speed-up | z_sink err [%] | t_sink err [%] | kappa err [%] |")
    lines = [head, "|" + "---|" * 14]
    for r in rows:
        sink = r.get("sink_loop_s_per_run", r["sink_loop_s"])
        vs = r["ref"] + (" (paired)" if r.get("paired") else "") if r["rung"] != r["ref"] else "-"
        lines.append("| " + " | ".join([
            f"`{r['rung']}`", r["label"], vs, f"{r['ok']}/{r['seeds']}" + (" †" if r.get("jobs", 1) > 1 else ""), _num(r["timestep_s"], ".3g"),
            _num(r["Pi"], ".2g"), _num(sink, ".1f"), _num(r.get("bed_loop_s"), ".1f"),
            _num(r["particle_steps"], ".3g"), _num(r["sink_psps"], ".3g"), _num(r["speedup"], ".2f"),
            _pct(r["z_sink_m_err"], r["z_sink_m_err_se"], r["z_sink_m_sig"]) if r["rung"] != r["ref"] else "ref",
            _pct(r["t_sink_s_err"], r["t_sink_s_err_se"], r["t_sink_s_sig"]) if r["rung"] != r["ref"] else "ref",
            _pct(r["kappa_N_m_err"], r["kappa_N_m_err_se"], r["kappa_N_m_sig"]) if r["rung"] != r["ref"] else "ref",
        ]) + " |")
    return "\n".join(lines) + "\n"


def values_table(rows: list[dict]) -> str:
    """Seed means +- standard errors of the measured quantities of every rung."""
    lines = ["| rung | z_sink [mm] | t_sink [ms] | kappa [N/m] | kappa (energy) [N/m] | packing | "
             "dangerous builds | CPU use |", "|" + "---|" * 8]
    for r in rows:
        def pm(m, scale, fmt):
            mm, se = r[f"{m}_mean"], r[f"{m}_se"]
            return f"{mm * scale:{fmt}} ± {se * scale:{fmt}}" if math.isfinite(mm) and math.isfinite(se) else _num(
                mm * scale if math.isfinite(mm) else mm, fmt)
        lines.append("| " + " | ".join([f"`{r['rung']}`", pm("z_sink_m", 1e3, ".2f"), pm("t_sink_s", 1e3, ".1f"),
                                        pm("kappa_N_m", 1.0, ".3f"), pm("kappa_energy_N_m", 1.0, ".3f"),
                                        _num(r.get("packing_fraction"), ".4f"),
                                        _num(r.get("dangerous_builds"), ".0f"),
                                        _num(r.get("sink_cpu_use"), ".0%")]) + " |")
    return "\n".join(lines) + "\n"


def pareto_plot(rows: list[dict], path: Path, title: str = "") -> Path:
    """Cost (loop seconds per run, bed packing included) against |error| of z_sink and t_sink."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    groups = sorted({r["group"] for r in rows})
    cmap = matplotlib.colormaps["tab10"]
    colors = {g: cmap(i % 10) for i, g in enumerate(groups)}
    fig, axes = plt.subplots(1, 2, figsize=(12, 5.2), sharex=True)
    for ax, m, name in ((axes[0], "z_sink_m", "z_sink"), (axes[1], "t_sink_s", "t_sink")):
        pts, sel = [], []
        for r in rows:
            if r["rung"] == r["ref"] or not math.isfinite(r.get(f"{m}_err", math.nan)):
                continue
            c, e, se = r["cost_s"], abs(100 * r[f"{m}_err"]), 100 * r[f"{m}_err_se"]
            ax.errorbar(c, e, yerr=se if math.isfinite(se) else None, fmt="o", ms=5, capsize=2,
                        color=colors[r["group"]], label=r["group"])
            ax.annotate(r["rung"], (c, e), fontsize=6.5, xytext=(3, 3), textcoords="offset points")
            pts.append((c, e))
            sel.append(r)
        front = pareto_front(pts)
        if front:
            ax.plot([pts[i][0] for i in front], [pts[i][1] for i in front], "k--", lw=0.8, label="Pareto front")
        ref = next((r for r in rows if r["rung"] == "ref"), None)
        if ref:
            ax.axvline(ref["cost_s"], color="grey", lw=0.8, ls=":")
            ax.axvline(ref["cost_s"] / 5, color="red", lw=0.8, ls=":", label="5x cheaper than ref")
        ax.axhline(3.0, color="red", lw=0.8, ls="-.", label="3 % error")
        ax.set_xscale("log")
        ax.set_xlabel("cost per run: engine loop time of bed packing + sink [s]")
        ax.set_ylabel(f"|error of mean {name}| against its reference [%] (bars: 1 s.e.)")
        ax.grid(True, which="both", alpha=0.3)
        h, lab = ax.get_legend_handles_labels()
        uniq = dict(zip(lab, h))
        ax.legend(uniq.values(), uniq.keys(), fontsize=7)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


# ---------------------------------------------------------------- output


def machine_info() -> dict:
    from orchestrator.engines.process import engine_version
    cpu = ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        lammps = engine_version("lammps")
    except Exception as exc:  # noqa: BLE001 - a report must not fail on a version probe
        lammps = f"unknown ({exc})"
    return {"host": platform.node(), "cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version(),
            "lammps": lammps, "date": dt.date.today().isoformat(), "load1": os.getloadavg()[0]}


def templates_note(tdir: Optional[Path]) -> str:
    """Which templates the ladder rendered from, against the shipped ones now."""
    if tdir is None:
        return "Runs rendered from the shipped templates."
    from orchestrator.scene.fingerprint import templates_fingerprint
    snap = template_shas(tdir)
    shipped = template_shas(None)
    differ = sorted(k for k in set(snap) | set(shipped) if snap.get(k) != shipped.get(k))
    return (f"Runs rendered from the ladder's template snapshot `{tdir.name}/` (fingerprint "
            f"{templates_fingerprint('lammps', tdir)}); the shipped templates now: "
            f"{templates_fingerprint('lammps')}" + (f", differing in {', '.join(differ)}." if differ else
                                                   ", identical."))


def write_csv(path: Path, rows: list[dict]) -> None:
    import pandas as pd
    pd.DataFrame(rows).to_csv(path, index=False)


SAVINGS = (   # (what, rung with the saving undone, how)
    ("early stop when the intruder is at rest", "fixed-run", "sink"),
    ("no full-bed dump (opt-in)", "dump-1e-3", "sink"),
    ("no rolling resistance (opt-in)", "rolling-0.1", "sink"),
    ("intruder output every 1e-4 s instead of 1e-5 s", "traj-1e-5", "sink"),
    ("bed packed once and reused", None, "bed"),
)


def savings_table(rows: list[dict], base: str, shared_base: Optional[str] = None) -> str:
    """What each lean-deck default saves: the base rung's cost against the rung that undoes it.

    A rung measured two runs at a time (jobs > 1) is compared with `shared_base` (the same setting
    as `base`, measured the same way) when that rung exists, else with `base`."""
    by = {r["rung"]: r for r in rows}
    b = by.get(base)
    if b is None:
        return ""
    sb = by.get(shared_base) if shared_base else None
    lines = [f"Savings of the lean decks, against `{base}` (the same beds, paired seeds)"
             + (f"; `†` rows against `{shared_base}`, the same setting measured two at a time" if sb else "")
             + ":", "",
             "| default | undone in rung | cost with it undone [s] | cost with it [s] | saving (ratio) |",
             "|---|---|---:|---:|---:|"]
    for what, undone, how in SAVINGS:
        if how == "bed":
            sink, bed = b["sink_loop_s"], b.get("bed_loop_s", math.nan)
            if math.isfinite(bed):
                lines.append(f"| {what} | (bed packed for every run) | {sink + bed:.1f} | {sink:.1f} | "
                             f"{(sink + bed) / sink:.2f}x |")
            continue
        u = by.get(undone)
        if u is None:
            continue
        against = sb if (sb is not None and u.get("jobs", 1) > 1) else b
        mark = " †" if against is sb else ""
        lines.append(f"| {what} | `{undone}`{mark} | {u['sink_loop_s']:.1f} | {against['sink_loop_s']:.1f} | "
                     f"{u['sink_loop_s'] / against['sink_loop_s']:.2f}x |")
    return "\n".join(lines) + "\n"


def ladder_markdown(ladder: Ladder, rows: list[dict], records: list[dict], plot: Optional[str],
                    command: str, info: dict) -> str:
    engines = sorted({r.get("templates") for r in records if r.get("templates")})
    rec = recommend(rows)
    lines = [f"Ladder `{ladder.name}` on scene `{ladder.scene}` ({ladder.description}).", "",
             f"Command: `{command}`. Machine: {info['host']}, {info['cpu']}, {info['cores']} cores, "
             f"Python {info['python']}, {info['lammps']}. Date: {info['date']}.", "",
             "Cost: engine loop time from the LAMMPS log (`Loop time`), one engine process at a time "
             "unless a rung measures concurrency; `bed loop` is packing the rung's bed at its own setting "
             "(once per bed; campaigns reuse it); speed-up = cost of `ref` / cost of the rung (bed + sink). "
             "Errors: relative error of the seed mean against the rung named in `vs`, ± one standard "
             "error; `paired` = the same beds (seed by seed), the error is the mean per-seed difference; "
             "`†` = measured two runs at a time on the two cores (`--jobs 2`): its cost carries the "
             "concurrency penalty that rung `concurrent2` (the same setting as `E1e6-0.3`, two runs at a time) "
             "measures, so compare it with `concurrent2` and the other `†` rows; "
             "`*` = larger than two standard errors (the rest is consistent with noise). "
             f"Distinct template sets among the runs (by name and sha256): {len(engines)} ({', '.join(engines)}); "
             "a rung with another pair style loads another contact template, and every template a run used "
             f"matches the snapshot. {info.get('templates', '')}", "",
             ladder_table(rows), "", "Seed means ± standard errors:", "", values_table(rows), "",
             savings_table(rows, "E1e6-0.3", "concurrent2")]
    if plot:
        lines += ["", f"![cost against error]({plot})", ""]
    if rec:
        lines += [f"Cheapest numerics rung at least 5x cheaper than `ref` with |z_sink| and |t_sink| errors "
                  f"<= 3 %: `{rec['rung']}` ({rec['label']}; speed-up {rec['speedup']:.1f}).", ""]
    else:
        lines += ["No numerics rung is both 5x cheaper than `ref` and within 3 % in z_sink and t_sink.", ""]
    return "\n".join(lines)


def replace_block(doc: str, name: str, body: str, heading: str) -> str:
    """Put `body` between the markers of block `name` in `doc` (appending a section if absent)."""
    begin, end = f"<!-- bench:{name} begin (generated) -->", f"<!-- bench:{name} end -->"
    block = f"{begin}\n{body.rstrip()}\n{end}"
    if begin in doc and end in doc:
        pre, rest = doc.split(begin, 1)
        _, post = rest.split(end, 1)
        return pre + block + post
    sep = "" if doc.endswith("\n\n") or not doc else ("\n" if doc.endswith("\n") else "\n\n")
    return doc + sep + f"{heading}\n\n{block}\n"


def write_doc_block(doc: Path, name: str, body: str, heading: str) -> None:
    """Replace (or append, under `heading`) block `name` of the markdown file `doc`."""
    doc = Path(doc)
    text = doc.read_text() if doc.exists() else "# Benchmarks\n\n"
    doc.write_text(replace_block(text, name, body, heading))


def write_doc_section(doc: Path, name: str, section: str) -> None:
    """write_doc_block for a section whose first line is its `## ` heading."""
    heading, _, body = section.partition("\n")
    write_doc_block(doc, name, body.strip("\n"), heading)


def write_outputs(ladder: Ladder, records: list[dict], beds: list[dict], out: Path, command: str,
                  doc: Optional[Path] = None, figure: Optional[Path] = None,
                  tdir: Optional[Path] = None) -> list[dict]:
    rows = summarize(ladder, records, beds, tdir)
    out = Path(out)
    write_csv(out / "records.csv", records)
    if beds:
        write_csv(out / "beds.csv", beds)
    write_csv(out / "ladder.csv", rows)
    info = machine_info()
    info["templates"] = templates_note(tdir)
    title = f"sinkdem bench ({ladder.name} ladder, scene {ladder.scene}), {info['date']}"
    png = pareto_plot(rows, figure or out / "pareto.png", title)
    rel = os.path.relpath(png, doc.parent) if doc else png.name
    md = ladder_markdown(ladder, rows, records, rel, command, info)
    (out / "ladder.md").write_text(md)
    if doc:
        write_doc_block(doc, f"ladder-{ladder.name}", md, f"## Fidelity ladder ({ladder.name}: scene `{ladder.scene}`)")
    return rows


def main(argv: list[str] | None = None) -> int:
    import argparse
    p = argparse.ArgumentParser(prog="sinkdem bench", description=__doc__.split("\n")[0])
    p.add_argument("--quick", action="store_true", help="reduced ladder on the ci scene (< 20 min)")
    p.add_argument("-o", "--output", default="runs/bench", metavar="DIR")
    p.add_argument("--jobs", type=int, default=1, help="concurrent runs (timings need 1)")
    p.add_argument("--only", nargs="*", metavar="RUNG", help="run only these rungs (and what they need)")
    p.add_argument("--dry-run", action="store_true", help="list the plan, run nothing")
    p.add_argument("--report-only", action="store_true", help="tables and plot from finished runs only")
    p.add_argument("--doc", metavar="FILE", help="also write the ladder section into this markdown file")
    p.add_argument("--figure", metavar="PNG", help="where the Pareto plot goes (default OUT/pareto.png)")
    a = p.parse_args(argv)
    return bench(a.quick, Path(a.output), a.jobs, only=tuple(a.only) if a.only else None, dry_run=a.dry_run,
                 report_only=a.report_only, doc=Path(a.doc) if a.doc else None,
                 figure=Path(a.figure) if a.figure else None, command="python bench/ladder.py " + " ".join(
                     argv if argv is not None else sys.argv[1:]))


def collect(ladder: Ladder, out: Path, tdir: Optional[Path]) -> tuple[list[dict], list[dict]]:
    """Records of the finished runs on disk (no engine runs)."""
    records, beds = [], []
    for rung in ladder.rungs:
        for seed in rung.seeds:
            rdir = run_dir_of(out, rung, seed)
            res = _done(rdir, rung.scene(ladder.source, seed), tdir)
            if res is not None:
                records.append(record_of(ladder, rung, seed, out, res))
        if rung.bed != "own" and rung.np == 1 and rung.threads == 1 and rung.concurrent == 1:
            scene = rung.scene(ladder.source, rung.seeds[0])
            bdir = Path(out) / "beds" / S.bed_key(scene, "lammps", tdir)
            if (bdir / "bed.json").exists():
                beds.append(_bed_cost_record(rung, rung.seeds[0], bdir))
    return records, beds


def bench(quick: bool, out: Path, jobs: int = 1, *, only=None, dry_run=False, report_only=False,
          doc: Optional[Path] = None, figure: Optional[Path] = None, command: str = "") -> int:
    ladder = quick_ladder() if quick else full_ladder()
    out = Path(out) / ladder.name
    out.mkdir(parents=True, exist_ok=True)
    cfg = BenchConfig(out=out, templates=snapshot_templates(out), jobs=max(1, jobs), only=only,
                      dry_run=dry_run)
    if jobs > 1:
        _log(cfg, f"jobs = {jobs}: runs share the cores, so the costs of this ladder are not one-core costs")
    t0 = time.time()
    if not report_only:
        run_ladder(ladder, cfg)
        if dry_run:
            return 0
    records, beds = collect(ladder, out, cfg.templates)
    if not records:
        print("sinkdem bench: no finished runs", file=sys.stderr)
        return 1
    rows = write_outputs(ladder, records, beds, out, command or f"sinkdem bench {'--quick ' if quick else ''}"
                         f"-o {out.parent} --jobs {jobs}", doc=doc, figure=figure,
                         tdir=cfg.templates)
    print(ladder_table(rows))
    print(f"bench: {len(records)} runs, {time.time() - t0:.0f} s; tables in {out / 'ladder.md'}, "
          f"plot in {figure or out / 'pareto.png'}")
    failed = [r for r in records if r.get("status") != "ok"]
    for r in failed:
        print(f"bench: {r['rung']} seed {r['seed']}: {r['status']}: {r.get('error')}", file=sys.stderr)
    return 0


def cmd_bench(args) -> int:
    """`sinkdem bench [--quick] [-o DIR] [--jobs J]`."""
    return bench(bool(args.quick), Path(args.output or "runs/bench"), int(args.jobs or 1),
                 command=f"sinkdem bench {'--quick ' if args.quick else ''}-o {args.output} --jobs {args.jobs}")


if __name__ == "__main__":
    sys.exit(main())
