"""LAMMPS (2007 to 2025) and LIGGGHTS 3.x log files -> one pandas table per run section.

Pure I/O, no physics. One line-driven state machine (`_Scanner`) serves both the whole-file reader
(`parse_log`) and the incremental reader (`ThermoFollower`) that follows a log as it is written.

A run section starts at a thermo header (the first line after the "Memory usage per processor" /
"Per MPI rank memory allocation" line, whatever its column names: LIGGGHTS names a compute's column
by its id, `1`; between runs only a bare `Step ...` header right after an echoed run command, never
a command line) and ends at its "Loop time of" line. What cannot be read is listed in
`LogFile.unparsed` with its line number and why, never dropped silently. Recognised thermo
layouts: column rows (`thermo_style custom`, `one`, old `granular`), `multi` (a
"---- Step N ----- CPU = t (sec) ----" line followed by "Name = value" triples) and YAML
(`thermo_style yaml` / `thermo_modify line yaml`). Lines between thermo rows that are not rows
(WARNING, LIGGGHTS "INFO: Particle insertion ..." and " - a total of ..." lines, anything else)
are skipped; WARNING and ERROR lines are collected with their 1-based line numbers.

A log cut mid-line (a killed job, a log still being written) loses its last, partial line: that row
is dropped, and the open run section is "truncated" (no loop time). A run section open when an
ERROR line is printed is "failed".
"""

from __future__ import annotations

import re
from typing import Callable

from orchestrator.readers.log_context import ContextLines, _float, _release
from orchestrator.readers.log_sections import LogFile, RunSection
from orchestrator.readers.log_table import thermo_table


_MEMORY = re.compile(r"^\s*(Memory usage per processor|Per MPI rank memory allocation)")
_LOOP = re.compile(
    r"^Loop time of\s+(\S+)\s+on\s+(\d+)\s+procs(?:\s+\((\d+)\s+MPI\s+x\s+(\d+)\s+OpenMP\))?"
    r"\s+for\s+(\d+)\s+steps\s+with\s+(\S+)\s+atoms"
)
_MULTI_HEAD = re.compile(r"^-+\s*Step\s+(\d+)\s+-+\s*CPU\s*=\s*(\S+)\s*\(sec\)\s*-*\s*$")
_KV = re.compile(r"(\S+)\s+=\s+(\S+)")
_WARN = re.compile(r"^WARNING( on proc \d+)?:")
_ERROR = re.compile(r"^ERROR( on proc \d+)?:")
_CONTINUATION = ("For more information see", "Last input line:", "Last command:")
# the source reference a message can end with on a line of its own: " (src/src/fix_halt.cpp:313)"
# (LAMMPS 2025, a message ending in a newline), " <garbage> (./src/input.cpp:259)" (LIGGGHTS 3.8)
_SOURCE_REF = re.compile(r"^\S{0,16}\s*\(\S+\.(?:cpp|h):\d+\)$")
_KEYWORD = re.compile(r"^[A-Za-z_][\w\[\]/.+-]*$")
_NUM = r"[-+]?(?:(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|(?i:nan|inf|infinity))"
_NUMBERS = re.compile(rf"^\s*{_NUM}(?:\s+{_NUM})*\s*$")
_ROW_RES: dict[int, re.Pattern] = {}


def _row_re(ncols: int) -> re.Pattern:
    if ncols not in _ROW_RES:
        _ROW_RES[ncols] = re.compile(rf"^\s*{_NUM}(?:\s+{_NUM}){{{ncols - 1}}}\s*$")
    return _ROW_RES[ncols]


class _Run:
    """A run section being read."""

    def __init__(self, index: int, lineno: int, command: str | None):
        self.index, self.first_line, self.last_line, self.command = index, lineno, lineno, command
        self.style, self.columns, self.rows, self.records = "columns", [], [], []
        self.record: dict | None = None
        self.record_cut = False
        self.misfit: tuple[int, int] | None = None  # first line of numbers that is not a row, count
        self.status = "open"
        self.info: dict = {
            "performance": {},
            "timing": {},
            "timing_threads": {},
            "warnings": [],
            "errors": [],
            "notes": [],
        }


class _Scanner(ContextLines):
    """Line-driven state machine. `feed(lineno, line, eol)` one line at a time (without its newline;
    eol False for a final line cut off mid-way), then `finish()`."""

    def __init__(self, on_row: Callable[[_Run, dict], None] | None = None):
        self.on_row = on_row
        self.engine = self.version = None
        self.runs: list[_Run] = []
        self.cur: _Run | None = None  # run whose thermo rows are being read
        self.last: _Run | None = None  # most recent run, receiving its post-run summary
        self.state = "out"  # out | header | skip | columns | multi | yaml
        self.table_target: str | None = None
        self.warnings, self.errors = [], []
        self.msg: tuple[list, int] | None = None
        self.grid = self.ctx_threads = None
        self.command: str | None = None
        self.wall = None
        self.lines = 0
        self.cut_line = None
        self.unparsed: list[tuple[int, str]] = []
        self.setup_line: int | None = None  # memory line of a run whose header is still to come
        self.saw_command = False

    # ---- line dispatch -------------------------------------------------------------------------
    def feed(self, lineno: int, line: str, eol: bool = True) -> None:
        self.lines = lineno
        if not eol:
            self.cut_line = lineno
            if self.cur is not None and self.cur.record is not None:
                self.cur.record_cut = True
            return
        s = line.rstrip("\r\n")
        st = s.strip()
        if self.msg is not None and (st.startswith(_CONTINUATION) or _SOURCE_REF.match(st)):
            target, i = self.msg
            for lst in target:
                lst[i] = (lst[i][0], lst[i][1] + " " + st)
            return
        self.msg = None
        if _WARN.match(s) or _ERROR.match(s):
            self._message(lineno, st, is_error=s.startswith("ERROR"))
            return
        if self.state == "columns" and self._row(lineno, s):
            return
        if self.state == "multi" and self._multi(lineno, s, st):
            return
        if self.state == "yaml" and self._yaml(lineno, s, st):
            return
        m = _LOOP.match(st)
        if m:
            self._loop(lineno, m)
            return
        if self.state == "header" and self._header(lineno, s, st):
            return
        if _MEMORY.match(s):
            self._close("truncated")
            self.state = "header"
            self.setup_line = lineno
            return
        if self.state == "out" and self._header(lineno, s, st, strict=True):
            return
        if self.cur is not None:
            self.cur.info["notes"].append((lineno, st))
            return
        self._context(lineno, s, st)

    def _message(self, lineno, st, is_error):
        lists = [self.errors if is_error else self.warnings]
        if self.cur is not None:
            lists.append(self.cur.info["errors" if is_error else "warnings"])
        for lst in lists:
            lst.append((lineno, st))
        self.msg = (lists, -1)
        if is_error and self.cur is not None:
            self.cur.status = "failed"

    # ---- thermo blocks ---------------------------------------------------------------------------
    def _start(self, lineno: int, style: str, columns: list[str]) -> _Run:
        self._close("truncated")
        run = _Run(len(self.runs), lineno, self.command)
        self.command = None
        self.setup_line = None
        run.style, run.columns = style, columns
        run.ctx = (self.grid, self.ctx_threads)
        self.runs.append(run)
        self.cur = self.last = run
        self.state = style
        self.table_target = None
        return run

    def _header(self, lineno, s, st, strict=False) -> bool:
        """Start a run section at a thermo header. Not strict (state "header", right after the
        memory line, where both engines print the header): the first line that is not blank and
        not a message is the header, whatever its names (LIGGGHTS names a compute's column by its
        id, e.g. `1`; `thermo_modify colname` allows any name). Strict (between runs, for the bare
        header `run N pre no` prints): only after an echoed run command, and only a `Step ...` line
        of keyword-like names, so that no command line or printed text is taken for a header."""
        if not st:
            return not strict
        if strict and self.command is None and self.saw_command:
            return False
        m = _MULTI_HEAD.match(st)
        if m:
            run = self._start(lineno, "multi", [])
            self._new_record(run, m)
            return True
        if st.startswith("keywords:"):
            self._start(
                lineno,
                "yaml",
                [
                    t.strip().strip("'\"")
                    for t in st[len("keywords:") :].strip(" []").split(",")
                    if t.strip()
                ],
            )
            return True
        if st == "---" and not strict:
            return True
        toks = st.split()
        if strict:
            if toks[0] != "Step" or not all(_KEYWORD.match(t) for t in toks):
                return False
        elif toks[0].endswith(":") or toks[0] == "-":  # "INFO: ...", " - a total of ...": messages
            return False
        elif _NUMBERS.match(st):
            self.unparsed.append(
                (
                    lineno,
                    f"a line of {len(toks)} numbers where the thermo header "
                    "was expected (after the memory line)",
                )
            )
            self.state = "skip"
            return True
        self._start(lineno, "columns", toks)
        return True

    def _row(self, lineno, s) -> bool:
        run = self.cur
        if not _row_re(len(run.columns)).match(s):
            if run.misfit is None and _NUMBERS.match(s):
                run.misfit = (lineno, len(s.split()))
            return False
        run.rows.append(s)
        run.last_line = lineno
        if self.on_row:
            self.on_row(run, dict(zip(run.columns, map(float, s.split()))))
        return True

    def _new_record(self, run, m):
        self._flush_record(run)
        run.record = {"Step": int(m.group(1)), "CPU": float(m.group(2))}

    def _flush_record(self, run, closing=False):
        rec, run.record = run.record, None
        if rec is None:
            return
        if closing and (
            run.record_cut or (run.records and len(rec) < len(run.records[0])) or len(rec) <= 2
        ):
            return  # the last record of a cut log is incomplete
        run.records.append(rec)
        if not run.columns:
            run.columns = list(rec)
        if self.on_row:
            self.on_row(run, rec)

    def _multi(self, lineno, s, st) -> bool:
        run = self.cur
        m = _MULTI_HEAD.match(st)
        if m:
            self._new_record(run, m)
            run.last_line = lineno
            return True
        pairs = _KV.findall(st)
        if pairs and run.record is not None and _KV.sub("", st).strip() == "":
            for k, v in pairs:
                run.record[k] = _float(v)
            run.last_line = lineno
            return True
        return False

    def _yaml(self, lineno, s, st) -> bool:
        run = self.cur
        if st.startswith("- [") and st.endswith("]"):
            vals = [t.strip() for t in st[3:-1].split(",") if t.strip()]
            if len(vals) == len(run.columns):
                row = " ".join(vals)
                if _row_re(len(vals)).match(row):
                    run.rows.append(row)
                    run.last_line = lineno
                    if self.on_row:
                        self.on_row(run, dict(zip(run.columns, map(float, vals))))
                    return True
        return st in ("data:", "...", "---")

    def _loop(self, lineno, m):
        if self.state == "skip":  # already reported where its table should be
            self.state, self.setup_line = "out", None
            return
        run = self.cur if self.cur is not None else self.last
        if run is None or run.status not in ("open", "failed"):
            self.unparsed.append(
                (
                    lineno,
                    "a Loop time line with no thermo table before it"
                    + (f" (the run set up at line {self.setup_line})" if self.setup_line else ""),
                )
            )
            self.setup_line = None
            self.state = "out"
            return
        loop, nprocs, mpi, omp, steps, atoms = m.groups()
        run.info.update(
            loop_time_s=float(loop),
            steps=int(steps),
            atoms=int(float(atoms)),
            loop_procs=int(nprocs),
        )
        if mpi:
            run.info.update(procs=int(mpi), threads=int(omp))
        run.last_line = lineno
        self._close("complete")

    def _close(self, status: str) -> None:
        run, self.cur = self.cur, None
        self.state = "out"
        if run is None:
            return
        if run.style == "multi":
            self._flush_record(run, closing=status != "complete")
        if run.status == "open":
            run.status = status
        if run.misfit is not None and not run.rows:
            ln, n = run.misfit
            self.unparsed.append(
                (
                    ln,
                    f"lines of {n} numbers under the thermo header of line "
                    f"{run.first_line}, which has {len(run.columns)} columns: "
                    "no row of that table could be read",
                )
            )

    # ---- result --------------------------------------------------------------------------------
    def finish(self, path: str | None = None) -> LogFile:
        if self.cur is not None:
            self._close("failed" if self.cur.status == "failed" else "truncated")
        setup_line = self.setup_line if self.state == "header" else None
        runs = [self._section(r) for r in self.runs]
        release = _release(self.version) if self.version else None
        return LogFile(
            path,
            self.engine,
            self.version,
            release,
            runs,
            self.warnings,
            self.errors,
            self.wall,
            self.lines,
            self.cut_line,
            sorted(self.unparsed),
            setup_line,
        )

    def _section(self, r: _Run) -> RunSection:
        info = dict(r.info)
        loop_procs = info.pop("loop_procs", None)
        grid, ctx_threads = r.ctx
        threads = info.get("threads") or ctx_threads
        procs = info.get("procs") or grid
        if procs is None and loop_procs is not None:
            procs = loop_procs // threads if threads and loop_procs % threads == 0 else loop_procs
        info.update(procs=procs, threads=threads)
        return RunSection(
            index=r.index,
            style=r.style,
            columns=list(r.columns),
            table=thermo_table(r),
            first_line=r.first_line,
            last_line=r.last_line,
            status=r.status,
            command=r.command,
            **info,
        )


def parse_log_lines(lines, path: str | None = None) -> LogFile:
    """Parse an iterable of lines (each with its newline, as a file yields them)."""
    sc = _Scanner()
    n = 0
    for n, line in enumerate(lines, 1):
        sc.feed(n, line, line.endswith("\n"))
    return sc.finish(path)


class ThermoFollower:
    """Follow a log as the engine writes it: `feed(text)` returns the thermo rows (dict column ->
    float) completed by that text. A partial last line is kept until its newline arrives; a
    `multi` record is returned when the next one (or the run's end) begins."""

    def __init__(self):
        self._rows: list[dict] = []
        self._sc = _Scanner(on_row=lambda run, row: self._rows.append(row))
        self._buf = ""
        self._n = 0

    def feed(self, text: str) -> list[dict[str, float]]:
        lines = (self._buf + text).split("\n")
        self._buf = lines.pop()
        for line in lines:
            self._n += 1
            self._sc.feed(self._n, line, True)
        rows, self._rows = self._rows, []
        return rows

    @property
    def run_index(self) -> int | None:
        """0-based index of the run section being (or last) read; None before the first."""
        return self._sc.last.index if self._sc.last is not None else None

    @property
    def command(self) -> str | None:
        """The echoed run command of that section (e.g. "run 400000"), for a progress bar."""
        return self._sc.last.command if self._sc.last is not None else None

    @property
    def in_run(self) -> bool:
        return self._sc.cur is not None

    @property
    def errors(self) -> list[tuple[int, str]]:
        return list(self._sc.errors)

    @property
    def unparsed(self) -> list[tuple[int, str]]:
        """Sections met so far that the reader could not make sense of: (line number, why)."""
        return sorted(self._sc.unparsed)
