"""Cross-engine benchmark: the same scene on LAMMPS and LIGGGHTS over several seeds.

Runs three campaigns of one scene at one g_eff over N seeds:
  lammps          the paper's contact model (kt/kn = 2/7, gamma_t/gamma_n = 0.1)
  liggghts        LIGGGHTS 3.8 hertz (its kt/kn and gamma_t/gamma_n follow from nu)
  lammps-lratios  LAMMPS with LIGGGHTS's ratios: isolates the contact-model difference
and writes a markdown section (z_sink and t_sink mean +- standard error over seeds, the
difference between engines against the combined error, particle-steps per second).

Usage: python bench/bench_engines.py [--scene ci] [--g earth] [--seeds 5] [--jobs 1] [-o
runs/bench-engines]
       [--md docs/benchmarks.md]
"""

from __future__ import annotations

import argparse
import math
import platform
import subprocess
import sys
from datetime import date
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parent.parent

from orchestrator.engines.liggghts.contact import liggghts_ratios  # noqa: E402
from orchestrator.engines.registry import engine_version  # noqa: E402


def campaign(path: Path, scene: str, g: str, seeds: int, backend: str, sets: dict) -> Path:
    lines = [f'name = "{path.stem}"', f'scene = "{scene}"', f'backend = "{backend}"', "[set]"]
    lines += [f'"{k}" = {v!r}' for k, v in sets.items()]
    lines += ["[sweep]", f'g_eff = ["{g}"]', f"seed = {list(range(1, seeds + 1))}"]
    path.write_text("\n".join(lines) + "\n")
    return path


def mean_se(x: pd.Series) -> tuple[float, float]:
    x = x.dropna().astype(float)
    return float(x.mean()), float(x.std(ddof=1) / math.sqrt(len(x))) if len(x) > 1 else math.nan


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--scene", default="ci")
    ap.add_argument("--g", default="earth")
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("-o", "--output", default="runs/bench-engines")
    ap.add_argument("--md", default=str(ROOT / "docs" / "benchmarks.md"))
    a = ap.parse_args(argv)
    out = Path(a.output)
    out.mkdir(parents=True, exist_ok=True)
    kt, gt = liggghts_ratios(0.3)
    configs = {
        "lammps": ("lammps", {}),
        "liggghts": ("liggghts", {}),
        "lammps-lratios": (
            "lammps",
            {"material.kt_over_kn": kt, "material.gammat_over_gamman": gt},
        ),
    }
    rows = {}
    for name, (backend, sets) in configs.items():
        f = campaign(out / f"{name}.toml", a.scene, a.g, a.seeds, backend, sets)
        cmd = [
            sys.executable,
            "-m",
            "orchestrator.cli",
            "campaign",
            str(f),
            "-o",
            str(out / name),
            "--jobs",
            str(a.jobs),
            "--no-progress",
            "--no-report",
        ]
        print("+", " ".join(cmd), flush=True)
        subprocess.run(cmd, check=False)
        rows[name] = pd.read_csv(out / name / "results.csv")
    stats = {}
    for name, df in rows.items():
        ok = df[df["status"] == "ok"]
        stats[name] = {
            "n": len(ok),
            "of": len(df),
            "z": mean_se(ok["z_sink_m"]),
            "t": mean_se(ok["t_sink_s"]),
            "kappa": mean_se(ok["kappa_N_m"]),
            "psps": mean_se(ok["particle_steps_per_s"]),
            "z_sd": float(ok["z_sink_m"].std(ddof=1)),
            "t_sd": float(ok["t_sink_s"].std(ddof=1)),
        }

    def diff(a_, b_, key):
        (ma, sa), (mb, sb) = stats[a_][key], stats[b_][key]
        d = mb - ma
        se = math.hypot(sa, sb)
        return d, se, abs(d) / se if se > 0 else math.inf

    L = [
        "## Cross-engine comparison: LAMMPS and LIGGGHTS on the same scene",
        "",
        f"Machine: {platform.machine()}, 2 cores (shared); date {date.today().isoformat()}; "
        f"engines: {engine_version('lammps')}, {engine_version('liggghts')}.",
        f"Command: `python bench/bench_engines.py --scene {a.scene} --g {a.g} --seeds {a.seeds} "
        f"--jobs {a.jobs}`; "
        f"scene `{a.scene}` at g_eff = {a.g}, seeds 1-{a.seeds}, one rank per run.",
        "",
        "| configuration | runs ok | z_sink [mm] | seed sd [mm] | t_sink [s] | seed sd [s] | "
        "kappa [N/m] | particle-steps/s |",
        "|---|---|---|---|---|---|---|---|",
    ]
    label = {
        "lammps": "LAMMPS, paper model (kt/kn 2/7, gt/gn 0.1)",
        "liggghts": f"LIGGGHTS hertz (kt/kn {kt:.3f}, gt/gn {gt:.3f} from nu)",
        "lammps-lratios": f"LAMMPS with LIGGGHTS's ratios ({kt:.3f}, {gt:.3f})",
    }
    for name, s in stats.items():
        L.append(
            f"| {label[name]} | {s['n']}/{s['of']} | {s['z'][0] * 1e3:.2f} +- "
            f"{s['z'][1] * 1e3:.2f} | "
            f"{s['z_sd'] * 1e3:.2f} | {s['t'][0]:.3f} +- {s['t'][1]:.3f} | {s['t_sd']:.3f} | "
            f"{s['kappa'][0]:.3f} +- {s['kappa'][1]:.3f} | {s['psps'][0]:.3g} |"
        )
    L += ["", "Means +- standard error over seeds; sd is the seed-to-seed standard deviation.", ""]
    for x, y in (
        ("lammps", "liggghts"),
        ("lammps-lratios", "liggghts"),
        ("lammps", "lammps-lratios"),
    ):
        dz, sez, nz = diff(x, y, "z")
        dt, set_, nt = diff(x, y, "t")
        L.append(
            f"- {y} - {x}: z_sink {dz * 1e3:+.2f} +- {sez * 1e3:.2f} mm ({nz:.1f} sigma), "
            f"t_sink {dt:+.3f} +- {set_:.3f} s ({nt:.1f} sigma)"
        )
    ratio = stats["liggghts"]["psps"][0] / stats["lammps"]["psps"][0]
    L += [
        "",
        f"Throughput: LIGGGHTS / LAMMPS particle-steps per second = {ratio:.2f} on this scene "
        f"(sink phase, "
        "from each engine's own loop time).",
        "",
    ]
    text = "\n".join(L) + "\n"
    from orchestrator.ladder.report import write_doc_section

    write_doc_section(Path(a.md), "engines", text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
