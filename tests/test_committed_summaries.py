"""The committed summaries are what `sinkdem report --table` writes from the committed tables:
a reader who recomputes docs/data/NAME/summary.json from its results.csv finds the same numbers."""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
# every committed campaign table with its summary
RECOMPUTED = sorted(
    d.name
    for d in (ROOT / "docs" / "data").iterdir()
    if (d / "results.csv").exists() and (d / "summary.json").exists()
)


def _flat(x, p=""):
    if isinstance(x, dict):
        for k, v in x.items():
            yield from _flat(v, f"{p}.{k}")
    elif isinstance(x, list):
        for i, v in enumerate(x):
            yield from _flat(v, f"{p}[{i}]")
    else:
        yield p, x


def _same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return a == b or abs(a - b) <= 1e-9 * max(abs(a), abs(b))
    return a == b


def _report(*args) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "orchestrator.cli", "report", *map(str, args)],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )


@pytest.mark.parametrize("name", RECOMPUTED)
def test_committed_summary_is_recomputed_from_its_table(tmp_path, name):
    src = ROOT / "docs" / "data" / name
    work = tmp_path / name
    shutil.copytree(src, work)
    p = _report(work, "--table")
    assert p.returncode == 0, p.stderr
    old = dict(_flat(json.loads((src / "summary.json").read_text())))
    new = dict(_flat(json.loads((work / "summary.json").read_text())))
    assert old.keys() == new.keys()
    bad = [k for k in old if not _same(old[k], new[k])]
    assert not bad, bad[:5]


def test_the_full_scale_jupiter_run_counts_as_rescaled():
    s = json.loads((ROOT / "docs/data/paper-full/summary.json").read_text())["t_sink_split"]
    assert s["n_rescaled"] == 1 and s["n_independent"] == 5
    assert s["independent"]["exponent_ci95_low"] < -0.5 < s["independent"]["exponent_ci95_high"]
    assert math.isfinite(s["independent"]["exponent"])


def test_table_mode_needs_a_table(tmp_path):
    p = _report(tmp_path, "--table")
    assert p.returncode == 2 and "results.csv" in p.stderr
    assert not (tmp_path / "summary.json").exists()


def test_add_runs_completes_a_data_table_from_a_campaign_folder(tmp_path):
    """A campaign finished in parts (the first part's folder gone with its machine): the data
    folder's table holds one run, stale; `report DATA --table --add-runs CAMPAIGN` replaces it
    with the campaign's row, appends the other in the campaign's order, and the summary counts
    both, as the campaign's own report does."""
    import pandas as pd

    camp = tmp_path / "campaign"
    shutil.copytree(ROOT / "tests/data/campaign_main_dc95f2d/out", camp)
    assert _report(camp).returncode == 0
    full = pd.read_csv(camp / "results.csv")
    assert len(full) == 2
    data = tmp_path / "data"
    data.mkdir()
    part = full.iloc[:1].copy()
    part["z_sink_m"] = 1.0  # stale: the campaign's row must replace it
    part = part.drop(columns=["refit.kappa_az_from_1cm_N_m"])  # a column the old table lacked
    part.to_csv(data / "results.csv", index=False)
    p = _report(data, "--table", "--add-runs", camp)
    assert p.returncode == 0, p.stderr
    got = pd.read_csv(data / "results.csv")
    assert list(got["run_id"]) == list(full["run_id"])
    assert list(got["z_sink_m"]) == pytest.approx(list(full["z_sink_m"]), rel=1e-12)
    assert list(got.columns)[-1] == "refit.kappa_az_from_1cm_N_m"  # new columns come last
    assert sorted(got.columns) == sorted(full.columns)
    summary = json.loads((data / "summary.json").read_text())
    assert summary["runs_with_result"] == 2
    assert summary["fit"] == json.loads((camp / "summary.json").read_text())["fit"]


def test_add_runs_refuses_what_is_not_a_campaign_folder(tmp_path):
    data = tmp_path / "data"
    shutil.copytree(ROOT / "docs/data/paper-full-replicates", data)
    before = (data / "results.csv").read_text()
    p = _report(data, "--table", "--add-runs", tmp_path / "nowhere")
    assert p.returncode == 2 and "nowhere" in p.stderr and "campaign.json" in p.stderr
    assert (data / "results.csv").read_text() == before
    p = _report(data, "--add-runs", ROOT / "tests/data/campaign_main_dc95f2d/out")
    assert p.returncode == 2 and "--table" in p.stderr


def test_the_committed_tables_are_found():
    assert {"paper-full", "paper-full-gaps", "paper-full-replicates", "mass-sweep"} <= set(
        RECOMPUTED
    )


def _one_g(name: str):
    import pandas as pd

    df = pd.read_csv(ROOT / "docs" / "data" / name / "results.csv")
    return df[(df["status"] == "ok") & ((df["g_eff_m_s2"] - 9.80665).abs() < 1e-6)]


def test_the_fast_bed_validation_table_is_recomputed_from_docs_data():
    """docs/scenes.md "Validation at full scale": the fast beds against the poured replicates at
    1 g, the table as route_lines writes it from the two committed results.csv."""
    from orchestrator.campaign.report_replicates import (
        ROUTE_BED_HEADER,
        route_bed_lines,
        route_lines,
    )

    poured, fast = _one_g("paper-full-replicates"), _one_g("paper-full-fast")
    beds = [*ROUTE_BED_HEADER, *route_bed_lines(poured, "poured"), *route_bed_lines(fast, "fast")]
    lines = route_lines(poured, fast)
    assert len(lines) >= 2 + 5 and len(beds) >= 2 + 4
    doc = (ROOT / "docs" / "scenes.md").read_text()
    head = "### Validation at full scale"
    assert doc.count(head) == 1
    section = doc.split(head)[1].split("\n#")[0]  # the tables belong to that section alone
    for table in (beds, lines):  # on a miss, the message is the table as it should read
        assert "\n".join(table) in section, "\n".join(table)
        assert doc.count("\n".join(table)) == 1


def test_route_difference_is_welch_with_two_beds_or_more():
    """route_difference against Welch's interval computed here (scipy's t), and against one more
    reference bed's interval with one bed."""
    from scipy import stats

    from orchestrator.analysis.replicates import route_difference

    ref, other = [14.89, 14.79, 14.83], [14.52, 14.60]
    d = route_difference("z", ref, other)
    vr, vo = stats.tvar(ref) / 3, stats.tvar(other) / 2
    nu = (vr + vo) ** 2 / (vr**2 / 2 + vo**2 / 1)
    assert d.diff == pytest.approx(14.56 - 14.836666666, abs=1e-8)
    assert d.diff_half == pytest.approx(stats.t.ppf(0.975, nu) * math.sqrt(vr + vo), rel=1e-12)
    one = route_difference("z", ref, other[:1])
    assert (
        one.diff_half
        == one.one_more_half
        == pytest.approx(stats.t.ppf(0.975, 2) * stats.tstd(ref) * math.sqrt(4 / 3), rel=1e-12)
    )
    assert not one.inside and math.isnan(one.sd_other)


def test_committed_linear_spring_runs_name_the_linear_spring():
    """issue 28: a run with material.tangential_model = linear_history has an effective_contact
    that names it (and its kt_linear_N_m), in every committed table."""
    import pandas as pd

    seen = 0
    for name in RECOMPUTED:
        df = pd.read_csv(ROOT / "docs" / "data" / name / "results.csv")
        col = "sweep.material.tangential_model"
        if col not in df:
            continue
        lin = df[df[col] == "linear_history"]
        for _, r in lin.iterrows():
            seen += 1
            assert "linear_history" in r["effective_contact.model"], (name, r["run_id"])
            assert r["effective_contact.kt_linear_N_m"] > 0
    assert seen >= 1


def test_free_lambda_fits_at_the_grids_ceiling_are_not_averaged():
    """issue 28: the full-scale study's table predates refit.lambda_free_at_ceiling; its three free
    fits at the grid's top (about 300 z_max = 45 m) are counted as at the ceiling, and the mean is
    that of the other three (recomputed here from results.csv)."""
    import pandas as pd

    df = pd.read_csv(ROOT / "docs" / "data" / "paper-full" / "results.csv")
    ok = df[df["status"] == "ok"]
    lam = ok["refit.lambda_free_m"].dropna()
    top = 300 * ok.loc[lam.index, "z_max_m"]
    numbers = lam[lam < 0.9 * top]
    assert len(lam) == 6 and len(numbers) == 3
    s = json.loads((ROOT / "docs/data/paper-full/summary.json").read_text())
    (entry,) = s["sinking"]["lambda_by_container"]
    assert entry["n_at_ceiling"] == 3
    assert entry["lambda_free_mean_m"] == pytest.approx(numbers.mean(), rel=1e-12)
