"""Check `sinkdem estimate` against real runs of the presets and refit its throughput table.

    cd /work/main && .venv/bin/python bench/bench_estimate.py [--presets ci quick standard] \
        [-o runs/bench-estimate] [--write] [--doc docs/benchmarks.md]

For each preset: the estimate (orchestrator.estimate, before anything runs), then a real
`sinkdem run PRESET` with a fresh bed cache, one at a time, so that bed packing is measured too.
Measured: engine loop time of the bed and of the sink (LAMMPS `Loop time`), their steps and
particle counts, and the wall time of the whole command. Prints predicted / measured per phase.

Refit: wall = steps x (per_step_s + per_particle_step_s x particles) is fitted by least squares on
the (steps, particles, loop seconds) of every bed and sink phase measured, relative errors weighted
equally; settle_factor = bed steps measured / the column's free-fall steps (mean). With --write the
lammps entry's fitted constants in orchestrator/data/throughput.json are replaced (its other entries
and liggghts are kept as they are), and the
predictions are re-evaluated with the new constants. Finished runs in OUT are reused
(--fresh to run again).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

import numpy as np  # noqa: E402

from orchestrator import scene as S  # noqa: E402
from orchestrator.ladder.execution import log_costs  # noqa: E402
from orchestrator.ladder.report import machine_info, write_doc_block  # noqa: E402
from orchestrator.campaign.estimate import estimate_scene, phase_walls  # noqa: E402
from orchestrator.scene.numbers import Derived  # noqa: E402

TABLE = ROOT / "orchestrator" / "data" / "throughput.json"
SINKDEM = [sys.executable, "-m", "orchestrator.cli"]


def measure(preset: str, out: Path, fresh: bool) -> dict:
    """Run the preset once (fresh bed cache) or reuse the finished run in OUT/preset."""
    run = out / preset
    res_f = run / "run" / "result.json"
    meta_f = run / "measured.json"
    scene = S.load_scene(preset)
    if not fresh and res_f.exists() and meta_f.exists():
        res = json.loads(res_f.read_text())
        if res.get("spec_hash") == S.spec_hash(scene):
            return json.loads(meta_f.read_text())
    if run.exists():
        import shutil

        shutil.rmtree(run)
    run.mkdir(parents=True)
    load0 = os.getloadavg()[0]
    t0 = time.perf_counter()
    proc = subprocess.run(
        SINKDEM
        + [
            "run",
            preset,
            "--json",
            "--no-progress",
            "-o",
            str(run / "run"),
            "--bed-cache",
            str(run / "beds"),
        ],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"sinkdem run {preset} failed:\n{proc.stderr[-2000:]}")
    res = json.loads(proc.stdout)
    bed = log_costs(run / "run" / "log.bed")
    sink = log_costs(run / "run" / "log.sink")
    meta = {
        "preset": preset,
        "command_wall_s": wall,
        "load1_start": load0,
        "load1_end": os.getloadavg()[0],
        "particles": res["particles"],
        "bed_loop_s": bed["loop_s"],
        "bed_steps": bed["steps"],
        "bed_cpu_use": bed["cpu_use"],
        "bed_particle_steps": bed["particle_steps"],
        "sink_loop_s": sink["loop_s"],
        "sink_steps": sink["steps"],
        "sink_cpu_use": sink["cpu_use"],
        "sink_particle_steps": sink["particle_steps"],
        "status": res["status"],
        "t_sink_s": res.get("t_sink_s"),
        "bed_reused": res.get("bed_reused"),
        "settle_min_steps": Derived.of(scene).bed.min_steps,
    }
    meta_f.write_text(json.dumps(meta, indent=2))
    return meta


def fit(points: list[tuple[float, float, float]]) -> tuple[float, float]:
    """(per_step_s, per_particle_step_s) from (steps, particles, seconds): seconds/steps = a + b N,
    least squares on relative error (each point weighted by 1/(its seconds per step))."""
    A = np.array([[1.0, n] for _, n, _ in points])
    y = np.array([s / st for st, _, s in points])
    w = 1.0 / y
    a, b = np.linalg.lstsq(A * w[:, None], y * w, rcond=None)[0]
    if a < 0:  # a negative per-step cost is not physical: per-particle cost only
        a, b = 0.0, float(np.sum(w * w * y * A[:, 1]) / np.sum((w * A[:, 1]) ** 2))
    return float(a), float(b)


def fit_per_particle(points: list[tuple[float, float, float]], per_step_s: float) -> float:
    """per_particle_step_s of one phase with per_step_s held: least squares on relative error."""
    y = np.array([s / st - per_step_s for st, _, s in points])
    n = np.array([float(p[1]) for p in points])
    w = 1.0 / np.array([s / st for st, _, s in points])
    return float(np.sum(w * w * y * n) / np.sum((w * n) ** 2))


def predict(tab: dict, scene: S.Scene) -> dict:
    """The estimate of orchestrator.estimate with the constants in `tab` (no cached table)."""
    e = estimate_scene(scene)
    bed_steps = int(tab["settle_factor"] * Derived.of(scene).bed.min_steps)
    bed_s, sink_s = phase_walls(tab, e.particles, bed_steps, e.sink_steps)
    return {
        "bed_steps": bed_steps,
        "sink_steps": e.sink_steps,
        "bed_wall_s": bed_s,
        "sink_wall_s": sink_s,
        "wall_s": bed_s + sink_s,
        "particles": e.particles,
    }


def table_md(rows: list[dict], label: str) -> str:
    lines = [
        "| preset | particles | bed steps pred / meas | sink steps pred / meas | bed [s] pred / "
        "meas "
        "| sink [s] pred / meas | total [s] pred / meas (command) | ratio pred/meas |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        p, m = r[label], r["measured"]
        lines.append(
            f"| {r['preset']} | {m['particles']} | {p['bed_steps']} / {m['bed_steps']} | "
            f"{p['sink_steps']} / {m['sink_steps']} | {p['bed_wall_s']:.1f} / "
            f"{m['bed_loop_s']:.1f} | "
            f"{p['sink_wall_s']:.1f} / {m['sink_loop_s']:.1f} | {p['wall_s']:.1f} / "
            f"{m['command_wall_s']:.1f} | {p['wall_s'] / m['command_wall_s']:.2f} |"
        )
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--presets", nargs="+", default=["ci", "quick", "standard"])
    ap.add_argument("-o", "--output", default=str(ROOT / "runs" / "bench-estimate"))
    ap.add_argument(
        "--fresh", action="store_true", help="run again even if OUT holds a finished run"
    )
    ap.add_argument(
        "--write", action="store_true", help="write the refitted lammps entry to throughput.json"
    )
    ap.add_argument("--doc", help="write the estimator section into this markdown file")
    a = ap.parse_args(argv)
    out = Path(a.output)
    out.mkdir(parents=True, exist_ok=True)
    old = json.loads(TABLE.read_text())
    rows = []
    for preset in a.presets:
        scene = S.load_scene(preset)
        before = predict(old["lammps"], scene)  # what `sinkdem estimate` says now
        print(
            f"{preset}: predicted {before['wall_s']:.1f} s; running ...",
            file=sys.stderr,
            flush=True,
        )
        m = measure(preset, out, a.fresh)
        rows.append({"preset": preset, "scene": scene, "old": before, "measured": m})
        print(
            f"{preset}: measured {m['command_wall_s']:.1f} s (bed {m['bed_loop_s']:.1f}, sink "
            f"{m['sink_loop_s']:.1f}); ratio {before['wall_s'] / m['command_wall_s']:.2f}",
            file=sys.stderr,
        )
    bed_pts = [
        (r["measured"]["bed_steps"], r["measured"]["particles"] - 1, r["measured"]["bed_loop_s"])
        for r in rows
    ]  # the bed has no intruder
    sink_pts = [
        (r["measured"]["sink_steps"], r["measured"]["particles"], r["measured"]["sink_loop_s"])
        for r in rows
    ]
    pts = bed_pts + sink_pts
    a_s, b_s = fit(pts)
    b_bed = fit_per_particle(bed_pts, a_s)
    b_sink = fit_per_particle(sink_pts, a_s)
    settle = float(
        np.mean([r["measured"]["bed_steps"] / r["measured"]["settle_min_steps"] for r in rows])
    )
    # what a run costs outside the engines' loops (Python, decks, engine start, parsing), per phase
    over = float(
        np.median(
            [
                (
                    r["measured"]["command_wall_s"]
                    - r["measured"]["bed_loop_s"]
                    - r["measured"]["sink_loop_s"]
                )
                / 2
                for r in rows
            ]
        )
    )
    new = {
        "per_step_s": float(f"{a_s:.3g}"),
        "per_particle_step_s": float(f"{b_bed:.3g}"),
        "sink_per_particle_step_s": float(f"{b_sink:.3g}"),
        "run_overhead_s": float(f"{max(over, 0.0):.3g}"),
        "settle_factor": float(f"{settle:.3g}"),
    }
    for r in rows:
        r["new"] = predict(new, r["scene"])
    info = machine_info()
    loads = [r["measured"]["load1_start"] for r in rows] + [
        r["measured"]["load1_end"] for r in rows
    ]
    cmd = "python bench/bench_estimate.py " + " ".join(argv if argv is not None else sys.argv[1:])
    md = [
        f"Command: `{cmd}`. Machine: {info['host']}, {info['cpu']}, {info['cores']} cores, "
        f"{info['lammps_version']}. Date: {info['date']}. 1-min load average during the runs: "
        f"{min(loads):.2f} to {max(loads):.2f} (the machine is shared; each preset ran alone, one "
        f"engine process).",
        "",
        "Each preset ran once with a fresh bed cache (`sinkdem run PRESET --bed-cache <empty>`), "
        "so the "
        "measured total is the command's wall time with bed packing; bed and sink are the engine's "
        "`Loop time`. Predicted = `sinkdem estimate PRESET`.",
        "",
        f"With the table before this refit ({json.dumps(old['lammps'])}):",
        "",
        table_md(rows, "old"),
        "",
        f"Refitted (wall = steps x (per_step_s + per_particle_step_s x particles) + "
        f"run_overhead_s per phase; "
        f"per_step_s by least squares over the {len(pts)} bed and sink phases, then one "
        f"per-particle cost "
        f"for the bed phases and one for the sink phases; run_overhead_s = half the median of "
        f"command wall "
        f"minus loop times; settle_factor = measured bed steps / free-fall steps): "
        f"`{json.dumps(new)}`",
        "",
        table_md(rows, "new"),
    ]
    text = "\n".join(md)
    print(text)
    (out / "estimate.md").write_text(text)
    if a.write:
        tab = dict(old)
        tab["lammps"] = {**old["lammps"], **new}  # what it does not fit (speed-up, beds) stays
        tab["measured"] = info["date"]
        tab["machine"] = f"{info['cpu']}, {info['cores']} cores (shared)"
        tab["_about"] = old.get("_about") or (
            "Cost model wall = steps * (per_step_s + per_particle_step_s * particles), one core, "
            "lammps entry fitted by bench/bench_estimate.py on this machine (docs/benchmarks.md); "
            "liggghts entry not refitted"
        )
        TABLE.write_text(json.dumps(tab, indent=2) + "\n")
        print(f"wrote {TABLE}", file=sys.stderr)
    if a.doc:
        write_doc_block(Path(a.doc), "estimator", text, "## Cost estimator (`sinkdem estimate`)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
