"""The groups of a run's record (result.json, run/result.py): what the run was (scene), the bed it
sank into (bed), the sink's kinematics (sink), the fits of its trajectory (fits) and what it cost
(cost). Each field keeps the name it has in the flat view of a result (`RunResult.to_dict`, the
columns of results.csv); no name is in two groups. Numbers in SI units; None where a stage did not
get that far.
"""

from __future__ import annotations

from typing import Optional

from pydantic import BaseModel, ConfigDict, Field

_F = Optional[float]


class _Group(BaseModel):
    model_config = ConfigDict(extra="forbid")


class SceneFacts(_Group):
    """What the run is: the scene's headline numbers, as resolved for this backend."""

    name: Optional[str] = Field(None, description="scene name (`scene` in the flat view)")
    label: Optional[str] = Field(None, description="run label")
    seed: Optional[int] = Field(None, description="bed packing seed")
    g_eff_m_s2: _F = Field(None, description="effective gravity")
    intruder_mass_kg: _F = Field(None, description="intruder mass m")
    lambda_m: _F = Field(None, description="lambda of Eq. 2 (container radius unless set)")
    Pi: _F = Field(None, description="stiffness number E / (rho g r)")
    timestep_s: _F = Field(None, description="sink timestep")
    timestep_rayleigh_fraction: _F = Field(None, description="timestep over the Rayleigh time")
    effective_contact: Optional[dict] = Field(
        None, description="contact parameters the engine really uses"
    )


class BedFacts(_Group):
    """The bed the intruder sank into: where it came from, how it packed, its surface and
    stresses."""

    bead_count: Optional[int] = Field(None, description="beads in the bed")
    bed_key: Optional[str] = Field(None, description="the bed's key in the bed cache")
    bed_origin: Optional[dict] = Field(
        None,
        description="a bed packed elsewhere (scene.bed_from): asked, backend (the engine "
        "that packed it), bed_key, folder",
    )
    bed_reused: Optional[bool] = Field(None, description="the bed came from the cache")
    bed_wall_s: _F = Field(None, description="wall time the bed took to pack (when it was packed)")
    packing_fraction: _F = Field(
        None, description="core packing fraction of the bed, by packing_measure"
    )
    packing_measure: Optional[str] = Field(
        None, description="settle.packing_measure: centres or volume"
    )
    packing_fraction_centres: _F = Field(None, description="core packing by bead centres")
    packing_fraction_volume: _F = Field(
        None, description="core packing by solid volume (analysis/bed_core.py)"
    )
    bed_depth_m: _F = Field(None, description="free-surface height of the bed")
    packing_target: _F = Field(
        None, description="target packing fraction (protocol target or fast)"
    )
    packing_protocol: Optional[str] = Field(None, description="poured, target or fast")
    settle_friction: _F = Field(None, description="friction the bed settled with")
    packing_attempts: Optional[int] = Field(None, description="beds packed to reach the target")
    bed_ke_per_bead_at_release_J: _F = Field(
        None, description="bed kinetic energy per bead at release"
    )
    surface_height_m: _F = Field(
        None,
        description="the bed's local mean surface under the intruder: the mean of the "
        "beads' top envelope over a grid of spacing r within R of the axis "
        "(analysis/surface.py)",
    )
    surface_points: Optional[int] = Field(None, description="grid points in surface_height_m")
    surface_source: Optional[str] = Field(
        None,
        description="release: the bed as released (stress snapshot or surface release); "
        "bed.data: the bed as packed, before re-equilibration",
    )
    release_offset_m: _F = Field(
        None, description="the intruder's lowest point above surface_height_m at release"
    )
    release_beads_removed: Optional[int] = Field(
        None,
        description="intruder.release_at = surface: beads removed from where the intruder was put",
    )
    stress_profile: Optional[dict] = Field(
        None,
        description="output.stress_profile: the bed before release "
        "(analysis/bed_stress.py, docs/release.md): weight_N, floor_N, side_N "
        "(the wall's vertical load), side_over_weight, K_wall, "
        "mu_wall_mobilized, janssen_core / janssen_section (c_per_m, lambda_m, "
        "K); the profile in stress_profile.csv, its figure stress_profile.png",
    )
    stress_profile_error: Optional[str] = Field(
        None, description="why the stress profile could not be analysed"
    )


class SinkFacts(_Group):
    """The intruder's sink: where it was released, how it moved, where it stopped."""

    release_height_m: _F = Field(None, description="intruder centre height at release")
    floor_gap_m: _F = Field(
        None, description="distance left between intruder and floor at its deepest"
    )
    v_max_m_s: _F = Field(None, description="peak sinking speed")
    a_peak_m_s2: _F = Field(None, description="peak acceleration (down positive)")
    a_min_m_s2: _F = Field(None, description="most negative acceleration (deceleration)")
    z_final_m: _F = Field(None, description="depth at the end of the record")
    z_max_m: _F = Field(None, description="deepest point of the record")
    z_sink_m: _F = Field(None, description="sink depth (ok runs)")
    t_sink_s: _F = Field(None, description="sink time (ok runs)")
    z_rest_m: _F = Field(None, description="depth at rest")
    z_sink_surface_m: _F = Field(
        None,
        description="z_sink_m - release_offset_m: the lowest point's rest depth below the "
        "local surface (trajectory.csv's z_surface_m is the same for the trace)",
    )
    z_max_surface_m: _F = Field(None, description="z_max_m - release_offset_m")
    timestep_check: Optional[dict] = Field(
        None, description="LIGGGHTS check/timestep/gran fractions"
    )


class FitFacts(_Group):
    """Eq. 2 and the energy balance (Eq. 4) fitted on the penetration phase of the trajectory."""

    kappa_N_m: _F = Field(None, description="kappa from a(z) (Eq. 2)")
    kappa_se_N_m: _F = Field(None, description="standard error of kappa_N_m")
    kappa_energy_N_m: _F = Field(None, description="kappa from the energy balance (Eq. 4)")
    kappa_energy_se_N_m: _F = Field(None, description="standard error of kappa_energy_N_m")
    alpha_N_s2_m2: _F = Field(None, description="kappa / g_eff")
    fit_points: Optional[int] = Field(None, description="trajectory points in the kappa fit")
    fit_z_end_m: _F = Field(
        None,
        description="depth where the kappa fit's penetration phase ends (v < 0.1 v_max); a "
        "reached_floor run has kappa only if it ends R above the floor",
    )
    kappa_fit_error: Optional[str] = Field(None, description="why kappa could not be fitted")


class CostFacts(_Group):
    """What the run cost: ranks, threads, particles, steps and wall times."""

    np: Optional[int] = Field(None, description="MPI ranks")
    omp_threads: Optional[int] = Field(None, description="OpenMP threads per rank")
    particles: Optional[int] = Field(None, description="beads + intruder")
    steps: Optional[int] = Field(None, description="sink steps run")
    wall_s: _F = Field(None, description="wall time of the sink engine run")
    total_wall_s: _F = Field(None, description="wall time of the whole run (bed included)")
    loop_s: _F = Field(None, description="engine loop time (its Loop time lines)")
    particle_steps: _F = Field(None, description="particles x steps of the sink")
    particle_steps_per_s: _F = Field(None, description="throughput of the sink")


GROUPS: dict[str, type[_Group]] = {
    "scene": SceneFacts,
    "bed": BedFacts,
    "sink": SinkFacts,
    "fits": FitFacts,
    "cost": CostFacts,
}
"""Group name -> its model, in the order result.json writes them."""

RENAMED = {("scene", "name"): "scene"}
"""(group, field) -> its name in the flat view, where the two differ."""


FLAT_ORDER = (
    "spec_hash",
    "backend",
    "status",
    "run_dir",
    "stage",
    "error",
    "message",
    "warning",
    "stop_reason",
    "stop_code",
    "engine_version",
    "scene",
    "label",
    "seed",
    "g_eff_m_s2",
    "intruder_mass_kg",
    "lambda_m",
    "Pi",
    "timestep_s",
    "timestep_rayleigh_fraction",
    "effective_contact",
    "np",
    "omp_threads",
    "particles",
    "bead_count",
    "steps",
    "wall_s",
    "total_wall_s",
    "loop_s",
    "particle_steps",
    "particle_steps_per_s",
    "bed_key",
    "bed_origin",
    "bed_reused",
    "bed_wall_s",
    "packing_fraction",
    "packing_measure",
    "packing_fraction_centres",
    "packing_fraction_volume",
    "bed_depth_m",
    "packing_target",
    "packing_protocol",
    "settle_friction",
    "packing_attempts",
    "release_height_m",
    "floor_gap_m",
    "v_max_m_s",
    "a_peak_m_s2",
    "a_min_m_s2",
    "z_final_m",
    "z_max_m",
    "z_sink_m",
    "t_sink_s",
    "z_rest_m",
    "kappa_N_m",
    "kappa_se_N_m",
    "kappa_energy_N_m",
    "kappa_energy_se_N_m",
    "alpha_N_s2_m2",
    "fit_points",
    "fit_z_end_m",
    "kappa_fit_error",
    "blowup_guard",
    "timestep_check",
    "bed_ke_per_bead_at_release_J",
    "surface_height_m",
    "surface_points",
    "surface_source",
    "release_offset_m",
    "release_beads_removed",
    "z_sink_surface_m",
    "z_max_surface_m",
    "stress_profile",
    "stress_profile_error",
    "resumed_from_step",
    "signal",
    "resume",
)
"""The order of the flat view's keys (results.csv's columns): that of the flat record before the
groups, so a table keeps its columns where they were; a new field goes at the end."""


def flat_names() -> dict[str, tuple[str, str]]:
    """Flat name -> (group, field) of every grouped field."""
    out = {}
    for group, model in GROUPS.items():
        for name in model.model_fields:
            out[RENAMED.get((group, name), name)] = (group, name)
    return out
