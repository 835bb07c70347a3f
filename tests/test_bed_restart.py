"""Restart points of bed packing (run/bed_restart.py): a packing killed with SIGKILL continues from
its last restart point, and the next start clears the dead process's temporary folder.

The bed is the ci preset's (748 beads, about 64 000 settling steps), with a restart point every
2 898 steps (two rest-test intervals) instead of the default's 2 min of one core (none at this
size); the bed key does not change with the interval."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

from helpers import SINKDEM
from orchestrator import scene as S
from orchestrator.decks.render import render_target
from orchestrator.readers.datafile import read_atoms
from orchestrator.readers.markers import bed_resume_line
from orchestrator.run import bed_restart as R
from orchestrator.scene.numbers import bed_particle_step_s

EVERY = 2898


INSERTION = (
    "# ---- the insertion happens",
    "run             1",
    'if              "$(atoms) !=',
    "unfix           ins",
)
"""LIGGGHTS's bed deck: the insertion step between its settle variables and its settle loop."""


def _settle_block(text: str) -> list[str]:
    lines = text.splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.startswith("compute         ke all ke"))
    skip = ("restart",) + INSERTION
    return [ln.replace(" upto", "") for ln in lines[start:] if not ln.startswith(skip)]


@pytest.mark.parametrize("backend", ["lammps", "liggghts"])
def test_the_resume_deck_settles_as_the_bed_deck(backend):
    """bed_resume.in.j2 repeats bed.in.j2's settle block (rest test, step limit, hand-over): the
    rendered decks agree from `compute ke` on, but for `run N upto` (continue to the same limit)."""
    target = S.Target.of(S.load_scene("ci", sets=["settle.friction=0.1"]), backend)
    bed = render_target(target, "bed", friction=0.1).text
    resume = render_target(
        target,
        "bed_resume",
        friction=0.1,
        resume_file="bed.restart.1",
        bed_restart_every_steps=EVERY,
    ).text
    assert _settle_block(resume) == _settle_block(bed)
    assert "read_restart    bed.restart.1" in resume and f"restart         {EVERY} " in resume
    physics = (
        "pair_",
        "fix             walls",
        "fix             floor",
        "fix             gravity",
        "fix             integrate",
        "fix             tscheck",
        "neighbor",
        "neigh_modify",
        "timestep",
        "units",
        "atom_style",
        "comm_modify",
        "communicate",
    )
    lines = [ln for ln in bed.splitlines() if ln.startswith(physics)]
    # the same contacts, walls, gravity and timestep
    assert len(lines) >= 7 and all(ln in resume.splitlines() for ln in lines)
    assert "create_atoms" not in resume and "insert/pack" not in resume
    assert R.resumable(render_target(target, "bed", friction=0.1), backend)
    assert not R.resumable(render_target(target, "sink"), backend)
    wrapper = render_target(
        target, "bed_restart", bed_deck_file="bed.in", bed_restart_every_steps=EVERY
    ).text
    assert f"restart         {EVERY} bed.restart.1 bed.restart.2" in wrapper
    assert "include         bed.in" in wrapper


def test_restart_points_are_at_most_two_minutes_apart_at_full_scale():
    """Default interval: 2 min of one core by the estimator's bed cost (data/throughput.json), a
    multiple of the rest test's interval; none for a bed that settles in less."""
    t = S.Target.of(S.load_scene("paper-fast"))
    tab = S.throughput_table()["lammps"]
    every = R.restart_every_steps(t)
    beads = t.derived.bead_count
    per_step_s = tab["per_step_s"] + bed_particle_step_s(tab, beads) * beads
    assert 0.8 * R.RESTART_WALL_S < every * per_step_s <= R.RESTART_WALL_S
    assert every % t.derived.bed.check_steps == 0
    assert R.restart_every_steps(S.Target.of(S.load_scene("ci"))) == 0
    assert R.restart_every_steps(t, 0) == 0 and R.restart_every_steps(t, 500) == 500
    paper = S.Target.of(S.load_scene("paper"))  # rest test every 15 835 steps: shorter than that
    assert R.restart_every_steps(paper) * per_step_s <= R.RESTART_WALL_S


def test_the_next_start_clears_dead_folders_only(tmp_path):
    """`.KEY.tmp-PID` of a dead process: removed, its restart points kept in `.KEY.restart/`; of a
    live process (here this test's own child): left alone."""
    dead = subprocess.Popen(["true"])
    dead.wait()
    live = subprocess.Popen(["sleep", "30"])
    try:
        for pid, step in ((dead.pid, 1), (live.pid, 2)):
            d = tmp_path / f".KEY.tmp-{pid}"
            d.mkdir()
            (d / "bed.in").write_text("deck")
            (d / "bed.restart.1").write_text(f"point {step}")
            (d / "log.bed").write_text("log")
        assert R.clear_dead(tmp_path, "KEY") == [f".KEY.tmp-{dead.pid}"]
        assert not (tmp_path / f".KEY.tmp-{dead.pid}").exists()
        assert (tmp_path / f".KEY.tmp-{live.pid}").exists()
        assert (tmp_path / ".KEY.restart" / "bed.restart.1").read_text() == "point 1"
        assert (tmp_path / ".KEY.restart" / "bed.in").read_text() == "deck"
    finally:
        live.kill()
        live.wait()


BED = ["bed", "ci", "--restart-steps", str(EVERY), "--no-progress", "--json"]


@pytest.fixture
def started():
    """The sinkdem processes a test starts: none outlives it, whatever it asserts."""
    procs: list[subprocess.Popen] = []
    yield procs
    for p in procs:
        if p.poll() is None:
            p.kill()
        p.communicate()


def _bed(cache: Path, started: list, out=subprocess.DEVNULL) -> subprocess.Popen:
    proc = subprocess.Popen(
        SINKDEM + BED + ["--bed-cache", str(cache)], stdout=out, stderr=out, text=True
    )
    started.append(proc)
    return proc


def _resumed_at(log: Path):
    """The step a continued packing started from (its SINKDEM_BED_RESUME line), or None."""
    return bed_resume_line(log.read_text(errors="replace")) if log.exists() else None


def _wait_for(cond, what: str, timeout: float = 600):
    deadline = time.time() + timeout
    while time.time() < deadline:
        got = cond()
        if got:
            return got
        time.sleep(0.1)
    pytest.fail(f"never reached: {what}")


def _engines(folder: Path) -> list[int]:
    """Engine processes (lammps.worker) running in `folder`, by their working directory."""
    out = subprocess.run(["ps", "-eo", "pid,args"], capture_output=True, text=True).stdout
    pids = [int(ln.split()[0]) for ln in out.splitlines()[1:] if "lammps.worker" in ln]
    here = []
    for pid in pids:
        try:
            if os.readlink(f"/proc/{pid}/cwd") == str(folder):
                here.append(pid)
        except OSError:
            pass
    return here


def _restart_written(folder_glob, cache: Path):
    return [d for d in cache.glob(folder_glob) if (d / "bed.restart.2").exists()]


@pytest.mark.engine
def test_sigkill_during_bed_packing_continues_from_its_restart_point(tmp_path, started):
    cache = tmp_path / "cache"
    key = S.bed_key(S.load_scene("ci"))
    # ---- 1: SIGKILL (no handler runs) once two restart points are on disk
    proc = _bed(cache, started)
    tmp = _wait_for(lambda: _restart_written(f".{key}.tmp-*", cache), "a restart point")[0]
    proc.kill()
    proc.wait()
    _wait_for(lambda: not _engines(tmp), "the engine to die with its parent", timeout=30)
    assert tmp.exists() and (tmp / "bed.restart.1").exists(), "a SIGKILL leaves its folder"
    # ---- 2: started again it continues; SIGTERM once it has written a restart point of its own
    proc = _bed(cache, started, out=subprocess.PIPE)
    t_started = time.time()
    points = cache / f".{key}.tmp-{proc.pid}"

    def own_point():
        return any(
            (points / f).exists() and (points / f).stat().st_mtime > t_started + 0.5
            for f in R.RESTART_FILES
        )

    _wait_for(
        lambda: proc.poll() is not None or (_resumed_at(points / "log.bed") and own_point()),
        "the continuation's own restart point",
    )
    assert proc.poll() is None, "the second start ended without continuing from a restart point"
    assert not tmp.exists(), "the dead process's folder was not cleared"
    first = _resumed_at(points / "log.bed").step
    assert first > 0 and first % EVERY == 0
    time.sleep(0.5)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 3, err
    assert (cache / f".{key}.restart" / "bed.in").exists() and not list(cache.glob(f".{key}.tmp-*"))
    # ---- 3: the third start finishes the bed from the second piece's restart point
    done = subprocess.run(
        SINKDEM + BED + ["--bed-cache", str(cache)], capture_output=True, text=True, timeout=900
    )
    assert done.returncode == 0, done.stderr
    bed = json.loads(done.stdout)
    assert bed["key"] == key and not bed["reused"] and bed["restart_every_steps"] == EVERY
    assert bed["resumed_from_step"] > first and bed["resumed_from_step"] % EVERY == 0
    assert bed["settle_steps"] > bed["resumed_from_step"]
    folder = cache / key
    meta = json.loads((folder / "bed.json").read_text())
    assert meta["resumed_from_step"] == bed["resumed_from_step"]
    assert _resumed_at(folder / "log.bed").step == bed["resumed_from_step"]
    assert (folder / "log.bed.part1").exists() and (folder / "log.bed.part2").exists()
    assert not [p.name for p in cache.iterdir() if p.name.startswith(".")], "temporary folders left"
    assert not list(folder.glob("bed.restart.*")), "restart files kept in the cached bed"
    # ---- the continued bed against one packed without a stop (the same deck, the same seed)
    ref = subprocess.run(
        SINKDEM
        + [
            "bed",
            "ci",
            "--bed-cache",
            str(tmp_path / "ref"),
            "--restart-steps",
            "0",
            "--no-progress",
            "--json",
        ],
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert ref.returncode == 0, ref.stderr
    ref = json.loads(ref.stdout)
    assert ref["key"] == key and ref["resumed_from_step"] is None
    assert abs(bed["packing_fraction_volume"] - ref["packing_fraction_volume"]) < 0.01
    r = S.load_scene("ci").bead.radius_m
    assert abs(bed["surface_height_m"] - ref["surface_height_m"]) < 0.5 * r
    assert len(read_atoms(folder / "bed.data").type) == bed["bead_count"]


FAST_SETS = [
    "settle.protocol=fast",
    "container.packing_fraction=0.55",
    "settle.target_tolerance=0.06",
    "settle.max_attempts=1",
]
"""A fast ci bed in one attempt. A continued packing does not repeat the uninterrupted one step
for step, and the core packing of a 660-bead bed moves with that: continued from steps 1000 to 6000
at its predicted friction it packed 0.520 to 0.538 by centres. At the default tolerance (0.02) a
continued first attempt could miss 0.55 and the search pack its second attempt from step 0
(resumed_from_step None: a red CI). The wide tolerance keeps the test on the restart; with one
attempt allowed, a miss is a PackingError, not a quiet repack."""
FAST = [a for s in FAST_SETS for a in ("--set", s)]


def test_the_fast_bed_resumes_with_its_own_rest_test():
    """A fast bed (bed_fast.in.j2) is continued by bed_resume.in.j2 with the fast deck's settle
    block: its rest test starts after the drop (fast_drop_steps), not after the pour's fall."""
    target = S.Target.of(S.load_scene("ci", sets=["settle.protocol=fast"]))
    bed = render_target(target, "bed", friction=0.1)
    resume = render_target(
        target,
        "bed_resume",
        friction=0.1,
        resume_file="bed.restart.1",
        bed_restart_every_steps=EVERY,
    ).text

    def block(text):
        return sorted(ln for ln in _settle_block(text) if not ln.startswith("#"))

    assert block(resume) == block(bed.text)
    drop = f"(step>={target.derived.bed.min_steps})"
    assert drop not in "".join(block(bed.text)), "the fast deck's rest test is the pour's"
    assert R.resumable(bed, "lammps")


@pytest.mark.engine
def test_sigkill_during_a_fast_bed_continues_from_its_restart_point(tmp_path, started):
    """The fast protocol's bed (issue 29: beds survive kills) as the target protocol's above."""
    cache = tmp_path / "cache"
    every = 1000
    args = ["bed", "ci", *FAST, "--restart-steps", str(every), "--no-progress", "--json"]
    key = S.bed_key(S.load_scene("ci", sets=FAST_SETS))
    proc = subprocess.Popen(
        SINKDEM + args + ["--bed-cache", str(cache)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    started.append(proc)
    tmp = _wait_for(lambda: _restart_written(f".{key}.tmp-*", cache), "a restart point")[0]
    proc.kill()
    proc.wait()
    _wait_for(lambda: not _engines(tmp), "the engine to die with its parent", timeout=30)
    done = subprocess.run(
        SINKDEM + args + ["--bed-cache", str(cache)], capture_output=True, text=True, timeout=900
    )
    assert done.returncode == 0, done.stderr
    bed = json.loads(done.stdout)
    assert bed["key"] == key and bed["protocol"] == "fast" and bed["restart_every_steps"] == every
    assert len(bed["attempts"]) == 1, bed["attempts"]
    assert bed["resumed_from_step"] > 0 and bed["resumed_from_step"] % every == 0
    assert bed["settle_steps"] > bed["resumed_from_step"]
    assert not [p.name for p in cache.iterdir() if p.name.startswith(".")], "temporary folders left"
    assert len(read_atoms(cache / key / "bed.data").type) == bed["bead_count"]
