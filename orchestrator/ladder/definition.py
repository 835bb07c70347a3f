"""The ladder's definition: rungs (one knob each against a reference rung), the full and the quick
ladder, and their consistency check.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any, Optional

from orchestrator import scene as S


@dataclass(frozen=True)
class Rung:
    """One setting of the ladder."""

    id: str  # file-name safe
    group: str  # which knob
    label: str  # what it changes, for the table
    sets: tuple = ()  # ((dotted field, value), ...) on top of the ladder's scene
    g_eff: Optional[str] = None  # None: the scene's g_eff
    bed: str = "own"  # "own": beds packed at this setting; else the rung whose beds it sinks on
    ref: str = "ref"  # the rung its errors are measured against
    seeds: tuple = (1, 2, 3)
    np: int = 1
    threads: int = 1
    concurrent: int = 1  # runs started at once (the concurrency rung)
    note: str = ""

    def scene(self, base: str | dict, seed: int) -> S.Scene:
        """The rung's scene: `base` (preset name or raw scene dict) with the rung's sets, g_eff,
        seed."""
        sets = [f"{k}={_toml(v)}" for k, v in self.sets]
        return S.load_scene(base, sets=sets, g_eff=self.g_eff, seed=seed)


@dataclass(frozen=True)
class Ladder:
    name: str
    scene: str
    rungs: tuple
    description: str = ""
    base: Optional[dict] = None  # frozen raw scene the rungs start from (None: the preset `scene`)

    @property
    def source(self) -> str | dict:
        return self.base if self.base is not None else self.scene

    def rung(self, rid: str) -> Rung:
        for r in self.rungs:
            if r.id == rid:
                return r
        raise KeyError(rid)


def _toml(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v)
    return repr(v)


PAPER = (("numerics.timestep_s", 1.0e-6),)  # the paper's dt at the paper's E = 1e7 Pa

# The standard scene as the full ladder measured it, frozen here so that the ladder's runs stay
# valid
# when the preset moves (the preset now carries the ladder's recommendation, E = 1e6 Pa and a Pi
# floor).
STANDARD_AS_MEASURED = {
    "name": "standard",
    "description": "standard scene as the ladder measured it (E = 1e7 Pa, fixed E)",
    "bead": {"radius_m": 0.0025, "density_kg_m3": 14.0},
    "intruder": {"radius_m": 0.015, "density_kg_m3": 140.0},
    "container": {"radius_m": 0.05, "bed_depth_m": 0.08, "packing_fraction": 0.6},
    "settle": {"ke_per_bead_threshold": 1e-4},
    "material": {"youngs_modulus_Pa": 1.0e7},
    "numerics": {"timestep_rayleigh_fraction": 0.3, "stiffness_policy": "fixed_E"},
}


_DT = "numerics.timestep_rayleigh_fraction"
_E = "material.youngs_modulus_Pa"
_CANDIDATE = ((_E, 1.0e6), (_DT, 0.3))  # the candidate the knob rungs vary (see docs)
_MOON_PI_FLOOR = (
    (_DT, 0.3),
    ("numerics.stiffness_policy", "Pi_floor"),
    ("numerics.Pi_target", 3.0e6),
)
_LEGACY_PAIR = (("numerics.pair_variant", "gran_hertz_history"),)

# The cheap knobs of the full ladder: (id, group, label, fields set on top of the candidate,
# other Rung fields); seeds, bed and ref come from _knob_rungs unless given here.
_KNOBS = (
    ("skin-0.1", "neighbour", "skin 0.1 r", (("numerics.neighbor_skin_over_radius", 0.1),), {}),
    ("skin-0.5", "neighbour", "skin 0.5 r", (("numerics.neighbor_skin_over_radius", 0.5),), {}),
    ("skin-1.0", "neighbour", "skin 1.0 r", (("numerics.neighbor_skin_over_radius", 1.0),), {}),
    (
        "neigh-every5",
        "neighbour",
        "rebuild check every 5 steps",
        (("numerics.neighbor_every_steps", 5),),
        {},
    ),
    (
        "neigh-delay10",
        "neighbour",
        "rebuild delay 10 steps",
        (("numerics.neighbor_delay_steps", 10),),
        {},
    ),
    (
        "traj-1e-3",
        "output",
        "intruder output every 1e-3 s (10x sparser)",
        (("output.trajectory_interval_s", 1e-3),),
        {},
    ),
    (
        "traj-1e-5",
        "output",
        "intruder output every 1e-5 s (10x denser)",
        (("output.trajectory_interval_s", 1e-5),),
        {},
    ),
    (
        "dump-1e-3",
        "output",
        "full-bed dump every 1e-3 s (opt-in)",
        (("output.bed_dump_interval_s", 1e-3),),
        {},
    ),
    (
        "fixed-run",
        "stop",
        "fixed run to stop.max_time_s (no early stop)",
        (("stop.fixed_run", True),),
        {},
    ),
    (
        "rolling-0.1",
        "physics",
        "rolling resistance 0.1 (opt-in physics)",
        (("material.rolling_friction", 0.1),),
        {},
    ),
    ("pair-legacy", "pair", "pair gran/hertz/history (damping ~ delta^1/2)", _LEGACY_PAIR, {}),
    ("np2", "parallel", "2 MPI ranks", (), {"np": 2}),
    (
        "omp2",
        "parallel",
        "2 OpenMP threads (-sf omp; pair granular has no omp style)",
        (),
        {"threads": 2},
    ),
    (
        "pair-legacy-omp2",
        "parallel",
        "gran/hertz/history/omp, 2 threads",
        _LEGACY_PAIR,
        {"threads": 2},
    ),
    (
        "concurrent2",
        "parallel",
        "2 runs at once, 1 rank each",
        (),
        {"seeds": (1, 2), "concurrent": 2},
    ),
)


def _knob_rungs(base: tuple, base_id: str, bed: str, ref: str, seeds=(1, 2, 3)) -> list[Rung]:
    """Rungs that change one cheap knob (_KNOBS) on top of `base` (a candidate setting)."""
    b = tuple(base)
    return [
        Rung(rid, group, label, b + sets, **{"bed": bed, "ref": ref, "seeds": seeds, **extra})
        for rid, group, label, sets, extra in _KNOBS
    ]


_OWN_BEDS_REF = "E1e6-0.3-own"  # the geometry rungs pack their own beds: measured against these

# The rungs of the full ladder before its knob rungs (full_ladder)
_FULL_RUNGS = (
    Rung(
        "ref",
        "reference",
        "paper: dt = 1e-6 s (0.062 T_R), E = 1e7 Pa",
        PAPER,
        bed="own",
        ref="ref",
    ),
    Rung("dt-0.2", "timestep", "dt = 0.2 T_R, E = 1e7", ((_DT, 0.2),), bed="ref"),
    Rung(
        "dt-0.3",
        "timestep",
        "dt = 0.3 T_R, E = 1e7 (the standard preset before this ladder)",
        ((_DT, 0.3),),
        bed="ref",
    ),
    Rung(
        "dt-0.35",
        "timestep",
        "dt = 0.35 T_R (stability limit), E = 1e7",
        ((_DT, 0.35),),
        bed="ref",
    ),
    Rung(
        "E3e6-0.3",
        "stiffness",
        "E = 3e6 (Pi = 8.7e6), dt = 0.3 T_R",
        ((_E, 3.0e6), (_DT, 0.3)),
        bed="ref",
    ),
    Rung(
        "E1e6-0.2",
        "stiffness",
        "E = 1e6 (Pi = 2.9e6), dt = 0.2 T_R",
        ((_E, 1.0e6), (_DT, 0.2)),
        bed="ref",
    ),
    Rung("E1e6-0.3", "stiffness", "E = 1e6 (Pi = 2.9e6), dt = 0.3 T_R", _CANDIDATE, bed="ref"),
    Rung(
        "E1e5-0.3",
        "stiffness",
        "E = 1e5 (Pi = 2.9e5), dt = 0.3 T_R",
        ((_E, 1.0e5), (_DT, 0.3)),
        bed="ref",
    ),
    Rung(
        "dt-0.3-own",
        "pipeline",
        "dt = 0.3 T_R, E = 1e7, beds packed at it",
        ((_DT, 0.3),),
        bed="own",
    ),
    Rung(
        "E1e6-0.3-own",
        "pipeline",
        "E = 1e6, dt = 0.3 T_R, beds packed at it",
        _CANDIDATE,
        bed="own",
    ),
    Rung(
        "r-3mm",
        "geometry",
        "beads r = 3 mm (R/r = 5 instead of 6)",
        _CANDIDATE + (("bead.radius_m", 0.003),),
        bed="own",
        ref=_OWN_BEDS_REF,
    ),
    Rung(
        "lambda-40mm",
        "geometry",
        "container radius 40 mm (16 r instead of 20 r)",
        _CANDIDATE + (("container.radius_m", 0.04),),
        bed="own",
        ref=_OWN_BEDS_REF,
    ),
    Rung(
        "depth-60mm",
        "geometry",
        "bed depth 60 mm instead of 80",
        _CANDIDATE + (("container.bed_depth_m", 0.06),),
        bed="own",
        ref=_OWN_BEDS_REF,
    ),
    Rung(
        "moon-fixedE",
        "gravity",
        "Moon, fixed E = 1e7 (Pi = 1.8e8), dt = 0.3 T_R",
        ((_DT, 0.3),),
        g_eff="moon",
        bed="ref",
        ref="moon-fixedE",
    ),
    Rung(
        "moon-Pifloor",
        "gravity",
        "Moon, Pi_floor 3e6 (E = 1.7e5), dt = 0.3 T_R",
        _MOON_PI_FLOOR,
        g_eff="moon",
        bed="ref",
        ref="moon-fixedE",
    ),
)


def full_ladder() -> Ladder:
    """The ladder on the `standard` scene (~5800 beads); reference: the paper's dt = 1e-6 s, E = 1e7
    Pa."""
    rungs = _FULL_RUNGS + tuple(_knob_rungs(_CANDIDATE, "E1e6-0.3", bed="ref", ref="E1e6-0.3"))
    return Ladder(
        "standard",
        "standard",
        rungs,
        "standard scene with E = 1e7 Pa; reference = the paper's settings (dt = 1e-6 s, E = 1e7 "
        "Pa)",
        base=STANDARD_AS_MEASURED,
    )


_QUICK_REF = "E1e6-0.3"  # the quick ladder's knob rungs are measured against the candidate

# The rungs of the quick ladder (quick_ladder)
_QUICK_RUNGS = (
    Rung("ref", "reference", "paper: dt = 1e-6 s, E = 1e7 Pa", PAPER, bed="own", ref="ref"),
    Rung("dt-0.3", "timestep", "dt = 0.3 T_R, E = 1e7 (ci preset)", ((_DT, 0.3),), bed="ref"),
    Rung("E1e6-0.3", "stiffness", "E = 1e6, dt = 0.3 T_R", _CANDIDATE, bed="ref"),
    Rung("E1e5-0.3", "stiffness", "E = 1e5, dt = 0.3 T_R", ((_E, 1.0e5), (_DT, 0.3)), bed="ref"),
    Rung(
        "E1e6-0.3-own",
        "pipeline",
        "E = 1e6, dt = 0.3 T_R, beds packed at it",
        _CANDIDATE,
        bed="own",
    ),
    Rung(
        "skin-0.5",
        "neighbour",
        "skin 0.5 r",
        _CANDIDATE + (("numerics.neighbor_skin_over_radius", 0.5),),
        bed="ref",
        ref=_QUICK_REF,
    ),
    Rung(
        "traj-1e-3",
        "output",
        "intruder output every 1e-3 s",
        _CANDIDATE + (("output.trajectory_interval_s", 1e-3),),
        bed="ref",
        ref=_QUICK_REF,
    ),
    Rung(
        "dump-1e-3",
        "output",
        "full-bed dump every 1e-3 s",
        _CANDIDATE + (("output.bed_dump_interval_s", 1e-3),),
        bed="ref",
        ref=_QUICK_REF,
    ),
    Rung(
        "fixed-run",
        "stop",
        "fixed run (no early stop)",
        _CANDIDATE + (("stop.fixed_run", True),),
        bed="ref",
        ref=_QUICK_REF,
    ),
    Rung(
        "pair-legacy",
        "pair",
        "pair gran/hertz/history",
        _CANDIDATE + _LEGACY_PAIR,
        bed="ref",
        ref=_QUICK_REF,
    ),
    Rung("np2", "parallel", "2 MPI ranks", _CANDIDATE, bed="ref", ref=_QUICK_REF, np=2),
    Rung(
        "moon-Pifloor",
        "gravity",
        "Moon, Pi_floor 3e6, dt = 0.3 T_R",
        _MOON_PI_FLOOR,
        g_eff="moon",
        bed="ref",
        ref="moon-fixedE",
    ),
    Rung(
        "moon-fixedE",
        "gravity",
        "Moon, fixed E = 1e7, dt = 0.3 T_R",
        ((_DT, 0.3),),
        g_eff="moon",
        bed="ref",
        ref="moon-fixedE",
    ),
)


def quick_ladder() -> Ladder:
    """A reduced ladder on the `ci` scene (~750 beads): under 20 minutes with a cold bed cache."""
    return Ladder(
        "quick",
        "ci",
        _QUICK_RUNGS,
        "ci scene; reference = the paper's settings (dt = 1e-6 s, E = 1e7 Pa)",
    )


def check_ladder(ladder: Ladder) -> None:
    """Every bed and ref names a rung; a rung sinks on a bed that is packed (no chains of
    aliases)."""
    ids = [r.id for r in ladder.rungs]
    if len(set(ids)) != len(ids):
        raise ValueError(f"duplicate rung ids in ladder {ladder.name}")
    for r in ladder.rungs:
        if r.ref not in ids:
            raise ValueError(f"rung {r.id}: ref {r.ref!r} is not a rung")
        if r.bed != "own":
            src = ladder.rung(r.bed) if r.bed in ids else None
            if src is None or src.bed != "own":
                raise ValueError(f"rung {r.id}: bed {r.bed!r} must name a rung with bed = 'own'")
            if not set(r.seeds) <= set(src.seeds):
                raise ValueError(f"rung {r.id}: seeds {r.seeds} not all in rung {src.id}")
