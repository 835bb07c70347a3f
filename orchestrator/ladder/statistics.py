"""The ladder's statistics: seed means with standard errors, paired and unpaired errors against the
reference rung, the summary row of each rung, the Pareto front and the recommendation.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Iterable, Optional

from orchestrator import scene as S
from orchestrator.ladder.definition import Ladder, Rung


METRICS = ("z_sink_m", "t_sink_s", "kappa_N_m")
SIGNIFICANCE = 2.0  # an error is significant when |error| > SIGNIFICANCE standard errors


def mean_se(xs: Iterable[float]) -> tuple[float, float, int]:
    """(mean, standard error of the mean, n) of the finite values; se = nan for n < 2."""
    v = [float(x) for x in xs if x is not None and math.isfinite(float(x))]
    n = len(v)
    if n == 0:
        return math.nan, math.nan, 0
    m = sum(v) / n
    if n < 2:
        return m, math.nan, n
    var = sum((x - m) ** 2 for x in v) / (n - 1)
    return m, math.sqrt(var / n), n


def compare(x: dict, r: dict, paired: bool) -> dict:
    """Relative error of the mean of x (seed -> value) against r, with its standard error.

    paired: mean and se of the per-seed differences over the seeds both have (same beds);
    else the difference of the means with the combined standard error sqrt(se_x^2 + se_r^2).
    Both relative to the reference mean."""
    mr, ser, nr = mean_se(r.values())
    if not (nr and mr):
        return {"err": math.nan, "se": math.nan, "n": 0, "paired": paired, "significant": False}
    if paired:
        common = [k for k in x if k in r and x[k] is not None and r[k] is not None]
        d, sed, n = mean_se([x[k] - r[k] for k in common])
    else:
        mx, sex, n = mean_se(x.values())
        d = mx - mr
        sed = math.sqrt(sex**2 + ser**2) if n > 1 and nr > 1 else math.nan
    err, se = d / mr, sed / abs(mr)
    return {
        "err": err,
        "se": se,
        "n": n,
        "paired": paired,
        "significant": bool(math.isfinite(se) and abs(err) > SIGNIFICANCE * se),
    }


def is_paired(rung: Rung, ref: Rung) -> bool:
    """Seed k of both sinks on the same bed: the rung on the ref's beds, or both on one rung's
    beds."""
    if rung.bed == "own":
        return False
    return rung.bed == ref.id or (ref.bed != "own" and ref.bed == rung.bed)


def _vals(recs: list[dict], rung: str, key: str) -> dict:
    return {
        r["seed"]: r[key]
        for r in recs
        if r["rung"] == rung and r.get("status") == "ok" and r.get(key) is not None
    }


def _bed_costs(records: list[dict], beds: list[dict]) -> dict[str, dict]:
    """Bed key -> the record of packing that bed (the bed list first, then runs that packed)."""
    bed_cost: dict[str, dict] = {}
    for b in beds:
        bed_cost.setdefault(b["bed_key"], b)
    for r in records:
        if r.get("bed_loop_s") is not None and r.get("bed_key") == r.get("bed_origin"):
            bed_cost.setdefault(r["bed_key"], r)
    return bed_cost


def _sink_columns(rung: Rung, recs: list[dict]) -> dict:
    """A rung's description and its sink cost: means over its seeds, particle-steps/s, and the
    wall per run of a concurrent batch."""
    ok = [r for r in recs if r.get("status") == "ok"]
    row = {
        "rung": rung.id,
        "group": rung.group,
        "label": rung.label,
        "ref": rung.ref,
        "bed": rung.bed,
        "seeds": len(recs),
        "ok": len(ok),
        "np": rung.np,
        "threads": rung.threads,
        "concurrent": rung.concurrent,
        "note": rung.note,
        "jobs": max(int(r.get("jobs") or 1) for r in recs),
    }
    for key in (
        "timestep_s",
        "Pi",
        "particles",
        "sink_loop_s",
        "sink_cpu_s",
        "sink_steps",
        "sink_particle_steps",
        "sink_cpu_use",
        "dangerous_builds",
        "neighbor_builds",
        "packing_fraction",
        "load1_start",
    ):
        row[key] = mean_se(r.get(key) for r in recs)[0]
    row["sink_psps"] = (
        row["sink_particle_steps"] / row["sink_loop_s"] if row["sink_loop_s"] else math.nan
    )
    if rung.concurrent > 1:  # throughput: wall of a batch shared by its runs
        per = [r["batch_elapsed_s"] / rung.concurrent for r in recs if r.get("batch_elapsed_s")]
        row["sink_loop_s_per_run"] = mean_se(per)[0] if per else math.nan
    return row


def _bed_columns(
    ladder: Ladder, rung: Rung, recs: list[dict], bed_cost: dict[str, dict], tdir: Optional[Path]
) -> dict:
    """The cost of packing a rung's bed (its own beds, or the one bed it sinks on)."""
    out: dict = {}
    if rung.bed == "own":
        own = [r for r in recs if r.get("bed_loop_s") is not None]
    else:
        key = S.Target.of(rung.scene(ladder.source, rung.seeds[0]), "lammps", tdir).bed_key
        own = [bed_cost[key]] if key in bed_cost else []
        if own:
            out["own_bed_packing_fraction"] = own[0].get("packing_fraction")
    for key in ("bed_loop_s", "bed_cpu_s", "bed_steps", "bed_particle_steps"):
        out[key] = mean_se(b.get(key) for b in own)[0] if own else math.nan
    return out


def _error_columns(records: list[dict], rung: Rung, ref: Rung) -> dict:
    """Per metric: the rung's mean and se, its relative error against the reference rung, the
    error's se and whether it is significant (compare)."""
    out: dict = {}
    paired = is_paired(rung, ref)
    for m in METRICS + ("kappa_energy_N_m",):
        c = compare(_vals(records, rung.id, m), _vals(records, ref.id, m), paired)
        mm, se, _ = mean_se(_vals(records, rung.id, m).values())
        out[f"{m}_mean"], out[f"{m}_se"] = mm, se
        out[f"{m}_err"], out[f"{m}_err_se"] = c["err"], c["se"]
        out[f"{m}_sig"] = c["significant"]
        out["paired"] = c["paired"]
    return out


def _add_speedups(rows: list[dict]) -> None:
    """Cost ratios of each row against the ladder's reference rung and against its own ref."""
    by_id = {r["rung"]: r for r in rows}
    for row in rows:
        base = by_id.get("ref") if row["group"] not in ("gravity",) else by_id.get(row["ref"])
        own_ref = by_id.get(row["ref"])
        for name, b in (("speedup", base), ("speedup_vs_ref", own_ref)):
            row[name] = b["cost_s"] / row["cost_s"] if b and row["cost_s"] else math.nan
        row["sink_speedup"] = (
            base["sink_loop_s"] / row.get("sink_loop_s_per_run", row["sink_loop_s"])
            if base and row["sink_loop_s"]
            else math.nan
        )


def summarize(
    ladder: Ladder, records: list[dict], beds: list[dict], tdir: Optional[Path] = None
) -> list[dict]:
    """One row per rung: cost (means over seeds) and errors against its reference rung."""
    rows = []
    bed_cost = _bed_costs(records, beds)
    for rung in ladder.rungs:
        recs = [r for r in records if r["rung"] == rung.id]
        if not recs:
            continue
        row = _sink_columns(rung, recs)
        row.update(_bed_columns(ladder, rung, recs, bed_cost, tdir))
        sink_cost = row.get("sink_loop_s_per_run", row["sink_loop_s"])
        bed_s = row["bed_loop_s"] if math.isfinite(row["bed_loop_s"]) else 0.0
        row["cost_s"] = sink_cost + bed_s
        row["particle_steps"] = row["sink_particle_steps"] + (
            row["bed_particle_steps"] if math.isfinite(row["bed_particle_steps"]) else 0.0
        )
        row.update(_error_columns(records, rung, ladder.rung(rung.ref)))
        rows.append(row)
    _add_speedups(rows)
    return rows


def pareto_front(points: list[tuple[float, float]]) -> list[int]:
    """Indices of the non-dominated points (lower cost and lower error are better), by cost."""
    idx = sorted(range(len(points)), key=lambda i: (points[i][0], points[i][1]))
    front, best = [], math.inf
    for i in idx:
        c, e = points[i]
        if not (math.isfinite(c) and math.isfinite(e)):
            continue
        if e < best:
            front.append(i)
            best = e
    return front


def recommend(
    rows: list[dict],
    min_speedup: float = 5.0,
    max_err: float = 0.03,
    groups: tuple = ("timestep", "stiffness", "pipeline"),
) -> Optional[dict]:
    """The cheapest rung of the numerics groups with speedup >= min_speedup and |error| of z_sink
    and t_sink <= max_err (point estimate); None if none qualifies."""
    ok = [
        r
        for r in rows
        if r["group"] in groups
        and r.get("speedup", 0) >= min_speedup
        and all(abs(r.get(f"{m}_err", math.inf)) <= max_err for m in ("z_sink_m", "t_sink_s"))
    ]
    return max(ok, key=lambda r: r["speedup"]) if ok else None
