"""`sinkdem presets, render, run, bed, templates, estimate`: one scene (or one campaign file's
estimate). The commands on what a run wrote are in cli/file_cmds.py."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from orchestrator.cli.output import (
    _at_least_one,
    _campaign_warnings,
    _print_json,
    _scene,
    _templates_arg,
    bed_summary,
)
from orchestrator.core.errors import EXIT_INTERRUPTED, SpecError


def cmd_presets(args) -> int:
    from orchestrator.campaign.estimate import estimate_scene
    from orchestrator.run.progress import fmt_duration
    from orchestrator.scene import load_scene, preset_names

    rows = []
    for name in preset_names():
        s = load_scene(name)
        est = estimate_scene(s, backend=args.backend)
        rows.append({"preset": name, "description": s.description, **est.to_dict()})
    if args.json:
        _print_json(rows)
        return 0
    print(
        f"{'preset':10s} {'beads':>8s} {'dt [s]':>10s} {'steps':>10s} {'particle-steps':>15s} "
        f"{'predicted wall':>15s}  description"
    )
    for r in rows:
        print(
            f"{r['preset']:10s} {r['particles']:8d} {r['timestep_s']:10.3g} {r['steps']:10d} "
            f"{r['particle_steps']:15.3g} {fmt_duration(r['predicted_wall_s']):>15s}  "
            f"{r['description']}"
        )
    print(
        f"\npredicted on one core of this machine for --backend {args.backend}, bed packing "
        f"included; "
        "basis in docs/scenes.md"
    )
    return 0


def cmd_render(args) -> int:
    from orchestrator.decks.render import render_target
    from orchestrator.run.runner import effective_contact
    from orchestrator.scene import Target, scene_dict
    from orchestrator.engines.registry import engine_warnings

    scene = _scene(args, g_eff=args.g_eff, seed=args.seed)
    tdir = _templates_arg(args)
    target = Target.of(scene, args.backend, tdir)
    decks = {k: render_target(target, k) for k in ("bed", "sink")}
    warns = engine_warnings(target)
    for w in warns:
        print(f"warning: {w}", file=sys.stderr)
    if args.output:
        out = Path(args.output)
        out.mkdir(parents=True, exist_ok=True)
        for k, d in decks.items():
            (out / f"{k}.in").write_text(d.text)
        (out / "spec.json").write_text(
            json.dumps(
                {"scene": scene_dict(scene), "effective_contact": effective_contact(target)},
                indent=2,
            )
            + "\n"
        )
    if args.json:
        _print_json(
            {
                "decks": {k: d.text for k, d in decks.items()},
                "warnings": warns,
                "templates": [vars(t) for d in decks.values() for t in d.templates],
            }
        )
    elif not args.output:
        for k, d in decks.items():
            print(f"# ===== {k}.in =====")
            print(d.text)
    else:
        print(f"wrote {', '.join(f'{k}.in' for k in decks)} to {args.output}")
    return 0


def cmd_run(args) -> int:
    scene = _scene(args, g_eff=args.g_eff, seed=args.seed)  # validate before the heavy imports
    tdir = _templates_arg(args)
    from orchestrator.run.runner import RunOptions, run_scene
    from orchestrator.scene import Target

    target = Target.of(scene, args.backend, tdir)
    opts = RunOptions(
        run_dir=args.output,
        np_ranks=args.np,
        threads=args.threads,
        bed_cache=args.bed_cache,
        progress=not args.no_progress,
        timeout_s=args.timeout,
    )
    from orchestrator.engines.registry import engine_warnings
    from orchestrator.run.bed_from import check_given_bed

    check_given_bed(scene, args.backend, tdir, args.bed_cache)  # a named bed not there: exit 2
    for w in engine_warnings(target):
        print(f"warning: {w}", file=sys.stderr)
    typed = run_scene(target, opts)
    result = typed.to_dict()
    if result.get("warning"):
        print(f"warning: {result['warning']}", file=sys.stderr)
    if args.json:
        _print_json(result)
    else:
        _print_result(result)
    from orchestrator.run.result import RunStatus

    if typed.status is RunStatus.interrupted:
        print(f"sinkdem: {typed.message}", file=sys.stderr)
        return EXIT_INTERRUPTED
    ok = typed.finished
    if not ok:
        print(
            f"error: {typed.message or typed.error} (run folder {typed.run_dir})", file=sys.stderr
        )
    return 0 if ok else 1


def _print_result(r: dict) -> None:
    print(
        f"status        {r['status']}"
        + (f"  ({r.get('stop_reason')})" if r.get("stop_reason") else "")
    )
    if r.get("resume"):
        print(f"stage         {r.get('stage')}; resume: {r['resume']['from']}")
    if r.get("error"):
        print(f"error         {r['error']}")
    for key, unit in (
        ("z_sink_m", "m"),
        ("t_sink_s", "s"),
        ("v_max_m_s", "m/s"),
        ("a_peak_m_s2", "m/s2"),
        ("kappa_N_m", "N/m"),
        ("g_eff_m_s2", "m/s2"),
        ("particles", ""),
        ("steps", ""),
        ("wall_s", "s"),
        ("particle_steps_per_s", ""),
    ):
        v = r.get(key)
        if v is None:
            continue
        print(f"{key:13s} {v:.6g} {unit}" if isinstance(v, float) else f"{key:13s} {v} {unit}")
    print(f"run dir       {r.get('run_dir')}")


def cmd_templates(args) -> int:
    from orchestrator.decks.render import copy_template, list_templates
    from orchestrator.decks.variables import templates_doc

    if args.action == "list":
        rows = list_templates(_templates_arg(args))
        if args.json:
            _print_json(rows)
        else:
            for r in rows:
                print(f"{r['name']:28s} {r['origin']:8s} {', '.join(r['variables'])}")
        return 0
    if args.action == "copy":
        if not args.name or not args.dir:
            raise SpecError(
                "templates copy NAME DIR: both NAME and DIR are required",
                path="templates copy",
                value=None,
                valid="NAME DIR",
            )
        print(copy_template(args.name, args.dir))
        return 0
    if args.action == "doc":
        text = templates_doc()
        if args.name:
            Path(args.name).write_text(text)
        else:
            sys.stdout.write(text)
        return 0
    raise SpecError(
        f"templates {args.action!r}: valid: list, copy, doc",
        path="templates",
        value=args.action,
        valid="list|copy|doc",
    )


def cmd_estimate(args) -> int:
    """Particles, steps and predicted wall time of a scene, or of every run of a campaign file."""
    from orchestrator.campaign.estimate import _is_campaign_file

    _at_least_one("--np", args.np)
    if _is_campaign_file(args.scene):
        return _estimate_campaign_file(args)
    return _estimate_scene(args)


def _estimate_campaign_file(args) -> int:
    """`sinkdem estimate CAMPAIGN.toml`: the runs, beds and predicted wall time of the campaign."""
    from orchestrator.campaign.estimate import estimate_campaign
    from orchestrator.campaign.model import load_campaign
    from orchestrator.run.progress import fmt_duration as _fmt_time

    if args.set or args.g_eff is not None:
        raise SpecError(
            "--set/--g-eff apply to a scene, not to a campaign file; valid: edit the "
            "campaign's [set] table",
            path="--set",
            value=args.set or args.g_eff,
            valid="a scene",
        )
    # --backend given on the command line wins; else the campaign file's own backend
    c = load_campaign(args.scene, backend=args.backend, templates=getattr(args, "templates", None))
    if args.np is not None:
        c.np_ranks = args.np
    _campaign_warnings(c)
    ce = estimate_campaign(c.runs, c.jobs, np_ranks=c.np_ranks)
    if args.json:
        _print_json(ce.to_dict())
        return 0
    print(f"campaign         {c.name} ({c.backend}): {ce.runs} runs on {ce.beds} beds")
    print(f"particle-steps   {ce.particle_steps:.4g}")
    print(
        f"predicted wall   {_fmt_time(ce.predicted_wall_s)} with {ce.jobs} job(s) x "
        f"{c.np_ranks} rank(s) "
        f"({_fmt_time(ce.one_core_s)} on one core)"
    )
    return 0


def _estimate_scene(args) -> int:
    """`sinkdem estimate SCENE`: particles, timestep, steps and wall time, on one core and --np."""
    from orchestrator.campaign.estimate import estimate, mpi_speedup
    from orchestrator.engines.registry import DEFAULT_ENGINE
    from orchestrator.run.progress import fmt_duration as _fmt_time
    from orchestrator.scene import Target

    scene = _scene(args, g_eff=args.g_eff)
    args.backend = args.backend or DEFAULT_ENGINE
    e = estimate(Target.of(scene, args.backend))
    np_ranks = args.np or 1
    speedup = mpi_speedup(np_ranks, args.backend)
    on_np = e.predicted_wall_s / speedup
    if args.json:
        _print_json({**e.to_dict(), "np_ranks": np_ranks, "predicted_wall_np_s": on_np})
        return 0
    print(
        f"scene            {scene.name} ({args.backend}, g_eff = {scene.g_eff_m_s2:g} m/s2, Pi = "
        f"{e.Pi:.3g})"
    )
    print(f"particles        {e.particles}")
    print(f"timestep         {e.timestep_s:.4g} s")
    print(
        f"steps            bed {e.bed_steps}, sink {e.sink_steps} (expected t_sink "
        f"{e.expected_t_sink_s:.3g} s)"
    )
    print(f"particle-steps   {e.particle_steps:.4g}")
    print(
        f"predicted wall   {_fmt_time(e.predicted_wall_s)} (bed {_fmt_time(e.bed_wall_s)} once "
        f"per bed, "
        f"sink {_fmt_time(e.sink_wall_s)}) on one core"
    )
    if np_ranks > 1:
        print(
            f"{f'on {np_ranks} ranks':<17}{_fmt_time(on_np)} (measured MPI speed-up "
            f"{speedup:.2f}, data/throughput.json)"
        )
    return 0


def cmd_bed(args) -> int:
    """The bed of a scene alone: packed now or found in the bed cache (run/beds.py ensure_bed);
    prints its key, its core packing by centres and by solid volume, its steps and its wall time."""
    scene = _scene(args, g_eff=args.g_eff, seed=args.seed)  # validate before the heavy imports
    _at_least_one("--np", args.np)
    _at_least_one("--threads", args.threads)
    if args.restart_steps is not None and args.restart_steps < 0:
        raise SpecError(
            f"--restart-steps = {args.restart_steps}: valid: an integer >= 0 (0 = none)",
            path="--restart-steps",
            value=args.restart_steps,
            valid=">= 0",
        )
    info = _pack_bed(args, scene)
    doc = bed_summary(info)
    if args.json:
        _print_json(doc)
    else:
        _print_bed(info, doc)
    return 0


def _pack_bed(args, scene):
    """The BedInfo of the scene's bed, packed now (with a progress bar) or found in the cache."""
    from orchestrator.run.beds import ensure_bed
    from orchestrator.run.progress import Progress, ThermoWatcher
    from orchestrator.run.runner import expected_bed_steps
    from orchestrator.scene import Target

    target = Target.of(scene, args.backend, _templates_arg(args))
    bar = Progress(
        enabled=not args.no_progress and not args.json, label=f"{scene.name} {args.backend} bed"
    )
    watch = ThermoWatcher(bar, phase="bed", x_column="Step", x_total=expected_bed_steps(target))
    try:
        return ensure_bed(
            target,
            cache_dir=args.bed_cache,
            np_ranks=args.np,
            threads=args.threads,
            on_log=watch.feed,
            restart_every_steps=args.restart_steps,
            on_attempt=lambda n, mu: watch.restart(f"bed#{n}" if n > 1 else "bed"),
        )
    finally:
        bar.close()


def _print_bed(info, doc: dict) -> None:
    """The text lines of `sinkdem bed`: key, beads, packing fractions, steps, wall, restart."""
    how = "found in the bed cache" if info.reused else "packed"
    print(f"bed           {info.key} ({how}: {info.path})")
    named = (("target", info.target_packing_fraction), ("settling friction", info.settle_friction))
    extra = "".join(f", {name} {v:g}" for name, v in named if v is not None)
    print(f"beads         {info.bead_count} ({info.backend}, {info.protocol}{extra})")
    for k in ("packing_fraction_centres", "packing_fraction_volume"):
        mark = "  (of record)" if k.endswith(info.packing_measure) else ""
        print(f"{k[17:]:13s} {doc[k]:.4f}{mark}" if doc[k] is not None else f"{k[17:]:13s} -")
    print(f"steps         {info.settle_steps} (settling; {len(info.attempts) or 1} bed(s) packed)")
    print(f"wall          {info.wall_s:.1f} s" + (" (when it was packed)" if info.reused else ""))
    if info.resumed_from_step is not None:
        print(f"restart       continued from its restart point at step {info.resumed_from_step}")
