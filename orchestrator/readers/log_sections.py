"""What the log reader gives: one RunSection per run/minimize command (its thermo table, loop time,
performance and timing breakdown) and the LogFile of a whole log (engine, version, warnings,
errors)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from orchestrator.core.io import clean_json as _jsonable

if TYPE_CHECKING:
    import pandas as pd


@dataclass
class RunSection:
    """One `run`/`minimize` section of a log: its thermo table and what the engine said after it.

    `procs` is the number of MPI ranks and `threads` the OpenMP threads per rank (None when the log
    does not say; LIGGGHTS and LAMMPS before ~2012 never do). `timing` maps section name to
    {"min", "avg", "max", "%varavg", "%total"} (LAMMPS since ~2014) or {"time", "percent"} (older
    LAMMPS, LIGGGHTS), times in seconds. `first_line`/`last_line` are 1-based line numbers.
    """

    index: int
    style: str  # "columns" | "multi" | "yaml"
    columns: list[str]
    table: pd.DataFrame
    first_line: int
    last_line: int
    status: str  # "complete" | "truncated" | "failed"
    command: str | None = None  # the echoed run/minimize command, when the log echoes input
    loop_time_s: float | None = None
    steps: int | None = None
    atoms: int | None = None
    procs: int | None = None
    threads: int | None = None
    cpu_use_pct: float | None = None
    performance: dict[str, float] = field(default_factory=dict)
    timing: dict[str, dict[str, float | None]] = field(default_factory=dict)
    timing_threads: dict[str, dict[str, float | None]] = field(default_factory=dict)
    warnings: list[tuple[int, str]] = field(default_factory=list)
    errors: list[tuple[int, str]] = field(default_factory=list)
    notes: list[tuple[int, str]] = field(default_factory=list)  # other lines among the rows

    @property
    def complete(self) -> bool:
        return self.status == "complete"

    @property
    def particle_steps_per_s(self) -> float | None:
        """atoms * steps / loop_time [1/s]; None unless the run finished with a positive loop time.
        `atoms` is the count at the end of the run (it can change during insertion or loss)."""
        if self.loop_time_s and self.atoms is not None and self.steps is not None:
            return self.atoms * self.steps / self.loop_time_s
        return None

    def to_dict(self, table: bool = True) -> dict:
        d = {"run": self.index + 1}
        d.update(
            (k, getattr(self, k))
            for k in (
                "style",
                "columns",
                "first_line",
                "last_line",
                "status",
                "command",
                "loop_time_s",
                "steps",
                "atoms",
                "procs",
                "threads",
                "cpu_use_pct",
                "performance",
                "timing",
                "timing_threads",
                "warnings",
                "errors",
                "notes",
            )
        )
        d["rows"] = len(self.table)
        d["particle_steps_per_s"] = self.particle_steps_per_s
        if table:
            d["table"] = {
                "columns": list(self.table.columns),
                "data": [[_jsonable(v) for v in row] for row in self.table.itertuples(index=False)],
            }
        return _jsonable(d)


@dataclass
class LogFile:
    """A parsed log. `status`: "failed" if the engine printed an ERROR, else "truncated" if a run
    section has no loop time (killed, or still running), else "complete"."""

    path: str | None
    engine: str | None  # "LAMMPS" | "LIGGGHTS" | None (no banner line)
    version: str | None  # the banner's text in parentheses
    release: str | None  # "2025-07-22" for LAMMPS, "3.8.0" for LIGGGHTS
    runs: list[RunSection]
    warnings: list[tuple[int, str]]
    errors: list[tuple[int, str]]
    wall_time_s: float | None  # "Total wall time" (not printed by LIGGGHTS or old LAMMPS)
    lines: int
    cut_line: int | None  # line number of a final line without newline (dropped)
    # sections the reader could not make sense of: (1-based line number, why), e.g. a "Loop time"
    # line with no thermo table before it, or lines of numbers none of which fits the header
    unparsed: list[tuple[int, str]] = field(default_factory=list)
    setup_line: int | None = (
        None  # a run's memory line with no thermo header after it (log cut there)
    )

    @property
    def status(self) -> str:
        """ "failed" (an ERROR), else "unparsed" (see `unparsed`), else "truncated" (a run without
        its Loop time, or a log cut between a run's setup and its header), else "complete"."""
        if self.errors:
            return "failed"
        if self.unparsed:
            return "unparsed"
        if self.setup_line is not None or any(r.status != "complete" for r in self.runs):
            return "truncated"
        return "complete"

    def to_dict(self, tables: bool = True) -> dict:
        d = {
            k: getattr(self, k)
            for k in (
                "path",
                "engine",
                "version",
                "release",
                "warnings",
                "errors",
                "wall_time_s",
                "lines",
                "cut_line",
                "unparsed",
                "setup_line",
            )
        }
        d["status"] = self.status
        d["runs"] = [r.to_dict(table=tables) for r in self.runs]
        return _jsonable(d)
