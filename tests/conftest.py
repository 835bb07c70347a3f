"""Shared fixtures: a session-wide bed cache (beds are packed once per test session) and the
real ci runs that several tests read."""

from __future__ import annotations

import json
import os

import pytest

from helpers import ROOT, SINKDEM, sinkdem  # noqa: F401  (re-exported for older imports)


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


_CI_RUNS: dict[tuple[str, str], dict] = {}


@pytest.fixture(scope="session")
def ci_run(tmp_path_factory):
    """`sinkdem run ci --g-eff G [--backend B] --json` (real engine), run once per (g, backend)."""

    def get(g_eff: str, backend: str = "lammps") -> dict:
        key = (g_eff, backend)
        if key not in _CI_RUNS:
            out = tmp_path_factory.mktemp(f"ci-{backend}-{g_eff}")
            proc = sinkdem(
                "run",
                "ci",
                "--g-eff",
                g_eff,
                "--backend",
                backend,
                "--json",
                "--no-progress",
                "-o",
                out / "run",
            )
            assert proc.returncode == 0, proc.stderr + proc.stdout
            _CI_RUNS[key] = {
                "result": json.loads(proc.stdout),
                "dir": out / "run",
                "stderr": proc.stderr,
            }
        return _CI_RUNS[key]

    return get
