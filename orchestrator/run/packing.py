"""Packing to a target: the friction search of the `target` bed protocol (no engine here).

A bed poured under gravity packs looser the higher the friction it settles with: frictionless
beads reach random close packing (phi ~ 0.63-0.64 in the core), beads with mu = 0.5 about 0.55-0.57.
The `target` protocol settles the bed with a friction mu_s chosen so that the core packing fraction
(beds.bed_geometry) is the scene's ``container.packing_fraction``; the scene's own friction is
restored when the sink deck re-equilibrates the bed. phi(mu_s) falls with mu_s, so the attempts
bound the answer: a friction below every attempt that packed too loose and above every attempt that
packed too dense. The search works on the measured (mu, phi) pairs only, started from a prior curve
measured on this project's beds (docs/scenes.md, "Packing to a target"):

    phi_prior(mu) = PHI_LOOSE + (PHI_DENSE - PHI_LOOSE) exp(-mu / MU_SCALE)

It never packs twice at the same friction (frictions closer than `min_friction_step` count as the
same), and it stops as soon as the attempts show that no friction in [0, mu_max] reaches the target:
the densest end (mu ~ 0) too loose, the loosest end (mu ~ mu_max) too dense, or a bracket narrower
than the minimum step (the packing scatters by more than the tolerance at one friction).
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
MU_STEP_FLOOR = 1e-3
"""Smallest minimum friction step (frictions are rounded to 1e-4)."""
PRIOR_MAX_SLOPE = (PHI_DENSE - PHI_LOOSE) / MU_SCALE
"""|d phi_prior / d mu| at mu = 0, the prior's steepest (0.67)."""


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


def min_friction_step(tolerance: float) -> float:
    """Two settling frictions closer than this count as the same bed: over it the prior's steepest
    slope moves the packing by a quarter of the tolerance, d_mu = tol / (4 PRIOR_MAX_SLOPE), and at
    least MU_STEP_FLOOR (tolerance 0.02 -> 0.0075, 0.01 -> 0.0038, 0.005 -> 0.0019)."""
    return max(MU_STEP_FLOOR, tolerance / (4.0 * PRIOR_MAX_SLOPE))


@dataclass(frozen=True)
class Attempt:
    """One packed bed of the search: the settling friction and the core packing it gave."""

    friction: float
    packing_fraction: float


@dataclass(frozen=True)
class Verdict:
    """What the search says after the attempts so far."""

    done: bool  # accepted, or no further attempt can help
    accepted: Optional[Attempt]  # the attempt within tolerance (None if none)
    next_friction: Optional[float]  # the friction to try next (None when done)
    reachable_min: Optional[float]  # loosest packing measured (the loosest bed shown reachable)
    reachable_max: Optional[float]  # densest packing measured (the densest bed shown reachable)
    reason: str = ""
    unreachable: bool = False  # the attempts show that no friction in [0, mu_max] reaches it
    tried_lowest: bool = False  # a friction within the minimum step of 0 was tried
    tried_highest: bool = False  # a friction within the minimum step of mu_max was tried


def first_friction(phi_target: float, given: Optional[float] = None) -> float:
    """The first settling friction: settle.friction when the scene gives one, else the prior's."""
    return given if given is not None else round(mu_prior(phi_target), 4)


def next_step(
    phi_target: float,
    tolerance: float,
    attempts: list[Attempt],
    max_attempts: int,
    mu_max: float = MU_MAX,
    min_step: Optional[float] = None,
) -> Verdict:
    """Accept, stop, or name the next friction, from the attempts made so far.

    phi(mu) falls with mu: the highest friction that packed too dense and the lowest that packed too
    loose bound the answer (secant inside the bracket, `_in_bracket`); with one side only, a step
    beyond the attempts (`_beyond`), toward 0 or mu_max. The next friction differs from every
    attempt by `min_step` (default `min_friction_step(tolerance)`) or the search stops.
    """
    step = min_friction_step(tolerance) if min_step is None else min_step
    phis = [a.packing_fraction for a in attempts]
    ends = {
        "tried_lowest": min(a.friction for a in attempts) <= step,
        "tried_highest": max(a.friction for a in attempts) >= mu_max - step,
    }
    shown = dict(reachable_min=min(phis), reachable_max=max(phis), **ends)
    best = min(attempts, key=lambda a: abs(a.packing_fraction - phi_target))
    if abs(best.packing_fraction - phi_target) <= tolerance:
        return Verdict(True, best, None, reason="within tolerance", **shown)
    # too dense: need more friction; too loose: need less friction
    above = [a for a in attempts if a.packing_fraction > phi_target]
    below = [a for a in attempts if a.packing_fraction < phi_target]
    why = _end_unreachable(attempts, above, below, ends)
    if why is not None:
        return Verdict(True, None, None, reason=why, unreachable=True, **shown)
    if len(attempts) >= max_attempts:
        why = f"{len(attempts)} attempts (settle.max_attempts) used"
        return Verdict(True, None, None, reason=why, **shown)
    if above and below:
        mu, why = _in_bracket(phi_target, above, below, attempts, step)
    else:
        mu, why = _beyond(phi_target, best, above or below, bool(above), mu_max, step)
    if mu is None:
        return Verdict(True, None, None, reason=why, unreachable=True, **shown)
    return Verdict(False, None, mu, **shown)


def _end_unreachable(
    attempts: list[Attempt], above: list[Attempt], below: list[Attempt], ends: dict
) -> Optional[str]:
    """Why the target is out of reach when an end of the friction range has been tried: none
    denser than it at the lowest friction, or none looser at the highest; None otherwise."""
    phis = [a.packing_fraction for a in attempts]
    lo = min(attempts, key=lambda a: a.friction)
    hi = max(attempts, key=lambda a: a.friction)
    if not above and ends["tried_lowest"]:
        return (
            f"the densest end, settling friction {lo.friction:g}, packs to "
            f"{lo.packing_fraction:.4f}, and no bed packed denser than {max(phis):.4f}"
        )
    if not below and ends["tried_highest"]:
        return (
            f"the loosest end, settling friction {hi.friction:g}, packs to "
            f"{hi.packing_fraction:.4f}, and no bed packed looser than {min(phis):.4f}"
        )
    return None


def _in_bracket(
    phi_target: float,
    above: list[Attempt],
    below: list[Attempt],
    attempts: list[Attempt],
    step: float,
) -> tuple[Optional[float], str]:
    """The next friction between a = the highest friction that packed too dense and b = the lowest
    that packed too loose: the secant through them, mu = mu_a + (phi_a - phi_t) / (phi_a - phi_b)
    (mu_b - mu_a), kept a tenth of the bracket (and a step) from its ends; points out of order (b
    below a: the packing's scatter exceeds its friction response there) are bisected instead."""
    a = max(above, key=lambda t: t.friction)
    b = min(below, key=lambda t: t.friction)
    if b.friction > a.friction:
        width = b.friction - a.friction
        f = (a.packing_fraction - phi_target) / (a.packing_fraction - b.packing_fraction)
        margin = max(0.1 * width, step)
        mu = min(max(a.friction + f * width, a.friction + margin), b.friction - margin)
        mu = round(mu, 4)
        if width < 2.0 * step or not _distinct(mu, attempts, step):
            return None, (
                f"the packing falls from {a.packing_fraction:.4f} (settling "
                f"friction {a.friction:g}) to {b.packing_fraction:.4f} ({b.friction:g}), "
                f"frictions closer than twice the minimum step {step:.2g}: no friction "
                "between them is a distinct bed"
            )
        return mu, ""
    mu = _widest_gap(attempts, b.friction, a.friction, step)
    if mu is None:
        return None, (
            f"the beds scatter by more than the tolerance: {a.packing_fraction:.4f} "
            f"at settling friction {a.friction:g} but {b.packing_fraction:.4f} at "
            f"{b.friction:g} (no untried friction between them, minimum step {step:.2g})"
        )
    return mu, ""


def _beyond(
    phi_target: float,
    near: Attempt,
    side: list[Attempt],
    too_dense: bool,
    mu_max: float,
    step: float,
) -> tuple[Optional[float], str]:
    """The next friction when every attempt lies on one side of the target: `_extrapolate`, then at
    least a minimum step beyond every attempt (above the highest friction when all packed too dense,
    below the lowest when all packed too loose), within [0, mu_max]. When two attempts' secant does
    not fall with friction (the packing does not respond there), the end itself (mu_max or 0):
    the one bed that decides whether the target is reachable at all."""
    frictions = [a.friction for a in side]
    mu = _extrapolate(phi_target, near, side, mu_max)
    if mu is None:
        mu = mu_max if too_dense else 0.0
    if too_dense:
        mu = max(mu, max(frictions) + step)
    else:
        mu = min(mu, min(frictions) - step)
    mu = round(min(max(mu, 0.0), mu_max), 4)
    if not _distinct(mu, side, step):  # cannot happen for a side short of its end; kept as a guard
        return None, f"no untried friction beyond {frictions} (minimum step {step:.2g})"
    return mu, ""


def _distinct(mu: float, attempts: list[Attempt], step: float) -> bool:
    """True when `mu` differs from every attempt's friction by at least `step` (rounding aside)."""
    return all(abs(mu - a.friction) >= step - 1e-9 for a in attempts)


def _widest_gap(attempts: list[Attempt], lo: float, hi: float, step: float) -> Optional[float]:
    """The middle of the widest gap between the frictions tried in [lo, hi] (lo and hi included),
    or None when no gap is twice the step."""
    pts = sorted({lo, hi, *(a.friction for a in attempts if lo <= a.friction <= hi)})
    gaps = [(b - a, a, b) for a, b in zip(pts, pts[1:])]
    if not gaps:
        return None
    width, a, b = max(gaps)
    return round(0.5 * (a + b), 4) if width >= 2.0 * step else None


def _extrapolate(
    phi_target: float, near: Attempt, side: list[Attempt], mu_max: float
) -> Optional[float]:
    """The next friction when every attempt so far lies on one side of the target (None: go to
    the end of the range).

    Two or more attempts at different frictions: the measured secant through the nearest one and
    the one farthest from it in friction, mu = mu_near + (phi_target - phi_near) / slope, when the
    slope falls with mu as phi(mu) does; None when it does not (flat or rising: the beds do not
    respond to friction there, and only the end of the range can show whether any friction does).
    One attempt: the shorter of two steps from the prior, along the prior shifted in phi to pass
    through it, phi_prior(mu) = phi_target - (phi_near - phi_prior(mu_near)), and along the prior's
    local slope at it. Each alone leaps where the other does not: the local slope is flat at high
    friction (mu 0.5 -> 0 for a denser target), the shifted curve runs out below PHI_LOOSE (mu 0.14
    -> mu_max for a looser one). A step short of the target brings a second point, and with it the
    measured secant.
    """
    far = max(side, key=lambda a: abs(a.friction - near.friction))
    if far.friction != near.friction:
        slope = (far.packing_fraction - near.packing_fraction) / (far.friction - near.friction)
        if slope >= 0.0:
            return None
        return min(max(near.friction + (phi_target - near.packing_fraction) / slope, 0.0), mu_max)
    shift = near.packing_fraction - phi_prior(near.friction)
    shifted = min(mu_prior(phi_target - shift), mu_max)
    d = 1e-3
    lo = max(near.friction - d, 0.0)
    local_slope = (phi_prior(near.friction + d) - phi_prior(lo)) / (near.friction + d - lo)
    local = min(
        max(near.friction + (phi_target - near.packing_fraction) / local_slope, 0.0), mu_max
    )
    return min(shifted, local, key=lambda mu: abs(mu - near.friction))


FULL_SCALE_DENSE = 0.640
"""phi(mu_s) of the full-scale beds (1.6-1.8e5 beads, lambda = 0.15 m, by centres), fitted to their
measured (mu_s, phi) pairs (docs/benchmarks.md, "Bed prices"): frictionless pour."""
FULL_SCALE_LOOSE = 0.581
"""The same fit: the packing approached at high settling friction."""
FULL_SCALE_MU_SCALE = 0.265
"""The same fit: the friction over which the packing falls by 1/e of its span."""
FULL_SCALE_VOLUME_SHIFT = 0.006
"""By solid volume the full-scale core packs 0.005-0.007 above its centre count (docs/scenes.md)."""


def phi_full_scale(mu: float, measure: str = "centres") -> float:
    """phi(mu) = FULL_SCALE_LOOSE + (FULL_SCALE_DENSE - FULL_SCALE_LOOSE) exp(-mu /
    FULL_SCALE_MU_SCALE), plus FULL_SCALE_VOLUME_SHIFT by volume."""
    shift = FULL_SCALE_VOLUME_SHIFT if measure == "volume" else 0.0
    span = FULL_SCALE_DENSE - FULL_SCALE_LOOSE
    return FULL_SCALE_LOOSE + span * math.exp(-mu / FULL_SCALE_MU_SCALE) + shift


def replay(
    phi_of_mu,
    phi_target: float,
    tolerance: float,
    first: Optional[float],
    max_attempts: int,
    mu_max: float = MU_MAX,
) -> list[Attempt]:
    """The attempts the search makes on a bed whose packing is exactly phi_of_mu(mu): what the
    estimator prices a target bed at (campaign/estimate.py), and a model bed for tests."""
    mu = first_friction(phi_target, first)
    attempts: list[Attempt] = []
    while True:
        attempts.append(Attempt(mu, float(phi_of_mu(mu))))
        v = next_step(phi_target, tolerance, attempts, max_attempts, mu_max)
        if v.done:
            return attempts
        mu = v.next_friction
