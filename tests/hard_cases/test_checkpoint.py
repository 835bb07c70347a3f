"""Checkpoints: a run killed with SIGKILL continues from its last restart point and matches an
uninterrupted run (same engine build, same ranks); a run keeps only its newest restart points."""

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
from orchestrator import scene as S
from orchestrator.run.resume import KEEP_RESTART_POINTS

pytestmark = pytest.mark.engine

ARGS = [
    "run",
    "ci",
    "--g-eff",
    "jupiter",
    "--set",
    "output.checkpoint_interval_s=0.01",
    "--no-progress",
]
EVERY = S.Target.of(
    S.load_scene("ci", sets=[ARGS[5]], g_eff="jupiter")
).derived.sink.checkpoint_every_steps
"""1 820 steps: two rest checks (not whole windows of 7 280 steps), 18 restart points a run."""


def _steps(folder):
    return sorted(int(p.rsplit(".", 1)[1]) for p in glob.glob(str(folder / "sink.restart.*")))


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
    deadline, most = time.time() + 300, 0
    while time.time() < deadline and max(_steps(b), default=0) < 12 * EVERY:
        most = max(most, len(_steps(b)))
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    size = (b / "traj.raw").stat().st_size
    time.sleep(
        1.5
    )  # the engine died with the orchestrator: nothing writes into the folder any more
    assert (b / "traj.raw").stat().st_size == size, "an orphaned engine is still running"
    restarts = _steps(b)
    assert restarts, "no restart point was written before the kill"
    # twelve written, the older ones removed as the run went on: the newest two are kept, and
    # those written since the engine's log was last read (every 0.5 s; a ci restart point is
    # about 0.6 s here) are not yet removed
    assert max(restarts) >= 12 * EVERY and all(r % EVERY == 0 for r in restarts)
    assert min(restarts) >= 6 * EVERY and max(most, len(restarts)) <= 6, (most, restarts)
    assert len(restarts) >= KEEP_RESTART_POINTS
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
