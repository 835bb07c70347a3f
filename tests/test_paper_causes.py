"""The measured causes of the paper table's gaps (campaign/paper_causes.py): each gap row names its
cause or says "not explained", a causes file is validated, and the committed causes file's numbers
are recomputed from docs/data (issue 28: every gap row names a measured cause with its interval)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pandas as pd
import pytest
from scipy import stats

from orchestrator.campaign.paper_causes import NOT_EXPLAINED, attach_causes, load_causes
from orchestrator.core.errors import SpecError

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "docs" / "data"
CAUSES = DATA / "paper-full" / "causes.toml"
G_EARTH = 9.80665


def _write(tmp_path, text: str) -> Path:
    p = tmp_path / "causes.toml"
    p.write_text(text)
    return p


def test_each_gap_row_gets_its_cause_or_not_explained(tmp_path):
    causes = load_causes(
        _write(
            tmp_path,
            '[[cause]]\nquantity = "unused"\ntext = "x (one run)"\n'
            '[[cause]]\nquantity = ["kappa at", "alpha"]\ntext = "the wall [0.1, 0.2]"\n'
            '[[cause]]\nquantity = "z_sink"\ntext = "the surface (three beds)"\n',
        )
    )
    rows = [
        {"quantity": "z_sink at moon", "verdict": "gap (+10 %)"},
        {"quantity": "z_sink trend", "verdict": "agrees"},
        {"quantity": "kappa at earth", "verdict": "gap (+9 %)"},
        {"quantity": "alpha [N s2/m2]", "verdict": "gap (+9 %)"},
        {"quantity": "Eq. 7 with the fitted alpha", "verdict": "gap (-8 %)"},
    ]
    out, lines = attach_causes(rows, causes)
    # numbered by the file's order among the causes used; the unused one is not listed
    assert [r["cause"] for r in out] == ["cause 2", "", "cause 1", "cause 1", NOT_EXPLAINED]
    assert lines[2:4] == ["1. the wall [0.1, 0.2]", "2. the surface (three beds)"]
    assert all("x (one run)" not in line for line in lines)


@pytest.mark.parametrize(
    "text, match",
    [
        ('[[cause]]\ntext = "a [1, 2]"\n', "cause 1 needs `quantity`"),
        ('[[cause]]\nquantity = "z"\n', "cause 1 needs `quantity`"),
        ('[[cause]]\nquantity = []\ntext = "a [1, 2]"\n', "cause 1 needs `quantity`"),
        ('[[cause]]\nquantity = "z"\ntext = "the walls, surely"\n', "names no interval"),
        ("cause = 3\n", "only \\[\\[cause\\]\\] tables"),
        ("[[cause]\n", "causes file"),
    ],
)
def test_a_bad_causes_file_is_refused_naming_the_entry(tmp_path, text, match):
    with pytest.raises(SpecError, match=match):
        load_causes(_write(tmp_path, text))


def test_the_committed_table_is_the_report_of_docs_data_with_its_causes():
    from orchestrator.campaign.paper_report import _comparison_table_lines

    d = DATA / "paper-full"
    df = pd.read_csv(d / "results.csv")
    summary = json.loads((d / "summary.json").read_text())
    lines = _comparison_table_lines(df, summary, ["gaps"], None, load_causes(CAUSES))
    doc = (ROOT / "docs" / "paper-reproduction.md").read_text()
    missing = [line for line in lines if line and line not in doc]
    assert not missing, missing[:3]
    table = [line for line in lines if line.startswith("| ") and "gap (" in line]
    assert table and all(line.rstrip(" |").split("| ")[-1].strip() for line in table)


def _ci(x) -> tuple[float, float, float]:
    x = pd.Series(x, dtype=float)
    h = stats.t.ppf(0.975, len(x) - 1) * x.std(ddof=1) / math.sqrt(len(x))
    return x.mean(), x.mean() - h, x.mean() + h


def test_the_committed_causes_are_recomputed_from_docs_data():
    text = " ".join(c.text for c in load_causes(CAUSES))
    rep = pd.read_csv(DATA / "paper-full-replicates" / "results.csv").query("status == 'ok'")
    earth = rep[rep["g_eff_m_s2"] == G_EARTH]
    assert earth["bed_key"].nunique() == 3
    m, lo, hi = _ci(earth["z_sink_surface_m"] * 100)
    sd = (earth["z_sink_surface_m"] * 100).std(ddof=1)
    assert (
        f"{m:.2f} cm at 1 g (bed-to-bed sd {sd:.2f} cm, 95 % interval [{lo:.2f}, {hi:.2f}])" in text
    )
    m, lo, hi = _ci(earth["z_sink_m"] * 100)
    assert f"{m:.2f} [{lo:.2f}, {hi:.2f}] from release" in text
    a = earth["kappa_N_m"] / G_EARTH
    m, lo, hi = _ci(a - earth["refit.kappa_az_from_1cm_N_m"] / G_EARTH)
    assert f"lower by {m:.3f} [{lo:.3f}, {hi:.3f}] (paired, three beds at 1 g)" in text
    m, lo, hi = _ci(earth["refit.kappa_az_from_1cm_N_m"] / G_EARTH)
    assert f"{m:.3f} [{lo:.3f}, {hi:.3f}], and the energy form" in text
    m, lo, hi = _ci(earth["kappa_energy_N_m"] / G_EARTH)
    assert f"energy form gives {m:.3f} [{lo:.3f}, {hi:.3f}]" in text
    moon = rep[rep["g_eff_m_s2"] == 1.62]
    assert moon["bed_key"].nunique() == 3  # "three beds"
    z_surface, z = moon["z_sink_surface_m"].mean() * 100, moon["z_sink_m"].mean() * 100
    assert f"three beds stop {z_surface:.2f} cm below their surface ({z:.2f} cm from" in text
    g_moon = 1.62
    trimmed, energy, whole = (
        (moon[c] / g_moon).mean()
        for c in ("refit.kappa_az_from_1cm_N_m", "kappa_energy_N_m", "kappa_N_m")
    )
    assert (
        f"{trimmed:.3f} from 1 cm and {energy:.3f} by energy against {whole:.3f} for the whole fit"
        in text
    )
    summary = json.loads((DATA / "paper-full-replicates" / "summary.json").read_text())
    for key, lead in (
        ("z_sink_surface_equivalence_paired", "paired on three beds, is "),
        ("z_sink_equivalence_paired", "surface and "),
    ):
        eq = summary["replicates"][0][key]
        m, lo, hi = (
            eq[k] * 100
            for k in ("slope_rel_per_decade", "ci90_low_rel_per_decade", "ci90_high_rel_per_decade")
        )
        assert f"{lead}{m:.1f}" in text and f"[{lo:.1f}, {hi:.1f}]" in text, key
    for key in ("z_sink_surface_equivalence_paired", "z_sink_equivalence_paired"):
        assert summary["replicates"][0][key]["verdict"] == "undecided"  # "both undecided"


def test_report_table_paper_rewrites_the_committed_section_from_docs_data(tmp_path):
    """`sinkdem report docs/data/paper-full --table --paper OUT --causes ... --notes ...` writes the
    section "Paper against this tool" from the data folder alone: from a damaged copy of the
    document it gives back the committed one, the other sections untouched."""
    import shutil
    import subprocess
    import sys

    doc = (ROOT / "docs" / "paper-reproduction.md").read_text()
    out = tmp_path / "paper.md"
    head = "## Paper against this tool"
    pre, rest = doc.split(head, 1)
    out.write_text(pre + head + "\n\nstale table\n" + rest[rest.index("\n## ") :])
    data = tmp_path / "paper-full"
    shutil.copytree(DATA / "paper-full", data)
    cmd = [sys.executable, "-m", "orchestrator.cli", "report", data, "--table", "--paper", out]
    cmd += ["--causes", CAUSES, "--notes", DATA / "paper-full" / "notes.md"]
    p = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    assert p.returncode == 0, p.stderr
    assert out.read_text() == doc
    out.write_text("# no such section\n")
    p = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    assert p.returncode != 0 and "Paper against this tool" in p.stderr
