"""Regenerate tests/logs_corpus/liggghts-3.8.0/: the logs of LIGGGHTS's own tutorials.

Run by hand (never by pytest), from the worktree root:

    nice -n 5 .venv/bin/python tests/logs_corpus/make_liggghts_corpus.py [--timeout 60] [NAME ...]

Each tutorial folder of Debian's liggghts-doc (examples/LIGGGHTS/Tutorials_public) is copied to a
temporary folder (the decks read their meshes/data files and write post/ there), and every
`in.*` deck in it is run with Debian's binary, `liggghts -in in.X`, one after the other in that
copy (so a deck reading another's restart file finds it; `init` decks first). The engine's own
`log.liggghts` is kept as `log.<tutorial path, dotted>.<deck>`; nothing else is kept. A deck still
running after --timeout seconds is killed and its log is NOT kept (it would differ on every run);
the MANIFEST lists it as skipped. The logs are not edited in any way.

MANIFEST.json (written next to the logs, merged with the LAMMPS entries already there) records,
per log: source (the deck's path in liggghts-doc, its sha256), engine banner, command, exit
code, wall seconds and date. Thermo values are deterministic; loop times and CPU columns change
on every regeneration, and so would any line number after a changed line: the tests count from
the text, so they follow.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import hashlib
import json
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

TUTORIALS = Path("/usr/share/doc/liggghts/examples/LIGGGHTS/Tutorials_public")
OUT = Path(__file__).resolve().parent / "liggghts-3.8.0"
MANIFEST = Path(__file__).resolve().parent / "MANIFEST.json"


def decks(folder: Path) -> list[Path]:
    return sorted(folder.glob("in.*"), key=lambda p: ("init" not in p.name, p.name))


def tutorial_folders() -> list[Path]:
    # ParScale's pascal/ folders hold inputs of PaScal (the particle solver coupled to LIGGGHTS),
    # not LIGGGHTS decks: not run
    return sorted(
        {p.parent for p in TUTORIALS.rglob("in.*") if p.is_file() and p.parent.name != "pascal"}
    )


def banner(log: Path) -> str | None:
    for line in log.read_text(errors="replace").splitlines()[:3]:
        if line.startswith("LIGGGHTS ("):
            return line.strip()
    return None


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--timeout", type=float, default=60.0)
    ap.add_argument("names", nargs="*", help="tutorial folder names (default: all)")
    args = ap.parse_args()
    OUT.mkdir(parents=True, exist_ok=True)
    manifest = (
        json.loads(MANIFEST.read_text()) if MANIFEST.exists() else {"files": {}, "skipped": {}}
    )
    manifest.setdefault("skipped", {})
    for folder in tutorial_folders():
        rel = folder.relative_to(TUTORIALS)
        if args.names and folder.name not in args.names:
            continue
        with tempfile.TemporaryDirectory(prefix="lig-tut-") as tmp:
            work = Path(tmp) / folder.name
            shutil.copytree(folder, work)
            (work / "post").mkdir(exist_ok=True)
            for deck in decks(work):
                name = f"log.{'.'.join(rel.parts)}.{deck.name[3:]}"
                src = f"liggghts-doc:examples/LIGGGHTS/Tutorials_public/{rel}/{deck.name}"
                cmd = ["liggghts", "-in", deck.name]
                (work / "log.liggghts").unlink(missing_ok=True)
                t0 = time.monotonic()
                try:
                    with open(work / "screen.txt", "wb") as screen:
                        rc = subprocess.run(
                            cmd,
                            cwd=work,
                            stdout=screen,
                            stderr=subprocess.STDOUT,
                            stdin=subprocess.DEVNULL,
                            timeout=args.timeout,
                        ).returncode
                except subprocess.TimeoutExpired:
                    dt = time.monotonic() - t0
                    print(f"SKIP {name}: still running after {dt:.0f} s")
                    manifest["skipped"][name] = {
                        "source": src,
                        "reason": f"killed after {args.timeout:.0f} s (longer than the limit)",
                    }
                    manifest["files"].pop(f"liggghts-3.8.0/{name}", None)
                    continue
                dt = time.monotonic() - t0
                log = work / "log.liggghts"
                if not log.exists():
                    print(f"SKIP {name}: no log.liggghts (rc {rc})")
                    manifest["skipped"][name] = {
                        "source": src,
                        "reason": f"no log written, rc {rc}",
                    }
                    continue
                shutil.copyfile(log, OUT / name)
                manifest["skipped"].pop(name, None)
                manifest["files"][f"liggghts-3.8.0/{name}"] = {
                    "source": src,
                    "deck_sha256": hashlib.sha256(deck.read_bytes()).hexdigest(),
                    "engine": banner(log),
                    "release": "LIGGGHTS-PUBLIC 3.8.0 (Debian)",
                    "ranks": 1,
                    "produced": f"{' '.join(cmd)} (in a copy of the tutorial folder; "
                    "tests/logs_corpus/make_liggghts_corpus.py)",
                    "rc": rc,
                    "wall_s": round(dt, 1),
                    "date": _dt.datetime.now().isoformat(timespec="seconds"),
                }
                print(f"ok   {name}: rc {rc}, {dt:.1f} s, {log.stat().st_size} bytes")
                MANIFEST.write_text(json.dumps(manifest, indent=1, sort_keys=True) + "\n")
    MANIFEST.write_text(json.dumps(manifest, indent=1, sort_keys=True) + "\n")


if __name__ == "__main__":
    main()
