"""The bed cache checks itself: what bed.json records of bed.data, the check before a cached bed is
reused, a damaged entry set aside, and each run folder's own copy of the bed.

A bed is packed once and reused by every run that needs it, so a damaged cache entry (a truncated
bed.data, a file edited by hand, a disk that filled up) must never reach an engine nor a finished
run folder:

- when a bed is packed, bed.json records the sha256, the size and the atom count of its bed.data,
  after checking the file is whole (`stamp`: every atom section holds the header's atom count);
- before a cached bed is reused its bed.data is checked against them (`damage`); an entry of an
  earlier version, whose bed.json has no checksum, is checked whole once and its figures are kept
  in bed.check.json beside its bed.json, which is never rewritten (as bed.volume.json is);
- a damaged entry is renamed `<key>.damaged-<UTC time>` with the reason in `damaged.txt`, named
  on stderr, and the bed is packed again (`set_aside`);
- a run folder holds its own copy of bed.data, bed.in and log.bed (`place`): a reflink where the
  file system has one (a copy that shares blocks until either side is written), else a plain copy
  (docs/benchmarks.md, "Bed files in run folders": a hard link, even to a read-only file, lets a
  truncation of the cache, by root or after a chmod, cut every run folder that shares it). The
  copy is checked against bed.json before the engine reads it.
"""

from __future__ import annotations

import fcntl
import functools
import hashlib
import json
import os
import shutil
import sys
import time
from pathlib import Path
from typing import Optional

from filelock import FileLock

from orchestrator.core.errors import EngineError, ParseError, SinkdemError
from orchestrator.core.io import cut_short, naming, write_atomic
from orchestrator.decks.variables import BED_DATA_FILE
from orchestrator.readers.datafile import complete_atoms

CHECK_FILE = "bed.check.json"
"""Beside an earlier version's bed.json: its bed.data's checksum, measured once on first reuse."""
BED_FILES = (BED_DATA_FILE, "bed.in", "log.bed")
FICLONE = 0x40049409  # linux/fs.h _IOW(0x94, 9, int): share the source's blocks (btrfs, xfs, ...)


class DamagedBed(SinkdemError):
    """A bed cache entry whose bed.data is not what was packed (named, with the reason)."""

    exit_code = 1

    def __init__(self, entry: Path, reason: str):
        self.entry, self.reason = Path(entry), reason
        super().__init__(f"bed cache entry {entry} is damaged: {reason}")


def file_facts(path: Path) -> dict:
    """sha256 and size of a file, read once in 1 MiB blocks."""
    h, size = hashlib.sha256(), 0
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
            size += len(block)
    return {"data_sha256": h.hexdigest(), "data_size_bytes": size}


def whole_data_file(path: Path) -> int:
    """The atom count of a bed.data written whole (readers.datafile.complete_atoms); a file cut
    short by a full disk raises OSError naming it (`cannot write <path>: No space left ...`)."""
    try:
        return complete_atoms(path)
    except ParseError as exc:
        full = cut_short(path, f"the engine's {Path(path).name} is cut short ({exc})")
        if full is not None:
            raise full from None
        raise


def stamp(info, data_file: Path) -> None:
    """Record on a freshly packed bed (a BedInfo) the checksum, size and atom count of its data."""
    atoms = whole_data_file(data_file)
    for key, value in {**file_facts(data_file), "data_atoms": atoms}.items():
        setattr(info, key, value)


def _recorded(info) -> Optional[dict]:
    """What bed.json (or, for an earlier version's entry, bed.check.json) records of bed.data."""
    if getattr(info, "data_sha256", None):
        return {
            "data_sha256": info.data_sha256,
            "data_size_bytes": info.data_size_bytes,
            "by": "bed.json",
        }
    try:
        side = json.loads((Path(info.path) / CHECK_FILE).read_text())
        return {
            "data_sha256": side["data_sha256"],
            "data_size_bytes": int(side["data_size_bytes"]),
            "by": CHECK_FILE,
        }
    except (OSError, ValueError, KeyError, TypeError):
        return None


def _measure_legacy(info, data: Path) -> Optional[str]:
    """An earlier version's entry: its bed.data checked whole, its figures kept in bed.check.json
    (written whole, atomically; a cache that cannot be written only means measuring again)."""
    try:
        atoms = complete_atoms(data)
    except ParseError as exc:
        return str(exc)
    facts = {
        **file_facts(data),
        "data_atoms": atoms,
        "measured_from": BED_DATA_FILE,
        "measured_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }
    try:
        write_atomic(Path(info.path) / CHECK_FILE, json.dumps(facts, indent=2) + "\n")
    except OSError:
        pass
    return None


def damage(info) -> Optional[str]:
    """Why the entry of `info` (a BedInfo from bed.json) cannot be handed to an engine, or None.

    With a recorded checksum: bed.data missing, of another size or another sha256. Without one (an
    earlier version's entry): a bed.data not whole; one whose data file is gone entirely is found
    as it was (its bed.json is what a finished campaign reads) and is packed again only when a run
    needs its data (`place`)."""
    data = Path(info.path) / BED_DATA_FILE
    want = _recorded(info)
    if want is None:
        why = _measure_legacy(info, data) if data.exists() else None
        if why is None and data.exists():
            _own_inode(data)
        return why
    if not data.is_file():
        return f"{data} is missing"
    size = data.stat().st_size
    if size != want["data_size_bytes"]:
        return f"{data} is {size} bytes, {want['by']} records {want['data_size_bytes']}"
    got = file_facts(data)["data_sha256"]
    if got != want["data_sha256"]:
        return (
            f"the sha256 of {data} is {got[:16]}..., {want['by']} records "
            f"{want['data_sha256'][:16]}..."
        )
    _own_inode(data)
    return None


def _own_inode(data: Path) -> None:
    """A cache bed.data hard-linked into run folders by an earlier version gets an inode of its
    own (copied, then renamed over), so that what is done to the cache no longer reaches them."""
    try:
        if data.stat().st_nlink <= 1:
            return
        part = data.with_name(f".{data.name}.{os.getpid()}.own")
        shutil.copyfile(data, part)
        os.replace(part, data)
    except OSError:
        pass


def set_aside(entry: Path, reason: str, *, locked: bool = False) -> Optional[Path]:
    """Rename a damaged cache entry `<key>.damaged-<UTC time>` (reason in damaged.txt) and say so on
    stderr; under the key's lock unless the caller holds it (`locked`). Returns the new path."""
    entry = Path(entry)
    if not locked:
        with FileLock(str(entry.parent / f"{entry.name}.lock")):
            return set_aside(entry, reason, locked=True)
    if not entry.exists():
        return None  # another process set it aside already
    base = f"{entry.name}.damaged-{time.strftime('%Y%m%dT%H%M%SZ', time.gmtime())}"
    dest, n = entry.with_name(base), 1
    while dest.exists():
        n += 1
        dest = entry.with_name(f"{base}-{n}")
    with naming(dest):
        os.rename(entry, dest)
    try:
        (dest / "damaged.txt").write_text(f"{reason}\n")
    except OSError:
        pass
    print(
        f"sinkdem: warning: bed cache entry {entry} is damaged ({reason}): set aside as {dest}; "
        "the bed is packed again",
        file=sys.stderr,
        flush=True,
    )
    return dest


def _clone(src: Path, dst: Path) -> str:
    """Copy `src` to `dst` sharing its blocks where the file system can (FICLONE), else byte for
    byte (shutil.copyfile: sendfile). Returns the way it was done."""
    with open(src, "rb") as fin, open(dst, "wb") as fout:
        try:
            fcntl.ioctl(fout.fileno(), FICLONE, fin.fileno())
            return "reflink"
        except OSError:
            pass
    shutil.copyfile(src, dst)
    return "copy"


def _matches(path: Path, want: dict) -> bool:
    got = file_facts(path)
    return all(got[k] == want[k] for k in got)


def place(info, run_dir: Path) -> None:
    """The bed files of `info` into `run_dir`, each a file of the run folder's own (`_clone`),
    written beside and renamed into place (an earlier hard link to the cache is replaced, never
    written through); bed.data checked against bed.json first. DamagedBed when it does not match."""
    entry = Path(info.path)
    want = _recorded(info)
    if not (entry / BED_DATA_FILE).is_file():
        raise DamagedBed(entry, f"{entry / BED_DATA_FILE} is missing")
    for name in BED_FILES:
        src, dst = entry / name, Path(run_dir) / name
        part = dst.with_name(f".{name}.{os.getpid()}.part")
        with naming(dst):
            _clone(src, part)
            if name == BED_DATA_FILE and want is not None and not _matches(part, want):
                part.unlink()
                raise DamagedBed(
                    entry, f"{src} does not match the sha256 and size {want['by']} records"
                )
            os.replace(part, dst)


def names_full_disk(pack):
    """Decorate the bed packing (`beds._pack_once(job, ...)`, its scratch folder job.tmp): an engine
    failure or an output that cannot be read, in a scratch folder on a full disk, is a write that
    failed for want of space, named: `cannot write <tmp>/bed.data: No space left on device ...`."""

    @functools.wraps(pack)
    def wrapper(job, *args, **kwargs):
        try:
            return pack(job, *args, **kwargs)
        except (EngineError, ParseError) as exc:
            full = cut_short(
                Path(job.tmp) / BED_DATA_FILE, f"the bed deck's output is cut short ({exc})"
            )
            if full is not None:
                raise full from None
            raise

    return wrapper


def names_cache_writes(default_dir):
    """Decorate `beds.ensure_bed(target, cache_dir=...)`: an OSError that names no file (a full disk
    in a copy of an attempt, a rename) names the cache entry being written, `<cache>/<bed key>`
    (`default_dir()` when no cache_dir is given)."""

    def decorate(ensure):
        @functools.wraps(ensure)
        def wrapper(target, *args, **kwargs):
            try:
                return ensure(target, *args, **kwargs)
            except OSError as exc:
                if getattr(exc, "filename", None):
                    raise
                entry = Path(kwargs.get("cache_dir") or default_dir()) / target.bed_key
                raise OSError(exc.errno, exc.strerror or str(exc), str(entry)) from exc

        return wrapper

    return decorate
