"""The marker lines of the decks and the engine lines a run reads, one definition each, and the
functions that read them (the only parsers of these lines): the decks print SINKDEM_SETTLE (bed),
SINKDEM_BED_RESUME (a bed continued from a restart point),
SINKDEM_RELEASE / SINKDEM_END / SINKDEM_TIMESTEP (sink), SINKDEM_SNAPSHOT (sink_rest),
SINKDEM_COLLIDE (collide) and SINKDEM_OBLIQUE (collide_oblique); the engines print `Loop time`,
`Fix halt`, `ERROR`, neighbour-list and `Nlocal` lines, and Slurm its CANCELLED line. The templates
print the markers as literal text (their
content is part of every run id), so `MARKERS` names them here and tests/test_markers.py checks that
every marker a shipped template prints is one of them, with its reader.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Optional

MARKERS = (
    "SINKDEM_SETTLE",
    "SINKDEM_RELEASE",
    "SINKDEM_END",
    "SINKDEM_TIMESTEP",
    "SINKDEM_SNAPSHOT",
    "SINKDEM_COLLIDE",
    "SINKDEM_BED_RESUME",
    "SINKDEM_OBLIQUE",
    "SINKDEM_WALLS",
    "SINKDEM_STRESS",
    "SINKDEM_SURFACE",
)
"""Every marker line a shipped deck prints (SINKDEM_SNAPSHOT, SINKDEM_WALLS and SINKDEM_STRESS are
for the reader of the log only; SINKDEM_SURFACE: the surface release of sink_release.in.j2)."""
SURFACE_RE = re.compile(
    r"^SINKDEM_SURFACE surface_m (\S+) points (\S+) zc0 (\S+) "
    r"beads_removed (\S+)",
    re.M,
)

BED_RESUME_RE = re.compile(r"^SINKDEM_BED_RESUME step (\d+) file (\S+)", re.M)
"""bed_resume.in.j2: the step of the restart point a bed packing continues from."""
SETTLE_RE = re.compile(r"^SINKDEM_SETTLE steps (\d+) ke_per_bead (\S+) settled (\S+)", re.M)
LOOP_RE = re.compile(
    r"^Loop time of (\S+) on (\d+) procs for (\d+) steps with (\d+) atoms"
    r"[^\n]*\n\s*\n?(?:(\S+)% CPU use)?",
    re.M,
)
"""A `Loop time` line (LIGGGHTS adds ", finish time ...") and LAMMPS's `% CPU use` line after it."""
RELEASE_RE = re.compile(
    r"^SINKDEM_RELEASE zc0 (\S+) t_release (\S+) energy_bound (\S+)"
    r"(?: ke_bed_before_release (\S+))?",
    re.M,
)
END_RE = re.compile(r"^SINKDEM_END step (\d+) t_rel (\S+)(?: stop_code (\S+))?", re.M)
TIMESTEP_RE = re.compile(
    r"^SINKDEM_TIMESTEP (\w+) step (\d+) rayleigh_fraction (\S+) hertz_fraction (\S+) "
    r"skin_fraction (\S+)$",
    re.M,
)
HALT_RE = re.compile(
    r"^Fix halt condition for fix-id (\S+) met on step (\d+) with value (\S+)", re.M
)
STOP_REASONS = {0: "time limit", 1: "at rest", 2: "reached floor", 4: "blow-up"}
COLLIDE_RE = re.compile(r"^SINKDEM_COLLIDE (pair|wall) (before|after) (\S+)", re.M)
OBLIQUE_RE = re.compile(r"^SINKDEM_OBLIQUE (pair|wall) (before|after) (\S+) (\S+)$", re.M)
"""The oblique collision: the contact point's tangential and the normal relative speed."""
ERROR_RE = re.compile(r"^(ERROR(?: on proc \d+)?:.*)$", re.M)
CANCELLED_RE = re.compile(r"^.*\*\*\* (?:STEP|JOB) \S+ ON \S+ CANCELLED AT .*$", re.M)
"""Slurm's line on stderr when it cancels a step or job."""
NLOCAL_RE = re.compile(r"^Nlocal:\s+(\S+) ave\s+(\S+) max\s+(\S+) min", re.M)  # atoms per MPI rank
DANGEROUS_RE = re.compile(r"^Dangerous builds = (\d+)", re.M)
BUILDS_RE = re.compile(r"^Neighbor list builds = (\d+)", re.M)


@dataclass(frozen=True)
class Settle:
    """SINKDEM_SETTLE: the bed deck's end."""

    steps: int
    ke_per_bead_J: float
    settled: bool


@dataclass(frozen=True)
class Release:
    """SINKDEM_RELEASE: the intruder's release (ke_bed_J only when the bed was quenched)."""

    zc0_m: float
    t_release_s: float
    energy_bound_J: float
    ke_bed_J: Optional[float]


@dataclass(frozen=True)
class End:
    """SINKDEM_END: the sink's end (stop_code only from decks without fix halt: LIGGGHTS)."""

    step: int
    t_rel_s: float
    stop_code: Optional[int]


@dataclass(frozen=True)
class BedResume:
    """SINKDEM_BED_RESUME: a bed packing continued from a restart point."""

    step: int
    restart_file: str


def bed_resume_line(log_text: str) -> Optional[BedResume]:
    m = BED_RESUME_RE.search(log_text)
    return None if m is None else BedResume(int(m.group(1)), m.group(2))


@dataclass(frozen=True)
class SurfaceRelease:
    """SINKDEM_SURFACE: the intruder released at the local mean surface (release_surface.j2)."""

    surface_m: float
    points: int
    zc0_m: float
    beads_removed: int


def surface_line(log_text: str) -> Optional[SurfaceRelease]:
    m = SURFACE_RE.search(log_text)
    if m is None:
        return None
    return SurfaceRelease(
        float(m.group(1)), int(float(m.group(2))), float(m.group(3)), int(float(m.group(4)))
    )


def settle_line(log_text: str) -> Optional[Settle]:
    m = SETTLE_RE.search(log_text)
    return (
        None
        if m is None
        else Settle(int(m.group(1)), float(m.group(2)), m.group(3).startswith("1"))
    )


def release_line(log_text: str) -> Optional[Release]:
    m = RELEASE_RE.search(log_text)
    if m is None:
        return None
    return Release(
        float(m.group(1)),
        float(m.group(2)),
        float(m.group(3)),
        float(m.group(4)) if m.group(4) is not None else None,
    )


def end_line(log_text: str) -> Optional[End]:
    m = END_RE.search(log_text)
    if m is None:
        return None
    return End(int(m.group(1)), float(m.group(2)), int(float(m.group(3))) if m.group(3) else None)


def timestep_check(log_text: str) -> Optional[dict]:
    """The first SINKDEM_TIMESTEP line (LIGGGHTS fix check/timestep/gran): phase, step and
    fractions."""
    m = TIMESTEP_RE.search(log_text)
    if m is None:
        return None
    return {
        "phase": m.group(1),
        "step": int(m.group(2)),
        "rayleigh_fraction": float(m.group(3)),
        "hertz_fraction": float(m.group(4)),
        "skin_fraction": float(m.group(5)),
    }


def collide_speeds(log_text: str) -> dict[tuple[str, str], float]:
    """(pair|wall, before|after) -> the relative normal speed of the SINKDEM_COLLIDE lines."""
    return {(a, b): float(v) for a, b, v in COLLIDE_RE.findall(log_text)}


def oblique_speeds(log_text: str) -> dict[tuple[str, str], tuple[float, float]]:
    """(pair|wall, before|after) -> (tangential, normal) relative speed of the SINKDEM_OBLIQUE
    lines."""
    return {(a, b): (float(u), float(v)) for a, b, u, v in OBLIQUE_RE.findall(log_text)}


def first_error_line(text: str) -> Optional[str]:
    """The engine's first ERROR line (log or stderr), stripped."""
    m = ERROR_RE.search(text)
    return m.group(1).strip() if m else None


def cancelled_line(stderr_text: str) -> Optional[str]:
    """Slurm's CANCELLED line on an engine's stderr, stripped."""
    m = CANCELLED_RE.search(stderr_text)
    return m.group(0).strip() if m else None


def loop_sections(log_text: str) -> list[dict]:
    """Every `Loop time` section of a log: seconds, procs, steps, atoms, CPU use [%] (LAMMPS
    only)."""
    return [
        {
            "loop_s": float(m.group(1)),
            "procs": int(m.group(2)),
            "steps": int(m.group(3)),
            "atoms": int(m.group(4)),
            "cpu_pct": float(m.group(5)) if m.group(5) else None,
        }
        for m in LOOP_RE.finditer(log_text)
    ]


def neighbor_builds(log_text: str) -> tuple[int, int]:
    """(neighbour-list builds, dangerous builds) summed over every run section."""
    return (
        sum(int(x) for x in BUILDS_RE.findall(log_text)),
        sum(int(x) for x in DANGEROUS_RE.findall(log_text)),
    )


def atoms_per_rank(log_text: str) -> list[tuple[float, float, float]]:
    """(ave, max, min) of every `Nlocal:` line: the atoms per MPI rank."""
    return [tuple(map(float, m)) for m in NLOCAL_RE.findall(log_text)]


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


def stop_code(log_text: str, end: Optional[End]) -> tuple[int, str]:
    """(code, fix id): 1 at rest, 2 floor, 4 blow-up, 0 time limit; from the engine's halt message
    (LAMMPS fix halt) or the END line's stop_code (decks without fix halt)."""
    halts = HALT_RE.findall(log_text)
    if halts:
        fix_id, _, value = halts[-1]
        return (4 if fix_id.startswith("guard") else int(float(value))), fix_id
    return (end.stop_code if end is not None and end.stop_code is not None else 0), ""
