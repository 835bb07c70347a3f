"""The scheduler's signals: SIGTERM (what Slurm sends at walltime and on scancel, what `timeout`
sends) during the bed packing and again during the sink leaves result.json with status
"interrupted", the stage and the resume point, exit code 3, no temporary folder in the bed cache
and no engine; the same command again continues from there and ends ok."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from helpers import SINKDEM

pytestmark = pytest.mark.engine

ARGS = [
    "run",
    "ci",
    "--g-eff",
    "jupiter",
    "--set",
    "output.checkpoint_interval_s=0.02",
    "--no-progress",
]


def _start(out: Path, env: dict) -> subprocess.Popen:
    return subprocess.Popen(
        SINKDEM + ARGS + ["-o", str(out)],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _wait_for(cond, what: str, timeout: float = 300):
    deadline = time.time() + timeout
    while time.time() < deadline:
        got = cond()
        if got:
            return got
        time.sleep(0.1)
    pytest.fail(f"never reached: {what}")


def _engine_pids(under: Path) -> list[int]:
    """Engines (orchestrator.engines.lammps.worker processes) whose working folder is `under` or
    inside it. The worker is started with the deck's bare name in its run folder, so the folder
    is found from /proc/PID/cwd, not from the command line."""
    pids = []
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            args = (proc / "cmdline").read_bytes().replace(b"\0", b" ").decode()
            cwd = Path(os.readlink(proc / "cwd"))
        except OSError:  # the process ended while being looked at, or is not ours to read
            continue
        if "orchestrator.engines.lammps.worker" in args and cwd.is_relative_to(under):
            pids.append(int(proc.name))
    return pids


def test_engine_pids_finds_a_worker_in_its_folder(tmp_path):
    """The orphan check below can fail: a process named like the engine worker, running in a
    folder of the cache, is found; once it has ended it is not."""
    folder = tmp_path / "beds" / ".abc.tmp-1"
    folder.mkdir(parents=True)
    # this interpreter, not `python3` from PATH: a pyenv shim is a shell script whose child
    # python, with the same command line, outlives a kill of the shim
    fake = subprocess.Popen(
        [sys.executable, "-c", "import time; time.sleep(60)", "orchestrator.engines.lammps.worker"],
        cwd=folder,
    )
    try:
        _wait_for(lambda: fake.pid in _engine_pids(tmp_path / "beds"), "the worker seen", 60)
        assert _engine_pids(tmp_path / "beds") == [fake.pid]
        assert not _engine_pids(tmp_path / "elsewhere")
    finally:
        fake.kill()
        fake.wait()
    assert not _engine_pids(tmp_path / "beds")


def _term(proc: subprocess.Popen) -> tuple[int, str]:
    proc.send_signal(signal.SIGTERM)  # to sinkdem only, as `timeout` does
    _, err = proc.communicate(timeout=60)
    return proc.returncode, err


def test_sigterm_in_bed_then_in_sink_then_resume(tmp_path):
    env = {
        **os.environ,
        "SINKDEM_CACHE": str(tmp_path / "cache"),
    }  # a fresh cache: the bed is packed here
    beds = tmp_path / "cache" / "beds"
    out = tmp_path / "run"
    # ---- 1: SIGTERM while the bed is being packed
    proc = _start(out, env)
    _wait_for(
        lambda: any(
            (d / "log.bed").exists() and (d / "log.bed").stat().st_size > 2000
            for d in beds.glob(".*.tmp-*")
        ),
        "bed packing under way",
    )
    rc, err = _term(proc)
    assert rc == 3, err
    res = json.loads((out / "result.json").read_text())
    assert res["status"] == "interrupted" and res["stage"] == "bed" and res["signal"] == "SIGTERM"
    assert res["resume"]["stage"] == "bed" and "packing starts again" in res["resume"]["from"]
    assert "interrupted" in err and "run it again" in err
    assert not list(beds.glob(".*.tmp-*")), "the bed's temporary folder was left in the cache"
    assert not list(beds.glob("*/bed.json")), "an interrupted bed must not be in the cache"
    assert not _engine_pids(beds), "an engine outlived sinkdem"
    # ---- 2: again: the bed is packed, then SIGTERM during the sink, after a restart point
    proc = _start(out, env)
    _wait_for(lambda: list(out.glob("sink.restart.*")), "a restart point of the sink")
    rc, err = _term(proc)
    assert rc == 3, err
    res = json.loads((out / "result.json").read_text())
    assert res["status"] == "interrupted" and res["stage"] == "sink"
    restarts = sorted(int(p.name.rsplit(".", 1)[1]) for p in out.glob("sink.restart.*"))
    assert res["resume"]["from_step"] == restarts[-1] > 0
    assert res["resume"]["restart_file"] == f"sink.restart.{restarts[-1]}"
    assert len(list(beds.glob("*/bed.json"))) == 1 and not list(beds.glob(".*.tmp-*"))
    size = (out / "traj.raw").stat().st_size
    time.sleep(1.0)
    assert (out / "traj.raw").stat().st_size == size, "the engine still writes after sinkdem exited"
    assert not _engine_pids(tmp_path), "an engine outlived sinkdem"
    # ---- 3: the same command continues from the restart point and ends ok
    again = subprocess.run(
        SINKDEM + ARGS + ["-o", str(out), "--json"],
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert again.returncode == 0, again.stderr
    final = json.loads(again.stdout)
    assert final["status"] == "ok" and final["resumed_from_step"] == restarts[-1]
    assert final["bed_reused"] is True
    assert json.loads((out / "result.json").read_text())["status"] == "ok"
