"""Helpers shared by the tests: the project root and the real CLI in a child process."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SINKDEM = [sys.executable, "-m", "orchestrator.cli"]


def sinkdem(*args, cwd=None, check=False, timeout=900, env=None) -> subprocess.CompletedProcess:
    """Run the real CLI in a child process (in this environment, or `env`)."""
    proc = subprocess.run(
        SINKDEM + [str(a) for a in args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=timeout,
        env=env if env is not None else os.environ.copy(),
    )
    if check and proc.returncode != 0:
        raise AssertionError(
            f"sinkdem {' '.join(map(str, args))} -> {proc.returncode}\n{proc.stderr}"
        )
    return proc
