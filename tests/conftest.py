"""Shared fixtures: a session-wide bed cache (beds are packed once per test session) and the
real ci runs that several tests read."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SINKDEM = [sys.executable, "-m", "orchestrator.cli"]


@pytest.fixture(scope="session", autouse=True)
def bed_cache(tmp_path_factory):
    """Every test shares one bed cache, so a bed is packed once per session."""
    cache = tmp_path_factory.mktemp("sinkdem-cache")
    old = os.environ.get("SINKDEM_CACHE")
    os.environ["SINKDEM_CACHE"] = str(cache)
    yield cache
    if old is None:
        os.environ.pop("SINKDEM_CACHE", None)
    else:
        os.environ["SINKDEM_CACHE"] = old


def sinkdem(*args, cwd=None, check=False, timeout=900) -> subprocess.CompletedProcess:
    """Run the real CLI in a child process."""
    proc = subprocess.run(SINKDEM + [str(a) for a in args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout, env=os.environ.copy())
    if check and proc.returncode != 0:
        raise AssertionError(f"sinkdem {' '.join(map(str, args))} -> {proc.returncode}\n{proc.stderr}")
    return proc


_CI_RUNS: dict[str, dict] = {}


@pytest.fixture(scope="session")
def ci_run(tmp_path_factory):
    """`sinkdem run ci --g-eff G --json` (real LAMMPS), run once per g per session."""
    def get(g_eff: str) -> dict:
        if g_eff not in _CI_RUNS:
            out = tmp_path_factory.mktemp(f"ci-{g_eff}")
            proc = sinkdem("run", "ci", "--g-eff", g_eff, "--json", "--no-progress", "-o", out / "run")
            assert proc.returncode == 0, proc.stderr + proc.stdout
            _CI_RUNS[g_eff] = {"result": json.loads(proc.stdout), "dir": out / "run", "stderr": proc.stderr}
        return _CI_RUNS[g_eff]
    return get
