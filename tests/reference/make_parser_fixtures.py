"""Produce the parser fixtures under tests/reference/fixtures/ by running the REAL engines.

Run once (by hand, not by pytest) and commit what it writes:

    cd /work/main && .venv/bin/python tests/reference/make_parser_fixtures.py

Every log and dump in fixtures/ is written by LAMMPS (the PyPI wheel's `lmp`, under the wheel's
MPICH `mpiexec` for 2 ranks) or by LIGGGHTS 3.8.0 (`/usr/bin/liggghts`, under Open MPI's `mpirun`
for 2 ranks). The only files not written by an engine are the `*.cut` logs: a real log cut in the
middle of one line, the way a killed job leaves it. fixtures/MANIFEST.json records, for each file,
the engine banner, the command line, the exit code, the date and what the file is there to show.
Runtime: a few seconds.
"""

from __future__ import annotations

import datetime as _dt
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
OUT = HERE / "fixtures"
VENV_BIN = Path(sys.prefix) / "bin"  # run with the project's venv python: its lmp and mpiexec
LMP = [str(VENV_BIN / "lmp")]
MPIEXEC_LMP = [str(VENV_BIN / "mpiexec"), "-np", "2"]
LIGGGHTS = ["liggghts"]
MPIRUN_LIGGGHTS = ["mpirun", "--allow-run-as-root", "-np", "2"]

LJ_SETUP = """\
units lj
atom_style atomic
lattice fcc 0.8442
region box block 0 {n} 0 {n} 0 {n}
create_box 1 box
create_atoms 1 box
mass 1 1.0
velocity all create 3.0 87287 loop geom
pair_style lj/cut 2.5
pair_coeff 1 1 1.0 1.0 2.5
neighbor 0.3 bin
neigh_modify every 20 delay 0 check no
fix 1 all nve
"""

GRAN_SETUP = """\
units si
atom_style sphere
boundary p p f
newton off
comm_modify vel yes
region box block 0 0.05 0 0.05 0 0.05 units box
create_box 1 box
create_atoms 1 random 30 4242 NULL overlap 0.006 maxtry 100
set type 1 diameter 0.005 density 1000
pair_style granular
pair_coeff * * hertz/material 1e7 0.2 0.3 tangential mindlin NULL 1.0 0.5 damping coeff_restitution
fix g all gravity 9.81 vector 0 0 -1
fix nve all nve/sphere
timestep 1e-4
"""

LIGGGHTS_SETUP = """\
atom_style granular
atom_modify map array
boundary f f f
newton off
communicate single vel yes
units si
region reg block -0.02 0.02 -0.02 0.02 0 0.06 units box
create_box 1 reg
neighbor 0.001 bin
neigh_modify delay 0
fix m1 all property/global youngsModulus peratomtype 1e7
fix m2 all property/global poissonsRatio peratomtype 0.3
fix m3 all property/global coefficientRestitution peratomtypepair 1 0.2
fix m4 all property/global coefficientFriction peratomtypepair 1 0.5
pair_style gran model hertz tangential history
pair_coeff * *
fix gravi all gravity 9.81 vector 0.0 0.0 -1.0
fix pts1 all particletemplate/sphere 15485863 atom_type 1 density constant 14 radius constant 0.0025
fix pdd1 all particledistribution/discrete 32452843 1 pts1 1.0
region ins cylinder z 0 0 0.012 0.03 0.055 units box
fix integr all nve/sphere
"""

# name -> (engine, launcher, extra args, env, deck, expected rc == 0?, what it shows)
RUNS = {
    "lammps-2025/log.lj-yaml.np1": (
        "lammps",
        [],
        [],
        {},
        LJ_SETUP.format(n=5)
        + """\
thermo 25
thermo_style custom step temp pe press
thermo_modify line yaml
run 100
thermo_style yaml
run 50
""",
        True,
        "thermo as YAML: `thermo_modify line yaml` (4 keywords, 5 rows) then `thermo_style yaml` "
        "(12 keywords, 3 rows); a WARNING between the runs",
    ),
    "lammps-2025/log.lj-multi-one.np2": (
        "lammps",
        MPIEXEC_LMP,
        [],
        {},
        LJ_SETUP.format(n=5)
        + """\
thermo 25
thermo_style multi
run 50
thermo_style one
run 50
run 50 pre no post no
run 0
minimize 1e-4 1e-6 100 1000
""",
        True,
        "2 MPI ranks; thermo_style multi (3 records), one, `run pre no post no` (no timing block), "
        "`run 0`, `minimize` (Minimization stats inside the timing block): 5 sections",
    ),
    "lammps-2025/log.lj-one.omp2": (
        "lammps",
        [],
        ["-sf", "omp", "-pk", "omp", "2"],
        {"OMP_NUM_THREADS": "2"},
        LJ_SETUP.format(n=3)
        + """\
thermo 10
thermo_style one
run 20
""",
        True,
        "1 MPI rank x 2 OpenMP threads: the Loop line says `on 2 procs`, the CPU line `1 MPI "
        "tasks x 2 "
        "OpenMP threads`",
    ),
    "lammps-2025/log.gran-lost-warn-error.np2": (
        "lammps",
        MPIEXEC_LMP,
        [],
        {},
        GRAN_SETUP
        + """\
thermo 100
thermo_style custom step atoms ke cpu
thermo_modify lost warn
run 1500
thermo_style custom step atoms ke
run 500
fix bad all print 10 "x" file /nonexistent/dir/out.txt
run 10
""",
        False,
        "granular beads falling out of a `boundary p p f` box: a two-line `WARNING: Lost atoms` "
        "inside "
        "the thermo rows of run 1; run 2 with other columns; then `ERROR on proc 0:` between runs",
    ),
    "lammps-2025/log.gran-lost-error-midrun.np1": (
        "lammps",
        [],
        [],
        {},
        GRAN_SETUP
        + """\
thermo 20
thermo_style custom step atoms ke
run 60
thermo_modify lost error
run 1000
""",
        False,
        "run 1 complete; run 2 dies mid-run with `ERROR: Lost atoms` after some thermo rows",
    ),
    "lammps-2025/log.lj-unknown-style.np1": (
        "lammps",
        [],
        [],
        {},
        LJ_SETUP.format(n=3)
        + """\
thermo 10
run 20
fix 2 all nve/bogus
run 20
""",
        False,
        "one complete run, then `ERROR: Unrecognized fix style` and its `Last command:` line",
    ),
    "lammps-2025/dumps": (
        "lammps",
        MPIEXEC_LMP,
        [],
        {},
        LJ_SETUP.format(n=4)
        + """\
dump d1 all custom 20 dump.lj.sorted id type x y z vx vy vz fx fy fz
dump_modify d1 sort id
dump d2 all custom 20 dump.lj.unsorted.gz id type x y z vx vy vz
dump d3 all atom 20 dump.lj.atom
dump d4 all custom 20 dump.lj.units-time id x y z
dump_modify d4 units yes time yes
thermo 50
run 100
undump d1
undump d2
undump d3
undump d4
change_box all triclinic
change_box all xy final 1.5 yz final -0.7 remap units box
dump d5 all atom 10 dump.lj.tri.atom
dump d6 all custom 10 dump.lj.tri.custom id type x y z xs ys zs
dump_modify d6 sort id
run 20
""",
        True,
        "256-atom LJ, 2 ranks: custom dump sorted by id; unsorted gzip dump; atom dump (scaled xs "
        "ys "
        "zs); ITEM: UNITS / ITEM: TIME; triclinic atom dump + a custom dump with both x and xs",
    ),
    "liggghts-3.8.0/log.insert-two-runs.np2": (
        "liggghts",
        MPIRUN_LIGGGHTS,
        [],
        {},
        LIGGGHTS_SETUP
        + """\
timestep 2e-6
fix cyl all wall/gran model hertz tangential history primitive type 1 zcylinder 0.015 0. 0.
fix bot all wall/gran model hertz tangential history primitive type 1 zplane 0.0
fix ins all insert/rate/region seed 32452867 distributiontemplate pdd1 nparticles 120 \
particlerate 20000 insert_every 1000 overlapcheck yes vel constant 0. 0. -0.5 region ins \
ntry_mc 1000
compute ke all ke
thermo_style custom step atoms c_ke cpu
thermo 500
thermo_modify lost ignore norm no
dump d all custom 1000 dump.liggghts id type x y z vx vy vz fx fy fz radius
run 3000
unfix ins
thermo_style custom step atoms c_ke
run 2000
""",
        True,
        "2 MPI ranks; `INFO: Particle insertion`, ` - a total of` and `WARNING:` lines inside the "
        "thermo rows; two runs with different columns; old-style `Pair  time (%)` timing; a dump",
    ),
    "liggghts-3.8.0/log.lost-error-midrun.np1": (
        "liggghts",
        [],
        [],
        {},
        LIGGGHTS_SETUP
        + """\
timestep 1e-5
fix ins all insert/pack seed 32452867 distributiontemplate pdd1 maxattempt 100 insert_every once \
overlapcheck yes all_in yes vel constant 0. 0. -0.5 region ins particles_in_region 20
thermo_style custom step atoms ke
thermo 500
thermo_modify lost error norm no
run 2000
run 10000
""",
        False,
        "beads fall through the open floor: run 1 complete, run 2 ends mid-run in `ERROR: Lost "
        "atoms` "
        "(LIGGGHTS prints `original 15 current 15`)",
    ),
}

# cut a real log in the middle of the k-th line that starts with `prefix` (as a killed job does)
CUTS = {
    "lammps-2025/log.lj-yaml.np1.cut": (
        "lammps-2025/log.lj-yaml.np1",
        "  - [",
        3,
        "cut inside the 3rd YAML data row of run 1",
    ),
    "lammps-2025/log.lj-multi-one.np2.cut": (
        "lammps-2025/log.lj-multi-one.np2",
        "PotEng",
        2,
        "cut inside the 2nd thermo_style multi record",
    ),
    "liggghts-3.8.0/log.insert-two-runs.np2.cut": (
        "liggghts-3.8.0/log.insert-two-runs.np2",
        "    4000 ",
        1,
        "cut inside a thermo row of run 2",
    ),
}


def _banner(log: Path) -> str:
    with open(log, errors="replace") as fh:
        return fh.readline().strip()


def _run(name, engine, launcher, extra, env, deck, ok, note, manifest):
    with tempfile.TemporaryDirectory(prefix="sinkdem-fixture-") as tmp:
        tmp = Path(tmp)
        (tmp / "in.deck").write_text(deck)
        exe = LMP if engine == "lammps" else LIGGGHTS
        cmd = launcher + exe + extra + ["-in", "in.deck", "-log", "log.out"]
        # LIGGGHTS 3.8.0 segfaults with `-screen none` in insert/rate/region (Region::reset_random
        # fprintf()s to the NULL screen), so its screen output is captured instead
        cmd += ["-screen", "none"] if engine == "lammps" else ["-echo", "both"]
        full_env = dict(os.environ, **env)
        proc = subprocess.run(
            cmd, cwd=tmp, env=full_env, capture_output=True, text=True, timeout=300
        )
        if (proc.returncode == 0) != ok:
            raise SystemExit(
                f"{name}: rc={proc.returncode}, expected {'0' if ok else 'nonzero'}\n"
                f"{proc.stdout[-2000:]}\n{proc.stderr[-2000:]}"
            )
        shown = " ".join(cmd).replace(str(VENV_BIN), ".venv/bin")
        if name.endswith("/dumps"):
            dest = OUT / name
            dest.mkdir(parents=True, exist_ok=True)
            for f in sorted(tmp.glob("dump.*")):
                shutil.copy(f, dest / f.name)
                manifest[f"{name}/{f.name}"] = dict(
                    engine=_banner(tmp / "log.out"), command=shown, rc=proc.returncode, shows=note
                )
            shutil.copy(tmp / "log.out", dest / "log.dumps")
            (dest / "in.dumps").write_text(deck)
            return
        dest = OUT / name
        dest.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(tmp / "log.out", dest)
        for f in sorted(tmp.glob("dump.*")):
            shutil.copy(f, dest.parent / f"{f.name}.{dest.name.split('.', 1)[1]}")
        manifest[name] = dict(
            engine=_banner(dest), command=shown, rc=proc.returncode, shows=note, deck=deck
        )


def _cut(name, src, prefix, k, note, manifest):
    text = (OUT / src).read_text()
    pos, seen = 0, 0
    for line in text.splitlines(keepends=True):
        if line.startswith(prefix):
            seen += 1
            if seen == k:
                (OUT / name).write_text(text[: pos + len(line.rstrip("\n")) // 2])
                manifest[name] = dict(
                    engine=manifest[src]["engine"], command=f"cut of {src}", rc=None, shows=note
                )
                return
        pos += len(line)
    raise SystemExit(f"{name}: no line {k} starting with {prefix!r} in {src}")


def main() -> None:
    OUT.mkdir(exist_ok=True)
    manifest: dict[str, dict] = {}
    for name, spec in RUNS.items():
        print("running", name, flush=True)
        _run(name, *spec, manifest)
    for name, spec in CUTS.items():
        _cut(name, *spec, manifest)
    meta = dict(
        date=_dt.datetime.now().isoformat(timespec="seconds"),
        machine=platform.node(),
        python=sys.version.split()[0],
        files=manifest,
    )
    (OUT / "MANIFEST.json").write_text(json.dumps(meta, indent=1) + "\n")
    print("wrote", len(manifest), "fixtures to", OUT)


if __name__ == "__main__":
    main()
