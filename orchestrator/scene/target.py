"""A scene's identity: what a run is rendered and run from (scene, backend, templates) and its
hashes.

The spec hash is the run id (campaign folders, result.json); the bed key names a cached bed. What
enters each hash is fixed: a change would redo every cached bed and finished run
(tests/test_identity.py).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any, Optional

from orchestrator.scene.bed_origin import BedOrigin, resolve_bed_origin
from orchestrator.scene.derived import (
    bed_has_own_numerics,
    bed_timestep_s,
    bed_youngs_modulus_Pa,
    settle_gravity_m_s2,
)
from orchestrator.scene.fast_bed import fast_bed_constants
from orchestrator.scene.fingerprint import templates_fingerprint
from orchestrator.scene.model import SINK_ONLY_MATERIAL, Scene
from orchestrator.scene.numbers import Derived


def canonical_json(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)


def scene_dict(s: Scene) -> dict:
    return s.model_dump(mode="json")


def templates_dir_of(s: Scene, templates_dir=None):
    """The user template folder of a run: given explicitly, else the scene's `templates` entry (the
    fallback; applied by Target.of only)."""
    return templates_dir if templates_dir is not None else s.templates


RELEASE_TEMPLATES = (
    "sink_release.in.j2",
    "release_walls.j2",
    "release_stress.j2",
    "release_surface.j2",
)
"""The sink deck with opt-in steps at release and the blocks it includes (OPT_IN_TEMPLATES)."""


def has_release_steps(s: Scene) -> bool:
    """The sink deck is sink_release.in.j2: a stress profile, loaded walls or a surface release."""
    return (
        s.output.stress_profile
        or s.settle.wall_loading != "none"
        or s.intruder.release_at != "touch"
    )


def opt_in_templates(s: Scene) -> tuple[str, ...]:
    """Opt-in template files (fingerprint.OPT_IN_TEMPLATES) this scene's decks render from."""
    sink = (
        RELEASE_TEMPLATES
        if has_release_steps(s)
        else (("sink_rest.in.j2",) if s.output.rest_snapshot else ())
    )
    return sink + bed_opt_in_templates(s)


def bed_opt_in_templates(s: Scene) -> tuple[str, ...]:
    """Opt-in template files of the bed deck: bed_fast.in.j2 for settle.protocol = "fast"."""
    return ("bed_fast.in.j2",) if s.settle.protocol == "fast" else ()


def spec_hash(s: Scene, backend: str = "lammps", templates_dir=None) -> str:
    """The run id of (scene, backend, templates): `Target.of(...).spec_hash`."""
    return Target.of(s, backend, templates_dir).spec_hash


def bed_key(s: Scene, backend: str = "lammps", templates_dir=None) -> str:
    """The bed key of (scene, backend, templates): `Target.of(...).bed_key`."""
    return Target.of(s, backend, templates_dir).bed_key


def _spec_hash(
    s: Scene, backend: str, templates: Optional[Path], bed_from_key: Optional[str] = None
) -> str:
    """Hash of everything that shapes the result: the resolved scene (minus free text), the
    backend, the content of the templates the decks are rendered from (`templates` resolved), and,
    only when the bed comes from elsewhere (`bed_from`), that bed's key instead of how it was
    named."""
    d = scene_dict(s)
    for k in ("description", "label", "templates", "bed_from"):
        d.pop(k, None)
    fp = templates_fingerprint(backend, templates, opt_in=opt_in_templates(s))
    doc = {"scene": d, "backend": backend, "templates": fp}
    if bed_from_key is not None:
        doc["bed_from"] = bed_from_key
    return hashlib.sha256(canonical_json(doc).encode()).hexdigest()[:16]


def _bed_deck_file(s: Scene) -> str:
    """The deck file the bed is packed with."""
    return "bed_fast.in.j2" if s.settle.protocol == "fast" else "bed.in.j2"


def _bed_key(s: Scene, backend: str, templates: Optional[Path]) -> str:
    """Hash of what shapes the bed: beads, material, container, settling, numerics, seed, and the
    stiffness the bed settles with; not g_eff unless the bed is settled at g_eff."""
    d = {
        "bead": s.bead.model_dump(mode="json"),
        # with its own packing E the bed does not depend on the sink's E (only on E_bed_Pa below)
        "material": s.material.model_dump(
            mode="json",
            exclude=set(SINK_ONLY_MATERIAL)
            | ({"youngs_modulus_Pa"} if s.settle.youngs_modulus_Pa is not None else set()),
        ),
        "container": s.container.model_dump(mode="json"),
        # a poured bed is the same bed whichever packing measure reports it
        "settle": s.settle.model_dump(
            mode="json",
            exclude={"equilibrate_time_s", "wall_loading"}
            | ({"packing_measure"} if s.settle.protocol == "poured" else set()),
        ),
        # the stiffness policy acts on the bed only through the E and dt it settles with
        # (a bed with its own E and dt rule does not depend on the sink's timestep either)
        "numerics": s.numerics.model_dump(
            mode="json",
            exclude={"stiffness_policy", "Pi_target"}
            | (
                {"timestep_s", "timestep_rayleigh_fraction", "allow_unstable_timestep"}
                if bed_has_own_numerics(s)
                else set()
            ),
        ),
        "seed": s.seed,
        "backend": backend,
        "E_bed_Pa": bed_youngs_modulus_Pa(s),
        "dt_bed_s": bed_timestep_s(s),
        "settle_gravity_m_s2": settle_gravity_m_s2(s),
        # only the bed deck's templates: an edited sink template keeps the cached beds
        "templates": templates_fingerprint(
            backend, templates, deck_file=_bed_deck_file(s), opt_in=bed_opt_in_templates(s)
        ),
    }
    if s.settle.protocol == "fast":  # the fast protocol's constants (a fast bed's key only)
        d["fast"] = fast_bed_constants()
    return hashlib.sha256(canonical_json(d).encode()).hexdigest()[:16]


@dataclass(frozen=True)
class Target:
    """What one run is made from: the scene, the backend and the user template folder (None: the
    shipped templates only), with the hashes that name it. Build with `Target.of`, which resolves
    the templates fallback (explicit folder, else the scene's `templates` entry) once."""

    scene: Scene
    backend: str = "lammps"
    templates: Optional[Path] = None

    @classmethod
    def of(cls, scene: Scene, backend: str = "lammps", templates_dir=None) -> "Target":
        t = templates_dir_of(scene, templates_dir)
        return cls(scene, backend, Path(t) if t is not None else None)

    def to_json(self) -> str:
        """The target serialised, as executors hand it on (`from_json`): the scene as validated,
        the backend, the templates folder, and the run id and bed key that name it."""
        return canonical_json(
            {
                "scene": scene_dict(self.scene),
                "backend": self.backend,
                "templates": str(self.templates) if self.templates else None,
                "spec_hash": self.spec_hash,
                "bed_key": self.bed_key,
            }
        )

    @classmethod
    def from_json(cls, text: str) -> "Target":
        """The target `to_json` wrote, with its run id and bed key as they were computed (the
        templates fallback is not applied again, the hashes not computed again)."""
        doc = json.loads(text)
        t = cls(
            Scene.model_validate(doc["scene"]),
            doc["backend"],
            Path(doc["templates"]) if doc["templates"] else None,
        )
        t.__dict__.update(spec_hash=doc["spec_hash"], bed_key=doc["bed_key"])  # cached_property
        return t

    @cached_property
    def spec_hash(self) -> str:
        """The run id."""
        origin = self.bed_origin
        return _spec_hash(
            self.scene, self.backend, self.templates, origin.bed_key if origin else None
        )

    @cached_property
    def own_bed_key(self) -> str:
        """The key of the bed this scene packs on this backend (the bed deck of this target)."""
        return _bed_key(self.scene, self.backend, self.templates)

    @cached_property
    def bed_origin(self) -> Optional[BedOrigin]:
        """Where the run's bed comes from (scene.bed_from), None when it is its own bed."""
        return resolve_bed_origin(
            self.scene.bed_from,
            self.own_bed_key,
            lambda backend: _bed_key(self.scene, backend, self.templates),
        )

    @cached_property
    def bed_key(self) -> str:
        """The name of the run's bed in a bed cache: its own, or the one `bed_from` names."""
        return self.bed_origin.bed_key if self.bed_origin else self.own_bed_key

    @property
    def bed_packer(self) -> Optional["Target"]:
        """The target whose bed deck packs the run's bed: this one, the scene on the backend
        `bed_from` names, or None when the bed is given (a bed key or folder: nothing to pack)."""
        origin = self.bed_origin
        if origin is None:
            return self
        return Target.of(self.scene, origin.backend, self.templates) if origin.packs else None

    @cached_property
    def derived(self) -> Derived:
        """Every derived number of this scene on this backend (computed once)."""
        return Derived.of(self.scene, self.backend)
