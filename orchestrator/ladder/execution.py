"""The ladder's execution: each rung's seeds run (once: finished runs are skipped), beds packed or
aliased for paired rungs; each run's record (costs from the engine logs) is read by
ladder/records.py.
"""

from __future__ import annotations

import concurrent.futures as cf
import datetime as dt
import json
import os
import shutil
import sys
import time
import uuid
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Optional

from orchestrator import scene as S
from orchestrator.ladder.definition import Ladder, Rung, check_ladder
from orchestrator.ladder.records import (
    _aliases_file,
    _bed_cost_record,
    log_costs as log_costs,  # re-exported: the face of the ladder and bench/ scripts
    record_of,
    run_dir_of,
    templates_digest as templates_digest,  # re-exported
)
from orchestrator.readers.markers import (  # re-exported (the face of the ladder, bench/, tests)
    NLOCAL_RE as NLOCAL_RE,
    loop_sections as loop_sections,
    neighbor_builds as neighbor_builds,
)
from orchestrator.run.result import read_result


@dataclass
class BenchConfig:
    out: Path
    templates: Optional[Path] = (
        None  # frozen copy of the templates every run of the ladder renders from
    )
    jobs: int = 1
    only: Optional[tuple] = None  # rung ids to run (None: all)
    dry_run: bool = False
    progress: bool = True


def _log(cfg: BenchConfig, msg: str) -> None:
    if cfg.progress:
        stamp = dt.datetime.now().strftime("%H:%M:%S")
        print(f"[bench {stamp}] {msg}", file=sys.stderr, flush=True)


def _scene_key(d: dict) -> dict:
    d = dict(d)
    for k in ("description", "label", "templates"):
        d.pop(k, None)
    return d


def template_shas(tdir: Optional[Path], backend: str = "lammps") -> dict:
    """name -> sha256 of every template a run rendering from `tdir` (over the shipped ones)
    loads."""
    from orchestrator.scene.fingerprint import template_file_shas

    return {f"{backend}/{name}": sha for name, sha in template_file_shas(backend, tdir).items()}


def _done(run_dir: Path, scene: S.Scene, tdir: Optional[Path] = None) -> Optional[dict]:
    """result.json of a complete run (any status: a failed rung is not rerun) of this scene rendered
    from these templates, else None.

    Compared by content (the scene's fields and the sha256 of every template spec.json lists), not
    by spec_hash, so that a run stays valid when only the way hashes are formed changes."""
    sf = run_dir / "spec.json"
    res = read_result(run_dir)
    if res is None or not sf.exists():
        return None
    try:
        spec_doc = json.loads(sf.read_text())
    except (OSError, json.JSONDecodeError):
        return None
    if _scene_key(spec_doc.get("scene", {})) != _scene_key(S.scene_dict(scene)):
        return None
    now = template_shas(tdir)
    used = {x["name"]: x.get("sha256") for x in spec_doc.get("templates", [])}
    if any(now.get(name) != sha for name, sha in used.items()):
        return None
    return res.to_dict()


def snapshot_templates(out: Path) -> Path:
    """OUT/templates: a copy of the shipped templates made when the ladder first runs; every run of
    the ladder renders from it, so that edits to the shipped templates during a long benchmark do
    not mix template versions (ladder.md names its fingerprint and the shipped one)."""
    from orchestrator.decks.render import shipped_dir

    dst = Path(out) / "templates"
    if not dst.is_dir():
        tmp = Path(out) / f".templates-{uuid.uuid4().hex[:8]}"
        shutil.copytree(
            shipped_dir(), tmp, ignore=shutil.ignore_patterns("__pycache__", "*.py", "*.pyc")
        )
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
        raise RuntimeError(
            f"rung {rung.id} seed {seed} sinks on the bed of rung {src.id}, which has not run"
        )
    d = Path(cfg.out) / "beds" / res["bed_key"]
    if not (d / "bed.json").exists():
        raise RuntimeError(
            f"bed {res['bed_key']} of rung {src.id} seed {seed} is not in {d.parent}"
        )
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
        cache = _bed_cache_of(ladder, rung, seed, cfg, scene)
        _log(cfg, f"run {rung.id} seed {seed} (bed {rung.bed})")
        if rdir.exists():
            shutil.rmtree(rdir)
        rdir.mkdir(parents=True)
        opts = RunOptions(
            run_dir=rdir,
            np_ranks=rung.np,
            threads=rung.threads,
            bed_cache=cache,
            progress=False,
            label=f"{rung.id} s{seed}",
        )
        res = run_scene(S.Target.of(scene, "lammps", cfg.templates), opts).to_dict()
        _write_bench_json(rdir, load0, t0, 1 if alone else cfg.jobs)
        _log(
            cfg,
            f"  -> {res.get('status')} z_sink {res.get('z_sink_m')} t_sink {res.get('t_sink_s')} "
            f"loop {res.get('loop_s')}",
        )
    return record_of(ladder, rung, seed, cfg.out, res)


def _bed_cache_of(ladder: Ladder, rung: Rung, seed: int, cfg: BenchConfig, scene) -> Path:
    """The bed cache a rung's run packs into (own beds) or finds its source rung's bed in (an alias
    under beds-paired, replaced when it points at another bed)."""
    if rung.bed == "own":
        return Path(cfg.out) / "beds"
    src = source_bed_dir(ladder, rung, seed, cfg)
    cache = Path(cfg.out) / "beds-paired"
    key = S.Target.of(scene, "lammps", cfg.templates).bed_key
    if (cache / key / "bed.json").exists():
        old = (
            json.loads(_aliases_file(cfg.out).read_text()).get(key)
            if _aliases_file(cfg.out).exists()
            else None
        )
        if old != src.name:  # an alias to another bed (a source run was redone): replace it
            shutil.rmtree(cache / key)
    _alias_bed(src, cache, key)
    _record_alias(cfg.out, key, src.name)
    return cache


def _write_bench_json(rdir: Path, load0: float, t0: float, jobs: int) -> None:
    """bench.json of a run: the load average at start and end, start time, elapsed time, jobs."""
    (rdir / "bench.json").write_text(
        json.dumps(
            {
                "load1_start": load0,
                "load1_end": os.getloadavg()[0],
                "started": t0,
                "elapsed_s": time.time() - t0,
                "jobs": jobs,
            }
        )
    )


def own_bed_cost(ladder: Ladder, rung: Rung, cfg: BenchConfig, seed: int = 1) -> dict:
    """Pack (or reuse) seed `seed`'s bed at this rung's own setting: its cost and packing."""
    from orchestrator.run.beds import ensure_bed

    scene = rung.scene(ladder.source, seed)
    cache = Path(cfg.out) / "beds"
    target = S.Target.of(scene, "lammps", cfg.templates)
    if not (cache / target.bed_key / "bed.json").exists():
        _log(cfg, f"pack the own bed of {rung.id} seed {seed}")
    info = ensure_bed(target, cache_dir=cache, np_ranks=1)
    return _bed_cost_record(rung, seed, Path(info.path))


def _run_concurrent(ladder: Ladder, rung: Rung, cfg: BenchConfig) -> list[dict]:
    """The seeds of a concurrency rung in batches of `rung.concurrent`, started together."""
    recs = []
    seeds = list(rung.seeds)
    for i in range(0, len(seeds), rung.concurrent):
        batch = seeds[i : i + rung.concurrent]
        todo = [
            s
            for s in batch
            if _done(run_dir_of(cfg.out, rung, s), rung.scene(ladder.source, s), cfg.templates)
            is None
        ]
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
            got = [
                record_of(
                    ladder, rung, s, cfg.out, read_result(run_dir_of(cfg.out, rung, s)).to_dict()
                )
                for s in batch
            ]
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
    """Run every rung: first the rungs whose beds others sink on, then the rest in ladder order,
    then the own-bed cost of each paired rung (seed 1), concurrency rungs last and alone."""
    check_ladder(ladder)
    plan = plan_of(ladder, cfg.only)
    if cfg.dry_run:
        for r in plan:
            print(
                f"{r.id:18s} group={r.group:10s} bed={r.bed:10s} ref={r.ref:12s} seeds={r.seeds} "
                f"np={r.np} "
                f"threads={r.threads} concurrent={r.concurrent} g_eff={r.g_eff} sets={dict(r.sets)}"
            )
        return [], []
    records, beds = [], []
    serial = [r for r in plan if r.concurrent == 1 and r.np == 1 and r.threads == 1]
    sources = {r.bed for r in plan if r.bed != "own"}
    for batch in (
        [(r, s) for r in serial if r.id in sources for s in r.seeds],  # beds others sink on
        [(r, s) for r in serial if r.id not in sources for s in r.seeds],
    ):  # ladder order
        if cfg.jobs <= 1:
            records += [run_one(ladder, r, s, cfg, alone=True) for r, s in batch]
        else:
            with cf.ThreadPoolExecutor(cfg.jobs) as ex:
                records += list(ex.map(lambda rs: run_one(ladder, rs[0], rs[1], cfg), batch))
    for r in plan:  # MPI ranks and OpenMP threads use the cores themselves: one run at a time
        if r.concurrent == 1 and (r.np > 1 or r.threads > 1):
            records += [run_one(ladder, r, s, cfg, alone=True) for s in r.seeds]
    for r in plan:
        if r.bed != "own" and r.np == 1 and r.threads == 1 and r.concurrent == 1:
            beds.append(own_bed_cost(ladder, r, cfg, seed=r.seeds[0]))
    for r in plan:
        if r.concurrent > 1:
            records += _run_concurrent(ladder, r, cfg)
    return records, beds
