"""Scene specs: validated, frozen, SI units in every field name.

A scene is one sink experiment: a bed of monodisperse beads in a cylinder, an
intruder released at rest on its free surface, gravity g_eff. Specs come from
TOML files or presets (``orchestrator/data/presets/*.toml``); a file may name
a ``base`` preset and override any field. Every field has its valid range,
and an invalid value raises :class:`SpecError` naming the key path, the value
and the range.
"""
from __future__ import annotations

import hashlib
import json
import math
import re
import tomllib
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Literal, Optional

from pydantic import (AfterValidator, BaseModel, BeforeValidator, ConfigDict, Field,
                      ValidationError, model_serializer, model_validator)

from orchestrator.core.errors import SpecError
from orchestrator.scene.fingerprint import templates_fingerprint
from orchestrator.scene.gravity import G_EARTH_M_S2, parse_g_eff

MAX_STABLE_RAYLEIGH_FRACTION = 0.35
"""Largest timestep accepted without override, as a fraction of the Rayleigh time."""

NAME_RE = re.compile(r"^[A-Za-z][A-Za-z0-9_.-]{0,63}$")
NAME_RULE = "1-64 characters: a letter, then letters, digits, '_', '.', '-'"


def check_name(value: str, path: str = "name") -> str:
    """A name that may reach a file name or a deck comment: a strict identifier."""
    if not isinstance(value, str) or not NAME_RE.fullmatch(value):
        raise SpecError(f"{path} = {value!r}: not a valid name; valid: {NAME_RULE}",
                        path=path, value=value, valid=NAME_RULE)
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


def drop_added_defaults(data: Any, added_defaults: dict) -> Any:
    """A model dump without the fields added after the first release that are at their defaults:
    spec_hash and bed_key (hashes of the dump) of scenes that do not use them stay as they were."""
    if isinstance(data, dict):
        for name, default in added_defaults.items():
            if data.get(name) == default:
                data.pop(name, None)
    return data


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=True,
                              allow_inf_nan=False, strict=False)


class Bead(_Strict):
    """The bed's beads: monodisperse spheres."""
    radius_m: float = Field(2.5e-3, gt=1e-5, le=0.05, description="bead radius r")
    density_kg_m3: float = Field(14.0, gt=0.1, le=2.0e4, description="bead material density rho")


class Material(_Strict):
    """Contact model: Hertz normal force with constant restitution, Mindlin tangential spring."""
    youngs_modulus_Pa: float = Field(1e7, ge=1e2, le=1e12, description="Young's modulus E")
    poisson_ratio: float = Field(0.3, ge=0.0, lt=0.5, description="Poisson's ratio nu")
    restitution: float = Field(0.2, gt=0.0, le=1.0, description="normal coefficient of restitution e")
    friction: float = Field(0.5, ge=0.0, le=10.0, description="Coulomb friction coefficient mu")
    kt_over_kn: float = Field(2.0 / 7.0, ge=0.0, le=2.0,
                              description="tangential to normal stiffness ratio kt/kn")
    gammat_over_gamman: float = Field(0.1, ge=0.0, le=2.0,
                                      description="tangential to normal damping ratio gamma_t/gamma_n")
    rolling_friction: float = Field(0.0, ge=0.0, le=1.0,
                                    description="rolling-resistance coefficient (0 = off, opt-in)")
    wall_friction: Optional[float] = Field(
        None, ge=0.0, le=10.0, description="friction of the container's wall and floor during the sink "
        "(None = friction); the bed packs with the material friction (a sink-only knob, LAMMPS)")
    tangential_model: Literal["mindlin", "linear_history"] = Field(
        "mindlin", description="tangential spring during the sink: mindlin (k_t a, a the contact radius) or "
        "linear_history (a constant k_t, the Mindlin value at the contact radius of a bead loaded by half the "
        "bed's depth; variables.linear_tangential_N_m); the bed packs with mindlin (LAMMPS)")

    @model_serializer(mode="wrap")
    def _hash_stable_dump(self, handler):
        """Fields added after the first release are left out while at their defaults (see Numerics)."""
        return drop_added_defaults(handler(self), _MATERIAL_ADDED_DEFAULTS)


_MATERIAL_ADDED_DEFAULTS = {"wall_friction": None, "tangential_model": "mindlin"}
SINK_ONLY_MATERIAL = ("wall_friction", "tangential_model")
"""Material fields that act on the sink deck only: not part of the bed key."""


class Intruder(_Strict):
    """The sinking sphere, released at rest on the free surface."""
    radius_m: float = Field(0.02, gt=1e-5, le=1.0, description="intruder radius R")
    density_kg_m3: float = Field(700.0, gt=0.1, le=1.0e5, description="intruder density rho_int")
    release_gap_m: float = Field(0.0, ge=0.0, le=1.0,
                                 description="gap between the intruder's lowest point and the highest bead under it at release")


class Container(_Strict):
    """Cylindrical container with a flat floor; its radius is the default lambda of the fits."""
    radius_m: float = Field(0.15, gt=1e-4, le=5.0, description="container (cylinder) radius")
    bed_depth_m: float = Field(0.26, gt=1e-4, le=5.0, description="target settled bed depth")
    packing_fraction: float = Field(0.62, ge=0.3, le=0.74,
                                    description="packing fraction used to size the bead count; with "
                                    "settle.protocol = 'target' the core packing the bed is made to reach")


class Settle(_Strict):
    """How the bed is packed and settled before the intruder is released."""
    gravity: Literal["earth", "g_eff"] = Field(
        "earth", description="settle at Earth's g then re-equilibrate at g_eff (experiment), or settle at g_eff")
    insert_packing_fraction: float = Field(0.35, gt=0.05, le=0.45,
                                           description="packing fraction of the random insertion column")
    friction: Optional[float] = Field(None, ge=0.0, le=10.0,
                                      description="friction while settling (None = material friction); lower gives denser beds")
    ke_per_bead_threshold: float = Field(1e-5, gt=0.0, le=1.0,
                                         description="bed at rest when mean KE per bead < threshold * m_bead g r")
    max_time_s: Optional[float] = Field(None, gt=0.0, le=1e3,
                                        description="settling time limit (None = 20 free-fall times of the insertion column)")
    equilibrate_time_s: Optional[float] = Field(None, ge=0.0, le=1e3,
                                                description="re-equilibration at g_eff before release (None = 0.25 sqrt(depth/g_eff))")
    protocol: Literal["poured", "target"] = Field(
        "poured", description="poured: settle once with settle.friction and keep the packing it gives; "
        "target: settle with a friction searched so that the core packing fraction is "
        "container.packing_fraction within settle.target_tolerance (beds.py)")
    target_tolerance: float = Field(0.02, gt=0.0, le=0.1,
                                    description="target protocol: accepted |phi_core - container.packing_fraction|")
    max_attempts: int = Field(5, ge=1, le=20, description="target protocol: beds packed at most in the friction search")
    youngs_modulus_Pa: Optional[float] = Field(
        None, ge=1e2, le=1e12, description="E while the bed packs (None = the sink's E at the settling gravity); "
        "a softer bed packs in fewer steps and is re-equilibrated at the sink's E before release")
    timestep_rayleigh_fraction: Optional[float] = Field(
        None, gt=0.0, le=10.0, description="with settle.youngs_modulus_Pa: the bed's dt as a fraction of its "
        "Rayleigh time (None = numerics.timestep_rayleigh_fraction); the bed then ignores numerics.timestep_s")

    @model_serializer(mode="wrap")
    def _hash_stable_dump(self, handler):
        """Fields added after the first release are left out while at their defaults (see Numerics)."""
        return drop_added_defaults(handler(self), _SETTLE_ADDED_DEFAULTS)


_SETTLE_ADDED_DEFAULTS = {"protocol": "poured", "target_tolerance": 0.02, "max_attempts": 5,
                          "youngs_modulus_Pa": None, "timestep_rayleigh_fraction": None}
"""Settle fields added after the first release, with the defaults that keep old hashes and bed keys."""


class Numerics(_Strict):
    """Integration settings."""
    timestep_s: Optional[float] = Field(None, gt=0.0, le=1e-2,
                                        description="timestep (None = timestep_rayleigh_fraction of the Rayleigh time)")
    timestep_rayleigh_fraction: float = Field(0.2, gt=0.0, le=10.0,
                                              description="timestep as a fraction of the Rayleigh time")
    allow_unstable_timestep: bool = Field(False, description="accept a timestep above the stable limit (for tests)")
    neighbor_skin_over_radius: float = Field(0.2, gt=0.0, le=4.0,
                                             description="neighbour skin as a fraction of the bead radius")
    stiffness_policy: Literal["fixed_E", "constant_Pi", "Pi_floor"] = Field(
        "fixed_E", description="fixed_E: E as given; constant_Pi: E scaled with g_eff so Pi = E/(rho g r) is "
        "constant; Pi_floor: E lowered where Pi would exceed Pi_target (cheap low-g runs, still rigid)")
    Pi_target: Optional[float] = Field(None, gt=1.0, le=1e12,
                                       description="Pi of constant_Pi (None = the Pi of the given E at Earth's g) "
                                       "or the floor of Pi_floor (required)")
    pair_variant: Literal["granular", "gran_hertz_history"] = Field(
        "granular", description="LAMMPS pair style: granular (constant restitution) or the faster legacy gran/hertz/history")
    neighbor_every_steps: int = Field(1, ge=1, le=100,
                                      description="neighbour-list rebuild test every this many steps (LAMMPS neigh_modify "
                                      "every; a list is rebuilt only when a bead moved more than half the skin)")
    neighbor_delay_steps: int = Field(0, ge=0, le=1000,
                                      description="no neighbour-list rebuild within this many steps of the last one "
                                      "(LAMMPS neigh_modify delay)")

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
    rest_speed_fraction: float = Field(0.01, gt=0.0, le=1.0,
                                       description="at rest when the window-mean speed < fraction * sqrt(g_eff R)")
    rest_window_factor: float = Field(2.0, gt=0.0, le=100.0,
                                      description="rest window length in units of sqrt(R/g_eff)")
    max_time_s: Optional[float] = Field(None, gt=0.0, le=1e4,
                                        description="sink-phase time limit (None = 40 sqrt(R/g_eff) + 12 sqrt(depth/g_eff))")
    floor_margin_m: Optional[float] = Field(None, ge=0.0, le=1.0,
                                            description="reached_floor when the intruder's lowest point is this close to the floor (None = 2 r)")
    fixed_run: bool = Field(False, description="ignore the rest criterion and run to max_time_s")


class Output(_Strict):
    """What the sink run writes."""
    trajectory_interval_s: Optional[float] = Field(
        None, gt=0.0, le=1.0, description="intruder output interval (None = 1e-4 s sqrt(g/g_eff), 10 kHz at 1 g)")
    thermo_interval_s: Optional[float] = Field(None, gt=0.0, le=10.0,
                                               description="engine thermo interval (None = 1/100 of the expected sink time)")
    bed_dump_interval_s: Optional[float] = Field(None, gt=0.0, le=10.0,
                                                 description="full-bed dump interval (None = no bed dump; opt-in)")
    checkpoint_interval_s: Optional[float] = Field(None, gt=0.0, le=1e4,
                                                   description="restart-point interval in simulated time (None = no checkpoints)")


class FarField(_Strict):
    """Model only what the sink needs: beads far from the intruder's path are frozen at release
    (not integrated, no pair forces among themselves; they still push on the beads that move)."""
    frozen_outside_radius_m: Optional[float] = Field(
        None, gt=0.0, le=5.0, description="beads whose centre is farther than this from the axis at release "
        "are frozen (None = none)")
    frozen_below_m: Optional[float] = Field(
        None, gt=0.0, le=5.0, description="beads whose centre is below this height above the floor at release "
        "are frozen (None = none)")

    @property
    def active(self) -> bool:
        return self.frozen_outside_radius_m is not None or self.frozen_below_m is not None


class Fit(_Strict):
    """Settings of the per-run fits."""
    lambda_m: Optional[float] = Field(None, gt=0.0, le=1e3,
                                      description="lambda of Eq. 2 (None = container radius)")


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
    templates: Optional[str] = Field(None, description="user template folder searched before the shipped "
                                     "templates (relative to the scene file); --templates overrides it")

    @model_serializer(mode="wrap")
    def _hash_stable_dump(self, handler):
        """Tables added after the first release are left out while at their defaults, so spec_hash
        of scenes that do not use them does not change (see Numerics)."""
        return drop_added_defaults(handler(self), {"farfield": _FARFIELD_DEFAULT})

    @model_validator(mode="after")
    def _cross_checks(self) -> "Scene":
        if self.templates is not None and not Path(self.templates).is_dir():
            raise ValueError(f"templates = {self.templates!r}: not a directory; valid: an existing folder "
                             "of template overrides (see `sinkdem templates list`)")
        r, R = self.bead.radius_m, self.intruder.radius_m
        lam = self.container.radius_m
        if R < r:
            raise ValueError(f"intruder.radius_m = {R!r} is smaller than bead.radius_m = {r!r}; "
                             f"valid: intruder.radius_m >= bead.radius_m")
        if lam < R + 4 * r:
            raise ValueError(
                f"container.radius_m = {lam!r} is too narrow for the intruder (radius {R!r} m) and "
                f"beads (radius {r!r} m); valid: container.radius_m >= intruder.radius_m + 4 bead.radius_m = {R + 4 * r:.6g} m")
        if self.container.bed_depth_m < 4 * r:
            raise ValueError(f"container.bed_depth_m = {self.container.bed_depth_m!r} is under four bead radii; "
                             f"valid: container.bed_depth_m >= {4 * r:.6g} m")
        ff = self.farfield
        if ff.frozen_outside_radius_m is not None and ff.frozen_outside_radius_m < R + 4 * r:
            raise ValueError(
                f"farfield.frozen_outside_radius_m = {ff.frozen_outside_radius_m!r} leaves no room to move "
                f"beside the intruder; valid: >= intruder.radius_m + 4 bead.radius_m = {R + 4 * r:.6g} m")
        if ff.frozen_below_m is not None and ff.frozen_below_m >= self.container.bed_depth_m - 2 * R:
            raise ValueError(
                f"farfield.frozen_below_m = {ff.frozen_below_m!r} freezes the beads the intruder sinks into; "
                f"valid: < container.bed_depth_m - 2 intruder.radius_m = "
                f"{self.container.bed_depth_m - 2 * R:.6g} m")
        if self.numerics.stiffness_policy == "Pi_floor" and self.numerics.Pi_target is None:
            raise ValueError("numerics.Pi_target is required with numerics.stiffness_policy = 'Pi_floor'; "
                             "valid: a number > 1 (the Pi below which E is not lowered)")
        n = bead_count(self)
        if not (10 <= n <= 50_000_000):
            raise ValueError(f"container gives {n} beads; valid: 10 to 5e7 beads "
                             f"(change container.radius_m, container.bed_depth_m or bead.radius_m)")
        g_worst = max((self.g_eff_m_s2, settle_gravity_m_s2(self)),
                      key=lambda g: timestep_s(self, g) / rayleigh_time_s(self, g))
        bed_frac = bed_timestep_s(self) / rayleigh_time_for_E_s(self, bed_youngs_modulus_Pa(self))
        if (bed_has_own_numerics(self) and bed_frac > MAX_STABLE_RAYLEIGH_FRACTION
                and not self.numerics.allow_unstable_timestep):
            raise ValueError(
                f"bed timestep {bed_timestep_s(self):.6g} s is {bed_frac:.3g} of the bed's Rayleigh time "
                f"(settle.youngs_modulus_Pa = {bed_youngs_modulus_Pa(self):.6g} Pa); valid: <= "
                f"{MAX_STABLE_RAYLEIGH_FRACTION} of it, a stiffer settle.youngs_modulus_Pa needs a smaller "
                f"numerics.timestep_s, or set numerics.allow_unstable_timestep = true")
        frac = timestep_s(self, g_worst) / rayleigh_time_s(self, g_worst)
        if frac > MAX_STABLE_RAYLEIGH_FRACTION and not self.numerics.allow_unstable_timestep:
            raise ValueError(
                f"timestep {timestep_s(self, g_worst):.6g} s is {frac:.3g} of the Rayleigh time "
                f"{rayleigh_time_s(self, g_worst):.6g} s; valid: <= {MAX_STABLE_RAYLEIGH_FRACTION} of it "
                f"(<= {MAX_STABLE_RAYLEIGH_FRACTION * rayleigh_time_s(self, g_worst):.6g} s), "
                f"or set numerics.allow_unstable_timestep = true")
        return self


_FARFIELD_DEFAULT = {"frozen_outside_radius_m": None, "frozen_below_m": None}


# ---------------------------------------------------------------- derived quantities


def bead_mass_kg(s: Scene) -> float:
    """m_b = 4/3 pi r^3 rho."""
    return 4.0 / 3.0 * math.pi * s.bead.radius_m ** 3 * s.bead.density_kg_m3


def intruder_mass_kg(s: Scene) -> float:
    """m = 4/3 pi R^3 rho_int."""
    return 4.0 / 3.0 * math.pi * s.intruder.radius_m ** 3 * s.intruder.density_kg_m3


def bead_count(s: Scene) -> int:
    """N = phi pi lambda^2 H / (4/3 pi r^3): beads that fill the target depth at the target packing."""
    v_bed = math.pi * s.container.radius_m ** 2 * s.container.bed_depth_m
    return int(round(s.container.packing_fraction * v_bed / (4.0 / 3.0 * math.pi * s.bead.radius_m ** 3)))


def youngs_modulus_used_Pa(s: Scene, g_m_s2: float | None = None) -> float:
    """E the decks use at gravity g (default g_eff): as given (fixed_E), E = Pi rho g r
    (constant_Pi), or min(E, Pi_target rho g r) (Pi_floor)."""
    g = s.g_eff_m_s2 if g_m_s2 is None else g_m_s2
    if s.numerics.stiffness_policy == "fixed_E":
        return s.material.youngs_modulus_Pa
    if s.numerics.stiffness_policy == "Pi_floor":
        return min(s.material.youngs_modulus_Pa, s.numerics.Pi_target * s.bead.density_kg_m3 * g * s.bead.radius_m)
    pi_target = s.numerics.Pi_target or s.material.youngs_modulus_Pa / (
        s.bead.density_kg_m3 * G_EARTH_M_S2 * s.bead.radius_m)
    return pi_target * s.bead.density_kg_m3 * g * s.bead.radius_m


def bed_youngs_modulus_Pa(s: Scene) -> float:
    """E the bed packs with: settle.youngs_modulus_Pa, else the sink's rule at the settling gravity."""
    if s.settle.youngs_modulus_Pa is not None:
        return s.settle.youngs_modulus_Pa
    return youngs_modulus_used_Pa(s, settle_gravity_m_s2(s))


def rayleigh_time_for_E_s(s: Scene, youngs_modulus_Pa: float) -> float:
    """T_R = pi r sqrt(rho / G) / (0.1631 nu + 0.8766), G = E / (2 (1 + nu))."""
    nu = s.material.poisson_ratio
    shear_Pa = youngs_modulus_Pa / (2.0 * (1.0 + nu))
    return math.pi * s.bead.radius_m * math.sqrt(s.bead.density_kg_m3 / shear_Pa) / (0.1631 * nu + 0.8766)


def bed_has_own_numerics(s: Scene) -> bool:
    """True when the bed packs with its own E (settle.youngs_modulus_Pa) and so its own dt rule."""
    return s.settle.youngs_modulus_Pa is not None


def bed_timestep_s(s: Scene) -> float:
    """dt of the bed deck. With its own E: f T_R(E_bed), f = settle.timestep_rayleigh_fraction (or
    numerics'); otherwise as the sink: numerics.timestep_s if given, else f T_R(E_bed)."""
    if bed_has_own_numerics(s):
        f = s.settle.timestep_rayleigh_fraction or s.numerics.timestep_rayleigh_fraction
        return f * rayleigh_time_for_E_s(s, bed_youngs_modulus_Pa(s))
    if s.numerics.timestep_s is not None:
        return s.numerics.timestep_s
    return s.numerics.timestep_rayleigh_fraction * rayleigh_time_for_E_s(s, bed_youngs_modulus_Pa(s))


def stiffness_number_Pi(s: Scene, g_m_s2: float | None = None) -> float:
    """Pi = E / (rho g r): the only stiffness group with gravity and Hertz contacts."""
    g = s.g_eff_m_s2 if g_m_s2 is None else g_m_s2
    return youngs_modulus_used_Pa(s, g) / (s.bead.density_kg_m3 * g * s.bead.radius_m)


def rayleigh_time_s(s: Scene, g_m_s2: float | None = None) -> float:
    """T_R = pi r sqrt(rho / G) / (0.1631 nu + 0.8766), G = E / (2 (1 + nu)), E used at gravity g."""
    return rayleigh_time_for_E_s(s, youngs_modulus_used_Pa(s, g_m_s2))


def timestep_s(s: Scene, g_m_s2: float | None = None) -> float:
    """dt: given, or a fraction of the Rayleigh time (which scales with E^-1/2)."""
    if s.numerics.timestep_s is not None:
        return s.numerics.timestep_s
    return s.numerics.timestep_rayleigh_fraction * rayleigh_time_s(s, g_m_s2)


def settle_gravity_m_s2(s: Scene) -> float:
    return G_EARTH_M_S2 if s.settle.gravity == "earth" else s.g_eff_m_s2


def lambda_m(s: Scene) -> float:
    """lambda of Eq. 2: the container radius unless overridden."""
    return s.fit.lambda_m if s.fit.lambda_m is not None else s.container.radius_m


def sink_time_scale_s(s: Scene) -> float:
    """sqrt(R / g_eff): the intruder's free-fall time over its own radius."""
    return math.sqrt(s.intruder.radius_m / s.g_eff_m_s2)


def expected_sink_time_s(s: Scene) -> float:
    """A-priori t_sink for progress bars and cost estimates: 5 sqrt(R / g_eff) (the presets' seed-1 runs
    at 1 g measured 5.0-6.1 sqrt(R/g); docs/scenes.md)."""
    return 5.0 * sink_time_scale_s(s)


# ---------------------------------------------------------------- loading


def _presets_dir():
    return resources.files("orchestrator").joinpath("data/presets")


def preset_names() -> list[str]:
    return sorted(p.name[:-5] for p in _presets_dir().iterdir() if p.name.endswith(".toml"))


def _read_toml(path: Path | str, what: str) -> dict:
    p = Path(path)
    if not p.is_file():
        raise SpecError(f"{what} {str(p)!r}: file does not exist; valid: a preset name "
                        f"({', '.join(preset_names())}) or an existing TOML file",
                        path=what, value=str(p), valid="existing file")
    try:
        return tomllib.loads(p.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f"{p}: TOML syntax error: {exc}", path=str(p), value=None, valid="TOML") from None
    except UnicodeDecodeError:
        raise SpecError(f"{p}: not a UTF-8 text file", path=str(p), value=None, valid="TOML") from None


def _preset_data(name: str) -> dict:
    f = _presets_dir().joinpath(f"{name}.toml")
    return tomllib.loads(f.read_text())


def _deep_merge(base: dict, over: dict) -> dict:
    out = dict(base)
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _deep_merge(out[k], v)
        else:
            out[k] = v
    return out


def scene_data(source: str | Path | dict, _depth: int = 0) -> dict:
    """Raw (unvalidated) scene dict from a preset name, TOML path or dict, with `base` resolved."""
    if _depth > 8:
        raise SpecError("base: presets nest more than 8 deep", path="base", value=None, valid="<= 8 levels")
    if isinstance(source, dict):
        data = dict(source)
    elif isinstance(source, str) and source in preset_names():
        data = _preset_data(source)
    elif isinstance(source, (str, Path)) and (str(source).endswith(".toml") or Path(source).exists()):
        data = _read_toml(source, "scene")
        if isinstance(data.get("templates"), str) and not Path(data["templates"]).is_absolute():
            data["templates"] = str(Path(source).resolve().parent / data["templates"])
    else:
        raise SpecError(f"scene {str(source)!r}: not a preset or a TOML file; valid: "
                        f"{', '.join(preset_names())} or a path to a .toml file",
                        path="scene", value=str(source), valid="preset or file")
    if "base" in data:
        base = data.pop("base")
        if not isinstance(base, str) or base not in preset_names():
            raise SpecError(f"base = {base!r}: unknown preset; valid: {', '.join(preset_names())}",
                            path="base", value=base, valid=", ".join(preset_names()))
        data = _deep_merge(scene_data(base, _depth + 1), data)
    if "g_eff" in data:
        if "g_eff_m_s2" in data:
            raise SpecError("g_eff and g_eff_m_s2 both given; valid: one of them",
                            path="g_eff", value=data["g_eff"], valid="one of g_eff, g_eff_m_s2")
        data["g_eff_m_s2"] = data.pop("g_eff")
    return data


def parse_set(item: str) -> tuple[str, Any]:
    """Parse one ``--set key.path=value``; the value is read as a TOML value (number, bool, string)."""
    if "=" not in item:
        raise SpecError(f"--set {item!r}: expected key=value", path="--set", value=item, valid="key=value")
    key, raw = item.split("=", 1)
    key = key.strip()
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*", key):
        raise SpecError(f"--set {item!r}: bad key {key!r}; valid: dotted field names like intruder.radius_m",
                        path="--set", value=item, valid="dotted field name")
    raw = raw.strip()
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw  # a bare word: a string (validated by the field it lands in)
    return key, value


def apply_sets(data: dict, sets: list[tuple[str, Any]]) -> dict:
    data = json.loads(json.dumps(data))  # deep copy of plain data
    for key, value in sets:
        parts = key.split(".")
        if parts[0] == "g_eff":
            parts[0] = "g_eff_m_s2"
        node = data
        for p in parts[:-1]:
            nxt = node.setdefault(p, {})
            if not isinstance(nxt, dict):
                raise SpecError(f"--set {key}: {p} is not a table", path=key, value=value, valid="a field path")
            node = nxt
        node[parts[-1]] = value
    return data


def load_scene(source: str | Path | dict, *, sets: list[str] | None = None,
               g_eff: object = None, seed: int | None = None) -> Scene:
    """Resolve a scene: preset or TOML file, then ``--set`` overrides, then --g-eff and --seed."""
    data = scene_data(source)
    pairs = [parse_set(s) for s in (sets or [])]
    if g_eff is not None:
        pairs.append(("g_eff_m_s2", parse_g_eff(g_eff, path="--g-eff")))
    if seed is not None:
        pairs.append(("seed", seed))
    data = apply_sets(data, pairs)
    return validate_scene(data)


def validate_scene(data: dict) -> Scene:
    try:
        return Scene.model_validate(data)
    except ValidationError as exc:
        raise spec_error_from(exc, Scene) from None


def _field_range(model: type[BaseModel], loc: tuple) -> str:
    """Human-readable valid range of the field at `loc` from its Field constraints."""
    cls: Any = model
    info = None
    for part in loc:
        if not (isinstance(cls, type) and issubclass(cls, BaseModel)) or part not in cls.model_fields:
            return ""
        info = cls.model_fields[part]
        ann = info.annotation
        args = getattr(ann, "__args__", ())
        cls = next((a for a in (ann, *args) if isinstance(a, type) and issubclass(a, BaseModel)), ann)
    if info is None:
        return ""
    bounds = {}
    for m in info.metadata:
        for k in ("gt", "ge", "lt", "le"):
            if getattr(m, k, None) is not None:
                bounds[k] = getattr(m, k)
    lo = f"> {bounds['gt']:g}" if "gt" in bounds else (f">= {bounds['ge']:g}" if "ge" in bounds else "")
    hi = f"< {bounds['lt']:g}" if "lt" in bounds else (f"<= {bounds['le']:g}" if "le" in bounds else "")
    ann = info.annotation
    lits = getattr(ann, "__args__", None)
    if getattr(ann, "__origin__", None) is Literal and lits:
        return "one of " + ", ".join(repr(x) for x in lits)
    return " and ".join(x for x in (lo, hi) if x)


def spec_error_from(exc: ValidationError, model: type[BaseModel]) -> SpecError:
    """One SpecError naming key path, value and valid range (first problem first; the rest listed)."""
    msgs = []
    first = None
    for err in exc.errors(include_url=False):
        loc = tuple(p for p in err["loc"] if not isinstance(p, int) or True)
        path = ".".join(str(p) for p in loc) or "(scene)"
        value = err.get("input")
        rng = _field_range(model, tuple(str(p) for p in loc))
        etype = err["type"]
        if etype == "extra_forbidden":
            parent = loc[:-1]
            allowed = _allowed_keys(model, parent)
            msg = f"{path}: unknown key; valid keys here: {allowed}"
        elif etype == "missing":
            msg = f"{path}: required field is missing" + (f"; valid: {rng}" if rng else "")
        elif etype.endswith("_type") or etype in ("model_type", "dict_type"):
            msg = f"{path} = {value!r}: wrong type ({err['msg'].lower()})" + (f"; valid: {rng}" if rng else "")
        elif etype == "value_error" and not loc:
            msg = err["msg"].removeprefix("Value error, ")
            path = _path_from_message(msg)
        else:
            text = err["msg"].removeprefix("Value error, ")
            msg = f"{path} = {value!r}: {text.lower() if text[:1].isupper() and ' ' in text else text}"
            if rng and "valid:" not in msg:
                msg += f"; valid: {rng}"
        msgs.append(msg)
        if first is None:
            first = (path, value, rng)
    text = msgs[0] if len(msgs) == 1 else msgs[0] + f" (and {len(msgs) - 1} more: " + "; ".join(msgs[1:]) + ")"
    path, value, rng = first or ("", None, "")
    return SpecError(text, path=path, value=value, valid=rng)


def _path_from_message(msg: str) -> str:
    m = re.match(r"([a-z_]+\.[A-Za-z_]+)", msg)
    return m.group(1) if m else "(scene)"


def _allowed_keys(model: type[BaseModel], parent: tuple) -> str:
    cls: Any = model
    for part in parent:
        if not (isinstance(cls, type) and issubclass(cls, BaseModel)) or part not in cls.model_fields:
            return "?"
        ann = cls.model_fields[part].annotation
        args = getattr(ann, "__args__", ())
        cls = next((a for a in (ann, *args) if isinstance(a, type) and issubclass(a, BaseModel)), ann)
    if isinstance(cls, type) and issubclass(cls, BaseModel):
        keys = list(cls.model_fields)
        if cls is Scene:
            keys = ["base", "g_eff"] + keys
        return ", ".join(keys)
    return "?"


# ---------------------------------------------------------------- identity


def canonical_json(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)


def scene_dict(s: Scene) -> dict:
    return s.model_dump(mode="json")


def templates_dir_of(s: Scene, templates_dir=None):
    """The user template folder of a run: given explicitly, else the scene's `templates` entry."""
    return templates_dir if templates_dir is not None else s.templates


def spec_hash(s: Scene, backend: str = "lammps", templates_dir=None) -> str:
    """Hash of everything that shapes the result: the resolved scene (minus free text), the
    backend, and the content of the templates the decks are rendered from."""
    d = scene_dict(s)
    for k in ("description", "label", "templates"):
        d.pop(k, None)
    fp = templates_fingerprint(backend, templates_dir_of(s, templates_dir))
    return hashlib.sha256(canonical_json({"scene": d, "backend": backend, "templates": fp}).encode()).hexdigest()[:16]


def bed_key(s: Scene, backend: str = "lammps", templates_dir=None) -> str:
    """Hash of what shapes the bed: beads, material, container, settling, numerics, seed, and the
    stiffness the bed settles with; not g_eff unless the bed is settled at g_eff."""
    d = {
        "bead": s.bead.model_dump(mode="json"),
        # with its own packing E the bed does not depend on the sink's E (only on E_bed_Pa below)
        "material": s.material.model_dump(mode="json", exclude=set(SINK_ONLY_MATERIAL) | (
            {"youngs_modulus_Pa"} if s.settle.youngs_modulus_Pa is not None else set())),
        "container": s.container.model_dump(mode="json"),
        "settle": s.settle.model_dump(mode="json", exclude={"equilibrate_time_s"}),
        # the stiffness policy acts on the bed only through the E and dt it settles with
        # (a bed with its own E and dt rule does not depend on the sink's timestep either)
        "numerics": s.numerics.model_dump(mode="json", exclude={"stiffness_policy", "Pi_target"} | (
            {"timestep_s", "timestep_rayleigh_fraction", "allow_unstable_timestep"}
            if bed_has_own_numerics(s) else set())),
        "seed": s.seed,
        "backend": backend,
        "E_bed_Pa": bed_youngs_modulus_Pa(s),
        "dt_bed_s": bed_timestep_s(s),
        "settle_gravity_m_s2": settle_gravity_m_s2(s),
        # only the bed deck's templates: an edited sink template keeps the cached beds
        "templates": templates_fingerprint(backend, templates_dir_of(s, templates_dir), deck_file="bed.in.j2"),
    }
    return hashlib.sha256(canonical_json(d).encode()).hexdigest()[:16]


def field_docs() -> list[dict]:
    """Every scene field with its type, default, range and meaning (for docs and `templates list`)."""
    rows = []

    def walk(model: type[BaseModel], prefix: str):
        for name, info in model.model_fields.items():
            ann = info.annotation
            args = getattr(ann, "__args__", ())
            sub = next((a for a in (ann, *args) if isinstance(a, type) and issubclass(a, BaseModel)), None)
            path = f"{prefix}{name}"
            if sub is not None:
                walk(sub, path + ".")
                continue
            rows.append({"path": path, "default": info.default if info.default is not None else "None",
                         "range": _field_range(Scene, tuple(path.split("."))),
                         "meaning": info.description or ""})

    walk(Scene, "")
    return rows
