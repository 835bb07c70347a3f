"""Restart points of bed packing: a killed packing continues from the last one, not from step 0.

The bed deck (bed.in, rendered from bed.in.j2 or, for the fast protocol, bed_fast.in.j2, whose
templates the bed key hashes) is run through a wrapper deck (`bed.run.in`, from the opt-in template
bed_restart.in.j2) that sets `restart N bed.restart.1 bed.restart.2` and includes it: the engine
writes a restart point every N steps, in two files in turn, and the bed is packed by the same deck
as without them (only the shipped bed decks, the ones bed_resume.in.j2 continues: `resumable`). N is
`restart_every_steps`: RESTART_WALL_S of one core at the estimator's bed cost for the bed's bead
count (data/throughput.json), a multiple of the rest test's interval; none for a bed expected to
settle in less (small beds).

A packing stopped by SIGKILL leaves its scratch folder `.KEY.tmp-PID`; one stopped by SIGTERM keeps
its restart points in `.KEY.restart/` (`keep`). The next start of the same bed, under the bed's
lock, removes every scratch folder whose process is dead, keeping the restart points of the newest
in `.KEY.restart/` (`clear_dead`). A packing whose deck is that folder's bed.in, text for text, then
continues from its newest restart file through bed.resume.in (bed_resume.in.j2: read_restart and
bed.in.j2's settle block), falling back to the older file when the newer one cannot be read (cut by
the kill), and to packing from step 0 when neither can (`run_bed`). The lock file a killed process
leaves is not a lock: flock locks end with their process, so the next start takes it at once.
"""

from __future__ import annotations

import math
import os
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

from orchestrator import scene as S
from orchestrator.decks.render import render_target
from orchestrator.engines.process import EngineResult
from orchestrator.engines.registry import get_engine
from orchestrator.readers.markers import bed_resume_line
from orchestrator.scene.numbers import bed_particle_step_s

RESTART_FILES = ("bed.restart.1", "bed.restart.2")
"""The two files bed_restart.in.j2 and bed_resume.in.j2 write in turn (`restart N file1 file2`)."""
RESTART_WALL_S = 120.0
"""At most this much one-core wall time of packing between two restart points."""
RUN_DECK = "bed.run.in"
RESUME_DECK = "bed.resume.in"


def restart_every_steps(target: S.Target, given: Optional[int] = None) -> int:
    """Steps between restart points (0 = none): `given` when not None, else the steps that take
    RESTART_WALL_S on one core by the estimator's bed cost, N = RESTART_WALL_S / (per_step_s +
    bed_particle_step_s(beads) x beads), rounded down to a multiple of the rest test's interval
    when it is longer than that (a continued bed then tests at the same steps); 0 when N reaches
    the steps the bed is expected to settle in (settle_factor x its free-fall steps: it packs in
    less than RESTART_WALL_S anyway, and with no restart point it is packed as before)."""
    if given is not None:
        return max(0, int(given))
    tab = S.throughput(target.backend)
    bed = target.derived.bed
    beads = target.derived.bead_count
    per_step = tab.get("per_step_s", 0.0) + bed_particle_step_s(tab, beads) * beads
    steps = RESTART_WALL_S / per_step if per_step > 0 else math.inf
    if steps >= min(bed.max_steps, S.expected_bed_steps(target.derived)):
        return 0
    if steps < bed.check_steps:
        return max(1, int(steps))
    return int(steps // bed.check_steps) * bed.check_steps


RESUMABLE_DECKS = ("bed.in.j2", "bed_fast.in.j2")
"""The bed decks bed_resume.in.j2 continues (their settle blocks: tests/test_bed_restart.py)."""


def resumable(deck, backend: str) -> bool:
    """True when the rendered bed deck `deck` (decks.render.RenderedDeck) is one bed_resume.in.j2
    continues (RESUMABLE_DECKS); another bed deck (a user's own) gets no restart points."""
    return any(t.name in {f"{backend}/{name}" for name in RESUMABLE_DECKS} for t in deck.templates)


def restart_dir(cache: Path, key: str) -> Path:
    """Where the restart points of a stopped packing wait for the next start of the same bed."""
    return cache / f".{key}.restart"


def _pid_alive(pid: int) -> bool:
    """True when process `pid` exists on this host and is not a zombie."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return True


def _restart_files(folder: Path) -> list[Path]:
    """The restart files in `folder`, newest first."""
    files = [folder / n for n in RESTART_FILES if (folder / n).is_file()]
    return sorted(files, key=lambda p: p.stat().st_mtime_ns, reverse=True)


def clear_dead(cache: Path, key: str) -> list[str]:
    """Remove every `.KEY.tmp-PID` folder of a process that is dead (called under the bed's lock);
    the restart points of the newest one that has any replace `.KEY.restart/`. Returns the names
    of the folders removed. A folder of a live process (another host's, on a shared cache) stays."""
    dead = []
    for d in cache.glob(f".{key}.tmp-*"):
        pid = d.name.rsplit("-", 1)[1]
        if d.is_dir() and pid.isdigit() and int(pid) != os.getpid() and not _pid_alive(int(pid)):
            dead.append(d)
    with_points = [d for d in dead if _restart_files(d) and (d / "bed.in").is_file()]
    newest = max(with_points, key=lambda d: _restart_files(d)[0].stat().st_mtime_ns, default=None)
    if newest is not None:
        keep(newest, cache, key)
    for d in dead:
        shutil.rmtree(d, ignore_errors=True)
    return [d.name for d in dead]


def keep(tmp: Path, cache: Path, key: str) -> None:
    """Move the restart points of a stopped packing in `tmp` (with its decks and logs) to
    `.KEY.restart/`, replacing what was there; nothing when `tmp` has none."""
    if not _restart_files(tmp) or not (tmp / "bed.in").is_file():
        return
    dest = restart_dir(cache, key)
    part = dest.with_name(dest.name + ".part")
    shutil.rmtree(part, ignore_errors=True)
    part.mkdir()
    for p in tmp.iterdir():
        if p.is_file() and (p.name in RESTART_FILES or p.name.startswith(("bed.", "log.bed"))):
            shutil.move(str(p), str(part / p.name))
    shutil.rmtree(dest, ignore_errors=True)
    part.rename(dest)


def drop(tmp: Path, cache: Path, key: str) -> None:
    """After a packing ended (a bed, or a failure kept as .failed): its restart files and the
    waiting restart points are no longer needed (at full scale each file is tens of MB)."""
    for n in RESTART_FILES:
        (tmp / n).unlink(missing_ok=True)
    shutil.rmtree(restart_dir(cache, key), ignore_errors=True)


@dataclass
class BedRun:
    """The engine run that packed (or finished packing) a bed deck, and where it started from."""

    result: EngineResult
    resumed_from_step: Optional[int] = None
    restart_file: Optional[str] = None
    earlier_logs: tuple = ()  # the logs of the pieces before (log.bed.part1, ...)
    restart_every_steps: int = 0


def run_bed(
    target: S.Target,
    tmp: Path,
    cache: Path,
    deck_text: str,
    every: int,
    extra: dict,
    np_ranks: int,
    threads: int,
    on_log,
) -> BedRun:
    """Run the bed deck already written to tmp/bed.in: continued from the restart points waiting
    in `.KEY.restart/` when they are this deck's, else from step 0 (through the wrapper deck when
    `every` > 0). The waiting restart points are dropped once used or found foreign."""
    engine = get_engine(target.backend)
    waiting = restart_dir(cache, target.bed_key)
    if (waiting / "bed.in").is_file() and (waiting / "bed.in").read_text() == deck_text:
        logs = _adopt(waiting, tmp)
        for f in _restart_files(tmp):
            deck = render_target(
                target, "bed_resume", resume_file=f.name, bed_restart_every_steps=every, **extra
            )
            (tmp / RESUME_DECK).write_text(deck.text)
            res = engine.run(
                tmp / RESUME_DECK, tmp, "log.bed", np=np_ranks, threads=threads, on_log=on_log
            )
            log = res.log_path
            line = bed_resume_line(log.read_text(errors="replace")) if log.exists() else None
            if line is not None:  # read: the continuation's own result, whatever it is
                return BedRun(res, line.step, f.name, logs, every)
            f.unlink()  # not read (cut by the kill): the older one, else from step 0
        _set_aside(tmp / "log.bed", tmp)
    shutil.rmtree(waiting, ignore_errors=True)
    name = "bed.in"
    if every > 0:
        (tmp / RUN_DECK).write_text(
            render_target(
                target,
                "bed_restart",
                bed_deck_file="bed.in",
                bed_restart_every_steps=every,
                **extra,
            ).text
        )
        name = RUN_DECK
    res = engine.run(tmp / name, tmp, "log.bed", np=np_ranks, threads=threads, on_log=on_log)
    return BedRun(res, None, None, tuple(sorted(p.name for p in tmp.glob("log.bed.part*"))), every)


def _adopt(waiting: Path, tmp: Path) -> tuple:
    """Move the waiting restart points and logs into the scratch folder; the log of the piece that
    was stopped becomes log.bed.partN. Returns the names of the earlier pieces' logs."""
    for p in waiting.iterdir():
        if p.name != "bed.in":
            shutil.move(str(p), str(tmp / p.name))
    _set_aside(tmp / "log.bed", tmp)
    return tuple(sorted(p.name for p in tmp.glob("log.bed.part*")))


def _set_aside(log: Path, tmp: Path) -> None:
    """log.bed -> log.bed.partN (the next free N), so the next engine run starts a new log.bed."""
    if not log.is_file():
        return
    n = 1 + len(list(tmp.glob("log.bed.part*")))
    log.rename(tmp / f"log.bed.part{n}")


def piece_facts(run: BedRun) -> dict:
    """What bed.json records of the restart points: the interval, and for a continued packing the
    step and file it continued from and the logs of the pieces before it."""
    out = {"restart_every_steps": run.restart_every_steps}
    if run.resumed_from_step is not None:
        out.update(
            resumed_from_step=run.resumed_from_step,
            resumed_from_file=run.restart_file,
            earlier_logs=list(run.earlier_logs),
        )
    return out
