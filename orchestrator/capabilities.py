"""Which contact parameters each engine can honour, and warnings when a scene asks for more.

LAMMPS `pair_style granular` (hertz/material + mindlin + coeff_restitution) sets every
parameter of the paper's model. LIGGGHTS 3.8 `gran model hertz tangential history` derives
the tangential stiffness and damping from Young's modulus and Poisson's ratio
(kt/kn = 3(1 - nu)/(2 - nu), gamma_t/gamma_n = sqrt(kt/kn)), so the paper's kt/kn = 2/7 and
gamma_t/gamma_n = 0.1 cannot be set there; a run records what it really used in
result.json["effective_contact"].
"""
from __future__ import annotations

import math

from . import spec as S

HONOURS = {
    "lammps": {"youngs_modulus_Pa", "poisson_ratio", "restitution", "friction", "kt_over_kn",
               "gammat_over_gamman", "rolling_friction"},
    "liggghts": {"youngs_modulus_Pa", "poisson_ratio", "restitution", "friction", "rolling_friction"},
}
LIGGGHTS_MIN_E_PA = 5e6  # below this LIGGGHTS (SI) refuses E unless `soft_particles yes`


def liggghts_ratios(poisson_ratio: float) -> tuple[float, float]:
    """(kt/kn, gamma_t/gamma_n) that LIGGGHTS's hertz model implies for one material."""
    kt_kn = 3.0 * (1.0 - poisson_ratio) / (2.0 - poisson_ratio)
    return kt_kn, math.sqrt(kt_kn)


def engine_warnings(scene: S.Scene, backend: str) -> list[str]:
    """What the chosen engine cannot do of what the scene asks."""
    out = []
    m = scene.material
    if backend == "liggghts":
        kt_kn, gt_gn = liggghts_ratios(m.poisson_ratio)
        if not math.isclose(m.kt_over_kn, kt_kn, rel_tol=1e-6):
            out.append(f"material.kt_over_kn = {m.kt_over_kn:.4g} cannot be set on LIGGGHTS (hertz model): "
                       f"it uses kt/kn = 3(1-nu)/(2-nu) = {kt_kn:.4g} for nu = {m.poisson_ratio:g}")
        if not math.isclose(m.gammat_over_gamman, gt_gn, rel_tol=1e-6):
            out.append(f"material.gammat_over_gamman = {m.gammat_over_gamman:.4g} cannot be set on LIGGGHTS: "
                       f"it uses gamma_t/gamma_n = sqrt(kt/kn) = {gt_gn:.4g}")
        if scene.numerics.pair_variant != "granular":
            out.append("numerics.pair_variant applies to LAMMPS only; LIGGGHTS uses gran model hertz")
        if S.youngs_modulus_used_Pa(scene) < LIGGGHTS_MIN_E_PA:
            out.append(f"Young's modulus {S.youngs_modulus_used_Pa(scene):.3g} Pa is below LIGGGHTS's "
                       f"{LIGGGHTS_MIN_E_PA:.0e} Pa floor: the deck sets soft_particles yes")
    elif backend == "lammps" and scene.numerics.pair_variant == "gran_hertz_history":
        out.append("numerics.pair_variant = gran_hertz_history: damping ~ delta^1/2, so the restitution "
                   "depends on impact speed (the paper's constant-restitution model is pair granular)")
    return out
