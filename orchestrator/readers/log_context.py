"""The lines of a LAMMPS / LIGGGHTS log outside its thermo blocks: the banner (engine, version,
release), run commands, the processor grid and threads, the wall time, and a run's summary after
its loop (CPU use, Performance, the timing tables of old and new engines). A mixin of
readers/log.py's _Scanner, whose state it fills.
"""

from __future__ import annotations

import re

_BANNER = re.compile(r"^(LAMMPS|LIGGGHTS)\s+\((.*)\)\s*$")
_COMMAND = re.compile(r"^\s*(run|minimize|rerun)\s+\S")
_GRID = re.compile(r"^\s*(\d+) by (\d+) by (\d+) (?:MPI )?processor grid")
_THREADS = re.compile(r"^\s*using (\d+) OpenMP thread\(s\) per MPI task")
_WALL = re.compile(r"^Total wall time:\s*(\d+):(\d+):(\d+)")
_CPU = re.compile(r"^([\d.]+)% CPU use with (\d+) MPI tasks x (\d+|no) OpenMP threads")
_PERF = re.compile(r"^Performance:\s*(.*)$")
_OLD_TIMING = re.compile(r"^(\w+)\s+time \(%\)\s*=\s*(\S+)\s+\((\S+)\)")
_TABLE_HEAD = re.compile(r"^Section\s*\|")
_MONTHS = {m: i for i, m in enumerate("Jan Feb Mar Apr May Jun Jul Aug Sep Oct Nov Dec".split(), 1)}


def _float(text: str) -> float | None:
    """float(text), None if it is not a number."""
    try:
        return float(text)
    except ValueError:
        return None


def _release(version: str) -> str | None:
    """The release a banner's version names, whichever engine wrote it: a release date
    ("22 Jul 2025 - Update 4" -> "2025-07-22", LAMMPS's form), else the first version number
    ("Version LIGGGHTS-PUBLIC 3.8.0, ..." -> "3.8.0", LIGGGHTS's)."""
    m = re.match(r"(\d{1,2})\s+([A-Z][a-z]{2})[a-z]*\s+(\d{4})", version)
    if m and m.group(2) in _MONTHS:
        return f"{m.group(3)}-{_MONTHS[m.group(2)]:02d}-{int(m.group(1)):02d}"
    if m:
        return None
    m = re.search(r"(\d+\.\d+(?:\.\d+)?)", version)
    return m.group(1) if m else None


class ContextLines:
    """_Scanner's reading of the lines outside thermo blocks (its attributes engine, version,
    command, saw_command, grid, ctx_threads, wall, last and table_target)."""

    def _context(self, lineno, s, st) -> None:
        """Read one line outside a thermo block into the scanner's state or its last run."""
        if self._setup_context(s, st):
            return
        run = self.last
        if run is None:
            return
        if not self._run_summary(run, st):
            self._timing_table(run, st)

    def _setup_context(self, s: str, st: str) -> bool:
        """The banner, a run command, the processor grid, OpenMP threads or the wall time: True if
        the line was one of them."""
        m = _BANNER.match(st)
        if m and self.engine is None:
            self.engine, self.version = m.groups()
            return True
        if _COMMAND.match(s):
            self.command = " ".join(st.split())
            self.saw_command = True
            return True
        m = _GRID.match(s)
        if m:
            self.grid = int(m.group(1)) * int(m.group(2)) * int(m.group(3))
            return True
        m = _THREADS.match(s)
        if m:
            self.ctx_threads = int(m.group(1))
            return True
        m = _WALL.match(st)
        if m:
            h, mi, se = map(int, m.groups())
            self.wall = 3600.0 * h + 60.0 * mi + se
            return True
        return False

    @staticmethod
    def _run_summary(run, st: str) -> bool:
        """CPU use, the Performance line or an old engine's `X time (%)` line of the last run:
        True if the line was one of them."""
        m = _CPU.match(st)
        if m:
            run.info.update(
                cpu_use_pct=float(m.group(1)),
                procs=int(m.group(2)),
                threads=1 if m.group(3) == "no" else int(m.group(3)),
            )
            return True
        m = _PERF.match(st)
        if m:
            for part in m.group(1).split(","):
                v = part.split()
                if len(v) == 2 and _float(v[0]) is not None:
                    run.info["performance"][v[1]] = float(v[0])
            return True
        m = _OLD_TIMING.match(st)
        if m:
            run.info["timing"][m.group(1)] = {
                "time": _float(m.group(2)),
                "percent": _float(m.group(3)),
            }
            return True
        return False

    def _timing_table(self, run, st: str) -> None:
        """A line of the MPI task or thread timing breakdown (min, avg, max, %varavg, %total per
        section); a blank line ends the table."""
        if st.startswith("MPI task timing breakdown"):
            self.table_target = "timing"
        elif st.startswith("Thread timing"):
            self.table_target = "timing_threads"
        elif _TABLE_HEAD.match(st):
            self.table_target = self.table_target or "timing"
        elif self.table_target and "|" in st:
            cells = [c.strip() for c in st.split("|")]
            if len(cells) == 6:
                keys = ("min", "avg", "max", "%varavg", "%total")
                run.info[self.table_target][cells[0]] = {
                    k: _float(c) for k, c in zip(keys, cells[1:])
                }
        elif not st:
            self.table_target = None
