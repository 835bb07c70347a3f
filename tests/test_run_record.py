"""One run record (issue 25): RunResult groups its fields (scene, bed, sink, fits, cost) and takes
no unknown key; the flat result.json that main wrote before (tests/data/result_main_dc95f2d, made
by `sinkdem run ci` at dc95f2d) and the older fixtures read into the groups; a run's record is
written by one call; and the Target the executors hand on is serialised, not rebuilt."""

from __future__ import annotations

import ast
import json

import pytest

from helpers import ROOT
from orchestrator import scene as S
from orchestrator.core.errors import RunFailed
from orchestrator.run.result import (
    TOP_FIELDS,
    RunResult,
    RunStatus,
    read_result,
    result_doc,
    result_problem,
    write_result,
)
from orchestrator.run.result_groups import FLAT_ORDER, GROUPS, flat_names

MAIN = ROOT / "tests" / "data" / "result_main_dc95f2d"
OLDER = (
    sorted((ROOT / "tests" / "data").glob("legacy_campaign/out/runs/*/result.json"))
    + sorted((ROOT / "tests" / "data").glob("campaign_main_dc95f2d/out/runs/*/result.json"))
    + sorted((ROOT / "tests" / "reference" / "regression").glob("*/ci/result.json"))
    + sorted((ROOT / "docs" / "data").glob("*/result.json"))
)


def test_a_result_json_of_main_reads_into_the_groups():
    doc = json.loads((MAIN / "result.json").read_text())
    assert "schema_version" not in doc and doc["scene"] == "ci"  # the flat record of main
    res = read_result(MAIN)
    assert res is not None and res.status is RunStatus.ok and res.finished and res.legacy is None
    assert res.scene.name == "ci" and res.scene.g_eff_m_s2 == doc["g_eff_m_s2"]
    assert res.bed.bed_key == doc["bed_key"] == "fd8c44c3d610a8e3"
    assert res.sink.z_sink_m == doc["z_sink_m"] and res.fits.kappa_N_m == doc["kappa_N_m"]
    assert res.cost.particle_steps_per_s == doc["particle_steps_per_s"]
    assert res.to_dict() == doc  # its keys, in results.csv's order of columns
    assert list(res.to_dict()) == [k for k in FLAT_ORDER if k in doc]
    grouped = res.to_doc()
    assert grouped["schema_version"] == 2 and set(grouped) - set(TOP_FIELDS) == {
        "schema_version",
        *GROUPS,
    }
    assert RunResult.model_validate(grouped).to_dict() == doc


@pytest.mark.parametrize("path", OLDER, ids=lambda p: str(p.relative_to(ROOT)))
def test_older_result_files_read_as_written(path):
    doc = json.loads(path.read_text())
    res = read_result(path.parent)
    assert res is not None and res.legacy is None and res.to_dict() == doc
    assert result_doc(path.parent) == doc


def test_the_record_takes_no_unknown_key(tmp_path):
    base = {"spec_hash": "0" * 16, "backend": "lammps", "status": "ok"}
    with pytest.raises(ValueError, match="kappa_Nm"):
        write_result(tmp_path, {**base, "kappa_Nm": 0.4})
    assert not (tmp_path / "result.json").exists()
    res = write_result(tmp_path, {**base, "kappa_N_m": 0.4, "scene": "ci"})
    doc = json.loads((tmp_path / "result.json").read_text())
    assert doc["fits"]["kappa_N_m"] == 0.4 == res.fits.kappa_N_m and doc["scene"]["name"] == "ci"
    for where in ("fits", None):  # a grouped file with a key nothing names does not read
        bad = json.loads(json.dumps(doc))
        (bad[where] if where else bad)["kappa_Nm"] = 1.0
        (tmp_path / "result.json").write_text(json.dumps(bad))
        assert read_result(tmp_path) is None
        assert "kappa_Nm" in result_problem(tmp_path)


def test_a_flat_file_keeps_the_keys_no_group_names():
    flat = {
        "spec_hash": "0" * 16,
        "backend": "lammps",
        "status": "failed",
        "run_dir": "x",
        "z_sink_m": None,
        "made_by_a_fork": 3,
    }
    res = RunResult.model_validate(flat)
    assert res.legacy == {"made_by_a_fork": 3} and res.to_dict() == flat


def test_every_field_has_one_flat_name_and_a_place_in_the_order():
    names = flat_names()
    assert len(names) == sum(len(m.model_fields) for m in GROUPS.values())
    assert not set(names) & set(TOP_FIELDS)
    top = set(RunResult.model_fields) - set(GROUPS) - {"schema_version", "legacy"}
    assert top == set(TOP_FIELDS)
    assert sorted(FLAT_ORDER) == sorted(set(names) | top)


def test_a_failed_stage_is_raised_with_what_it_had():
    exc = RunFailed("sink", "numerical blow-up", facts={"steps": 10, "stop_reason": "blow-up"})
    rec = exc.record()
    assert rec == {
        "steps": 10,
        "stop_reason": "blow-up",
        "status": "failed",
        "stage": "sink",
        "error": "numerical blow-up",
    }
    assert (
        RunResult.of_record(
            {"spec_hash": "0" * 16, "backend": "lammps", "run_dir": "x", **rec}
        ).cost.steps
        == 10
    )


def test_the_record_is_written_by_the_runner_only():
    """Stages return their keys or raise (RunFailed, Interrupted): no module of run/ but
    runner.py calls write_result (the record is built once and written once)."""
    callers = []
    for f in sorted((ROOT / "orchestrator").rglob("*.py")):
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.Call):
                name = getattr(node.func, "id", None) or getattr(node.func, "attr", None)
                if name in ("write_result", "_finish"):
                    callers.append(f.relative_to(ROOT).as_posix())
    # the Parsl executor records a run whose worker died before it could write anything
    assert sorted(callers) == [
        "orchestrator/campaign/parsl_executor.py",
        "orchestrator/run/runner.py",
    ]


@pytest.mark.parametrize("sets", [{}, {"bed_from": "liggghts"}, {"g_eff_m_s2": 24.79}])
def test_the_target_handed_on_is_the_target_formed(sets):
    scene = S.validate_scene(S.apply_sets(S.scene_data("ci"), list(sets.items())))
    t = S.Target.of(
        scene, "lammps", ROOT / "examples" / "templates" / "liggghts-tangential-damping-on"
    )
    back = S.Target.from_json(t.to_json())
    assert (S.scene_dict(back.scene), back.backend, back.templates) == (
        S.scene_dict(t.scene),
        t.backend,
        t.templates,
    )
    fresh = S.Target(back.scene, back.backend, back.templates)  # hashes computed again
    assert (
        (back.spec_hash, back.bed_key)
        == (fresh.spec_hash, fresh.bed_key)
        == (t.spec_hash, t.bed_key)
    )
    doc = json.loads(t.to_json())  # carried as formed, not computed again downstream
    doc["spec_hash"] = "f" * 16
    assert S.Target.from_json(json.dumps(doc)).spec_hash == "f" * 16
