"""Numbers of the `fast` bed protocol (settle.protocol = "fast"; templates/lammps/bed_fast.in.j2).

The fast bed is the poured bed of the other protocols with a shorter drop: the same beads start on a
simple-cubic lattice at START_PACKING_FRACTION (0.45, against settle.insert_packing_fraction = 0.35;
spacing 2.10 r, no overlap), so the column drops about half as far, and the scene's rest test
(settle.ke_per_bead_threshold, undamped) starts once the drop is over, t_drop = sqrt(2 (h_start -
h_bed) / g), not after the free fall of the whole column. Its friction is predicted from the scene
(run/fast_packing.py) instead of searched. Viscous damping of the end of the pour was measured and
left out (docs/scenes.md, "The fast bed"): it slows the creep that ends a pour.

Functions of the scene's fields only (no engine); decks/fast_context.py formats the deck variables.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from orchestrator.scene import derived as D

START_PACKING_FRACTION = 0.45
"""Packing fraction of the start lattice (spacing a = (V_bead / phi_0)^(1/3) = 2.10 r)."""


def fast_bed_constants() -> dict:
    """The protocol's constants, as the bed key of a fast bed carries them."""
    return {"start_packing_fraction": START_PACKING_FRACTION, "rest_test_from": "drop"}


@dataclass(frozen=True)
class FastBedNumbers:
    """The dense start of one scene's fast bed."""

    bead_count: int  # N: the scene's beads (lattice_fill(s).count, as a poured bed)
    spacing_m: float  # a = (4/3 pi r^3 / phi_0)^(1/3)
    insert_radius_m: float  # lambda - r - a/4 (as lattice_fill)
    per_layer: int  # lattice points per layer inside the insert radius
    layers: int  # ceil(N / per_layer)
    extra_beads: int  # layers x per_layer - N: removed at random from the top layer
    insert_height_m: float  # layers x a
    top_layer_bottom_m: float  # (layers - 1) a
    jitter_m: float  # 0.45 (a - 2 r), as the poured bed's lattice
    drop_time_s: float  # t_drop = sqrt(2 max(h_start - h_bed, 2 r) / g),
    #                               h_bed = N V_b / (phi pi lambda^2)
    drop_steps: int  # steps(t_drop) at the bed's dt

    def as_dict(self) -> dict:
        return asdict(self)


def fast_bed_numbers(s) -> FastBedNumbers:
    """The fast bed's numbers for scene `s` (see the module docstring for the equations)."""
    r, lam = s.bead.radius_m, s.container.radius_m
    g = D.settle_gravity_m_s2(s)
    dt = D.bed_timestep_s(s)
    n = D.lattice_fill(s).count
    a = (4.0 / 3.0 * math.pi * r**3 / START_PACKING_FRACTION) ** (1.0 / 3.0)
    rho_ins = lam - r - 0.25 * a
    per_layer = _points_in_disc(a, rho_ins)
    layers = max(1, math.ceil(n / per_layer))
    height = layers * a
    h_bed = n * 4.0 / 3.0 * math.pi * r**3 / (s.container.packing_fraction * math.pi * lam**2)
    t_drop = math.sqrt(2.0 * max(height - h_bed, 2 * r) / g)
    return FastBedNumbers(
        bead_count=n,
        spacing_m=a,
        insert_radius_m=rho_ins,
        per_layer=per_layer,
        layers=layers,
        extra_beads=layers * per_layer - n,
        insert_height_m=height,
        top_layer_bottom_m=(layers - 1) * a,
        jitter_m=0.45 * (a - 2 * r),
        drop_time_s=t_drop,
        drop_steps=max(1, int(round(t_drop / dt))),
    )


def _points_in_disc(a: float, radius_m: float) -> int:
    """Simple-cubic lattice points ((i + 1/2) a, (j + 1/2) a) within `radius_m` of the axis."""
    n = int(radius_m / a) + 2
    return sum(
        1
        for i in range(-n, n)
        for j in range(-n, n)
        if math.hypot((i + 0.5) * a, (j + 0.5) * a) <= radius_m
    )
