"""Reading a run folder for `sinkdem snapshot` (run/snapshot.py): the run's geometry and result
(`RunInfo`), and the atoms of one moment (`Frame`): at rest from dump.rest.gz (with the contacts of
dump.contacts.gz), at a time since release from dump.bed.gz, else bed.data with the intruder placed
at its trajectory depth. `Slice` is what one drawn PNG records (run/snapshot_draw.py).
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Optional, Sequence

import numpy as np
import pandas as pd

from orchestrator.core.errors import ParseError, SpecError
from orchestrator.decks.variables import CONTACTS_DUMP_FILE, REST_DUMP_FILE
from orchestrator.run.result import result_doc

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


def _bed_beads(data: Path) -> pd.DataFrame:
    """The beads of a bed data file (id, type, radius, x, y, z in m), any intruder left out."""
    from orchestrator.readers.datafile import read_atoms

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
    return atoms[atoms["type"] != INTRUDER_TYPE]


def _fallback_frame(run: RunInfo, t_s: Optional[float], label: str) -> Frame:
    """bed.data (beads as packed) and the intruder on the axis at its trajectory depth at t (None:
    end)."""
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
    atoms = _bed_beads(data)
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
