"""The log reader against a corpus of real logs it was not written for (issue 18).

The corpus is every `log.*` under tests/logs_corpus/ (LIGGGHTS 3.8.0 tutorials run from Debian's
liggghts-doc; LAMMPS 22 Jul 2025 decks at 1, 2 and 4 ranks) and under tests/reference/ (the shared
reference logs: LAMMPS 2007 4 procs, LAMMPS 2025 1 and 2 ranks, a killed run, LIGGGHTS 3.8.0; the
parser fixtures; the regression logs). tests/logs_corpus/MANIFEST.json says where each came from.

Expected values come from `scan()` below, a deliberately small reader written from the text's
layout alone (split, float, startswith; none of the reader's code or regexes), checked itself
against counts read off the files by hand (`HAND`). Cut variants (every run boundary, mid-row,
mid-Loop line) are generated here from the stored logs, not stored.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from orchestrator.core.errors import ParseError
from orchestrator.readers.parse import ThermoFollower, parse_log, parse_log_command

TESTS = Path(__file__).parent
CORPUS = TESTS / "logs_corpus"
MANIFEST = json.loads((CORPUS / "MANIFEST.json").read_text())
LOGS = sorted(p for d in (CORPUS, TESTS / "reference") for p in d.rglob("log.*") if p.is_file())
ID = {p: str(p.relative_to(TESTS)) for p in LOGS}
MEMORY = ("Memory usage per processor", "Per MPI rank memory allocation")


# ---- the independent scanner
# ----------------------------------------------------------------------


def _floats(tokens):
    try:
        return [float(t) for t in tokens]
    except ValueError:
        return None


class Run:
    def __init__(self, header_line, header):
        self.header_line, self.header = header_line, header
        self.body: list[tuple[int, str]] = []
        self.loop = None  # (time, procs, steps) from its "Loop time of" line
        self.failed = False
        self.ranks = None

    def table(self, cut_inside: bool):
        """(style, columns, rows as lists of floats) read off the header and body lines."""
        h = self.header
        if h.startswith("keywords:"):
            cols = [c.strip().strip("'") for c in h[len("keywords:") :].strip(" []").split(",")]
            cols = [c for c in cols if c]
            rows = [
                _floats(b.strip()[3:-1].replace(",", " ").split())
                for _, b in self.body
                if b.strip().startswith("- [") and b.strip().endswith("]")
            ]
            return "yaml", cols, [r for r in rows if r is not None and len(r) == len(cols)]
        if h.startswith("-----"):  # multi: "---- Step N ----- CPU = t (sec) ----"
            records = []
            for text in [h] + [b for _, b in self.body]:
                t = text.split()
                if text.startswith("-----"):
                    records.append({"Step": float(t[2]), "CPU": float(t[6])})
                elif " = " in text:  # "Name = value" triples
                    for i in range(0, len(t) - 2, 3):
                        records[-1][t[i]] = float(t[i + 2])
            if (
                records
                and self.loop is None
                and (cut_inside or len(records[-1]) < len(records[0]) or len(records[-1]) <= 2)
            ):
                records.pop()
            cols = list(records[0]) if records else []
            return "multi", cols, [list(r.values()) for r in records]
        cols = h.split()
        rows = [v for v in (_floats(b.split()) for _, b in self.body) if v and len(v) == len(cols)]
        return "columns", cols, rows


def scan(text: str):
    """Runs, warning and error line numbers of a log's text, and whether it ends inside a run's
    setup (a memory line and no header yet). A final line without a newline is not read."""
    lines = text.split("\n")
    partial = lines.pop()  # "" when the text ends with a newline
    runs: list[Run] = []
    warnings = [i for i, s in enumerate(lines, 1) if s.startswith("WARNING")]
    errors = [i for i, s in enumerate(lines, 1) if s.startswith("ERROR")]
    cur, setup, prev, omp = None, False, "", 1
    for i, s in enumerate(lines, 1):
        t = s.split()
        if s.strip().startswith("using ") and "OpenMP thread(s) per MPI task" in s:
            omp = int(t[1])
        if setup:
            if t and (t[0] == "keywords:" or not t[0].endswith(":")) and s != "---":
                cur, setup = Run(i, s.strip()), False
                runs.append(cur)
            continue
        if s.lstrip().startswith(MEMORY):
            cur, setup = None, True
            continue
        if cur is None:
            if t[:1] == ["Step"] and prev.split()[:1] in (["run"], ["minimize"]):
                cur = Run(i, s.strip())  # `run N pre no`: no memory line
                runs.append(cur)
            elif s.startswith("Loop time of") and runs and runs[-1].loop is None:
                runs[-1].loop = "no table"
            if runs and runs[-1].loop and runs[-1].ranks is None and " MPI tasks " in s:
                runs[-1].ranks = int(s.split(" MPI tasks ")[0].split()[-1])
        elif s.startswith("Loop time of"):
            cur.loop = (float(t[3]), int(t[5]) // omp, int(t[t.index("for") + 1]))
            cur = None
        else:
            if s.startswith("ERROR"):
                cur.failed = True
            cur.body.append((i, s))
        if t:
            prev = s.strip()
    return runs, warnings, errors, setup and bool(lines), bool(partial)


# ---- counts read off the files by hand (grep and eyes), to check the scanner itself
# ---------------

HAND = {  # log -> [(number of columns, rows), ...] per run
    "logs_corpus/liggghts-3.8.0/log.packing.packing": [(5, 2), (5, 52), (5, 22)],
    "logs_corpus/liggghts-3.8.0/log.chute_wear.chute_wear": [(5, 2), (5, 101)],
    "logs_corpus/lammps-2025/log.lj-columns.np4": [(8, 4), (8, 4), (3, 3), (4, 3), (3, 6), (3, 1)],
    "logs_corpus/lammps-2025/log.gran-pour-lost.np4": [(7, 7), (5, 5)],
    "reference/lammps-examples/log.pour.22Jun07.liberty.4": [(5, 26), (5, 26)],
}


@pytest.mark.parametrize("name", sorted(HAND))
def test_scanner_agrees_with_hand_counts(name):
    runs, *_ = scan((TESTS / name).read_text(errors="replace"))
    assert [(len(r.table(False)[1]), len(r.table(False)[2])) for r in runs] == HAND[name]


# ---- the corpus ---------------------------------------------------------------------------------


def test_corpus_size_and_sources():
    """Every corpus log has its source, engine release, rank count and how it was produced."""
    files = MANIFEST["files"]
    mine = {str(p.relative_to(CORPUS)) for p in LOGS if CORPUS in p.parents}
    assert mine == set(files), "MANIFEST.json and tests/logs_corpus/ disagree"
    refs = {str(p.relative_to(TESTS / "reference")) for p in LOGS if CORPUS not in p.parents}
    assert refs == set(MANIFEST["reference"]), (
        "MANIFEST.json does not name every tests/reference log"
    )
    for name, entry in files.items():
        assert {"source", "release", "ranks", "produced"} <= set(entry), name
    for name, entry in MANIFEST["reference"].items():  # "source" says how they were produced
        assert {"source", "release", "ranks"} <= set(entry), name
    lig = [n for n in files if n.startswith("liggghts-3.8.0/")]
    lmp = [n for n in files if n.startswith("lammps-2025/")]
    assert len(lig) >= 18 and len(lmp) >= 8 and len(LOGS) >= 50
    assert {files[n]["ranks"] for n in lmp} == {1, 2, 4}
    assert all(
        files[n]["source"].startswith("liggghts-doc:examples/LIGGGHTS/Tutorials_public/")
        for n in lig
    )
    print(
        f"\ncorpus: {len(LOGS)} logs ({len(lig)} of LIGGGHTS tutorials, {len(lmp)} LAMMPS 2025 "
        f"decks here, {len(LOGS) - len(lig) - len(lmp)} in tests/reference)"
    )


def check(log, text, where):
    """The reader's view of `text` equals the scanner's."""
    runs, warnings, errors, in_setup, cut = scan(text)
    assert [w[0] for w in log.warnings] == warnings, where
    assert [e[0] for e in log.errors] == errors, where
    assert log.unparsed == [], where
    assert len(log.runs) == len(runs), (
        where,
        [r.first_line for r in log.runs],
        [r.header_line for r in runs],
    )
    for k, (got, exp) in enumerate(zip(log.runs, runs), 1):
        at = f"{where}: run {k} (header at line {exp.header_line})"
        style, cols, rows = exp.table(cut_inside=cut and got is log.runs[-1])
        assert got.first_line == exp.header_line, at
        assert got.style == style, at
        if style == "columns":
            assert got.columns == cols, at  # exactly as printed: `1`, `ts[2]`, `c_x[1]`
        else:
            assert got.columns[: len(cols)] == cols, at
        assert len(got.table) == len(rows), at
        if rows:
            vals = got.table.to_numpy(float)[:, : len(cols)]
            assert np.allclose(vals, np.array(rows), rtol=1e-12, atol=0, equal_nan=True), at
        if isinstance(exp.loop, tuple):
            assert got.status == "complete", at
            assert (got.loop_time_s, got.steps) == (exp.loop[0], exp.loop[2]), at
            assert got.procs == (exp.ranks or exp.loop[1]), at
        else:
            assert got.status == ("failed" if exp.failed else "truncated"), at
            assert got.loop_time_s is None and got.steps is None, at
    status = (
        "failed"
        if errors
        else "truncated"
        if in_setup or any(not isinstance(r.loop, tuple) for r in runs)
        else "complete"
    )
    assert log.status == status, where
    return runs


@pytest.mark.parametrize("path", LOGS, ids=lambda p: ID[p])
def test_corpus_log_read_right(path):
    text = path.read_text(errors="replace")
    log = parse_log(path)
    check(log, text, ID[path])
    lines = text.split("\n")
    for r in log.runs:
        # never a command line: a header follows the memory line (YAML: its "---"), or, for
        # `run N pre no`, the echoed run command
        before = [s for s in lines[: r.first_line - 1] if s.strip() and s != "---"][-1]
        assert before.lstrip().startswith(MEMORY) or before.split()[0] in ("run", "minimize"), (
            ID[path],
            r.first_line,
        )
    assert log.runs or "Loop time" not in text


# ---- cut variants
# ---------------------------------------------------------------------------------


def _cuts(text):
    """(label, cut text) at every run boundary, inside rows and inside the Loop line, for every run
    of a log of up to 12 runs; of the project's regression logs (51 and 171 `run N pre no`
    sections) the first three runs (the first after a memory line, the next two `run N pre no`):
    cutting near the end of those would parse most of a long log once per cut."""
    lines = text.split("\n")
    offs = [0]
    for s in lines:
        offs.append(offs[-1] + len(s) + 1)
    runs, *_ = scan(text)
    pick = [0, 1, 2] if len(runs) > 12 else range(len(runs))
    for k in pick:
        r = runs[k]
        hl = r.header_line
        if lines[hl - 2].lstrip().startswith(MEMORY):
            yield k, "after setup", text[: offs[hl - 1]]
        yield k, "after header", text[: offs[hl]]
        nums = [
            i
            for i, s in r.body
            if _floats(s.replace("- [", "").replace(",", " ").replace("]", "").split())
            and s.strip()
        ]
        for i in sorted({nums[0], nums[len(nums) // 2], nums[-1]} if nums else ()):
            yield k, f"mid-row line {i}", text[: offs[i - 1] + len(lines[i - 1]) // 2]
        if isinstance(r.loop, tuple):
            end = max((i for i, _ in r.body), default=hl) + 1
            yield k, "mid-Loop line", text[: offs[end - 1] + 20]
            yield k, "after Loop line", text[: offs[end]]


@pytest.mark.parametrize("path", LOGS, ids=lambda p: ID[p])
def test_cut_variants_read_right(path):
    text = path.read_text(errors="replace")
    full = parse_log(text)
    for k, label, cut in _cuts(text):
        where = f"{ID[path]} cut {label} (run {k + 1})"
        log = parse_log(cut)
        check(log, cut, where)
        finished = label == "after Loop line"
        assert len(log.runs) == k + (0 if label == "after setup" else 1), where
        assert [a.status for a in log.runs[:k]] == [b.status for b in full.runs[:k]], where
        for a, b in list(zip(log.runs[:k], full.runs[:k]))[-4:]:  # (check() saw all of them)
            assert a.table.equals(b.table), where
        if label == "after setup":
            assert log.setup_line == full.runs[k].first_line - 1 and log.status in (
                "truncated",
                "failed",
            )
        elif not finished:
            assert log.runs[-1].status in ("truncated", "failed"), where
            assert log.status in ("truncated", "failed"), where


# ---- the follower reads the same rows, chunk by chunk
# -------------------------------------------------


def _same(a, b):
    return len(a) == len(b) and all(
        x.keys() == y.keys() and all(x[k] == y[k] or (x[k] != x[k] and y[k] != y[k]) for k in x)
        for x, y in zip(a, b)
    )


@pytest.mark.parametrize("path", [p for p in LOGS if CORPUS in p.parents], ids=lambda p: ID[p])
def test_follower_matches_reader_on_corpus(path):
    text = path.read_text(errors="replace")
    expect = [rec for r in parse_log(text).runs for rec in r.table.to_dict("records")]
    fol, got = ThermoFollower(), []
    for i in range(0, len(text), 613):
        got += fol.feed(text[i : i + 613])
    assert _same(got, expect)


# ---- sections it cannot read, and command lines
# ------------------------------------------------------

PACKING = CORPUS / "liggghts-3.8.0/log.packing.packing"


def test_packing_three_runs_of_five_columns():
    log = parse_log(PACKING)
    assert log.status == "complete" and log.unparsed == []
    assert [r.columns for r in log.runs] == [["Step", "Atoms", "KinEng", "1", "Volume"]] * 3
    assert [len(r.table) for r in log.runs] == [2, 52, 22]
    assert [r.command for r in log.runs] == ["run 1", "run 50000", "run 20000"]


def test_loop_time_without_table_is_reported_with_line_and_reason():
    text = PACKING.read_text()
    lines = text.split("\n")
    h = next(i for i, s in enumerate(lines) if s.lstrip().startswith("Step"))
    broken = "\n".join(lines[:h] + ["   0 0 0 0 0"] + lines[h + 1 :])  # header replaced by numbers
    log = parse_log(broken)
    assert log.status == "unparsed" and len(log.runs) == 2
    assert log.unparsed == [
        (h + 1, "a line of 5 numbers where the thermo header was expected (after the memory line)")
    ]
    no_memory = "\n".join(s for s in lines if not s.startswith("Memory usage")) + "\n"
    log = parse_log(no_memory)
    assert log.status == "unparsed" and log.runs == []
    assert [u[0] for u in log.unparsed] == [
        i + 1
        for i, s in enumerate(s for s in lines if not s.startswith("Memory usage"))
        if s.startswith("Loop time")
    ]
    assert all("Loop time line with no thermo table" in u[1] for u in log.unparsed)


def test_rows_that_do_not_fit_the_header_are_reported():
    lines = PACKING.read_text().split("\n")
    h = next(i for i, s in enumerate(lines) if s.lstrip().startswith("Step"))
    lines[h] = "Step Atoms KinEng 1"  # a header of 4 over rows of 5
    log = parse_log("\n".join(lines))
    assert log.status == "unparsed" and log.runs[0].table.empty
    assert log.unparsed == [
        (
            h + 2,
            f"lines of 5 numbers under the thermo header of line {h + 1}, "
            "which has 4 columns: no row of that table could be read",
        )
    ]


def test_command_lines_between_runs_are_never_headers():
    # a log without memory lines and with echoed commands of keyword-like words after a run:
    # `unfix ins`, `Step` printed by a print command; only `run N pre no` headers are bare
    text = (
        "run 10 pre no\nStep Atoms\n0 1\n10 1\nLoop time of 0.1 on 1 procs for 10 steps with 1 "
        "atoms\n"
        'unfix ins\nprint "Step Atoms"\nStep Atoms\nunfix grow\n'
    )
    log = parse_log(text)
    assert [r.first_line for r in log.runs] == [2] and log.status == "complete"
    assert log.runs[0].table["Step"].tolist() == [0, 10]


def test_liggghts_error_source_line_joins_the_message():
    log = parse_log(CORPUS / "liggghts-3.8.0/log.contactModels.oldModels")
    (err,) = log.errors
    assert err[1].startswith("ERROR: Invalid pair style (./src/force.cpp:247)")
    assert err[1].endswith("(./src/force.cpp:247)") and log.status == "failed"


def test_four_rank_logs():
    for name, runs in (
        ("lammps-2025/log.lj-columns.np4", 6),
        ("lammps-2025/log.gran-pour-lost.np4", 2),
    ):
        log = parse_log(CORPUS / name)
        assert len(log.runs) == runs and log.status == "complete"
        assert {(r.procs, r.threads) for r in log.runs} == {(4, 1)}
    log = parse_log(CORPUS / "lammps-2025/log.gran-lost-error.np4")
    assert log.status == "failed" and log.runs[-1].status == "failed"
    assert log.errors[0][1].startswith("ERROR: Fix halt condition for fix-id stop met on step")
    assert log.errors[0][1].endswith("(src/src/fix_halt.cpp:313) Last input line: run 20000")


def test_renamed_and_numbered_columns_lammps():
    log = parse_log(CORPUS / "lammps-2025/log.lj-columns.np1")
    assert log.runs[0].columns == [
        "Step",
        "Temp",
        "c_x[1]",
        "c_x[4]",
        "v_y",
        "c_1",
        "f_ave[2]",
        "Press",
    ]
    assert log.runs[1].columns == ["Step", "Temp", "c_x[1]", "c_x[4]", "v_y", "1", "ts[2]", "Press"]
    assert log.runs[2].style == "yaml" and log.runs[2].columns == ["Step", "PotEng", "c_x[2]"]
    assert [n[1] for n in log.runs[2].notes][:1] == ["INFO: step 70 atoms 256"]
    multi = log.runs[3]  # `thermo_modify line multi`: "----- Step 80 ---" + "Step = 80 Temp = ..."
    assert multi.style == "multi" and multi.columns == ["Step", "CPU", "Temp", "TotEng"]
    assert multi.table["Step"].tolist() == [80, 90, 100]


def test_unparsed_reaches_json_cli_and_follower(tmp_path):
    lines = PACKING.read_text().split("\n")
    text = "\n".join(s for s in lines if not s.startswith("Memory usage")) + "\n"
    first_loop = next(i for i, s in enumerate(text.split("\n"), 1) if s.startswith("Loop time"))
    d = parse_log(text).to_dict()
    assert (
        d["status"] == "unparsed" and d["unparsed"][0][0] == first_loop and d["setup_line"] is None
    )
    (tmp_path / "log.broken").write_text(text)
    with pytest.raises(ParseError, match=rf"status unparsed: line {first_loop}: a Loop time line"):
        parse_log_command(tmp_path / "log.broken", None, "csv")
    fol = ThermoFollower()
    fol.feed(text)
    assert [u[0] for u in fol.unparsed] == [u[0] for u in d["unparsed"]]
