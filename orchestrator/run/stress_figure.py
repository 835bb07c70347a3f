"""The figure of one or more stress profiles before release (stress_profile.png, `sinkdem stress`):
left, the vertical stress against depth (core, band next to the wall, the section's mean from the
wall's load, the hydrostatic weight of the core, the Janssen fit of the core); right, the wall's
shear and normal load per unit area. Depth increases downward. matplotlib, Agg.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np
import pandas as pd


def _janssen_curve(summary: dict, depth_m: np.ndarray, g_m_s2: float) -> np.ndarray | None:
    fit = summary.get("janssen_core")
    if not fit:
        return None
    from orchestrator.analysis.bed_stress import _janssen_shape

    return fit["rho_bulk_kg_m3"] * g_m_s2 * _janssen_shape(fit["c_per_m"], depth_m)


def _label(name: str, summary: dict) -> str:
    fit = summary.get("janssen_core") or {}
    lam = fit.get("lambda_m")
    lam_txt = "inf" if lam is None else f"{lam * 100:.3g} cm"
    share = summary.get("side_over_weight", float("nan")) * 100
    return f"{name}: walls carry {share:.0f} % of the weight, lambda_J {lam_txt}"


def plot_stress_profiles(
    profiles: Sequence[tuple[str, pd.DataFrame, dict]],
    path: Path,
    g_m_s2: float | None = None,
    dpi: int = 130,
) -> Path:
    """One figure of every (label, profile table, summary); returns the PNG path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, aw) = plt.subplots(1, 2, figsize=(11, 5.2), sharey=True)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, (name, t, summ) in enumerate(profiles):
        c = colors[i % len(colors)]
        d = t["depth_m"].to_numpy() * 100
        ax.plot(t["sigma_zz_core_Pa"], d, "o-", color=c, ms=3, label=_label(name, summ))
        ax.plot(t["sigma_zz_band_Pa"], d, "s--", color=c, ms=2, lw=0.8)
        ax.plot(t["sigma_section_Pa"], d, "-.", color=c, lw=0.8)
        ax.plot(t["sigma_hydro_core_Pa"], d, ":", color=c, lw=1.2)
        g = g_m_s2 or summ.get("g_m_s2")
        curve = _janssen_curve(summ, t["depth_m"].to_numpy(), g) if g else None
        if curve is not None:
            ax.plot(curve, d, "-", color=c, lw=0.6, alpha=0.6)
        aw.plot(t["tau_wall_Pa"], d, "o-", color=c, ms=3, label=f"{name}: shear tau_w")
        aw.plot(
            t["sigma_wall_Pa"], d, "s--", color=c, ms=2, lw=0.8, label=f"{name}: normal sigma_w"
        )
    ax.set_xlabel("vertical stress sigma_zz [Pa]")
    ax.set_ylabel("depth below the mean surface [cm]")
    ax.set_title(
        "o core (r < R_c/2)   s-- band at the wall   -. section (wall balance)   : hydrostatic",
        fontsize=8,
    )
    aw.axvline(0.0, color="0.6", lw=0.6)
    aw.set_xlabel("wall load per unit area [Pa] (shear > 0: the wall holds the bed up)")
    ax.invert_yaxis()
    ax.legend(fontsize=7, loc="lower left")
    aw.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path
