"""The scene's bodies: the beads and their contact law, the intruder, the container, and the
far-field freezing and fit settings (sections of the Scene of scene/model.py). The base model
`StrictModel` (forbid unknown keys, frozen) and `drop_added_defaults` (hash-stable dumps) live here
too: every section and the Scene build on them.
"""

from __future__ import annotations

from typing import Any, Literal, Optional

from pydantic import BaseModel, ConfigDict, Field, model_serializer


def drop_added_defaults(data: Any, added_defaults: dict) -> Any:
    """A model dump without the fields added after the first release that are at their defaults:
    spec_hash and bed_key (hashes of the dump) of scenes that do not use them stay as they were."""
    if isinstance(data, dict):
        for name, default in added_defaults.items():
            if data.get(name) == default:
                data.pop(name, None)
    return data


class StrictModel(BaseModel):
    model_config = ConfigDict(
        extra="forbid", frozen=True, validate_default=True, allow_inf_nan=False, strict=False
    )


class Bead(StrictModel):
    """The bed's beads: monodisperse spheres."""

    radius_m: float = Field(2.5e-3, gt=1e-5, le=0.05, description="bead radius r")
    density_kg_m3: float = Field(14.0, gt=0.1, le=2.0e4, description="bead material density rho")


class Material(StrictModel):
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
        "bed's depth; scene.numbers.linear_tangential_N_m); the bed packs with mindlin (LAMMPS)",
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


class Intruder(StrictModel):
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


class Container(StrictModel):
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


class FarField(StrictModel):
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


class Fit(StrictModel):
    """Settings of the per-run fits."""

    lambda_m: Optional[float] = Field(
        None, gt=0.0, le=1e3, description="lambda of Eq. 2 (None = container radius)"
    )
