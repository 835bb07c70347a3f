"""How LIGGGHTS runs a deck: Debian's liggghts 3.8.0 binary (or $SINKDEM_LIGGGHTS), MPI ranks
through Open MPI's mpirun, one rank as a Slurm job step inside an allocation."""

from __future__ import annotations

import os
import shutil
import subprocess
from functools import lru_cache
from pathlib import Path
from typing import Optional

from orchestrator.core.errors import EngineError
from orchestrator.engines.process import EngineProcess, slurm_launcher, srun_prefix

LIGGGHTS_INSTALL_HINT = (
    "LIGGGHTS not found: install it with `apt-get install -y liggghts` "
    "(Debian/Ubuntu package, LIGGGHTS-PUBLIC 3.8.0), or set SINKDEM_LIGGGHTS "
    "to the path of a liggghts binary"
)


@lru_cache(maxsize=4)
def liggghts_path() -> Optional[str]:
    env = os.environ.get("SINKDEM_LIGGGHTS")
    if env:
        return env if Path(env).is_file() else None
    return shutil.which("liggghts")


class Liggghts(EngineProcess):
    """The LIGGGHTS binary (Debian's liggghts 3.8.0); MPI ranks through Open MPI's mpirun."""

    backend = "liggghts"
    log_banner = "LIGGGHTS"

    def __init__(self):
        if liggghts_path() is None:
            raise EngineError(LIGGGHTS_INSTALL_HINT)

    def command(self, deck, log, np, threads):
        # `-screen none` segfaults in 3.8.0: fix insert/pack's Region::reset_random prints to the
        # (NULL) screen; send the screen to the null device instead
        base = [liggghts_path(), "-in", deck, "-log", log, "-screen", os.devnull]
        srun = slurm_launcher()
        if np == 1:
            return srun_prefix(srun, 1, threads, self.step_name) + base if srun else base
        mpirun = shutil.which("mpirun.openmpi") or shutil.which("mpirun")
        if mpirun is None:
            raise EngineError(
                "np > 1 with LIGGGHTS needs Open MPI's mpirun (apt-get install -y openmpi-bin)"
            )
        extra = ["--allow-run-as-root", "--oversubscribe"] if os.geteuid() == 0 else []
        return [mpirun, *extra, "-np", str(np)] + base

    @staticmethod
    def version() -> str:
        path = liggghts_path()
        if path is None:
            raise EngineError(LIGGGHTS_INSTALL_HINT)
        # -log none: `liggghts -h` alone writes log.liggghts into the caller's folder
        out = subprocess.run(
            [path, "-log", "none", "-h"], capture_output=True, text=True, timeout=30
        ).stdout
        first = out.strip().splitlines()[0] if out.strip() else "LIGGGHTS (unknown version)"
        return first
