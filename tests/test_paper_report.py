"""`sinkdem report DIR --paper OUT.md`: the paper-against-this-tool document of a campaign."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from helpers import sinkdem
from orchestrator.analysis.fit import fit_campaign
from orchestrator.campaign.paper_report import (
    PAPER,
    comparison_rows,
    cost_rows,
    int_or_zero,
    verdict,
)

pytestmark = pytest.mark.engine


def test_verdict_uses_the_combined_error_bar():
    assert verdict(0.145, 0.002, 0.140, 0.006) == "agrees"  # 5 mm apart, bar 6.3 mm
    assert verdict(0.150, 0.002, 0.140, 0.006).startswith("gap")  # 10 mm apart
    assert verdict(0.412, None, 0.415, 0.004) == "agrees"
    assert verdict(0.410, None, 0.415, 0.004).startswith("gap")
    assert verdict(None, None, 0.415, 0.004) == "no value"
    assert verdict(-0.504, None, -0.5, 0.0) == "agrees"  # a bare number: 1 % of it
    assert verdict(-0.51, None, -0.5, 0.0).startswith("gap")


def test_missing_counts_are_zero():
    """results.csv holds NaN where a run was not resumed (another run of the campaign was)."""
    assert [int_or_zero(x) for x in (None, float("nan"), 11716.0, 3)] == [0, 0, 11716, 3]


def test_paper_report_of_a_small_campaign(tmp_path):
    camp = tmp_path / "c.toml"
    camp.write_text(
        'name = "p"\nscene = "ci"\n[sweep]\ng_eff = ["jupiter", "2g", "neptune"]\nseed = [1]\n'
    )
    out = tmp_path / "camp"
    p = sinkdem(
        "campaign", camp, "-o", out, "--jobs", "2", "--no-progress", "--no-report", timeout=900
    )
    assert p.returncode == 0, p.stderr + p.stdout
    doc = tmp_path / "docs" / "paper-reproduction.md"
    notes = tmp_path / "notes.md"
    notes.write_text("## Notes\n\nhand-written explanation\n")
    r = sinkdem("report", out, "--paper", doc, "--gaps", out, "--liggghts", out, "--notes", notes)
    assert r.returncode == 0, r.stderr
    text = doc.read_text()
    for fragment in (
        "## Paper against this tool",
        "z_sink at jupiter",
        "alpha [N s2/m2]",
        "t_sink ~ g_eff^b",
        "Eq. 7 with the fitted alpha",
        "Eq. 1 with the fitted alpha and drag eta",
        "v_max ~ g_eff^s",
        "## Provenance",
        "particle-steps",
        "## Cost: the estimate against the runs",
        "## LIGGGHTS 3.8 beside LAMMPS",
        "## Where the numbers differ",
        "hand-written explanation",
        "figures/camp/fig_dynamics.png",
        "figures/camp/fig_scaling.png",
        "figures/camp/fig_engines.png",
    ):
        assert fragment in text, fragment
    assert (doc.parent / "figures" / "camp" / "fig_engines.png").stat().st_size > 10_000
    # one slice at rest per g_eff, in the paper document and in the campaign's own report
    assert text.count("![slice at rest, g_eff =") == 3
    assert len(list((doc.parent / "figures" / "camp").glob("slice_g*.png"))) == 3
    assert "## Inside the bed at rest" in (out / "report.md").read_text()
    data = doc.parent / "data" / "camp"
    assert (doc.parent / "figures" / "camp" / "fig_scaling.png").stat().st_size > 10_000
    # alpha by method (the first row is result.json's kappa, the verdict's) and the two z references
    methods = json.loads((data / "alpha_methods.json").read_text())
    assert methods[0]["method"] == "az" and {m["method"] for m in methods} >= {"energy", "eq1"}
    assert "## alpha by method" in text and "## Where z is measured from" in text
    assert text.count("(bed.data) |") == 3
    # summary.json's alpha and exponent are what results.csv gives when refitted
    df = pd.read_csv(data / "results.csv")
    summary = json.loads((data / "summary.json").read_text())
    refit = fit_campaign(df[df["status"] == "ok"], strict=False).to_dict()
    assert np.isclose(
        refit["alpha"]["alpha_N_s2_m2"], summary["fit"]["alpha"]["alpha_N_s2_m2"], rtol=1e-9
    )
    assert np.isclose(refit["t_sink"]["exponent"], summary["fit"]["t_sink"]["exponent"], rtol=1e-9)
    assert np.isclose(
        methods[0]["alpha_N_s2_m2"], summary["fit"]["alpha"]["alpha_N_s2_m2"], rtol=1e-9
    )
    # every row of the table names a verdict, and the paper's alpha is the one quoted
    # the estimate of every run, beside what it measured
    cost = cost_rows(df, out)
    assert len(cost) == 3 and all(float(c["run / estimate"]) > 0 for c in cost), (
        cost
    )  # no timing bound here
    assert all(int(c["sink steps (estimate / run)"].split(" / ")[1]) > 0 for c in cost)
    rows = comparison_rows(df, summary)
    assert all(row["verdict"] for row in rows)
    assert any(str(PAPER["alpha_N_s2_m2"][0]) in row["paper"] for row in rows)


def test_a_variant_without_a_sink_depth_says_how_it_ended():
    """A one-knob variant that stopped on a guard near the floor is shown as such beside the
    baseline, not as a bare 'failed' (the full-scale phi = 0.585 run: 8.8 mm above the floor)."""
    import pandas as pd
    from orchestrator.campaign.paper_report import side_by_side

    base = pd.DataFrame(
        [
            {
                "status": "ok",
                "g_eff_m_s2": 9.80665,
                "z_sink_m": 0.15,
                "t_sink_s": 0.28,
                "kappa_N_m": 4.4,
                "packing_fraction": 0.629,
            }
        ]
    )
    other = pd.DataFrame(
        [
            {
                "status": "failed",
                "stop_reason": "blow-up",
                "floor_gap_m": 0.00876,
                "g_eff_m_s2": 9.80665,
                "packing_fraction": 0.585,
                "z_sink_m": None,
            }
        ]
    )
    (row,) = side_by_side(base, other, lambda r: "phi 0.58")
    assert row["status"] == "failed (blow-up, 0.88 cm above the floor)"
    assert row["z_sink [cm]"] == "-" and row["baseline z_sink [cm]"] == "15.00"


def test_a_run_that_crept_to_the_floor_shows_its_peak_speed_and_kappa():
    """LIGGGHTS's 1 g run crept to the floor after the bed had slowed it: it has no sink depth, but
    its v_max and the kappa of its penetration phase stand beside LAMMPS's (a failed run shows
    none)."""
    import pandas as pd
    from orchestrator.campaign.paper_report import side_by_side

    base = pd.DataFrame(
        [
            {
                "status": "ok",
                "g_eff_m_s2": 9.80665,
                "z_sink_m": 0.15,
                "t_sink_s": 0.28,
                "v_max_m_s": 0.88,
                "kappa_N_m": 4.0,
                "packing_fraction": 0.629,
            }
        ]
    )
    other = pd.DataFrame(
        [
            {
                "status": "reached_floor",
                "stop_reason": "reached floor",
                "floor_gap_m": 0.005,
                "g_eff_m_s2": 9.80665,
                "packing_fraction": 0.626,
                "z_sink_m": None,
                "t_sink_s": None,
                "v_max_m_s": 0.924,
                "kappa_N_m": 3.0,
            },
            {
                "status": "failed",
                "stop_reason": "blow-up",
                "floor_gap_m": 0.01,
                "g_eff_m_s2": 9.80665,
                "packing_fraction": 0.62,
                "z_sink_m": None,
                "t_sink_s": None,
                "v_max_m_s": 2.0,
                "kappa_N_m": None,
            },
        ]
    )
    crept, failed = side_by_side(base, other, lambda r: "liggghts earth")
    assert crept["z_sink [cm]"] == "-" and crept["t_sink [s]"] == "-"
    assert crept["v_max [m/s]"] == "0.924 (+5.0 %)" and crept["kappa [N/m]"] == "3 (-25.0 %)"
    assert (
        failed["kappa [N/m]"] == "-" and failed["v_max [m/s]"] == "-"
    )  # a blow-up's speeds mean nothing


def test_gaps_point_to_where_they_are_measured():
    from orchestrator.campaign.paper_report import _gap_pointer

    rows = [
        {"quantity": "alpha", "verdict": "gap (+9 %)"},
        {"quantity": "phi", "verdict": "agrees"},
    ]
    assert "taken up by measurement below" in _gap_pointer(rows, ["gaps-dir"], None)[0]
    assert _gap_pointer(rows, None, None) == []  # nothing below to point to
    assert _gap_pointer(rows[1:], ["gaps-dir"], "notes.md") == []  # no gap


def test_a_comparison_campaign_names_its_runs_not_yet_finished(tmp_path):
    """A LIGGGHTS or gap campaign still packing its bed has no result to tabulate: the document says
    which of its runs are still to come, rather than leaving an empty table unexplained."""
    from orchestrator.campaign.paper_sections import _unfinished

    doc = {
        "name": "g",
        "runs": [
            {"run_id": "a" * 16, "sweep": {"g_eff": "earth", "seed": 1}, "bed_key": "b"},
            {"run_id": "c" * 16, "sweep": {"g_eff": "mars", "seed": 1}, "bed_key": "b"},
        ],
    }
    (tmp_path / "campaign.json").write_text(json.dumps(doc))
    lines = _unfinished(tmp_path)
    assert (
        "g_eff = earth, seed = 1 (pending)" in lines[-1]
        and "g_eff = mars, seed = 1 (pending)" in lines[-1]
    )
    doc["runs"] = []
    (tmp_path / "campaign.json").write_text(json.dumps(doc))
    assert _unfinished(tmp_path) == []
