"""How a deck runs: the child process every engine shares (`EngineProcess`), its launchers
(mpiexec, Slurm's srun), stop signals; each engine's command line is in its folder
(engines/lammps/process.py: the LAMMPS Python module, the wheel's `lmp`;
engines/liggghts/process.py).

Every run happens in a child process (``python -m orchestrator.engines.lammps.worker``
or the engine binary), so an engine crash or ``ERROR:`` can never take the
orchestrator down; ``np > 1`` runs the child under ``mpiexec``. The LAMMPS
wheel links ``libmpi.so.12`` from the ``mpich`` wheel: this module finds it
and makes it loadable (preload in the worker, LD_LIBRARY_PATH for children),
so no user ever sets LD_LIBRARY_PATH.

Inside a Slurm allocation (a batch script or an salloc shell: ``SLURM_JOB_ID`` set, no
``SLURM_STEP_ID``) every engine run is a Slurm job step: ``srun -n NP --mpi=pmi2`` instead of
``mpiexec`` (``SINKDEM_LAUNCHER=mpiexec`` turns this off, ``=srun`` forces it; extra srun options
in ``SINKDEM_SRUN_ARGS``). The step is named ``sinkdem-<folder>-<log>``, so ``squeue -s`` shows
which run it is.

Signals: ``install_stop_handlers()`` makes SIGTERM (what Slurm sends at walltime and on
``scancel``) and SIGINT set ``STOP``; every engine of the process is then stopped (SIGTERM to its
process group, SIGKILL after ``STOP_GRACE_S``) and ``run`` raises ``Interrupted``, which the
runner records as status "interrupted". An engine whose Slurm step was cancelled, or that was
itself sent SIGTERM, is ``Interrupted`` too; one killed otherwise is a failed run.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from functools import lru_cache
from importlib import metadata
from pathlib import Path
from typing import Callable, Optional

from orchestrator.core.errors import EngineError, Interrupted
from orchestrator.core.io import naming

# noqa: F401 (re-exported)
from orchestrator.readers.markers import cancelled_line, first_error_line

STOP = threading.Event()
"""Set by SIGTERM/SIGINT (``install_stop_handlers``): every engine of this process stops."""
STOP_GRACE_S = 5.0  # within Slurm's KillWait (30 s by default) between SIGTERM and SIGKILL
_STOP_SIGNAL = ["SIGTERM"]


def request_stop(signum: int = signal.SIGTERM, frame=None) -> None:
    """Signal handler: stop every engine of this process (a second SIGINT interrupts at once)."""
    name = signal.Signals(signum).name
    if STOP.is_set() and signum == signal.SIGINT:
        raise KeyboardInterrupt
    _STOP_SIGNAL[0] = name
    STOP.set()


def stop_signal() -> Optional[str]:
    """The signal that asked this process to stop, or None."""
    return _STOP_SIGNAL[0] if STOP.is_set() else None


def install_stop_handlers() -> bool:
    """SIGTERM and SIGINT -> ``request_stop`` (only possible in the main thread; False
    otherwise)."""
    if threading.current_thread() is not threading.main_thread():
        return False
    for s in (signal.SIGTERM, signal.SIGINT):
        signal.signal(s, request_stop)
    return True


@contextlib.contextmanager
def stop_handlers():
    """``install_stop_handlers`` for the duration of a command, the process's own handlers back
    after it (a command called in-process, as tests and notebooks do, leaves no trace)."""
    before = {s: signal.getsignal(s) for s in (signal.SIGTERM, signal.SIGINT)}
    installed = install_stop_handlers()
    try:
        yield installed
    finally:
        if installed:
            for s, handler in before.items():
                signal.signal(s, handler)


def slurm_launcher() -> Optional[str]:
    """srun, when engines are to run as Slurm job steps (see the module docstring), else None."""
    mode = os.environ.get("SINKDEM_LAUNCHER", "auto")
    if mode not in ("auto", "srun", "mpiexec"):
        raise EngineError(f"SINKDEM_LAUNCHER = {mode!r}: valid: auto, srun, mpiexec")
    if mode == "mpiexec":
        return None
    srun = shutil.which("srun")
    if mode == "srun":
        if srun is None:
            raise EngineError("SINKDEM_LAUNCHER = srun but there is no srun on PATH")
        return srun
    in_allocation = bool(os.environ.get("SLURM_JOB_ID")) and not os.environ.get("SLURM_STEP_ID")
    return srun if srun and in_allocation else None


def srun_prefix(srun: str, np: int, threads: int, name: str) -> list[str]:
    """A job step of NP tasks (MPI ranks through Slurm's PMI-2: the mpich wheel speaks it)."""
    extra = os.environ.get("SINKDEM_SRUN_ARGS", "").split()
    return [
        srun,
        f"--ntasks={np}",
        f"--cpus-per-task={threads}",
        "--mpi=pmi2",
        "--kill-on-bad-exit=1",
        f"--job-name={name}",
        *extra,
    ]


@lru_cache(maxsize=1)
def mpich_lib_dir() -> Optional[Path]:
    """Folder holding libmpi.so.12 of the `mpich` wheel (None when the wheel is absent)."""
    try:
        files = metadata.files("mpich") or []
    except metadata.PackageNotFoundError:
        return None
    for f in files:
        if f.name == "libmpi.so.12":
            return Path(str(f.locate())).resolve().parent
    return None


@lru_cache(maxsize=1)
def mpiexec_path() -> Optional[str]:
    """The mpich wheel's mpiexec (same MPI as the LAMMPS wheel)."""
    try:
        for f in metadata.files("mpich") or []:
            if f.name == "mpiexec" and "bin" in f.parts:
                return str(Path(str(f.locate())).resolve())
    except metadata.PackageNotFoundError:
        pass
    cand = Path(sys.executable).parent / "mpiexec"
    return str(cand) if cand.exists() else None


def child_env(threads: int = 1) -> dict:
    env = dict(os.environ)
    lib = mpich_lib_dir()
    if lib is not None:
        env["LD_LIBRARY_PATH"] = (
            f"{lib}:{env['LD_LIBRARY_PATH']}" if env.get("LD_LIBRARY_PATH") else str(lib)
        )
    env["OMP_NUM_THREADS"] = str(threads)
    env.setdefault("PYTHONUNBUFFERED", "1")
    return env


@dataclass
class EngineResult:
    ok: bool
    returncode: int
    wall_s: float
    log_path: Path
    error_line: Optional[str] = None
    version: str = ""
    stderr_tail: str = ""
    command: list[str] = field(default_factory=list)


def _version_from_log(log: Path, banner: str) -> str:
    """The log's first line when it is the engine's banner (`<banner> (<version>)`), else ""."""
    try:
        with open(log, errors="replace") as fh:
            first = fh.readline().strip()
    except OSError:
        return ""
    return first if banner and first.startswith(banner) else ""


class EngineProcess:
    """How one engine runs a deck: its command line (`command`, each engine's own) and the
    supervision every engine shares (`run`: the child process, its log, stop and timeout)."""

    backend = ""
    log_banner = ""

    step_name = "sinkdem"

    def command(self, deck: str, log: str, np: int, threads: int) -> list[str]:
        raise NotImplementedError

    def run(
        self,
        deck: Path | str,
        cwd: Path | str,
        log_name: str,
        *,
        np: int = 1,
        threads: int = 1,
        on_log: Callable[[str], None] | None = None,
        timeout_s: float | None = None,
        poll_s: float = 0.5,
    ) -> EngineResult:
        """Run a deck in `cwd`; stream the log text to `on_log`; never raises on engine failure,
        raises `Interrupted` when STOP is set (the engine stopped first) or its Slurm step was
        cancelled."""
        if np < 1 or threads < 1:
            raise EngineError(f"np = {np}, threads = {threads}: valid: integers >= 1")
        cwd = Path(cwd)
        if STOP.is_set():
            raise Interrupted(
                f"stopped by {stop_signal()} before {log_name} started", signal_name=stop_signal()
            )
        log = cwd / log_name
        if log.exists():
            log.unlink()
        self.step_name = f"sinkdem-{cwd.name.lstrip('.')[:24]}-{log_name}"
        cmd = with_parent_death_signal(self.command(Path(deck).name, log_name, np, threads))
        t0 = time.perf_counter()
        with naming(cwd / f"{log_name}.stderr"):
            err = open(cwd / f"{log_name}.stderr", "w")
        with err:
            proc = subprocess.Popen(
                cmd,
                cwd=cwd,
                env=child_env(threads),
                stdout=subprocess.DEVNULL,
                stderr=err,
                start_new_session=True,
            )
            try:
                self._supervise(proc, log, log_name, on_log, timeout_s, poll_s, t0)
            except BaseException:
                _kill(proc)
                raise
        return self._result(proc, cmd, cwd, log, log_name, timeout_s, time.perf_counter() - t0)

    @staticmethod
    def _supervise(
        proc, log: Path, log_name: str, on_log, timeout_s, poll_s: float, t0: float
    ) -> None:
        """Wait for the engine, streaming its log; stop it on STOP (raising Interrupted) or on
        timeout."""
        pos = 0
        while True:
            try:
                proc.wait(timeout=poll_s)
                done = True
            except subprocess.TimeoutExpired:
                done = False
            if on_log is not None and log.exists():
                with open(log, errors="replace") as fh:
                    fh.seek(pos)
                    chunk = fh.read()
                    pos = fh.tell()
                if chunk:
                    on_log(chunk)
            if done:
                return
            if STOP.is_set():
                _stop(proc)
                raise Interrupted(
                    f"stopped by {stop_signal()} during {log_name} "
                    f"({time.perf_counter() - t0:.0f} s into it)",
                    signal_name=stop_signal(),
                )
            if timeout_s is not None and time.perf_counter() - t0 > timeout_s:
                _kill(proc)
                return

    def _result(
        self, proc, cmd: list, cwd: Path, log: Path, log_name: str, timeout_s, wall: float
    ) -> EngineResult:
        """The engine's result from its exit code, log and stderr; Interrupted when it was
        stopped."""
        stderr_text = (cwd / f"{log_name}.stderr").read_text(errors="replace")
        log_text = log.read_text(errors="replace") if log.exists() else ""
        err_line = first_error_line(log_text) or first_error_line(stderr_text)
        rc = proc.returncode if proc.returncode is not None else -9
        cancelled = cancelled_line(stderr_text)
        # stopped, not failed: its Slurm step cancelled, SIGTERM to the engine (srun reports a task
        # "Terminated" with 143), or the engine ended while this process was being stopped (a job
        # cancelled at walltime signals sinkdem and its engine step at once)
        if rc != 0 and (
            cancelled or rc in (-signal.SIGTERM, 128 + signal.SIGTERM) or STOP.is_set()
        ):
            why = (
                cancelled
                if cancelled
                else f"stopped by {stop_signal()}"
                if STOP.is_set()
                else "the engine was sent SIGTERM"
            )
            raise Interrupted(
                f"{log_name} stopped: {why}", signal_name=stop_signal() or "SIGTERM", detail=why
            )
        if timeout_s is not None and wall > timeout_s and rc != 0 and not err_line:
            err_line = f"timeout: killed after {timeout_s:g} s wall time"
        ok = rc == 0 and err_line is None
        if not ok and err_line is None:
            tail = stderr_text.strip().splitlines()[-3:]
            err_line = f"engine exited with code {rc}" + (f": {' | '.join(tail)}" if tail else "")
        return EngineResult(
            ok,
            rc,
            wall,
            log,
            err_line,
            _version_from_log(log, self.log_banner),
            stderr_text[-2000:],
            cmd,
        )


@lru_cache(maxsize=1)
def _setpriv() -> Optional[str]:
    return shutil.which("setpriv")


def with_parent_death_signal(cmd: list[str]) -> list[str]:
    """Make the engine die with the orchestrator, even on SIGKILL (Linux PR_SET_PDEATHSIG via
    util-linux setpriv), so a killed run never leaves an engine writing into its folder."""
    sp = _setpriv()
    return [sp, "--pdeathsig", "KILL", "--"] + cmd if sp else cmd


def _stop(proc: subprocess.Popen, grace_s: float | None = None) -> None:
    """SIGTERM to the engine's process group (srun forwards it to its step, mpiexec to its ranks),
    SIGKILL after the grace period."""
    try:
        os.killpg(proc.pid, signal.SIGTERM)
    except (ProcessLookupError, PermissionError):
        pass
    try:
        proc.wait(timeout=STOP_GRACE_S if grace_s is None else grace_s)
    except subprocess.TimeoutExpired:
        pass
    _kill(proc)


def _kill(proc: subprocess.Popen) -> None:
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass
    proc.wait()
