"""Benchmark of the dump reader (orchestrator.readers.dump): throughput and peak memory.

    cd /work/main && .venv/bin/python bench/bench_dump.py [--size-mb 1000] [--gz] [--out
    docs/benchmarks.md]

Writes a synthetic `dump custom` file in a temporary directory (10 000 atoms, columns
id type x y z vx vy vz fx fy fz, "%g" numbers like LAMMPS, sorted by id, as
`dump_modify sort id` writes it), then times each reader in a fresh child process, which reports
its wall time and its peak resident memory (getrusage ru_maxrss). The file is deleted afterwards.
Targets: >= 100 MB/s for streaming every snapshot, < 300 MB peak RSS. Prints a markdown table and
writes it to --out.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
NATOMS = 10_000
COLUMNS = "id type x y z vx vy vz fx fy fz".split()
ATOM = 4321
VARIANTS = 4  # distinct snapshot bodies, cycled, so the check below knows every value


def _body(k: int, shuffle: bool) -> tuple[bytes, np.ndarray]:
    rng = np.random.default_rng(k)
    data = np.column_stack(
        [
            rng.uniform(0, 0.1, (NATOMS, 3)),
            rng.normal(0, 0.3, (NATOMS, 3)),
            rng.normal(0, 1e-3, (NATOMS, 3)),
        ]
    )
    ids = np.arange(1, NATOMS + 1)
    order = rng.permutation(NATOMS) if shuffle else np.arange(NATOMS)
    lines = [f"{i} 1 " + " ".join(f"{v:g}" for v in data[i - 1]) for i in ids[order]]
    return ("\n".join(lines) + "\n").encode(), data


def write_dump(path: Path, size_mb: float, shuffle: bool = False) -> int:
    bodies = [_body(k, shuffle)[0] for k in range(VARIANTS)]
    n = int(size_mb * 1e6 // len(bodies[0])) + 1
    head = (
        "ITEM: TIMESTEP\n{}\nITEM: NUMBER OF ATOMS\n%d\nITEM: BOX BOUNDS ff ff ff\n"
        "-0.05 0.05\n-0.05 0.05\n0 0.1\nITEM: ATOMS %s\n" % (NATOMS, " ".join(COLUMNS))
    )
    with open(path, "wb") as fh:
        for s in range(n):
            fh.write(head.format(s * 1000).encode())
            fh.write(bodies[s % VARIANTS])
    return n


def child(task: str, path: str) -> None:
    """Run one measurement in this (fresh) process and print a JSON line."""
    from orchestrator.readers.dump import atom_history, iter_dump

    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    t0 = time.perf_counter()
    check = None
    if task.startswith("stream"):
        workers = 2 if task.endswith("-2threads") else 1
        as_array = "array" in task
        n = s = 0
        for snap in iter_dump(path, as_array=as_array, workers=workers):
            n += 1
            s += snap.natoms
        check = {"snapshots": n, "atoms": s}
    elif task == "history":
        df = atom_history(path, ATOM)
        expect = np.array([float(f"{v:g}") for v in _body(1, False)[1][ATOM - 1]])
        row = df.iloc[1][COLUMNS[2:]].to_numpy(dtype=float)
        check = {"snapshots": len(df), "values_ok": bool(np.allclose(row, expect, rtol=1e-5))}
    elapsed = time.perf_counter() - t0
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    print(
        json.dumps(
            {
                "task": task,
                "s": elapsed,
                "rss_mb": rss / 1024,
                "rss0_mb": rss0 / 1024,
                "check": check,
            }
        )
    )


def run_child(task: str, path: Path) -> dict:
    out = subprocess.run(
        [sys.executable, __file__, "--child", task, str(path)],
        check=True,
        capture_output=True,
        text=True,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--size-mb", type=float, default=1000)
    ap.add_argument("--gz", action="store_true", help="also time a gzip copy (slow to write)")
    ap.add_argument("--out", default=str(ROOT / "docs" / "benchmarks.md"))
    ap.add_argument("--child", nargs=2, metavar=("TASK", "PATH"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        child(*args.child)
        return
    rows = []
    args.load = os.getloadavg()[0]
    with tempfile.TemporaryDirectory(prefix="sinkdem-bench-") as tmp:
        files = {"sorted": Path(tmp) / "dump.sorted", "unsorted": Path(tmp) / "dump.unsorted"}
        t = time.perf_counter()
        nsnap = write_dump(files["sorted"], args.size_mb)
        write_dump(files["unsorted"], args.size_mb, shuffle=True)
        print(f"wrote 2 x {nsnap} snapshots in {time.perf_counter() - t:.1f} s", file=sys.stderr)
        plan = [
            ("sorted", "stream"),
            ("sorted", "stream-array"),
            ("sorted", "stream-2threads"),
            ("sorted", "history"),
            ("unsorted", "stream"),
            ("unsorted", "history"),
        ]
        if args.gz:
            import gzip
            import shutil

            files["sorted.gz"] = Path(tmp) / "dump.sorted.gz"
            with open(files["sorted"], "rb") as src, gzip.open(files["sorted.gz"], "wb", 1) as dst:
                shutil.copyfileobj(src, dst, 16 << 20)
            plan += [("sorted.gz", "stream"), ("sorted.gz", "history")]
        for kind, task in plan:
            path = files[kind]
            run_child("history", path) if task == "history" else None  # warm the page cache
            r = run_child(task, path)
            mb = path.stat().st_size / 1e6
            text_mb = files["sorted"].stat().st_size / 1e6  # dump text read, gzip or not
            rows.append((kind, task, mb, text_mb, r))
            print(
                f"{kind:10s} {task:16s} {mb:8.0f} MB {r['s']:6.2f} s {text_mb / r['s']:7.1f} "
                f"MB/s RSS {r['rss_mb']:.0f} MB {r['check']}",
                file=sys.stderr,
            )
    table = report(rows, nsnap, args)
    print(table)
    from orchestrator.ladder.report import write_doc_section

    write_doc_section(Path(args.out), "dump", table)


def report(rows, nsnap, args) -> str:
    cpu = next(
        (
            ln.split(":", 1)[1].strip()
            for ln in open("/proc/cpuinfo")
            if ln.startswith("model name")
        ),
        platform.processor(),
    )
    what = {
        "stream": "`iter_dump(path)` -> DataFrame per snapshot",
        "stream-array": "`iter_dump(path, as_array=True)` -> ndarray per snapshot",
        "stream-2threads": "`iter_dump(path, workers=2)`",
        "history": f"`atom_history(path, {ATOM})`",
    }
    lines = [
        "## Dump reader (`orchestrator.readers.dump`)",
        "",
        f"Machine: {platform.node()}, {cpu}, {os.cpu_count()} cores, Python "
        f"{platform.python_version()}, numpy {np.__version__}, pandas "
        f"{__import__('pandas').__version__}. "
        f"Date: {dt.date.today().isoformat()}.",
        "",
        f"Command: `.venv/bin/python bench/bench_dump.py --size-mb {args.size_mb:g}"
        f"{' --gz' if args.gz else ''}` (1-min load average at start: {args.load:.2f}, "
        f"after the run: {os.getloadavg()[0]:.2f}; other jobs on this machine compete for "
        "its cores)",
        "",
        f"File: synthetic `dump custom` of {NATOMS} atoms x {nsnap} snapshots, columns "
        f'`{" ".join(COLUMNS)}`, LAMMPS\' `%g` formatting; "sorted" = ids in order '
        '(`dump_modify sort id`), "unsorted" = ids shuffled (as several MPI ranks write them). '
        "Each row is a fresh process; the file is in the page cache; peak RSS includes the "
        f"Python + numpy + pandas interpreter itself ({min(r['rss0_mb'] for *_, r in rows):.0f} "
        "MB before the reader starts). MB/s is dump text per second (for .gz: uncompressed text; "
        "the file on disk is smaller).",
        "",
        "| file | reader | file size (MB) | wall (s) | MB/s | peak RSS (MB) | check |",
        "|---|---|---:|---:|---:|---:|---|",
    ]
    for kind, task, mb, text_mb, r in rows:
        lines.append(
            f"| {kind} | {what[task]} | {mb:.0f} | {r['s']:.2f} | {text_mb / r['s']:.0f} | "
            f"{r['rss_mb']:.0f} | {json.dumps(r['check'])} |"
        )
    plain = [
        t / r["s"]
        for kind, task, mb, t, r in rows
        if task.startswith("stream") and not kind.endswith(".gz")
    ]
    gz = [t / r["s"] for kind, task, mb, t, r in rows if task == "stream" and kind.endswith(".gz")]
    rss = max(r["rss_mb"] for *_, r in rows)
    ok = min(plain) >= 100 and rss < 300
    lines += [
        "",
        f"Targets (plain 1 GB dump): >= 100 MB/s streaming every snapshot, < 300 MB peak "
        f"RSS. Measured: streaming {min(plain):.0f} to {max(plain):.0f} MB/s, peak RSS at "
        f"most {rss:.0f} MB: {'both met' if ok else 'NOT MET'}."
        + (
            f" gzip: {gz[0]:.0f} MB/s of text, gunzip (in a second thread) and parsing share "
            "the two cores."
            if gz
            else ""
        )
        + " `atom_history` reads one line per snapshot (bisection on sorted ids, one "
        "bytes.find otherwise), so it runs at the speed of reading the file (of gunzip for "
        ".gz).",
        "",
    ]
    return "\n".join(lines)


if __name__ == "__main__":
    main()
