"""MPI ranks on one run: the sink phase of one scene with 1 and 2 ranks, on the same cached bed.

    cd /work/main && .venv/bin/python bench/bench_parallel.py [--scene standard] [--reps 2] \
        [-o runs/bench-parallel] [--doc docs/benchmarks.md]

The bed is packed once (one rank) into OUT/beds; then `sinkdem run SCENE --np N` sinks on it with
N = 1 and N = 2, alternating (1 2, then 2 1, ...). Measured: the sink log's `Loop time`, its steps
and the atoms each rank holds (`Nlocal` min/max); speed-up = loop(1 rank) / loop(2 ranks), the
median over repetitions. Both runs do the same steps on the same bed; only the decomposition
differs.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

from orchestrator.ladder.execution import NLOCAL_RE, log_costs  # noqa: E402
from orchestrator.ladder.report import machine_info, write_doc_block  # noqa: E402

SINKDEM = [sys.executable, "-m", "orchestrator.cli"]


def run(scene: str, ranks: int, out: Path, beds: Path) -> dict:
    d = out / f"np{ranks}"
    p = subprocess.run(
        SINKDEM
        + [
            "run",
            scene,
            "--np",
            str(ranks),
            "--json",
            "--no-progress",
            "-o",
            str(d),
            "--bed-cache",
            str(beds),
        ],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    if p.returncode != 0:
        raise SystemExit(f"sinkdem run {scene} --np {ranks} failed:\n{p.stderr[-2000:]}")
    res = json.loads(p.stdout)
    log = (d / "log.sink").read_text()
    c = log_costs(d / "log.sink")
    nl = [tuple(map(float, m)) for m in NLOCAL_RE.findall(log)]
    return {
        "ranks": ranks,
        "loop_s": c["loop_s"],
        "steps": c["steps"],
        "z_sink_m": res["z_sink_m"],
        "nlocal_max": max(x[1] for x in nl) if nl else None,
        "nlocal_min": min(x[2] for x in nl) if nl else None,
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scene", default="standard")
    ap.add_argument("--reps", type=int, default=2)
    ap.add_argument("-o", "--output", default=str(ROOT / "runs" / "bench-parallel"))
    ap.add_argument("--doc")
    a = ap.parse_args(argv)
    out = Path(a.output)
    beds = out / "beds"
    rows = []
    for k in range(a.reps):
        order = (1, 2) if k % 2 == 0 else (2, 1)
        got = {n: run(a.scene, n, out / f"rep{k + 1}", beds) for n in order}
        if got[1]["steps"] != got[2]["steps"]:
            print(
                f"rep {k + 1}: steps differ ({got[1]['steps']} vs {got[2]['steps']})",
                file=sys.stderr,
            )
        rows.append(got)
        print(
            f"rep {k + 1}: 1 rank {got[1]['loop_s']:.1f} s, 2 ranks {got[2]['loop_s']:.1f} s",
            file=sys.stderr,
        )
    info = machine_info()
    med = lambda n: statistics.median(r[n]["loop_s"] for r in rows)  # noqa: E731
    two = rows[-1][2]
    cmd = "python bench/bench_parallel.py " + " ".join(argv if argv is not None else sys.argv[1:])
    text = "\n".join(
        [
            f"Command: `{cmd}`. Machine: {info['host']}, {info['cpu']}, {info['cores']} cores, "
            f"{info['lammps_version']}. "
            f"Date: {info['date']}.",
            "",
            f"Sink phase of `{a.scene}` on one cached bed, {a.reps} repetitions alternating the "
            f"order; loop = the "
            "sink log's `Loop time` (median).",
            "",
            "| ranks | sink loop [s] | steps | atoms per rank (min / max) | speed-up |",
            "|---:|---:|---:|---|---:|",
            f"| 1 | {med(1):.1f} | {rows[-1][1]['steps']} | {rows[-1][1]['nlocal_min']:.0f} / "
            f"{rows[-1][1]['nlocal_max']:.0f} | 1.00 |",
            f"| 2 | {med(2):.1f} | {two['steps']} | {two['nlocal_min']:.0f} / "
            f"{two['nlocal_max']:.0f} | "
            f"{med(1) / med(2):.2f} |",
            "",
        ]
    )
    print(text)
    out.mkdir(parents=True, exist_ok=True)
    (out / "parallel.md").write_text(text)
    if a.doc:
        write_doc_block(Path(a.doc), "parallel", text, "## MPI ranks on one run")
    return 0


if __name__ == "__main__":
    sys.exit(main())
