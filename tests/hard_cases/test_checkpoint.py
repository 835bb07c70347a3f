"""Checkpoints: a run killed with SIGKILL continues from its last restart point and matches an
uninterrupted run (same engine build, same ranks)."""

from __future__ import annotations

import glob
import json
import os
import signal
import subprocess
import time

import numpy as np
import pytest

from helpers import SINKDEM, sinkdem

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


def test_sigkill_then_resume_matches_an_uninterrupted_run(tmp_path):
    a, b = tmp_path / "A", tmp_path / "B"
    ref = sinkdem(*ARGS, "--json", "-o", a, timeout=600)
    assert ref.returncode == 0, ref.stderr
    proc = subprocess.Popen(
        SINKDEM + ARGS + ["-o", str(b)],
        start_new_session=True,
        env=os.environ.copy(),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.time() + 300
    while time.time() < deadline and len(glob.glob(str(b / "sink.restart.*"))) < 2:
        time.sleep(0.1)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    size = (b / "traj.raw").stat().st_size
    time.sleep(
        1.5
    )  # the engine died with the orchestrator: nothing writes into the folder any more
    assert (b / "traj.raw").stat().st_size == size, "an orphaned engine is still running"
    restarts = sorted(int(p.rsplit(".", 1)[1]) for p in glob.glob(str(b / "sink.restart.*")))
    assert restarts, "no restart point was written before the kill"
    assert not (b / "result.json").exists()
    again = sinkdem(*ARGS, "--json", "-o", b, timeout=600)
    assert again.returncode == 0, again.stderr
    ra, rb = json.loads(ref.stdout), json.loads(again.stdout)
    assert rb["status"] == "ok" and rb["resumed_from_step"] in restarts
    assert (
        json.loads((b / "spec.json").read_text())["resumed"][0]["from_step"]
        == rb["resumed_from_step"]
    )
    # before the restart point the two runs are the same run, bit for bit
    ta, tb = np.loadtxt(a / "traj.raw"), np.loadtxt(b / "traj.raw")
    step = rb["resumed_from_step"]
    pre_a, pre_b = ta[ta[:, 0] <= step], tb[tb[:, 0] <= step]
    assert len(pre_a) == len(pre_b) > 10 and np.array_equal(pre_a, pre_b)
    assert len(np.unique(tb[:, 0])) == len(tb), "rows after the restart point were written twice"
    # just after it the restored state differs only by round-off (1e-9 m in 10 outputs) ...
    post_a, post_b = ta[ta[:, 0] > step][:10], tb[tb[:, 0] > step][:10]
    assert np.max(np.abs(post_a[:, 2] - post_b[:, 2])) < 1e-9
    # ... which then grows chaotically, as between any two runs of a granular flow; tolerances:
    # 5 % in z_sink and 15 % in t_sink (the scatter of this 750-bead scene is larger still)
    assert rb["z_sink_m"] == pytest.approx(ra["z_sink_m"], rel=0.05)
    assert rb["t_sink_s"] == pytest.approx(ra["t_sink_s"], rel=0.15)
    assert not list(b.glob("sink.restart.*")), "restart points are removed once the run is complete"
