"""The bed-to-bed error bar (analysis/replicates.py) against statistics computed independently
(the standard library's stdev, scipy's t), the paired equivalence test on beds with known trends,
and the report section of a synthetic replicate campaign folder."""

from __future__ import annotations

import json
import math
import statistics

import numpy as np
import pandas as pd
import pytest
from scipy import stats as sst

from orchestrator.analysis.replicates import bed_spread, paired_equivalence, replicate_summary
from orchestrator.core.errors import FitError

G_EARTH, G_MOON = 9.80665, 1.62


def _table(z_by_bed_g: dict[tuple[str, float], float], kappa_per_g: float = 0.45) -> pd.DataFrame:
    rows = []
    for i, ((bed, g), z) in enumerate(z_by_bed_g.items()):
        rows.append(
            {
                "bed_key": bed,
                "seed": int(bed[-1]),
                "g_eff_m_s2": g,
                "z_sink_m": z,
                "t_sink_s": 0.9 / math.sqrt(g),
                "v_max_m_s": 0.1 * math.sqrt(g),
                "kappa_N_m": kappa_per_g * g * (1 + 0.01 * i),
                "status": "ok",
            }
        )
    return pd.DataFrame(rows)


def test_bed_spread_matches_an_independent_computation():
    z = {
        ("bed1", G_EARTH): 0.150,
        ("bed2", G_EARTH): 0.147,
        ("bed3", G_EARTH): 0.156,
        ("bed1", G_MOON): 0.152,
        ("bed2", G_MOON): 0.146,
    }
    sp = bed_spread(_table(z))["z_sink_m"]
    earth = next(s for s in sp["by_g"] if s["g_eff_m_s2"] == G_EARTH)
    ze = [0.150, 0.147, 0.156]
    assert earth["n_beds"] == 3
    assert earth["sd"] == pytest.approx(statistics.stdev(ze), rel=1e-12)
    half = sst.t.ppf(0.975, 2) * statistics.stdev(ze) / math.sqrt(3)
    assert earth["ci95_low"] == pytest.approx(statistics.mean(ze) - half, rel=1e-12)
    zm = [0.152, 0.146]
    pooled = math.sqrt((2 * statistics.variance(ze) + statistics.variance(zm)) / 3)
    assert sp["pooled_sd"] == pytest.approx(pooled, rel=1e-12) and sp["pooled_dof"] == 3


def test_alpha_over_beds_is_the_spread_of_each_beds_mean():
    z = {(b, g): 0.15 for b in ("bed1", "bed2", "bed3") for g in (G_EARTH, G_MOON)}
    t = _table(z)
    per_bed = (t["kappa_N_m"] / t["g_eff_m_s2"]).groupby(t["bed_key"]).mean().to_numpy()
    ob = bed_spread(t)["alpha_N_s2_m2"]["over_beds"]
    assert ob["n_beds"] == 3 and ob["mean"] == pytest.approx(per_bed.mean(), rel=1e-12)
    assert ob["sd"] == pytest.approx(statistics.stdev(per_bed), rel=1e-12)


def _beds_with_trend(trend_per_decade: float, offsets=(-0.06, 0.0, 0.05), noise=0.002, seed=3):
    """Beds whose z_sink differs by a bed offset (6 %) and follows a known trend in g."""
    rng = np.random.default_rng(seed)
    dec = math.log10(G_EARTH / G_MOON)
    z = {}
    for i, off in enumerate(offsets):
        for g in (G_MOON, G_EARTH):
            x = math.log10(g / G_MOON) / dec
            z[(f"bed{i + 1}", g)] = 0.15 * math.exp(
                off + trend_per_decade * dec * x + noise * rng.standard_normal()
            )
    return _table(z)


def test_paired_equivalence_sees_through_the_bed_offset():
    flat = paired_equivalence(_beds_with_trend(0.0))
    assert flat.verdict == "passed" and flat.n_beds == 3
    assert abs(flat.slope_rel_per_decade) < 0.02
    steep = paired_equivalence(_beds_with_trend(0.30))
    assert steep.verdict == "failed"
    assert steep.slope_rel_per_decade == pytest.approx(0.30, abs=0.02)


def test_paired_equivalence_needs_two_beds_at_two_gravities():
    z = {("bed1", G_EARTH): 0.15, ("bed1", G_MOON): 0.15, ("bed2", G_EARTH): 0.15}
    with pytest.raises(FitError, match="1 bed"):
        paired_equivalence(_table(z))


def test_one_bed_per_gravity_is_no_replicate_campaign():
    z = {("bed1", G_EARTH): 0.15, ("bed2", G_MOON): 0.15}
    assert replicate_summary(_table(z)) is None


def test_beds_of_different_scenes_are_not_replicates():
    """A one-knob campaign (a bed per packing fraction, one seed) has no replicates; a sweep
    over seeds and a knob has one set of replicates per value of the knob."""
    t = _table({(f"bed{i}", G_EARTH): 0.15 for i in (1, 2, 3)})
    t["seed"] = 1
    t["sweep.container.packing_fraction"] = [0.58, 0.60, 0.62]
    assert replicate_summary(t) is None
    t2 = _beds_with_trend(0.0)
    t2["sweep.seed"] = t2["seed"]
    both = pd.concat(
        [
            t2.assign(**{"sweep.material.wall_friction": mu}, bed_key=t2["bed_key"] + f"-{mu}")
            for mu in (0.0, 0.5)
        ],
        ignore_index=True,
    )
    reps = replicate_summary(both)
    assert [r["scene"] for r in reps] == [
        "material.wall_friction = 0.0",
        "material.wall_friction = 0.5",
    ]
    assert all(r["n_beds"] == 3 for r in reps)


def _write_campaign(cdir, table: pd.DataFrame):
    runs = []
    for i, r in table.iterrows():
        rid = f"run{i:02d}"
        rd = cdir / "runs" / rid
        rd.mkdir(parents=True)
        res = dict(r) | {
            "spec_hash": rid,
            "backend": "lammps",
            "run_dir": f"runs/{rid}",
            "intruder_mass_kg": 0.0283,
            "lambda_m": 0.15,
            "wall_s": 1.0,
            "particle_steps": 1.0,
            "engine_version": "synthetic",
        }
        (rd / "result.json").write_text(json.dumps(res))
        runs.append(
            {
                "run_id": rid,
                "sweep": {"g_eff": r["g_eff_m_s2"], "seed": int(r["seed"])},
                "bed_key": r["bed_key"],
            }
        )
    (cdir / "campaign.json").write_text(
        json.dumps({"name": "replicates", "scene": "synthetic", "backend": "lammps", "runs": runs})
    )


def test_replicate_campaign_summary_and_report(tmp_path):
    from orchestrator.campaign.report import write_report
    from orchestrator.campaign.results import write_results

    _write_campaign(tmp_path, _beds_with_trend(0.0))
    df, summary = write_results(tmp_path)
    (rep,) = summary["replicates"]
    assert rep["n_beds"] == 3
    assert rep["z_sink_equivalence_paired"]["verdict"] == "passed"
    earth = next(s for s in rep["spread"]["z_sink_m"]["by_g"] if s["g_eff_m_s2"] == G_EARTH)
    ze = df[df["g_eff_m_s2"] == G_EARTH]["z_sink_m"].to_list()
    assert earth["sd"] == pytest.approx(statistics.stdev(ze), rel=1e-9)
    text = write_report(tmp_path, df, summary).read_text()
    assert "## Bed to bed (replicates)" in text and "paired TOST" in text
    assert text.count("| bed") >= 6


def test_the_depth_below_the_surface_gets_its_own_paired_test():
    """Released higher above the surface at low g, the beds sink deeper from release while the
    depth below the surface stays flat: each test sees its own depth."""
    t = _beds_with_trend(-0.30)  # from release: deeper at low g by 30 % per decade
    t["z_sink_surface_m"] = _beds_with_trend(0.0)["z_sink_m"]
    t["sweep.seed"] = t["seed"]
    (rep,) = replicate_summary(t)
    assert rep["z_sink_equivalence_paired"]["verdict"] == "failed"
    surface = rep["z_sink_surface_equivalence_paired"]
    assert surface["verdict"] == "passed" and surface["quantity"] == "z_sink_surface_m"
    assert surface["slope_rel_per_decade"] == pytest.approx(
        paired_equivalence(t, "z_sink_surface_m").slope_rel_per_decade
    )
    assert (
        "z_sink_surface_equivalence_paired"
        not in replicate_summary(t.drop(columns=["z_sink_surface_m"]))[0]
    )
