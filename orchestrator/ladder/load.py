"""The fidelity ladder at the paper's load: the paper's intruder (R = 8 r, rho_int = 50 rho, 23.5 g)
and beads, in containers small enough for paired seeds here.

In a container narrower than the paper's 0.15 m this intruder does not stop (Eq. 7 has no root
when alpha lambda < m: infinite penetration), so the ladder compares what every run has: the depth
and speed at fixed times after release, the peak speed, and kappa from a(z) fitted as the paper
does (Eq. 2 with lambda = the container radius) over the penetration phase:

    m (g - a) = kappa lambda (1 - exp(-z / lambda))      (least squares through the origin)

Two ladders:

- ``load``: the numerics (E = 1e7, 3e6, 1e6 Pa; dt = 1e-6 s, 0.2 and 0.3 T_R) against the paper's
  E = 1e7 Pa, dt = 1e-6 s, every rung sinking on the same bed per seed (paired), plus the bed
  preparation (a bed packed at the sink's E against the soft bed every rung uses);
- ``farfield``: frozen far-field beads (farfield.frozen_outside_radius_m, frozen_below_m) in a
  wider container, against the same scene fully integrated, paired.

Run ``python bench/paper_load.py -o ~/sinkdem-bench --doc docs/benchmarks.md``: finished runs are
reused (result.json of the same spec hash), so it can be stopped and started again.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np

from orchestrator import scene as S
from orchestrator.ladder.load_report import pareto_plot, section, table
from orchestrator.ladder.report import write_doc_section
from orchestrator.ladder.statistics import mean_se
from orchestrator.run.result import RunStatus, as_result, read_result
from orchestrator.run.runner import RunOptions, run_scene

FIXED_TIMES_S = (0.02, 0.04, 0.06, 0.08)
"""Times after release at which depth and speed are compared."""
FIT_WINDOW_S = (0.005, 0.08)
"""Penetration phase used for kappa: after the first contact transient, before the floor."""
METRICS = ("z_t2_m", "z_t4_m", "z_t6_m", "z_t8_m", "v_t4_m_s", "v_max_m_s", "kappa_N_m")
HEADLINE = ("z_t8_m", "v_max_m_s", "kappa_N_m")
LIMITS = {"z_t8_m": 0.03, "v_max_m_s": 0.03, "kappa_N_m": 0.05}
"""The error line of the issue: 3 % in depth and time stand-ins, 5 % in kappa."""

E = "material.youngs_modulus_Pa"
F = "numerics.timestep_rayleigh_fraction"
DT = "numerics.timestep_s"

LOAD_BASE = {
    "name": "paper-load",
    "description": "the paper's intruder and beads in a 5 cm container, 10 cm deep (paper-load "
    "ladder)",
    "bead": {"radius_m": 0.0025, "density_kg_m3": 14.0},
    "intruder": {"radius_m": 0.02, "density_kg_m3": 700.0},
    "container": {"radius_m": 0.05, "bed_depth_m": 0.10, "packing_fraction": 0.60},
    "material": {"youngs_modulus_Pa": 1.0e7},
    "settle": {
        "protocol": "target",
        "youngs_modulus_Pa": 1.0e5,
        "timestep_rayleigh_fraction": 0.3,
        "ke_per_bead_threshold": 1e-4,
    },
    "numerics": {"timestep_rayleigh_fraction": 0.3, "stiffness_policy": "fixed_E"},
    "stop": {"fixed_run": True, "max_time_s": 0.09},
    "output": {"trajectory_interval_s": 1e-4},
}
"""The ladder's scene, frozen here so its runs stay valid when the presets move."""

FARFIELD_BASE = {
    **LOAD_BASE,
    "name": "paper-load-wide",
    "description": "the paper's intruder and beads in a 10 cm container, 12 cm deep (far-field "
    "ladder)",
    "container": {"radius_m": 0.10, "bed_depth_m": 0.12, "packing_fraction": 0.61},
    "material": {"youngs_modulus_Pa": 1.0e6},
}


@dataclass(frozen=True)
class LoadRung:
    id: str
    group: str
    label: str
    sets: tuple = ()
    ref: str = "ref"
    paired: bool = True  # sinks on the ladder's shared bed of the same seed


def load_ladder() -> tuple[dict, list[LoadRung]]:
    return LOAD_BASE, [
        LoadRung("ref", "reference", "paper: E = 1e7 Pa, dt = 1e-6 s (0.062 T_R)", ((DT, 1.0e-6),)),
        LoadRung("E1e7-0.3", "timestep", "E = 1e7, dt = 0.3 T_R", ((F, 0.3),)),
        LoadRung("E3e6-0.2", "stiffness", "E = 3e6, dt = 0.2 T_R", ((E, 3.0e6), (F, 0.2))),
        LoadRung("E3e6-0.3", "stiffness", "E = 3e6, dt = 0.3 T_R", ((E, 3.0e6), (F, 0.3))),
        LoadRung("E1e6-0.2", "stiffness", "E = 1e6, dt = 0.2 T_R", ((E, 1.0e6), (F, 0.2))),
        LoadRung(
            "E1e6-0.3", "stiffness", "E = 1e6, dt = 0.3 T_R (paper-fast)", ((E, 1.0e6), (F, 0.3))
        ),
        LoadRung("E1e6-0.35", "timestep", "E = 1e6, dt = 0.35 T_R", ((E, 1.0e6), (F, 0.35))),
        LoadRung(
            "E1e6-0.4",
            "timestep",
            "E = 1e6, dt = 0.4 T_R (above the stable limit 0.35)",
            ((E, 1.0e6), (F, 0.4), ("numerics.allow_unstable_timestep", True)),
        ),
        LoadRung(
            "bed-dt0.35",
            "bed",
            "paper-fast numerics on a bed packed at dt = 0.35 T_R (not 0.3)",
            ((E, 1.0e6), (F, 0.3), ("settle.timestep_rayleigh_fraction", 0.35)),
            ref="E1e6-0.3",
            paired=False,
        ),
        LoadRung(
            "bed+sink-0.35",
            "bed",
            "bed and sink at dt = 0.35 T_R (the bed's own and the sink's)",
            ((E, 1.0e6), (F, 0.35), ("settle.timestep_rayleigh_fraction", 0.35)),
            ref="E1e6-0.3",
            paired=False,
        ),
        LoadRung(
            "bed-E1e7",
            "bed",
            "paper numerics on a bed packed at E = 1e7 (not the soft bed)",
            ((DT, 1.0e-6), ("settle.youngs_modulus_Pa", 1.0e7)),
            paired=False,
        ),
    ]


def farfield_ladder() -> tuple[dict, list[LoadRung]]:
    FR, FB = "farfield.frozen_outside_radius_m", "farfield.frozen_below_m"
    return FARFIELD_BASE, [
        LoadRung("ref", "reference", "E = 1e6, dt = 0.3 T_R, every bead integrated", ()),
        LoadRung("ff-r60", "farfield", "frozen beyond 60 mm of the axis (3 R)", ((FR, 0.06),)),
        LoadRung("ff-r45", "farfield", "frozen beyond 45 mm of the axis (2.25 R)", ((FR, 0.045),)),
        LoadRung(
            "ff-r60-b20",
            "farfield",
            "frozen beyond 60 mm and below 20 mm",
            ((FR, 0.06), (FB, 0.02)),
        ),
    ]


LADDERS = {"load": load_ladder, "farfield": farfield_ladder}


def rung_scene(base: dict, rung: LoadRung, seed: int) -> S.Scene:
    sets = [f"{k}={json.dumps(v) if isinstance(v, str) else repr(v)}" for k, v in rung.sets]
    return S.load_scene(base, sets=sets, seed=seed)


# ---------------------------------------------------------------- metrics


def trajectory_metrics(traj_csv: Path, g_m_s2: float, mass_kg: float, lambda_m: float) -> dict:
    """Depth and speed at FIXED_TIMES_S, peak speed, and kappa of Eq. 2 over FIT_WINDOW_S."""
    import pandas as pd

    d = pd.read_csv(traj_csv)
    t, z, v, a = (d[c].to_numpy() for c in ("t_s", "z_m", "v_m_s", "a_m_s2"))
    out: dict = {"t_end_s": float(t[-1]), "z_end_m": float(z[-1]), "v_max_m_s": float(v.max())}
    for tt in FIXED_TIMES_S:
        key = f"t{int(round(tt * 100))}"
        ok = tt <= t[-1]
        out[f"z_{key}_m"] = float(np.interp(tt, t, z)) if ok else None
        out[f"v_{key}_m_s"] = float(np.interp(tt, t, v)) if ok else None
    m = (t >= FIT_WINDOW_S[0]) & (t <= min(FIT_WINDOW_S[1], t[-1]))
    x = lambda_m * (1.0 - np.exp(-z[m] / lambda_m))
    y = mass_kg * (g_m_s2 - a[m])
    out["kappa_N_m"] = float(np.dot(x, y) / np.dot(x, x)) if m.sum() > 10 else None
    out["fit_points"] = int(m.sum())
    return out


# ---------------------------------------------------------------- running


def run_dir_of(out: Path, ladder: str, rung: LoadRung, seed: int) -> Path:
    return out / ladder / rung.id / f"seed-{seed}"


def _done(run_dir: Path, scene: S.Scene) -> Optional[dict]:
    """result.json of a complete run (any status) of this scene's target, else None."""
    res = read_result(run_dir)
    return (
        res.to_dict() if res is not None and res.spec_hash == S.Target.of(scene).spec_hash else None
    )


def run_one(
    out: Path, ladder: str, base: dict, rung: LoadRung, seed: int, np_ranks: int = 1
) -> dict:
    scene = rung_scene(base, rung, seed)
    rdir = run_dir_of(out, ladder, rung, seed)
    res = _done(rdir, scene)
    if res is None:
        t0 = time.time()
        opts = RunOptions(
            run_dir=rdir,
            bed_cache=out / "beds",
            progress=False,
            np_ranks=np_ranks,
            label=f"{ladder}/{rung.id}/{seed}",
        )
        res = run_scene(S.Target.of(scene), opts).to_dict()
        print(
            f"[{time.strftime('%H:%M:%S')}] {ladder}/{rung.id} seed {seed}: {res.get('status')} "
            f"in {time.time() - t0:.0f} s",
            file=sys.stderr,
            flush=True,
        )
    rec = {
        "ladder": ladder,
        "rung": rung.id,
        "group": rung.group,
        "label": rung.label,
        "seed": seed,
        "status": res.get("status"),
        "error": res.get("error"),
        "loop_s": res.get("loop_s"),
        "steps": res.get("steps"),
        "particles": res.get("particles"),
        "packing_fraction": res.get("packing_fraction"),
        "bed_key": res.get("bed_key"),
        "bed_wall_s": res.get("bed_wall_s"),
        "particle_steps_per_s": res.get("particle_steps_per_s"),
        "timestep_s": res.get("timestep_s"),
        "E_Pa": scene.material.youngs_modulus_Pa,
    }
    traj = rdir / "trajectory.csv"
    if as_result(res).status is not RunStatus.interrupted and traj.exists():  # ran to an end
        rec.update(
            trajectory_metrics(traj, scene.g_eff_m_s2, S.intruder_mass_kg(scene), S.lambda_m(scene))
        )
    return rec


def run_ladder(out: Path, name: str, seeds=(1, 2, 3), jobs: int = 1) -> list[dict]:
    base, rungs = LADDERS[name]()
    # the shared beds first (one per seed), then the rungs, cheapest first, the reference last
    order = sorted(rungs, key=lambda r: (r.id == "ref", r.group == "bed"))
    tasks = [(r, s) for r in order for s in seeds]
    with ThreadPoolExecutor(max_workers=jobs) as pool:
        recs = list(pool.map(lambda rs: run_one(out, name, base, rs[0], rs[1]), tasks))
    return recs


# ---------------------------------------------------------------- summary


def summarize(recs: list[dict], name: str) -> list[dict]:
    """Per rung: mean cost, and each metric's relative error against the rung's reference (paired
    per-seed differences when both sink on the same bed) with its standard error."""
    _, rungs = LADDERS[name]()
    by = {r.id: r for r in rungs}
    rows = []
    ref_cost = None
    for rung in rungs:
        rs = [r for r in recs if r["rung"] == rung.id and r.get("loop_s")]
        cost, _, n = mean_se(r["loop_s"] for r in rs)
        row = {
            "rung": rung.id,
            "group": rung.group,
            "label": rung.label,
            "n": n,
            "cost_s": cost,
            "timestep_s": rs[0]["timestep_s"] if rs else None,
            "packing_fraction": mean_se(r.get("packing_fraction") for r in rs)[0],
        }
        if rung.id == rung.ref:
            ref_cost = cost
        ref = by[rung.ref]
        for m in METRICS:
            x = {r["seed"]: r.get(m) for r in rs if r.get(m) is not None}
            y = {r["seed"]: r.get(m) for r in recs if r["rung"] == ref.id and r.get(m) is not None}
            mr, ser, nr = mean_se(y.values())
            row[m] = mean_se(x.values())[0]
            row[f"{m}_se"] = mean_se(x.values())[1]
            if not nr or not mr:
                row[f"{m}_err"], row[f"{m}_err_se"] = math.nan, math.nan
                continue
            if rung.paired and ref.paired:
                common = [k for k in x if k in y]
                d, sed, _ = mean_se(x[k] - y[k] for k in common)
            else:
                mx, sex, nx = mean_se(x.values())
                d, sed = mx - mr, math.sqrt(sex**2 + ser**2) if nx > 1 and nr > 1 else math.nan
            row[f"{m}_err"], row[f"{m}_err_se"] = d / mr, sed / abs(mr)
        rows.append(row)
    for row in rows:
        row["speedup"] = ref_cost / row["cost_s"] if ref_cost and row["cost_s"] else math.nan
        row["within"] = (
            all(abs(row.get(f"{m}_err", math.inf)) <= lim for m, lim in LIMITS.items())
            if row["rung"] != "ref"
            else True
        )
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "-o",
        "--out",
        type=Path,
        required=True,
        help="folder for runs and beds (outside the work tree)",
    )
    ap.add_argument(
        "--ladder", choices=sorted(LADDERS), action="append", help="which ladder (default: both)"
    )
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument(
        "--doc", type=Path, help="markdown file to write the tables into (docs/benchmarks.md)"
    )
    ap.add_argument("--figures", type=Path, default=Path("docs/figures"))
    ap.add_argument("--data", type=Path, default=Path("docs/data/bench-paper-load"))
    args = ap.parse_args(argv)
    command = "python bench/paper_load.py " + " ".join(argv if argv is not None else sys.argv[1:])
    for name in args.ladder or ["load", "farfield"]:
        recs = run_ladder(args.out, name, tuple(args.seeds), args.jobs)
        rows = summarize(recs, name)
        args.data.mkdir(parents=True, exist_ok=True)
        import pandas as pd

        pd.DataFrame(recs).to_csv(args.data / f"{name}-runs.csv", index=False)
        pd.DataFrame(rows).to_csv(args.data / f"{name}-summary.csv", index=False)
        fig = None
        if args.doc:
            p = pareto_plot(
                rows,
                args.figures / f"bench_pareto_paper_{name}.png",
                f"Ladder at the paper's load ({name}): cost against error",
            )
            fig = (
                str(p.relative_to(args.doc.parent)) if p.is_relative_to(args.doc.parent) else str(p)
            )
            base, _ = LADDERS[name]()
            doc = section(name, base, rows, recs, fig, command)
            write_doc_section(args.doc, f"paper-{name}", doc)
        print(table(rows))
    return 0
