"""What one bead pair costs per step in the project's contact kernel, against LAMMPS's older one.

    .venv/bin/python bench/bench_pair_cost.py [--reps 3] [--steps 600] [-o DIR] \
        [--doc docs/benchmarks.md]

The full-scale sink spends most of its loop in the pair computation (docs/benchmarks.md, "Beds in
minutes": Pair 72 % of the 1 g sink's loop). This measures that cost on its own: one packed block
of 21 600 beads of the paper's size (r = 2.5 mm, rho = 14 kg/m3, an fcc lattice 0.5 % closer than
touching, jittered by 10 um, so every bead has its 12 contacts; 129 600 pairs), integrated for
`--steps` steps on one rank by the LAMMPS wheel's `lmp`, once with each kernel:

  granular  pair_style granular, hertz/material 1e6 Pa + tangential mindlin + damping
            coeff_restitution 0.2 (the decks' law, templates/lammps/contact.j2)
  gran      pair_style gran/hertz/history with the same kn = 4/3 E*, kt = 2/7 kn and friction, and
            viscous damping (its own form: a cost comparison, not the same physics)

The kernels alternate (A B, then B A, ...) so that a shared machine's load falls on both alike; the
figure is the engine log's `Pair` time per pair-step (Pair / (steps x pairs)) and the ratio of the
two within each repetition.
"""

from __future__ import annotations

import argparse
import re
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

from orchestrator.engines.process import child_env  # noqa: E402
from orchestrator.ladder.report import machine_info, write_doc_block  # noqa: E402

BLOCK = """units           si
atom_style      sphere
atom_modify     map array
comm_modify     vel yes
variable        d equal 0.005
lattice         fcc $(v_d*sqrt(2)*0.995)
region          b block 0 30 0 30 0 6
create_box      1 b
create_atoms    1 box
set             type 1 diameter ${d} density 14
displace_atoms  all random 1e-5 1e-5 1e-5 1 units box
velocity        all create 1e-9 1 loop geom
neighbor        0.0005 bin
neigh_modify    delay 0 every 1 check yes
fix             integrate all nve/sphere
timestep        1e-5
thermo          100
"""
KERNELS = {
    "granular": "pair_style      granular\n"
    "pair_coeff      * * hertz/material 1000000.0 0.2 0.3 tangential mindlin 209314.5 0.1 0.5 "
    "damping coeff_restitution\n",
    "gran": "pair_style      gran/hertz/history 732600.7 209314.5 1000.0 100.0 0.5 1\n"
    "pair_coeff      * *\n",
}
PAIR_RE = re.compile(r"^Pair\s*\|\s*([\d.eE+-]+)\s*\|\s*([\d.eE+-]+)", re.M)
NEIGHS_RE = re.compile(r"^Neighs:\s+([\d.eE+-]+)", re.M)
LOOP_RE = re.compile(r"^Loop time of ([\d.eE+-]+) on (\d+) procs for (\d+) steps", re.M)


def _machine() -> str:
    m = machine_info()
    return (
        f"{m['cpu']}, {m['cores']} cores, {m['lammps_version']}, {m['date']}, load "
        f"{m['load1']:.2f} at the start"
    )


def run_kernel(name: str, steps: int, folder: Path) -> dict:
    """One run of kernel `name`: its Pair time, pairs, steps and ns per pair-step."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "in.bench").write_text(BLOCK + KERNELS[name] + f"run             {steps}\n")
    lmp = ROOT / ".venv" / "bin" / "lmp"
    subprocess.run(
        [str(lmp), "-in", "in.bench", "-log", "log.bench", "-screen", "none"],
        cwd=folder,
        env=child_env(1),
        check=True,
    )
    text = (folder / "log.bench").read_text()
    pair_s = float(PAIR_RE.search(text).group(2))
    pairs = float(NEIGHS_RE.search(text).group(1))
    loop = LOOP_RE.search(text)
    n_steps = int(loop.group(3))
    return {
        "kernel": name,
        "pair_s": pair_s,
        "loop_s": float(loop.group(1)),
        "pairs": pairs,
        "steps": n_steps,
        "ns_per_pair_step": 1e9 * pair_s / (n_steps * pairs),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--steps", type=int, default=600)
    ap.add_argument("-o", "--out", type=Path, default=Path("/tmp/sinkdem-bench-pair"))
    ap.add_argument("--doc", type=Path, default=None)
    args = ap.parse_args(argv)
    rows, ratios = [], []
    for rep in range(args.reps):
        order = ["granular", "gran"] if rep % 2 == 0 else ["gran", "granular"]
        got = {k: run_kernel(k, args.steps, args.out / f"rep{rep}-{k}") for k in order}
        rows += [dict(rep=rep, **got[k]) for k in order]
        ratios.append(got["granular"]["ns_per_pair_step"] / got["gran"]["ns_per_pair_step"])
        print(
            f"rep {rep}: granular {got['granular']['ns_per_pair_step']:.0f} ns, gran "
            f"{got['gran']['ns_per_pair_step']:.0f} ns per pair-step, ratio {ratios[-1]:.2f}",
            file=sys.stderr,
        )
    med = {
        k: statistics.median(r["ns_per_pair_step"] for r in rows if r["kernel"] == k)
        for k in KERNELS
    }
    lines = [
        f"Command: `python bench/bench_pair_cost.py --reps {args.reps} --steps {args.steps}"
        f"{' --doc ' + str(args.doc) if args.doc else ''}`. Machine: {_machine()}.",
        "",
        "| kernel | ns per pair-step (median) | per repetition | Pair share of the loop |",
        "|---|---:|---|---:|",
    ]
    for k in KERNELS:
        mine = [r for r in rows if r["kernel"] == k]
        each = ", ".join(f"{r['ns_per_pair_step']:.0f}" for r in mine)
        share = statistics.median(r["pair_s"] / r["loop_s"] for r in mine) * 100
        lines.append(f"| {k} | {med[k]:.0f} | {each} | {share:.0f} % |")
    lines += [
        "",
        f"granular / gran, per repetition: {', '.join(f'{x:.2f}' for x in ratios)} "
        f"(median {statistics.median(ratios):.2f}); {int(rows[0]['pairs'])} pairs, "
        f"{rows[0]['steps']} steps, one rank.",
    ]
    body = "\n".join(lines)
    print(body)
    if args.doc:
        write_doc_block(args.doc, "pair-cost", body, "## The contact kernel's cost per pair")
    return 0


if __name__ == "__main__":
    sys.exit(main())
