"""LIGGGHTS's contact law and limits: the tangential ratios its hertz model implies, the stiffness
window of its SI units, and whether its decks switch the tangential damping off (declared).

LIGGGHTS 3.8 `gran model hertz tangential history` derives the tangential stiffness and damping
from Young's modulus and Poisson's ratio (kt/kn = 8 G*/(4/3 Y*) = 3(1 - nu)/(2 - nu);
gamma_t/gamma_n = sqrt(S_t/S_n) = sqrt(8 G*/(2 Y*)) = sqrt(2(1 - nu)/(2 - nu)) = sqrt(2/3 kt/kn),
normal_model_hertz.h), so the paper's kt/kn = 2/7 and gamma_t/gamma_n = 0.1 cannot be set there;
a run records what it really used in result.json["effective_contact"].
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

from orchestrator.core.errors import SpecError

LIGGGHTS_MIN_E_PA = 5e6  # below this LIGGGHTS (SI) refuses E unless `soft_particles yes`
LIGGGHTS_MAX_E_PA = 1e9  # above this LIGGGHTS (SI) refuses E unless `hard_particles yes`
LIGGGHTS_DAMPED_DT_MAX = 0.15  # dt / T_R above which its tangential damping keeps frictional beds
#                                moving (measured: 0.3 never settles, 0.15 does; docs/liggghts.md)
LIGGGHTS_GAMMAT_OVER_GAMMAN = 0.0
"""gamma_t / gamma_n of the shipped LIGGGHTS decks: they switch LIGGGHTS's tangential damping off
(templates/liggghts/contact.j2, walls.j2; docs/liggghts.md, "Tangential damping")."""
DECLARATION = "engine.toml"
"""A user template folder's liggghts/engine.toml declares what its templates do that the shipped
ones do not: `tangential_damping = true` (its contact.j2 keeps LIGGGHTS's tangential damping on)."""
SHIPPED_TANGENTIAL_DAMPING = False  # the shipped contact.j2 and walls.j2: tangential_damping off


def liggghts_ratios(poisson_ratio: float) -> tuple[float, float]:
    """(kt/kn, gamma_t/gamma_n) of LIGGGHTS 3.8's hertz model for one material, damping on:
    kt/kn = 8 G* / (4/3 Y*) = 3 (1 - nu) / (2 - nu), gamma_t/gamma_n = sqrt(S_t / S_n)
    = sqrt(8 G* / (2 Y*)) = sqrt(2 (1 - nu) / (2 - nu)) (normal_model_hertz.h;
    Y* = E / (2 (1 - nu^2)), G* = E / (4 (2 - nu)(1 + nu))). The damping ratio is
    sqrt(2/3 kt/kn), not sqrt(kt/kn)."""
    nu = poisson_ratio
    return 3.0 * (1.0 - nu) / (2.0 - nu), math.sqrt(2.0 * (1.0 - nu) / (2.0 - nu))


def declaration(templates_dir) -> dict:
    """The user folder's liggghts/engine.toml as a table ({} without a folder or a file)."""
    if templates_dir is None:
        return {}
    path = Path(templates_dir) / "liggghts" / DECLARATION
    if not path.is_file():
        return {}
    try:
        doc = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f"{path}: {exc}", path=str(path), valid="a TOML file") from None
    damping = doc.get("tangential_damping", SHIPPED_TANGENTIAL_DAMPING)
    if set(doc) - {"tangential_damping"} or not isinstance(damping, bool):
        raise SpecError(
            f"{path}: valid: tangential_damping = true or false, nothing else",
            path=str(path),
            value=doc,
            valid="tangential_damping = true | false",
        )
    return doc


def tangential_damping_off(templates_dir=None) -> bool:
    """True when the templates LIGGGHTS's decks load switch its tangential damping off: the
    shipped ones do; a user folder says otherwise in its liggghts/engine.toml
    (examples/templates/liggghts-tangential-damping-on: LIGGGHTS as shipped before issue 26)."""
    return not declaration(templates_dir).get("tangential_damping", SHIPPED_TANGENTIAL_DAMPING)


def overrides_contact(templates_dir) -> bool:
    """A user folder with its own liggghts/contact.j2 or walls.j2 but no liggghts/engine.toml."""
    if templates_dir is None:
        return False
    folder = Path(templates_dir) / "liggghts"
    return not (folder / DECLARATION).is_file() and any(
        (folder / f).is_file() for f in ("contact.j2", "walls.j2")
    )
