"""The scene model: validated, frozen, SI units in every field name.

The sections of a scene are in scene/model_bodies.py (bead, material, intruder, container,
farfield, fit) and scene/model_steps.py (settle, numerics, stop, output); all are re-exported here.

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
from typing import Annotated, Any, Optional

from pydantic import (
    AfterValidator,
    BeforeValidator,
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
from orchestrator.scene.model_bodies import (
    SINK_ONLY_MATERIAL as SINK_ONLY_MATERIAL,
    Bead,
    Container,
    FarField,
    Fit,
    Intruder,
    Material,
    StrictModel,
    drop_added_defaults,
)
from orchestrator.scene.model_steps import Numerics, Output, Settle, Stop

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


class Scene(StrictModel):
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
