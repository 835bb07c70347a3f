"""The scene's procedure: how the bed is settled, the integration numerics, when a run stops and
what it writes (sections of the Scene of scene/model.py).
"""

from __future__ import annotations

from typing import Literal, Optional

from pydantic import Field, model_serializer

from orchestrator.scene.model_bodies import StrictModel, drop_added_defaults


class Settle(StrictModel):
    """How the bed is packed and settled before the intruder is released."""

    gravity: Literal["earth", "g_eff"] = Field(
        "earth",
        description="settle at Earth's g then re-equilibrate at g_eff (experiment), or settle at "
        "g_eff",
    )
    insert_packing_fraction: float = Field(
        0.35, gt=0.05, le=0.45, description="packing fraction of the random insertion column"
    )
    friction: Optional[float] = Field(
        None,
        ge=0.0,
        le=10.0,
        description="friction while settling (None = material friction); lower gives denser beds",
    )
    ke_per_bead_threshold: float = Field(
        1e-5,
        gt=0.0,
        le=1.0,
        description="bed at rest when mean KE per bead < threshold * m_bead g r",
    )
    max_time_s: Optional[float] = Field(
        None,
        gt=0.0,
        le=1e3,
        description="settling time limit (None = 20 free-fall times of the insertion column)",
    )
    equilibrate_time_s: Optional[float] = Field(
        None,
        ge=0.0,
        le=1e3,
        description="re-equilibration at g_eff before release (None = 0.25 sqrt(depth/g_eff), 0 "
        "when settled at g_eff)",
    )
    protocol: Literal["poured", "target", "fast"] = Field(
        "poured",
        description="poured: settle once with settle.friction and keep the packing it gives; "
        "target: settle with a friction searched so that the core packing fraction is "
        "container.packing_fraction within settle.target_tolerance (beds.py); fast: the same "
        "target from a denser start, at a friction predicted from the scene (settle.friction "
        "unused; lammps only; run/fast_packing.py, docs/scenes.md)",
    )
    target_tolerance: float = Field(
        0.02,
        gt=0.0,
        le=0.1,
        description="target protocol: accepted |phi_core - container.packing_fraction|",
    )
    max_attempts: int = Field(
        5, ge=1, le=20, description="target protocol: beds packed at most in the friction search"
    )
    packing_measure: Literal["centres", "volume"] = Field(
        "centres",
        description="the core packing fraction of record (result.json packing_fraction, and what "
        "the target protocol reaches): centres = bead centres in the core times a bead's volume, "
        "volume = the "
        "solid volume inside the core (analysis/bed_core.py; unbiased next to ordered walls). "
        "Both are recorded",
    )
    youngs_modulus_Pa: Optional[float] = Field(
        None,
        ge=1e2,
        le=1e12,
        description="E while the bed packs (None = the sink's E at the settling gravity); "
        "a softer bed packs in fewer steps and is re-equilibrated at the sink's E before release",
    )
    timestep_rayleigh_fraction: Optional[float] = Field(
        None,
        gt=0.0,
        le=10.0,
        description="with settle.youngs_modulus_Pa: the bed's dt as a fraction of its "
        "Rayleigh time (None = numerics.timestep_rayleigh_fraction); the bed then ignores "
        "numerics.timestep_s",
    )
    wall_loading: Literal["none", "gravity_ramp"] = Field(
        "none",
        description="before release (sink deck, the same bed): none = the bed as "
        "re-equilibrated; gravity_ramp = its weight taken off with the walls frictionless, then "
        "ramped back from 0 to g_eff against the walls' friction, so the walls carry part of the "
        "weight (Janssen's active state; opt-in, LAMMPS; docs/release.md)",
    )

    @model_serializer(mode="wrap")
    def _hash_stable_dump(self, handler):
        """Fields added after the first release are left out while at their defaults (see
        Numerics)."""
        return drop_added_defaults(handler(self), _SETTLE_ADDED_DEFAULTS)


_SETTLE_ADDED_DEFAULTS = {
    "protocol": "poured",
    "target_tolerance": 0.02,
    "max_attempts": 5,
    "youngs_modulus_Pa": None,
    "timestep_rayleigh_fraction": None,
    "packing_measure": "centres",
    "wall_loading": "none",
}
"""Settle fields added after the first release, with the defaults that keep old hashes and bed
keys."""


class Numerics(StrictModel):
    """Integration settings."""

    timestep_s: Optional[float] = Field(
        None,
        gt=0.0,
        le=1e-2,
        description="timestep (None = timestep_rayleigh_fraction of the Rayleigh time)",
    )
    timestep_rayleigh_fraction: float = Field(
        0.2, gt=0.0, le=10.0, description="timestep as a fraction of the Rayleigh time"
    )
    allow_unstable_timestep: bool = Field(
        False, description="accept a timestep above the stable limit (for tests)"
    )
    neighbor_skin_over_radius: float = Field(
        0.2, gt=0.0, le=4.0, description="neighbour skin as a fraction of the bead radius"
    )
    stiffness_policy: Literal["fixed_E", "constant_Pi", "Pi_floor"] = Field(
        "fixed_E",
        description="fixed_E: E as given; constant_Pi: E scaled with g_eff so Pi = E/(rho g r) is "
        "constant; Pi_floor: E lowered where Pi would exceed Pi_target (cheap low-g runs, still "
        "rigid)",
    )
    Pi_target: Optional[float] = Field(
        None,
        gt=1.0,
        le=1e12,
        description="Pi of constant_Pi (None = the Pi of the given E at Earth's g) "
        "or the floor of Pi_floor (required)",
    )
    pair_variant: Literal["granular", "gran_hertz_history"] = Field(
        "granular",
        description="LAMMPS pair style: granular (constant restitution) or the faster legacy "
        "gran/hertz/history",
    )
    neighbor_every_steps: int = Field(
        1,
        ge=1,
        le=100,
        description="neighbour-list rebuild test every this many steps (LAMMPS neigh_modify "
        "every; a list is rebuilt only when a bead moved more than half the skin)",
    )
    neighbor_delay_steps: int = Field(
        0,
        ge=0,
        le=1000,
        description="no neighbour-list rebuild within this many steps of the last one "
        "(LAMMPS neigh_modify delay)",
    )

    @model_serializer(mode="wrap")
    def _hash_stable_dump(self, handler):
        """Fields added after the first release are left out of dumps while at their defaults, so
        spec_hash and bed_key (hashes of the dump) of scenes that do not use them do not change:
        cached beds, run ids and committed decks stay valid."""
        return drop_added_defaults(handler(self), _NUMERICS_ADDED_DEFAULTS)


_NUMERICS_ADDED_DEFAULTS = {"neighbor_every_steps": 1, "neighbor_delay_steps": 0}
"""Numerics fields added after the first release, with the defaults that keep old hashes."""


class Stop(StrictModel):
    """When the run ends: the intruder at rest, on the floor, or out of time."""

    rest_speed_fraction: float = Field(
        0.01,
        gt=0.0,
        le=1.0,
        description="at rest when the window-mean speed < fraction * sqrt(g_eff R)",
    )
    rest_window_factor: float = Field(
        2.0, gt=0.0, le=100.0, description="rest window length in units of sqrt(R/g_eff)"
    )
    max_time_s: Optional[float] = Field(
        None,
        gt=0.0,
        le=1e4,
        description="sink-phase time limit (None = 20 sqrt(R/g_eff) + 6 sqrt(depth/g_eff))",
    )
    floor_margin_m: Optional[float] = Field(
        None,
        ge=0.0,
        le=1.0,
        description="reached_floor when the intruder's lowest point is this close to the floor "
        "(None = 2 r)",
    )
    fixed_run: bool = Field(False, description="ignore the rest criterion and run to max_time_s")


class Output(StrictModel):
    """What the sink run writes."""

    trajectory_interval_s: Optional[float] = Field(
        None,
        gt=0.0,
        le=1.0,
        description="intruder output interval (None = 1e-4 s sqrt(g/g_eff), 10 kHz at 1 g)",
    )
    thermo_interval_s: Optional[float] = Field(
        None,
        gt=0.0,
        le=10.0,
        description="engine thermo interval (None = 1/100 of the expected sink time)",
    )
    bed_dump_interval_s: Optional[float] = Field(
        None, gt=0.0, le=10.0, description="full-bed dump interval (None = no bed dump; opt-in)"
    )
    checkpoint_interval_s: Optional[float] = Field(
        None,
        gt=0.0,
        le=1e4,
        description="restart-point interval in simulated time (None = no checkpoints)",
    )
    snapshot_at_rest: bool = Field(
        False,
        description="write every atom (dump.rest.gz) once the sink run has "
        "stopped, for `sinkdem snapshot` (opt-in, LAMMPS)",
    )
    contact_forces: bool = Field(
        False,
        description="also write every contact (atom ids, distance, normal "
        "force; dump.contacts.gz) once the sink run has stopped: force chains in "
        "`sinkdem snapshot` (opt-in, LAMMPS; implies snapshot_at_rest)",
    )
    stress_profile: bool = Field(
        False,
        description="write every bead's stress and wall force "
        "just before release (dump.release.gz) and analyse them: stress "
        "against depth, the wall's load, Janssen's K and length "
        "(result.json stress_profile; opt-in, LAMMPS; docs/release.md)",
    )

    @property
    def rest_snapshot(self) -> bool:
        """The sink deck ends with a snapshot of every atom (and with contact_forces every
        contact)."""
        return self.snapshot_at_rest or self.contact_forces

    @model_serializer(mode="wrap")
    def _hash_stable_dump(self, handler):
        """Fields added after the first release are left out while at their defaults (see
        Numerics)."""
        return drop_added_defaults(handler(self), _OUTPUT_ADDED_DEFAULTS)


_OUTPUT_ADDED_DEFAULTS = {
    "snapshot_at_rest": False,
    "contact_forces": False,
    "stress_profile": False,
}
