"""The state of a campaign folder on disk: run folders, locks, queued markers, the campaign's
presence lock and the status table; derived from the files alone, so that running the campaign
again runs only what is not done (campaign/model.py has the layout of the folder).
"""

from __future__ import annotations

import fcntl
import json
import os
import shutil
import socket
import subprocess
import time
from contextlib import contextmanager
from pathlib import Path

from filelock import FileLock, Timeout

from orchestrator.core.errors import SpecError
from orchestrator.run.result import RunStatus, fails_again, is_finished, read_result, result_problem


def run_dir(cdir: Path, run_id: str) -> Path:
    return Path(cdir) / "runs" / run_id


def bed_cache_dir(cdir: Path) -> Path:
    """Beds of a campaign: $SINKDEM_CACHE/beds when set (shared across campaigns), else
    CAMPAIGN_DIR/beds."""
    env = os.environ.get("SINKDEM_CACHE")
    return Path(env) / "beds" if env else Path(cdir) / "beds"


def run_lock(cdir: Path, run_id: str) -> FileLock:
    (Path(cdir) / "runs").mkdir(parents=True, exist_ok=True)
    return FileLock(str(Path(cdir) / "runs" / f"{run_id}.lock"))


STATES = ("done", "running", "queued", "interrupted", "failed", "pending")


def fails_again_if_rerun(cdir: Path, run_id: str) -> bool:
    """A failed run whose result says the same inputs fail the same way (run.result.fails_again):
    `sinkdem campaign` again leaves it unless --retry-failed."""
    res = read_result(run_dir(cdir, run_id))
    return res is not None and fails_again(res.to_dict())


def run_state(cdir: Path, run_id: str) -> str:
    """done | failed | interrupted | running | queued | pending, from the files alone.

    A result.json says done (ok, reached_floor), interrupted (a signal or a cancelled Slurm step:
    the campaign started again continues it) or failed; without one a run is running while a
    process holds its lock, queued while it is submitted and a campaign process is alive, else
    pending."""
    if (run_dir(cdir, run_id) / "result.json").exists():
        res = read_result(run_dir(cdir, run_id))  # unreadable: failed
        status = res.status if res is not None else None
        return (
            "done"
            if is_finished(status)
            else "interrupted"
            if status is RunStatus.interrupted
            else "failed"
        )
    if (Path(cdir) / "runs" / f"{run_id}.lock").exists():
        lock = run_lock(cdir, run_id)
        try:
            lock.acquire(timeout=0)
        except Timeout:
            return "running"
        lock.release()
    if queued_marker(cdir, run_id).exists() and campaign_alive(cdir):
        return "queued"
    return "pending"


def queued_marker(cdir: Path, run_id: str) -> Path:
    return Path(cdir) / "runs" / f"{run_id}.queued"


def mark_queued(cdir: Path, run_id: str, executor: str) -> None:
    from orchestrator.core.io import write_json_atomic

    (Path(cdir) / "runs").mkdir(parents=True, exist_ok=True)
    write_json_atomic(queued_marker(cdir, run_id), {"executor": executor, "submitted": time.time()})


def unmark_queued(cdir: Path, run_id: str) -> None:
    try:
        queued_marker(cdir, run_id).unlink()
    except FileNotFoundError:
        pass


@contextmanager
def campaign_presence(cdir: Path):
    """Held by a campaign process while it works on the folder (a shared POSIX lock: several
    processes at once; `campaign_alive` tests it from any process, on any node)."""
    Path(cdir).mkdir(parents=True, exist_ok=True)
    fh = open(Path(cdir) / "campaign.lock", "a+")
    try:
        fcntl.lockf(fh, fcntl.LOCK_SH)
        yield
    finally:
        fh.close()


def campaign_alive(cdir: Path) -> bool:
    p = Path(cdir) / "campaign.lock"
    if not p.exists():
        return False
    with open(p, "a+") as fh:
        try:
            fcntl.lockf(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            return True
        fcntl.lockf(fh, fcntl.LOCK_UN)
        return False


def running_info() -> dict:
    """Where this process runs: host, pid and the Slurm job it is part of (empty outside Slurm)."""
    env = os.environ
    info = {"host": socket.gethostname(), "pid": os.getpid(), "started": time.time()}
    if env.get("SLURM_JOB_ID"):
        info.update(
            {
                "slurm_job_id": env["SLURM_JOB_ID"],
                "slurm_job_name": env.get("SLURM_JOB_NAME"),
                "slurm_nodelist": env.get("SLURM_JOB_NODELIST") or env.get("SLURM_NODELIST"),
            }
        )
    return info


def slurm_steps() -> dict:
    """Slurm job steps of this cluster by name (sinkdem names an engine step sinkdem-<run id>-...):
    {name: step id}; empty when squeue is absent or fails."""
    squeue = shutil.which("squeue")
    if squeue is None:
        return {}
    try:
        out = subprocess.run(
            [squeue, "-h", "-s", "-o", "%i %j"], capture_output=True, text=True, timeout=10
        ).stdout
    except (OSError, subprocess.SubprocessError):
        return {}
    return {ln.split()[1]: ln.split()[0] for ln in out.splitlines() if len(ln.split()) == 2}


def _read_campaign_doc(cdir: Path) -> dict:
    """campaign.json of a campaign folder; SpecError if the folder has none."""
    meta = cdir / "campaign.json"
    if not meta.exists():
        raise SpecError(
            f"{cdir}: not a campaign folder (no campaign.json); valid: a folder written by "
            "`sinkdem campaign`",
            path="CAMPAIGN_DIR",
            value=str(cdir),
            valid="campaign folder",
        )
    return json.loads(meta.read_text())


def _where_running(cdir: Path, run_id: str, steps: dict | None) -> tuple[dict, dict | None]:
    """Host, pid, Slurm job (and step) of a running run from its running.json; the Slurm steps
    are looked up once (steps: None until then) and handed back for the next run."""
    try:
        info = json.loads((run_dir(cdir, run_id) / "running.json").read_text())
    except (OSError, json.JSONDecodeError):
        info = {}
    row = {k: info.get(k) for k in ("host", "pid", "slurm_job_id")}
    if info.get("slurm_job_id"):
        steps = slurm_steps() if steps is None else steps
        row["slurm_step_id"] = next(
            (sid for name, sid in steps.items() if name.startswith(f"sinkdem-{run_id[:24]}-")),
            None,
        )
    return row, steps


def _why_failed(cdir: Path, run_id: str) -> dict:
    """Stage and error of a failed or interrupted run (its result.json, or why it is unreadable)."""
    res = read_result(run_dir(cdir, run_id))
    if res is not None:
        return {"stage": res.stage, "error": res.error or res.message}
    return {"stage": None, "error": unreadable_result(run_dir(cdir, run_id))}


def campaign_status(cdir: Path) -> dict:
    """The state of every run of a campaign folder, counted by state, from the files alone."""
    cdir = Path(cdir)
    doc = _read_campaign_doc(cdir)
    counts = {k: 0 for k in STATES}
    per_run = []
    steps = None
    for r in doc["runs"]:
        st = run_state(cdir, r["run_id"])
        counts[st] += 1
        row = {
            "run_id": r["run_id"],
            "state": st,
            **{f"sweep.{k}": v for k, v in r["sweep"].items()},
        }
        if st == "running":
            where, steps = _where_running(cdir, r["run_id"], steps)
            row.update(where)
        elif st in ("failed", "interrupted"):
            row.update(_why_failed(cdir, r["run_id"]))
        per_run.append(row)
    earlier = [
        rid for rid in doc.get("runs_not_in_this_version", []) if run_state(cdir, rid) == "done"
    ]
    return {
        "campaign": doc["name"],
        "total": len(doc["runs"]),
        **counts,
        "runs": per_run,
        "earlier_done": earlier,
    }


def unreadable_result(rdir: Path) -> str:
    """What `status` says of a run whose result.json cannot be read (half-written, not a result):
    a failed run, which the campaign started again runs again (the file kept as
    result.previous.json)."""
    f = Path(rdir) / "result.json"
    return f"result.json unreadable: {result_problem(rdir)}; the run will be redone ({f})"
