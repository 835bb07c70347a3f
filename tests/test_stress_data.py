"""The full-scale stress profiles in docs/data/paper-full-stress (issue 28, item 4): the summary
that `sinkdem stress --json` wrote is what its committed profile tables give (the ratios over the
inner bins and the Janssen fits, recomputed here with analysis/bed_stress.py's fit), and the
numbers the documents quote are that summary's."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from orchestrator.analysis.bed_stress import fit_janssen

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "docs" / "data" / "paper-full-stress"
PROFILES = json.loads((DATA / "stress.json").read_text())


def _table(label: str) -> pd.DataFrame:
    return pd.read_csv(DATA / f"{label.replace(' ', '-')}.csv")


def _ratio(table: pd.DataFrame, num: str, den: str) -> float:
    return float(np.nansum(table[num]) / np.nansum(table[den]))


@pytest.mark.parametrize("prof", PROFILES, ids=[p["label"] for p in PROFILES])
def test_summary_is_what_its_profile_table_gives(prof):
    t = _table(prof["label"])
    mid = t.iloc[1:-1]  # the bins between the first and the last, as bed_stress_profile takes
    assert mid["rho_core_kg_m3"].mean() == pytest.approx(prof["rho_bulk_core_kg_m3"], rel=1e-6)
    for key, num, den in (
        ("hydrostatic_ratio_core", "sigma_zz_core_Pa", "sigma_hydro_core_Pa"),
        ("stress_balance_ratio", "sigma_zz_section_Pa", "sigma_section_Pa"),
        ("K_wall", "sigma_wall_Pa", "sigma_zz_band_Pa"),
        ("mu_wall_mobilized", "tau_wall_Pa", "sigma_wall_Pa"),
    ):
        assert _ratio(mid, num, den) == pytest.approx(prof[key], rel=1e-5), key
    for name, col, rho in (
        ("core", "sigma_zz_core_Pa", prof["rho_bulk_core_kg_m3"]),
        ("section", "sigma_section_Pa", prof["rho_bulk_section_kg_m3"]),
    ):
        fit = fit_janssen(
            mid["depth_m"].to_numpy(),
            mid[col].to_numpy(),
            rho,
            prof["g_m_s2"],
            prof["container_radius_m"],
            prof["wall_friction"],
        )
        assert fit.c_per_m == pytest.approx(prof[f"janssen_{name}"]["c_per_m"], rel=1e-4), name


def test_the_loads_balance_the_weight():
    """floor + side = weight + the net force left on the beads (both runs, to the N printed)."""
    for p in PROFILES:
        assert p["floor_N"] + p["side_N"] == pytest.approx(p["weight_N"] + p["net_force_N"])
        assert p["beads"] == 175440


def _lambda_cell(fit: dict) -> str:
    lam = fit["lambda_m"]
    if fit["c_per_m"] < 0:
        return f"{lam * 100:.1f} cm (c < 0)"
    return f"{lam * 100:.1f} cm (K {fit['K']:.2f})"


def stress_table(profiles: list[dict]) -> list[str]:
    """docs/release.md's full-scale table, one row per state, from stress.json."""
    lines = [
        "| bed seed 3, 1 g | floor / weight | wall / weight | core sigma_zz / hydrostatic "
        "| K_wall | mu mobilized | Janssen lambda_J (section) | Janssen lambda_J (core) "
        "| core packing (centres / volume) |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for p in profiles:
        lines.append(
            f"| {p['label']} | {p['floor_over_weight']:.2f} | {p['side_over_weight']:.2f} "
            f"| {p['hydrostatic_ratio_core']:.2f} | {p['K_wall']:.2f} "
            f"| {p['mu_wall_mobilized']:.2f} | {_lambda_cell(p['janssen_section'])} "
            f"| {_lambda_cell(p['janssen_core'])} "
            f"| {p['packing_centres']:.4f} / {p['packing_volume']:.4f} |"
        )
    return lines


def test_release_md_table_is_stress_json():
    doc = (ROOT / "docs" / "release.md").read_text()
    block = doc.split("<!-- stress-table begin -->\n")[1].split("<!-- stress-table end -->")[0]
    assert block.strip().splitlines() == stress_table(PROFILES), "\n".join(stress_table(PROFILES))


TWIN = "35082555fe27004a"  # the replicates' seed-3 1 g run: released touching, bed as released


def _replicates_at_1g() -> tuple[pd.DataFrame, pd.Series]:
    """The three replicate beds' 1 g runs, and the seed-3 twin among them."""
    rep = pd.read_csv(ROOT / "docs/data/paper-full-replicates/results.csv")
    earth = rep[(rep["g_eff_m_s2"] == 9.80665) & (rep["status"] == "ok")]
    assert earth["bed_key"].nunique() == 3
    return earth, earth[earth["run_id"] == TWIN].iloc[0]


def _assert_rows_against_twin(doc: str, other: pd.Series, rows) -> None:
    """Each `| name | twin | other | difference | +- one more bed |` row is in doc: the interval
    for one run on one more bed from the three replicate beds at 1 g, t(0.975, 2) sd
    sqrt(1 + 1/3)."""
    from scipy import stats

    earth, plain = _replicates_at_1g()
    assert other["bed_key"] == plain["bed_key"]
    t = stats.t.ppf(0.975, 2) * (1 + 1 / 3) ** 0.5
    for name, col, scale, fmt in rows:
        a, b = plain[col] * scale, other[col] * scale
        half = t * earth[col].std() * scale
        dfmt = fmt.replace(".", "+.")
        row = f"| {name} | {a:{fmt}} | {b:{fmt}} | {b - a:{dfmt}} | +- {half:{fmt}} |"
        assert row in doc, row


def test_the_sink_table_is_the_two_runs_against_the_replicates_spread():
    """docs/release.md's table of the 1 g sink into each state: the twin against the
    walls-loaded run, judged by the replicates' spread; the packing carry of the text."""
    loaded = pd.read_csv(DATA / "results.csv").iloc[0]
    assert loaded["run_id"] == "68ac7e0812d833b1"
    doc = (ROOT / "docs" / "release.md").read_text()
    _assert_rows_against_twin(
        doc,
        loaded,
        (
            ("z_sink from release [cm]", "z_sink_m", 100, ".2f"),
            ("z_sink below the local surface [cm]", "z_sink_surface_m", 100, ".2f"),
            ("t_sink [s]", "t_sink_s", 1, ".3f"),
            ("v_max [m/s]", "v_max_m_s", 1, ".3f"),
            ("kappa, a(z), lambda = 0.15 m [N/m]", "kappa_N_m", 1, ".2f"),
        ),
    )
    _, plain = _replicates_at_1g()
    for name, col in (
        ("kappa, a(z) from 1 cm to 0.8 z_sink [N/m]", "refit.kappa_az_from_1cm_N_m"),
        ("kappa, energy form [N/m]", "kappa_energy_N_m"),
    ):
        a, b = plain[col], loaded[col]
        assert f"| {name} | {a:.2f} | {b:.2f} | {b - a:+.2f} | |" in doc, name
    assert plain["refit.lambda_free_at_ceiling"] and loaded["refit.lambda_free_at_ceiling"]
    profiles = {p["label"]: p for p in PROFILES}
    loosening = (
        profiles["as released"]["packing_centres"] - profiles["walls loaded"]["packing_centres"]
    )
    assert f"loosens the core by\n  {loosening:.4f} by centres" in doc
    assert f"that is about {loosening * 210:.2f} cm: an estimate" in doc


def test_the_surface_release_table_is_its_run_against_the_touching_release():
    """docs/release.md's table of the release at the surface (issue 28, item 6): its run in
    docs/data/paper-full-surface-seed3 against the twin, same bed."""
    surf = pd.read_csv(ROOT / "docs/data/paper-full-surface-seed3/results.csv").iloc[0]
    assert surf["release_offset_m"] == 0.0
    _assert_rows_against_twin(
        (ROOT / "docs" / "release.md").read_text(),
        surf,
        (
            ("z_sink below the local surface [cm]", "z_sink_surface_m", 100, ".2f"),
            ("z_sink from release [cm]", "z_sink_m", 100, ".2f"),
            ("v_max [m/s]", "v_max_m_s", 1, ".3f"),
            ("kappa, a(z), lambda = 0.15 m [N/m]", "kappa_N_m", 1, ".2f"),
        ),
    )
