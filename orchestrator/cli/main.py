"""sinkdem command line: parses arguments, calls the stages, prints, sets the exit code.

Exit codes (DESIGN.md): 0 ok, 1 the simulation or fit failed, 2 invalid input
(the message names the field, the value and the valid range; nothing is written), 3 interrupted
by SIGTERM or SIGINT (result.json: status "interrupted", the stage and the resume point; the same
command again continues).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from orchestrator import __version__
from orchestrator.core.errors import EXIT_INTERRUPTED, SinkdemError, SpecError


def _print_json(obj) -> None:
    print(json.dumps(obj, indent=2, allow_nan=False, default=str))


def _scene(args, g_eff=None, seed=None):
    from orchestrator.scene.spec import load_scene
    return load_scene(args.scene, sets=args.set, g_eff=g_eff, seed=seed)


def _templates_arg(args, data_templates=None):
    t = getattr(args, "templates", None) or data_templates
    if t is not None and not Path(t).is_dir():
        raise SpecError(f"--templates {str(t)!r}: not a directory; valid: an existing folder of "
                        "templates (see `sinkdem templates list`)", path="templates", value=str(t),
                        valid="existing directory")
    return Path(t) if t else None


# ------------------------------------------------------------------ commands


def cmd_presets(args) -> int:
    from orchestrator.campaign.estimate import estimate_scene
    from orchestrator.run.progress import fmt_duration
    from orchestrator.scene.spec import load_scene, preset_names
    rows = []
    for name in preset_names():
        s = load_scene(name)
        est = estimate_scene(s, backend=args.backend)
        rows.append({"preset": name, "description": s.description, **est.to_dict()})
    if args.json:
        _print_json(rows)
        return 0
    print(f"{'preset':10s} {'beads':>8s} {'dt [s]':>10s} {'steps':>10s} {'particle-steps':>15s} "
          f"{'predicted wall':>15s}  description")
    for r in rows:
        print(f"{r['preset']:10s} {r['particles']:8d} {r['timestep_s']:10.3g} {r['steps']:10d} "
              f"{r['particle_steps']:15.3g} {fmt_duration(r['predicted_wall_s']):>15s}  {r['description']}")
    print(f"\npredicted on one core of this machine for --backend {args.backend}, bed packing included; "
          "basis in docs/scenes.md")
    return 0


def cmd_render(args) -> int:
    from orchestrator.decks.render import render_scene
    from orchestrator.run.runner import effective_contact
    from orchestrator.scene.spec import scene_dict
    from orchestrator.engines.capabilities import engine_warnings
    scene = _scene(args, g_eff=args.g_eff, seed=args.seed)
    tdir = _templates_arg(args)
    decks = {k: render_scene(scene, k, args.backend, tdir) for k in ("bed", "sink")}
    warns = engine_warnings(scene, args.backend)
    for w in warns:
        print(f"warning: {w}", file=sys.stderr)
    if args.output:
        out = Path(args.output)
        out.mkdir(parents=True, exist_ok=True)
        for k, d in decks.items():
            (out / f"{k}.in").write_text(d.text)
        (out / "spec.json").write_text(json.dumps({"scene": scene_dict(scene),
                                                   "effective_contact": effective_contact(scene, args.backend)},
                                                  indent=2) + "\n")
    if args.json:
        _print_json({"decks": {k: d.text for k, d in decks.items()}, "warnings": warns,
                     "templates": [vars(t) for d in decks.values() for t in d.templates]})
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
    opts = RunOptions(backend=args.backend, np_ranks=args.np, threads=args.threads,
                      templates_dir=tdir, bed_cache=args.bed_cache,
                      progress=not args.no_progress, timeout_s=args.timeout)
    from orchestrator.engines.capabilities import engine_warnings
    for w in engine_warnings(scene, args.backend):
        print(f"warning: {w}", file=sys.stderr)
    result = run_scene(scene, args.output, opts)
    if result.get("warning"):
        print(f"warning: {result['warning']}", file=sys.stderr)
    if args.json:
        _print_json(result)
    else:
        _print_result(result)
    if result["status"] == "interrupted":
        print(f"sinkdem: {result['message']}", file=sys.stderr)
        return EXIT_INTERRUPTED
    ok = result["status"] in ("ok", "reached_floor")
    if not ok:
        print(f"error: {result.get('message') or result.get('error')} (run folder {result.get('run_dir')})",
              file=sys.stderr)
    return 0 if ok else 1


def _print_result(r: dict) -> None:
    print(f"status        {r['status']}" + (f"  ({r.get('stop_reason')})" if r.get("stop_reason") else ""))
    if r.get("resume"):
        print(f"stage         {r.get('stage')}; resume: {r['resume']['from']}")
    if r.get("error"):
        print(f"error         {r['error']}")
    for key, unit in (("z_sink_m", "m"), ("t_sink_s", "s"), ("v_max_m_s", "m/s"), ("a_peak_m_s2", "m/s2"),
                      ("kappa_N_m", "N/m"), ("g_eff_m_s2", "m/s2"), ("particles", ""), ("steps", ""),
                      ("wall_s", "s"), ("particle_steps_per_s", "")):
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
        raise SpecError(f"TRAJECTORY {args.trajectory!r}: no such file", path="TRAJECTORY",
                        value=args.trajectory, valid="an existing trajectory.csv")
    g = parse_g_eff(args.g_eff, path="--g-eff")
    traj = load_trajectory(args.trajectory)
    kin = sink_kinematics(traj, g)
    kf = fit_kappa(traj, g, args.mass, args.lambda_m)
    try:
        ke = fit_kappa_eta(traj, g, args.mass, args.lambda_m)
        eq1_error = None
    except FitError as exc:
        ke, eq1_error = None, str(exc)
    out = {"kinematics": kin.to_dict(), "kappa": kf.to_dict(),
           "eq1": ke.to_dict() if ke is not None else None}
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
            for key, label, unit in (("z_sink_eq1_m", "z_sink Eq. 1", "m"), ("z_sink_eq7_m", "z_sink Eq. 7", "m"),
                                     ("t_sink_eq1_s", "t_sink Eq. 1", "s"), ("t_sink_eq6_s", "t_sink Eq. 6", "s")):
                val = getattr(ke, key)
                print(f"{label:16s} {val:.6g} {unit}" if val is not None else f"{label:16s} -")
    if eq1_error:
        print(f"sinkdem fit: warning: Eq. 1 fit (kappa with eta) not made: {eq1_error}", file=sys.stderr)
    if not kin.at_rest:
        print(f"sinkdem fit: error: {args.trajectory}: the intruder does not come to rest: |v| <= "
              f"{kin.v_threshold_m_s:.3g} m/s never holds for {kin.t_hold_s:.3g} s after the peak speed "
              f"(record ends at t = {float(traj['t_s'].iloc[-1]):.6g} s, "
              f"v_max {kin.v_max_m_s:.3g} m/s); no t_sink or z_sink. Run longer (stop.max_time_s) or "
              f"check the stop rule (docs/physics.md).", file=sys.stderr)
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
            print(f"with drag eta = {args.eta:g} kg/m: z_sink {p.z_sink_ode_m:.4g} m" +
                  (f", t_sink {p.t_sink_ode_s:.4g} s" if p.t_sink_ode_s is not None else "") + " (Eq. 1)")
    return 0 if p.status == "finite" else 1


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
            raise SpecError("templates copy NAME DIR: both NAME and DIR are required",
                            path="templates copy", value=None, valid="NAME DIR")
        print(copy_template(args.name, args.dir))
        return 0
    if args.action == "doc":
        text = templates_doc()
        if args.name:
            Path(args.name).write_text(text)
        else:
            sys.stdout.write(text)
        return 0
    raise SpecError(f"templates {args.action!r}: valid: list, copy, doc", path="templates",
                    value=args.action, valid="list|copy|doc")


def _lazy(module: str, func: str):
    def run(args):
        mod = __import__(f"orchestrator.{module}", fromlist=[func])
        return getattr(mod, func)(args)
    return run


# ------------------------------------------------------------------ parser


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="sinkdem", description=__doc__.splitlines()[0])
    p.add_argument("--version", action="version", version=f"sinkdem {__version__}")
    sub = p.add_subparsers(dest="command", required=True)

    def common(sp, scene=True, backend=True):
        if scene:
            sp.add_argument("scene", metavar="SCENE", help="preset name or scene TOML file")
            sp.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                            help="override a scene field, e.g. intruder.density_kg_m3=300")
            sp.add_argument("--templates", metavar="DIR", help="user template folder searched first")
        if backend:
            sp.add_argument("--backend", choices=["lammps", "liggghts"], default="lammps")
        sp.add_argument("--json", action="store_true", help="print JSON")

    sp = sub.add_parser("presets", help="list presets with particle count and cost estimate")
    common(sp, scene=False)
    sp.set_defaults(func=cmd_presets)

    sp = sub.add_parser("render", help="render a scene's decks")
    common(sp)
    sp.add_argument("-o", "--output", metavar="DIR")
    sp.add_argument("--g-eff", dest="g_eff")
    sp.add_argument("--seed", type=int)
    sp.set_defaults(func=cmd_render)

    sp = sub.add_parser("run", help="run one scene end to end")
    common(sp)
    sp.add_argument("--g-eff", dest="g_eff", help="m/s2, multiple of g (0.38g) or body name")
    sp.add_argument("--seed", type=int)
    sp.add_argument("--np", type=int, default=1, help="MPI ranks")
    sp.add_argument("--threads", type=int, default=1, help="OpenMP threads per rank (LAMMPS)")
    sp.add_argument("-o", "--output", metavar="DIR")
    sp.add_argument("--bed-cache", metavar="DIR", help="bed cache folder (default $SINKDEM_CACHE/beds)")
    sp.add_argument("--timeout", type=float, help="wall-time limit of the sink run [s]")
    sp.add_argument("--no-progress", action="store_true")
    sp.set_defaults(func=cmd_run)

    sp = sub.add_parser("campaign", help="run a campaign TOML (sweeps)")
    sp.add_argument("campaign", metavar="CAMPAIGN.toml")
    sp.add_argument("--jobs", type=int, default=None, help="concurrent runs (local executor)")
    sp.add_argument("--np", type=int, default=None, help="MPI ranks per run")
    sp.add_argument("--executor", choices=["local", "parsl"], default="local")
    sp.add_argument("--backend", choices=["lammps", "liggghts"], default=None)
    sp.add_argument("--templates", metavar="DIR")
    sp.add_argument("-o", "--output", metavar="DIR")
    sp.add_argument("--no-progress", action="store_true")
    sp.add_argument("--no-report", action="store_true")
    sp.add_argument("--json", action="store_true")
    sp.set_defaults(func=_lazy("cli.campaign_cmds", "cmd_campaign"))

    sp = sub.add_parser("status", help="done / running / failed / pending of a campaign folder")
    sp.add_argument("campaign_dir", metavar="CAMPAIGN_DIR")
    sp.add_argument("--json", action="store_true")
    sp.set_defaults(func=_lazy("cli.campaign_cmds", "cmd_status"))

    sp = sub.add_parser("report", help="figures and report.md of a campaign folder")
    sp.add_argument("campaign_dir", metavar="CAMPAIGN_DIR")
    sp.add_argument("--json", action="store_true")
    sp.add_argument("--paper", metavar="OUT.md", type=Path,
                    help="also write the paper-against-this-tool document (docs/paper-reproduction.md)")
    sp.add_argument("--data", metavar="DIR", type=Path,
                    help="with --paper: where results.csv and summary.json are copied (default: OUT's folder/data/CAMPAIGN)")
    sp.add_argument("--figures", metavar="DIR", type=Path,
                    help="with --paper: where its figures go (default: OUT's folder/figures/CAMPAIGN)")
    sp.add_argument("--gaps", metavar="DIR", type=Path, action="append",
                    help="with --paper: a campaign of one-knob variants to put beside the baseline (repeatable)")
    sp.add_argument("--liggghts", metavar="DIR", type=Path, help="with --paper: the same study on LIGGGHTS")
    sp.add_argument("--notes", metavar="FILE.md", type=Path, help="with --paper: a section appended as written")
    sp.set_defaults(func=_lazy("cli.campaign_cmds", "cmd_report"))

    sp = sub.add_parser("fit", help="kinematics and kappa of one trajectory.csv")
    sp.add_argument("trajectory", metavar="TRAJECTORY.csv")
    sp.add_argument("--g-eff", dest="g_eff", required=True)
    sp.add_argument("--mass", type=float, required=True, help="intruder mass [kg]")
    sp.add_argument("--lambda", dest="lambda_m", type=float, required=True, help="lambda [m]")
    sp.add_argument("--json", action="store_true")
    sp.set_defaults(func=cmd_fit)

    sp = sub.add_parser("predict", help="z_sink (Eq. 7) and t_sink of the sinking equation")
    sp.add_argument("--alpha", type=float, required=True, help="alpha [N s2/m2]")
    sp.add_argument("--lambda", dest="lambda_m", type=float, required=True, help="lambda [m]")
    sp.add_argument("--mass", type=float, required=True, help="intruder mass [kg]")
    sp.add_argument("--eta", type=float, default=0.0, help="inertial drag eta [kg/m]")
    sp.add_argument("--g-eff", dest="g_eff")
    sp.add_argument("--json", action="store_true")
    sp.set_defaults(func=cmd_predict)

    sp = sub.add_parser("collide", help="binary-collision check of the contact model")
    sp.add_argument("--backend", choices=["lammps", "liggghts"], default="lammps")
    sp.add_argument("--speed", type=float, action="append", help="impact speed [m/s] (repeatable)")
    sp.add_argument("--scene", default="ci", help="scene whose beads and contact model are checked")
    sp.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    sp.add_argument("--templates", metavar="DIR")
    sp.add_argument("-o", "--output", metavar="DIR")
    sp.add_argument("--json", action="store_true")
    sp.set_defaults(func=_lazy("checks.collide", "cmd_collide"))

    sp = sub.add_parser("parse-log", help="parse a LAMMPS/LIGGGHTS log")
    sp.add_argument("log", metavar="LOG")
    sp.add_argument("--run", type=int)
    sp.add_argument("--format", default="csv", choices=["csv", "json"])
    sp.set_defaults(func=cmd_parse_log)

    sp = sub.add_parser("regress", help="compare this engine install with tests/reference")
    sp.add_argument("--backend", choices=["lammps", "liggghts"], default="lammps")
    sp.add_argument("--reference", metavar="DIR", help="reference folder (default tests/reference/regression)")
    sp.add_argument("--candidate", metavar="RUN_DIR", help="compare this ci run folder instead of running now")
    sp.add_argument("--update", action="store_true", help="regenerate the references from a fresh run")
    sp.add_argument("--json", action="store_true")
    sp.set_defaults(func=_lazy("checks.regress", "cmd_regress"))

    sp = sub.add_parser("estimate", help="particles, steps and predicted wall time of a scene")
    common(sp)
    sp.set_defaults(backend=None)  # a campaign file's own backend unless --backend is given
    sp.add_argument("--g-eff", dest="g_eff")
    sp.set_defaults(func=_lazy("campaign.estimate", "cmd_estimate"))

    sp = sub.add_parser("bench", help="speed against error: the fidelity ladder")
    sp.add_argument("--quick", action="store_true")
    sp.add_argument("-o", "--output", metavar="DIR", default="runs/bench")
    sp.add_argument("--jobs", type=int, default=2)
    sp.set_defaults(func=_lazy("ladder.bench", "cmd_bench"))

    sp = sub.add_parser("templates", help="list, copy or document deck templates")
    sp.add_argument("action", choices=["list", "copy", "doc"])
    sp.add_argument("name", nargs="?", help="copy: template name; doc: output file")
    sp.add_argument("dir", nargs="?", help="copy: destination folder")
    sp.add_argument("--templates", metavar="DIR")
    sp.add_argument("--json", action="store_true")
    sp.set_defaults(func=cmd_templates)
    return p




def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse: 2 on usage errors, 0 on --help
        return int(exc.code or 0)
    if args.command in ("run", "campaign"):  # SIGTERM/SIGINT: stop the engines, record "interrupted"
        from orchestrator.engines.process import install_stop_handlers
        install_stop_handlers()
    try:
        return int(args.func(args) or 0)
    except SinkdemError as exc:
        print(f"sinkdem: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("sinkdem: interrupted", file=sys.stderr)
        return 130
    except OSError as exc:  # a full disk, an unwritable folder: say which file, never a traceback
        where = f" {exc.filename!s}" if getattr(exc, "filename", None) else ""
        print(f"sinkdem: error: cannot write{where}: {exc.strerror or exc}; completed results are kept "
              "(every result file is written atomically)", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
