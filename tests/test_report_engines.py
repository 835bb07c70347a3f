"""The engines-and-laws table (campaign/report_engines.py): differences from LAMMPS with the paper's
law on the same bed and g_eff, judged by t(0.975, dof) sd sqrt(2) from the replicates' pooled sd
(computed here with scipy), and `sinkdem engines` writing it into a document's block."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
from scipy import stats

from orchestrator.campaign.report_engines import engine_table_lines, two_bed_halfwidths
from orchestrator.core.errors import SpecError

ROOT = Path(__file__).resolve().parents[1]
G = 9.80665
MINDLIN = "granular hertz/material + mindlin + coeff_restitution"
LIG = "liggghts gran model hertz tangential history"


def _run(rid, backend, model, kt, gt, bed, z, kappa=4.5, origin=None, g=G):
    return {
        "run_id": rid, "status": "ok", "backend": backend, "bed_key": bed,
        "bed_origin.backend": origin, "g_eff_m_s2": g, "z_sink_m": z, "t_sink_s": 0.28,
        "v_max_m_s": 0.88, "kappa_N_m": kappa, "effective_contact.model": model,
        "effective_contact.kt_over_kn": kt, "effective_contact.gammat_over_gamman": gt,
    }  # fmt: skip


def _summary(sd_z=0.0005, dof=2):
    spread = {q: {"pooled_sd": 0.01, "pooled_dof": dof} for q in (
        "t_sink_s", "v_max_m_s", "kappa_N_m", "alpha_N_s2_m2")}  # fmt: skip
    spread["z_sink_m"] = {"pooled_sd": sd_z, "pooled_dof": dof}
    return {"replicates": [{"spread": spread}]}


def test_differences_are_judged_by_the_two_bed_interval():
    h = stats.t.ppf(0.975, 2) * 0.0005 * math.sqrt(2)  # 3.0 mm
    lammps = pd.DataFrame(
        [
            _run("a", "lammps", MINDLIN, 2 / 7, 0.1, "bedL", 0.1500),
            _run("b", "lammps", MINDLIN, 1.235, 0.0, "bedL", 0.1500 + 0.9 * h),
        ]
    )
    lig = pd.DataFrame(
        [_run("c", "liggghts", LIG, 1.235, 0.0, "bedL", 0.15 + 1.1 * h, origin="lammps")]
    )
    lines = engine_table_lines([lammps, lig], _summary())
    by_id = {
        "a": next(x for x in lines if "(the paper's)" in x),
        "b": next(x for x in lines if x.startswith("| lammps | mindlin, kt/kn 1.24")),
        "c": next(x for x in lines if x.startswith("| liggghts")),
    }
    assert "(" not in by_id["a"].split("|")[5]  # the reference has no difference
    assert f"({0.9 * h * 100:+.2f})" in by_id["b"]  # inside: no star
    assert f"({1.1 * h * 100:+.2f}*)" in by_id["c"]  # outside
    assert "bedL (lammps)" in by_id["c"]  # the bed and the engine that packed it
    assert two_bed_halfwidths(_summary())["z_sink_m"] == pytest.approx(h, rel=1e-12)


def test_no_difference_without_exactly_one_reference():
    two_refs = pd.DataFrame(
        [
            _run("a", "lammps", MINDLIN, 2 / 7, 0.1, "bed", 0.15),
            _run("b", "lammps", MINDLIN, 2 / 7, 0.1, "bed", 0.16),
            _run("c", "liggghts", LIG, 1.235, 0.0, "bed", 0.17),
            _run("d", "liggghts", LIG, 1.235, 0.0, "other", 0.17),
        ]
    )
    rows = [x for x in engine_table_lines([two_refs], _summary()) if x.startswith("| liggghts")]
    assert len(rows) == 2 and all("(+" not in x for x in rows)


def test_the_spread_must_come_from_replicates():
    with pytest.raises(SpecError, match="replicate"):
        two_bed_halfwidths({"fit": {}})


def test_sinkdem_engines_writes_and_rewrites_its_block(tmp_path):
    a, b, rep = (tmp_path / n for n in ("lammps", "liggghts", "rep"))
    for d in (a, b, rep):
        d.mkdir()
    pd.DataFrame([_run("a", "lammps", MINDLIN, 2 / 7, 0.1, "bed", 0.15)]).to_csv(a / "results.csv")
    pd.DataFrame([_run("c", "liggghts", LIG, 1.235, 0.0, "bed", 0.17)]).to_csv(b / "results.csv")
    (rep / "summary.json").write_text(json.dumps(_summary()))
    doc = tmp_path / "doc.md"
    doc.write_text("# Doc\n\ntext\n")
    cmd = [sys.executable, "-m", "orchestrator.cli", "engines", a, b, "--spread", rep, "--doc", doc]
    for _ in range(2):
        p = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
        assert p.returncode == 0, p.stderr
    text = doc.read_text()
    assert text.count("engines-table begin") == 1 and text.startswith("# Doc\n\ntext\n")
    assert "| liggghts | history, kt/kn 1.24, gamma_t/gamma_n 0 |" in text and "(+2.00*)" in text
    p = subprocess.run(cmd[:6] + ["--spread", a], capture_output=True, text=True, cwd=ROOT)
    assert p.returncode != 0 and "summary.json" in p.stderr
