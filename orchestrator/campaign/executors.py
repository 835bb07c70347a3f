"""Executors of a campaign's runs: local (threads supervising engine child processes) or Parsl.

Beds are packed first (each unique bed once, in parallel), then the runs. A run is claimed by
taking its lock file without waiting; a run another process holds is skipped, a run with a
result is skipped, so two campaign processes on one folder never run the same run twice.
One failing run never stops the others: its result.json records the failure.

SIGTERM or SIGINT to the campaign process (``engines.STOP``) stops the runs in flight (each
records status "interrupted" with its resume point) and starts no new one; the campaign started
again continues them. A run records where it runs (host, pid, Slurm job id) in running.json
while it runs; `sinkdem status` shows it.
"""
from __future__ import annotations

import os
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from pathlib import Path
from typing import Optional

from filelock import Timeout

from orchestrator import scene as S
from orchestrator.run.beds import ensure_bed
from orchestrator.campaign.model import (Campaign, RunEntry, bed_cache_dir, campaign_presence, run_dir, run_lock, run_state,
                       running_info, unmark_queued)
from orchestrator.engines.process import STOP
from orchestrator.core.errors import Interrupted, SinkdemError
from orchestrator.campaign.estimate import estimate_scene
from orchestrator.run.progress import Board, Progress, ThermoWatcher
from orchestrator.run.runner import RunOptions, expected_bed_steps, run_scene


def execute_run(scene_data: dict, cdir: str, run_id: str, backend: str, np_ranks: int,
                templates: Optional[str], label: str, progress_sink=None) -> dict:
    """Claim and run one run of a campaign (also the Parsl app body: plain arguments only)."""
    cdir_p = Path(cdir)
    lock = run_lock(cdir_p, run_id)
    try:
        lock.acquire(timeout=0)
    except Timeout:
        return {"run_id": run_id, "skipped": "running in another process"}
    try:
        unmark_queued(cdir_p, run_id)
        if run_state(cdir_p, run_id) == "done":
            return {"run_id": run_id, "skipped": "done"}
        if STOP.is_set():  # the campaign is being stopped: start nothing new
            return {"run_id": run_id, "skipped": "interrupted before it started"}
        scene = S.validate_scene(scene_data)
        rdir = run_dir(cdir_p, run_id)
        rdir.mkdir(parents=True, exist_ok=True)
        where = running_info()
        with open(rdir / "attempts.log", "a") as fh:  # one line per start: audits "never run twice"
            slurm = f" slurm job {where['slurm_job_id']}" if where.get("slurm_job_id") else ""
            fh.write(f"{time.time():.3f} pid {os.getpid()} start{slurm}\n")
        from orchestrator.run.runner import write_json_atomic
        write_json_atomic(rdir / "running.json", where)
        opts = RunOptions(backend=backend, np_ranks=np_ranks, templates_dir=Path(templates) if templates else None,
                          bed_cache=bed_cache_dir(cdir_p), progress=progress_sink is not None, label=label,
                          progress_sink=progress_sink)
        old = rdir / "result.json"
        if old.exists():  # a failed result from an earlier attempt: keep it beside the retry
            old.replace(rdir / "result.previous.json")
        try:
            result = run_scene(scene, rdir, opts)
        finally:
            (rdir / "running.json").unlink(missing_ok=True)
        return {"run_id": run_id, "status": result["status"], "error": result.get("error"),
                "message": result.get("message")}
    finally:
        lock.release()


def _pack_beds(c: Campaign, cdir: Path, todo: list[RunEntry], jobs: int, board: Board) -> dict:
    """Pack every bed the pending runs need, once each; returns key -> error message for failures."""
    beds = {}
    for r in todo:
        beds.setdefault(S.bed_key(r.scene, c.backend, c.templates), r.scene)
    errors = {}

    def pack(key, scene):
        label = f"bed {key[:8]}"
        bar = Progress(enabled=board.enabled, label=label, sink=board.run_update)
        watch = ThermoWatcher(bar, phase="bed", x_column="Step", x_total=expected_bed_steps(scene, c.backend))
        try:
            ensure_bed(scene, backend=c.backend, cache_dir=bed_cache_dir(cdir), np_ranks=c.np_ranks,
                       templates_dir=c.templates, on_log=watch.feed,
                       on_attempt=lambda n, mu: watch.restart(f"bed#{n}" if n > 1 else "bed"))
        except Interrupted as exc:  # each of its runs records "interrupted" (its bed stage stops at once)
            errors[key] = str(exc)
        except SinkdemError as exc:
            errors[key] = str(exc)
        finally:
            bar.close()

    with ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        list(pool.map(lambda kv: pack(*kv), beds.items()))
    return errors


def run_local(c: Campaign, cdir: Path, todo: list[RunEntry], jobs: int, board: Board) -> list[dict]:
    _pack_beds(c, cdir, todo, jobs, board)  # a bed failure is recorded by each of its runs
    outs = []
    with ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        futs = {}
        for r in todo:
            label = _label(r)
            fut = pool.submit(execute_run, S.scene_dict(r.scene), str(cdir), r.run_id, c.backend, c.np_ranks,
                              str(c.templates) if c.templates else None, label, board.run_update)
            futs[fut] = (r, label)
        for fut in as_completed(futs):
            r, label = futs[fut]
            try:
                out = fut.result()
            except Exception as exc:  # a bug or a disk error in one run must not stop the others
                out = {"run_id": r.run_id, "status": "failed", "error": f"{type(exc).__name__}: {exc}"}
            outs.append(out)
            board.finished(label, out.get("status") in ("ok", "reached_floor") or "skipped" in out,
                           estimate_scene(r.scene, c.backend).sink_wall_s)
    return outs


def _label(r: RunEntry) -> str:
    return r.run_id[:8] + " " + " ".join(f"{k.split('.')[-1]}={v}" for k, v in r.sweep.items())


def run_campaign_runs(c: Campaign, cdir: Path, *, jobs: int, executor: str, progress: bool) -> list[dict]:
    todo = [r for r in c.runs if run_state(cdir, r.run_id) in ("pending", "failed", "interrupted", "queued")]
    est = sum(estimate_scene(r.scene, c.backend).sink_wall_s for r in todo)
    board = Board(len(todo), est, jobs, enabled=progress)
    if not todo:
        return []
    with campaign_presence(cdir):
        if executor == "parsl":
            from orchestrator.campaign.parsl_executor import run_parsl
            return run_parsl(c, cdir, todo, jobs, board)
        return run_local(c, cdir, todo, jobs, board)
