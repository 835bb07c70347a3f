"""Packing to a target: the friction search of the `target` bed protocol (no engine here).

A bed poured under gravity packs looser the higher the friction it settles with: frictionless
beads reach random close packing (phi ~ 0.63-0.64 in the core), beads with mu = 0.5 about 0.55-0.57.
The `target` protocol settles the bed with a friction mu_s chosen so that the core packing fraction
(beds.bed_geometry) is the scene's ``container.packing_fraction``; the scene's own friction is
restored when the sink deck re-equilibrates the bed. phi(mu_s) is monotone and smooth, so the
search is a bracketed secant on measured points, started from a prior curve measured on this
project's beds (docs/scenes.md, "Packing to a target"):

    phi_prior(mu) = PHI_LOOSE + (PHI_DENSE - PHI_LOOSE) exp(-mu / MU_SCALE)

The prior only picks the first friction; every later guess comes from the measured attempts.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

PHI_DENSE = 0.635
"""Prior: core packing of a frictionless pour (mu_s = 0)."""
PHI_LOOSE = 0.555
"""Prior: core packing approached at high settling friction."""
MU_SCALE = 0.12
"""Prior: friction over which the packing falls by 1/e of the dense-to-loose span."""
MU_MAX = 1.0
"""Highest settling friction the search tries (the loosest bed it can make)."""


def phi_prior(mu: float) -> float:
    """phi_prior(mu) = PHI_LOOSE + (PHI_DENSE - PHI_LOOSE) exp(-mu / MU_SCALE)."""
    return PHI_LOOSE + (PHI_DENSE - PHI_LOOSE) * math.exp(-mu / MU_SCALE)


def mu_prior(phi_target: float) -> float:
    """Inverse of phi_prior, clipped to [0, MU_MAX]."""
    span = PHI_DENSE - PHI_LOOSE
    x = (phi_target - PHI_LOOSE) / span
    if x >= 1.0:
        return 0.0
    if x <= math.exp(-MU_MAX / MU_SCALE):
        return MU_MAX
    return min(MU_MAX, max(0.0, -MU_SCALE * math.log(x)))


@dataclass(frozen=True)
class Attempt:
    """One packed bed of the search: the settling friction and the core packing it gave."""
    friction: float
    packing_fraction: float


@dataclass(frozen=True)
class Verdict:
    """What the search says after the attempts so far."""
    done: bool                      # accepted, or no further attempt can help
    accepted: Optional[Attempt]     # the attempt within tolerance (None if none)
    next_friction: Optional[float]  # the friction to try next (None when done)
    reachable_min: Optional[float]  # loosest packing shown reachable (phi at the highest mu tried)
    reachable_max: Optional[float]  # densest packing shown reachable (phi at the lowest mu tried)
    reason: str = ""


def first_friction(phi_target: float, given: Optional[float] = None) -> float:
    """The first settling friction: settle.friction when the scene gives one, else the prior's."""
    return given if given is not None else round(mu_prior(phi_target), 4)


def next_step(phi_target: float, tolerance: float, attempts: list[Attempt], max_attempts: int,
              mu_max: float = MU_MAX) -> Verdict:
    """Accept, stop, or name the next friction, from the attempts made so far.

    Bracketed secant on phi(mu), which falls with mu: the lowest mu whose phi is below the target
    and the highest whose phi is above it bound the answer; with one side only, `_extrapolate`
    (clipped to [0, mu_max]). The densest bed is the one at
    mu = 0 and the loosest the one at mu_max: a target beyond either is unreachable.
    """
    lo_mu = min(a.friction for a in attempts)
    hi_mu = max(a.friction for a in attempts)
    dense = min(attempts, key=lambda a: a.friction).packing_fraction
    loose = max(attempts, key=lambda a: a.friction).packing_fraction
    best = min(attempts, key=lambda a: abs(a.packing_fraction - phi_target))
    if abs(best.packing_fraction - phi_target) <= tolerance:
        return Verdict(True, best, None, loose, dense, "within tolerance")
    above = [a for a in attempts if a.packing_fraction > phi_target]   # too dense: need more friction
    below = [a for a in attempts if a.packing_fraction < phi_target]   # too loose: need less friction
    if not above and lo_mu <= 0.0:
        return Verdict(True, None, None, loose, dense,
                       f"the densest bed (settling friction 0) packs to {dense:.4f}")
    if not below and hi_mu >= mu_max:
        return Verdict(True, None, None, loose, dense,
                       f"the loosest bed (settling friction {mu_max:g}) packs to {loose:.4f}")
    if len(attempts) >= max_attempts:
        return Verdict(True, None, None, loose, dense, f"{len(attempts)} attempts (settle.max_attempts) used")
    if above and below:
        a = max(above, key=lambda t: t.friction)     # densest side, highest friction
        b = min(below, key=lambda t: t.friction)     # loosest side, lowest friction
        if b.friction <= a.friction:  # noisy, non-monotone points: bisect what is left
            mu = 0.5 * (a.friction + b.friction)
        else:
            f = (a.packing_fraction - phi_target) / (a.packing_fraction - b.packing_fraction)
            mu = a.friction + f * (b.friction - a.friction)
            # keep away from the ends so a noisy secant cannot stall on one side
            mu = min(max(mu, a.friction + 0.1 * (b.friction - a.friction)),
                     b.friction - 0.1 * (b.friction - a.friction))
    else:
        mu = _extrapolate(phi_target, best, above or below, mu_max)
        if not above:   # every bed too loose: only lower friction helps
            mu = min(mu, lo_mu * 0.999)
        else:           # every bed too dense
            mu = max(mu, hi_mu * 1.001 + 1e-4)
    mu = round(min(max(mu, 0.0), mu_max), 4)
    return Verdict(False, None, mu, loose, dense, "")


def _extrapolate(phi_target: float, near: Attempt, side: list[Attempt], mu_max: float) -> float:
    """The next friction when every attempt so far lies on one side of the target.

    Two or more attempts at different frictions: the measured secant through the nearest one and
    the one farthest from it in friction, mu = mu_near + (phi_target - phi_near) / slope, when the
    slope falls with mu as phi(mu) does. Otherwise the shorter of two steps from the prior: along
    the prior shifted in phi to pass through the nearest attempt, phi_prior(mu) = phi_target -
    (phi_near - phi_prior(mu_near)), and along the prior's local slope at it. Each alone leaps where
    the other does not: the local slope is flat at high friction (mu 0.5 -> 0 for a denser target),
    the shifted curve runs out below PHI_LOOSE (mu 0.14 -> mu_max for a looser one). A step short of
    the target brings a second point, and with it the measured secant.
    """
    far = max(side, key=lambda a: abs(a.friction - near.friction))
    if far.friction != near.friction:
        slope = (far.packing_fraction - near.packing_fraction) / (far.friction - near.friction)
        if slope < 0.0:
            return min(max(near.friction + (phi_target - near.packing_fraction) / slope, 0.0), mu_max)
    shift = near.packing_fraction - phi_prior(near.friction)
    shifted = min(mu_prior(phi_target - shift), mu_max)
    d = 1e-3
    lo = max(near.friction - d, 0.0)
    local_slope = (phi_prior(near.friction + d) - phi_prior(lo)) / (near.friction + d - lo)
    local = min(max(near.friction + (phi_target - near.packing_fraction) / local_slope, 0.0), mu_max)
    return min(shifted, local, key=lambda mu: abs(mu - near.friction))
