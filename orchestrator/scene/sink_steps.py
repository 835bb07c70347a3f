"""Times of a run as whole numbers of steps: steps(t) = max(1, round(t / dt)), the sink's times
(re-equilibration, limit, output intervals) and the step counts of its outputs and at-rest tests.
Used by scene/numbers.py (which re-exports `steps_of`).
"""

from __future__ import annotations

import math

from orchestrator.scene import derived as D
from orchestrator.scene.cost import progress_cap_steps
from orchestrator.scene.gravity import G_EARTH_M_S2


def steps_of(t_s: float, dt: float, minimum: int = 1) -> int:
    """max(minimum, round(t / dt)): a time as a whole number of steps."""
    return max(minimum, int(round(t_s / dt)))


def sink_times(s) -> tuple[float, float, float, float]:
    """(re-equilibration, time limit, trajectory interval, thermo interval) of the sink in
    seconds."""
    g = s.g_eff_m_s2
    depth = s.container.bed_depth_m
    if s.settle.equilibrate_time_s is not None:
        t_eq = s.settle.equilibrate_time_s
    else:
        t_eq = 0.0 if s.settle.gravity == "g_eff" else 0.25 * math.sqrt(depth / g)
    t_max = (
        s.stop.max_time_s
        if s.stop.max_time_s is not None
        else 20.0 * D.sink_time_scale_s(s) + 6.0 * math.sqrt(depth / g)
    )
    traj_dt = (
        s.output.trajectory_interval_s
        if s.output.trajectory_interval_s is not None
        else 1e-4 * math.sqrt(G_EARTH_M_S2 / g)
    )
    thermo_dt = (
        s.output.thermo_interval_s
        if s.output.thermo_interval_s is not None
        else D.expected_sink_time_s(s) / 100.0
    )
    return t_eq, t_max, traj_dt, thermo_dt


REST_CHECKS_PER_WINDOW = 10
"""The at-rest tests run every tenth of the rest window (issue 29): a run stops at most that long
after its rule is met, where it was tested once per window before."""


def rest_window_steps(window_s: float, dt_s: float, traj_every_steps: int) -> tuple[int, int, int]:
    """(window w, sample s, check c) in steps of the at-rest tests: the speed sampled every s steps
    and averaged over blocks of c steps, the window-mean test over the last w // c blocks (w a
    multiple of c), both tests evaluated every c steps; c is a multiple of s and of the trajectory's
    interval (the hold test samples the speed where the trajectory does), about w / 10."""
    w = steps_of(window_s, dt_s, minimum=10)
    sample = max(1, w // 200)
    lcm = math.lcm(sample, traj_every_steps)
    check = lcm * max(1, round(w / (REST_CHECKS_PER_WINDOW * lcm)))
    return check * max(1, round(w / check)), sample, check


def sink_output_steps(s, backend: str, fill: D.LatticeFill, dt: float) -> dict:
    """The sink's step counts of outputs and tests: trajectory, thermo (capped for the progress
    feed), the at-rest window, sample, check and hold, checkpoints (a multiple of the check)."""
    g = s.g_eff_m_s2
    _, _, traj_dt, thermo_dt = sink_times(s)
    traj_every = steps_of(traj_dt, dt)
    window, sample, check = rest_window_steps(
        s.stop.rest_window_factor * D.sink_time_scale_s(s), dt, traj_every
    )
    hold = 2 + math.ceil(
        D.REST_HOLD_FRAC * math.sqrt(s.container.bed_depth_m / g) / (traj_every * dt)
    )
    thermo = steps_of(thermo_dt, dt)
    if s.output.thermo_interval_s is None:
        thermo = min(thermo, progress_cap_steps(fill.count + 1, backend))
    checkpoint = (
        steps_of(s.output.checkpoint_interval_s, dt) if s.output.checkpoint_interval_s else 0
    )
    # the check interval divides the checkpoint interval: a resumed run checks at the same steps
    # (a multiple of the check, not of the window: at full scale on the Moon a window is 14 400
    # steps, 40 min of one core, and a stopped run lost up to that much)
    if checkpoint:
        checkpoint = max(1, round(checkpoint / check)) * check
    return dict(
        traj_every_steps=traj_every,
        thermo_every_steps=thermo,
        rest_window_steps=window,
        rest_sample_steps=sample,
        rest_check_steps=check,
        rest_hold_samples=hold,
        checkpoint_every_steps=checkpoint,
    )
