"""What an engine is to sinkdem: the `Backend` protocol every engine folder implements, and the
capabilities it declares (engines/registry.py lists the engines; docs/design.md, "Adding an
engine").

A backend takes sinkdem's objects (a Target, its Derived numbers, a Scene) as arguments and reads
their fields: this layer sits below `scene` and imports none of it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

from orchestrator.core.errors import SpecError


@dataclass(frozen=True)
class Capabilities:
    """What an engine's decks can do, declared by the engine (not read from template text)."""

    rest_snapshot: bool = False  # sink_rest.in.j2: output.snapshot_at_rest, contact_forces
    fast_bed: bool = False  # bed_fast.in.j2: settle.protocol = "fast"
    release_steps: bool = False  # sink_release.in.j2: stress profile, wall loads, surface
    linear_tangential_spring: bool = False  # material.tangential_model = "linear_history"
    data_atoms_comment: str = ""  # the `Atoms` section's style comment of a data file it reads
    tangential_law: str | None = None  # the material.tangential_law named after this engine, if any


@dataclass(frozen=True)
class DeckVariable:
    """One template variable an engine adds to decks.variables.VARIABLES."""

    name: str
    unit: str
    meaning: str
    source: str
    decks: str = "all"


class Backend(Protocol):
    """One engine. Every method takes sinkdem's own objects and reads their fields."""

    name: str  # the --backend value, the templates/<name>/ folder
    log_banner: str  # the first word of its log (readers/log.py reads any banner)
    capabilities: Capabilities
    deck_variables: tuple[DeckVariable, ...]

    def warnings(self, target: Any) -> list[str]:
        """What this engine cannot do of what the target's scene asks."""

    def effective_contact(self, target: Any) -> dict:
        """result.json's `effective_contact`: the contact parameters the engine really uses."""

    def deck_context(self, scene: Any, kind: str, derived: Any) -> dict:
        """This engine's own template variables of one deck (declared in deck_variables)."""

    def settle_min_steps(self, fall_steps: int, max_steps: int, column_fall_steps: int) -> int:
        """The derived-number hook: no rest test of a bed before this step (fall_steps: the
        lattice's free fall, column_fall_steps: that of a random insertion column)."""

    def box_top_m(self, derived: Any) -> float:
        """Top of the box its bed and sink decks create."""

    def tangential_ratios(self, poisson_ratio: float) -> tuple[float, float]:
        """(kt/kn, gamma_t/gamma_n) of capabilities.tangential_law (engines that name one)."""

    def version(self) -> str:
        """The engine's version line (its probe)."""

    def engine(self, mode: str = "module") -> Any:
        """The child process that runs a deck (engines/process.py `EngineProcess`)."""


def no_tangential_law(name: str) -> SpecError:
    """The error of an engine asked for a tangential law it does not name."""
    return SpecError(
        f"backend {name!r} names no material.tangential_law",
        path="material.tangential_law",
        value=name,
        valid="the law of an engine that names one",
    )
