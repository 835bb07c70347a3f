"""`sinkdem fit, predict, snapshot, stress, parse-log`: one trajectory, run folder or log file, or
the sinking equation alone."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from orchestrator.cli.output import _print_json
from orchestrator.core.errors import SpecError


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
    if args.json:
        _print_json(
            {
                "kinematics": kin.to_dict(),
                "kappa": kf.to_dict(),
                "eq1": ke.to_dict() if ke is not None else None,
            }
        )
    else:
        _print_fit(kin, kf, ke)
    if eq1_error:
        print(
            f"sinkdem fit: warning: Eq. 1 fit (kappa with eta) not made: {eq1_error}",
            file=sys.stderr,
        )
    if not kin.at_rest:
        print(_not_at_rest(args.trajectory, kin, traj), file=sys.stderr)
        return 1
    return 0


def _print_fit(kin, kf, ke) -> None:
    """The text table of `sinkdem fit`: kinematics, the kappa fits and, if made, Eq. 1's fit."""
    print(f"at rest          {kin.at_rest}")
    if kin.t_sink_s is not None:
        print(f"t_sink           {kin.t_sink_s:.6g} s")
        print(f"z_sink           {kin.z_sink_m:.6g} m")
    print(f"v_max            {kin.v_max_m_s:.6g} m/s")
    print(f"kappa (a(z))     {kf.kappa_az_N_m:.6g} +- {kf.kappa_az_se_N_m:.2g} N/m")
    print(f"kappa (energy)   {kf.kappa_energy_N_m:.6g} +- {kf.kappa_energy_se_N_m:.2g} N/m")
    print(f"alpha (a(z))     {kf.alpha_az_N_s2_m2:.6g} N s2/m2   c = {kf.c_az:.4g}")
    if ke is None:
        return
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


def _not_at_rest(trajectory: str, kin, traj) -> str:
    """The error line of a trajectory whose intruder never comes to rest (the stop rule unmet)."""
    return (
        f"sinkdem fit: error: {trajectory}: the intruder does not come to rest: |v| <= "
        f"{kin.v_threshold_m_s:.3g} m/s never holds for {kin.t_hold_s:.3g} s after the peak "
        f"speed "
        f"(record ends at t = {float(traj['t_s'].iloc[-1]):.6g} s, "
        f"v_max {kin.v_max_m_s:.3g} m/s); no t_sink or z_sink. Run longer (stop.max_time_s) or "
        f"check the stop rule (docs/physics.md)."
    )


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
