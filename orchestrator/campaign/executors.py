"""Executors of a campaign's runs: local (campaign/local.py: threads supervising engine child
processes) or Parsl (campaign/parsl_executor.py); what both share is in campaign/claim.py.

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

from pathlib import Path

from orchestrator.campaign.local import run_local
from orchestrator.campaign.folder import campaign_presence, fails_again_if_rerun, run_state
from orchestrator.campaign.model import Campaign
from orchestrator.run.progress import Board


def runs_to_run(c: Campaign, cdir: Path, retry_failed: bool = False) -> list:
    """The runs a campaign (started again) runs: pending, queued, interrupted, and failed ones
    unless their failure repeats with the same inputs (a blow-up guard, the time limit...:
    fails_again), which only --retry-failed runs again."""
    todo = []
    for r in c.runs:
        state = run_state(cdir, r.run_id)
        if state in ("pending", "interrupted", "queued") or (
            state == "failed" and (retry_failed or not fails_again_if_rerun(cdir, r.run_id))
        ):
            todo.append(r)
    return todo


def run_campaign_runs(
    c: Campaign, cdir: Path, *, jobs: int, executor: str, progress: bool, retry_failed: bool = False
) -> list[dict]:
    todo = runs_to_run(c, cdir, retry_failed)
    est = sum(r.estimate.sink_wall_s for r in todo)
    board = Board(len(todo), est, jobs, enabled=progress)
    if not todo:
        return []
    with campaign_presence(cdir):
        if executor == "parsl":
            from orchestrator.campaign.parsl_executor import run_parsl

            return run_parsl(c, cdir, todo, jobs, board)
        return run_local(c, cdir, todo, jobs, board)
