"""examples/run_study.sh, the study's chain of campaigns: each campaign's own exit status reaches
its log (chain.log), so a campaign that failed is told from one that finished."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_chain_log_records_each_campaigns_exit_status(tmp_path):
    wt = tmp_path / "wt"
    (wt / ".venv" / "bin").mkdir(parents=True)
    stub = wt / ".venv" / "bin" / "sinkdem"  # a stand-in for the campaign command, not the engine
    stub.write_text('#!/bin/bash\ncase "$2" in *fails*) exit 3;; esac\nexit 0\n')
    stub.chmod(0o755)
    study = tmp_path / "study"
    env = os.environ | {
        "WT": str(wt),
        "STUDY": str(study),
        "CAMPAIGNS": "first_fails second",
        "SINKDEM_CACHE": str(tmp_path / "cache"),
        "WAIT_FOR": f"no such command {tmp_path}",  # a study running beside the tests: not waited
    }
    p = subprocess.run(
        ["bash", str(ROOT / "examples" / "run_study.sh")],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert p.returncode == 0, p.stderr
    log = (study / "chain.log").read_text().splitlines()
    ends = [line.split(" ", 2)[2] for line in log if " exit " in line]
    assert ends == ["first_fails exit 3", "second exit 0"], log
