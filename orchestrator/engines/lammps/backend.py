"""LAMMPS's entry in the registry: what its decks can do, what it cannot set, the contact it
really uses, and how its decks run (process.py). LAMMPS `pair_style granular` (hertz/material +
mindlin + coeff_restitution) sets every parameter of the paper's model."""

from __future__ import annotations

from orchestrator.engines.backend import Capabilities, DeckVariable, no_tangential_law
from orchestrator.engines.lammps.process import LammpsBinary, LammpsModule


class Lammps:
    """The LAMMPS backend (the default engine)."""

    name = "lammps"
    log_banner = "LAMMPS"
    capabilities = Capabilities(
        rest_snapshot=True,
        fast_bed=True,
        release_steps=True,
        linear_tangential_spring=True,
        data_atoms_comment=" # sphere",
    )
    deck_variables: tuple[DeckVariable, ...] = ()

    def warnings(self, target) -> list[str]:
        """The legacy pair style's speed-dependent restitution."""
        if target.scene.numerics.pair_variant == "gran_hertz_history":
            return [
                "numerics.pair_variant = gran_hertz_history: damping ~ delta^1/2, so the "
                "restitution depends on impact speed (the paper's constant-restitution model "
                "is pair granular)"
            ]
        return []

    def effective_contact(self, target) -> dict:
        """The sink's contact (material.tangential_law: the paper's or LIGGGHTS's ratios)."""
        scene, c = target.scene, target.derived.sink.contact
        m = scene.material
        if scene.numerics.pair_variant != "granular":
            return {
                "model": "gran/hertz/history (damping ~ delta^1/2: restitution depends on speed)",
                "kn_Pa": c.kn_Pa,
                "kt_Pa": c.kt_Pa,
                "kt_over_kn": c.kt_over_kn,
                "gammat_over_gamman": c.gammat_over_gamman,
                "restitution_speed_independent": False,
            }
        law = {"tangential_law": m.tangential_law} if m.tangential_law != "paper" else {}
        out = {
            "model": "granular hertz/material + mindlin + coeff_restitution",
            "kn_Pa": c.kn_Pa,
            "kt_Pa": c.kt_Pa,
            "kt_over_kn": c.kt_over_kn,
            "gammat_over_gamman": c.gammat_over_gamman,
            "restitution": m.restitution,
            "restitution_speed_independent": True,
            **law,
        }
        if m.tangential_model == "linear_history":  # a constant spring
            out.update(
                {
                    "model": "granular hertz/material + linear_history + coeff_restitution "
                    "(the sink; the bed packs with mindlin)",
                    "kt_linear_N_m": target.derived.sink.kt_linear_N_m,
                }
            )
        return out

    def deck_context(self, scene, kind: str, derived) -> dict:
        return {}

    def settle_min_steps(self, fall_steps: int, max_steps: int, column_fall_steps: int) -> int:
        """The lattice's free fall: the decks insert on a lattice."""
        return fall_steps

    def box_top_m(self, derived) -> float:
        return derived.box_top_m

    def tangential_ratios(self, poisson_ratio: float) -> tuple[float, float]:
        raise no_tangential_law(self.name)

    def version(self) -> str:
        return LammpsModule.version()

    def engine(self, mode: str = "module"):
        """The Python module in a worker ("module"), else the wheel's `lmp` ("binary")."""
        return LammpsModule() if mode == "module" else LammpsBinary()


BACKEND = Lammps()
