"""The parse stage: engine logs and dumps -> pandas. Pure I/O, no physics.

Public API (this module is the facade; the work is in parse_log.py and parse_dump.py):

    parse_log(path_or_text) -> LogFile          runs, thermo tables, timing, warnings, errors
    ThermoFollower().feed(text) -> [row, ...]   follow a log being written (progress bars)
    iter_dump(path, columns=None) -> Snapshot*  stream a text dump (plain or .gz) snapshot by
    snapshot atom_history(path, atom_id, columns=None)   one atom's rows across the dump, fast
    read_dump(path, columns=None)               a small dump as one long DataFrame
    parse_log_command(path, run, fmt) -> str    the text `sinkdem parse-log` prints
"""

from __future__ import annotations

import gzip
import json
import os

import pandas as pd

from orchestrator.core.errors import ParseError, SpecError
from orchestrator.readers.dump import Box, Snapshot, atom_history, iter_dump, read_dump
from orchestrator.readers.log import LogFile, RunSection, ThermoFollower, parse_log_lines

__all__ = [
    "parse_log",
    "LogFile",
    "RunSection",
    "ThermoFollower",
    "iter_dump",
    "atom_history",
    "read_dump",
    "Snapshot",
    "Box",
    "parse_log_command",
]


def parse_log(source: str | os.PathLike | bytes) -> LogFile:
    """Parse a LAMMPS or LIGGGHTS log: a path (plain or .gz), or the log's text itself (a str
    containing a newline, or bytes). Raises ParseError if the file cannot be read."""
    if isinstance(source, bytes):
        source = source.decode("utf-8", errors="replace")
    if isinstance(source, str) and "\n" in source:
        return parse_log_lines(source.splitlines(keepends=True))
    path = os.fspath(source)
    try:
        opener = gzip.open if path.endswith(".gz") else open
        with opener(path, "rt", encoding="utf-8", errors="replace") as fh:
            return parse_log_lines(fh, path)
    except OSError as exc:
        raise ParseError(f"{path}: cannot read log: {exc.strerror or exc}") from exc


def parse_log_command(path, run: int | None, fmt: str) -> str:
    """Text for `sinkdem parse-log LOG [--run N] [--format csv|json]`; runs are numbered from 1.

    csv: the thermo table of run N; without --run, every run's rows with a leading `run` column.
    json: log metadata (engine, version, status, warnings, errors) and, per run, its metadata
    (loop time, steps, atoms, procs, threads, timing, particle-steps/s) and table.
    Raises SpecError (exit 2) for a bad format, a missing file or an out-of-range run.
    """
    fmt = (fmt or "csv").lower()
    if fmt not in ("csv", "json"):
        raise SpecError(
            f"--format {fmt!r} is not supported; valid: csv, json",
            path="format",
            value=fmt,
            valid="csv|json",
        )
    if not os.path.isfile(os.fspath(path)):
        raise SpecError(
            f"LOG {os.fspath(path)!r}: no such file",
            path="LOG",
            value=str(path),
            valid="an existing log file",
        )
    log = parse_log(path)
    _check_run_index(path, run, len(log.runs))
    if fmt == "json":
        d = log.to_dict(tables=True)
        if run is not None:
            d["runs"] = [d["runs"][run - 1]]
        return json.dumps(d, allow_nan=False) + "\n"
    return _runs_csv(path, log, run)


def _check_run_index(path, run: int | None, n: int) -> None:
    """SpecError unless `run` is None or one of the log's n run sections (numbered from 1)."""
    if run is not None and not 1 <= run <= n:
        valid = f"1..{n}" if n else "none: the log has no run sections"
        raise SpecError(
            f"--run {run} is out of range: {os.fspath(path)} has {n} run section(s); "
            f"valid: {valid}",
            path="run",
            value=run,
            valid=valid,
        )


def _runs_csv(path, log: LogFile, run: int | None) -> str:
    """The CSV of run `run`'s thermo table, or of every run's rows with a leading `run` column."""
    runs = log.runs if run is None else [log.runs[run - 1]]
    if not runs:
        why = (
            f": {log.errors[0][1]}"
            if log.errors
            else f": line {log.unparsed[0][0]}: {log.unparsed[0][1]}"
            if log.unparsed
            else ""
        )
        raise ParseError(
            f"{os.fspath(path)}: no thermo output to write as CSV (status {log.status}{why})"
        )
    if run is not None:
        return runs[0].table.to_csv(index=False, lineterminator="\n")
    columns = ["run"] + list(dict.fromkeys(c for r in runs for c in r.table.columns))
    frames = [r.table.assign(run=r.index + 1) for r in runs if len(r.table)]
    table = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(columns=columns)
    table = table.reindex(columns=columns)
    return table.to_csv(index=False, lineterminator="\n")
