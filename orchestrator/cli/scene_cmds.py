"""`sinkdem presets, render, run, bed, fit, predict, parse-log, templates, estimate`: one scene or
one file."""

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


def cmd_fit(args) -> int:
    """Kinematics, kappa (Eq. 2, Eq. 4) and kappa with eta (Eq. 1) of one trajectory.csv.

    Exit 1 with the reason on stderr when the trajectory does not come to rest (no t_sink or
    z_sink) or a fit cannot be made; the fits that could be made are still printed."""
    from orchestrator.core.errors import FitError
    from orchestrator.analysis.fit import fit_kappa, fit_kappa_eta
    from orchestrator.scene.gravity import parse_g_eff
    from orchestrator.analysis.kinematics import load_trajectory, sink_kinematics

    if not Path(args.trajectory).is_file():
        raise SpecError(
            f"TRAJECTORY {args.trajectory!r}: no such file",
            path="TRAJECTORY",
            value=args.trajectory,
            valid="an existing trajectory.csv",
        )
    g = parse_g_eff(args.g_eff, path="--g-eff")
    traj = load_trajectory(args.trajectory)
    kin = sink_kinematics(traj, g)
    kf = fit_kappa(traj, g, args.mass, args.lambda_m)
    try:
        ke = fit_kappa_eta(traj, g, args.mass, args.lambda_m)
        eq1_error = None
    except FitError as exc:
        ke, eq1_error = None, str(exc)
    out = {
        "kinematics": kin.to_dict(),
        "kappa": kf.to_dict(),
        "eq1": ke.to_dict() if ke is not None else None,
    }
    if args.json:
        _print_json(out)
    else:
        print(f"at rest          {kin.at_rest}")
        if kin.t_sink_s is not None:
            print(f"t_sink           {kin.t_sink_s:.6g} s")
            print(f"z_sink           {kin.z_sink_m:.6g} m")
        print(f"v_max            {kin.v_max_m_s:.6g} m/s")
        print(f"kappa (a(z))     {kf.kappa_az_N_m:.6g} +- {kf.kappa_az_se_N_m:.2g} N/m")
        print(f"kappa (energy)   {kf.kappa_energy_N_m:.6g} +- {kf.kappa_energy_se_N_m:.2g} N/m")
        print(f"alpha (a(z))     {kf.alpha_az_N_s2_m2:.6g} N s2/m2   c = {kf.c_az:.4g}")
        if ke is not None:
            print(f"Eq. 1 kappa      {ke.kappa_N_m:.6g} +- {ke.kappa_se_N_m:.2g} N/m")
            print(f"Eq. 1 eta        {ke.eta_kg_m:.6g} +- {ke.eta_se_kg_m:.2g} kg/m")
            for key, label, unit in (
                ("z_sink_eq1_m", "z_sink Eq. 1", "m"),
                ("z_sink_eq7_m", "z_sink Eq. 7", "m"),
                ("t_sink_eq1_s", "t_sink Eq. 1", "s"),
                ("t_sink_eq6_s", "t_sink Eq. 6", "s"),
            ):
                val = getattr(ke, key)
                print(f"{label:16s} {val:.6g} {unit}" if val is not None else f"{label:16s} -")
    if eq1_error:
        print(
            f"sinkdem fit: warning: Eq. 1 fit (kappa with eta) not made: {eq1_error}",
            file=sys.stderr,
        )
    if not kin.at_rest:
        print(
            f"sinkdem fit: error: {args.trajectory}: the intruder does not come to rest: |v| <= "
            f"{kin.v_threshold_m_s:.3g} m/s never holds for {kin.t_hold_s:.3g} s after the peak "
            f"speed "
            f"(record ends at t = {float(traj['t_s'].iloc[-1]):.6g} s, "
            f"v_max {kin.v_max_m_s:.3g} m/s); no t_sink or z_sink. Run longer (stop.max_time_s) or "
            f"check the stop rule (docs/physics.md).",
            file=sys.stderr,
        )
        return 1
    return 0


def cmd_predict(args) -> int:
    from orchestrator.scene.gravity import parse_g_eff
    from orchestrator.analysis.solver import predict

    g = parse_g_eff(args.g_eff, path="--g-eff") if args.g_eff is not None else None
    p = predict(args.alpha, args.lambda_m, args.mass, eta_kg_m=args.eta, g_eff_m_s2=g)
    if args.json:
        _print_json(p.to_dict())
    elif p.status != "finite":
        print(p.message)
    else:
        print(f"z_sink {p.z_sink_eq7_m:.4g} m  (Eq. 7, c = alpha lambda / m = {p.c:.4g})")
        if p.t_sink_eq6_s is not None:
            print(f"t_sink {p.t_sink_eq6_s:.4g} s  (Eq. 6 at g_eff = {g:g} m/s2)")
        if p.v_max_eq4_m_s is not None:
            print(f"v_max  {p.v_max_eq4_m_s:.4g} m/s (Eq. 4)")
        if p.z_sink_ode_m is not None:
            print(
                f"with drag eta = {args.eta:g} kg/m: z_sink {p.z_sink_ode_m:.4g} m"
                + (f", t_sink {p.t_sink_ode_s:.4g} s" if p.t_sink_ode_s is not None else "")
                + " (Eq. 1)"
            )
    if p.status != "finite":
        print(f"sinkdem predict: error: {p.message}", file=sys.stderr)
        return 1
    return 0


def cmd_parse_log(args) -> int:
    from orchestrator.readers.parse import parse_log_command

    sys.stdout.write(parse_log_command(args.log, args.run, args.format))
    return 0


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
    from orchestrator.campaign.estimate import (
        _is_campaign_file,
        estimate,
        estimate_campaign,
        mpi_speedup,
    )
    from orchestrator.scene import Target
    from orchestrator.run.progress import fmt_duration as _fmt_time

    _at_least_one("--np", args.np)
    if _is_campaign_file(args.scene):
        from orchestrator.campaign.model import load_campaign

        if args.set or args.g_eff is not None:
            from orchestrator.core.errors import SpecError

            raise SpecError(
                "--set/--g-eff apply to a scene, not to a campaign file; valid: edit the "
                "campaign's [set] table",
                path="--set",
                value=args.set or args.g_eff,
                valid="a scene",
            )
        # --backend given on the command line wins; else the campaign file's own backend
        c = load_campaign(
            args.scene, backend=args.backend, templates=getattr(args, "templates", None)
        )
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
    scene = _scene(args, g_eff=args.g_eff)
    from orchestrator.engines.registry import DEFAULT_ENGINE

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


def cmd_snapshot(args) -> int:
    """`sinkdem snapshot RUN_DIR`: print the PNGs written (and the intruder's drawn centre)."""
    from orchestrator.run.snapshot import MM, snapshot

    slices = snapshot(
        args.run_dir,
        args.time or (),
        rest=True if args.rest else None,
        color=args.color,
        out_dir=args.output,
        chain_slab_m=args.slab,
    )
    if args.json:
        print(json.dumps([s.to_dict() for s in slices], indent=2, allow_nan=False))
        return 0
    for s in slices:
        t = f"t = {s.time_s:.4g} s" if s.time_s is not None else "t = ?"
        print(
            f"{s.path}  {s.label} ({t}, {s.source}); intruder centre x = "
            f"{s.intruder_x_m * MM:.3f} mm, "
            f"z = {s.intruder_z_m * MM:.3f} mm; {s.beads_drawn} beads, {s.contacts_drawn} contacts"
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
        info = ensure_bed(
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
    doc = bed_summary(info)
    if args.json:
        _print_json(doc)
        return 0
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
    return 0


def cmd_stress(args) -> int:
    """`sinkdem stress RUN_DIR...`: the runs' profiles on one figure; a line (or JSON) a run."""
    from orchestrator.run.release import run_stress_profile
    from orchestrator.run.stress_figure import plot_stress_profiles

    labels = args.label or []
    if labels and len(labels) != len(args.run_dirs):
        raise SpecError(
            f"--label given {len(labels)} times for {len(args.run_dirs)} runs; valid: "
            "once per run or not at all",
            path="--label",
            value=len(labels),
        )
    profs = [run_stress_profile(d) for d in args.run_dirs]
    profs = [(labels[i] if labels else p[0], p[1], p[2]) for i, p in enumerate(profs)]
    path = plot_stress_profiles(profs, Path(args.output or "stress_profiles.png"))
    if args.json:
        rows = [{"run_dir": str(d), "label": p[0], **p[2]} for d, p in zip(args.run_dirs, profs)]
        print(json.dumps(rows, indent=2, allow_nan=False, default=str))
        return 0
    for d, (label, _, sm) in zip(args.run_dirs, profs):
        jc = sm.get("janssen_core") or {}
        lam = jc.get("lambda_m")
        print(
            f"{label} ({d}): walls carry {sm['side_over_weight'] * 100:.1f} % of the weight "
            f"(floor {sm['floor_N']:.4g} N of {sm['weight_N']:.4g} N); K_wall "
            f"{sm['K_wall']:.3g}, mobilized mu {sm['mu_wall_mobilized']:.3g}; Janssen (core) "
            f"lambda {'inf' if lam is None else f'{lam:.4g} m'}, K {jc.get('K')}"
        )
    print(f"figure: {path}")
    return 0
