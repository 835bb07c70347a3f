"""Cost estimate of a scene before anything runs: particles, steps, particle-steps, wall time.

wall = steps * (per_step_s + per_particle_step_s * particles) + run_overhead_s per phase, with
the constants of each backend measured on this machine, the sink phase with its own per-particle
cost (``data/throughput.json``, refitted by bench/bench_estimate.py). Steps: bed settling = the sum
over the beds its packing makes (`bed_frictions`: one for a poured bed; for the target protocol the
attempts the search makes on the full-scale beds' measured phi(mu), packing.replay) of
settle_factor(mu) x the column's free-fall steps; sink = re-equilibration + expected sink time +
1.5 rest windows. The bed's per-particle cost grows from the small presets' to the full-scale
beds' (`bed_particle_step_s`). docs/benchmarks.md ("Bed prices") compares the price with the beds
measured at full scale (bench/bench_bed_price.py).
"""

from __future__ import annotations

import os
import tomllib
from collections import Counter
from dataclasses import asdict, dataclass
from pathlib import Path

from orchestrator import scene as S
from orchestrator.engines.registry import DEFAULT_ENGINE
from orchestrator.run.packing import phi_full_scale, replay
from orchestrator.scene.numbers import (
    bed_particle_step_s,
    expected_bed_steps,  # noqa: F401
    throughput,
)


@dataclass
class Estimate:
    particles: int
    timestep_s: float
    bed_steps: int
    sink_steps: int
    steps: int
    particle_steps: float
    bed_wall_s: float
    sink_wall_s: float
    predicted_wall_s: float
    expected_t_sink_s: float
    Pi: float

    def to_dict(self) -> dict:
        return asdict(self)


def estimate_scene(scene: S.Scene, backend: str = DEFAULT_ENGINE) -> Estimate:
    """Thin form of `estimate` (tests, bench, the paper report): the target of the scene on
    `backend`."""
    return estimate(S.Target.of(scene, backend))


ESTIMATED: Counter = Counter()
"""Run id -> how many times `estimate` priced it in this process (a campaign prices each run
once: RunEntry.estimate; tests/test_campaign.py counts)."""


def estimate(target: S.Target) -> Estimate:
    """The cost of one run, from the target's `Derived` numbers and the backend's throughput
    table."""
    ESTIMATED[target.spec_hash] += 1
    from orchestrator.decks.release_context import wall_load_steps

    scene, backend, d = target.scene, target.backend, target.derived
    tab = throughput(backend)
    n = d.bead_count + 1
    dt = d.timestep_s
    frictions = bed_frictions(scene)
    bed_steps = sum(expected_bed_steps(d, mu) for mu in frictions)
    t_sink = d.expected_sink_time_s
    sink_steps = int(d.sink.equilibrate_steps + t_sink / dt + 1.5 * d.sink.rest_window_steps)
    sink_steps = min(sink_steps, d.sink.equilibrate_steps + d.sink.max_steps)
    sink_steps += wall_load_steps(scene, d.sink.timestep_s)  # settle.wall_loading (0 when off)
    sink_n = sink_cost_particles(scene, n, tab)
    bed_tab = {**tab, "per_particle_step_s": bed_particle_step_s(tab, n)}
    bed_wall, sink_wall = phase_walls(bed_tab, n, bed_steps, sink_steps, sink_particles=sink_n)
    bed_wall += (len(frictions) - 1) * tab.get("run_overhead_s", 0.0)  # an engine start per bed
    packer = target.bed_packer
    if packer is not target:  # bed_from: packed on the other engine, or given (nothing to pack)
        other = estimate(packer) if packer is not None else None
        bed_steps, bed_wall = (other.bed_steps, other.bed_wall_s) if other else (0, 0.0)
    return Estimate(
        particles=n,
        timestep_s=dt,
        bed_steps=bed_steps,
        sink_steps=sink_steps,
        steps=bed_steps + sink_steps,
        particle_steps=float(n) * (bed_steps + sink_steps),
        bed_wall_s=bed_wall,
        sink_wall_s=sink_wall,
        predicted_wall_s=bed_wall + sink_wall,
        expected_t_sink_s=t_sink,
        Pi=d.Pi,
    )


def bed_frictions(scene: S.Scene) -> list[float]:
    """The settling frictions of the beds a bed's packing is priced at: a poured bed's one friction
    (settle.friction, else the material's); a fast bed's predicted one; for the target protocol
    the attempts the friction search makes (packing.replay from settle.friction or the prior) on
    the full-scale beds' measured phi(mu) (packing.phi_full_scale, by the scene's measure), as many
    as it packs until it stops."""
    st = scene.settle
    if st.protocol == "fast":  # one bed at the friction the calibration predicts (a miss: a second)
        from orchestrator.run.fast_packing import predicted_friction

        return [predicted_friction(scene)]
    if st.protocol != "target":
        return [st.friction if st.friction is not None else scene.material.friction]
    tried = replay(
        lambda mu: phi_full_scale(mu, st.packing_measure),
        scene.container.packing_fraction,
        st.target_tolerance,
        st.friction,
        st.max_attempts,
    )
    return [a.friction for a in tried]


def mobile_fraction(scene: S.Scene) -> float:
    """Fraction of the beads the far field leaves integrated: (R_f / lambda)^2 (H - z_f) / H for a
    bed of uniform packing (1 without a far field)."""
    ff = scene.farfield
    lam, depth = scene.container.radius_m, scene.container.bed_depth_m
    radial = (
        min(1.0, (ff.frozen_outside_radius_m / lam) ** 2) if ff.frozen_outside_radius_m else 1.0
    )
    vertical = max(0.0, (depth - ff.frozen_below_m) / depth) if ff.frozen_below_m else 1.0
    return radial * vertical


def sink_cost_particles(scene: S.Scene, particles: int, tab: dict) -> float:
    """Particles the sink phase costs as: all of them, or with a far field the mobile ones plus
    frozen_cost_fraction of the frozen ones (neighbour binning, walls and outputs still see them;
    the fraction is measured by the far-field ladder, bench/paper_load.py)."""
    if not scene.farfield.active:
        return float(particles)
    f = mobile_fraction(scene)
    return particles * (f + tab.get("frozen_cost_fraction", 0.25) * (1.0 - f))


def phase_walls(
    tab: dict, particles: int, bed_steps: int, sink_steps: int, sink_particles: float | None = None
) -> tuple[float, float]:
    """(bed, sink) wall seconds: steps x (per_step_s + per_particle_step_s x N) + run_overhead_s per
    phase.

    The sink phase has its own per-particle cost when the table has one (sink_per_particle_step_s:
    the settled bed has more contacts per bead than the settling one)."""
    over = tab.get("run_overhead_s", 0.0)
    bed = bed_steps * (tab["per_step_s"] + tab["per_particle_step_s"] * particles) + over
    sink_b = tab.get("sink_per_particle_step_s", tab["per_particle_step_s"])
    sink = (
        sink_steps
        * (tab["per_step_s"] + sink_b * (particles if sink_particles is None else sink_particles))
        + over
    )
    return bed, sink


@dataclass
class CampaignEstimate:
    runs: int
    beds: int  # distinct beds the runs need (packed once each)
    particle_steps: float
    one_core_s: float  # every bed and sink one after another on one core
    jobs: int
    predicted_wall_s: float  # one_core_s spread over min(jobs, cores) cores (longest run as floor)

    def to_dict(self) -> dict:
        return asdict(self)


def mpi_speedup(np_ranks: int, backend: str = DEFAULT_ENGINE) -> float:
    """Measured speed-up of one run on np MPI ranks (data/throughput.json `mpi_speedup`; ranks not
    measured: 85 % of linear from the largest measured count)."""
    tab = throughput(backend).get("mpi_speedup", {"1": 1.0})
    if str(np_ranks) in tab:
        return float(tab[str(np_ranks)])
    top = max(int(k) for k in tab)
    return float(tab[str(top)]) * (1.0 + 0.85 * (np_ranks - top) / top) if np_ranks > top else 1.0


def estimate_campaign(
    runs: list, jobs: int = 1, cores: int | None = None, np_ranks: int = 1
) -> CampaignEstimate:
    """Sum of the per-run estimates of `runs` (campaign RunEntry: its `estimate`, computed once;
    or Targets), each distinct bed (bed_key) counted once:
    wall = max(longest run, (sum beds + sum sinks) / min(jobs, cores / np)) / speedup(np)."""
    cores = cores or os.cpu_count() or 1
    beds: dict[str, float] = {}
    sink_s, psteps, longest = 0.0, 0.0, 0.0
    targets = [getattr(r, "target", r) for r in runs]
    backend = targets[0].backend if targets else DEFAULT_ENGINE
    for r, t in zip(runs, targets):
        e = r.estimate if hasattr(r, "target") else estimate(t)
        key = t.bed_key
        if key not in beds:
            beds[key] = e.bed_wall_s
            psteps += e.particles * e.bed_steps
        sink_s += e.sink_wall_s
        psteps += e.particles * e.sink_steps
        longest = max(longest, e.predicted_wall_s)
    one_core = sum(beds.values()) + sink_s
    par = max(1, min(jobs, cores // max(1, np_ranks)))
    sp = mpi_speedup(np_ranks, backend)
    return CampaignEstimate(
        runs=len(targets),
        beds=len(beds),
        particle_steps=psteps,
        one_core_s=one_core,
        jobs=jobs,
        predicted_wall_s=max(longest, one_core / par) / sp,
    )


def _is_campaign_file(path: str) -> bool:
    """A TOML file with a [sweep] table (a campaign), not a scene."""
    if not str(path).endswith(".toml") or not Path(path).is_file():
        return False
    try:
        return "sweep" in tomllib.loads(Path(path).read_text())
    except (OSError, tomllib.TOMLDecodeError):
        return False
