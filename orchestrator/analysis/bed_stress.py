"""The bed's stress state before release: vertical stress against depth, the wall's load, Janssen.

Input: one snapshot of every bead (output.stress_profile, release_stress.j2): position, mass,
total force f, the stress x volume s_ab of compute stress/atom (pair contacts; LAMMPS's sign,
compression negative) and the bead's wall contact (force F on the bead, contact point). Depth
d = h - z below the bed's mean surface h (the beads' top envelope over the whole cross-section,
analysis/surface.py), in horizontal bins of width w (default 4 r). SI units; stresses positive in
compression.

- Vertical stress in a region of a bin (the core rho < f_c R_c, the band R_c - b < rho < R_c next
  to the wall): sigma_zz = -sum_i s_zz,i / V, V the region's volume in the bin; the radial stress
  of the band sigma_rr = -sum_i (x^2 s_xx + y^2 s_yy + 2 x y s_xy)_i / (rho_i^2 V).
- Hydrostatic reference of the core: sigma_h(d) = g M_core(< d) / (pi (f_c R_c)^2), the weight per
  unit area of the core's beads above d (rho_bulk g d for a uniform bed).
- The wall's load per unit area: tau_w = sum F_z / (2 pi R_c w) (shear; positive: the wall holds
  the beads up) and sigma_w = -sum F.rho_hat / (2 pi R_c w) (normal), over the beads whose contact
  is the side's; the floor's load F_floor = sum F_z of the floor contacts. A bead touching both
  keeps only the floor's (fix wall/gran/region stores the last contact), so the side's whole
  vertical load is taken from the force balance: F_walls = sum_i f_z,i + W (pair forces cancel in
  the sum; W = M g), F_side = F_walls - F_floor, and what the stored side contacts miss is
  `side_corner_N`.
- The section's mean vertical stress from the wall alone: sigma_sec(d) = (W(< d) - F_side(< d)) /
  (pi R_c^2), the force balance of the layer above d. The same from stress/atom over the whole
  section must agree with it (stress_balance_ratio, ~1: the side contacts add nothing to sigma_zz).
- Janssen: sigma(d) = rho_b g lambda (1 - exp(-d / lambda)), fitted with rho_b fixed (the
  measured bulk density) in c = 1 / lambda, which may be negative (the walls push the bed down:
  the profile grows faster than hydrostatic) or zero (hydrostatic); K = R_c c / (2 mu_w), that is
  lambda = R_c / (2 mu_w K). Fitted on the core's sigma_zz and on sigma_sec, over the bins between
  the first and the last.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from orchestrator.analysis.surface import envelope_mean_m

CORE_FRACTION = 0.5  # the core: rho < 0.5 R_c
BAND_RADII = 4.0  # the band next to the wall: R_c - 4 r < rho < R_c
BIN_RADII = 4.0  # bin width 4 r
FLOOR_CONTACT_RADII = 0.5  # a wall contact point below 0.5 r is the floor's
COLUMNS = (
    "x",
    "y",
    "z",
    "mass",
    "fz",
    "s_xx",
    "s_yy",
    "s_zz",
    "s_xy",
    "s_xz",
    "s_yz",
    "wall_flag",
    "wall_fx",
    "wall_fy",
    "wall_fz",
    "wall_cz",
)


@dataclass(frozen=True)
class JanssenFit:
    """sigma(d) = rho_b g lambda (1 - exp(-d/lambda)) fitted in c = 1/lambda [1/m]."""

    c_per_m: float
    c_se_per_m: float
    lambda_m: float | None  # 1/c; None when c = 0 (hydrostatic)
    K: float | None  # R_c c / (2 mu_w); None without wall friction
    rho_bulk_kg_m3: float
    n_bins: int
    rms_residual_Pa: float

    def to_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


@dataclass
class StressProfile:
    """The profile table (one row per depth bin) and its summary (loads, Janssen fits, ratios)."""

    table: pd.DataFrame
    summary: dict[str, Any] = field(default_factory=dict)


def _janssen_shape(c: float, d: np.ndarray) -> np.ndarray:
    """(1 - exp(-c d)) / c [m], and d at c = 0 (its limit)."""
    cd = c * d
    exact = -np.expm1(-cd) / np.where(c == 0.0, 1.0, c)
    return np.where(np.abs(cd) > 1e-9, exact, d * (1 - cd / 2))


def fit_janssen(
    depth_m: np.ndarray,
    sigma_Pa: np.ndarray,
    rho_bulk_kg_m3: float,
    g_m_s2: float,
    container_radius_m: float,
    wall_friction: float,
) -> JanssenFit | None:
    """Least squares of sigma = rho_b g (1 - exp(-c d)) / c in c (rho_b fixed); None with fewer
    than 3 bins."""
    from scipy.optimize import least_squares

    ok = np.isfinite(depth_m) & np.isfinite(sigma_Pa)
    d, s = np.asarray(depth_m, float)[ok], np.asarray(sigma_Pa, float)[ok]
    if d.size < 3 or not (rho_bulk_kg_m3 > 0 and d.max() > 0):
        return None
    a = rho_bulk_kg_m3 * g_m_s2
    c_max = 50.0 / d.max()
    res = least_squares(
        lambda p: a * _janssen_shape(p[0], d) - s, x0=[0.0], bounds=([-c_max], [c_max])
    )
    c = float(res.x[0])
    resid = res.fun
    dof = max(d.size - 1, 1)
    jtj = float(res.jac[:, 0] @ res.jac[:, 0])
    se = math.sqrt(float(resid @ resid) / dof / jtj) if jtj > 0 else math.inf
    lam = 1.0 / c if c != 0.0 else None
    K = container_radius_m * c / (2.0 * wall_friction) if wall_friction > 0 else None
    return JanssenFit(
        c, se, lam, K, float(rho_bulk_kg_m3), int(d.size), math.sqrt(float(resid @ resid) / d.size)
    )


def _bins(depth: np.ndarray, surface_m: float, width_m: float) -> np.ndarray:
    """Bin index of each depth (beads above the mean surface in the first, -1 below the last)."""
    n = max(int(surface_m // width_m), 1)
    k = np.floor(np.clip(depth, 0.0, None) / width_m).astype(int)
    return np.where(k < n, k, -1), n


def _per_bin(values: np.ndarray, k: np.ndarray, mask: np.ndarray, n: int) -> np.ndarray:
    sel = mask & (k >= 0)
    return np.bincount(k[sel], weights=values[sel], minlength=n)[:n]


def _profile_table(
    b: pd.DataFrame, rc: float, r: float, g: float, h: float, w: float
) -> pd.DataFrame:
    """Per bin: stresses in the core and the band, the hydrostatic reference, the wall's loads."""
    x, y, z = (b[c].to_numpy(float) for c in ("x", "y", "z"))
    rho = np.hypot(x, y)
    k, n = _bins(h - z, h, w)
    rcore, rband = CORE_FRACTION * rc, rc - BAND_RADII * r
    core, band = rho < rcore, rho > rband
    v_core, v_band = math.pi * rcore**2 * w, math.pi * (rc**2 - rband**2) * w
    safe = np.where(rho > 0, rho, 1.0)  # a bead on the axis has no radial terms
    col = {c: b[c].to_numpy(float) for c in COLUMNS}
    s_rr = (x * x * col["s_xx"] + y * y * col["s_yy"] + 2 * x * y * col["s_xy"]) / safe**2
    side = (col["wall_flag"] > 0.5) & (col["wall_cz"] > FLOOR_CONTACT_RADII * r)
    f_out = (x * col["wall_fx"] + y * col["wall_fy"]) / safe
    area_w = 2 * math.pi * rc * w
    m = b["mass"].to_numpy(float)
    top = (np.arange(n) + 0.5) * w
    depth = h - z
    m_core_above = np.array([m[core & (depth < d)].sum() for d in top])
    w_above = np.array([m[depth < d].sum() * g for d in top])
    fz_side = col["wall_fz"] * side
    side_above = np.array([fz_side[depth < d].sum() for d in top])
    a_sec = math.pi * rc**2
    return pd.DataFrame(
        {
            "depth_m": top,
            "sigma_zz_core_Pa": -_per_bin(col["s_zz"], k, core, n) / v_core,
            "sigma_zz_band_Pa": -_per_bin(col["s_zz"], k, band, n) / v_band,
            "sigma_rr_band_Pa": -_per_bin(s_rr, k, band, n) / v_band,
            "sigma_zz_section_Pa": -_per_bin(col["s_zz"], k, np.ones_like(core), n) / (a_sec * w),
            "sigma_hydro_core_Pa": g * m_core_above / (math.pi * rcore**2),
            "sigma_section_Pa": (w_above - side_above) / a_sec,
            "rho_core_kg_m3": _per_bin(m, k, core, n) / v_core,
            "tau_wall_Pa": _per_bin(col["wall_fz"], k, side, n) / area_w,
            "sigma_wall_Pa": -_per_bin(f_out, k, side, n) / area_w,
            "wall_contacts": _per_bin(np.ones_like(x), k, side, n).astype(int),
        }
    )


def _loads(b: pd.DataFrame, r: float, g: float) -> dict[str, float]:
    """Weight, the walls' whole vertical load from the force balance, the floor's, the side's."""
    flag = b["wall_flag"].to_numpy(float) > 0.5
    floor = flag & (b["wall_cz"].to_numpy(float) <= FLOOR_CONTACT_RADII * r)
    side = flag & ~floor
    weight = float(b["mass"].sum() * g)
    walls = float(b["fz"].sum()) + weight
    floor_n = float(b["wall_fz"].to_numpy(float)[floor].sum())
    side_stored = float(b["wall_fz"].to_numpy(float)[side].sum())
    return {
        "weight_N": weight,
        "walls_vertical_N": walls,
        "floor_N": floor_n,
        "side_N": walls - floor_n,
        "side_stored_N": side_stored,
        "side_corner_N": walls - floor_n - side_stored,
        "net_force_N": float(b["fz"].sum()),
        "floor_over_weight": floor_n / weight,
        "side_over_weight": (walls - floor_n) / weight,
    }


def _ratio(num: np.ndarray, den: np.ndarray) -> float | None:
    s = float(np.nansum(den))
    return float(np.nansum(num)) / s if s != 0 else None


def bed_stress_profile(
    beads: pd.DataFrame,
    *,
    bead_radius_m: float,
    container_radius_m: float,
    g_m_s2: float,
    wall_friction: float,
    bin_m: float | None = None,
) -> StressProfile:
    """The profile and summary of one snapshot (module docstring); `beads` has the COLUMNS."""
    missing = [c for c in COLUMNS if c not in beads]
    if missing:
        raise ValueError(f"bed stress snapshot lacks column(s) {', '.join(missing)}")
    r, rc, g = bead_radius_m, container_radius_m, g_m_s2
    w = bin_m if bin_m is not None else BIN_RADII * r
    h, _ = envelope_mean_m(beads[["x", "y", "z"]].to_numpy(float), r, rc - r)
    t = _profile_table(beads, rc, r, g, h, w)
    mid = t.iloc[1:-1] if len(t) > 3 else t
    rho_core = float(mid["rho_core_kg_m3"].mean())
    rho_sec = float(beads["mass"].sum() / (math.pi * rc**2 * h))
    fits = {
        name: fit_janssen(mid["depth_m"].to_numpy(), mid[c].to_numpy(), rho, g, rc, wall_friction)
        for name, c, rho in (
            ("core", "sigma_zz_core_Pa", rho_core),
            ("section", "sigma_section_Pa", rho_sec),
        )
    }
    summary = {
        "g_m_s2": g,
        "surface_m": h,
        "bin_m": w,
        "core_radius_m": CORE_FRACTION * rc,
        "band_width_m": BAND_RADII * r,
        "container_radius_m": rc,
        "wall_friction": wall_friction,
        "beads": int(len(beads)),
        **_loads(beads, r, g),
        "rho_bulk_core_kg_m3": rho_core,
        "rho_bulk_section_kg_m3": rho_sec,
        "hydrostatic_ratio_core": _ratio(mid["sigma_zz_core_Pa"], mid["sigma_hydro_core_Pa"]),
        "stress_balance_ratio": _ratio(mid["sigma_zz_section_Pa"], mid["sigma_section_Pa"]),
        "K_wall": _ratio(mid["sigma_wall_Pa"], mid["sigma_zz_band_Pa"]),
        "K_band": _ratio(mid["sigma_rr_band_Pa"], mid["sigma_zz_band_Pa"]),
        "mu_wall_mobilized": _ratio(mid["tau_wall_Pa"], mid["sigma_wall_Pa"]),
    }
    for name, fit in fits.items():
        summary[f"janssen_{name}"] = fit.to_dict() if fit else None
    return StressProfile(t, summary)
