"""One sink run, end to end: `run_scene(target, options)`: spec -> bed (cached) -> sink deck ->
engine -> trajectory -> result. The stages add their keys to one record or raise (RunFailed,
Interrupted); the record is written once, at the end, whatever happened.

Every check that can refuse a run (its options, the target and its templates, both decks rendered,
what the backend can do, the engine, the free disk space: `prepare_run`) passes before RUN_DIR is
created or changed. Files written into RUN_DIR then (docs/design.md, the run-folder contract):
spec.json (first), sink.in, bed.in / log.bed / bed.data (the bed as packed, the run folder's own
copy from the cache), log.sink, traj.raw, trajectory.csv, and result.json last and atomically: a
run is complete when result.json exists, and the result of an earlier run in the folder stays
until the new one replaces it.
"""

from __future__ import annotations

import json
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from orchestrator import scene as S
from orchestrator.core.errors import Interrupted, RunFailed, SinkdemError
from orchestrator.core.io import write_json_atomic, write_text
from orchestrator.decks.render import RenderedDeck, render_target
from orchestrator.engines.registry import get_engine
from orchestrator.run.bed_from import bed_of_run, link_run_bed
from orchestrator.run.bedcache import DamagedBed, set_aside
from orchestrator.run.beds import BedInfo
from orchestrator.run.facts import (
    RunOptions,
    base_result,
    check_free_space,
    check_options,
    default_run_dir,
    derived,
    effective_contact,
    provenance,
)
from orchestrator.run.progress import Progress, ThermoWatcher
from orchestrator.run.result import RunResult, write_result
from orchestrator.run.resume import PruningFeed, interrupted, resume_point, resume_run
from orchestrator.run.sink import finish_sink

__all__ = [
    "RunOptions",
    "run_scene",
    "prepare_run",
    "check_target",
    "expected_bed_steps",
    "effective_contact",
]


def _warm_imports() -> None:
    """Import what the analysis after the engine needs (pandas, scipy.stats: about 1 s) while the
    engine runs, so that it is not added to the run's wall time (docs/benchmarks.md, overhead)."""
    try:
        import scipy.stats  # noqa: F401

        from orchestrator.analysis import fit, kinematics  # noqa: F401
    except Exception:  # the analysis imports them again and reports the error there
        pass


@dataclass
class PreparedRun:
    """A run that passed every check (`prepare_run`): what it writes first, nothing written yet."""

    target: S.Target
    run_dir: Path
    spec_doc: dict
    sink_text: str


def check_target(target: S.Target) -> tuple[RenderedDeck, RenderedDeck]:
    """(bed deck, sink deck) of a target, rendered: a template that is missing, will not parse or
    refuses the input, and what the backend cannot do (render.render_deck), raise RenderError."""
    return render_target(target, "bed"), render_target(target, "sink")


def prepare_run(target: S.Target, opts: RunOptions) -> PreparedRun:
    """Every check that can refuse the run, before its folder is created or changed: the options
    (--np, --threads, --timeout), both decks (`check_target`), the engine's version (EngineError
    when it is not installed) and the free disk space (OSError naming the folder)."""
    check_options(opts)
    scene = target.scene
    run_dir = Path(opts.run_dir) if opts.run_dir else default_run_dir(target)
    bed_deck, sink_deck = check_target(target)
    prov = provenance(target.backend, opts.np_ranks, opts.threads)
    templates = {t.name: t for t in bed_deck.templates + sink_deck.templates}
    spec_doc = {
        "spec_hash": target.spec_hash,
        "bed_key": target.bed_key,
        "seed": scene.seed,
        **({"bed_origin": target.bed_origin.to_dict()} if target.bed_origin else {}),
        "scene": S.scene_dict(scene),
        "derived": derived(target),
        "provenance": prov,
        "templates": [vars(t) for t in sorted(templates.values(), key=lambda t: t.name)],
        "templates_mixed": len({t.origin for t in templates.values()}) > 1
        or any(t.origin == "user" for t in templates.values()),
    }
    check_free_space(target, run_dir)
    return PreparedRun(target, run_dir, spec_doc, sink_deck.text)


def run_scene(target: S.Target, opts: RunOptions | None = None) -> RunResult:
    """Run one target (scene, backend, templates: formed once, by its caller) with `opts`; returns
    the result as written to result.json, once, at the end. A stage that fails raises RunFailed
    and one stopped by a signal Interrupted; both end here as the result (status failed or
    interrupted). Invalid input raises (SpecError, RenderError) with the run folder as it was."""
    opts = opts or RunOptions()
    prep = prepare_run(target, opts)
    run_dir = prep.run_dir
    threading.Thread(target=_warm_imports, name="sinkdem-warm-imports", daemon=True).start()
    run_dir.mkdir(parents=True, exist_ok=True)
    resume = resume_point(run_dir, target.spec_hash)
    if resume is not None:  # the engine version of the run as it started
        prep.spec_doc = json.loads((run_dir / "spec.json").read_text())
    record = base_result(target, prep.spec_doc["provenance"]["engine_version"], opts)
    t_start = time.perf_counter()
    try:
        if resume is not None:
            record.update(resume_run(target, run_dir, resume, opts, record))
        else:
            record.update(_run_stages(prep, opts, record, t_start))
    except Interrupted as exc:
        record.update(
            interrupted(run_dir, target.spec_hash, exc.stage or "sink", exc),
            wall_s=time.perf_counter() - t_start,
        )
    except RunFailed as exc:
        record.update(exc.record())
    return write_result(run_dir, record)


def _run_stages(prep: PreparedRun, opts: RunOptions, record: dict, t_start: float) -> dict:
    """spec.json and sink.in, the bed stage, then the sink stage; returns the sink's record keys
    (the bed's origin added to `record`)."""
    target, run_dir = prep.target, prep.run_dir
    write_json_atomic(run_dir / "spec.json", prep.spec_doc)  # the run folder's first file
    write_text(run_dir / "sink.in", prep.sink_text)
    bar = Progress(
        enabled=opts.progress,
        label=opts.label or f"{target.scene.name} {target.backend}",
        sink=opts.progress_sink,
    )
    try:
        bed = _bed_stage(target, run_dir, opts, bar)
    except RunFailed as exc:
        exc.facts["wall_s"] = time.perf_counter() - t_start
        raise
    if target.bed_origin is not None:  # the engine that packed it, as found
        record["bed_origin"] = target.bed_origin.to_dict(bed.backend)
    return _sink_stage(target, run_dir, opts, bar, bed, t_start)


def _bed_into(target: S.Target, run_dir: Path, opts: RunOptions, **watch) -> BedInfo:
    """The bed from the cache (or packed) and its own copy in the run folder; a cache entry found
    damaged while it is copied is set aside and the bed packed again, once."""
    for attempt in (1, 2):
        bed = bed_of_run(
            target, cache_dir=opts.bed_cache, np_ranks=opts.np_ranks, threads=opts.threads, **watch
        )
        try:
            link_run_bed(target, bed, run_dir)  # rewritten for this engine when another packed it
            return bed
        except DamagedBed as exc:
            if attempt == 2:
                raise
            set_aside(exc.entry, exc.reason)
    raise AssertionError("unreachable")


def _bed_stage(target: S.Target, run_dir: Path, opts: RunOptions, bar) -> BedInfo:
    """The bed from the cache or packed now; RunFailed (stage bed) when it cannot be had,
    Interrupted as the engine raises it."""
    bed_watch = ThermoWatcher(bar, phase="bed", x_column="Step", x_total=expected_bed_steps(target))

    def on_attempt(n: int, friction: float) -> None:  # target protocol: one bar per packed bed
        bed_watch.restart(phase=f"bed#{n}" if n > 1 else "bed")

    try:
        return _bed_into(target, run_dir, opts, on_log=bed_watch.feed, on_attempt=on_attempt)
    except Interrupted as exc:
        bar.close()
        exc.stage = "bed"
        raise
    except SinkdemError as exc:
        bar.close()
        raise RunFailed(
            "bed", getattr(exc, "error_line", None) or str(exc), message=str(exc)
        ) from exc


def _sink_stage(
    target: S.Target, run_dir: Path, opts: RunOptions, bar, bed: BedInfo, t_start: float
) -> dict:
    """The sink deck on the engine, then its output turned into the record keys (finish_sink)."""
    watch = ThermoWatcher(
        bar, phase="sink", x_column="v_t_rel", x_total=target.derived.expected_sink_time_s
    )
    engine = get_engine(target.backend, opts.engine_mode)
    try:
        res = engine.run(
            run_dir / "sink.in",
            run_dir,
            "log.sink",
            np=opts.np_ranks,
            threads=opts.threads,
            on_log=PruningFeed(watch.feed, run_dir),
            timeout_s=opts.timeout_s,
        )
    finally:
        bar.close()
    return finish_sink(target, run_dir, res, bed, time.perf_counter() - t_start)


def expected_bed_steps(target: S.Target) -> int:
    """Steps the target's bed is expected to settle in (scene.numbers.expected_bed_steps, the
    estimator's rule)."""
    return S.expected_bed_steps(target.derived)
