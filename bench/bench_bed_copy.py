"""How a run folder should hold its bed.data: copy, reflink or hard link to a read-only file.

    cd /work/main && .venv/bin/python bench/bench_bed_copy.py [--atoms 175440] [--reps 7] \
        [--dir /tmp] [--doc docs/benchmarks.md]

A synthetic bed.data in write_data's format (atom_style sphere: an Atoms and a Velocities section,
rows as LAMMPS writes them) of the paper-scale bed (175440 beads, as in
docs/data/paper-fast-run/bed.json),
in a folder on the file system the cache and the run folders share (`--dir`). For each way of
putting it into a run folder: the wall time (median of `--reps`, the ways alternating in order,
the source in the page cache), the disk the run folder's file adds (statvfs free before and after,
fsync'ed), and whether truncating the cache's file afterwards (as this process's user) changes the
run folder's file. The checksum the cache verifies with (sha256 of the file) is timed too.
"""

from __future__ import annotations

import argparse
import fcntl
import hashlib
import os
import random
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from orchestrator.ladder.report import machine_info, write_doc_block  # noqa: E402
from orchestrator.run.bedcache import FICLONE  # noqa: E402


def synthetic_bed(path: Path, atoms: int, seed: int = 1) -> None:
    """A bed.data of `atoms` beads in write_data's sphere format (shortest round-trip floats)."""
    rng = random.Random(seed)
    lines = [
        "LAMMPS data file via write_data, synthetic (bench/bench_bed_copy.py)",
        "",
        f"{atoms} atoms",
        "2 atom types",
        "",
        "-0.1 0.1 xlo xhi",
        "-0.1 0.1 ylo yhi",
        "-0.01 0.4 zlo zhi",
        "",
        "Atoms # sphere",
        "",
    ]
    for i in range(1, atoms + 1):
        x, y, z = (rng.uniform(-0.1, 0.1) for _ in range(3))
        lines.append(f"{i} 1 0.005 14 {x!r} {y!r} {z!r} 0 0 0")
    lines += ["", "Velocities", ""]
    for i in range(1, atoms + 1):
        lines.append(f"{i} " + " ".join(repr(rng.gauss(0, 1e-3)) for _ in range(6)))
    path.write_text("\n".join(lines) + "\n")


def _reflink(src: Path, dst: Path) -> None:
    with open(src, "rb") as fin, open(dst, "wb") as fout:
        fcntl.ioctl(fout.fileno(), FICLONE, fin.fileno())


def _copy_file_range(src: Path, dst: Path) -> None:
    with open(src, "rb") as fin, open(dst, "wb") as fout:
        left = os.fstat(fin.fileno()).st_size
        while left > 0:
            n = os.copy_file_range(fin.fileno(), fout.fileno(), left)
            if n == 0:
                break
            left -= n


def _hardlink_readonly(src: Path, dst: Path) -> None:
    os.chmod(src, 0o444)
    os.link(src, dst)


WAYS = {
    "hard link to a read-only file": _hardlink_readonly,
    "reflink (ioctl FICLONE)": _reflink,
    "os.copy_file_range": _copy_file_range,
    "shutil.copyfile (sendfile)": lambda s, d: shutil.copyfile(s, d),
    "cp --reflink=auto": lambda s, d: subprocess.run(
        ["cp", "--reflink=auto", str(s), str(d)], check=True
    ),
}


def _free(folder: Path) -> int:
    st = os.statvfs(folder)
    return st.f_bfree * st.f_frsize


def measure(way, src: Path, work: Path, reps: int, tag: str) -> dict:
    """Wall times and disk added of `reps` placements (or the error of a way not supported here)."""
    times, disks = [], []
    for rep in range(reps):
        dst = work / f"run-{tag}-{rep}" / "bed.data"
        dst.parent.mkdir()
        os.sync()
        before = _free(work)
        t0 = time.perf_counter()
        try:
            way(src, dst)
            with open(dst, "rb") as fh:
                os.fsync(fh.fileno())
        except (OSError, subprocess.CalledProcessError) as exc:
            shutil.rmtree(dst.parent)
            return {"error": getattr(exc, "strerror", None) or str(exc)}
        times.append(time.perf_counter() - t0)
        os.sync()
        disks.append(before - _free(work))
        shutil.rmtree(dst.parent)
    return {"times": times, "disks": disks}


def _survives(way, src: Path, work: Path) -> bool:
    """Whether a run folder's file stays whole when the cache's file is truncated after it."""
    cache = work / "cache-copy.data"
    shutil.copyfile(src, cache)
    dst = work / "survive.data"
    way(cache, dst)
    want = hashlib.sha256(dst.read_bytes()).hexdigest()
    os.truncate(cache, cache.stat().st_size // 2)  # what `truncate -s` does; root ignores 0444
    ok = hashlib.sha256(dst.read_bytes()).hexdigest() == want
    dst.unlink()
    cache.unlink()
    return ok


def _sha256_s(src: Path, reps: int) -> float:
    from orchestrator.run.bedcache import file_facts

    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        file_facts(src)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def table(src: Path, rows: dict, sha_s: float, atoms: int) -> str:
    size = src.stat().st_size
    out = [
        f"bed.data of {atoms} beads: {size / 1e6:.1f} MB; sha256 of it (the cache's check, "
        f"run/bedcache.py): {sha_s * 1e3:.0f} ms.",
        "",
        "| way | time [ms] | disk added [MB] | run folder's file whole after the cache's is "
        "truncated |",
        "|---|---:|---:|---|",
    ]
    for name, r in rows.items():
        if "error" in r:
            out.append(f"| {name} | not supported here: {r['error']} | | |")
        else:
            out.append(
                f"| {name} | {r['time_s'] * 1e3:.1f} | {r['disk_bytes'] / 1e6:.1f} | "
                f"{'yes' if r['survives'] else 'no'} |"
            )
    return "\n".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--atoms", type=int, default=175440)
    ap.add_argument("--reps", type=int, default=7)
    ap.add_argument("--dir", type=Path, default=Path(tempfile.gettempdir()))
    ap.add_argument("--doc", type=Path)
    args = ap.parse_args(argv)
    work = Path(tempfile.mkdtemp(prefix="bench-bed-copy-", dir=args.dir))
    try:
        src = work / "bed.data"
        synthetic_bed(src, args.atoms)
        src.read_bytes()  # into the page cache
        rows = {name: {"times": [], "disks": []} for name in WAYS}
        for rep in range(args.reps):  # the ways alternate: forward, then backward
            for name in list(WAYS) if rep % 2 == 0 else list(WAYS)[::-1]:
                if "error" not in rows[name]:
                    r = measure(WAYS[name], src, work, 1, f"{rep}-{len(rows[name]['times'])}")
                    rows[name] = r if "error" in r else {k: rows[name][k] + r[k] for k in r}
                os.chmod(src, 0o644)
        for name, r in rows.items():
            if "error" not in r:
                r.update(
                    time_s=statistics.median(r["times"]),
                    disk_bytes=statistics.median(r["disks"]),
                    survives=_survives(WAYS[name], src, work),
                )
        body = table(src, rows, _sha256_s(src, args.reps), args.atoms)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    info = machine_info()
    fs = subprocess.run(["df", "-T", str(args.dir)], capture_output=True, text=True).stdout.split()
    doc = f" --doc {args.doc}" if args.doc else ""
    fs_type = fs[-6] if len(fs) >= 7 else "?"
    user = "root" if os.geteuid() == 0 else "non-root"
    head = (
        f"Command: `python bench/bench_bed_copy.py --atoms {args.atoms} --reps {args.reps}"
        f"{doc}`. "
        f"Machine: {info['host']}, {info['cores']} cores, file system {fs_type} ({args.dir}), "
        f"user {user}. Date: {info['date']}; 1-min load average {info['load1']:.2f} "
        "(shared machine)."
    )
    text = head + "\n\n" + body
    print(text)
    if args.doc:
        write_doc_block(args.doc, "bed-copy", text, "## Bed files in run folders")
    return 0


if __name__ == "__main__":
    sys.exit(main())
