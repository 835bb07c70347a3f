"""A campaign folder and a bed cache made before issue 14's restructuring
(tests/data/legacy_campaign, made by `sinkdem campaign legacy.toml -o out` with the code of that
time; engine outputs other than result.json, spec.json and bed.json left out) still read, and its
bed is found: the bed keys the code computes today are those of then. Its run id is not: the at-rest
test's template changed on purpose since (issue 29), so a campaign on the folder keeps the old run
as made by earlier templates and runs the new id into the old bed."""

from __future__ import annotations

import json
import os
import shutil

from orchestrator import scene as S
from orchestrator.campaign.model import load_campaign, write_campaign_json
from orchestrator.run.beds import ensure_bed
from orchestrator.run.result import RunStatus, read_result

from helpers import ROOT, sinkdem

LEGACY = ROOT / "tests" / "data" / "legacy_campaign"
RUN_ID, BED = "aecce528be62c06c", "fd8c44c3d610a8e3"


def test_legacy_campaign_reads_and_its_run_is_kept_when_the_templates_moved_on(tmp_path):
    """Made before the sliding at-rest test (templates/lammps/stop.j2 changed on purpose, so the run
    id moved on): the folder still reads (status, the typed result), and a campaign on it keeps the
    old run untouched, names it as made by earlier templates, reuses its bed and runs the new id."""
    shutil.copy(LEGACY / "legacy.toml", tmp_path / "legacy.toml")
    shutil.copytree(LEGACY / "out", tmp_path / "out")
    old_run = tmp_path / "out" / "runs" / RUN_ID
    before = {p.name: p.read_bytes() for p in old_run.iterdir()}
    bed_json = tmp_path / "out" / "beds" / BED / "bed.json"
    bed_before = bed_json.read_bytes()
    env = {k: v for k, v in os.environ.items() if k != "SINKDEM_CACHE"}
    st = sinkdem("status", tmp_path / "out", "--json", env=env)
    assert json.loads(st.stdout)["done"] == 1  # as made: campaign.json names the old id
    res = read_result(old_run)  # the typed result reads the old result.json
    assert (
        res is not None and res.status is RunStatus.ok and res.finished and res.spec_hash == RUN_ID
    )
    # what `sinkdem campaign` does first on the folder (the test stops there: the legacy folder
    # keeps
    # no bed.data to sink into): the resolved campaign is written with today's ids
    write_campaign_json(load_campaign(tmp_path / "legacy.toml"), tmp_path / "out")
    assert {p.name: p.read_bytes() for p in old_run.iterdir()} == before
    assert bed_json.read_bytes() == bed_before
    doc = json.loads((tmp_path / "out" / "campaign.json").read_text())
    assert doc["runs_not_in_this_version"] == [RUN_ID]
    assert [r["run_id"] for r in doc["runs"]] != [RUN_ID]
    write_campaign_json(
        load_campaign(tmp_path / "legacy.toml"), tmp_path / "out"
    )  # and again: kept
    assert json.loads((tmp_path / "out" / "campaign.json").read_text())[
        "runs_not_in_this_version"
    ] == [RUN_ID]
    st = sinkdem("status", tmp_path / "out", env=env)
    assert st.returncode == 0 and "0 done" in st.stdout and "1 pending" in st.stdout, st.stdout
    assert "1 finished run(s) made by earlier templates" in st.stdout, st.stdout
    assert json.loads(sinkdem("status", tmp_path / "out", "--json", env=env).stdout)[
        "earlier_done"
    ] == [RUN_ID]


def test_legacy_bed_cache_is_found_without_an_engine(tmp_path):
    shutil.copytree(LEGACY / "out" / "beds", tmp_path / "beds")
    scene = S.load_scene("ci", g_eff="jupiter", seed=1)
    assert S.bed_key(scene, "lammps") == BED  # the run id moved on with templates/lammps/stop.j2
    assert S.spec_hash(scene, "lammps") != RUN_ID
    info = ensure_bed(S.Target.of(scene, "lammps"), cache_dir=tmp_path / "beds")
    assert info.reused and info.key == BED and info.settle_steps == 53613
    assert sorted(x.name for x in (tmp_path / "beds").iterdir() if x.is_dir()) == [BED]


def test_results_name_run_folders_relative_to_the_campaign_folder(tmp_path):
    """results.csv says where each run is relative to its campaign folder (a folder moved elsewhere,
    or committed to docs/data, points inside itself), whatever path its result.json was written at;
    the committed tables hold no machine path."""
    from orchestrator.campaign.results import collect

    shutil.copytree(LEGACY / "out", tmp_path / "moved")
    written = json.loads((tmp_path / "moved" / "runs" / RUN_ID / "result.json").read_text())[
        "run_dir"
    ]
    assert written.startswith("/")  # the machine it was made on
    assert list(collect(tmp_path / "moved")["run_dir"]) == [f"runs/{RUN_ID}"]
    for table in sorted((ROOT / "docs" / "data").glob("*/results.csv")):
        text = table.read_text()
        assert "/root/" not in text and "/home/" not in text, table
