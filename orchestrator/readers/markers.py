"""The marker lines of the decks and the engine lines a run reads, one definition each: the decks print
SINKDEM_SETTLE (bed), SINKDEM_RELEASE / SINKDEM_END / SINKDEM_TIMESTEP (sink) and SINKDEM_COLLIDE
(collide); the engines print `Loop time` and `Fix halt` lines. Templates: templates/*/stop.j2,
outputs.j2, bed.in.j2, collide.in.j2.
"""
from __future__ import annotations

import re

SETTLE_RE = re.compile(r"^SINKDEM_SETTLE steps (\d+) ke_per_bead (\S+) settled (\S+)", re.M)
LOOP_RE = re.compile(r"^Loop time of (\S+) on (\d+) procs for (\d+) steps with (\d+) atoms"
                     r"[^\n]*\n\s*\n?(?:(\S+)% CPU use)?", re.M)
"""A `Loop time` line (LIGGGHTS adds ", finish time ...") and LAMMPS's `% CPU use` line after it."""
RELEASE_RE = re.compile(r"^SINKDEM_RELEASE zc0 (\S+) t_release (\S+) energy_bound (\S+)"
                        r"(?: ke_bed_before_release (\S+))?", re.M)
END_RE = re.compile(r"^SINKDEM_END step (\d+) t_rel (\S+)(?: stop_code (\S+))?", re.M)
TIMESTEP_RE = re.compile(r"^SINKDEM_TIMESTEP (\w+) step (\d+) rayleigh_fraction (\S+) hertz_fraction (\S+) "
                         r"skin_fraction (\S+)$", re.M)
HALT_RE = re.compile(r"^Fix halt condition for fix-id (\S+) met on step (\d+) with value (\S+)", re.M)
STOP_REASONS = {0: "time limit", 1: "at rest", 2: "reached floor", 4: "blow-up"}
COLLIDE_RE = re.compile(r"^SINKDEM_COLLIDE (pair|wall) (before|after) (\S+)", re.M)


def loop_stats(log_text: str) -> tuple[int, float, float]:
    """(steps, loop seconds, particle-steps) summed over every run section of a log."""
    steps = 0
    loop = 0.0
    psteps = 0.0
    for m in LOOP_RE.finditer(log_text):
        t, _, n, atoms = float(m.group(1)), int(m.group(2)), int(m.group(3)), int(m.group(4))
        steps += n
        loop += t
        psteps += n * atoms
    return steps, loop, psteps


def stop_code(log_text: str, end) -> tuple[int, str]:
    """(code, fix id): 1 at rest, 2 floor, 4 blow-up, 0 time limit; from the engine's halt message
    (LAMMPS fix halt) or the END line's stop_code (decks without fix halt)."""
    halts = HALT_RE.findall(log_text)
    if halts:
        fix_id, _, value = halts[-1]
        return (4 if fix_id.startswith("guard") else int(float(value))), fix_id
    return (int(float(end.group(3))) if end is not None and end.group(3) else 0), ""
