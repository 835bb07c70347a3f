"""The scene model: validated, frozen, SI units in every field name.

A scene is one sink experiment: a bed of monodisperse beads in a cylinder, an
intruder released at rest on its free surface, gravity g_eff. Specs come from
TOML files or presets (``orchestrator/data/presets/*.toml``, see scene/load.py); a file may name
a ``base`` preset and override any field. Every field has its valid range,
and an invalid value raises :class:`SpecError` naming the key path, the value
and the range.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Annotated, Any, Literal, Optional

from pydantic import (
    AfterValidator,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    model_serializer,
    model_validator,
)

from orchestrator.core.errors import SpecError
from orchestrator.scene.bed_origin import check_bed_from
from orchestrator.scene.derived import (
    bead_count,
    bed_has_own_numerics,
    bed_timestep_s,
    bed_youngs_modulus_Pa,
    rayleigh_time_for_E_s,
    rayleigh_time_s,
    settle_gravity_m_s2,
    timestep_s,
)
from orchestrator.scene.gravity import G_EARTH_M_S2, parse_g_eff

MAX_STABLE_RAYLEIGH_FRACTION = 0.35
"""Largest timestep accepted without override, as a fraction of the Rayleigh time."""

NAME_RE = re.compile(r"^[A-Za-z][A-Za-z0-9_.-]{0,63}$")
NAME_RULE = "1-64 characters: a letter, then letters, digits, '_', '.', '-'"


def check_name(value: str, path: str = "name") -> str:
    """A name that may reach a file name or a deck comment: a strict identifier."""
    if not isinstance(value, str) or not NAME_RE.fullmatch(value):
        raise SpecError(
            f"{path} = {value!r}: not a valid name; valid: {NAME_RULE}",
            path=path,
            value=value,
            valid=NAME_RULE,
        )
    return value


def _name(v: Any) -> str:
    if not isinstance(v, str) or not NAME_RE.fullmatch(v):
        raise ValueError(f"not a valid name; valid: {NAME_RULE}")
    return v


def _no_control(v: Any) -> str:
    if not isinstance(v, str):
        raise ValueError("must be a string")
    if any(ord(ch) < 32 and ch != " " for ch in v) or "${" in v or "$(" in v:
        raise ValueError("must be one line of plain text (no control characters, '${' or '$(')")
    return v


Name = Annotated[str, AfterValidator(_name)]
Text = Annotated[str, BeforeValidator(_no_control), Field(max_length=500)]


def _gravity(v: Any) -> float:
    try:
        return parse_g_eff(v)
    except SpecError as exc:
        raise ValueError(str(exc).split(": ", 1)[-1]) from None


Gravity = Annotated[float, BeforeValidator(_gravity)]
BedFrom = Annotated[
    str, BeforeValidator(_no_control), Field(max_length=500), AfterValidator(check_bed_from)
]


def drop_added_defaults(data: Any, added_defaults: dict) -> Any:
    """A model dump without the fields added after the first release that are at their defaults:
    spec_hash and bed_key (hashes of the dump) of scenes that do not use them stay as they were."""
    if isinstance(data, dict):
        for name, default in added_defaults.items():
            if data.get(name) == default:
                data.pop(name, None)
    return data


class _Strict(BaseModel):
    model_config = ConfigDict(
        extra="forbid", frozen=True, validate_default=True, allow_inf_nan=False, strict=False
    )


class Bead(_Strict):
    """The bed's beads: monodisperse spheres."""

    radius_m: float = Field(2.5e-3, gt=1e-5, le=0.05, description="bead radius r")
    density_kg_m3: float = Field(14.0, gt=0.1, le=2.0e4, description="bead material density rho")


class Material(_Strict):
    """Contact model: Hertz normal force with constant restitution, Mindlin tangential spring."""

    youngs_modulus_Pa: float = Field(1e7, ge=1e2, le=1e12, description="Young's modulus E")
    poisson_ratio: float = Field(0.3, ge=0.0, lt=0.5, description="Poisson's ratio nu")
    restitution: float = Field(
        0.2, gt=0.0, le=1.0, description="normal coefficient of restitution e"
    )
    friction: float = Field(0.5, ge=0.0, le=10.0, description="Coulomb friction coefficient mu")
    kt_over_kn: float = Field(
        2.0 / 7.0, ge=0.0, le=2.0, description="tangential to normal stiffness ratio kt/kn"
    )
    gammat_over_gamman: float = Field(
        0.1, ge=0.0, le=2.0, description="tangential to normal damping ratio gamma_t/gamma_n"
    )
    rolling_friction: float = Field(
        0.0, ge=0.0, le=1.0, description="rolling-resistance coefficient (0 = off, opt-in)"
    )
    wall_friction: Optional[float] = Field(
        None,
        ge=0.0,
        le=10.0,
        description="friction of the container's wall and floor during the sink "
        "(None = friction); the bed packs with the material friction (a sink-only knob, LAMMPS)",
    )
    tangential_model: Literal["mindlin", "linear_history"] = Field(
        "mindlin",
        description="tangential spring during the sink: mindlin (k_t a, a the contact radius) or "
        "linear_history (a constant k_t, the Mindlin value at the contact radius of a bead loaded "
        "by half the "
        "bed's depth; variables.linear_tangential_N_m); the bed packs with mindlin (LAMMPS)",
    )
    tangential_law: Literal["paper", "liggghts"] = Field(
        "paper",
        description="tangential spring and damping of the sink: paper = material.kt_over_kn and "
        "material.gammat_over_gamman; liggghts = the shipped LIGGGHTS decks' law, kt/kn = "
        "3(1-nu)/(2-nu) "
        "(1.235 at nu = 0.3) and gamma_t = 0 (scene.derived.sink_tangential_ratios), for LAMMPS "
        "to sink "
        "with LIGGGHTS's contacts; the bed packs with the paper's law (a sink-only knob; what "
        "LIGGGHTS "
        "does anyway)",
    )

    @model_serializer(mode="wrap")
    def _hash_stable_dump(self, handler):
        """Fields added after the first release are left out while at their defaults (see
        Numerics)."""
        return drop_added_defaults(handler(self), _MATERIAL_ADDED_DEFAULTS)


_MATERIAL_ADDED_DEFAULTS = {
    "wall_friction": None,
    "tangential_model": "mindlin",
    "tangential_law": "paper",
}
SINK_ONLY_MATERIAL = ("wall_friction", "tangential_model", "tangential_law")
"""Material fields that act on the sink deck only: not part of the bed key."""


class Intruder(_Strict):
    """The sinking sphere, released at rest on the free surface."""

    radius_m: float = Field(0.02, gt=1e-5, le=1.0, description="intruder radius R")
    density_kg_m3: float = Field(700.0, gt=0.1, le=1.0e5, description="intruder density rho_int")
    release_gap_m: float = Field(
        0.0,
        ge=0.0,
        le=1.0,
        description="gap between the intruder's lowest point and the highest bead under it at "
        "release",
    )
    release_at: Literal["touch", "surface"] = Field(
        "touch",
        description="touch: released resting on the highest bead under it; surface: its "
        "lowest point at the bed's local mean surface (the beads' top envelope within R of the "
        "axis, at release), the beads it would overlap removed (opt-in, LAMMPS; docs/release.md)",
    )

    @model_serializer(mode="wrap")
    def _hash_stable_dump(self, handler):
        """Fields added after the first release are left out while at their defaults."""
        return drop_added_defaults(handler(self), {"release_at": "touch"})


class Container(_Strict):
    """Cylindrical container with a flat floor; its radius is the default lambda of the fits."""

    radius_m: float = Field(0.15, gt=1e-4, le=5.0, description="container (cylinder) radius")
    bed_depth_m: float = Field(0.26, gt=1e-4, le=5.0, description="target settled bed depth")
    packing_fraction: float = Field(
        0.62,
        ge=0.3,
        le=0.74,
        description="packing fraction used to size the bead count; with "
        "settle.protocol = 'target' the core packing the bed is made to reach",
    )


class Settle(_Strict):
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


class Numerics(_Strict):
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


class Stop(_Strict):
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


class Output(_Strict):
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


class FarField(_Strict):
    """Model only what the sink needs: beads far from the intruder's path are frozen at release
    (not integrated, no pair forces among themselves; they still push on the beads that move)."""

    frozen_outside_radius_m: Optional[float] = Field(
        None,
        gt=0.0,
        le=5.0,
        description="beads whose centre is farther than this from the axis at release "
        "are frozen (None = none)",
    )
    frozen_below_m: Optional[float] = Field(
        None,
        gt=0.0,
        le=5.0,
        description="beads whose centre is below this height above the floor at release "
        "are frozen (None = none)",
    )

    @property
    def active(self) -> bool:
        return self.frozen_outside_radius_m is not None or self.frozen_below_m is not None


class Fit(_Strict):
    """Settings of the per-run fits."""

    lambda_m: Optional[float] = Field(
        None, gt=0.0, le=1e3, description="lambda of Eq. 2 (None = container radius)"
    )


class Scene(_Strict):
    """One sink experiment. Build with :func:`load_scene`; every field is validated."""

    name: Name = Field(description="scene name (file-name safe)")
    description: Text = Field("", description="free text; never reaches a deck")
    label: Optional[Name] = Field(None, description="run label (file-name safe)")
    g_eff_m_s2: Gravity = Field(G_EARTH_M_S2, description="effective gravity g_eff")
    seed: int = Field(1, ge=1, le=2**31 - 1, description="random seed of the bed packing")
    bead: Bead = Bead()
    material: Material = Material()
    intruder: Intruder = Intruder()
    container: Container = Container()
    settle: Settle = Settle()
    numerics: Numerics = Numerics()
    stop: Stop = Stop()
    output: Output = Output()
    fit: Fit = Fit()
    farfield: FarField = FarField()
    templates: Optional[str] = Field(
        None,
        description="user template folder searched before the shipped "
        "templates (relative to the scene file); --templates overrides it",
    )
    bed_from: Optional[BedFrom] = Field(
        None,
        description="the bed of the run when not the one this scene packs on the run's backend: "
        "'lammps' "
        "or 'liggghts' (the bed this scene packs on that backend; a sink on the other engine's "
        "bed), a bed key "
        "(16 hex digits, from the bed cache), or a bed folder or run folder (relative to the "
        "scene file); "
        "its bed key is part of the run id (scene/bed_origin.py; --bed-from on the command line)",
    )

    @model_serializer(mode="wrap")
    def _hash_stable_dump(self, handler):
        """Tables added after the first release are left out while at their defaults, so spec_hash
        of scenes that do not use them does not change (see Numerics)."""
        return drop_added_defaults(handler(self), {"farfield": _FARFIELD_DEFAULT, "bed_from": None})

    @model_validator(mode="after")
    def _contact_law_checks(self) -> "Scene":
        m = self.material
        legacy_pair = self.numerics.pair_variant != "granular"
        if m.tangential_law != "paper" and (m.rolling_friction > 0 or legacy_pair):
            raise ValueError(
                "material.tangential_law = 'liggghts' takes LIGGGHTS's tangential spring and "
                "damping into "
                "LAMMPS's pair granular; it has no rolling (LIGGGHTS's cdt is not LAMMPS's sds) "
                "and no legacy "
                "pair; valid: material.rolling_friction = 0 and numerics.pair_variant = 'granular'"
            )
        return self

    @model_validator(mode="after")
    def _cross_checks(self) -> "Scene":
        """Geometry: a template folder that exists, an intruder no smaller than a bead, a container
        and bed with room for both, and far-field freezing clear of the intruder."""
        if self.templates is not None and not Path(self.templates).is_dir():
            raise ValueError(
                f"templates = {self.templates!r}: not a directory; valid: an existing folder "
                "of template overrides (see `sinkdem templates list`)"
            )
        r, R = self.bead.radius_m, self.intruder.radius_m
        lam = self.container.radius_m
        if R < r:
            raise ValueError(
                f"intruder.radius_m = {R!r} is smaller than bead.radius_m = {r!r}; "
                f"valid: intruder.radius_m >= bead.radius_m"
            )
        if lam < R + 4 * r:
            raise ValueError(
                f"container.radius_m = {lam!r} is too narrow for the intruder (radius {R!r} m) and "
                f"beads (radius {r!r} m); valid: container.radius_m >= intruder.radius_m + 4 "
                f"bead.radius_m = {R + 4 * r:.6g} m"
            )
        if self.container.bed_depth_m < 4 * r:
            raise ValueError(
                f"container.bed_depth_m = {self.container.bed_depth_m!r} is under four bead radii; "
                f"valid: container.bed_depth_m >= {4 * r:.6g} m"
            )
        ff = self.farfield
        if ff.frozen_outside_radius_m is not None and ff.frozen_outside_radius_m < R + 4 * r:
            raise ValueError(
                f"farfield.frozen_outside_radius_m = {ff.frozen_outside_radius_m!r} leaves no "
                f"room to move "
                f"beside the intruder; valid: >= intruder.radius_m + 4 bead.radius_m = "
                f"{R + 4 * r:.6g} m"
            )
        if (
            ff.frozen_below_m is not None
            and ff.frozen_below_m >= self.container.bed_depth_m - 2 * R
        ):
            raise ValueError(
                f"farfield.frozen_below_m = {ff.frozen_below_m!r} freezes the beads the intruder "
                f"sinks into; "
                f"valid: < container.bed_depth_m - 2 intruder.radius_m = "
                f"{self.container.bed_depth_m - 2 * R:.6g} m"
            )
        return self

    @model_validator(mode="after")
    def _count_and_timestep_checks(self) -> "Scene":
        """Pi_target with the Pi_floor policy, 10 to 5e7 beads, and the bed's and the sink's
        timesteps (at the worse of settle and sink gravity) within the stable fraction of the
        Rayleigh time."""
        if self.numerics.stiffness_policy == "Pi_floor" and self.numerics.Pi_target is None:
            raise ValueError(
                "numerics.Pi_target is required with numerics.stiffness_policy = 'Pi_floor'; "
                "valid: a number > 1 (the Pi below which E is not lowered)"
            )
        n = bead_count(self)
        if not (10 <= n <= 50_000_000):
            raise ValueError(
                f"container gives {n} beads; valid: 10 to 5e7 beads "
                f"(change container.radius_m, container.bed_depth_m or bead.radius_m)"
            )
        g_worst = max(
            (self.g_eff_m_s2, settle_gravity_m_s2(self)),
            key=lambda g: timestep_s(self, g) / rayleigh_time_s(self, g),
        )
        bed_frac = bed_timestep_s(self) / rayleigh_time_for_E_s(self, bed_youngs_modulus_Pa(self))
        if (
            bed_has_own_numerics(self)
            and bed_frac > MAX_STABLE_RAYLEIGH_FRACTION
            and not self.numerics.allow_unstable_timestep
        ):
            raise ValueError(
                f"bed timestep {bed_timestep_s(self):.6g} s is {bed_frac:.3g} of the bed's "
                f"Rayleigh time "
                f"(settle.youngs_modulus_Pa = {bed_youngs_modulus_Pa(self):.6g} Pa); valid: <= "
                f"{MAX_STABLE_RAYLEIGH_FRACTION} of it, a stiffer settle.youngs_modulus_Pa needs "
                f"a smaller "
                f"numerics.timestep_s, or set numerics.allow_unstable_timestep = true"
            )
        frac = timestep_s(self, g_worst) / rayleigh_time_s(self, g_worst)
        if frac > MAX_STABLE_RAYLEIGH_FRACTION and not self.numerics.allow_unstable_timestep:
            raise ValueError(
                f"timestep {timestep_s(self, g_worst):.6g} s is {frac:.3g} of the Rayleigh time "
                f"{rayleigh_time_s(self, g_worst):.6g} s; valid: <= "
                f"{MAX_STABLE_RAYLEIGH_FRACTION} of it "
                f"(<= {MAX_STABLE_RAYLEIGH_FRACTION * rayleigh_time_s(self, g_worst):.6g} s), "
                f"or set numerics.allow_unstable_timestep = true"
            )
        return self

    @model_validator(mode="after")
    def _release_checks(self) -> "Scene":
        """The opt-in steps at release (sink_release.in.j2) and what they cannot go with."""
        steps = [
            name
            for name, on in (
                ("output.stress_profile", self.output.stress_profile),
                ("settle.wall_loading", self.settle.wall_loading != "none"),
                ("intruder.release_at", self.intruder.release_at != "touch"),
            )
            if on
        ]
        if steps and self.output.rest_snapshot:
            raise ValueError(
                f"{steps[0]} and output.snapshot_at_rest / output.contact_forces "
                "render different sink decks; valid: one of them per run"
            )
        if self.settle.wall_loading != "none" and self.numerics.pair_variant != "granular":
            raise ValueError(
                "settle.wall_loading = 'gravity_ramp' needs numerics.pair_variant = "
                "'granular'; valid: 'none' with gran_hertz_history"
            )
        return self


_FARFIELD_DEFAULT = {"frozen_outside_radius_m": None, "frozen_below_m": None}
