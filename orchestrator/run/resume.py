"""Resume: whether a run folder can be continued (same spec, no result, restart points on disk), the
continuation of a killed sink run, and the record keys of an interrupted run (where it continues).
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Optional

from orchestrator import scene as S
from orchestrator.core.errors import Interrupted
from orchestrator.core.io import write_atomic, write_json_atomic, write_text
from orchestrator.decks.render import render_target
from orchestrator.decks.variables import TRAJ_FILE
from orchestrator.engines.registry import get_engine
from orchestrator.readers.markers import release_line
from orchestrator.run.bed_from import bed_of_run
from orchestrator.run.facts import RunOptions
from orchestrator.run.progress import Progress, ThermoWatcher
from orchestrator.run.result import read_result
from orchestrator.run.restart_points import (  # noqa: F401 (the names resume has always had)
    KEEP_RESTART_POINTS,
    prune_restart_points,
    restart_points,
)
from orchestrator.run.sink import finish_sink


class PruningFeed:
    """The sink's on_log: each chunk of the engine's log to `feed`, then the restart points beyond
    the newest KEEP_RESTART_POINTS removed. The engine's supervisor reads the log once per poll, so
    a run keeps at most KEEP_RESTART_POINTS plus the restart points of one poll interval. A removal
    that fails (a read-only or vanished folder) is left for the next chunk: it never stops a run."""

    def __init__(self, feed, run_dir: Path):
        self.feed, self.run_dir = feed, Path(run_dir)

    def __call__(self, text: str) -> None:
        self.feed(text)
        try:
            prune_restart_points(self.run_dir)
        except OSError:
            pass


@dataclass
class ResumePoint:
    restart_files: list  # newest first: (step, path)
    t_release_s: float
    energy_bound_J: float
    attempt: int
    zc0_m: float = 0.0


def resume_point(run_dir: Path, spec_hash_: str) -> Optional[ResumePoint]:
    """A run folder to continue: same spec, no finished result (none, or one that says interrupted
    or failed), a release line and restart points on disk."""
    done = read_result(run_dir)
    if done is not None and done.finished:
        return None
    return _restart_point(run_dir, spec_hash_)


def _restart_point(run_dir: Path, spec_hash_: str) -> Optional[ResumePoint]:
    """The newest restart points of a sink of this spec in `run_dir`, whatever result.json says."""
    spec_f, log = run_dir / "spec.json", run_dir / "log.sink"
    if not spec_f.exists() or not log.exists():
        return None
    try:
        if json.loads(spec_f.read_text()).get("spec_hash") != spec_hash_:
            return None
    except (OSError, json.JSONDecodeError):
        return None
    rel = release_line(log.read_text(errors="replace"))
    files = restart_points(run_dir)
    if rel is None or not files:
        return None
    attempt = 1 + len(list(run_dir.glob("log.sink.resume*")))
    return ResumePoint(files, rel.t_release_s, rel.energy_bound_J, attempt, rel.zc0_m)


def resume_run(
    target: S.Target, run_dir: Path, rp: ResumePoint, opts: RunOptions, record: dict
) -> dict:
    """Continue a killed sink run from its newest readable restart point; returns the sink's record
    keys (sink.finish_sink), having added to `record` the bed's origin and the step it continued
    from. Interrupted and RunFailed as the sink stage raises them (the runner records them)."""
    spec_doc = json.loads((run_dir / "spec.json").read_text())
    t_start = time.perf_counter()
    try:
        bed = bed_of_run(
            target, cache_dir=opts.bed_cache, np_ranks=opts.np_ranks, threads=opts.threads
        )
    except Interrupted as exc:
        exc.stage = "bed"
        raise
    if target.bed_origin is not None:  # the engine that packed it, as found
        record["bed_origin"] = target.bed_origin.to_dict(bed.backend)
    res = None
    for step, path in rp.restart_files:
        record["resumed_from_step"] = step
        res, name, log_name = _resume_from(target, run_dir, rp, opts, step, path)
        error = res.error_line or ""
        if res.ok or "read_restart" not in error and "restart" not in error:
            break
        path.unlink(missing_ok=True)  # cut by the kill: fall back to the previous one
    _drop_repeated_rows(run_dir / TRAJ_FILE)
    spec_doc.setdefault("resumed", []).append(
        {
            "from_step": step,
            "restart_file": path.name,
            "deck": name,
            "log": log_name,
            "utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        }
    )
    write_json_atomic(run_dir / "spec.json", spec_doc)
    return finish_sink(
        target, run_dir, res, bed, time.perf_counter() - t_start, release_log=run_dir / "log.sink"
    )


def _resume_from(
    target: S.Target, run_dir: Path, rp: ResumePoint, opts: RunOptions, step: int, path: Path
):
    """(engine result, deck name, log name) of the sink continued from restart file `path`."""
    raw = run_dir / TRAJ_FILE
    if raw.exists():  # drop rows written after the restart point: they are written again
        lines = raw.read_text().splitlines(keepends=True)
        keep = [
            ln
            for ln in lines
            if ln.startswith("#") or (ln.split() and int(float(ln.split()[0])) <= step)
        ]
        write_atomic(raw, "".join(keep))
    deck = render_target(
        target,
        "sink",
        resume=True,
        resume_file=path.name,
        resume_t_release_s=rp.t_release_s,
        resume_energy_bound_J=rp.energy_bound_J,
        resume_zc0_m=rp.zc0_m,
    )
    name, log_name = f"sink.resume{rp.attempt}.in", f"log.sink.resume{rp.attempt}"
    write_text(run_dir / name, deck.text)
    label = opts.label or f"{target.scene.name} {target.backend} (resumed)"
    bar = Progress(enabled=opts.progress, label=label, sink=opts.progress_sink)
    watch = ThermoWatcher(
        bar, phase="sink", x_column="v_t_rel", x_total=target.derived.expected_sink_time_s
    )
    try:
        res = get_engine(target.backend, opts.engine_mode).run(
            run_dir / name,
            run_dir,
            log_name,
            np=opts.np_ranks,
            threads=opts.threads,
            on_log=PruningFeed(watch.feed, run_dir),
            timeout_s=opts.timeout_s,
        )
    finally:
        bar.close()
    return res, name, log_name


def _drop_repeated_rows(raw: Path) -> None:
    """traj.raw with each step once: a resumed deck prints the restart point's own step again when
    it falls on an output step (a restart point is a whole number of rest checks, which are whole
    numbers of trajectory intervals); the first row of a step is kept."""
    if not raw.exists():
        return
    seen, keep = set(), []
    for ln in raw.read_text().splitlines(keepends=True):
        parts = ln.split()
        if ln.startswith("#") or not parts:
            keep.append(ln)
        elif parts[0] not in seen:
            seen.add(parts[0])
            keep.append(ln)
    write_atomic(raw, "".join(keep))


def interrupted(run_dir: Path, spec_hash_: str, stage: str, exc: Interrupted) -> dict:
    """The record keys of a run stopped by a signal or a cancelled Slurm step: where it stopped and
    where running it again continues (the newest restart point of the sink, else the stage's
    start)."""
    rp = _restart_point(run_dir, spec_hash_) if stage == "sink" else None
    if stage == "bed":
        resume = {
            "stage": "bed",
            "from_step": 0,
            "restart_file": None,
            "from": "bed packing starts again, from its last restart point if it wrote one "
            "(docs/scenes.md, restart points of bed packing)",
        }
    elif rp is not None:
        step, path = rp.restart_files[0]
        resume = {
            "stage": "sink",
            "from_step": step,
            "restart_file": path.name,
            "from": f"the sink continues from its restart point at step {step}",
        }
    else:
        resume = {
            "stage": "sink",
            "from_step": 0,
            "restart_file": None,
            "from": "the sink starts again on the cached bed (no restart point yet: "
            "output.checkpoint_interval_s sets their interval)",
        }
    return {
        "status": "interrupted",
        "stage": stage,
        "signal": exc.signal_name,
        "message": f"interrupted: {exc}; run it again to continue ({resume['from']})",
        "resume": resume,
    }
