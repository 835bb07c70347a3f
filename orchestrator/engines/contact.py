"""The Hertz contact constants every engine's decks share, in one place (issue 25).

For two beads of one material (Young's modulus E, Poisson's ratio nu): the effective modulus
Y* = E / (2 (1 - nu^2)) and the Hertz normal stiffness kn = 4/3 Y* (F = kn sqrt(R_eff delta) delta).
`scene.numbers.Contact` (the decks' kn, kt), the collision check's contact time and each engine's
effective contact read them here; an engine's own tangential law lives in its folder.
"""

from __future__ import annotations


def _two_one_minus_nu2(nu: float) -> float:
    return 2.0 * (1.0 - nu * nu)


def effective_modulus_Pa(youngs_modulus_Pa: float, poisson_ratio: float) -> float:
    """Y* = E / (2 (1 - nu^2)): the effective modulus of two beads of one material."""
    return youngs_modulus_Pa / _two_one_minus_nu2(poisson_ratio)


def hertz_kn_Pa(youngs_modulus_Pa: float, poisson_ratio: float) -> float:
    """kn = 4/3 Y* = 4/3 E / (2 (1 - nu^2)) (evaluated in this order: the decks' digits)."""
    return 4.0 / 3.0 * youngs_modulus_Pa / _two_one_minus_nu2(poisson_ratio)
