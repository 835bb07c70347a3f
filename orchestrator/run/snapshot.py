"""A look inside the bed: vertical slices through the container axis (`sinkdem snapshot`).

One PNG per frame: the plane y = 0 through the axis cuts each bead whose centre lies within a bead
radius of it in a circle (radius sqrt(r^2 - y^2)), coloured by the bead's speed or by the sum of
the normal contact forces on it; the intruder is drawn as its own cut, with its outline at release
dotted; the container's wall (x = +-lambda) and floor (z = 0) are drawn as lines. With the
contacts of the run (output.contact_forces) the force chains are drawn: one line between the
centres of every repulsive contact with both centres in a slab about the plane (default two bead
diameters wide), its width growing with the normal force.

Where the beads come from (the run folder of `sinkdem run`):

- "rest": dump.rest.gz, every atom once the sink run has stopped (output.snapshot_at_rest or
  output.contact_forces; the contacts in dump.contacts.gz);
- a time t since release: the nearest frame of dump.bed.gz (output.bed_dump_interval_s);
- a run with neither: bed.data (the bed as packed, before the sink) with the intruder placed on
  the axis at the depth trajectory.csv gives at that time; the figure says so.

Pure functions, matplotlib Agg; every slice records the intruder's centre as drawn (read back from
the figure's intruder artist), in metres, so that it can be checked against result.json.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Optional, Sequence

import numpy as np
import pandas as pd

from orchestrator.core.errors import ParseError, SpecError
from orchestrator.decks.variables import CONTACTS_DUMP_FILE, REST_DUMP_FILE
from orchestrator.run.result import RunStatus, result_doc

BED_DUMP_FILE = "dump.bed.gz"
INTRUDER_TYPE = 2
COLORS = ("auto", "speed", "force", "none")
MM = 1e3  # figures are drawn in mm


@dataclass
class RunInfo:
    """What a slice needs of a run folder: geometry, timestep and result."""

    run_dir: Path
    scene: dict
    result: dict
    timestep_s: float
    bead_radius_m: float
    intruder_radius_m: float
    container_radius_m: float
    g_eff_m_s2: float
    release_height_m: Optional[float]  # intruder centre at release (result.json), None if unknown


@dataclass
class Frame:
    """The atoms of one moment: id, type, radius, x, y, z (m) and vx, vy, vz when known."""

    label: str
    time_s: Optional[float]
    source: str
    atoms: pd.DataFrame
    contacts: Optional[pd.DataFrame] = None  # id1, id2, dist, force (N, normal, repulsive > 0)
    note: str = ""


@dataclass
class Slice:
    """One PNG written, and what was drawn: the intruder's centre and radius in data coordinates
    (m)."""

    path: Path
    label: str
    time_s: Optional[float]
    source: str
    color: str
    intruder_x_m: float
    intruder_z_m: float
    intruder_radius_m: float
    beads_drawn: int
    contacts_drawn: int
    note: str = ""
    extra: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["path"] = str(self.path)
        return d


# ------------------------------------------------------------------ reading a run folder


def load_run(run_dir: Path | str) -> RunInfo:
    """spec.json and result.json of a run folder (result.json may be missing: a run not
    finished)."""
    run_dir = Path(run_dir)
    spec_f = run_dir / "spec.json"
    if not spec_f.is_file():
        raise SpecError(
            f"RUN_DIR {str(run_dir)!r}: no spec.json; valid: a run folder of `sinkdem run`",
            path="RUN_DIR",
            value=str(run_dir),
            valid="a run folder with spec.json",
        )
    try:
        spec = json.loads(spec_f.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise ParseError(f"{run_dir}: cannot read spec.json: {exc}") from None
    try:
        result = result_doc(run_dir) or {}
    except ValueError as exc:
        raise ParseError(f"{run_dir}: cannot read result.json: {exc}") from None
    sc = spec["scene"]
    dt = spec.get("derived", {}).get("timestep_s") or result.get("timestep_s")
    return RunInfo(
        run_dir,
        sc,
        result,
        float(dt),
        float(sc["bead"]["radius_m"]),
        float(sc["intruder"]["radius_m"]),
        float(sc["container"]["radius_m"]),
        float(sc["g_eff_m_s2"]),
        result.get("release_height_m"),
    )


def _contacts(path: Path) -> pd.DataFrame:
    """dump.contacts.gz (a `dump local`: index id1 id2 dist force; the last snapshot) -> id1, id2,
    dist, force (the pairs closer than the sum of their radii; force > 0 repulsive)."""
    import gzip

    try:
        with gzip.open(path, "rt") if str(path).endswith(".gz") else open(path) as fh:
            lines = fh.read().splitlines()
    except (OSError, EOFError) as exc:
        raise ParseError(f"{path}: cannot read contacts: {exc}") from None
    heads = [i for i, ln in enumerate(lines) if ln.startswith("ITEM: ENTRIES")]
    counts = [i for i, ln in enumerate(lines) if ln.startswith("ITEM: NUMBER OF ENTRIES")]
    if not heads or not counts:
        raise ParseError(f"{path}: no 'ITEM: ENTRIES' snapshot (a dump local of the contacts)")
    n = int(lines[counts[-1] + 1].split()[0])
    rows = lines[heads[-1] + 1 : heads[-1] + 1 + n]
    if len(rows) != n:
        raise ParseError(f"{path}: {len(rows)} contact rows, its header says {n}")
    arr = np.array([r.split()[:5] for r in rows], dtype=float).reshape(n, 5)
    return pd.DataFrame(
        {
            "id1": arr[:, 1].astype(np.int64),
            "id2": arr[:, 2].astype(np.int64),
            "dist": arr[:, 3],
            "force": arr[:, 4],
        }
    )


def rest_frame(run: RunInfo) -> Frame:
    """The atoms once the sink run stopped: dump.rest.gz, else bed.data with the intruder from the
    trajectory's last row (the fallback says so in its note)."""
    from orchestrator.readers.dump import iter_dump

    end = _end_label(run)
    f = run.run_dir / REST_DUMP_FILE
    if f.is_file():
        snaps = list(iter_dump(f))
        if not snaps:
            raise ParseError(f"{f}: no snapshot")
        s = snaps[-1]
        cf = run.run_dir / CONTACTS_DUMP_FILE
        return Frame(
            end,
            s.timestep * run.timestep_s,
            REST_DUMP_FILE,
            s.atoms,
            _contacts(cf) if cf.is_file() else None,
        )
    return _fallback_frame(run, None, end)


def _end_label(run: RunInfo) -> str:
    status = run.result.get("status")
    if status == "ok":
        return "at rest"
    if status == "reached_floor":
        return "end of run (reached floor)"
    return f"end of run ({status or 'no result.json'})"


def _fallback_frame(run: RunInfo, t_s: Optional[float], label: str) -> Frame:
    """bed.data (beads as packed) and the intruder on the axis at its trajectory depth at t (None:
    end)."""
    from orchestrator.readers.datafile import read_atoms

    data = run.run_dir / "bed.data"
    traj_f = run.run_dir / "trajectory.csv"
    if not data.is_file() or not traj_f.is_file() or run.release_height_m is None:
        raise SpecError(
            f"RUN_DIR {str(run.run_dir)!r}: no bead snapshot (dump.rest.gz, dump.bed.gz) and no "
            "bed.data with trajectory.csv and result.json to draw from; valid: a finished run "
            "folder, best run with --set output.snapshot_at_rest=true",
            path="RUN_DIR",
            value=str(run.run_dir),
            valid="a finished run folder",
        )
    a = read_atoms(data)
    atoms = pd.DataFrame(
        {
            "id": a.id,
            "type": a.type,
            "radius": a.diameter_m / 2.0,
            "x": a.xyz_m[:, 0],
            "y": a.xyz_m[:, 1],
            "z": a.xyz_m[:, 2],
        }
    )
    atoms = atoms[atoms["type"] != INTRUDER_TYPE]
    traj = pd.read_csv(traj_f)
    i = len(traj) - 1 if t_s is None else int(np.argmin(np.abs(traj["t_s"].to_numpy() - t_s)))
    zc = float(run.release_height_m) - float(traj["z_m"].iloc[i])
    intr = pd.DataFrame(
        {
            "id": [int(atoms["id"].max()) + 1],
            "type": [INTRUDER_TYPE],
            "radius": [run.intruder_radius_m],
            "x": [0.0],
            "y": [0.0],
            "z": [zc],
        }
    )
    return Frame(
        label,
        float(traj["t_s"].iloc[i]),
        "bed.data + trajectory.csv",
        pd.concat([atoms, intr], ignore_index=True),
        None,
        note="beads as packed, before the sink (no bead dump in this run: "
        "--set output.snapshot_at_rest=true or output.bed_dump_interval_s); "
        "intruder on the axis at its trajectory depth",
    )


def time_frames(run: RunInfo, times_s: Sequence[float]) -> list[Frame]:
    """The frame of dump.bed.gz nearest each time since release (one pass over the dump); without
    dump.bed.gz the fallback of bed.data and the trajectory."""
    from orchestrator.readers.dump import iter_dump

    f = run.run_dir / BED_DUMP_FILE
    if not f.is_file():
        return [_fallback_frame(run, t, f"t = {t:.4g} s") for t in times_s]
    best: list = [None] * len(times_s)
    for snap in iter_dump(f):
        t = snap.timestep * run.timestep_s
        for k, want in enumerate(times_s):
            if best[k] is None or abs(t - want) < abs(best[k][0] - want):
                best[k] = (t, snap)
    if best and best[0] is None:
        raise ParseError(f"{f}: no snapshot")
    return [Frame(f"t = {t:.4g} s", t, BED_DUMP_FILE, snap.atoms) for t, snap in best]


# ------------------------------------------------------------------ drawing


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
    intr = atoms[atoms["type"] == INTRUDER_TYPE]
    if len(intr) != 1:
        raise ParseError(
            f"{frame.source}: {len(intr)} intruder atoms (type {INTRUDER_TYPE}); expected 1"
        )
    beads = atoms[atoms["type"] != INTRUDER_TYPE]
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


# ------------------------------------------------------------------ the command's work


def _time_tag(t: float) -> str:
    return f"t{t:.4f}s".replace(".", "p")


def snapshot(
    run_dir: Path | str,
    times_s: Sequence[float] = (),
    *,
    rest: Optional[bool] = None,
    color: str = "auto",
    out_dir: Path | str | None = None,
    chain_slab_m: Optional[float] = None,
) -> list[Slice]:
    """Slices of a run folder: at rest (the default when no time is asked) and at each time since
    release; PNGs named snapshot-rest.png and snapshot-t0p0500s.png in out_dir (default RUN_DIR)."""
    run = load_run(run_dir)
    out = Path(out_dir) if out_dir is not None else run.run_dir
    if any(not (math.isfinite(t) and t >= 0) for t in times_s):
        raise SpecError(
            f"--time {list(times_s)}: valid: times since release >= 0 s",
            path="--time",
            value=str(list(times_s)),
            valid=">= 0",
        )
    frames = []
    if rest or (rest is None and not times_s):
        frames.append(("rest", rest_frame(run)))
    frames += [(_time_tag(t), fr) for t, fr in zip(times_s, time_frames(run, list(times_s)))]
    return [
        draw_slice(run, fr, out / f"snapshot-{tag}.png", color=color, chain_slab_m=chain_slab_m)
        for tag, fr in frames
    ]


def campaign_rest_slices(
    campaign_dir: Path | str, out_dir: Path | str | None = None, color: str = "auto"
) -> list[Slice]:
    """One slice at rest per g_eff of a campaign folder (for its report): per g_eff the ok run with
    the lowest seed that has dump.rest.gz, else the lowest-seed ok run (bed as packed, labelled).
    PNGs slice_g<g>.png in out_dir (default CAMPAIGN_DIR/figures)."""
    cdir = Path(campaign_dir)
    out = Path(out_dir) if out_dir is not None else cdir / "figures"
    by_g: dict[float, list] = {}
    for rf in sorted((cdir / "runs").glob("*/result.json")):
        try:
            res = result_doc(rf.parent) or {}
        except ValueError:
            continue
        if res.get("status") != RunStatus.ok.value or res.get("g_eff_m_s2") is None:
            continue
        has_dump = (rf.parent / REST_DUMP_FILE).is_file()
        by_g.setdefault(float(res["g_eff_m_s2"]), []).append(
            (not has_dump, res.get("seed") or 0, rf.parent)
        )
    slices = []
    for g in sorted(by_g):
        _, _, rd = min(by_g[g])
        run = load_run(rd)
        slices.append(draw_slice(run, rest_frame(run), out / f"slice_g{g:.4g}.png", color=color))
    return slices
