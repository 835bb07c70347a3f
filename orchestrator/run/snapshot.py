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

Reading the run folder is run/snapshot_frames.py, drawing a slice run/snapshot_draw.py; this module
is the command's work. Pure functions, matplotlib Agg; every slice records the intruder's centre
as drawn (read back from the figure's intruder artist), in metres, so that it can be checked
against result.json.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Optional, Sequence

from orchestrator.core.errors import SpecError
from orchestrator.decks.variables import REST_DUMP_FILE
from orchestrator.run.result import RunStatus, result_doc
from orchestrator.run.snapshot_draw import draw_slice
from orchestrator.run.snapshot_frames import (
    MM as MM,
    Slice,
    load_run,
    rest_frame,
    time_frames,
)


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
