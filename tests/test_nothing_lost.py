"""Nothing finished is ever lost (issue 27): every input is checked before a run or campaign folder
is touched, the bed cache checks itself, and every message names its file and its cause.

One finished ci run folder (real LAMMPS) is made once for the module; each invalid input is given
to a copy of it, compared byte for byte (every file's name and content) before and after; a
finished campaign folder is made from it without an engine (its one run is that run)."""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import time
from pathlib import Path

import pytest

from helpers import SINKDEM, sinkdem

pytestmark = pytest.mark.engine

CAMPAIGN = 'name = "nl"\nscene = "ci"\n[sweep]\ng_eff = ["earth"]\n'


def tree(folder: Path) -> dict:
    """Every file and folder under `folder`: relative name -> its bytes (None for a folder)."""
    return {
        str(p.relative_to(folder)): (None if p.is_dir() else p.read_bytes())
        for p in sorted(Path(folder).rglob("*"))
    }


@pytest.fixture(scope="module")
def finished(tmp_path_factory) -> Path:
    """A finished `sinkdem run ci` folder made by this code (bed.data a copy of the cache's)."""
    out = tmp_path_factory.mktemp("nothing-lost") / "run"
    p = sinkdem("run", "ci", "-o", out, "--no-progress", "--json")
    assert p.returncode == 0, p.stderr
    assert json.loads(p.stdout)["status"] == "ok"
    return out


@pytest.fixture(scope="module")
def bad_templates(tmp_path_factory) -> dict:
    """User template folders that fail to render: a missing include, a Jinja syntax error."""
    root = tmp_path_factory.mktemp("bad-templates")
    folders = {}
    for name, text in (
        ("include", '{% include "lammps/no_such_block.j2" %}\n'),
        ("syntax", "{% if %}\n"),
    ):
        (root / name / "lammps").mkdir(parents=True)
        (root / name / "lammps" / "sink.in.j2").write_text(text)
        folders[name] = root / name
    return folders


INVALID = {  # the input, what stderr must name
    "liggghts-snapshot": (
        ["--backend", "liggghts", "--set", "output.snapshot_at_rest=true"],
        "output.snapshot_at_rest",
    ),
    "templates-include": (["--templates", "{include}"], "no_such_block.j2"),
    "templates-syntax": (["--templates", "{syntax}"], "sink.in.j2, line 1"),
    "np-0": (["--np", "0"], "--np = 0"),
    "threads-0": (["--threads", "0"], "--threads = 0"),
    "timeout-negative": (["--timeout", "-5"], "--timeout = -5"),
    "timeout-0": (["--timeout", "0"], "--timeout = 0"),
    "bad-set": (["--set", "material.restitution=1.5"], "material.restitution"),
}


@pytest.mark.parametrize("case", list(INVALID))
def test_invalid_input_leaves_a_finished_run_folder_byte_for_byte(
    finished, bad_templates, case, tmp_path
):
    args, named = INVALID[case]
    args = [a.format(**bad_templates) for a in args]
    run = tmp_path / "run"  # a copy of the finished folder: each case on a folder as it was made
    shutil.copytree(finished, run)
    before = tree(run)
    p = sinkdem("run", "ci", "-o", run, "--no-progress", *args)
    assert p.returncode == 2, p.stderr
    assert "sinkdem: error:" in p.stderr and named in p.stderr, p.stderr
    assert tree(run) == before


def _finished_campaign(finished: Path, tmp_path: Path) -> tuple[Path, Path]:
    """A finished campaign folder of one run, made from the finished run folder (no engine)."""
    camp = tmp_path / "nl.toml"
    camp.write_text(CAMPAIGN)
    cdir = tmp_path / "camp"
    run_id = json.loads((finished / "result.json").read_text())["spec_hash"]
    shutil.copytree(finished, cdir / "runs" / run_id)
    p = sinkdem("campaign", camp, "-o", cdir, "--no-progress", "--no-report")
    assert p.returncode == 0 and "1 done, 0 to run" in p.stderr, p.stderr
    return camp, cdir


@pytest.mark.parametrize("which", ["include", "syntax"])
def test_a_bad_templates_folder_leaves_a_finished_campaign_folder_byte_for_byte(
    finished, bad_templates, tmp_path, which
):
    camp, cdir = _finished_campaign(finished, tmp_path)
    before = tree(cdir)
    p = sinkdem(
        "campaign",
        camp,
        "-o",
        cdir,
        "--templates",
        bad_templates[which],
        "--no-progress",
        "--no-report",
    )
    assert p.returncode == 2, p.stderr
    assert "run 1 of the sweep" in p.stderr and str(bad_templates[which]) in p.stderr, p.stderr
    assert tree(cdir) == before
    st = json.loads(sinkdem("status", cdir, "--json").stdout)
    assert st["done"] == 1 and st["pending"] == 0


def test_status_names_a_half_written_result(finished, tmp_path):
    _, cdir = _finished_campaign(finished, tmp_path)
    res = next(cdir.glob("runs/*/result.json"))
    res.write_bytes(res.read_bytes()[:300])  # as a copy cut short leaves it
    p = sinkdem("status", cdir)
    assert p.returncode == 0, p.stderr
    assert "result.json unreadable: JSONDecodeError" in p.stdout, p.stdout
    assert f"the run will be redone ({res})" in p.stdout and "None" not in p.stdout, p.stdout
    from orchestrator.campaign.executors import runs_to_run
    from orchestrator.campaign.model import load_campaign

    assert len(runs_to_run(load_campaign(tmp_path / "nl.toml"), cdir)) == 1  # and it is redone


def _entry(finished: Path) -> Path:
    key = json.loads((finished / "spec.json").read_text())["bed_key"]
    return Path(os.environ["SINKDEM_CACHE"]) / "beds" / key


def test_run_folders_hold_their_own_copy_of_the_bed(finished):
    entry = _entry(finished)
    meta = json.loads((entry / "bed.json").read_text())
    data = (entry / "bed.data").read_bytes()
    import hashlib

    assert meta["data_sha256"] == hashlib.sha256(data).hexdigest()
    assert meta["data_size_bytes"] == len(data) and meta["data_atoms"] == meta["bead_count"]
    for name in ("bed.data", "bed.in", "log.bed"):
        assert not os.path.samefile(finished / name, entry / name), name
        assert (finished / name).read_bytes() == (entry / name).read_bytes()


def test_a_hard_link_left_by_an_earlier_version_is_replaced_not_written_through(tmp_path):
    """A run folder of an earlier version held bed.data as a hard link to the cache: placing the
    bed again replaces the link and leaves the cache's file as it was."""
    from orchestrator.run.bedcache import file_facts, place
    from types import SimpleNamespace

    entry, run = tmp_path / "beds" / "key", tmp_path / "run"
    entry.mkdir(parents=True)
    run.mkdir()
    for name, text in (("bed.data", "cache's bed\n"), ("bed.in", "deck\n"), ("log.bed", "log\n")):
        (entry / name).write_text(text)
    os.link(entry / "bed.data", run / "bed.data")
    info = SimpleNamespace(path=str(entry), **file_facts(entry / "bed.data"))
    place(info, run)
    assert not os.path.samefile(run / "bed.data", entry / "bed.data")
    (run / "bed.data").write_text("changed in the run folder\n")
    assert (entry / "bed.data").read_text() == "cache's bed\n"


def test_an_earlier_versions_entry_is_measured_once_beside_its_bed_json(finished, tmp_path):
    """bed.json without a checksum (an earlier version): the first reuse measures bed.data and keeps
    the figures in bed.check.json, bed.json unchanged; a cut bed.data in such an entry is named."""
    from orchestrator import scene as S
    from orchestrator.run.bedcache import CHECK_FILE, damage
    from orchestrator.run.beds import _load, ensure_bed

    src = _entry(finished)
    cache = tmp_path / "beds"
    shutil.copytree(src, cache / src.name, ignore=shutil.ignore_patterns(CHECK_FILE))
    meta = cache / src.name / "bed.json"
    doc = {k: v for k, v in json.loads(meta.read_text()).items() if not k.startswith("data_")}
    meta.write_text(json.dumps(doc, indent=2))
    before = meta.read_bytes()
    info = ensure_bed(S.Target.of(S.load_scene("ci"), "lammps"), cache_dir=cache)
    assert info.reused and meta.read_bytes() == before
    side = json.loads((cache / src.name / CHECK_FILE).read_text())
    assert side["data_sha256"] == json.loads((src / "bed.json").read_text())["data_sha256"]
    (cache / src.name / CHECK_FILE).unlink()
    data = cache / src.name / "bed.data"
    data.write_bytes(data.read_bytes()[: data.stat().st_size // 2])
    why = damage(_load(meta, reused=True))
    assert why is not None and str(data) in why and "cut short" in why, why


def test_a_damaged_cache_entry_is_named_set_aside_and_repacked_and_no_finished_run_changes(
    finished, tmp_path
):
    entry = _entry(finished)
    before = tree(finished)
    data = entry / "bed.data"
    os.truncate(data, data.stat().st_size // 2)
    assert tree(finished) == before  # the cut reaches no run folder
    p = sinkdem("run", "ci", "-o", tmp_path / "again", "--no-progress", "--json")
    assert p.returncode == 0, p.stderr
    res = json.loads(p.stdout)
    assert res["status"] == "ok" and res["bed_reused"] is False
    assert f"bed cache entry {entry} is damaged ({data} is" in p.stderr, p.stderr
    aside = list(entry.parent.glob(f"{entry.name}.damaged-*"))
    assert len(aside) == 1 and "bed.json records" in (aside[0] / "damaged.txt").read_text()
    assert json.loads((entry / "bed.json").read_text())["repacked_because"].startswith(str(data))
    assert tree(finished) == before
    # packed again, the same bed (one seed, one rank: the engine is deterministic here)
    assert (tmp_path / "again" / "bed.data").read_bytes() == before["bed.data"]


def _mount_tmpfs(path: Path, size: str) -> None:
    path.mkdir(parents=True, exist_ok=True)
    r = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path)], capture_output=True
    )
    if r.returncode != 0:
        if os.environ.get("CI"):
            pytest.fail("CI runs as root and must be able to mount a small tmpfs")
        pytest.skip("needs root to mount a small tmpfs (runs in CI)")


@pytest.fixture
def small_disk(tmp_path):
    mounted = []

    def make(size: str) -> Path:
        mnt = tmp_path / f"disk{len(mounted)}"
        _mount_tmpfs(mnt, size)
        mounted.append(mnt)
        return mnt

    yield make
    for mnt in mounted:
        subprocess.run(["umount", "-l", str(mnt)], check=False)


def _fill(folder: Path) -> None:
    """Write zeros into `folder` until its file system is full."""
    try:
        with open(folder / "filler", "wb", buffering=0) as fh:
            while True:
                fh.write(b"\0" * 65536)
    except OSError:
        pass


def test_a_full_disk_during_the_bed_names_the_file(small_disk, tmp_path):
    cache = small_disk("120k")  # bed.in and log.bed fit, bed.data (164 kB) does not
    p = sinkdem("run", "ci", "-o", tmp_path / "run", "--bed-cache", cache, "--no-progress")
    assert p.returncode == 1, p.stderr
    assert f"cannot write {cache}/." in p.stderr, p.stderr
    assert "/bed.data: No space left on device" in p.stderr, p.stderr
    assert "Traceback" not in p.stderr
    assert not [d for d in cache.iterdir() if d.is_dir()], "a half bed was left in the cache"


def test_a_full_disk_during_the_sink_names_the_file(finished, small_disk):
    disk = small_disk("4m")
    run = disk / "run"
    proc = subprocess.Popen(
        SINKDEM + ["run", "ci", "-o", str(run), "--no-progress", "--timeout", "40"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=os.environ.copy(),
    )
    log, deadline = run / "log.sink", time.time() + 120
    while not (log.is_file() and log.stat().st_size) and time.time() < deadline:
        time.sleep(0.2)  # the sink has started and its log has had its first write
    _fill(disk)
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 1, err
    assert f"cannot write {run}/log.sink: No space left on device" in err, err
    assert "Traceback" not in err


def test_write_errors_name_their_file(small_disk):
    from orchestrator.core.io import write_atomic, write_text

    disk = small_disk("64k")
    _fill(disk)
    for write, name in ((write_atomic, "result.json"), (write_text, "sink.in")):
        with pytest.raises(OSError) as exc:
            write(disk / name, "x" * 200_000)
        assert exc.value.filename == str(disk / name) and "No space left" in exc.value.strerror
    assert not (disk / "result.json").exists() and not list(disk.glob(".result.json*"))


def test_a_second_campaign_on_a_folder_names_the_process_that_holds_it(finished, tmp_path):
    camp = tmp_path / "two.toml"
    camp.write_text(CAMPAIGN.replace('"earth"', '"2g"'))
    cdir = tmp_path / "camp"
    first = subprocess.Popen(
        SINKDEM + ["campaign", str(camp), "-o", str(cdir), "--no-progress", "--no-report"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        env=os.environ.copy(),
    )
    try:
        deadline = time.time() + 120
        while not list(cdir.glob("runs/*/running.json")) and time.time() < deadline:
            time.sleep(0.2)
        assert list(cdir.glob("runs/*/running.json")), "the first campaign did not start its run"
        second = sinkdem("campaign", camp, "-o", cdir, "--no-progress", "--no-report", timeout=300)
        assert second.returncode == 4, second.stderr
        held = f"is held by pid {first.pid} on {socket.gethostname()}"
        assert held in second.stderr, second.stderr
        assert ".lock" in second.stderr and "Traceback" not in second.stderr
    finally:
        first.send_signal(signal.SIGTERM)
        first.communicate(timeout=120)
    assert first.returncode == 3
