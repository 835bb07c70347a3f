"""The local executor: the beds packed first (once each), then the runs on a thread pool."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor, as_completed
from pathlib import Path

from orchestrator.campaign.claim import beds_needed, counts_as_done, execute_run, ran_to_the_end
from orchestrator.campaign.folder import bed_cache_dir
from orchestrator.campaign.model import Campaign, RunEntry
from orchestrator.core.errors import Interrupted, SinkdemError
from orchestrator.run.beds import ensure_bed
from orchestrator.run.progress import Board, Progress, ThermoWatcher
from orchestrator.run.runner import expected_bed_steps


def pack_beds(c: Campaign, cdir: Path, todo: list[RunEntry], jobs: int, board: Board) -> dict:
    """Pack every bed the runs `todo` need, once each, `jobs` at a time; returns bed key -> its
    BedInfo, or the error message of a bed that failed or was interrupted (`sinkdem campaign
    --beds-only` prints them; run_local lets each run record its bed's failure)."""
    beds = beds_needed(c, todo)
    out: dict = {}

    def pack(key, target):
        label = f"bed {key[:8]}"
        bar = Progress(enabled=board.enabled, label=label, sink=board.run_update)
        watch = ThermoWatcher(bar, phase="bed", x_column="Step", x_total=expected_bed_steps(target))
        try:
            out[key] = ensure_bed(
                target,
                cache_dir=bed_cache_dir(cdir),
                np_ranks=c.np_ranks,
                on_log=watch.feed,
                on_attempt=lambda n, mu: watch.restart(f"bed#{n}" if n > 1 else "bed"),
            )
        except (
            Interrupted
        ) as exc:  # each of its runs records "interrupted" (its bed stage stops at once)
            out[key] = str(exc)
        except SinkdemError as exc:
            out[key] = str(exc)
        finally:
            bar.close()

    with ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        list(pool.map(lambda kv: pack(*kv), beds.items()))
    return {k: out[k] for k in beds}


def run_local(c: Campaign, cdir: Path, todo: list[RunEntry], jobs: int, board: Board) -> list[dict]:
    pack_beds(c, cdir, todo, jobs, board)  # a bed failure is recorded by each of its runs
    board.runs_start()
    outs = []
    with ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        futs = {}
        for r in todo:
            label = _label(r)
            fut = pool.submit(
                execute_run,
                r.target.to_json(),
                str(cdir),
                r.run_id,
                c.np_ranks,
                label,
                board.run_update,
            )
            futs[fut] = (r, label)
        for fut in as_completed(futs):
            r, label = futs[fut]
            try:
                out = fut.result()
            except Exception as exc:  # a bug or a disk error in one run must not stop the others
                out = {
                    "run_id": r.run_id,
                    "status": "failed",
                    "error": f"{type(exc).__name__}: {exc}",
                }
            outs.append(out)
            board.finished(
                label, counts_as_done(out), r.estimate.sink_wall_s, ran=ran_to_the_end(out)
            )
    return outs


def _label(r: RunEntry) -> str:
    return r.run_id[:8] + " " + " ".join(f"{k.split('.')[-1]}={v}" for k, v in r.sweep.items())
