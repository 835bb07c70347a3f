"""Throughput at the paper's scale: particle-steps per second of the paper-fast scene (1.75e5 beads)
on 1 and 2 MPI ranks, and the cost of the progress feed (thermo every few seconds of wall time
against a thermo line only at the end), measured on short sinks into the cached full-scale bed.

    SINKDEM_CACHE=~/sinkdem-cache .venv/bin/python bench/bench_scale.py --doc docs/benchmarks.md

Each setting is a real `sinkdem run paper-fast` cut short (a fixed run of --sink-s seconds after a
short re-equilibration); the settings alternate (A B A B ...) so that a change in the machine's
load hits both; particle-steps/s is the engine's own Loop time over the steps it reports. The bed
must be cached (it is packed first otherwise, which takes tens of minutes).
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from orchestrator.ladder.report import machine_info, write_doc_section

SHORT = [
    "--set",
    "stop.fixed_run=true",
    "--set",
    "stop.rest_window_factor=0.05",
    "--set",
    "settle.equilibrate_time_s=0.002",
]


def one(np_ranks: int, sink_s: float, extra: list[str], scene: str) -> dict:
    with tempfile.TemporaryDirectory(prefix="sinkdem-scale-") as d:
        cmd = [
            sys.executable,
            "-m",
            "orchestrator.cli",
            "run",
            scene,
            "--np",
            str(np_ranks),
            "--json",
            "--no-progress",
            "-o",
            str(Path(d) / "run"),
            *SHORT,
            "--set",
            f"stop.max_time_s={sink_s}",
            *extra,
        ]
        p = subprocess.run(cmd, capture_output=True, text=True)
        res = (
            json.loads(p.stdout) if p.stdout.strip().startswith("{") else {"error": p.stderr[-500:]}
        )
        lines = (
            (Path(d) / "run" / "log.sink").read_text().count("\n")
            if (Path(d) / "run" / "log.sink").exists()
            else 0
        )
    return {
        "np": np_ranks,
        "extra": " ".join(extra),
        "loop_s": res.get("loop_s"),
        "steps": res.get("steps"),
        "particles": res.get("particles"),
        "particle_steps_per_s": res.get("particle_steps_per_s"),
        "bed_reused": res.get("bed_reused"),
        "log_lines": lines,
        "status": res.get("status"),
        "error": res.get("error"),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scene", default="paper-fast")
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--sink-s", type=float, default=0.004)
    ap.add_argument("--doc", type=Path)
    args = ap.parse_args(argv)
    settings = [
        ("np1", 1, []),
        ("np2", 2, []),
        ("np1-thermo-end", 1, ["--set", "output.thermo_interval_s=1.0"]),
    ]
    rows = {k: [] for k, _, _ in settings}
    for _ in range(args.repeats):
        for key, np_ranks, extra in settings:
            r = one(np_ranks, args.sink_s, extra, args.scene)
            rows[key].append(r)
            print(json.dumps({"setting": key, **r}), flush=True)
    med = {
        k: statistics.median(x["particle_steps_per_s"] for x in v if x["particle_steps_per_s"])
        for k, v in rows.items()
        if any(x["particle_steps_per_s"] for x in v)
    }
    mi = machine_info()
    n = next((x["particles"] for v in rows.values() for x in v if x["particles"]), None)
    lines = [
        f"Scene `{args.scene}` ({n} particles), short sinks of {args.sink_s} s into the cached "
        f"bed, "
        f"{args.repeats} alternating repeats per setting; "
        f"`{' '.join(['python bench/bench_scale.py'] + (argv or sys.argv[1:]))}`; "
        f"{mi['cpu']}, {mi['cores']} cores (shared: load {mi['load1']:.1f} at the start), "
        f"LAMMPS {mi['lammps_version']}, {mi['date']}.",
        "",
        "| setting | particle-steps/s (median) | runs | thermo lines in log.sink |",
        "|---|---:|---:|---:|",
    ]
    for key, v in rows.items():
        if key in med:
            lines.append(
                f"| {key} | {med[key]:.3g} | {len(v)} | "
                f"{statistics.median(x['log_lines'] for x in v):.0f} |"
            )
    if "np1" in med and "np2" in med:
        lines += [
            "",
            f"2 ranks against 1: {med['np2'] / med['np1']:.2f}x. Per particle-step on one rank: "
            f"{1 / med['np1']:.3g} s (the estimator's table: data/throughput.json).",
        ]
    if "np1" in med and "np1-thermo-end" in med:
        lines.append(
            f"Progress feed (thermo every ~4 s of wall time) against thermo at the end only: "
            f"{med['np1'] / med['np1-thermo-end']:.3f} of the throughput."
        )
    text = "\n".join(lines)
    print(text)
    if args.doc:
        write_doc_section(args.doc, "scale", "## Throughput at the paper's scale\n\n" + text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
