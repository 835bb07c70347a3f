"""The marker lines: every one a shipped deck prints is named in readers/markers.py and read there,
and no module outside readers/ runs a regular expression over engine output (issue 14: one
reader)."""

from __future__ import annotations

import ast
import re

from helpers import ROOT
from orchestrator.readers import markers as M

PRINTED = re.compile(r'^print\s+"(SINKDEM_[A-Z_]+) ', re.M)
# modules outside readers/ that may use `re`, and on what (none reads an engine's output)
RE_ALLOWED = {
    "scene/model.py": "scene names",
    "scene/load.py": "pydantic messages",
    "scene/gravity.py": "gravity values",
    "scene/fingerprint.py": "template includes",
    "decks/render.py": "template tokens",
    "run/restart_points.py": "restart file names",
    "scene/bed_origin.py": "bed keys of bed_from",
}


def test_every_printed_marker_is_named_once():
    printed = {
        m for p in (ROOT / "templates").rglob("*.j2") for m in PRINTED.findall(p.read_text())
    }
    assert printed == set(M.MARKERS)


def test_marker_readers():
    lammps_end = "SINKDEM_END step 1200 t_rel 0.0123\n"
    liggghts_end = "SINKDEM_END step 1200 t_rel 0.0123 stop_code 2\n"
    assert M.end_line(lammps_end) == M.End(1200, 0.0123, None)
    assert M.end_line(liggghts_end).stop_code == 2
    assert M.stop_code(liggghts_end, M.end_line(liggghts_end)) == (2, "")
    halt = "Fix halt condition for fix-id guard_overlap met on step 90 with value 1\n"
    assert M.stop_code(halt + lammps_end, M.end_line(lammps_end)) == (4, "guard_overlap")
    assert M.stop_code(lammps_end, M.end_line(lammps_end)) == (0, "")
    rel = M.release_line(
        "x\nSINKDEM_RELEASE zc0 0.05 t_release 0.2 energy_bound 1e-3 ke_bed_before_release 2e-6\n"
    )
    assert rel == M.Release(0.05, 0.2, 1e-3, 2e-6)
    assert (
        M.release_line("SINKDEM_RELEASE zc0 0.05 t_release 0.2 energy_bound 1e-3\n").ke_bed_J
        is None
    )
    assert M.settle_line("SINKDEM_SETTLE steps 4000 ke_per_bead 1.5e-12 settled 0\n") == M.Settle(
        4000, 1.5e-12, False
    )
    resumed = M.bed_resume_line("x\nSINKDEM_BED_RESUME step 2898 file bed.restart.2\n")
    assert resumed == M.BedResume(2898, "bed.restart.2")
    assert M.bed_resume_line('print "SINKDEM_BED_RESUME step $(step) file x"\n') is None
    assert M.collide_speeds("SINKDEM_COLLIDE pair before -2\nSINKDEM_COLLIDE pair after 0.4\n") == {
        ("pair", "before"): -2.0,
        ("pair", "after"): 0.4,
    }
    assert (
        M.first_error_line("ok\nERROR on proc 0: Lost atoms (src/thermo.cpp:1)\n")
        == "ERROR on proc 0: Lost atoms (src/thermo.cpp:1)"
    )
    assert (
        M.cancelled_line(
            "srun: error\nslurmstepd: *** STEP 12.0 ON n1 CANCELLED AT 2026-01-01 ***\n"
        )
        == "slurmstepd: *** STEP 12.0 ON n1 CANCELLED AT 2026-01-01 ***"
    )
    log = (
        "Neighbor list builds = 7\nDangerous builds = 1\n"
        "Neighbor list builds = 3\nDangerous builds = 0\n"
    )
    assert M.neighbor_builds(log) == (10, 1)
    assert M.atoms_per_rank("Nlocal:    1500 ave        1600 max        1400 min\n") == [
        (1500.0, 1600.0, 1400.0)
    ]


def test_no_regular_expression_over_engine_output_outside_readers():
    pkg = ROOT / "orchestrator"
    users = set()
    for p in pkg.rglob("*.py"):
        rel = p.relative_to(pkg).as_posix()
        if rel.startswith("readers/"):
            continue
        for node in ast.walk(ast.parse(p.read_text())):
            if isinstance(node, ast.Import) and any(a.name == "re" for a in node.names):
                users.add(rel)
            if isinstance(node, ast.ImportFrom) and node.module == "re":
                users.add(rel)
    assert users <= set(RE_ALLOWED), sorted(users - set(RE_ALLOWED))
