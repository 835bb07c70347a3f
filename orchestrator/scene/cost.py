"""The cost model of a run: measured cost per particle-step of each backend
(data/throughput.json), the settling steps a bed is expected to take, and the thermo interval that
keeps the progress feed fresh. Re-exported by scene/numbers.py.
"""

from __future__ import annotations

import json
import math
from functools import lru_cache
from importlib import resources
from typing import Optional

from orchestrator.core.errors import UnknownEngineError
from orchestrator.engines.registry import backend as engine_backend

PROGRESS_WALL_S = 4.0
"""Thermo lines (the progress feed) at least every this many seconds of wall time, predicted."""


@lru_cache(maxsize=1)
def throughput_table() -> dict:
    """Measured cost per particle-step of each backend on this machine (data/throughput.json)."""
    return json.loads(resources.files("orchestrator").joinpath("data/throughput.json").read_text())


def throughput(backend: str) -> dict:
    """The throughput entry of `backend` (data/throughput.json); UnknownEngineError when the
    engine has none (a new engine adds its entry, measured: bench/bench_estimate.py)."""
    engine_backend(backend)  # an unknown name: the registry's error
    tab = throughput_table().get(backend)
    if not isinstance(tab, dict):
        have = ", ".join(k for k, v in throughput_table().items() if isinstance(v, dict))
        raise UnknownEngineError(
            f"backend {backend!r} has no entry in orchestrator/data/"
            f"throughput.json; entries: {have}",
            path="backend",
            value=backend,
            valid=have,
        )
    return tab


def settle_factor(tab: dict, mu: float) -> float:
    """Settling steps over the column's free-fall steps of one bed at settling friction mu:
    F + (F0 - F) exp(-mu / mu_F), F = settle_factor (frictional beds), F0 =
    settle_factor_frictionless (a frictionless bed rattles long after it has fallen), mu_F =
    settle_factor_mu_scale."""
    f = tab["settle_factor"]
    f0 = tab.get("settle_factor_frictionless", f)
    return f + (f0 - f) * math.exp(-mu / tab.get("settle_factor_mu_scale", 0.005))


def expected_bed_steps(d, friction: Optional[float] = None) -> int:
    """Steps one bed of `d` (a run's `Derived` numbers, scene/numbers.py) is expected to settle
    in: int(f x settle_factor(mu) x its free-fall steps d.bed.min_steps), mu the settling
    friction (default: the bed's, d.bed.friction), f the protocol's d.bed.settle_steps_fraction (a
    fast bed's steps over a pour's; 1 for a pour). The one rule of the estimator, the progress bar
    and the bed's restart points."""
    mu = d.bed.friction if friction is None else friction
    f = d.bed.settle_steps_fraction
    return int(f * settle_factor(throughput(d.backend), mu) * d.bed.min_steps)


def bed_particle_step_s(tab: dict, particles: int) -> float:
    """A bed's cost per particle-step on one core (a backend's throughput table `tab`):
    per_particle_step_s (fitted on the small presets, up to small_bed_particles) rising
    log-linearly in the particle count to bed_per_particle_step_s_full at full_bed_particles (the
    full-scale beds), constant beyond."""
    small, full = tab["per_particle_step_s"], tab.get("bed_per_particle_step_s_full")
    if full is None:
        return small
    n0, n1 = tab.get("small_bed_particles", 5825), tab.get("full_bed_particles", 175441)
    x = min(max(math.log(max(particles, 1) / n0) / math.log(n1 / n0), 0.0), 1.0)
    return small + (full - small) * x


def progress_cap_steps(particles: int, backend: str = "lammps") -> int:
    """Most steps between two thermo lines so that progress refreshes every PROGRESS_WALL_S of wall
    time on one core: PROGRESS_WALL_S / (per_step_s + per_particle_step_s N), at least 10.
    Small scenes never reach the cap (their thermo interval is set by simulated time)."""
    tab = throughput(backend)
    per_step = (
        tab["per_step_s"]
        + tab.get("sink_per_particle_step_s", tab["per_particle_step_s"]) * particles
    )
    return max(10, int(PROGRESS_WALL_S / max(per_step, 1e-12)))
