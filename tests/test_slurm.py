"""Campaigns on a real Slurm: a one-node cluster on this machine (.ci/slurm-cluster), started here
when it is not running and stopped after. The Parsl configuration is examples/slurm.py, the file
docs/cluster.md shows (test_docs_show_the_tested_slurm_config checks they are the same text).

Run with `CI=1 pytest -m slurm`; outside CI the tests skip when Slurm is not installed."""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import time
from pathlib import Path

import pytest

from orchestrator.campaign.model import campaign_status

from helpers import ROOT, SINKDEM, sinkdem

CLUSTER = ROOT / ".ci" / "slurm-cluster"
CONFIG = ROOT / "examples" / "slurm.py"


def _squeue_ids() -> set[str]:
    out = subprocess.run(["squeue", "-h", "-o", "%i"], capture_output=True, text=True).stdout
    return set(out.split())


@pytest.fixture(scope="module")
def slurm(tmp_path_factory):
    """The one-node cluster, started if needed (stopped after if started here); yields the env for
    sinkdem under it: examples/slurm.py sized for this node, a bed cache for the module."""
    missing = [x for x in ("slurmctld", "slurmd", "munged", "sbatch") if shutil.which(x) is None]
    why = (
        f"Slurm not installed ({', '.join(missing)} missing: apt-get install slurm-wlm munge)"
        if missing
        else "a one-node Slurm needs root"
        if os.geteuid() != 0
        else None
    )
    if why:
        if os.environ.get("CI"):
            pytest.fail(f"CI=1: {why}")
        pytest.skip(why)
    start = subprocess.run([str(CLUSTER), "start"], capture_output=True, text=True, timeout=120)
    assert start.returncode == 0, start.stdout + start.stderr
    before = _squeue_ids()
    env = {
        **os.environ,
        "SINKDEM_CACHE": str(tmp_path_factory.mktemp("slurm-cache")),
        "SINKDEM_SLURM_INTERFACE": "lo",
        "SINKDEM_SLURM_CORES_PER_NODE": str(os.cpu_count()),
        "SINKDEM_SLURM_WALLTIME": "00:30:00",
    }
    yield env
    new = _squeue_ids() - before
    if new:
        subprocess.run(["scancel", *sorted(new)], capture_output=True)
    if start.stdout.strip() == "started":
        subprocess.run([str(CLUSTER), "stop"], capture_output=True, text=True, timeout=120)


def _campaign(tmp: Path, gs, jobs: int, np_ranks: int) -> Path:
    g = ", ".join(f'"{x}"' for x in gs)
    f = tmp / "c.toml"
    f.write_text(
        f'name = "slurm"\nscene = "ci"\n[set]\n"output.checkpoint_interval_s" = 0.02\n'
        f'[sweep]\ng_eff = [{g}]\n[executor]\nkind = "parsl"\njobs = {jobs}\nnp = {np_ranks}\n'
        f'[parsl]\nconfig = "{CONFIG}"\n'
    )
    return f


def _wait(cond, what: str, proc=None, timeout: float = 480):
    deadline = time.time() + timeout
    while time.time() < deadline:
        got = cond()
        if got:
            return got
        if proc is not None and proc.poll() is not None:
            pytest.fail(
                f"campaign ended (rc {proc.returncode}) before: {what}\n{proc.communicate()[1]}"
            )
        time.sleep(0.2)
    squeue = subprocess.run(["squeue", "-s"], capture_output=True, text=True).stdout
    if proc is not None:  # SIGTERM: the campaign stops its runs and cancels its blocks
        proc.terminate()
        proc.communicate(timeout=120)
    pytest.fail(f"never reached: {what}\nsqueue -s:\n{squeue}")


def _step_pids(step: str) -> list[int]:
    out = subprocess.run(["scontrol", "listpids", step], capture_output=True, text=True).stdout
    return [
        int(ln.split()[0]) for ln in out.splitlines()[1:] if ln.split() and ln.split()[0].isdigit()
    ]


pytestmark = [pytest.mark.slurm, pytest.mark.engine]


def test_campaign_on_slurm_scancel_resumes_node_kill_fails_status(slurm, tmp_path):
    """Three ci runs, two at once, each engine a job step of the Parsl block's job: the status shows
    queued / running (job and step id) / done; one run's step is scancelled mid-sink (interrupted,
    resumed from its restart point by the campaign started again), another's engine is killed on
    the node (failed with srun's message), the third finishes."""
    camp = _campaign(tmp_path, ["jupiter", "2g", "neptune"], jobs=2, np_ranks=1)
    out = tmp_path / "out"
    cmd = SINKDEM + [
        "campaign",
        str(camp),
        "-o",
        str(out),
        "--executor",
        "parsl",
        "--no-progress",
        "--no-report",
    ]
    proc = subprocess.Popen(
        cmd, env=slurm, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    seen: dict[str, set] = {"queued": set(), "running": set()}
    steps: dict[str, str] = {}

    def two_running_one_queued():
        st = campaign_status(out) if (out / "campaign.json").exists() else {"runs": []}
        for r in st["runs"]:
            if r["state"] in seen:
                seen[r["state"]].add(r["run_id"])
            if r["state"] == "running" and r.get("slurm_step_id"):
                assert r["slurm_job_id"] and r["slurm_step_id"].startswith(r["slurm_job_id"] + ".")
                steps[r["run_id"]] = r["slurm_step_id"]
        running = [
            r
            for r in st["runs"]
            if r["state"] == "running"
            and r.get("slurm_step_id")
            and (out / "runs" / r["run_id"] / "log.sink").exists()
        ]
        return running if len(running) == 2 and seen["queued"] else None

    running = _wait(
        two_running_one_queued, "two runs running as Slurm steps while the third is queued", proc
    )
    text = sinkdem("status", out, env=slurm).stdout
    assert re.search(r"running .* slurm job \d+ step \d+\.\d+", text) and " queued " in text, text
    cancel, kill = running[0], running[1]
    cdir, kdir = out / "runs" / cancel["run_id"], out / "runs" / kill["run_id"]
    _wait(lambda: list(cdir.glob("sink.restart.*")), "a restart point of the run to scancel", proc)
    subprocess.run(["scancel", cancel["slurm_step_id"]], check=True)
    pids = _step_pids(kill["slurm_step_id"])
    assert pids, f"no processes in step {kill['slurm_step_id']}"
    for pid in pids:  # the job step dies on the node: its engine is killed there
        os.kill(pid, signal.SIGKILL)
    _, err = proc.communicate(timeout=900)
    assert proc.returncode == 1, err
    rc_ = json.loads((cdir / "result.json").read_text())
    assert rc_["status"] == "interrupted" and rc_["stage"] == "sink", rc_
    assert "CANCELLED" in rc_["message"] and rc_["resume"]["from_step"] > 0
    rk = json.loads((kdir / "result.json").read_text())
    assert rk["status"] == "failed" and rk["stage"] == "sink" and "Killed" in rk["error"], rk
    st = campaign_status(out)
    assert (st["done"], st["failed"], st["interrupted"]) == (1, 1, 1), st
    third = next(r["run_id"] for r in st["runs"] if r["state"] == "done")
    assert third in seen["queued"] and third not in (cancel["run_id"], kill["run_id"])
    beds = list(Path(slurm["SINKDEM_CACHE"], "beds").glob("*/bed.json"))
    assert len(beds) == 1, "the three runs share one bed, packed once"
    text = sinkdem("status", out, env=slurm).stdout
    assert "interrupted" in text and "failed" in text and "Killed" in text, text
    # ---- the same campaign again: the interrupted run continues from its restart point
    again = subprocess.run(cmd, env=slurm, capture_output=True, text=True, timeout=900)
    assert again.returncode == 0, again.stderr + again.stdout
    res = json.loads((cdir / "result.json").read_text())
    assert res["status"] == "ok" and res["resumed_from_step"] == rc_["resume"]["from_step"]
    assert json.loads((kdir / "result.json").read_text())["status"] == "ok"
    assert json.loads((kdir / "result.previous.json").read_text())["status"] == "failed"
    st = campaign_status(out)
    assert st["done"] == 3 and all(r["state"] == "done" for r in st["runs"])
    assert all(
        " slurm job " in ln
        for d in out.glob("runs/*/")
        for ln in (d / "attempts.log").read_text().splitlines()
    )
    assert len(list(Path(slurm["SINKDEM_CACHE"], "beds").glob("*/bed.json"))) == 1
    assert not list(Path(slurm["SINKDEM_CACHE"], "beds").glob(".*.tmp-*"))


def test_sinkdem_run_in_a_batch_job_cancelled_like_at_walltime(slurm, tmp_path):
    """`scancel JOB` does what the walltime does (SIGTERM to every process of the job, SIGKILL after
    KillWait): the run records "interrupted" at its restart point and exits 3; run again, it ends
    ok."""
    out = tmp_path / "run"
    args = [
        "run",
        "ci",
        "--g-eff",
        "jupiter",
        "--set",
        "output.checkpoint_interval_s=0.02",
        "--no-progress",
        "-o",
        str(out),
    ]
    line = " ".join(SINKDEM + args)
    script = f"trap 'true' TERM\n{line}\necho $? > {tmp_path / 'rc'}\n"
    env = slurm  # the module's bed cache: the ci bed of the first test (one bed, not np-dependent)
    job = subprocess.run(
        ["sbatch", "--parsable", "-n", "1", "-o", str(tmp_path / "job.out"), "--wrap", script],
        env=env,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    _wait(lambda: list(out.glob("sink.restart.*")), "a restart point of the batch job's run")
    subprocess.run(["scancel", job], check=True)
    _wait(
        lambda: job not in _squeue_ids() and (tmp_path / "rc").exists(),
        "the cancelled job's end",
        timeout=90,
    )
    assert (tmp_path / "rc").read_text().strip() == "3", (tmp_path / "job.out").read_text()
    res = json.loads((out / "result.json").read_text())
    assert res["status"] == "interrupted" and res["stage"] == "sink", res
    assert res["resume"]["from_step"] > 0
    assert not list(Path(env["SINKDEM_CACHE"], "beds").glob(".*.tmp-*"))
    again = sinkdem(*args, "--json", env=env, timeout=900)
    assert again.returncode == 0, again.stderr
    assert json.loads(again.stdout)["resumed_from_step"] == res["resume"]["from_step"]


def test_campaign_run_with_two_mpi_ranks_through_the_allocation(slurm, tmp_path):
    """np = 2: the block asks Slurm for 2 tasks and the run's engine is one job step of 2 ranks
    (srun --mpi=pmi2 in the allocation, not mpiexec). Once the step has run its first part on 2
    ranks it is scancelled: the run is interrupted with np = 2 (the 2-rank sink itself is the same
    deck as --np 2 outside Slurm, tests/test_run_ci.py)."""
    camp = _campaign(tmp_path, ["jupiter"], jobs=1, np_ranks=2)
    out = tmp_path / "out"
    env = slurm  # the module's bed cache: the ci bed of the first test (one bed, not np-dependent)
    proc = subprocess.Popen(
        SINKDEM
        + [
            "campaign",
            str(camp),
            "-o",
            str(out),
            "--executor",
            "parsl",
            "--no-progress",
            "--no-report",
        ],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )

    def two_rank_step():
        out_ = subprocess.run(
            ["squeue", "-h", "-s", "-o", "%i %j"], capture_output=True, text=True
        ).stdout
        sid = next((ln.split()[0] for ln in out_.splitlines() if ln.endswith("-log.sink")), None)
        logs = list(out.glob("runs/*/log.sink"))
        if (
            sid is None
            or not logs
            or not re.search(r"^Loop time of \S+ on 2 procs", logs[0].read_text(), re.M)
        ):
            return None
        shown = subprocess.run(
            ["scontrol", "show", "step", sid], capture_output=True, text=True
        ).stdout
        return sid, shown

    sid, shown = _wait(two_rank_step, "the sink's job step running on 2 ranks", proc)
    assert re.search(r"\bTasks=2\b", shown), shown
    subprocess.run(["scancel", sid], check=True)
    _, err = proc.communicate(timeout=900)
    assert proc.returncode == 1, err
    (rdir,) = [d for d in (out / "runs").iterdir() if d.is_dir()]
    res = json.loads((rdir / "result.json").read_text())
    assert res["status"] == "interrupted" and res["cost"]["np"] == 2, res
    assert "CANCELLED" in res["message"], res
    assert "slurm job" in (rdir / "attempts.log").read_text()
    assert campaign_status(out)["interrupted"] == 1


def test_docs_show_the_tested_slurm_config():
    """docs/cluster.md shows examples/slurm.py verbatim: the configuration the tests above run."""
    doc = (ROOT / "docs" / "cluster.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", doc, re.S)
    assert CONFIG.read_text() in blocks, (
        "docs/cluster.md's Slurm configuration differs from examples/slurm.py"
    )
