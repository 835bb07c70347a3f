"""The settling friction of the `fast` bed protocol, predicted from the scene (no engine here).

A fast bed (scene/fast_bed.py, templates/lammps/bed_fast.in.j2) is packed once at a friction mu_s
predicted from calibration curves of the fast protocol itself, measured on beds of several
container sizes (orchestrator/data/fast_packing.json, docs/scenes.md "The fast bed"):

    phi(mu) = loose + span exp(-mu / mu_scale)

one curve per container size x = r / lambda and packing measure (centres, volume). The curve of
a scene is interpolated linearly in x between the two calibrated sizes around it (the nearest one
outside them), and inverted at the target. An attempt that misses by more than
settle.target_tolerance is followed by one at the friction where the scene's curve, shifted in phi
through the measured point, meets the target; from two attempts on, the bracketed secant of the
target search (packing.next_step).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from typing import Callable, Optional, TypeVar

from orchestrator.run.packing import MU_MAX, Attempt, Verdict, next_step

T = TypeVar("T")


@dataclass(frozen=True)
class Curve:
    """phi(mu) = loose + span exp(-mu / mu_scale) of one container size and measure."""

    r_over_lambda: float
    loose: float
    span: float
    mu_scale: float

    def phi(self, mu: float) -> float:
        return self.loose + self.span * math.exp(-mu / self.mu_scale)

    def mu(self, phi_target: float) -> float:
        """The inverse, clipped to [0, MU_MAX]."""
        x = (phi_target - self.loose) / self.span
        if x >= 1.0:
            return 0.0
        if x <= math.exp(-MU_MAX / self.mu_scale):
            return MU_MAX
        return min(MU_MAX, max(0.0, -self.mu_scale * math.log(x)))


@lru_cache(maxsize=1)
def calibration() -> dict:
    """The calibration table (orchestrator/data/fast_packing.json)."""
    text = resources.files("orchestrator").joinpath("data/fast_packing.json").read_text()
    return json.loads(text)


def curve_for(r_over_lambda: float, measure: str) -> Curve:
    """The scene's curve: the calibrated curves of `measure` interpolated linearly in r / lambda."""
    rows = sorted(
        (
            Curve(c["r_over_lambda"], c["loose"], c["span"], c["mu_scale"])
            for c in calibration()["curves"]
            if c["measure"] == measure
        ),
        key=lambda c: c.r_over_lambda,
    )
    if r_over_lambda <= rows[0].r_over_lambda:
        return rows[0]
    if r_over_lambda >= rows[-1].r_over_lambda:
        return rows[-1]
    for a, b in zip(rows, rows[1:]):
        if a.r_over_lambda <= r_over_lambda <= b.r_over_lambda:
            f = (r_over_lambda - a.r_over_lambda) / (b.r_over_lambda - a.r_over_lambda)
            return Curve(
                r_over_lambda,
                *(
                    getattr(a, k) + f * (getattr(b, k) - getattr(a, k))
                    for k in ("loose", "span", "mu_scale")
                ),
            )
    raise AssertionError("unreachable")


def scene_curve(scene) -> Curve:
    """The fast protocol's phi(mu) of a scene (its container size and packing measure)."""
    return curve_for(scene.bead.radius_m / scene.container.radius_m, scene.settle.packing_measure)


def predicted_friction(scene) -> float:
    """The first settling friction: the scene's curve at its target (settle.friction is not used:
    the fast protocol's friction is its prediction)."""
    return round(scene_curve(scene).mu(scene.container.packing_fraction), 4)


def next_friction(scene, attempts: list[Attempt]) -> Verdict:
    """Accept, stop, or name the next friction after `attempts` (see the module docstring)."""
    target, tol = scene.container.packing_fraction, scene.settle.target_tolerance
    verdict = next_step(target, tol, attempts, scene.settle.max_attempts)
    if verdict.done or len(attempts) != 1:
        return verdict
    c = scene_curve(scene)
    a = attempts[0]
    loose = c.loose + a.packing_fraction - c.phi(a.friction)
    shifted = Curve(c.r_over_lambda, loose, c.span, c.mu_scale)
    mu = round(shifted.mu(target), 4)
    if mu == a.friction:  # the curve is flat there: the search's own step
        return verdict
    return Verdict(False, None, mu, verdict.reachable_min, verdict.reachable_max, "")


OnAttempt = Optional[Callable[[int, float], None]]


def search(
    scene, pack: Callable[[float], T], on_attempt: OnAttempt = None
) -> tuple[list[T], list[Attempt], Verdict]:
    """Pack beds (`pack(mu)` -> an object with `packing_fraction`) from the predicted friction until
    the verdict of `next_friction` is done: (packed beds, their attempts, the verdict)."""
    packed: list[T] = []
    attempts: list[Attempt] = []
    mu = predicted_friction(scene)
    while True:
        if on_attempt is not None:
            on_attempt(len(packed) + 1, mu)
        p = pack(mu)
        packed.append(p)
        attempts.append(Attempt(mu, p.packing_fraction))
        verdict = next_friction(scene, attempts)
        if verdict.done:
            return packed, attempts, verdict
        mu = verdict.next_friction
