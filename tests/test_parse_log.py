"""orchestrator.parse logs against real engine logs (tests/reference/README.md lists the values
read off each file by hand)."""

from __future__ import annotations

import json
import random
from pathlib import Path

import pytest

from orchestrator.core.errors import ParseError, SpecError
from orchestrator.readers.parse import ThermoFollower, parse_log, parse_log_command

REF = Path(__file__).parent / "reference"
FIX = REF / "fixtures"
POUR = REF / "lammps-examples/log.pour.22Jun07.liberty.4"
RESTITUTION = REF / "lammps-examples/log.4Feb25.restitution.g++.1"
BED = REF / "lammps-2025/log.bed-settle.np1"
SINK = REF / "lammps-2025/log.sink-killed-midrun.np2"
LIG_BED = REF / "liggghts-3.8.0/log.bed-settle.np1"
YAML = FIX / "lammps-2025/log.lj-yaml.np1"
MULTI = FIX / "lammps-2025/log.lj-multi-one.np2"
OMP = FIX / "lammps-2025/log.lj-one.omp2"
LOST_WARN = FIX / "lammps-2025/log.gran-lost-warn-error.np2"
LOST_ERROR = FIX / "lammps-2025/log.gran-lost-error-midrun.np1"
UNKNOWN = FIX / "lammps-2025/log.lj-unknown-style.np1"
LIG_INSERT = FIX / "liggghts-3.8.0/log.insert-two-runs.np2"
LIG_ERROR = FIX / "liggghts-3.8.0/log.lost-error-midrun.np1"
ALL_LOGS = sorted(p for p in REF.rglob("log.*") if p.is_file())


def row(run, i):
    return run.table.iloc[i].tolist()


# ---- the five shared reference logs -----------------------------------------------------------


def test_pour_2007_two_runs_old_timing():
    log = parse_log(POUR)
    assert (log.engine, log.version, log.release) == ("LAMMPS", "22 June 2007", "2007-06-22")
    assert log.status == "complete" and log.warnings == [] and log.errors == []
    assert [len(r.table) for r in log.runs] == [26, 26]
    r1, r2 = log.runs
    assert r1.columns == ["Step", "Atoms", "KinEng", "RotKEgrn", "Volume"]
    assert row(r1, 0) == [0, 0, -0.0, 0, 6600]
    assert row(r1, -1) == [25000, 3000, 227.404, 23.276402, 6600]
    assert row(r2, 0) == [25000, 3000, 227.404, 23.276402, 6600]
    assert row(r2, -1) == [50000, 3000, 18147.971, 232.52213, 6600]
    assert (r1.loop_time_s, r2.loop_time_s) == (12.9955, 23.7168)
    assert (r1.steps, r1.atoms, r1.procs, r1.threads) == (25000, 3000, 4, None)
    assert r1.timing["Pair"] == {"time": 4.94591, "percent": 38.0586}
    assert r2.timing["Outpt"] == {"time": 0.196248, "percent": 0.827465}
    assert set(r1.timing) == {"Pair", "Neigh", "Comm", "Outpt", "Other"}
    assert r1.particle_steps_per_s == pytest.approx(3000 * 25000 / 12.9955)
    assert (r1.first_line, r1.last_line, r2.first_line, r2.last_line) == (40, 67, 91, 118)
    assert r1.command == "run 25000"


def test_restitution_2025_feb_modern_timing():
    log = parse_log(RESTITUTION)
    assert (log.version, log.release, log.wall_time_s) == ("4 Feb 2025", "2025-02-04", 1.0)
    (r,) = log.runs
    assert r.columns == ["Step", "KinEng", "v_dz", "c_v1", "c_v2", "c_f1", "c_f2"]
    assert len(r.table) == 101
    assert row(r, 0) == [0, 8.3775804e-05, -0.00416, 1, -1, 0, 0]
    assert row(r, -1) == [1000000, 5.3616513e-05, -0.0040558808, -0.79999999, 0.79999999, 0, 0]
    assert (r.loop_time_s, r.steps, r.atoms, r.procs, r.threads) == (0.572025, 1000000, 2, 1, 1)
    assert r.cpu_use_pct == 99.3
    assert r.timing["Pair"] == {
        "min": 0.1248,
        "avg": 0.1248,
        "max": 0.1248,
        "%varavg": 0.0,
        "%total": 21.82,
    }
    assert r.timing["Other"] == {
        "min": None,
        "avg": 0.108,
        "max": None,
        "%varavg": None,
        "%total": 18.89,
    }
    # the physics the README quotes: e = 0.8 head-on, velocities +1/-1 -> -0.79999999/+0.79999999
    assert -r.table["c_v1"].iloc[-1] / r.table["c_v1"].iloc[0] == pytest.approx(0.8, abs=1e-7)


def test_bed_settle_2025_wheel():
    log = parse_log(BED)
    assert log.version == "22 Jul 2025 - Update 4" and log.release == "2025-07-22"
    assert log.warnings == [
        (19, "WARNING: Only inserted 11605 particles out of 12000 (src/src/create_atoms.cpp:937)")
    ]
    assert log.wall_time_s == 247.0
    (r,) = log.runs
    assert r.columns == ["Step", "Atoms", "c_ke", "v_zmax", "CPU"] and len(r.table) == 16
    assert row(r, 0) == [0, 11605, 0, 0.39998663, 0]
    assert row(r, -1) == [150000, 11605, 1.9038178e-07, 0.17274451, 235.05312]
    assert (r.loop_time_s, r.steps, r.atoms, r.procs, r.threads) == (235.054, 150000, 11605, 1, 1)
    assert r.timing["Modify"]["avg"] == 57.296 and r.timing["Modify"]["%total"] == 24.38
    assert r.particle_steps_per_s == pytest.approx(7.4057e6, rel=1e-4)
    assert r.table["Step"].dtype == "int64" and r.table["c_ke"].dtype == "float64"


def test_sink_killed_midrun_drops_cut_row():
    log = parse_log(SINK)
    assert log.status == "truncated" and log.cut_line == 110 and log.errors == []
    (r,) = log.runs
    assert r.status == "truncated" and not r.complete
    assert len(r.table) == 5  # the 6th row (step 100000) is cut: dropped
    assert row(r, -1) == [80000, 11606, 0.16327454, -0.67629963, 273.66885]
    assert r.loop_time_s is None and r.particle_steps_per_s is None
    assert (r.procs, r.threads, r.command) == (2, 1, "run 400000")


def test_liggghts_bed_settle_info_lines_skipped():
    log = parse_log(LIG_BED)
    assert (log.engine, log.release) == ("LIGGGHTS", "3.8.0")
    assert log.version.startswith("Version LIGGGHTS-PUBLIC 3.8.0, compiled 2022-01-26")
    (r,) = log.runs
    assert r.columns == ["Step", "Atoms", "ke", "CPU"] and len(r.table) == 11
    assert row(r, 0) == [0, 0, 0, 0] and row(r, -1) == [100000, 5952, 1.0939455e-07, 65.715974]
    assert [n[0] for n in r.notes] == [40, 41]
    assert r.notes[1][1].startswith("- a total of 5952 particle templates")
    assert (r.loop_time_s, r.steps, r.atoms, r.procs, r.threads) == (65.716, 100000, 5952, 1, None)
    assert r.timing["Pair"] == {"time": 53.7282, "percent": 81.7582}


# ---- fixtures written by the real engines (tests/reference/make_parser_fixtures.py) ------------


def test_yaml_thermo_two_runs():
    log = parse_log(YAML)
    r1, r2 = log.runs
    assert (r1.style, r2.style) == ("yaml", "yaml") and log.status == "complete"
    assert r1.columns == ["Step", "Temp", "PotEng", "Press"] and len(r1.table) == 5
    assert row(r1, 0) == [0, 3, -6.77336805325466, -3.70778247008558]
    assert len(r2.columns) == 12 and len(r2.table) == 3
    assert r2.table["Press"].iloc[-1] == 5.76828760337825 and r2.table["Step"].iloc[-1] == 150
    assert (r1.loop_time_s, r2.loop_time_s) == (0.0316586, 0.0152539)
    assert r1.performance["timesteps/s"] == 3158.695
    assert log.warnings[0][0] == 77 and r1.warnings == [] and r2.warnings == []


def test_multi_one_pre_no_run0_minimize():
    log = parse_log(MULTI)
    assert [r.style for r in log.runs] == ["multi"] + ["columns"] * 4
    assert [len(r.table) for r in log.runs] == [3, 3, 3, 1, 5]
    multi = log.runs[0]
    assert (
        multi.columns[:5] == ["Step", "CPU", "TotEng", "KinEng", "Temp"]
        and len(multi.columns) == 14
    )
    assert multi.table["Step"].tolist() == [0, 25, 50]
    assert multi.table["CPU"].tolist() == [0, 0.004837823, 0.009730419]
    assert multi.table["Press"].tolist() == [-3.7078, 5.772, 5.4242]
    pre_no, run0, mini = log.runs[2:]
    assert pre_no.command == "run 50 pre no post no" and pre_no.timing == {}
    assert pre_no.cpu_use_pct is None and pre_no.loop_time_s == 0.0103548
    assert (run0.steps, run0.loop_time_s) == (0, 2.2495e-06)
    assert mini.command == "minimize 1e-4 1e-6 100 1000" and mini.steps == 100
    assert all(r.procs == 2 and r.threads == 1 for r in log.runs)


def test_openmp_threads_not_counted_as_ranks():
    (r,) = parse_log(OMP).runs  # "Loop time of ... on 2 procs" = 1 MPI x 2 OpenMP
    assert (r.procs, r.threads, r.loop_time_s, r.atoms) == (1, 2, 0.00109195, 108)


def test_warning_inside_thermo_rows_and_error_between_runs():
    log = parse_log(LOST_WARN)
    r1, r2 = log.runs
    assert len(r1.table) == 16 and r1.table["Atoms"].tolist()[:4] == [30, 30, 29, 27]
    assert r1.warnings == [
        (
            47,
            "WARNING: Lost atoms: original 30 current 29 For more information "
            "see https://docs.lammps.org/err0008 (src/src/thermo.cpp:532)",
        )
    ]
    assert r2.columns == ["Step", "Atoms", "KinEng"] and r2.table["KinEng"].dtype == "float64"
    assert [w[0] for w in log.warnings] == [47, 88, 91, 92]
    assert log.errors == [
        (
            126,
            "ERROR on proc 0: Cannot open fix print file /nonexistent/dir/"
            "out.txt: No such file or directory (src/src/fix_print.cpp:67)",
        )
    ]
    assert log.status == "failed" and r1.complete and r2.complete


def test_error_mid_run_marks_run_failed():
    log = parse_log(LOST_ERROR)
    r1, r2 = log.runs
    assert r1.complete and r2.status == "failed" and log.status == "failed"
    assert r2.table["Step"].tolist() == [60, 80, 100] and r2.loop_time_s is None
    assert r2.errors == log.errors and log.errors[0][0] == 81
    assert log.errors[0][1].startswith("ERROR: Lost atoms: original 30 current 29 For more")


def test_unknown_style_error_carries_input_line():
    log = parse_log(UNKNOWN)
    assert log.runs[0].complete and log.status == "failed"
    assert log.errors == [
        (
            70,
            "ERROR: Unrecognized fix style 'nve/bogus' (src/src/modify.cpp:929) "
            "Last input line: fix 2 all nve/bogus",
        )
    ]


def test_liggghts_insertion_lines_inside_rows_two_runs():
    log = parse_log(LIG_INSERT)
    r1, r2 = log.runs
    assert r1.table["Step"].tolist() == [0, 500, 1000, 1500, 2000, 2500, 3000]
    assert r1.table["Atoms"].tolist() == [0, 40, 40, 72, 72, 75, 75]
    assert [n[0] for n in r1.notes] == [42, 43, 46, 47, 51, 52]
    assert [w[0] for w in r1.warnings] == [48, 53]
    assert r2.columns == ["Step", "Atoms", "ke"] and len(r2.table) == 5
    assert (r1.procs, r1.loop_time_s, r2.loop_time_s) == (2, 0.0213731, 0.0162148)


def test_liggghts_error_mid_run():
    log = parse_log(LIG_ERROR)
    r1, r2 = log.runs
    assert r1.complete and r2.status == "failed" and len(r2.table) == 6
    assert log.errors == [(74, "ERROR: Lost atoms: original 15 current 15 (./src/thermo.cpp:445)")]


@pytest.mark.parametrize(
    "name, rows, cut",
    [
        ("lammps-2025/log.lj-yaml.np1.cut", [2], 46),
        ("lammps-2025/log.lj-multi-one.np2.cut", [1], 47),
        ("liggghts-3.8.0/log.insert-two-runs.np2.cut", [7, 2], 86),
    ],
)
def test_cut_logs(name, rows, cut):
    log = parse_log(FIX / name)
    assert [len(r.table) for r in log.runs] == rows
    assert log.runs[-1].status == "truncated" and log.status == "truncated"
    assert all(r.complete for r in log.runs[:-1]) and log.cut_line == cut


# ---- properties over every log ------------------------------------------------------------------


@pytest.mark.parametrize("path", ALL_LOGS, ids=lambda p: p.name)
def test_message_line_numbers_point_at_the_line(path):
    lines = path.read_text(errors="replace").splitlines()
    log = parse_log(path)
    for lineno, text in log.warnings + log.errors:
        assert text.startswith(lines[lineno - 1].strip())
    for r in log.runs:
        assert lines[r.first_line - 1].split()[:1] in (["Step"], ["keywords:"], ["------------"])
    json.dumps(log.to_dict(), allow_nan=False)


def test_text_input_equals_path_input():
    a, b = parse_log(POUR), parse_log(POUR.read_text())
    assert [r.table.equals(s.table) for r, s in zip(a.runs, b.runs)] == [True, True]


def test_missing_log_raises_parse_error(tmp_path):
    with pytest.raises(ParseError, match="cannot read log"):
        parse_log(tmp_path / "nope.log")


@pytest.mark.parametrize("path", [SINK, MULTI, YAML, LIG_INSERT], ids=lambda p: p.name)
def test_follower_matches_parse_log_in_any_chunking(path):
    text = path.read_text()
    expect = [r.table.to_dict("records") for r in parse_log(path).runs]
    expect = [rec for recs in expect for rec in recs]
    rng = random.Random(6)
    for sizes in ((1,), (7, 13), (4096,)):
        fol, got, i = ThermoFollower(), [], 0
        while i < len(text):
            n = rng.choice(sizes)
            got += fol.feed(text[i : i + n])
            i += n
        assert got == expect
    assert fol.run_index == len(parse_log(path).runs) - 1


def test_follower_reports_progress_state():
    fol = ThermoFollower()
    text = SINK.read_text()
    assert fol.feed(text[: text.index("     20000")]) == [
        {"Step": 0.0, "Atoms": 11606.0, "v_zi": 0.19274451, "v_vz": 0.0, "CPU": 0.0}
    ]
    assert fol.in_run and fol.command == "run 400000" and fol.run_index == 0


# ---- parse_log_command (sinkdem parse-log) ------------------------------------------------------


def test_command_csv_one_run():
    out = parse_log_command(POUR, 2, "csv").splitlines()
    assert out[0] == "Step,Atoms,KinEng,RotKEgrn,Volume" and len(out) == 27
    assert out[-1] == "50000,3000,18147.971,232.52213,6600.0"


def test_command_csv_all_runs_has_run_column():
    out = parse_log_command(LIG_INSERT, None, "csv").splitlines()
    assert out[0] == "run,Step,Atoms,ke,CPU" and len(out) == 1 + 7 + 5
    assert out[-1].startswith("2,5000,75,1.1890503e-05,")


def test_command_json():
    d = json.loads(parse_log_command(LOST_ERROR, 2, "json"))
    assert d["status"] == "failed" and [r["run"] for r in d["runs"]] == [2]
    assert d["runs"][0]["table"]["data"][-1] == [100, 30, 9.447957e-06]
    assert d["errors"][0][0] == 81


@pytest.mark.parametrize("run", [0, 3, -1])
def test_command_run_out_of_range(run):
    with pytest.raises(SpecError, match=r"valid: 1\.\.2") as exc:
        parse_log_command(POUR, run, "csv")
    assert exc.value.exit_code == 2 and exc.value.valid == "1..2"


def test_command_bad_format_and_missing_file(tmp_path):
    with pytest.raises(SpecError, match="csv, json"):
        parse_log_command(POUR, None, "xml")
    with pytest.raises(SpecError, match="no such file"):
        parse_log_command(tmp_path / "log.none", None, "csv")
