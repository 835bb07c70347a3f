"""Numbers derived from a scene, each computed in one place: masses, bead count, the stiffness
(E, Pi), Rayleigh time and timestep at a gravity, the bed's own numerics, lambda, time scales and
the insertion lattice. Functions of the scene's fields only (the model validates with them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from typing import TYPE_CHECKING

from orchestrator.engines.registry import tangential_law_ratios
from orchestrator.scene.gravity import G_EARTH_M_S2

if TYPE_CHECKING:  # annotations only: scene/model.py validates with these functions
    from orchestrator.scene.model import Scene

# `Scene` (scene/model.py) is named in annotations only: the model validates with these functions,
# so this module cannot import it.


def bead_mass_kg(s: Scene) -> float:
    """m_b = 4/3 pi r^3 rho."""
    return 4.0 / 3.0 * math.pi * s.bead.radius_m**3 * s.bead.density_kg_m3


def intruder_mass_kg(s: Scene) -> float:
    """m = 4/3 pi R^3 rho_int."""
    return 4.0 / 3.0 * math.pi * s.intruder.radius_m**3 * s.intruder.density_kg_m3


def bead_count(s: Scene) -> int:
    """N = phi pi lambda^2 H / (4/3 pi r^3): beads that fill the target depth at the target
    packing."""
    v_bed = math.pi * s.container.radius_m**2 * s.container.bed_depth_m
    return int(
        round(s.container.packing_fraction * v_bed / (4.0 / 3.0 * math.pi * s.bead.radius_m**3))
    )


def youngs_modulus_used_Pa(s: Scene, g_m_s2: float | None = None) -> float:
    """E the decks use at gravity g (default g_eff): as given (fixed_E), E = Pi rho g r
    (constant_Pi), or min(E, Pi_target rho g r) (Pi_floor)."""
    g = s.g_eff_m_s2 if g_m_s2 is None else g_m_s2
    if s.numerics.stiffness_policy == "fixed_E":
        return s.material.youngs_modulus_Pa
    if s.numerics.stiffness_policy == "Pi_floor":
        return min(
            s.material.youngs_modulus_Pa,
            s.numerics.Pi_target * s.bead.density_kg_m3 * g * s.bead.radius_m,
        )
    pi_target = s.numerics.Pi_target or s.material.youngs_modulus_Pa / (
        s.bead.density_kg_m3 * G_EARTH_M_S2 * s.bead.radius_m
    )
    return pi_target * s.bead.density_kg_m3 * g * s.bead.radius_m


def bed_youngs_modulus_Pa(s: Scene) -> float:
    """E the bed packs with: settle.youngs_modulus_Pa, else the sink's rule at the settling
    gravity."""
    if s.settle.youngs_modulus_Pa is not None:
        return s.settle.youngs_modulus_Pa
    return youngs_modulus_used_Pa(s, settle_gravity_m_s2(s))


def rayleigh_time_for_E_s(s: Scene, youngs_modulus_Pa: float) -> float:
    """T_R = pi r sqrt(rho / G) / (0.1631 nu + 0.8766), G = E / (2 (1 + nu))."""
    nu = s.material.poisson_ratio
    shear_Pa = youngs_modulus_Pa / (2.0 * (1.0 + nu))
    return (
        math.pi
        * s.bead.radius_m
        * math.sqrt(s.bead.density_kg_m3 / shear_Pa)
        / (0.1631 * nu + 0.8766)
    )


def bed_has_own_numerics(s: Scene) -> bool:
    """True when the bed packs with its own E (settle.youngs_modulus_Pa) and so its own dt rule."""
    return s.settle.youngs_modulus_Pa is not None


def bed_timestep_s(s: Scene) -> float:
    """dt of the bed deck. With its own E: f T_R(E_bed), f = settle.timestep_rayleigh_fraction (or
    numerics'); otherwise as the sink: numerics.timestep_s if given, else f T_R(E_bed)."""
    if bed_has_own_numerics(s):
        f = s.settle.timestep_rayleigh_fraction or s.numerics.timestep_rayleigh_fraction
        return f * rayleigh_time_for_E_s(s, bed_youngs_modulus_Pa(s))
    if s.numerics.timestep_s is not None:
        return s.numerics.timestep_s
    return s.numerics.timestep_rayleigh_fraction * rayleigh_time_for_E_s(
        s, bed_youngs_modulus_Pa(s)
    )


def sink_tangential_ratios(s: Scene) -> tuple[float, float]:
    """(kt/kn, gamma_t/gamma_n) of the sink's contacts (and the collision check's) on LAMMPS:
    material.kt_over_kn and material.gammat_over_gamman with material.tangential_law = "paper";
    with a law an engine names, that engine's (`tangential_ratios` of its backend: "liggghts",
    the shipped LIGGGHTS decks' kt/kn = 3 (1 - nu) / (2 - nu) and gamma_t/gamma_n = 0)."""
    law = tangential_law_ratios(s.material.tangential_law, s.material.poisson_ratio)
    return law if law is not None else (s.material.kt_over_kn, s.material.gammat_over_gamman)


def stiffness_number_Pi(s: Scene, g_m_s2: float | None = None) -> float:
    """Pi = E / (rho g r): the only stiffness group with gravity and Hertz contacts."""
    g = s.g_eff_m_s2 if g_m_s2 is None else g_m_s2
    return youngs_modulus_used_Pa(s, g) / (s.bead.density_kg_m3 * g * s.bead.radius_m)


def rayleigh_time_s(s: Scene, g_m_s2: float | None = None) -> float:
    """T_R = pi r sqrt(rho / G) / (0.1631 nu + 0.8766), G = E / (2 (1 + nu)), E used at gravity
    g."""
    return rayleigh_time_for_E_s(s, youngs_modulus_used_Pa(s, g_m_s2))


def timestep_s(s: Scene, g_m_s2: float | None = None) -> float:
    """dt: given, or a fraction of the Rayleigh time (which scales with E^-1/2)."""
    if s.numerics.timestep_s is not None:
        return s.numerics.timestep_s
    return s.numerics.timestep_rayleigh_fraction * rayleigh_time_s(s, g_m_s2)


def settle_gravity_m_s2(s: Scene) -> float:
    return G_EARTH_M_S2 if s.settle.gravity == "earth" else s.g_eff_m_s2


def lambda_m(s: Scene) -> float:
    """lambda of Eq. 2: the container radius unless overridden."""
    return s.fit.lambda_m if s.fit.lambda_m is not None else s.container.radius_m


REST_V_FRAC = 0.02  # the trajectory's rest: |v| <= REST_V_FRAC sqrt(g L) ...
REST_HOLD_FRAC = (
    0.25  # ... for REST_HOLD_FRAC sqrt(L / g), L the depth reached (analysis.kinematics)
)


def sink_time_scale_s(s: Scene) -> float:
    """sqrt(R / g_eff): the intruder's free-fall time over its own radius."""
    return math.sqrt(s.intruder.radius_m / s.g_eff_m_s2)


def expected_sink_time_s(s: Scene) -> float:
    """A-priori t_sink for progress bars and cost estimates: 5 sqrt(R / g_eff) (the presets' seed-1
    runs at 1 g measured 5.0-6.1 sqrt(R/g); docs/scenes.md)."""
    return 5.0 * sink_time_scale_s(s)


@dataclass(frozen=True)
class LatticeFill:
    spacing_m: float
    insert_radius_m: float
    per_layer: int
    layers: int

    @property
    def count(self) -> int:
        return self.per_layer * self.layers

    @property
    def height_m(self) -> float:
        return self.layers * self.spacing_m


def lattice_fill(s: Scene) -> LatticeFill:
    """Simple-cubic insertion lattice: spacing a = (V_bead / phi_ins)^(1/3), points at (i+1/2) a,
    inside a cylinder of radius lambda - r - a/4, enough layers for the target bead count."""
    r = s.bead.radius_m
    a = (4.0 / 3.0 * math.pi * r**3 / s.settle.insert_packing_fraction) ** (1.0 / 3.0)
    rho_ins = s.container.radius_m - r - 0.25 * a
    n = int(rho_ins / a) + 2
    per_layer = 0
    for i in range(-n, n):
        for j in range(-n, n):
            d = math.hypot((i + 0.5) * a, (j + 0.5) * a)
            if d <= rho_ins:
                per_layer += 1
            if (
                abs(d - rho_ins) < 1e-9 * a
            ):  # a point on the boundary: region test would be ambiguous
                rho_ins -= 1e-6 * a
    per_layer = sum(
        1
        for i in range(-n, n)
        for j in range(-n, n)
        if math.hypot((i + 0.5) * a, (j + 0.5) * a) <= rho_ins
    )
    target = bead_count(s)
    layers = max(1, math.ceil(target / per_layer))
    return LatticeFill(a, rho_ins, per_layer, layers)
