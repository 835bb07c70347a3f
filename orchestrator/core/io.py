"""The file and data utilities of every layer: atomic writes, JSON cleaning, flattening, TOML
reading.

One copy of each: result.json, bed.json, summary.json, results.csv and the campaign files are all
written through `write_atomic`, so a reader never sees a partial file. Every write here names its
file when it fails (`naming`: the OSError carries the path, and the CLI prints
`cannot write <path>: <reason>`).
"""

from __future__ import annotations

import errno
import json
import math
import os
import shutil
import tempfile
import tomllib
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterator

from orchestrator.core.errors import SpecError


FULL_DISK_BYTES = 1 << 20
"""A file system with less free than this (1 MiB) after an engine's output came out cut short is
taken as full: the output is reported as a write that failed for want of space (`no_space`)."""


@contextmanager
def naming(path: Path | str) -> Iterator[None]:
    """Inside it, an OSError that names no file (a full disk on write(), a failed rename) names
    `path`: the CLI prints `cannot write <path>: <reason>`."""
    try:
        yield
    except OSError as exc:
        if getattr(exc, "filename", None) and str(exc.filename) == str(path):
            raise
        raise OSError(exc.errno, exc.strerror or str(exc), str(path)) from exc


def write_text(path: Path | str, text: str) -> None:
    """`text` to `path` in place (an engine deck, a log line); a failure names `path`."""
    with naming(path):
        Path(path).write_text(text)


def no_space(folder: Path | str) -> int | None:
    """Bytes free on `folder`'s file system when under FULL_DISK_BYTES (a full disk), else None.
    Counted as the writer sees it: root writes into the blocks ext4 reserves, others do not."""
    try:
        st = os.statvfs(folder)
    except OSError:
        return None
    free = st.f_frsize * (st.f_bfree if os.geteuid() == 0 else st.f_bavail)
    return free if free < FULL_DISK_BYTES else None


def cut_short(path: Path | str, why: str) -> OSError | None:
    """The error of an engine output `path` cut short by a full disk (`why`: what is wrong with
    it), or None when its file system has room (then the output is wrong for another reason)."""
    folder = Path(path).parent
    while not folder.exists() and folder != folder.parent:  # a scratch folder renamed away
        folder = folder.parent
    free = no_space(folder)
    if free is None:
        return None
    total_mb = shutil.disk_usage(folder).total / 1e6
    return OSError(
        errno.ENOSPC,
        f"No space left on device: {free} bytes free of {total_mb:.3g} MB, and {why}",
        str(path),
    )


def write_atomic(path: Path, text: str) -> None:
    """Write `text` to `path` via a temporary file and rename: readers never see a partial file
    (and the file as it was stays until the new one replaces it). A failure names `path`."""
    path = Path(path)
    with naming(path):
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
        try:
            with os.fdopen(fd, "w") as fh:
                fh.write(text)
                fh.flush()
                os.fsync(fh.fileno())
            os.replace(tmp, path)
        except BaseException:
            try:
                os.unlink(tmp)
            except OSError:
                pass
            raise


def _json_default(x):
    """numpy scalars and paths in a JSON document (json.dumps's `default`)."""
    if type(x).__module__ == "numpy" and hasattr(x, "item"):
        return x.item()
    if isinstance(x, Path):
        return str(x)
    raise TypeError(f"not JSON serialisable: {type(x).__name__}")


def write_json_atomic(path: Path, obj: Any) -> None:
    """`obj` as indented JSON, atomically; NaN is refused (clean the document first:
    `clean_json`)."""
    write_atomic(
        path,
        json.dumps(obj, indent=2, sort_keys=False, allow_nan=False, default=_json_default) + "\n",
    )


def clean_json(x: Any) -> Any:
    """Plain JSON values, recursively: numpy scalars -> bool/int/float, NaN and inf -> None, tuples
    -> lists; anything else as it is."""
    if isinstance(x, dict):
        return {k: clean_json(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [clean_json(v) for v in x]
    if type(x).__module__ == "numpy" and hasattr(x, "item"):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def flatten(d: dict, prefix: str = "", sep: str = ".") -> dict:
    """{"a": {"b": 1}} -> {"a.b": 1}: nested tables as dotted keys."""
    out = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(flatten(v, key + sep, sep))
        else:
            out[key] = v
    return out


def read_toml(path: Path | str, what: str, missing: str = "an existing TOML file") -> dict:
    """The TOML file `path` as a dict; SpecError naming `what` when it is missing (`missing` says
    what is valid instead), not UTF-8 or not TOML."""
    p = Path(path)
    if not p.is_file():
        raise SpecError(
            f"{what} {str(p)!r}: file does not exist; valid: {missing}",
            path=what,
            value=str(p),
            valid="existing file",
        )
    try:
        return tomllib.loads(p.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(
            f"{p}: TOML syntax error: {exc}", path=str(p), value=None, valid="TOML"
        ) from None
    except UnicodeDecodeError:
        raise SpecError(
            f"{p}: not a UTF-8 text file", path=str(p), value=None, valid="TOML"
        ) from None
