"""LIGGGHTS's entry in the registry: what its decks can do, what it cannot set (its hertz model
fixes the tangential ratios from nu; its SI stiffness window), the contact it really uses, its own
deck variables (context.py), its taller insertion column, and how its decks run (process.py)."""

from __future__ import annotations

import math

from orchestrator.engines.backend import Capabilities
from orchestrator.engines.liggghts.contact import (
    LIGGGHTS_DAMPED_DT_MAX,
    LIGGGHTS_GAMMAT_OVER_GAMMAN,
    LIGGGHTS_MAX_E_PA,
    LIGGGHTS_MIN_E_PA,
    liggghts_ratios,
    overrides_contact,
    tangential_damping_off,
)
from orchestrator.engines.liggghts.context import LIGGGHTS_VARIABLES, liggghts_context
from orchestrator.engines.liggghts.process import Liggghts as LiggghtsProcess


def _damped_timestep_warning(scene, damping_off: bool) -> list[str]:
    """LIGGGHTS's tangential damping (gamma_t = 0.91 gamma_n at nu = 0.3) with friction and
    dt above LIGGGHTS_DAMPED_DT_MAX T_R (sink or bed): beds that never come to rest."""
    n, st = scene.numerics, scene.settle
    fractions = [
        n.timestep_rayleigh_fraction if n.timestep_s is None else None,
        st.timestep_rayleigh_fraction,
    ]
    worst = max((f for f in fractions if f is not None), default=0.0)
    frictions = (scene.material.friction, st.friction or 0.0)
    if worst <= LIGGGHTS_DAMPED_DT_MAX or max(frictions) <= 0 or damping_off:
        return []
    lim = f"{LIGGGHTS_DAMPED_DT_MAX:g}"
    return [
        f"dt = {worst:g} T_R with friction: LIGGGHTS's tangential damping (gamma_t = 0.91 "
        f"gamma_n) keeps frictional beds moving above {lim} T_R (at 0.3 T_R a bed never came "
        "to rest and the intruder crept); use numerics.timestep_rayleigh_fraction and "
        f"settle.timestep_rayleigh_fraction <= {lim}, or the shipped contact.j2 and "
        'walls.j2, which switch it off (docs/liggghts.md, "Tangential damping")'
    ]


def _ratio_warnings(m, damping_off: bool) -> list[str]:
    """The paper's kt/kn and gamma_t/gamma_n, which LIGGGHTS's hertz model cannot be given."""
    if m.tangential_law == Liggghts.capabilities.tangential_law:  # its own law: nothing to say
        return []
    out = []
    kt_kn, gt_gn = liggghts_ratios(m.poisson_ratio)
    gt_gn = 0.0 if damping_off else gt_gn
    if not math.isclose(m.kt_over_kn, kt_kn, rel_tol=1e-6):
        out.append(
            f"material.kt_over_kn = {m.kt_over_kn:.4g} cannot be set on LIGGGHTS (hertz "
            f"model): it uses kt/kn = 3(1-nu)/(2-nu) = {kt_kn:.4g} for "
            f"nu = {m.poisson_ratio:g}"
        )
    if not math.isclose(m.gammat_over_gamman, gt_gn, rel_tol=1e-6):
        out.append(
            f"material.gammat_over_gamman = {m.gammat_over_gamman:.4g} cannot be set on "
            "LIGGGHTS: "
            + (
                f"it uses gamma_t/gamma_n = sqrt(2(1-nu)/(2-nu)) = {gt_gn:.4g}"
                if gt_gn
                else "its templates switch tangential_damping off (gamma_t = 0)"
            )
        )
    return out


def _material_warnings(scene, youngs_modulus_Pa: float) -> list[str]:
    """Pair variant, restitution floor, rolling friction and the SI stiffness window."""
    m, E, out = scene.material, youngs_modulus_Pa, []
    if scene.numerics.pair_variant != "granular":
        out.append("numerics.pair_variant applies to LAMMPS only; LIGGGHTS uses gran model hertz")
    if m.restitution <= 0.05:
        out.append(
            f"material.restitution = {m.restitution:g}: LIGGGHTS requires 0.05 < "
            "coefficientRestitution <= 1 and will stop with an ERROR"
        )
    if m.rolling_friction > 0:
        out.append(
            f"material.rolling_friction = {m.rolling_friction:g} maps to LIGGGHTS's "
            "`rolling_friction cdt` (constant directional torque), not LAMMPS's "
            "`rolling sds` spring-dashpot-slider"
        )
    if E < LIGGGHTS_MIN_E_PA:
        out.append(
            f"Young's modulus {E:.3g} Pa is below LIGGGHTS's {LIGGGHTS_MIN_E_PA:.0e} Pa "
            "floor: the deck sets soft_particles yes"
        )
    if E > LIGGGHTS_MAX_E_PA:
        out.append(
            f"Young's modulus {E:.3g} Pa is above LIGGGHTS's {LIGGGHTS_MAX_E_PA:.0e} Pa "
            "ceiling: the deck sets hard_particles yes"
        )
    return out


class Liggghts:
    """The LIGGGHTS backend."""

    name = "liggghts"
    log_banner = "LIGGGHTS"
    capabilities = Capabilities(tangential_law="liggghts")
    deck_variables = LIGGGHTS_VARIABLES

    def warnings(self, target) -> list[str]:
        """What LIGGGHTS cannot do of what the target's scene asks (its templates: the target's)."""
        damping_off = tangential_damping_off(target.templates)
        out = _damped_timestep_warning(target.scene, damping_off)
        if overrides_contact(target.templates):
            out.append(
                f"{target.templates}/liggghts overrides contact.j2 or walls.j2 without "
                "liggghts/engine.toml: its tangential damping is taken as the shipped "
                "one's (off); declare `tangential_damping = true` there if it is on"
            )
        out += _ratio_warnings(target.scene.material, damping_off)
        return out + _material_warnings(target.scene, target.derived.youngs_modulus_used_Pa)

    def effective_contact(self, target) -> dict:
        """LIGGGHTS hertz: kn = 4/3 Y* sqrt(R* d), kt = 8 G* sqrt(R* d); gamma ~ sqrt(S m*) for
        each (gamma_t = 0 when its templates switch tangential_damping off)."""
        m = target.scene.material
        kt_over_kn, gt_over_gn = liggghts_ratios(m.poisson_ratio)
        off = tangential_damping_off(target.templates)
        c = target.derived.sink.contact.with_ratios(kt_over_kn, 0.0 if off else gt_over_gn)
        return {
            "model": "liggghts gran model hertz tangential history"
            + (" tangential_damping off" if off else ""),
            "kn_Pa": c.kn_Pa,
            "kt_over_kn": c.kt_over_kn,
            "kt_Pa": c.kt_Pa,
            "gammat_over_gamman": c.gammat_over_gamman,
            "restitution": m.restitution,
            "restitution_speed_independent": True,
        }

    def deck_context(self, scene, kind: str, derived) -> dict:
        return liggghts_context(scene, kind, derived)

    def settle_min_steps(self, fall_steps: int, max_steps: int, column_fall_steps: int) -> int:
        """No rest test before the free fall of its (taller) random insertion column is over."""
        return min(max_steps, max(fall_steps, column_fall_steps))

    def box_top_m(self, derived) -> float:
        """Room for the taller insertion column."""
        return derived.liggghts_box_top_m

    def tangential_ratios(self, poisson_ratio: float) -> tuple[float, float]:
        """material.tangential_law = "liggghts": the shipped decks' law, kt/kn = 3 (1 - nu) /
        (2 - nu), gamma_t/gamma_n = 0 (their tangential damping is off)."""
        return liggghts_ratios(poisson_ratio)[0], LIGGGHTS_GAMMAT_OVER_GAMMAN

    def version(self) -> str:
        return LiggghtsProcess.version()

    def engine(self, mode: str = "module"):
        return LiggghtsProcess()


BACKEND = Liggghts()
