"""A campaign killed mid-run (SIGKILL) and started again continues the run from its last
checkpoint, as examples/paper_full.toml does at full scale."""

from __future__ import annotations

import glob
import json
import os
import signal
import subprocess
import time

import pytest

from helpers import ROOT, SINKDEM, sinkdem
from orchestrator import scene as S
from orchestrator.campaign.model import load_campaign

pytestmark = pytest.mark.engine


def test_paper_full_example_is_the_full_scale_study():
    c = load_campaign(ROOT / "examples" / "paper_full.toml")
    assert len(c.runs) >= 6 and len({r.scene.g_eff_m_s2 for r in c.runs}) >= 6
    gs = sorted(r.scene.g_eff_m_s2 for r in c.runs)
    assert gs[0] <= 1.62 and gs[-1] >= 24.79  # the Moon or lower to Jupiter
    assert len({S.bed_key(r.scene, c.backend) for r in c.runs}) == 1  # one bed, packed once
    s = c.runs[0].scene
    assert s.container.radius_m == 0.15 and s.intruder.radius_m == 8 * s.bead.radius_m
    assert s.intruder.density_kg_m3 == 50 * s.bead.density_kg_m3
    assert s.container.packing_fraction == 0.62 and s.settle.protocol == "target"
    assert s.numerics.stiffness_policy == "fixed_E" and s.output.checkpoint_interval_s
    # fixed E as in the paper at six gravities; the one other E is Jupiter's second run (E = 1e6 Pa
    # is too
    # soft for 2.5 g: the overlap guard stops it), at about the Pi of the 1 g run
    fixed = [
        r for r in c.runs if r.scene.material.youngs_modulus_Pa == s.material.youngs_modulus_Pa
    ]
    assert len({r.scene.g_eff_m_s2 for r in fixed}) >= 6
    assert {r.scene.g_eff_m_s2 for r in c.runs if r not in fixed} <= {24.79}
    assert c.np_ranks == 2


def test_campaign_killed_mid_run_continues_from_the_checkpoint(tmp_path):
    camp = tmp_path / "c.toml"
    camp.write_text(
        'name = "ck"\nscene = "ci"\n[set]\n"output.checkpoint_interval_s" = 0.02\n'
        '[sweep]\ng_eff = ["jupiter"]\nseed = [1]\n'
    )
    out = tmp_path / "out"
    proc = subprocess.Popen(
        SINKDEM + ["campaign", str(camp), "-o", str(out), "--jobs", "1", "--no-progress"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
        env=os.environ.copy(),
    )
    deadline = time.time() + 300
    while time.time() < deadline and len(glob.glob(str(out / "runs" / "*" / "sink.restart.*"))) < 2:
        time.sleep(0.1)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    restarts = glob.glob(str(out / "runs" / "*" / "sink.restart.*"))
    assert restarts, "no checkpoint before the kill"
    steps = sorted(int(p.rsplit(".", 1)[1]) for p in restarts)
    p = sinkdem("campaign", camp, "-o", out, "--no-progress", timeout=600)
    assert p.returncode == 0, p.stderr
    res = json.loads(next(out.glob("runs/*/result.json")).read_text())
    assert res["status"] == "ok"
    assert res["resumed_from_step"] in steps and res["resumed_from_step"] >= steps[0]
