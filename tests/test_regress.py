"""Regression against the reference runs in tests/reference/regression/ (same engine build and
ranks: the thermo columns, trajectory and results reproduce to 1e-9 of each column's scale)."""

from __future__ import annotations

import json
import shutil

import pytest

from orchestrator.checks.regress import compare, default_reference_dir

from helpers import sinkdem

pytestmark = pytest.mark.engine

REF = default_reference_dir()


def _require(backend):
    if backend == "liggghts":
        from test_liggghts import require_liggghts

        require_liggghts()


@pytest.mark.parametrize(
    "backend", ["lammps", pytest.param("liggghts", marks=pytest.mark.liggghts)]
)
def test_this_install_reproduces_the_reference_ci_run(backend, ci_run):
    _require(backend)
    meta = json.loads((REF / backend / "meta.json").read_text())
    assert meta["scene"] == "ci" and meta["np"] == 1 and meta["engine_version"]
    run = ci_run("earth", backend)
    drifts = compare(REF / backend, run["dir"])
    assert len(drifts) > 20
    bad = [d for d in drifts if not d.ok]
    assert not bad, "\n".join(f"{d.quantity}: {d.max_abs_dev:.3g} ({d.note})" for d in bad)


def test_regress_command_passes_and_names_a_perturbed_quantity(ci_run, tmp_path):
    run = ci_run("earth")
    ok = sinkdem("regress", "--candidate", run["dir"])
    assert ok.returncode == 0, ok.stdout + ok.stderr
    ref = tmp_path / "ref"
    shutil.copytree(REF, ref)
    traj = ref / "lammps" / "ci" / "trajectory.csv"
    lines = traj.read_text().splitlines()
    cols = lines[500].split(",")
    cols[1] = repr(float(cols[1]) * 1.001)  # z_m of one row, 0.1 % off
    lines[500] = ",".join(cols)
    traj.write_text("\n".join(lines) + "\n")
    bad = sinkdem("regress", "--candidate", run["dir"], "--reference", ref)
    assert bad.returncode == 1
    assert "DRIFT trajectory z_m" in bad.stdout
    assert "DRIFT trajectory t_s" not in bad.stdout
    res = ref / "lammps" / "ci" / "result.json"
    r = json.loads(res.read_text())
    r["t_sink_s"] *= 1.0001
    res.write_text(json.dumps(r))
    bad2 = sinkdem("regress", "--candidate", run["dir"], "--reference", ref, "--json")
    names = {q["quantity"] for q in json.loads(bad2.stdout)["quantities"] if not q["ok"]}
    assert {"trajectory z_m", "result t_sink_s"} <= names


def test_missing_references_are_a_clear_error(tmp_path):
    p = sinkdem("regress", "--candidate", tmp_path, "--reference", tmp_path)
    assert p.returncode == 2 and "no references for backend lammps" in p.stderr
