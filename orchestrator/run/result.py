"""The typed run result: result.json, the last file of a run folder (written atomically: a run is
complete when it exists), its status enum, and the one answer to "did this run finish".

`RunResult` is the schema: `write_result` validates a result against it before writing, and
`read_result` reads one back. Keys the schema does not name (a stage's extra facts) are kept as
they are. docs/result.md is generated from this module (`make docs`; a test compares).
"""
from __future__ import annotations

import json
import math
import typing
from enum import Enum
from pathlib import Path
from typing import Any, Optional

from pydantic import BaseModel, ConfigDict, Field

from orchestrator.core.io import write_json_atomic


class RunStatus(str, Enum):
    """How a run ended."""
    ok = "ok"
    reached_floor = "reached_floor"
    failed = "failed"
    interrupted = "interrupted"


FINISHED = (RunStatus.ok.value, RunStatus.reached_floor.value)
"""Statuses of a finished run (nothing to run again): the intruder came to rest, or hit the floor."""


def is_finished(status: Any) -> bool:
    """True for a finished run (ok or reached_floor); the one place this is decided."""
    return (status.value if isinstance(status, RunStatus) else status) in FINISHED


def fails_again(result: dict) -> bool:
    """A failed result whose cause the same inputs give again (a run id is a hash of its inputs): a
    blow-up guard fired, the time limit passed with the intruder still moving, the intruder was
    released in contact, or the packing target is out of reach. An engine that was killed or
    crashed is not such a failure: it deserves another try."""
    if result.get("status") != RunStatus.failed.value:
        return False
    if result.get("stop_reason") in ("blow-up", "time limit") or result.get("stage") == "release":
        return True
    return result.get("stage") == "bed" and "not reached within" in (result.get("message") or "")


_F = Optional[float]


class RunResult(BaseModel):
    """result.json of one run. Numbers in SI units; None where a stage did not get that far."""
    model_config = ConfigDict(extra="allow")

    spec_hash: str = Field(description="run id: hash of the resolved scene, backend and templates")
    backend: str = Field(description="lammps or liggghts")
    status: RunStatus = Field(description="ok, reached_floor, failed or interrupted")
    run_dir: str = Field(description="the run folder")
    stage: Optional[str] = Field(None, description="failed/interrupted: bed, sink, release, trajectory, worker")
    error: Optional[str] = Field(None, description="failed: the engine's ERROR line or the reason")
    message: Optional[str] = Field(None, description="a sentence for the user (failed, interrupted, reached_floor)")
    warning: Optional[str] = Field(None, description="a run that worked but deserves a note (packing)")
    stop_reason: Optional[str] = Field(None, description="at rest, reached floor, time limit, blow-up, fixed run")
    stop_code: Optional[int] = Field(None, description="the deck's stop code: 1 at rest, 2 floor, 4 blow-up, 0 time")
    engine_version: Optional[str] = Field(None, description="the engine's version line")
    scene: Optional[str] = Field(None, description="scene name")
    label: Optional[str] = Field(None, description="run label")
    seed: Optional[int] = Field(None, description="bed packing seed")
    g_eff_m_s2: _F = Field(None, description="effective gravity")
    intruder_mass_kg: _F = Field(None, description="intruder mass m")
    lambda_m: _F = Field(None, description="lambda of Eq. 2 (container radius unless set)")
    Pi: _F = Field(None, description="stiffness number E / (rho g r)")
    timestep_s: _F = Field(None, description="sink timestep")
    timestep_rayleigh_fraction: _F = Field(None, description="timestep over the Rayleigh time")
    effective_contact: Optional[dict] = Field(None, description="contact parameters the engine really uses")
    np: Optional[int] = Field(None, description="MPI ranks")
    omp_threads: Optional[int] = Field(None, description="OpenMP threads per rank")
    particles: Optional[int] = Field(None, description="beads + intruder")
    bead_count: Optional[int] = Field(None, description="beads in the bed")
    steps: Optional[int] = Field(None, description="sink steps run")
    wall_s: _F = Field(None, description="wall time of the sink engine run")
    total_wall_s: _F = Field(None, description="wall time of the whole run (bed included)")
    loop_s: _F = Field(None, description="engine loop time (its Loop time lines)")
    particle_steps: _F = Field(None, description="particles x steps of the sink")
    particle_steps_per_s: _F = Field(None, description="throughput of the sink")
    bed_key: Optional[str] = Field(None, description="the bed's key in the bed cache")
    bed_origin: Optional[dict] = Field(None, description="a bed packed elsewhere (scene.bed_from): asked, backend "
                                       "(the engine that packed it), bed_key, folder")
    bed_reused: Optional[bool] = Field(None, description="the bed came from the cache")
    bed_wall_s: _F = Field(None, description="wall time the bed took to pack (when it was packed)")
    packing_fraction: _F = Field(None, description="core packing fraction of the bed, by packing_measure")
    packing_measure: Optional[str] = Field(None, description="settle.packing_measure: centres or volume")
    packing_fraction_centres: _F = Field(None, description="core packing by bead centres")
    packing_fraction_volume: _F = Field(None, description="core packing by solid volume (analysis/bed_core.py)")
    bed_depth_m: _F = Field(None, description="free-surface height of the bed")
    packing_target: _F = Field(None,
                               description="target packing fraction (protocol target or fast)")
    packing_protocol: Optional[str] = Field(None, description="poured, target or fast")
    settle_friction: _F = Field(None, description="friction the bed settled with")
    packing_attempts: Optional[int] = Field(None, description="beds packed to reach the target")
    release_height_m: _F = Field(None, description="intruder centre height at release")
    floor_gap_m: _F = Field(None, description="distance left between intruder and floor at its deepest")
    v_max_m_s: _F = Field(None, description="peak sinking speed")
    a_peak_m_s2: _F = Field(None, description="peak acceleration (down positive)")
    a_min_m_s2: _F = Field(None, description="most negative acceleration (deceleration)")
    z_final_m: _F = Field(None, description="depth at the end of the record")
    z_max_m: _F = Field(None, description="deepest point of the record")
    z_sink_m: _F = Field(None, description="sink depth (ok runs)")
    t_sink_s: _F = Field(None, description="sink time (ok runs)")
    z_rest_m: _F = Field(None, description="depth at rest")
    kappa_N_m: _F = Field(None, description="kappa from a(z) (Eq. 2)")
    kappa_se_N_m: _F = Field(None, description="standard error of kappa_N_m")
    kappa_energy_N_m: _F = Field(None, description="kappa from the energy balance (Eq. 4)")
    kappa_energy_se_N_m: _F = Field(None, description="standard error of kappa_energy_N_m")
    alpha_N_s2_m2: _F = Field(None, description="kappa / g_eff")
    fit_points: Optional[int] = Field(None, description="trajectory points in the kappa fit")
    fit_z_end_m: _F = Field(None, description="depth where the kappa fit's penetration phase ends (v < 0.1 v_max); "
                                              "a reached_floor run has kappa only if it ends R above the floor")
    kappa_fit_error: Optional[str] = Field(None, description="why kappa could not be fitted")
    blowup_guard: Optional[str] = Field(None, description="blow-up: the guard that stopped the run")
    timestep_check: Optional[dict] = Field(None, description="LIGGGHTS check/timestep/gran fractions")
    bed_ke_per_bead_at_release_J: _F = Field(None, description="bed kinetic energy per bead at release")
    surface_height_m: _F = Field(None, description="the bed's local mean surface under the "
                                 "intruder: the mean of the beads' top envelope over a grid of "
                                 "spacing r within R of the axis (analysis/surface.py)")
    surface_points: Optional[int] = Field(None, description="grid points in surface_height_m")
    surface_source: Optional[str] = Field(None, description="release: the bed as released (stress "
                                          "snapshot or surface release); bed.data: the bed as "
                                          "packed, before re-equilibration")
    release_offset_m: _F = Field(None, description="the intruder's lowest point above "
                                 "surface_height_m at release")
    release_beads_removed: Optional[int] = Field(None, description="intruder.release_at = surface: "
                                                 "beads removed from where the intruder was put")
    z_sink_surface_m: _F = Field(None, description="z_sink_m - release_offset_m: the lowest "
                                 "point's rest depth below the local surface (trajectory.csv's "
                                 "z_surface_m is the same for the trace)")
    z_max_surface_m: _F = Field(None, description="z_max_m - release_offset_m")
    stress_profile: Optional[dict] = Field(None, description="output.stress_profile: the bed "
                                           "before release (analysis/bed_stress.py, "
                                           "docs/release.md): weight_N, floor_N, side_N (the "
                                           "wall's vertical load), side_over_weight, K_wall, "
                                           "mu_wall_mobilized, janssen_core / janssen_section "
                                           "(c_per_m, lambda_m, K); the profile in "
                                           "stress_profile.csv, its figure stress_profile.png")
    stress_profile_error: Optional[str] = Field(None, description="why the stress profile could "
                                                "not be analysed")
    resumed_from_step: Optional[int] = Field(None, description="the restart step a resumed run continued from")
    signal: Optional[str] = Field(None, description="interrupted: SIGTERM or SIGINT")
    resume: Optional[dict] = Field(None, description="interrupted: stage, from_step, restart_file, from")

    @property
    def finished(self) -> bool:
        """ok or reached_floor: nothing to run again (`is_finished`)."""
        return is_finished(self.status)

    def to_dict(self) -> dict:
        """The document as written (the keys the file has, extra keys included; status as text)."""
        return self.model_dump(mode="json", exclude_unset=True)


def _finite(x: Any) -> Any:
    return None if isinstance(x, float) and not math.isfinite(x) else x


def write_result(run_dir: Path, result: dict) -> dict:
    """Complete, check and write RUN_DIR/result.json (the run's last file); returns the document.
    Restart points go once a run is finished (they are only for unfinished runs)."""
    result = {k: _finite(v) for k, v in result.items()}
    if is_finished(result.get("status")):
        for p in Path(run_dir).glob("sink.restart.*"):
            p.unlink()
    for key in ("z_sink_m", "t_sink_s", "kappa_N_m", "error"):
        result.setdefault(key, None)
    result["run_dir"] = str(run_dir)
    RunResult.model_validate(result)
    write_json_atomic(Path(run_dir) / "result.json", result)
    return result


def read_result(run_dir: Path) -> Optional[RunResult]:
    """RUN_DIR/result.json, or None when there is none or it cannot be read: the one reader of the
    file (campaign state and tables, regress, ladders, snapshot)."""
    try:
        return RunResult.model_validate(json.loads((Path(run_dir) / "result.json").read_text()))
    except (OSError, ValueError):
        return None


def result_problem(run_dir: Path) -> Optional[str]:
    """Why RUN_DIR/result.json cannot be read (half-written, not JSON, not a result document:
    `read_result` gives None for it), or None when it reads or there is none."""
    f = Path(run_dir) / "result.json"
    try:
        RunResult.model_validate(json.loads(f.read_text()))
    except FileNotFoundError:
        return None
    except OSError as exc:
        return exc.strerror or str(exc)
    except ValueError as exc:  # json.JSONDecodeError and pydantic's ValidationError
        first = str(exc).strip().splitlines()
        return f"{type(exc).__name__}: {first[0] if first else exc}" + (
            f" ({' '.join(first[1:3]).strip()})" if len(first) > 1 else "")
    return None


def result_doc(run_dir: Path) -> Optional[dict]:
    """RUN_DIR/result.json as written, not validated (a picture of a run draws partial results too);
    None when there is none; ValueError when it is not JSON."""
    f = Path(run_dir) / "result.json"
    if not f.is_file():
        return None
    try:
        return json.loads(f.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise ValueError(f"{f}: {exc}") from None


def as_result(doc: dict) -> RunResult:
    """The typed form of a result document `run_scene` returned (validated when it was written)."""
    return RunResult.model_validate(doc)


def schema_doc() -> str:
    """docs/result.md: every key of result.json with its type and meaning."""
    lines = ["# result.json", "",
             "Generated by `make docs` (`python -m orchestrator.run.result docs/result.md`) from",
             "`orchestrator/run/result.py`; a test checks that this file is up to date. result.json is the last file of a run folder, written",
             "atomically (docs/design.md, the run-folder contract). Keys not listed here are kept as written.", "",
             f"`status` is one of {', '.join(f'`{s.value}`' for s in RunStatus)}; a run is finished (nothing to "
             f"run again) when it is {' or '.join(f'`{s}`' for s in FINISHED)}.", "",
             "| key | type | required | meaning |", "| --- | --- | --- | --- |"]
    for name, info in RunResult.model_fields.items():
        args = [a for a in typing.get_args(info.annotation) if a is not type(None)]
        typ = getattr(args[0] if args else info.annotation, "__name__", str(info.annotation))
        typ = {"RunStatus": "status", "str": "string", "float": "number", "int": "integer",
               "bool": "boolean", "dict": "object"}.get(typ, typ)
        lines.append(f"| `{name}` | {typ} | {'yes' if info.is_required() else ''} | {info.description or ''} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":  # python -m orchestrator.run.result docs/result.md (make docs)
    import sys
    if len(sys.argv) > 1:
        Path(sys.argv[1]).write_text(schema_doc())
    else:
        sys.stdout.write(schema_doc())
