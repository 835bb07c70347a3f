"""Core packing fraction against the settling friction (and other bed-protocol knobs).

    .venv/bin/python bench/packing_sweep.py quick --friction 0 0.1 0.3 0.5 -o
    ~/sinkdem-bench/packing .venv/bin/python bench/packing_sweep.py quick --friction 0 --templates
    bench/packing_variants/taps

Packs one bed per setting with the scene's bed deck (settle.friction = the value; a template folder
overrides the bed deck for protocol variants), and prints one JSON line per bed: the core packing
fraction (beds.bed_geometry: 3 r from walls, floor and surface; by centres, and by volume), the
radial and vertical profile of the packing, the settle steps and the wall time. The prior of
orchestrator/run/packing.py and the packing section of docs/scenes.md come from these lines.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from orchestrator import scene as S
from orchestrator.readers.markers import SETTLE_RE
from orchestrator.run.beds import bed_geometry
from orchestrator.readers.datafile import read_atoms
from orchestrator.engines.registry import get_engine
from orchestrator.decks.render import render_scene


def profile(data_file: Path, container_radius_m: float, bead_radius_m: float) -> dict:
    """Packing fraction in radial shells (mid heights) and in height slabs (inside lambda - 3 r)."""
    a = read_atoms(data_file)
    x, y, z = a.xyz_m[a.type == 1].T
    r, R = bead_radius_m, container_radius_m
    v = 4.0 / 3.0 * math.pi * r**3
    rho = np.hypot(x, y)
    top = float(np.percentile(z, 99))
    lo, hi = 3 * r, top - 4 * r
    edges = [0.0, 0.25 * R, 0.5 * R, 0.75 * R, R - 3 * r, R]
    radial = {}
    for r0, r1 in zip(edges, edges[1:]):
        m = (rho >= r0) & (rho < r1) & (z > lo) & (z < hi)
        radial[f"{r0 / r:.1f}-{r1 / r:.1f}r"] = round(
            m.sum() * v / (math.pi * (r1**2 - r0**2) * (hi - lo)), 4
        )
    core = R - 3 * r
    slabs = {}
    for h0 in np.arange(0.0, top - 2 * r, 4 * r):
        m = (rho < core) & (z >= h0) & (z < h0 + 4 * r)
        slabs[f"{h0 / r:.0f}-{(h0 + 4 * r) / r:.0f}r"] = round(
            m.sum() * v / (math.pi * core**2 * 4 * r), 4
        )
    return {"radial": radial, "slabs": slabs}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scene")
    ap.add_argument("--friction", type=float, nargs="+", default=[0.0, 0.1, 0.3, 0.5])
    ap.add_argument("--set", action="append", default=[], help="scene overrides, key=value")
    ap.add_argument(
        "--templates", type=Path, help="template folder overriding the bed deck (protocol variants)"
    )
    ap.add_argument("-o", "--out", type=Path, default=Path.home() / "sinkdem-bench" / "packing")
    args = ap.parse_args(argv)
    for mu in args.friction:
        scene = S.load_scene(args.scene, sets=args.set + [f"settle.friction={mu}"])
        d = args.out / f"{scene.name}-{S.bed_key(scene, 'lammps', args.templates)}"
        d.mkdir(parents=True, exist_ok=True)
        (d / "bed.in").write_text(render_scene(scene, "bed", "lammps", args.templates).text)
        t0 = time.time()
        res = get_engine("lammps").run(d / "bed.in", d, "log.bed", np=1)
        if not res.ok:
            print(json.dumps({"friction": mu, "error": res.error_line}), flush=True)
            continue
        m = SETTLE_RE.search((d / "log.bed").read_text())
        surface, core = bed_geometry(d / "bed.data", scene.container.radius_m, scene.bead.radius_m)
        print(
            json.dumps(
                {
                    "scene": args.scene,
                    "sets": args.set,
                    "templates": str(args.templates or ""),
                    "friction": mu,
                    "packing_fraction": round(core.centres, 4),
                    "packing_fraction_volume": round(core.volume, 4),
                    "surface_m": round(surface, 5),
                    "settle_steps": int(m.group(1)) if m else None,
                    "wall_s": round(time.time() - t0, 1),
                    **profile(d / "bed.data", scene.container.radius_m, scene.bead.radius_m),
                }
            ),
            flush=True,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
