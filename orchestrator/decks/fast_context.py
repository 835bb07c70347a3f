"""Template variables of the fast bed deck (settle.protocol = "fast"; lammps/bed_fast.in.j2).

Only a fast scene's bed deck gets them (and the flag `fast_bed`, with which render.py picks the deck
file), so the decks of every other scene, and their ids, are as before. The numbers and their
equations are in scene/fast_bed.py.
"""

from __future__ import annotations

from orchestrator.decks.variables_bed import Var as BedVar
from orchestrator.scene.fast_bed import START_PACKING_FRACTION, fast_bed_numbers


def Var(name: str, unit: str, meaning: str, source: str, decks: str = "bed (fast)") -> BedVar:
    """A template variable (variables_bed.Var) of these decks by default."""
    return BedVar(name, unit, meaning, source, decks)


FAST_VARIABLES = [
    Var(
        "fast_bed",
        "-",
        "true when the bed deck is the fast protocol's (bed_fast.in.j2)",
        "settle.protocol",
    ),
    Var(
        "fast_start_packing_fraction",
        "-",
        "packing fraction of the dense start lattice",
        "fixed (scene/fast_bed.py)",
    ),
    Var(
        "fast_lattice_spacing_m",
        "m",
        "spacing of the dense start lattice (V_bead / phi_0)^(1/3)",
        "bead",
    ),
    Var("fast_insert_radius_m", "m", "radius of the start column", "container"),
    Var("fast_insert_height_m", "m", "top of the start column (layers x spacing)", "container"),
    Var("fast_top_layer_bottom_m", "m", "bottom of the start column's top layer", "container"),
    Var("fast_layers", "-", "lattice layers of the start column", "container, bead"),
    Var(
        "fast_extra_beads",
        "-",
        "beads removed at random from the top layer (bead_count remain)",
        "container",
    ),
    Var(
        "fast_jitter_m",
        "m",
        "random displacement of the start beads per axis: 0.45 (a - 2r)",
        "bead",
    ),
    Var(
        "fast_drop_steps",
        "steps",
        "no rest test before the drop time sqrt(2 (h_0 - h_bed) / g)",
        "container, settle",
    ),
]


def fast_context(s, kind: str) -> dict:
    """The fast bed deck's variables ({} for any other deck or protocol)."""
    if kind != "bed" or s.settle.protocol != "fast":
        return {}
    f = fast_bed_numbers(s)
    return {
        "fast_bed": True,
        "fast_start_packing_fraction": START_PACKING_FRACTION,
        "fast_lattice_spacing_m": f.spacing_m,
        "fast_insert_radius_m": f.insert_radius_m,
        "fast_insert_height_m": f.insert_height_m,
        "fast_top_layer_bottom_m": f.top_layer_bottom_m,
        "fast_layers": f.layers,
        "fast_extra_beads": f.extra_beads,
        "fast_jitter_m": f.jitter_m,
        "fast_drop_steps": f.drop_steps,
    }
