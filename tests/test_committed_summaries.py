"""The committed summaries are what `sinkdem report --table` writes from the committed tables:
a reader who recomputes docs/data/NAME/summary.json from its results.csv finds the same numbers."""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
# every committed campaign table with its summary
RECOMPUTED = sorted(
    d.name
    for d in (ROOT / "docs" / "data").iterdir()
    if (d / "results.csv").exists() and (d / "summary.json").exists()
)


def _flat(x, p=""):
    if isinstance(x, dict):
        for k, v in x.items():
            yield from _flat(v, f"{p}.{k}")
    elif isinstance(x, list):
        for i, v in enumerate(x):
            yield from _flat(v, f"{p}[{i}]")
    else:
        yield p, x


def _same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return a == b or abs(a - b) <= 1e-9 * max(abs(a), abs(b))
    return a == b


@pytest.mark.parametrize("name", RECOMPUTED)
def test_committed_summary_is_recomputed_from_its_table(tmp_path, name):
    src = ROOT / "docs" / "data" / name
    work = tmp_path / name
    shutil.copytree(src, work)
    p = subprocess.run(
        [sys.executable, "-m", "orchestrator.cli", "report", str(work), "--table"],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert p.returncode == 0, p.stderr
    old = dict(_flat(json.loads((src / "summary.json").read_text())))
    new = dict(_flat(json.loads((work / "summary.json").read_text())))
    assert old.keys() == new.keys()
    bad = [k for k in old if not _same(old[k], new[k])]
    assert not bad, bad[:5]


def test_the_full_scale_jupiter_run_counts_as_rescaled():
    s = json.loads((ROOT / "docs/data/paper-full/summary.json").read_text())["t_sink_split"]
    assert s["n_rescaled"] == 1 and s["n_independent"] == 5
    assert s["independent"]["exponent_ci95_low"] < -0.5 < s["independent"]["exponent_ci95_high"]
    assert math.isfinite(s["independent"]["exponent"])


def test_table_mode_needs_a_table(tmp_path):
    p = subprocess.run(
        [sys.executable, "-m", "orchestrator.cli", "report", str(tmp_path), "--table"],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert p.returncode == 2 and "results.csv" in p.stderr
    assert not (tmp_path / "summary.json").exists()


def test_the_committed_tables_are_found():
    assert {"paper-full", "paper-full-gaps", "paper-full-replicates", "mass-sweep"} <= set(
        RECOMPUTED
    )
