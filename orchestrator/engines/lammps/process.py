"""How LAMMPS runs a deck: its Python module (the PyPI wheel) in a child process (worker.py), or
the wheel's `lmp` executable; under mpiexec (the mpich wheel's) or as a Slurm job step."""

from __future__ import annotations

import shutil
import sys
from importlib import metadata
from pathlib import Path

from orchestrator.core.errors import EngineError
from orchestrator.engines.process import EngineProcess, mpiexec_path, slurm_launcher, srun_prefix


class LammpsModule(EngineProcess):
    """LAMMPS through its Python module (the PyPI wheel), in a child process."""

    backend = "lammps"
    log_banner = "LAMMPS"

    def command(self, deck, log, np, threads):
        worker = [
            sys.executable,
            "-m",
            "orchestrator.engines.lammps.worker",
            deck,
            log,
            str(threads),
        ]
        srun = slurm_launcher()
        if srun:
            return srun_prefix(srun, np, threads, self.step_name) + worker
        if np == 1:
            return worker
        mpiexec = mpiexec_path()
        if mpiexec is None:
            raise EngineError(
                "np > 1 needs mpiexec from the `mpich` wheel (pip install 'lammps[mpi]')"
            )
        return [mpiexec, "-n", str(np)] + worker

    @staticmethod
    def version() -> str:
        try:
            return f"LAMMPS python module {metadata.version('lammps')}"
        except metadata.PackageNotFoundError as exc:
            raise EngineError(
                "the LAMMPS Python module is not installed: pip install "
                "'lammps[mpi]==2025.7.22.4.0'"
            ) from exc


class LammpsBinary(EngineProcess):
    """The wheel's `lmp` executable (the same build), for bare-engine comparisons."""

    backend = "lammps"
    log_banner = "LAMMPS"

    def command(self, deck, log, np, threads):
        lmp = shutil.which("lmp") or str(Path(sys.executable).parent / "lmp")
        base = [lmp, "-in", deck, "-log", log, "-screen", "none"]
        srun = slurm_launcher()
        if srun:
            return srun_prefix(srun, np, threads, self.step_name) + base
        if np == 1:
            return base
        return [mpiexec_path() or "mpiexec", "-n", str(np)] + base
