"""Regenerate tests/logs_corpus/lammps-2025/: LAMMPS logs written on this machine at 1, 2 and 4
ranks.

Run by hand (never by pytest), from the worktree root, with the project's venv:

    nice -n 5 .venv/bin/python tests/logs_corpus/make_lammps_corpus.py

The engine is the LAMMPS PyPI wheel's `lmp` (22 Jul 2025 - Update 4), under the wheel's MPICH
`mpiexec -np N` for 2 and 4 ranks (oversubscribing a 2-core machine is fine for decks this small).
The decks are below and in MANIFEST.json; they exercise what real users' logs contain and our own
decks do not: thermo columns named `c_x[1]`, `v_y`, `f_ave[2]`, a compute whose id is a number
(`c_1`), columns renamed with `thermo_modify colname` to `1` and `ts[2]`, `fix print` INFO lines
and `WARNING: Lost atoms` between thermo rows, YAML and `line multi` thermo, `minimize`, `run 0`,
and a run stopped mid-way by an ERROR (`fix halt ... error hard`). The logs are not edited.

The lammps repository's own example logs (examples/*/log.*) are NOT in the corpus: this project
does not commit material taken from public repositories, so the LAMMPS part of the corpus is these
logs plus the shared reference logs of /work/shared/reference-logs (tests/reference/).
"""

from __future__ import annotations

import datetime as _dt
import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
OUT = HERE / "lammps-2025"
MANIFEST = HERE / "MANIFEST.json"
BIN = Path(sys.prefix) / "bin"

LJ = """\
units lj
atom_style atomic
lattice fcc 0.8442
region box block 0 4 0 4 0 4
create_box 1 box
create_atoms 1 box
mass 1 1.0
velocity all create 3.0 87287 loop geom
pair_style lj/cut 2.5
pair_coeff 1 1 1.0 1.0 2.5
neighbor 0.3 bin
neigh_modify every 20 delay 0 check no
fix 1 all nve
compute x all msd
compute 1 all ke
variable y equal 2*temp
fix ave all ave/time 5 2 10 c_thermo_temp c_thermo_press
thermo 10
thermo_style custom step temp c_x[1] c_x[4] v_y c_1 f_ave[2] press
run 30
thermo_modify colname c_1 1 colname f_ave[2] ts[2] colname v_y v_y
run 30
print "INFO: between runs 1 2 3"
fix p all print 10 "INFO: step $(step) atoms $(atoms)" screen yes
thermo_style custom step pe c_x[2]
thermo_modify line yaml
run 20
unfix p
thermo_style custom step temp etotal
thermo_modify line multi
run 20
thermo_modify line one norm yes
minimize 1e-4 1e-6 50 500
run 0
"""

GRAN = """\
units si
atom_style sphere
boundary p p f
newton off
comm_modify vel yes
region box block 0 0.04 0 0.04 0 0.08 units box
create_box 1 box
pair_style granular
pair_coeff * * hertz/material 1e6 0.3 0.3 tangential mindlin NULL 1.0 0.5 damping coeff_restitution
timestep 2e-5
region ins block 0.005 0.035 0.005 0.035 0.05 0.075 units box
fix ins all pour 60 1 4767548 vol 0.3 20 diam one 0.004 dens 1000 1000 region ins
fix g all gravity 9.81 vector 0 0 -1
fix nve all nve/sphere
compute 1 all erotate/sphere
compute xc all com
variable ztop equal bound(all,zmax)
thermo 500
thermo_style custom step atoms ke c_1 c_xc[3] v_ztop cpu
thermo_modify lost warn norm no
run 3000
unfix ins
"""

GRAN_FLOOR = """\
fix floor all wall/gran granular hertz/material 1e6 0.3 0.3 tangential mindlin NULL 1.0 0.5 \
damping coeff_restitution zplane 0.0 NULL
thermo_style custom step atoms ke c_1 c_xc[3]
thermo_modify lost warn
run 2000
"""

GRAN_ERROR = """\
thermo_style custom step atoms ke c_xc[3] v_ztop
thermo_modify lost warn norm no
thermo 200
fix stop all halt 100 v_ztop < 0.03 error hard message yes
run 20000
"""

DECKS = {  # name -> (deck, ranks, expected rc == 0)
    "log.lj-columns.np1": (LJ, 1, True),
    "log.lj-columns.np2": (LJ, 2, True),
    "log.lj-columns.np4": (LJ, 4, True),
    "log.gran-pour-lost.np1": (GRAN + GRAN_FLOOR, 1, True),
    "log.gran-pour-lost.np2": (GRAN + GRAN_FLOOR, 2, True),
    "log.gran-pour-lost.np4": (GRAN + GRAN_FLOOR, 4, True),
    "log.gran-lost-error.np1": (GRAN + GRAN_ERROR, 1, False),
    "log.gran-lost-error.np4": (GRAN + GRAN_ERROR, 4, False),
}


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    manifest = (
        json.loads(MANIFEST.read_text()) if MANIFEST.exists() else {"files": {}, "skipped": {}}
    )
    for name, (deck, ranks, ok) in DECKS.items():
        with tempfile.TemporaryDirectory(prefix="lmp-corpus-") as tmp:
            (Path(tmp) / "in.deck").write_text(deck)
            cmd = ([str(BIN / "mpiexec"), "-np", str(ranks)] if ranks > 1 else []) + [
                str(BIN / "lmp"),
                "-in",
                "in.deck",
                "-log",
                "log.out",
                "-screen",
                "none",
            ]
            rc = subprocess.run(cmd, cwd=tmp, capture_output=True, timeout=300).returncode
            if (rc == 0) != ok:
                raise SystemExit(f"{name}: rc {rc}")
            shutil.copyfile(Path(tmp) / "log.out", OUT / name)
            first = (OUT / name).read_text().splitlines()[0]
            manifest["files"][f"lammps-2025/{name}"] = {
                "source": "written here by tests/logs_corpus/make_lammps_corpus.py (deck below)",
                "engine": first,
                "release": "LAMMPS 22 Jul 2025 - Update 4 (PyPI wheel)",
                "ranks": ranks,
                "produced": " ".join(cmd).replace(str(BIN), ".venv/bin"),
                "rc": rc,
                "date": _dt.datetime.now().isoformat(timespec="seconds"),
                "deck": deck,
            }
            print(f"ok   {name}: rc {rc}")
    MANIFEST.write_text(json.dumps(manifest, indent=1, sort_keys=True) + "\n")


if __name__ == "__main__":
    main()
