"""The engines sinkdem knows: one entry per engine folder (engines/<name>/backend.py's BACKEND).

Everything outside engines/ that depends on the engine asks here: the names (the CLI's choices,
the scene's bed_from, the campaign's backend), a backend's capabilities, warnings, effective
contact, deck variables, derived-number hook, version and the process that runs its decks. An
unknown name raises UnknownEngineError naming the valid ones (tests/test_structure.py checks that
no code outside engines/ and templates/ compares a backend's name).
"""

from __future__ import annotations

from orchestrator.core.errors import UnknownEngineError
from orchestrator.engines.backend import Backend, DeckVariable
from orchestrator.engines.lammps.backend import BACKEND as _LAMMPS
from orchestrator.engines.liggghts.backend import BACKEND as _LIGGGHTS

ENGINES: dict[str, Backend] = {b.name: b for b in (_LAMMPS, _LIGGGHTS)}
DEFAULT_ENGINE = _LAMMPS.name
"""The backend of a run that names none (`--backend` omitted, a campaign without `backend`)."""


def names() -> tuple[str, ...]:
    """The backend names, in registry order."""
    return tuple(ENGINES)


def backend(name: str) -> Backend:
    """The engine called `name`; UnknownEngineError naming the valid ones otherwise."""
    try:
        return ENGINES[name]
    except (KeyError, TypeError):
        valid = ", ".join(ENGINES)
        raise UnknownEngineError(
            f"backend {name!r}: valid: {valid}", path="backend", value=name, valid=valid
        ) from None


def check_name(name, path: str = "backend") -> str:
    """`name` when it is an engine's; UnknownEngineError naming the field otherwise."""
    if isinstance(name, str) and name in ENGINES:
        return name
    valid = ", ".join(ENGINES)
    raise UnknownEngineError(
        f"{path} = {name!r}: valid: {valid}", path=path, value=name, valid=valid
    )


def get_engine(name: str, mode: str = "module"):
    """The process that runs a deck on engine `name` (mode: "module" or "binary", LAMMPS)."""
    return backend(name).engine(mode)


def engine_version(name: str) -> str:
    """The version line of engine `name` (its probe)."""
    return backend(name).version()


def engine_warnings(target) -> list[str]:
    """What the target's engine cannot do of what its scene asks (its templates: the target's)."""
    return backend(target.backend).warnings(target)


def effective_contact(target) -> dict:
    """The contact parameters the target's engine really uses (result.json's effective_contact)."""
    return backend(target.backend).effective_contact(target)


def deck_variables() -> list[DeckVariable]:
    """Every engine's own template variables, in registry order."""
    return [v for b in ENGINES.values() for v in b.deck_variables]


def tangential_law_ratios(law: str, poisson_ratio: float) -> tuple[float, float] | None:
    """(kt/kn, gamma_t/gamma_n) of the material.tangential_law an engine names, None for a law
    no engine names (the scene's own ratios: "paper")."""
    for b in ENGINES.values():
        if b.capabilities.tangential_law is not None and b.capabilities.tangential_law == law:
            return b.tangential_ratios(poisson_ratio)
    return None
