"""Bed wall time and packing error of the bed protocols, at three sizes (issue 29, item 7).

    nice -n 5 .venv/bin/python bench/bench_bed.py --sizes quick mid -o ~/sinkdem-bench/beds
    .venv/bin/python bench/bench_bed.py --sizes full --routes fast --np 2   # idle machine only

Sizes: `quick` (the preset, 2 880 beads), `mid` (examples/scenes/paper-fast-v1.toml in a container
0.10 m wide and 0.17 m deep: about 5.1e4 beads, 40 r), `full` (paper-fast-v1 itself, 1.75e5 beads;
opt-in, it must run on an idle machine). Routes: `target` (the friction search, settle.protocol =
"target") and `fast` (settle.protocol = "fast", docs/scenes.md "The fast bed"). Every bed is packed
in a fresh bed cache of its own (nothing reused). Prints one JSON line per bed and, at the end, the
markdown table of docs/benchmarks.md: wall time (the engine's, every attempt; and the whole
ensure_bed call), attempts, settle steps, packing by the scene's measure and its error against the
target, and whether the bed is at rest by the scene's kinetic-energy threshold.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

from orchestrator import scene as S
from orchestrator.run.beds import ensure_bed
from orchestrator.scene.derived import bead_mass_kg, settle_gravity_m_s2

SIZES = {
    "quick": ("quick", []),
    "mid": (
        "examples/scenes/paper-fast-v1.toml",
        ["container.radius_m=0.1", "container.bed_depth_m=0.17"],
    ),
    "full": ("examples/scenes/paper-fast-v1.toml", []),
}
ROUTES = {"target": ["settle.protocol=target"], "fast": ["settle.protocol=fast"]}
ROOT = Path(__file__).resolve().parent.parent


def scene_of(size: str, route: str, sets: list[str]) -> S.Scene:
    base, size_sets = SIZES[size]
    path = base if "/" not in base else str(ROOT / base)
    return S.load_scene(path, sets=size_sets + ROUTES[route] + sets)


def bench_one(size: str, route: str, sets: list[str], out: Path, np_ranks: int) -> dict:
    """Pack one bed in a fresh cache and measure it."""
    scene = scene_of(size, route, sets)
    cache = Path(tempfile.mkdtemp(prefix=f"{size}-{route}-", dir=out))
    t0 = time.perf_counter()
    info = ensure_bed(S.Target.of(scene), cache_dir=cache, np_ranks=np_ranks)
    total_s = time.perf_counter() - t0
    measure = scene.settle.packing_measure
    phi = info.packing_by(measure)
    target = scene.container.packing_fraction
    threshold_J = (
        scene.settle.ke_per_bead_threshold
        * bead_mass_kg(scene)
        * settle_gravity_m_s2(scene)
        * scene.bead.radius_m
    )
    return {
        "size": size,
        "route": route,
        "sets": sets,
        "np": np_ranks,
        "beads": info.bead_count,
        "bed_key": info.key,
        "engine_wall_s": round(info.wall_s, 1),
        "total_wall_s": round(total_s, 1),
        "attempts": len(info.attempts),
        "frictions": [a["friction"] for a in info.attempts],
        "settle_steps": [a["settle_steps"] for a in info.attempts],
        "measure": measure,
        "target": target,
        "tolerance": scene.settle.target_tolerance,
        "packing_fraction": round(phi, 4),
        "packing_error": round(phi - target, 4),
        "packing_fraction_centres": round(info.packing_fraction_centres, 4),
        "packing_fraction_volume": round(info.packing_fraction_volume, 4),
        "ke_per_bead_J": info.ke_per_bead_J,
        "ke_threshold_J": threshold_J,
        "at_rest": info.ke_per_bead_J < threshold_J,
        "path": info.path,
    }


def table(rows: list[dict]) -> str:
    """The markdown table of docs/benchmarks.md."""
    lines = [
        "| size | route | beads | attempts (mu_s) | settle steps | engine wall s | "
        "total wall s | packing (measure) | error | at rest |",
        "|---|---|---:|---|---|---:|---:|---|---:|---|",
    ]
    for r in rows:
        mus = ", ".join(f"{m:g}" for m in r["frictions"])
        steps = ", ".join(map(str, r["settle_steps"]))
        lines.append(
            f"| {r['size']} | {r['route']} | {r['beads']} | {r['attempts']} ({mus}) | "
            f"{steps} | {r['engine_wall_s']} | {r['total_wall_s']} | "
            f"{r['packing_fraction']} ({r['measure']}) | {r['packing_error']:+.4f} | "
            f"{'yes' if r['at_rest'] else 'no'} |"
        )
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--sizes",
        nargs="+",
        choices=list(SIZES),
        default=["quick", "mid"],
        help="quick and mid by default; full (1.75e5 beads) only when named",
    )
    ap.add_argument("--routes", nargs="+", choices=list(ROUTES), default=list(ROUTES))
    ap.add_argument(
        "--set", action="append", default=[], help="scene overrides for every bed, key=value"
    )
    ap.add_argument("--np", type=int, default=1, help="MPI ranks per bed")
    ap.add_argument("-o", "--out", type=Path, default=Path.home() / "sinkdem-bench" / "beds")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    rows = []
    for size in args.sizes:
        for route in args.routes:
            row = bench_one(size, route, args.set, args.out, args.np)
            print(json.dumps(row), flush=True)
            rows.append(row)
    print(table(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
