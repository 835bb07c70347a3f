"""Orchestration overhead: the same decks through `sinkdem run` and through a bare engine.

    cd /work/main && .venv/bin/python bench/bench_overhead.py [--scenes ci quick] [--reps 2] \
        [--backends lammps liggghts] [-o runs/bench-overhead] [--doc docs/benchmarks.md]

For each scene and repetition, alternately (A B, then B A, ...):
  A  `sinkdem run SCENE --bed-cache <empty>`: renders the decks, packs the bed (engine child
  process),
     runs the sink deck (engine child process), parses the log and the intruder output, computes the
     kinematics and the kappa fit, writes trajectory.csv and result.json. Timed from outside.
  B  the decks A ran (bed.in, sink.in, copied from A's folder) through the bare engine, one after
  the
     other in an empty folder: `.venv/bin/lmp -in bed.in -log log.bed -screen none`, then sink.in
     (LAMMPS wheel), or `liggghts -in ...` (Debian package). Timed from outside.
Both do identical engine work (same decks, one process, deterministic: the step counts are checked).
The engine's own loop time varies by a few % between runs on a shared machine, more than the 1 %
target, so the overhead is measured as the time outside the engines' timestep loops:
  overhead = (T_A - loop_A) - (T_B - loop_B)      (loop = sum of `Loop time` of bed and sink logs)
and reported as a fraction of T_A; T_A / T_B is shown as well.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

from orchestrator.ladder.execution import log_costs  # noqa: E402
from orchestrator.ladder.report import machine_info, write_doc_block  # noqa: E402
from orchestrator.engines.liggghts.process import liggghts_path  # noqa: E402
from orchestrator.engines.process import child_env  # noqa: E402

SINKDEM = [str(Path(sys.executable).parent / "sinkdem")]
LMP = str(Path(sys.executable).parent / "lmp")


def run_sinkdem(scene: str, backend: str, d: Path) -> dict:
    shutil.rmtree(d, ignore_errors=True)
    d.mkdir(parents=True)
    t0 = time.perf_counter()
    p = subprocess.run(
        SINKDEM
        + [
            "run",
            scene,
            "--backend",
            backend,
            "--json",
            "--no-progress",
            "-o",
            str(d / "run"),
            "--bed-cache",
            str(d / "beds"),
        ],
        capture_output=True,
        text=True,
        cwd=d,
    )
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        raise SystemExit(f"sinkdem run {scene} --backend {backend} failed:\n{p.stderr[-2000:]}")
    res = json.loads(p.stdout)
    bed, sink = log_costs(d / "run" / "log.bed"), log_costs(d / "run" / "log.sink")
    return {
        "wall_s": wall,
        "loop_s": bed["loop_s"] + sink["loop_s"],
        "steps": bed["steps"] + sink["steps"],
        "engine_child_wall_s": res["wall_s"] + res["bed_wall_s"],
        "status": res["status"],
    }


def run_bare(backend: str, decks: Path, d: Path) -> dict:
    shutil.rmtree(d, ignore_errors=True)
    d.mkdir(parents=True)
    for name in ("bed.in", "sink.in"):
        shutil.copy2(decks / name, d / name)
    if backend == "lammps":
        exe, env = [LMP], os.environ.copy()  # the wheel's lmp finds its MPI library itself
    else:
        exe, env = [liggghts_path()], child_env(1)
    wall = 0.0
    for deck, log in (("bed.in", "log.bed"), ("sink.in", "log.sink")):
        screen = (
            "none" if backend == "lammps" else os.devnull
        )  # LIGGGHTS 3.8 segfaults on -screen none
        t0 = time.perf_counter()
        p = subprocess.run(
            exe + ["-in", deck, "-log", log, "-screen", screen],
            cwd=d,
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        )
        wall += time.perf_counter() - t0
        if p.returncode != 0:
            raise SystemExit(f"bare {backend} -in {deck} failed:\n{p.stderr[-2000:]}")
    bed, sink = log_costs(d / "log.bed"), log_costs(d / "log.sink")
    return {
        "wall_s": wall,
        "loop_s": bed["loop_s"] + sink["loop_s"],
        "steps": bed["steps"] + sink["steps"],
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenes", nargs="+", default=["ci", "quick"])
    ap.add_argument("--backends", nargs="+", default=["lammps"])
    ap.add_argument("--reps", type=int, default=2)
    ap.add_argument("-o", "--output", default=str(ROOT / "runs" / "bench-overhead"))
    ap.add_argument("--doc")
    a = ap.parse_args(argv)
    out = Path(a.output)
    rows = []
    loads = []
    for backend in a.backends:
        if backend == "liggghts" and liggghts_path() is None:
            print("liggghts not installed: skipped", file=sys.stderr)
            continue
        for scene in a.scenes:
            reps = []
            for k in range(a.reps):
                base = out / backend / scene / f"rep{k + 1}"
                loads.append(os.getloadavg()[0])
                order = ("A", "B") if k % 2 == 0 else ("B", "A")
                got = {}
                for which in order:
                    if which == "A":
                        got["A"] = run_sinkdem(scene, backend, base / "sinkdem")
                    else:
                        if "A" not in got:  # B needs the decks: render them the way A will
                            subprocess.run(
                                SINKDEM
                                + [
                                    "render",
                                    scene,
                                    "--backend",
                                    backend,
                                    "-o",
                                    str(base / "decks"),
                                ],
                                check=True,
                                capture_output=True,
                            )
                            decks = base / "decks"
                        else:
                            decks = base / "sinkdem" / "run"
                        got["B"] = run_bare(backend, decks, base / "bare")
                A, B = got["A"], got["B"]
                if A["steps"] != B["steps"]:
                    print(
                        f"warning: {scene} {backend} rep {k + 1}: steps differ (sinkdem "
                        f"{A['steps']}, "
                        f"bare {B['steps']})",
                        file=sys.stderr,
                    )
                ov = (A["wall_s"] - A["loop_s"]) - (B["wall_s"] - B["loop_s"])
                reps.append(
                    {
                        "A": A,
                        "B": B,
                        "overhead_s": ov,
                        "fraction": ov / A["wall_s"],
                        "ratio": A["wall_s"] / B["wall_s"],
                    }
                )
                print(
                    f"{backend} {scene} rep {k + 1}: sinkdem {A['wall_s']:.2f} s (loop "
                    f"{A['loop_s']:.2f}), "
                    f"bare {B['wall_s']:.2f} s (loop {B['loop_s']:.2f}); overhead {ov:.2f} s = "
                    f"{100 * ov / A['wall_s']:.2f} %",
                    file=sys.stderr,
                    flush=True,
                )
            loads.append(os.getloadavg()[0])
            rows.append({"backend": backend, "scene": scene, "reps": reps})
    info = machine_info()
    cmd = "python bench/bench_overhead.py " + " ".join(argv if argv is not None else sys.argv[1:])
    lines = [
        f"Command: `{cmd}`. Machine: {info['host']}, {info['cpu']}, {info['cores']} cores, "
        f"{info['lammps_version']}. Date: {info['date']}. "
        f"1-min load average: {min(loads):.2f} to "
        f"{max(loads):.2f} (shared machine; one engine process at a time).",
        "",
        "A = `sinkdem run SCENE` with an empty bed cache (bed packing + sink + parsing + fits), "
        "B = the same two decks through the bare engine. overhead = (T_A - loop_A) - (T_B - "
        "loop_B): "
        "the extra time sinkdem spends outside the engines' timestep loops (median over "
        "repetitions; "
        "A and B alternate in order).",
        "",
        "| backend | scene | reps | T_A sinkdem [s] | T_B bare [s] | loop A / loop B [s] | T_A / "
        "T_B | "
        "overhead [s] | overhead / T_A |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        reps = r["reps"]
        med = lambda f: statistics.median(f(x) for x in reps)  # noqa: E731
        lines.append(
            f"| {r['backend']} | {r['scene']} | {len(reps)} | "
            f"{med(lambda x: x['A']['wall_s']):.2f} | "
            f"{med(lambda x: x['B']['wall_s']):.2f} | {med(lambda x: x['A']['loop_s']):.2f} / "
            f"{med(lambda x: x['B']['loop_s']):.2f} | {med(lambda x: x['ratio']):.3f} | "
            f"{med(lambda x: x['overhead_s']):.2f} | {100 * med(lambda x: x['fraction']):.2f} % |"
        )
    text = "\n".join(lines) + "\n"
    print(text)
    out.mkdir(parents=True, exist_ok=True)
    (out / "overhead.md").write_text(text)
    (out / "overhead.json").write_text(json.dumps(rows, indent=2))
    if a.doc:
        write_doc_block(Path(a.doc), "overhead", text, "## Orchestration overhead")
    return 0


if __name__ == "__main__":
    sys.exit(main())
