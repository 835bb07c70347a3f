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
