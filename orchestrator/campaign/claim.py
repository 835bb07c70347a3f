"""What the executors share: claiming and running one run of a campaign (the body of a local thread
and of a Parsl app alike), the beds the pending runs need, and whether an executor's answer counts
as done.
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from filelock import Timeout

from orchestrator import scene as S
from orchestrator.campaign.folder import (
    bed_cache_dir,
    run_dir,
    run_lock,
    run_state,
    running_info,
    unmark_queued,
)
from orchestrator.campaign.model import Campaign, RunEntry
from orchestrator.core.errors import RenderError
from orchestrator.core.io import naming, write_json_atomic
from orchestrator.engines.process import STOP
from orchestrator.run.result import is_finished
from orchestrator.run.runner import RunOptions, check_target, run_scene


def execute_run(
    target_json: str, cdir: str, run_id: str, np_ranks: int, label: str, progress_sink=None
) -> dict:
    """Claim and run one run of a campaign (also the Parsl app body: plain arguments only): its
    Target as the campaign formed it (Target.to_json), rebuilt from that and nothing else."""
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
        target = S.Target.from_json(target_json)
        rdir = run_dir(cdir_p, run_id)
        rdir.mkdir(parents=True, exist_ok=True)
        where = running_info()
        # one line per start: audits "never run twice"
        with naming(rdir / "attempts.log"), open(rdir / "attempts.log", "a") as fh:
            slurm = f" slurm job {where['slurm_job_id']}" if where.get("slurm_job_id") else ""
            fh.write(f"{time.time():.3f} pid {os.getpid()} start{slurm}\n")
        write_json_atomic(rdir / "running.json", where)
        opts = RunOptions(
            run_dir=rdir,
            np_ranks=np_ranks,
            bed_cache=bed_cache_dir(cdir_p),
            progress=progress_sink is not None,
            label=label,
            progress_sink=progress_sink,
        )
        old = rdir / "result.json"
        if old.exists():  # a failed result from an earlier attempt: keep it beside the retry
            old.replace(rdir / "result.previous.json")
        try:
            result = run_scene(target, opts)
        finally:
            (rdir / "running.json").unlink(missing_ok=True)
        return {
            "run_id": run_id,
            "status": result.status.value,
            "error": result.error,
            "message": result.message,
        }
    finally:
        lock.release()


def check_runs(c: Campaign) -> None:
    """Every run's decks rendered before the campaign folder is created or changed (run.runner.
    check_target): a --templates folder with a bad include or a syntax error, a template that
    refuses a run, what the backend cannot do raise RenderError (exit 2), naming the run."""
    for i, r in enumerate(c.runs):
        try:
            check_target(c.target(r))
        except RenderError as exc:
            sweep = ", ".join(f"{k}={v}" for k, v in r.sweep.items())
            raise RenderError(f"run {i + 1} of the sweep ({sweep}): {exc}") from None


def beds_needed(c: Campaign, todo: list[RunEntry]) -> dict:
    """bed key -> the target of a run that needs it, one entry per distinct bed of the pending
    runs."""
    beds = {}
    for r in todo:
        t = c.target(r)
        if t.bed_packer is not None:  # a bed given by key or folder is not packed here
            beds.setdefault(t.bed_key, t.bed_packer)
    return beds


def counts_as_done(out: dict) -> bool:
    """An executor's answer for one run: finished now, or skipped (done already, or elsewhere)."""
    return is_finished(out.get("status")) or "skipped" in out


def ran_to_the_end(out: dict) -> bool:
    """False for a run a stopping campaign interrupted or never started (not done, not failed)."""
    return out.get("skipped") in (None, "done") and out.get("status") != "interrupted"
