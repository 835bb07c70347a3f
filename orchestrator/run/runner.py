"""One sink run, end to end: spec -> bed (cached) -> sink deck -> engine -> trajectory -> result.

Every check that can refuse a run (its options, the target and its templates, both decks rendered,
what the backend can do, the engine, the free disk space: `prepare_run`) passes before RUN_DIR is
created or changed. Files written into RUN_DIR then (docs/design.md, the run-folder contract):
spec.json (first), sink.in, bed.in / log.bed / bed.data (the bed as packed, the run folder's own
copy from the cache), log.sink, traj.raw, trajectory.csv, and result.json last and atomically: a
run is complete when result.json exists, and the result of an earlier run in the folder stays
until the new one replaces it.
"""
from __future__ import annotations

import threading
import time
from dataclasses import dataclass
from pathlib import Path

from orchestrator import scene as S
from orchestrator.core.errors import Interrupted, SinkdemError
from orchestrator.core.io import write_json_atomic, write_text
from orchestrator.decks.render import RenderedDeck, render_target
from orchestrator.engines.registry import get_engine
from orchestrator.run.bed_from import bed_of_run, link_run_bed
from orchestrator.run.bedcache import DamagedBed, set_aside
from orchestrator.run.beds import BedInfo
from orchestrator.run.facts import (RunOptions, base_result, check_free_space, check_options,
                                    default_run_dir, derived, effective_contact, provenance)
from orchestrator.run.progress import Progress, ThermoWatcher
from orchestrator.run.result import write_result
from orchestrator.run.resume import interrupted, resume_point, resume_run
from orchestrator.run.sink import finish_sink

__all__ = ["RunOptions", "run_scene", "prepare_run", "check_target", "expected_bed_steps",
           "effective_contact"]


def _warm_imports() -> None:
    """Import what the analysis after the engine needs (pandas, scipy.stats: about 1 s) while the
    engine runs, so that it is not added to the run's wall time (docs/benchmarks.md, overhead)."""
    try:
        import scipy.stats  # noqa: F401

        from orchestrator.analysis import fit, kinematics  # noqa: F401
    except Exception:       # the analysis imports them again and reports the error there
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


def prepare_run(scene: S.Scene, run_dir: Path | str | None, opts: RunOptions) -> PreparedRun:
    """Every check that can refuse the run, before its folder is created or changed: the options
    (--np, --threads, --timeout), both decks (`check_target`), the engine's version (EngineError
    when it is not installed) and the free disk space (OSError naming the folder)."""
    check_options(opts)
    target = S.Target.of(scene, opts.backend, opts.templates_dir)
    run_dir = Path(run_dir) if run_dir else default_run_dir(scene, opts.backend)
    bed_deck, sink_deck = check_target(target)
    prov = provenance(scene, opts.backend, opts.np_ranks, opts.threads)
    templates = {t.name: t for t in bed_deck.templates + sink_deck.templates}
    spec_doc = {
        "spec_hash": target.spec_hash, "bed_key": target.bed_key, "seed": scene.seed,
        **({"bed_origin": target.bed_origin.to_dict()} if target.bed_origin else {}),
        "scene": S.scene_dict(scene), "derived": derived(target), "provenance": prov,
        "templates": [vars(t) for t in sorted(templates.values(), key=lambda t: t.name)],
        "templates_mixed": len({t.origin for t in templates.values()}) > 1 or
                           any(t.origin == "user" for t in templates.values()),
    }
    check_free_space(target, run_dir)
    return PreparedRun(target, run_dir, spec_doc, sink_deck.text)


def run_scene(scene: S.Scene, run_dir: Path | str | None = None, opts: RunOptions | None = None) -> dict:
    """Run one scene (on opts.backend with opts.templates_dir: its Target, formed here once); returns
    result.json's content. Engine failures give status 'failed'; invalid input raises (SpecError,
    RenderError) with the run folder as it was."""
    opts = opts or RunOptions()
    prep = prepare_run(scene, run_dir, opts)
    target, run_dir = prep.target, prep.run_dir
    threading.Thread(target=_warm_imports, name="sinkdem-warm-imports", daemon=True).start()
    run_dir.mkdir(parents=True, exist_ok=True)
    resume = resume_point(run_dir, target.spec_hash)
    if resume is not None:
        return resume_run(target, run_dir, resume, opts)
    write_json_atomic(run_dir / "spec.json", prep.spec_doc)  # the run folder's first file
    write_text(run_dir / "sink.in", prep.sink_text)
    bar = Progress(enabled=opts.progress, label=opts.label or f"{scene.name} {opts.backend}",
                   sink=opts.progress_sink)
    t_start = time.perf_counter()
    base = base_result(target, prep.spec_doc["provenance"]["engine_version"], opts)
    bed = _bed_stage(target, run_dir, opts, bar, base, t_start)
    if isinstance(bed, dict):  # the bed stage failed or was interrupted: its result
        return bed
    if target.bed_origin is not None:  # the engine that packed it, as found
        base["bed_origin"] = target.bed_origin.to_dict(bed.backend)
    return _sink_stage(target, run_dir, opts, bar, bed, base, t_start)


def _bed_into(target: S.Target, run_dir: Path, opts: RunOptions, **watch) -> BedInfo:
    """The bed from the cache (or packed) and its own copy in the run folder; a cache entry found
    damaged while it is copied is set aside and the bed packed again, once."""
    for attempt in (1, 2):
        bed = bed_of_run(target, cache_dir=opts.bed_cache, np_ranks=opts.np_ranks,
                         threads=opts.threads, **watch)
        try:
            link_run_bed(target, bed, run_dir)  # rewritten for this engine when another packed it
            return bed
        except DamagedBed as exc:
            if attempt == 2:
                raise
            set_aside(exc.entry, exc.reason)
    raise AssertionError("unreachable")


def _bed_stage(target: S.Target, run_dir: Path, opts: RunOptions, bar, base: dict, t_start: float):
    """The bed from the cache or packed now; on failure or interruption the run's result instead."""
    try:
        bed_watch = ThermoWatcher(bar, phase="bed", x_column="Step",
                                  x_total=expected_bed_steps(target))

        def on_attempt(n: int, friction: float) -> None:  # target protocol: one bar per packed bed
            bed_watch.restart(phase=f"bed#{n}" if n > 1 else "bed")

        return _bed_into(target, run_dir, opts, on_log=bed_watch.feed, on_attempt=on_attempt)
    except Interrupted as exc:
        bar.close()
        return interrupted(run_dir, base, "bed", exc, time.perf_counter() - t_start)
    except SinkdemError as exc:
        bar.close()
        return write_result(run_dir, {**base, "status": "failed", "stage": "bed",
                                      "error": getattr(exc, "error_line", None) or str(exc),
                                      "message": str(exc), "wall_s": time.perf_counter() - t_start})


def _sink_stage(target: S.Target, run_dir: Path, opts: RunOptions, bar, bed: BedInfo, base: dict,
                t_start: float) -> dict:
    watch = ThermoWatcher(bar, phase="sink", x_column="v_t_rel", x_total=target.derived.expected_sink_time_s)
    engine = get_engine(target.backend, opts.engine_mode)
    try:
        res = engine.run(run_dir / "sink.in", run_dir, "log.sink", np=opts.np_ranks, threads=opts.threads,
                         on_log=watch.feed, timeout_s=opts.timeout_s)
    except Interrupted as exc:
        return interrupted(run_dir, base, "sink", exc, time.perf_counter() - t_start)
    finally:
        bar.close()
    return finish_sink(target, run_dir, res, bed, base, time.perf_counter() - t_start)


def expected_bed_steps(target: S.Target) -> int:
    """Steps the target's bed is expected to settle in (scene.numbers.expected_bed_steps, the
    estimator's rule)."""
    return S.expected_bed_steps(target.derived)




