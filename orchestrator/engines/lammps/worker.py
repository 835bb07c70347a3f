"""Child process that runs one deck on the LAMMPS Python module.

Usage: python -m orchestrator.engines.lammps.worker DECK LOG [THREADS]

Preloads the mpich wheel's libmpi.so.12 (RTLD_GLOBAL) so the wheel's
liblammps.so resolves it without LD_LIBRARY_PATH, runs the deck with
``lammps.file``, and exits 0 on success or 1 with the engine's ERROR line on
stderr. Under mpiexec every rank runs this same script (MPI_COMM_WORLD).
"""

from __future__ import annotations

import ctypes
import sys


def preload_mpi() -> None:
    from orchestrator.engines.process import mpich_lib_dir

    lib = mpich_lib_dir()
    if lib is not None:
        ctypes.CDLL(str(lib / "libmpi.so.12"), mode=ctypes.RTLD_GLOBAL)


def die_with_parent() -> None:
    """PR_SET_PDEATHSIG: a rank dies when its parent (sinkdem or the MPI proxy) dies."""
    import signal

    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, int(signal.SIGKILL), 0, 0, 0)
    except (OSError, AttributeError):
        pass


def main(argv: list[str]) -> int:
    die_with_parent()
    deck, log = argv[0], argv[1]
    threads = int(argv[2]) if len(argv) > 2 else 1
    preload_mpi()
    import lammps

    args = ["-log", log, "-screen", "none", "-nocite"]
    if threads > 1:
        args += ["-sf", "omp", "-pk", "omp", str(threads)]
    lmp = lammps.lammps(cmdargs=args)
    try:
        lmp.file(deck)
    except Exception as exc:  # the engine's ERROR, raised as a Python exception
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        if not msg.startswith("ERROR"):
            msg = f"ERROR: {msg}"
        print(msg, file=sys.stderr, flush=True)
        try:
            lmp.close()
        finally:
            return 1
    lmp.close()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
