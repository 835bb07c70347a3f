"""Parsl executor for clusters: each run is a Parsl python app on a HighThroughputExecutor.

Default configuration: a LocalProvider on loopback (what the tests use). A campaign may name
its own configuration file in ``[parsl] config = "cluster.py"``: a Python file defining
``make_config(run_dir: str, jobs: int[, np: int]) -> parsl.config.Config`` (examples/slurm.py,
shown and explained in docs/cluster.md, is the tested Slurm one). Beds are packed first, in
parallel apps, then the runs. Every run is marked queued (runs/<id>.queued) when it is submitted;
inside a Slurm allocation its engines are job steps (engines.py). An app that dies with its worker
(a node lost, a block cancelled) leaves a failed result.json with Parsl's message.
"""

from __future__ import annotations

import importlib.util
import inspect
import os
import sys
from pathlib import Path

from orchestrator.campaign.claim import beds_needed, counts_as_done, ran_to_the_end
from orchestrator.campaign.folder import bed_cache_dir, mark_queued, run_dir, unmark_queued
from orchestrator.campaign.model import Campaign, RunEntry
from orchestrator.engines.process import STOP
from orchestrator.core.errors import SpecError


def default_config(run_dir: str, jobs: int):
    from parsl.config import Config
    from parsl.executors import HighThroughputExecutor
    from parsl.providers import LocalProvider

    return Config(
        executors=[
            HighThroughputExecutor(
                label="sinkdem_local",
                address="127.0.0.1",
                loopback_address="127.0.0.1",
                max_workers_per_node=jobs,
                cores_per_worker=1,
                provider=LocalProvider(init_blocks=1, min_blocks=1, max_blocks=1),
            )
        ],
        run_dir=run_dir,
        strategy="none",
        initialize_logging=False,
    )


def load_config(c: Campaign, run_dir: str, jobs: int):
    path = c.parsl.get("config")
    if not path:
        return default_config(run_dir, jobs)
    p = Path(path)
    if not p.is_absolute() and c.source is not None:
        p = c.source.parent / p
    if not p.is_file():
        raise SpecError(
            f"parsl.config = {str(path)!r}: no such file; valid: a Python file defining "
            "make_config(run_dir, jobs)",
            path="parsl.config",
            value=str(path),
            valid="file",
        )
    spec = importlib.util.spec_from_file_location("sinkdem_parsl_config", p)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    if not hasattr(mod, "make_config"):
        raise SpecError(
            f"{p}: defines no make_config(run_dir, jobs)",
            path="parsl.config",
            value=str(p),
            valid="make_config(run_dir, jobs)",
        )
    params = inspect.signature(mod.make_config).parameters
    if (
        "np" in params
    ):  # MPI ranks per run: the configuration sizes its workers and its Slurm request
        return mod.make_config(run_dir, jobs, np=c.np_ranks)
    return mod.make_config(run_dir, jobs)


def _bed_app_body(target_json: str, cache: str, np_ranks: int):
    from pathlib import Path as _P

    from orchestrator import scene as _S
    from orchestrator.run.beds import ensure_bed
    from orchestrator.engines.process import install_stop_handlers
    from orchestrator.core.errors import SinkdemError

    # SIGTERM to the worker (walltime): the bed's engine stops, its scratch goes
    install_stop_handlers()
    try:
        ensure_bed(_S.Target.from_json(target_json), cache_dir=_P(cache), np_ranks=np_ranks)
        return None
    except SinkdemError as exc:
        return str(exc)


def _run_app_body(target_json: str, cdir: str, run_id: str, np_ranks: int, label: str):
    from orchestrator.engines.process import install_stop_handlers
    from orchestrator.campaign.claim import execute_run

    install_stop_handlers()  # SIGTERM to the worker (walltime, scancel of the block): "interrupted"
    return execute_run(target_json, cdir, run_id, np_ranks, label, None)


def _put_bin_on_path() -> None:
    """Parsl starts its interchange and worker pool as scripts from the environment's bin folder:
    put that folder on PATH."""
    bindir = str(Path(sys.executable).parent)
    if bindir not in os.environ.get("PATH", "").split(os.pathsep):
        os.environ["PATH"] = bindir + os.pathsep + os.environ.get("PATH", "")


def _pack_beds(bed_app, c: Campaign, cdir: Path, todo: list[RunEntry]) -> None:
    """Pack the beds the runs need, one app each, before any run is submitted."""
    beds = beds_needed(c, todo)
    cache = str(bed_cache_dir(Path(cdir).resolve()))
    for fut in [bed_app(t.to_json(), cache, c.np_ranks) for t in beds.values()]:
        try:
            _result_unless_stopped(fut)
        except _Stopped:
            break
        except Exception:  # a bed app lost with its worker: each run packs (or waits for) its bed
            pass


def _submit_runs(run_app, c: Campaign, cdir: Path, todo: list[RunEntry]) -> list[tuple]:
    """(run, future) of each run submitted, each marked queued; none if stopped meanwhile."""
    futs = []
    # stopped while the beds were packed: submit nothing
    for r in [] if STOP.is_set() else todo:
        mark_queued(cdir, r.run_id, "parsl")
        futs.append(
            (
                r,
                run_app(
                    r.target.to_json(),
                    str(Path(cdir).resolve()),
                    r.run_id,
                    c.np_ranks,
                    r.run_id[:8],
                ),
            )
        )
    return futs


def _collect_runs(futs: list[tuple], c: Campaign, cdir: Path, board) -> list[dict]:
    """Each submitted run's outcome, in order, reported to the progress board as it ends."""
    outs = []
    for r, fut in futs:
        try:
            out = _result_unless_stopped(fut)
        except _Stopped:
            # SIGTERM/SIGINT to the campaign: stop waiting; cleanup() cancels the blocks (Slurm
            # then sends SIGTERM to the workers: runs in flight record "interrupted")
            outs.append({"run_id": r.run_id, "skipped": "campaign interrupted"})
            continue
        except Exception as exc:  # a worker lost or an app error: recorded, the others go on
            out = {
                "run_id": r.run_id,
                "status": "failed",
                "error": f"{type(exc).__name__}: {exc}",
            }
            _record_lost(cdir, r, c, out["error"])
        unmark_queued(cdir, r.run_id)
        outs.append(out)
        board.finished(
            r.run_id[:8], counts_as_done(out), r.estimate.sink_wall_s, ran=ran_to_the_end(out)
        )
    return outs


def run_parsl(c: Campaign, cdir: Path, todo: list[RunEntry], jobs: int, board) -> list[dict]:
    """Run the campaign's beds, then its runs, as Parsl apps; the outcome of each run."""
    import parsl
    from parsl import python_app

    _put_bin_on_path()
    cfg = load_config(c, str(Path(cdir).resolve() / "parsl"), jobs)
    dfk = parsl.load(cfg)
    try:
        _pack_beds(python_app(_bed_app_body, data_flow_kernel=dfk), c, cdir, todo)
        board.runs_start()
        futs = _submit_runs(python_app(_run_app_body, data_flow_kernel=dfk), c, cdir, todo)
        return _collect_runs(futs, c, cdir, board)
    finally:
        for r in todo:
            unmark_queued(cdir, r.run_id)
        dfk.cleanup()
        parsl.clear()


class _Stopped(Exception):
    pass


def _result_unless_stopped(fut, poll_s: float = 1.0):
    from concurrent.futures import TimeoutError as _Timeout

    while True:
        if STOP.is_set() and not fut.done():
            raise _Stopped
        try:
            return fut.result(timeout=poll_s)
        except _Timeout:
            continue


def _record_lost(cdir: Path, r: RunEntry, c: Campaign, error: str) -> None:
    """A run whose app died without writing its result (its worker or node lost): a failed result
    with Parsl's message, so `sinkdem status` shows it and the campaign started again retries it."""
    from orchestrator.run.result import write_result as _finish

    rdir = run_dir(cdir, r.run_id)
    if (rdir / "result.json").exists():
        return
    rdir.mkdir(parents=True, exist_ok=True)
    _finish(
        rdir,
        {
            "spec_hash": r.run_id,
            "backend": c.backend,
            "status": "failed",
            "stage": "worker",
            "error": f"the run's Parsl worker was lost: {error}",
        },
    )
