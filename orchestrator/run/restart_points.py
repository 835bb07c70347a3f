"""The sink's restart points in a run folder, `sink.restart.<step>`: listed newest first and
pruned to the newest few. Shared by run/resume.py (continuing and pruning while a run goes on) and
run/result.py (removing them once the run is finished), with no imports of either."""

from __future__ import annotations

import re
from pathlib import Path

RESTART_RE = re.compile(r"^sink\.restart\.(\d+)$")
KEEP_RESTART_POINTS = 2
"""Sink restart points kept while a run goes on: the newest, and the one before it for when a kill
cut the newest (resume_run falls back to it). At full scale each is about 60 MB, and a Moon run
checkpointed every 0.02 s writes two dozen."""


def restart_points(run_dir: Path) -> list:
    """The sink restart points `sink.restart.<step>` in `run_dir`, newest first: (step, path)."""
    return sorted(
        ((int(m.group(1)), p) for p in run_dir.iterdir() if (m := RESTART_RE.match(p.name))),
        reverse=True,
    )


def prune_restart_points(run_dir: Path, keep: int = KEEP_RESTART_POINTS) -> list:
    """Remove every restart point of `run_dir` but the newest `keep`; returns the paths removed."""
    gone = [p for _, p in restart_points(run_dir)[keep:]]
    for p in gone:
        p.unlink(missing_ok=True)
    return gone
