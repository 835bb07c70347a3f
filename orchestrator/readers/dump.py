"""LAMMPS / LIGGGHTS text dumps (`dump custom`, `dump atom`; plain or .gz) -> snapshots.

Pure I/O, no physics. The file is read in fixed-size chunks and cut into snapshots by searching the
bytes for "ITEM:" markers (C speed, no Python loop over lines); each snapshot's atom block is handed
to pandas' C reader in one call. Memory therefore stays at one chunk plus one snapshot, whatever the
file size. Scaled coordinates (xs ys zs, xsu ysu zsu, as `dump atom` writes them) are unscaled with
the box bounds, orthogonal or triclinic.

A last snapshot with fewer atom lines than its "NUMBER OF ATOMS" (a killed run, a dump still being
written) is dropped; `strict=True` raises ParseError instead. An inconsistent snapshot anywhere else
raises ParseError naming the file and the line.
"""

from __future__ import annotations

import io
import os
from collections import deque
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Iterator, Sequence

import numpy as np
import pandas as pd

from orchestrator.core.errors import ParseError
from orchestrator.readers.dump_stream import open_dump

INT_COLUMNS = frozenset({"id", "type", "mol", "proc", "procp1", "ix", "iy", "iz"})
_SCALED = (("xs", "ys", "zs", "x", "y", "z"), ("xsu", "ysu", "zsu", "xu", "yu", "zu"))
CHUNK_BYTES = 8 << 20


@dataclass(frozen=True)
class Box:
    """Simulation box of one snapshot. `lo`/`hi` are the box edges (for a triclinic box the edges
    of the parallelepiped, not LAMMPS' bounding box); `tilt` = (xy, xz, yz) or None."""

    lo: tuple[float, float, float]
    hi: tuple[float, float, float]
    tilt: tuple[float, float, float] | None
    boundary: tuple[str, ...]

    @classmethod
    def from_bounds(cls, bounds: np.ndarray, flags: Sequence[str]) -> "Box":
        tilt = None
        if bounds.shape[1] >= 3:  # ITEM: BOX BOUNDS xy xz yz ...
            xy, xz, yz = bounds[:, 2]
            tilt = (float(xy), float(xz), float(yz))
            bounds = bounds[:, :2].copy()
            bounds[0] -= (min(0.0, xy, xz, xy + xz), max(0.0, xy, xz, xy + xz))
            bounds[1] -= (min(0.0, yz), max(0.0, yz))
        return cls(
            tuple(map(float, bounds[:, 0])), tuple(map(float, bounds[:, 1])), tilt, tuple(flags)
        )

    def unscale(self, s: np.ndarray) -> np.ndarray:
        """(n, 3) fractional coordinates -> (n, 3) Cartesian ones."""
        lo, length = np.asarray(self.lo), np.asarray(self.hi) - np.asarray(self.lo)
        r = lo + s * length
        if self.tilt is not None:
            xy, xz, yz = self.tilt
            r[:, 0] += s[:, 1] * xy + s[:, 2] * xz
            r[:, 1] += s[:, 2] * yz
        return r


@dataclass(frozen=True)
class Snapshot:
    """One dump snapshot. Unpacks as (timestep, natoms, box, atoms). `atoms` is a DataFrame (int64
    id/type/image columns, float64 others) or, with as_array=True, a float64 (natoms, ncols)
    array whose column names are `columns`. `time`/`units`: ITEM: TIME / UNITS when present."""

    timestep: int
    natoms: int
    box: Box
    atoms: pd.DataFrame | np.ndarray
    columns: tuple[str, ...]
    time: float | None = None
    units: str | None = None
    line: int = 0  # 1-based line of the snapshot's first ITEM

    def __iter__(self):
        return iter((self.timestep, self.natoms, self.box, self.atoms))


class _Raw:
    """One snapshot located in the read buffer: header parsed, atom lines at buf[start:end]."""

    __slots__ = ("head", "cols", "buf", "start", "end", "line")

    def __init__(self, head, cols, buf, start, end, line):
        self.head, self.cols, self.buf, self.start, self.end, self.line = (
            head,
            cols,
            buf,
            start,
            end,
            line,
        )

    @property
    def block(self) -> bytes:
        return self.buf[self.start : self.end]


def _next_item(buf: bytes, i: int) -> int:
    """Offset of the next line that starts with "ITEM:" at or after i, or -1. Searches for the
    byte "I" (memchr, ~15 GB/s): atom lines hold numbers only, so "I" is nearly always an ITEM."""
    while True:
        i = buf.find(b"I", i)
        if i < 0 or (buf.startswith(b"ITEM:", i) and buf[i - 1] == 10):
            return i
        i += 1


def _raw(path, chunk: int = CHUNK_BYTES, strict: bool = False) -> Iterator[_Raw]:
    """Locate the snapshots of a dump without parsing the atom lines.

    Only the last snapshot's lines are counted here (to drop a partial one); the others are
    checked by whoever parses them."""
    name = os.fspath(path)
    with open_dump(path) as fh:
        buf, pos, eof, line, scanned, units = b"", 0, False, 1, 0, None
        while True:
            a = buf.find(b"ITEM: ATOMS", pos)
            eol = buf.find(b"\n", a) if a >= 0 else -1
            if eol >= 0:
                nxt = _next_item(buf, max(eol, scanned))
                if nxt >= 0 or eof:
                    end = nxt if nxt >= 0 else len(buf)
                    head = _header(buf[pos:a], name, line)
                    units = head["units"] = head["units"] or units  # ITEM: UNITS comes once
                    if nxt < 0:
                        nlines = buf.count(b"\n", eol + 1, end)
                        if nlines != head["natoms"] or (nlines and not buf.endswith(b"\n")):
                            if not strict:
                                return  # partial last snapshot: drop it
                            raise ParseError(
                                f"{name}: line {line}: last snapshot (timestep "
                                f"{head['timestep']}) is incomplete: {nlines} of "
                                f"{head['natoms']} atom lines"
                            )
                    cols = buf[a + 11 : eol].decode().split()
                    yield _Raw(head, cols, buf, eol + 1, end, line)
                    line += buf.count(b"\n", pos, eol + 1) + head["natoms"]
                    pos, scanned = end, end
                    continue
                scanned = max(scanned, len(buf) - 5)
            if eof:
                if buf[pos:].strip() and strict:
                    raise ParseError(f"{name}: line {line}: incomplete snapshot at end of file")
                return
            more = fh.read(chunk)
            eof = not more
            scanned -= pos
            buf, pos = buf[pos:] + more, 0


def _header(text: bytes, name: str, line: int) -> dict:
    head: dict = {"time": None, "units": None}
    for item in text.split(b"ITEM: ")[1:]:
        key, _, body = item.partition(b"\n")
        key = key.decode().strip()
        try:
            if key == "TIMESTEP":
                head["timestep"] = int(body.split()[0])
            elif key == "NUMBER OF ATOMS":
                head["natoms"] = int(body.split()[0])
            elif key.startswith("BOX BOUNDS"):
                words = key.split()[2:]
                tri = words[:3] == ["xy", "xz", "yz"]
                if words[:1] == ["abc"]:
                    raise ParseError(f"{name}: line {line}: general triclinic box not supported")
                rows = [r.split() for r in body.strip().split(b"\n")[:3]]
                head["box"] = Box.from_bounds(
                    np.array(rows, dtype=float), words[3:] if tri else words
                )
            elif key == "TIME":
                head["time"] = float(body.split()[0])
            elif key == "UNITS":
                head["units"] = body.decode().strip()
        except (ValueError, IndexError) as exc:
            raise ParseError(f"{name}: line {line}: bad ITEM: {key} ({exc})") from exc
    for key, item in (
        ("timestep", "TIMESTEP"),
        ("natoms", "NUMBER OF ATOMS"),
        ("box", "BOX BOUNDS"),
    ):
        if key not in head:
            raise ParseError(f"{name}: line {line}: snapshot without ITEM: {item}")
    return head


def _parse_block(block: bytes, cols: list[str], natoms: int) -> pd.DataFrame:
    """Atom lines -> DataFrame, through pandas' C reader (about 150 MB/s on one core)."""
    if natoms == 0:
        return pd.DataFrame({c: pd.Series(dtype="float64") for c in cols})
    n = len(cols)
    first = block[: block.find(b"\n")]
    pad = 1 if first.endswith(b" ") else 0  # LIGGGHTS, older LAMMPS: lines end in " "
    if not first[:1].isspace():
        try:
            return pd.read_csv(
                io.BytesIO(block),
                sep=" ",
                header=None,
                names=cols + ["_"] * pad,
                usecols=range(n),
                dtype=np.float64,
                na_filter=False,
                engine="c",
            )
        except (ValueError, pd.errors.ParserError):
            pass  # nan/inf, strings, odd spacing: general path
    df = pd.read_csv(io.BytesIO(block), sep=r"\s+", header=None, names=cols, engine="c")
    if df.shape != (natoms, n):
        raise ValueError(f"atom block is {df.shape[0]} x {df.shape[1]}, expected {natoms} x {n}")
    return df


def _snapshot(raw: _Raw, name, as_array, unscale, keep) -> Snapshot:
    head, cols, line = raw.head, raw.cols, raw.line
    try:
        df = _parse_block(raw.block, cols, head["natoms"])
        if len(df) != head["natoms"]:
            raise ValueError(f"{len(df)} atom lines, the header says {head['natoms']}")
    except ValueError as exc:
        raise ParseError(f"{name}: line {line}: timestep {head['timestep']}: {exc}") from exc
    if unscale:
        for s in _SCALED:
            scaled, plain = list(s[:3]), s[3:]
            if set(scaled) <= set(cols) and not set(plain) & set(cols):
                xyz = head["box"].unscale(df[scaled].to_numpy(dtype=np.float64))
                for j, old in enumerate(scaled):
                    df[old] = xyz[:, j]
                df = df.rename(columns=dict(zip(scaled, plain)))
    if keep is not None:
        missing = [c for c in keep if c not in df.columns]
        if missing:
            raise ParseError(f"{name}: line {line}: no column(s) {missing}; has {list(df.columns)}")
        df = df[list(keep)]
    columns = tuple(df.columns)
    if as_array:
        atoms = df.to_numpy(dtype=np.float64)
    else:
        for c in columns:
            if c in INT_COLUMNS and df[c].dtype != np.int64:
                df[c] = df[c].astype(np.int64)
            elif c not in INT_COLUMNS and pd.api.types.is_integer_dtype(df[c]):
                df[c] = df[c].astype(np.float64)  # the general path infers ints
        atoms = df
    return Snapshot(
        head["timestep"],
        head["natoms"],
        head["box"],
        atoms,
        columns,
        head["time"],
        head["units"],
        line,
    )


def iter_dump(
    path,
    columns: Sequence[str] | None = None,
    *,
    as_array: bool = False,
    unscale: bool = True,
    strict: bool = False,
    workers: int = 1,
    chunk_bytes: int = CHUNK_BYTES,
) -> Iterator[Snapshot]:
    """Stream the snapshots of a text dump (plain or gzip), one at a time.

    columns: keep only these (after unscaling, so ask for "x" from a `dump atom` file).
    workers > 1 parses that many snapshots at once in threads (pandas' reader releases the GIL),
    holding at most 2 * workers snapshots in memory.
    """
    name = os.fspath(path)
    keep = list(columns) if columns is not None else None
    raws = _raw(path, chunk_bytes, strict)
    if workers <= 1:
        for raw in raws:
            yield _snapshot(raw, name, as_array, unscale, keep)
        return
    with ThreadPoolExecutor(workers) as pool:
        pending: deque = deque()
        for raw in raws:
            pending.append(pool.submit(_snapshot, raw, name, as_array, unscale, keep))
            if len(pending) >= 2 * workers:
                yield pending.popleft().result()
        while pending:
            yield pending.popleft().result()


def read_dump(path, columns: Sequence[str] | None = None, **kw) -> pd.DataFrame:
    """All snapshots in one long DataFrame with a leading `timestep` column (small files only)."""
    frames = [s.atoms.assign(timestep=s.timestep) for s in iter_dump(path, columns, **kw)]
    if not frames:
        return pd.DataFrame()
    df = pd.concat(frames, ignore_index=True)
    return df[["timestep"] + [c for c in df.columns if c != "timestep"]]


def atom_history(
    path,
    atom_id: int,
    columns: Sequence[str] | None = None,
    *,
    unscale: bool = True,
    strict: bool = False,
    chunk_bytes: int = CHUNK_BYTES,
) -> pd.DataFrame:
    """One atom through the dump: one row per snapshot that contains it, columns `timestep`
    (and `time` when the dump has ITEM: TIME) followed by `columns` (default: all).

    Fast path, when the id is the first column (`dump custom id ...`, `dump atom`): only the atom's
    line is parsed. It is found by bisection on the ids (a dump sorted by id, `dump_modify sort
    id`, takes ~15 probes per snapshot), else by one bytes.find() of "\n<id> " over the snapshot.
    The other atom lines are not read, so a corrupt line elsewhere goes unnoticed.
    """
    name = os.fspath(path)
    atom_id = int(atom_id)
    rows, times = [], []
    out_cols, seen_cols, idx = (list(columns) if columns is not None else None), None, []
    for raw in _raw(path, chunk_bytes, strict):
        cols, head = raw.cols, raw.head
        vcols = _unscaled_names(cols) if unscale else list(cols)
        if vcols != seen_cols:
            out_cols = out_cols if out_cols is not None else vcols
            missing = [c for c in out_cols if c not in vcols]
            if missing:
                raise ParseError(f"{name}: line {raw.line}: no column(s) {missing}; has {vcols}")
            seen_cols, idx = vcols, [vcols.index(c) for c in out_cols]
        values = _atom_values(raw, name, atom_id, unscale)
        if values is None:
            continue
        rows.append([head["timestep"]] + [values[k] for k in idx])
        times.append(head["time"])
    df = pd.DataFrame(rows, columns=["timestep"] + list(out_cols or []))
    if any(t is not None for t in times):
        df.insert(1, "time", times)
    return _typed_columns(df)


def _atom_values(raw, name: str, atom_id: int, unscale: bool) -> list | None:
    """The values of atom atom_id's line in one raw snapshot (None: not in it): the atom's line
    alone when the id is the first column, else the parsed snapshot."""
    cols, buf = raw.cols, raw.buf
    if cols[0] == "id" and len(cols) > 1 and not buf[raw.start : raw.start + 1].isspace():
        i = _find_line(buf, raw.start, raw.end, atom_id)
        if i < 0:
            return None
        j = buf.find(b"\n", i, raw.end)
        values = _line_values(buf[i : j if j >= 0 else raw.end], cols, raw.head["box"], unscale)
        if values is not None:
            return values
    snap = _snapshot(raw, name, False, unscale, None)  # no id first, odd spacing, text columns
    if "id" not in snap.atoms:
        raise ParseError(f"{name}: line {raw.line}: dump has no id column")
    hit = snap.atoms[snap.atoms["id"] == atom_id]
    return hit.iloc[0].tolist() if len(hit) else None


def _typed_columns(df: pd.DataFrame) -> pd.DataFrame:
    """Integer columns (ids, types, timestep) as int64, numeric ones as float64, in place."""
    for c in df.columns:
        if c in INT_COLUMNS or c == "timestep":
            df[c] = df[c].astype(np.int64)
        elif pd.api.types.is_numeric_dtype(df[c]) or not len(df):
            df[c] = df[c].astype(np.float64)
    return df


def _unscaled_names(cols: list[str]) -> list[str]:
    """Column names after unscaling: xs ys zs -> x y z (unless x y z are there too)."""
    out = list(cols)
    for s in _SCALED:
        if set(s[:3]) <= set(cols) and not set(s[3:]) & set(cols):
            out = [s[3 + s.index(c)] if c in s[:3] else c for c in out]
    return out


def _find_line(buf: bytes, start: int, end: int, atom_id: int) -> int:
    """Offset of the atom line of buf[start:end] whose first token is atom_id, or -1."""
    lo, hi = start, end
    for _ in range(64):  # bisection, valid if sorted by id
        if lo >= hi:
            break
        k = buf.rfind(b"\n", lo, (lo + hi) // 2)
        ls = lo if k < 0 else k + 1
        sp = buf.find(b" ", ls, hi)
        try:
            got = int(buf[ls:sp])
        except ValueError:
            break
        if got == atom_id:
            return ls
        if got < atom_id:
            nl = buf.find(b"\n", ls, hi)
            if nl < 0:
                break
            lo = nl + 1
        else:
            hi = ls
    tag = b"%d " % atom_id  # not sorted (or absent): scan
    if buf.startswith(tag, start):
        return start
    i = buf.find(b"\n" + tag, start, end)
    return i + 1 if i >= 0 else -1


def _line_values(text: bytes, cols: list[str], box: Box, unscale: bool) -> list | None:
    try:
        vals = [float(t) for t in text.split()]
    except ValueError:
        return None
    if unscale:
        for s in _SCALED:
            if set(s[:3]) <= set(cols) and not set(s[3:]) & set(cols):
                k = [cols.index(c) for c in s[:3]]
                xyz = box.unscale(np.array([[vals[i] for i in k]]))[0]
                for i, v in zip(k, xyz):
                    vals[i] = float(v)
    return vals
