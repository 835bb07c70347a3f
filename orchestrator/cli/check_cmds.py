"""`sinkdem collide`, `sinkdem regress` and `sinkdem bench`: checks of the engines and the
ladder."""

from __future__ import annotations

import json
import sys
from dataclasses import asdict
from pathlib import Path

from orchestrator import scene as S
from orchestrator.cli.output import _print_json, _templates_arg


def cmd_collide(args) -> int:
    from orchestrator.checks.collide import run_collision

    scene = S.load_scene(args.scene, sets=args.set)
    speeds = args.speed or [0.1, 1.0]
    out_root = (
        Path(args.output) if args.output else Path("runs") / f"collide-{scene.name}-{args.backend}"
    )
    results = [
        run_collision(scene, v, out_root / f"v{v:g}", args.backend, _templates_arg(args))
        for v in speeds
    ]
    oblique = []
    if args.oblique is not None:
        from orchestrator.checks.oblique import run_oblique

        oblique = [
            run_oblique(
                scene,
                v,
                args.oblique,
                out_root / f"oblique-v{v:g}",
                args.backend,
                _templates_arg(args),
            )
            for v in speeds
        ]
    if args.json:
        _print_json([r.to_dict() for r in results] + [o.to_dict() for o in oblique])
        return 0
    print(
        f"contact check, {args.backend}, scene {scene.name}: restitution asked "
        f"{scene.material.restitution:g}"
    )
    print(f"{'speed [m/s]':>12s} {'bead-bead':>10s} {'bead-wall':>10s}")
    for r in results:
        print(f"{r.speed_m_s:12g} {r.restitution_pair:10.4f} {r.restitution_wall:10.4f}")
    for o in oblique:
        print(
            f"oblique, v_t/v_n = {o.tangential_ratio:g}, kt/kn {o.kt_over_kn:.4g}, gamma_t/gamma_n "
            f"{o.gammat_over_gamman:.4g}: tangential restitution at {o.speed_m_s:g} m/s bead-bead "
            f"{o.tangential_restitution_pair:.4f}, bead-wall {o.tangential_restitution_wall:.4f}"
        )
    return 0


def cmd_regress(args) -> int:
    from orchestrator.checks.regress import RTOL, default_reference_dir, regress, update_reference

    if args.update:
        dest = update_reference(
            args.backend, Path(args.reference) if args.reference else default_reference_dir()
        )
        print(f"references written to {dest}")
        return 0
    drifts, meta = regress(args.backend, args.reference, args.candidate)
    bad = [d for d in drifts if not d.ok]
    if args.json:
        print(
            json.dumps(
                {
                    "reference": meta,
                    "ok": not bad,
                    "quantities": [{**asdict(d), "rel": d.rel} for d in drifts],
                },
                indent=2,
                default=str,
            )
        )
    else:
        print(
            f"reference: {meta['engine_log_version'] or meta['engine_version']} "
            f"({meta['created_utc']}); "
            f"tolerance {RTOL:g} of each column's largest magnitude"
        )
        print(f"{len(drifts) - len(bad)} of {len(drifts)} quantities reproduce the reference")
        for d in bad:
            print(
                f"DRIFT {d.quantity}: max deviation {d.max_abs_dev:.3g} ({d.rel:.3g} of its scale "
                f"{d.scale:.3g}; tolerance {d.tolerance:.3g}) {d.note}".rstrip()
            )
    if bad:
        print(
            f"sinkdem regress: error: {len(bad)} of {len(drifts)} quantities drift from the "
            f"reference "
            f"({', '.join(d.quantity for d in bad[:3])}{', ...' if len(bad) > 3 else ''})",
            file=sys.stderr,
        )
        return 1
    return 0


def cmd_bench(args) -> int:
    """`sinkdem bench [--quick] [-o DIR] [--jobs J]`."""
    from orchestrator.ladder.bench import bench

    return bench(
        bool(args.quick),
        Path(args.output or "runs/bench"),
        int(args.jobs or 1),
        command=f"sinkdem bench {'--quick ' if args.quick else ''}-o {args.output} --jobs "
        f"{args.jobs}",
    )
