"""Drawing one frame of a run folder as a slice through the container axis (`sinkdem snapshot`,
run/snapshot.py): the cut beads coloured by speed or contact force, the force chains, the intruder
with its release outline, the wall and floor. matplotlib Agg.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Optional

import numpy as np
import pandas as pd

from orchestrator.core.errors import ParseError, SpecError
from orchestrator.decks.variables import CONTACTS_DUMP_FILE
from orchestrator.run.snapshot_frames import COLORS, INTRUDER_TYPE, MM, Frame, RunInfo, Slice


def _bead_force(frame: Frame) -> Optional[pd.Series]:
    """Per atom id: the sum of the (repulsive) normal contact forces on it, N."""
    c = frame.contacts
    if c is None:
        return None
    f = c["force"].clip(lower=0.0)
    return (
        pd.concat(
            [pd.Series(f.to_numpy(), index=c["id1"]), pd.Series(f.to_numpy(), index=c["id2"])]
        )
        .groupby(level=0)
        .sum()
    )


def _resolve_color(run: RunInfo, frame: Frame, color: str) -> str:
    """The colouring a frame can carry: `auto` picks force (contacts) or speed (velocities) or
    none."""
    if color not in COLORS:
        raise SpecError(
            f"--color {color!r}: valid: {', '.join(COLORS)}",
            path="--color",
            value=color,
            valid="|".join(COLORS),
        )
    if color == "auto":
        color = (
            "force" if frame.contacts is not None else ("speed" if "vx" in frame.atoms else "none")
        )
    if color == "force" and frame.contacts is None:
        raise SpecError(
            f"--color force: {run.run_dir} has no contacts for the frame '{frame.label}' "
            f"({CONTACTS_DUMP_FILE}); "
            "valid: a run with --set output.contact_forces=true, or --color speed",
            path="--color",
            value=color,
            valid="speed|none without contacts",
        )
    if color == "speed" and "vx" not in frame.atoms:
        raise SpecError(
            f"--color speed: the frame {frame.label} ({frame.source}) has no velocities; "
            "valid: --color none, or a run with a bead dump",
            path="--color",
            value=color,
            valid="none",
        )
    return color


def _bead_collection(
    run: RunInfo, frame: Frame, beads: pd.DataFrame, cut: pd.DataFrame, color: str
):
    """The cut beads as discs (cross-sections in the plane), coloured; returns (collection,
    colour-bar label)."""
    import matplotlib
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Circle

    r = run.bead_radius_m
    cut_r = np.sqrt(np.maximum(cut["radius"].to_numpy() ** 2 - cut["y"].to_numpy() ** 2, 0.0))
    patches = [Circle((x * MM, z * MM), rr * MM) for x, z, rr in zip(cut["x"], cut["z"], cut_r)]
    coll = PatchCollection(patches, linewidths=0.3, edgecolors="0.35")
    if color == "speed":
        v = np.sqrt(cut["vx"] ** 2 + cut["vy"] ** 2 + cut["vz"] ** 2).to_numpy()
        vmax = max(
            float(np.sqrt(beads["vx"] ** 2 + beads["vy"] ** 2 + beads["vz"] ** 2).max()), 1e-12
        )
        coll.set_array(np.clip(v, vmax * 1e-3, vmax))
        coll.set_norm(matplotlib.colors.LogNorm(vmin=vmax * 1e-3, vmax=vmax))
        coll.set_cmap("viridis")
        return coll, "bead speed [m/s]"
    if color == "force":
        fb = _bead_force(frame).reindex(cut["id"].to_numpy()).fillna(0.0).to_numpy()
        # in units of one bead's weight: 1 is a bead resting on its own weight
        w = 4.0 / 3.0 * math.pi * r**3 * float(run.scene["bead"]["density_kg_m3"]) * run.g_eff_m_s2
        vals = fb / w
        hi = max(float(np.percentile(vals, 99)) if vals.size else 1.0, 1e-9)
        coll.set_array(np.clip(vals, 0.0, hi))
        coll.set_clim(0.0, hi)
        coll.set_cmap("magma_r")
        return coll, "sum of normal contact forces on the bead / bead weight"
    coll.set_facecolor("0.8")
    return coll, None


def _draw_release_marks(ax, run: RunInfo, iz: float) -> None:
    """The intruder's outline at release (dotted) and an arrow from it down to its centre at `iz`
    (m), labelled with the depth in mm."""
    from matplotlib.patches import Circle

    R, lam = run.intruder_radius_m, run.container_radius_m
    ax.add_patch(
        Circle(
            (0.0, run.release_height_m * MM),
            R * MM,
            fill=False,
            linestyle=":",
            edgecolor="navy",
            linewidth=1.0,
            zorder=4,
            gid="intruder_release",
        )
    )
    ax.annotate(
        "",
        xy=(lam * 0.55 * MM, iz * MM),
        xytext=(lam * 0.55 * MM, run.release_height_m * MM),
        arrowprops={"arrowstyle": "->", "color": "navy"},
        zorder=6,
    )
    ax.text(
        lam * 0.58 * MM,
        0.5 * (iz + run.release_height_m) * MM,
        f"{(run.release_height_m - iz) * MM:.1f} mm",
        color="navy",
        va="center",
        fontsize=9,
    )


def _draw_intruder_and_walls(ax, run: RunInfo, atoms: pd.DataFrame, intr: pd.DataFrame):
    """The intruder (filled), its release outline and depth arrow, the wall and floor; returns the
    disc."""
    from matplotlib.patches import Circle

    r, R, lam = run.bead_radius_m, run.intruder_radius_m, run.container_radius_m
    (ix, iy, iz) = (float(intr["x"].iloc[0]), float(intr["y"].iloc[0]), float(intr["z"].iloc[0]))
    ir = math.sqrt(max(float(intr["radius"].iloc[0]) ** 2 - iy**2, 0.0))
    disc = Circle(
        (ix * MM, iz * MM),
        ir * MM,
        facecolor="tab:blue",
        edgecolor="navy",
        alpha=0.85,
        linewidth=1.2,
        zorder=5,
        gid="intruder",
    )
    ax.add_patch(disc)
    if run.release_height_m is not None:
        _draw_release_marks(ax, run, iz)
    top = max(float(atoms["z"].max()) + r, (run.release_height_m or iz) + R) + 2 * r
    ax.plot(
        [-lam * MM, -lam * MM, lam * MM, lam * MM],
        [top * MM, 0.0, 0.0, top * MM],
        color="k",
        linewidth=2.0,
        zorder=6,
        gid="container",
    )
    ax.set_xlim((-lam - 2 * r) * MM, (lam + 2 * r) * MM)
    ax.set_ylim(-2 * r * MM, top * MM)
    return disc


def _label_axes(
    ax, run: RunInfo, frame: Frame, n_cut: int, n_chains: int, chain_slab_m: Optional[float]
) -> None:
    r = run.bead_radius_m
    ax.set_aspect("equal")
    ax.set_xlabel("x [mm] (slice y = 0 through the axis)")
    ax.set_ylabel("z above the floor [mm]")
    title = f"{run.scene.get('name', '')}  g_eff = {run.g_eff_m_s2:.4g} m/s$^2$  {frame.label}"
    if frame.time_s is not None:
        title += f" (t = {frame.time_s:.4g} s)" if not frame.label.startswith("t =") else ""
    ax.set_title(title, fontsize=10)
    sub = f"{frame.source}; the {n_cut} beads the plane cuts"
    if n_chains:
        sub += f"; {n_chains} contacts within {((chain_slab_m or 4 * r) / 2) * MM:.3g} mm of it"
    if frame.note:
        sub += "\n" + frame.note
    ax.text(0.01, -0.09, sub, transform=ax.transAxes, fontsize=7, va="top", wrap=True)


def _intruder_and_beads(frame: Frame) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The frame's one intruder atom and its beads; ParseError unless there is exactly one
    intruder."""
    atoms = frame.atoms
    intr = atoms[atoms["type"] == INTRUDER_TYPE]
    if len(intr) != 1:
        raise ParseError(
            f"{frame.source}: {len(intr)} intruder atoms (type {INTRUDER_TYPE}); expected 1"
        )
    return intr, atoms[atoms["type"] != INTRUDER_TYPE]


def draw_slice(
    run: RunInfo,
    frame: Frame,
    path: Path | str,
    *,
    color: str = "auto",
    chain_slab_m: Optional[float] = None,
    dpi: int = 130,
) -> Slice:
    """Draw one frame as a slice through the axis (the plane y = 0) into `path` (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    color = _resolve_color(run, frame, color)
    atoms = frame.atoms
    intr, beads = _intruder_and_beads(frame)
    cut = beads[np.abs(beads["y"]) < beads["radius"]]
    fig, ax = plt.subplots(figsize=(6.4, 7.2))
    coll, cbar_label = _bead_collection(run, frame, beads, cut, color)
    ax.add_collection(coll)
    if cbar_label:
        fig.colorbar(coll, ax=ax, shrink=0.7, label=cbar_label)
    n_chains = 0
    if frame.contacts is not None:
        slab = chain_slab_m if chain_slab_m is not None else 4 * run.bead_radius_m
        n_chains = _draw_chains(ax, atoms, frame.contacts, slab)
    disc = _draw_intruder_and_walls(ax, run, atoms, intr)
    _label_axes(ax, run, frame, len(cut), n_chains, chain_slab_m)
    # what was drawn, read back from the artist itself
    cx_mm, cz_mm = disc.center
    drawn = Slice(
        Path(path),
        frame.label,
        frame.time_s,
        frame.source,
        color,
        cx_mm / MM,
        cz_mm / MM,
        disc.radius / MM,
        len(cut),
        n_chains,
        frame.note,
    )
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    return drawn


def _draw_chains(ax, atoms: pd.DataFrame, contacts: pd.DataFrame, slab_m: float) -> int:
    """Force chains: a line per repulsive contact with both centres within slab/2 of the plane,
    width ~ F / mean F; a contact with the intruder starts at its surface."""
    from matplotlib.collections import LineCollection

    pos = atoms.set_index("id")[["x", "y", "z", "radius", "type"]]
    c = contacts[
        (contacts["force"] > 0) & contacts["id1"].isin(pos.index) & contacts["id2"].isin(pos.index)
    ]
    if c.empty:
        return 0
    p1 = pos.loc[c["id1"].to_numpy()].to_numpy()
    p2 = pos.loc[c["id2"].to_numpy()].to_numpy()
    keep = (np.abs(p1[:, 1]) < slab_m / 2) & (np.abs(p2[:, 1]) < slab_m / 2)
    p1, p2, f = p1[keep], p2[keep], c["force"].to_numpy()[keep]
    if not len(f):
        return 0
    for a, b in ((p1, p2), (p2, p1)):  # move the intruder's end of a line to its surface
        big = a[:, 4] == INTRUDER_TYPE
        if big.any():
            d = b[big, :3] - a[big, :3]
            a[big, :3] += d / np.linalg.norm(d, axis=1)[:, None] * a[big, 3:4]
    segs = np.stack([p1[:, [0, 2]], p2[:, [0, 2]]], axis=1) * MM
    width = np.clip(f / float(np.mean(f)), 0.15, 5.0)
    ax.add_collection(
        LineCollection(
            segs, linewidths=width, colors="crimson", alpha=0.8, zorder=3, gid="force_chains"
        )
    )
    return int(len(f))
