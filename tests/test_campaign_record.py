"""A campaign's folder across issue 25: one made by main before it
(tests/data/campaign_main_dc95f2d, `sinkdem campaign c.toml -o out` at dc95f2d; bed data and
engine logs left out) resumes with nothing rerun and gives the same results.csv; a campaign made
now prices each run once, writes the grouped result.json, keeps results.csv's columns, and reports
from a folder moved elsewhere with no path of where it was made; the committed tables of
docs/data hold no absolute path."""

from __future__ import annotations

import csv
import json
import re
import shutil

import pandas as pd
import pytest

from helpers import ROOT, sinkdem

MAIN = ROOT / "tests" / "data" / "campaign_main_dc95f2d"
ADDED_SINCE_DC95F2D = {  # results.csv columns the analysis has gained since (refit_runs)
    f"refit.kappa_az_from_{d}cm{se}_N_m" for d in (1, 2) for se in ("", "_se")
}
ABSOLUTE = re.compile(r"(^|[\s(\"'=:,;])/(root|home|tmp|work|Users|scratch|var|opt|mnt)/")


def _files(folder) -> dict:
    return {
        p.relative_to(folder).as_posix(): p.read_bytes()
        for p in folder.rglob("*")
        if p.is_file() and p.parent.name != "figures"
    }


def _absolute_paths(folder, extra: str | None = None) -> list[str]:
    """Cells of results.csv and strings of summary.json under `folder` that name an absolute
    path (or hold `extra`)."""
    bad = []
    for table in sorted(folder.rglob("results.csv")):
        with table.open() as fh:
            rows = list(csv.DictReader(fh))
        for row in rows:
            bad += [
                f"{table}: {k} = {v}"
                for k, v in row.items()
                if v and (v.startswith("/") or ABSOLUTE.search(v) or extra and extra in v)
            ]

    def walk(obj, where):
        if isinstance(obj, dict):
            for k, v in obj.items():
                walk(v, f"{where}.{k}")
        elif isinstance(obj, list):
            for i, v in enumerate(obj):
                walk(v, f"{where}[{i}]")
        elif isinstance(obj, str) and (
            obj.startswith("/") or ABSOLUTE.search(obj) or extra and extra in obj
        ):
            bad.append(f"{where} = {obj}")

    for summary in sorted(folder.rglob("summary.json")):
        walk(json.loads(summary.read_text()), str(summary))
    return bad


def test_committed_tables_hold_no_absolute_path():
    tables = sorted((ROOT / "docs" / "data").rglob("results.csv"))
    assert len(tables) >= 7 and len(sorted((ROOT / "docs" / "data").rglob("summary.json"))) >= 7
    assert _absolute_paths(ROOT / "docs" / "data") == []


def test_a_campaign_folder_of_main_resumes_with_nothing_rerun(tmp_path):
    shutil.copy(MAIN / "c.toml", tmp_path / "c.toml")
    shutil.copytree(MAIN / "out", tmp_path / "out")
    runs_before = _files(tmp_path / "out" / "runs")
    st = json.loads(sinkdem("status", tmp_path / "out", "--json").stdout)
    assert (st["done"], st["total"]) == (2, 2)
    p = sinkdem(
        "campaign",
        tmp_path / "c.toml",
        "-o",
        tmp_path / "out",
        "--no-progress",
        "--no-report",
        timeout=300,
    )
    assert p.returncode == 0, p.stderr
    assert "2 runs, 2 done, 0 to run" in p.stderr
    assert _files(tmp_path / "out" / "runs") == runs_before  # nothing started, nothing rewritten
    new = pd.read_csv(tmp_path / "out" / "results.csv")
    old = pd.read_csv(MAIN / "out" / "results.csv")
    # every column of then, with the same values; new columns only where the analysis grew
    pd.testing.assert_frame_equal(new[old.columns], old)
    assert {c for c in new.columns if c not in old.columns} <= ADDED_SINCE_DC95F2D


@pytest.mark.engine
def test_a_campaign_prices_each_run_once_and_reports_from_elsewhere(tmp_path, monkeypatch):
    from orchestrator.campaign.estimate import ESTIMATED
    from orchestrator.campaign.model import load_campaign
    from orchestrator.cli.main import main

    monkeypatch.delenv("SINKDEM_CACHE", raising=False)
    toml = tmp_path / "c.toml"
    shutil.copy(MAIN / "c.toml", toml)
    made = tmp_path / "made" / "out"
    ESTIMATED.clear()
    assert main(["campaign", str(toml), "-o", str(made), "--no-progress"]) == 0
    ids = [r.run_id for r in load_campaign(toml).runs]
    assert ids == sorted(p.name for p in (MAIN / "out" / "runs").iterdir())  # the same ids as main
    assert dict(ESTIMATED) == {rid: 1 for rid in ids}  # plan, board and each run: one estimate
    doc = json.loads((made / "runs" / ids[0] / "result.json").read_text())
    assert doc["schema_version"] == 2 and doc["sink"]["z_sink_m"] > 0 and "z_sink_m" not in doc
    table = pd.read_csv(made / "results.csv")
    old = pd.read_csv(MAIN / "out" / "results.csv")
    assert list(table.columns)[: len(old.columns)] == list(old.columns)
    assert set(table.columns[len(old.columns) :]) <= ADDED_SINCE_DC95F2D
    assert list(table["z_sink_m"]) == pytest.approx(list(old["z_sink_m"]), rel=1e-6)
    moved = tmp_path / "elsewhere" / "moved"
    moved.parent.mkdir()
    shutil.move(made, moved)
    shutil.rmtree(tmp_path / "made")
    (moved / "results.csv").unlink()
    (moved / "summary.json").unlink()
    runs_before = _files(moved / "runs")
    p = sinkdem("campaign", toml, "-o", moved, "--no-progress", timeout=300)
    assert p.returncode == 0 and "2 runs, 2 done, 0 to run" in p.stderr, p.stderr
    assert _files(moved / "runs") == runs_before
    assert (moved / "report.md").is_file()
    assert _absolute_paths(moved, extra=str(tmp_path)) == []
    assert list(pd.read_csv(moved / "results.csv")["run_dir"]) == [f"runs/{i}" for i in ids]


def test_results_name_what_is_inside_the_campaign_folder_relative_to_it(tmp_path):
    """A run's result.json says where it was made (run_dir, a message naming its log, the folder
    its bed came from); the table of the folder moved elsewhere names them inside itself."""
    from orchestrator.campaign.results import collect

    made = tmp_path / "made"
    shutil.copytree(MAIN / "out", made)
    rid, key = (
        sorted(p.name for p in (made / "runs").iterdir() if p.is_dir())[0],
        "fd8c44c3d610a8e3",
    )
    f = made / "runs" / rid / "result.json"
    doc = json.loads(f.read_text())
    bed = str(made / "beds" / key)
    doc.update(
        run_dir=str(made / "runs" / rid),
        status="failed",
        stage="sink",
        message=f"engine failed: ERROR: Lost atoms (log: {made}/runs/{rid}/log.sink)",
        bed_origin={"asked": bed, "backend": "lammps", "bed_key": key, "folder": bed},
    )
    f.write_text(json.dumps(doc))
    moved = tmp_path / "elsewhere"
    shutil.move(made, moved)
    row = collect(moved).set_index("run_id").loc[rid]
    assert row["message"] == f"engine failed: ERROR: Lost atoms (log: runs/{rid}/log.sink)"
    assert row["bed_origin.folder"] == row["bed_origin.asked"] == f"beds/{key}"
    assert row["run_dir"] == f"runs/{rid}"
    assert not any(str(tmp_path) in str(v) for v in row.to_numpy())


def test_campaign_json_names_its_bed_cache_as_an_absolute_path(tmp_path, monkeypatch):
    """A campaign started with a relative -o (and no SINKDEM_CACHE) records where its beds were,
    not a path that means another folder from another working directory."""
    from pathlib import Path

    from orchestrator.campaign.model import load_campaign, write_campaign_json

    monkeypatch.delenv("SINKDEM_CACHE", raising=False)
    monkeypatch.chdir(tmp_path)
    write_campaign_json(load_campaign(ROOT / "examples" / "demo.toml"), Path("out"))
    doc = json.loads((tmp_path / "out" / "campaign.json").read_text())
    assert doc["bed_cache"] == str((tmp_path / "out" / "beds").resolve())


@pytest.mark.engine
def test_a_campaign_continued_with_another_bed_cache_is_warned(tmp_path, monkeypatch):
    """A campaign folder made with its own beds (no SINKDEM_CACHE) and continued with
    SINKDEM_CACHE set would pack every bed again: `sinkdem campaign` warns, naming both caches
    and the fix; the other way round too; nothing when the cache is the recorded one."""
    import os
    from pathlib import Path

    from orchestrator.campaign.model import load_campaign, moved_bed_cache, write_campaign_json

    camp = tmp_path / "c.toml"
    camp.write_text('name = "t"\nscene = "ci"\n[sweep]\ng_eff = ["earth"]\n')
    out, shared = tmp_path / "out", tmp_path / "shared"
    monkeypatch.delenv("SINKDEM_CACHE", raising=False)
    write_campaign_json(load_campaign(camp), out)
    assert moved_bed_cache(out) is None  # no bed yet
    (out / "beds" / "0123456789abcdef").mkdir(parents=True)
    (out / "beds" / "0123456789abcdef" / "bed.json").write_text("{}")
    assert moved_bed_cache(out) is None  # the cache in effect is the recorded one
    env = {k: v for k, v in os.environ.items() if k != "SINKDEM_CACHE"}
    cli = sinkdem(
        "campaign",
        camp,
        "-o",
        out,
        "--beds-only",
        "--no-progress",
        env={**env, "SINKDEM_CACHE": str(shared)},
    )
    assert cli.returncode == 0, cli.stderr
    assert f"warning: bed cache {(shared / 'beds').resolve()} is not the one" in cli.stderr
    assert "0123456789abcdef" in cli.stderr and "unset SINKDEM_CACHE" in cli.stderr
    # campaign.json now records the shared cache (which holds the ci bed): continued without it
    assert (
        Path(json.loads((out / "campaign.json").read_text())["bed_cache"])
        == (shared / "beds").resolve()
    )
    w = moved_bed_cache(out)
    assert w is not None and f"set SINKDEM_CACHE={shared.resolve()}" in w
    monkeypatch.setenv("SINKDEM_CACHE", str(shared))
    assert moved_bed_cache(out) is None
