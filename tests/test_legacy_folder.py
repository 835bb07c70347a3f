"""A campaign folder and a bed cache made before issue 14's restructuring (tests/data/legacy_campaign,
made by `sinkdem campaign legacy.toml -o out` with the code of that time; engine outputs other than
result.json, spec.json and bed.json left out) resume with nothing rerun: the run ids and bed keys
the code computes today find them."""
from __future__ import annotations

import json
import os
import shutil

from orchestrator import scene as S
from orchestrator.run.beds import ensure_bed
from orchestrator.run.result import RunStatus, read_result

from helpers import ROOT, sinkdem

LEGACY = ROOT / "tests" / "data" / "legacy_campaign"
RUN_ID, BED = "aecce528be62c06c", "fd8c44c3d610a8e3"


def test_legacy_campaign_resumes_with_nothing_to_run(tmp_path):
    shutil.copy(LEGACY / "legacy.toml", tmp_path / "legacy.toml")
    shutil.copytree(LEGACY / "out", tmp_path / "out")
    result = tmp_path / "out" / "runs" / RUN_ID / "result.json"
    before = result.stat().st_mtime_ns
    # the campaign's own beds/ folder, as when it was made
    env = {k: v for k, v in os.environ.items() if k != "SINKDEM_CACHE"}
    p = sinkdem("campaign", tmp_path / "legacy.toml", "-o", tmp_path / "out", "--no-progress", "--no-report",
                timeout=300, env=env)
    assert p.returncode == 0, p.stderr + p.stdout
    assert "1 done, 0 to run" in p.stderr, p.stderr
    assert result.stat().st_mtime_ns == before
    assert sorted(x.name for x in (tmp_path / "out" / "runs").iterdir() if x.is_dir()) == [RUN_ID]
    st = sinkdem("status", tmp_path / "out", "--json", env=env)
    assert json.loads(st.stdout)["done"] == 1
    res = read_result(tmp_path / "out" / "runs" / RUN_ID)  # the typed result reads the old result.json
    assert res is not None and res.status is RunStatus.ok and res.finished and res.spec_hash == RUN_ID


def test_legacy_bed_cache_is_found_without_an_engine(tmp_path):
    shutil.copytree(LEGACY / "out" / "beds", tmp_path / "beds")
    scene = S.load_scene("ci", g_eff="jupiter", seed=1)
    assert S.bed_key(scene, "lammps") == BED and S.spec_hash(scene, "lammps") == RUN_ID
    info = ensure_bed(S.Target.of(scene, "lammps"), cache_dir=tmp_path / "beds")
    assert info.reused and info.key == BED and info.settle_steps == 53613
    assert sorted(x.name for x in (tmp_path / "beds").iterdir() if x.is_dir()) == [BED]
