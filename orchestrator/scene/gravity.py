"""Effective gravity: parse `--g-eff` values and look up bodies.

Accepted forms: a number in m/s2 (``3.71``), a multiple of standard gravity
(``0.38g``), or a body name (``mars``). The body table and its sources are in
``orchestrator/data/bodies.csv`` and in docs/scenes.md.
"""

from __future__ import annotations

import csv
import math
import re
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources

from orchestrator.core.errors import SpecError

G_EARTH_M_S2 = 9.80665
"""Standard gravity g_n (m/s2): the `g` of ``0.38g``."""

G_MIN_M_S2 = 1e-4
G_MAX_M_S2 = 250.0
VALID_RANGE = f"{G_MIN_M_S2:g} to {G_MAX_M_S2:g} m/s2, a multiple like 0.38g, or a body name"

_MULTIPLE = re.compile(r"^\s*([0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)\s*g\s*$")
_NUMBER = re.compile(r"^\s*([0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)\s*(?:m/s2|m/s\^2)?\s*$")


@dataclass(frozen=True)
class Body:
    name: str
    g_m_s2: float
    kind: str
    source: str


@lru_cache(maxsize=1)
def bodies() -> dict[str, Body]:
    """The body table, keyed by lower-case name."""
    text = resources.files("orchestrator").joinpath("data/bodies.csv").read_text()
    out = {}
    for row in csv.DictReader(text.splitlines()):
        out[row["name"]] = Body(row["name"], float(row["g_m_s2"]), row["kind"], row["source"])
    return out


def parse_g_eff(value: object, *, path: str = "g_eff") -> float:
    """Return g_eff in m/s2 from a number, ``'<x>g'`` or a body name; SpecError otherwise."""
    if isinstance(value, bool):
        raise SpecError(
            f"{path} = {value!r}: not a gravity; valid: {VALID_RANGE}",
            path=path,
            value=value,
            valid=VALID_RANGE,
        )
    if isinstance(value, (int, float)):
        g = float(value)
    elif isinstance(value, str):
        key = value.strip().lower()
        if key in bodies():
            g = bodies()[key].g_m_s2
        elif m := _MULTIPLE.match(key):
            g = float(m.group(1)) * G_EARTH_M_S2
        elif m := _NUMBER.match(key):
            g = float(m.group(1))
        else:
            names = ", ".join(sorted(bodies()))
            raise SpecError(
                f"{path} = {value!r}: unknown body or gravity; valid: {VALID_RANGE} ({names})",
                path=path,
                value=value,
                valid=VALID_RANGE,
            )
    else:
        raise SpecError(
            f"{path} = {value!r}: not a gravity; valid: {VALID_RANGE}",
            path=path,
            value=value,
            valid=VALID_RANGE,
        )
    if not math.isfinite(g) or not (G_MIN_M_S2 <= g <= G_MAX_M_S2):
        raise SpecError(
            f"{path} = {value!r} ({g:g} m/s2): out of range; valid: {VALID_RANGE}",
            path=path,
            value=value,
            valid=VALID_RANGE,
        )
    return g


def describe_g(g_m_s2: float) -> str:
    """A short human label: the body whose gravity this is, else the multiple of g."""
    for b in bodies().values():
        if math.isclose(b.g_m_s2, g_m_s2, rel_tol=1e-9):
            return b.name
    return f"{g_m_s2 / G_EARTH_M_S2:.3g}g"
