"""Which contact parameters each engine can honour, and warnings when a scene asks for more.

LAMMPS `pair_style granular` (hertz/material + mindlin + coeff_restitution) sets every
parameter of the paper's model. LIGGGHTS 3.8 `gran model hertz tangential history` derives
the tangential stiffness and damping from Young's modulus and Poisson's ratio
(kt/kn = 8 G*/(4/3 Y*) = 3(1 - nu)/(2 - nu); gamma_t/gamma_n = sqrt(S_t/S_n) = sqrt(8 G*/(2 Y*))
= sqrt(2(1 - nu)/(2 - nu)) = sqrt(2/3 kt/kn), normal_model_hertz.h), so the paper's kt/kn = 2/7 and
gamma_t/gamma_n = 0.1 cannot be set there; a run records what it really used in
result.json["effective_contact"].
"""
from __future__ import annotations

import math

from orchestrator import scene as S

HONOURS = {
    "lammps": {"youngs_modulus_Pa", "poisson_ratio", "restitution", "friction", "kt_over_kn",
               "gammat_over_gamman", "rolling_friction"},
    "liggghts": {"youngs_modulus_Pa", "poisson_ratio", "restitution", "friction", "rolling_friction"},
}
LIGGGHTS_MIN_E_PA = 5e6  # below this LIGGGHTS (SI) refuses E unless `soft_particles yes`
LIGGGHTS_MAX_E_PA = 1e9  # above this LIGGGHTS (SI) refuses E unless `hard_particles yes`
LIGGGHTS_DAMPED_DT_MAX = 0.15  # dt / T_R above which LIGGGHTS's tangential damping keeps frictional beds
#                                moving (measured: 0.3 never settles, 0.15 settles; docs/liggghts.md)


def liggghts_ratios(poisson_ratio: float) -> tuple[float, float]:
    """(kt/kn, gamma_t/gamma_n) that LIGGGHTS's hertz model implies for one material.

    LIGGGHTS 3.8 normal_model_hertz.h: kn = 4/3 Y* sqrt(R* d), kt = S_t = 8 G* sqrt(R* d),
    S_n = 2 Y* sqrt(R* d), gamma_{n,t} = 2 sqrt(5/6) |beta| sqrt(S_{n,t} m*); for one material
    Y* = E / (2(1 - nu^2)), G* = E / (4 (2 - nu)(1 + nu)) (global_properties.cpp). The damping
    ratio is sqrt(S_t / S_n) = sqrt(2/3 kt/kn), not sqrt(kt/kn).
    """
    return S.liggghts_tangential_ratios(poisson_ratio)


def liggghts_tangential_damping_off(templates_dir=None) -> bool:
    """True when the contact template LIGGGHTS's decks load (a user folder's first) switches its
    tangential damping off: the shipped one does, examples/templates/liggghts-tangential-damping-on
    (LIGGGHTS as shipped before issue 26) does not."""
    from orchestrator.scene.fingerprint import template_path
    p = template_path("liggghts", "contact.j2", templates_dir)
    return p is not None and "tangential_damping off" in p.read_text(errors="replace")


def _damped_timestep_warning(scene: S.Scene, damping_off: bool) -> list[str]:
    """LIGGGHTS's tangential damping (gamma_t = 0.91 gamma_n at nu = 0.3) with friction and
    dt above LIGGGHTS_DAMPED_DT_MAX T_R (sink or bed): beds that never come to rest."""
    fractions = [scene.numerics.timestep_rayleigh_fraction if scene.numerics.timestep_s is None else None,
                 scene.settle.timestep_rayleigh_fraction]
    worst = max((f for f in fractions if f is not None), default=0.0)
    frictions = (scene.material.friction, scene.settle.friction or 0.0)
    if worst <= LIGGGHTS_DAMPED_DT_MAX or max(frictions) <= 0 or damping_off:
        return []
    return [f"dt = {worst:g} T_R with friction: LIGGGHTS's tangential damping (gamma_t = 0.91 gamma_n) keeps "
            f"frictional beds moving above {LIGGGHTS_DAMPED_DT_MAX:g} T_R (at 0.3 T_R a bed never came to rest "
            "and the intruder crept); use numerics.timestep_rayleigh_fraction and "
            f"settle.timestep_rayleigh_fraction <= {LIGGGHTS_DAMPED_DT_MAX:g}, or the shipped contact.j2 and "
            "walls.j2, which switch it off (docs/liggghts.md, \"Tangential damping\")"]


def engine_warnings(scene: S.Scene, backend: str, templates_dir=None) -> list[str]:
    """What the chosen engine cannot do of what the scene asks (templates_dir: the user template
    folder the decks load first, else the scene's own)."""
    out = []
    m = scene.material
    if backend == "liggghts":
        damping_off = liggghts_tangential_damping_off(S.templates_dir_of(scene, templates_dir))
        out += _damped_timestep_warning(scene, damping_off)
        kt_kn, gt_gn = liggghts_ratios(m.poisson_ratio)
        gt_gn = 0.0 if damping_off else gt_gn
        if m.tangential_law == "liggghts":  # the scene asks for LIGGGHTS's own law
            pass
        elif not math.isclose(m.kt_over_kn, kt_kn, rel_tol=1e-6):
            out.append(f"material.kt_over_kn = {m.kt_over_kn:.4g} cannot be set on LIGGGHTS (hertz model): "
                       f"it uses kt/kn = 3(1-nu)/(2-nu) = {kt_kn:.4g} for nu = {m.poisson_ratio:g}")
        if m.tangential_law != "liggghts" and not math.isclose(m.gammat_over_gamman, gt_gn, rel_tol=1e-6):
            out.append(f"material.gammat_over_gamman = {m.gammat_over_gamman:.4g} cannot be set on LIGGGHTS: "
                       + (f"it uses gamma_t/gamma_n = sqrt(2(1-nu)/(2-nu)) = {gt_gn:.4g}" if gt_gn else
                          "its templates switch tangential_damping off (gamma_t = 0)"))
        if scene.numerics.pair_variant != "granular":
            out.append("numerics.pair_variant applies to LAMMPS only; LIGGGHTS uses gran model hertz")
        if m.restitution <= 0.05:
            out.append(f"material.restitution = {m.restitution:g}: LIGGGHTS requires 0.05 < coefficientRestitution "
                       "<= 1 and will stop with an ERROR")
        if m.rolling_friction > 0:
            out.append(f"material.rolling_friction = {m.rolling_friction:g} maps to LIGGGHTS's `rolling_friction cdt` "
                       "(constant directional torque), not LAMMPS's `rolling sds` spring-dashpot-slider")
        if S.youngs_modulus_used_Pa(scene) < LIGGGHTS_MIN_E_PA:
            out.append(f"Young's modulus {S.youngs_modulus_used_Pa(scene):.3g} Pa is below LIGGGHTS's "
                       f"{LIGGGHTS_MIN_E_PA:.0e} Pa floor: the deck sets soft_particles yes")
        if S.youngs_modulus_used_Pa(scene) > LIGGGHTS_MAX_E_PA:
            out.append(f"Young's modulus {S.youngs_modulus_used_Pa(scene):.3g} Pa is above LIGGGHTS's "
                       f"{LIGGGHTS_MAX_E_PA:.0e} Pa ceiling: the deck sets hard_particles yes")
    elif backend == "lammps" and scene.numerics.pair_variant == "gran_hertz_history":
        out.append("numerics.pair_variant = gran_hertz_history: damping ~ delta^1/2, so the restitution "
                   "depends on impact speed (the paper's constant-restitution model is pair granular)")
    return out
