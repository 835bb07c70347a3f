"""`sinkdem campaign`, `sinkdem status` and `sinkdem report`."""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from orchestrator.campaign.model import (
    campaign_status,
    load_campaign,
    moved_bed_cache,
    write_campaign_json,
)
from orchestrator.cli.output import _at_least_one, _campaign_warnings
from orchestrator.core.errors import EXIT_HELD_ELSEWHERE, EXIT_INTERRUPTED, SpecError


def cmd_campaign(args) -> int:
    """Every check first (the campaign file, --np, --jobs, every run's decks), then the folder."""
    c = load_campaign(
        args.campaign, backend=args.backend, templates=args.templates
    )  # validate first
    _campaign_warnings(c)
    from orchestrator.campaign.claim import check_runs
    from orchestrator.campaign.executors import run_campaign_runs
    from orchestrator.campaign.report import write_report
    from orchestrator.campaign.results import write_results

    if _at_least_one("--np", args.np) is not None:
        c.np_ranks = args.np
    jobs = _at_least_one("--jobs", args.jobs if args.jobs is not None else c.jobs)
    executor = args.executor if args.executor != "local" or c.executor == "local" else c.executor
    check_runs(c)
    cdir = Path(args.output) if args.output else Path("runs") / c.name
    moved = moved_bed_cache(cdir)
    if moved is not None:
        print(f"warning: {moved}", file=sys.stderr)
    write_campaign_json(c, cdir)
    if args.beds_only:
        return _beds_only(c, cdir, jobs, args)
    t0 = time.perf_counter()
    before = campaign_status(cdir)
    print(
        f"campaign {c.name}: {before['total']} runs, {before['done']} done, "
        f"{before['pending'] + before['failed']} to run, {before['running']} running elsewhere "
        f"({executor}, {jobs} job(s) x {c.np_ranks} rank(s)) -> {cdir}{_earlier(before)}",
        file=sys.stderr,
    )
    _announce_todo(c, cdir, before, executor, jobs, args.retry_failed)
    outs = run_campaign_runs(
        c,
        cdir,
        jobs=jobs,
        executor=executor,
        progress=not args.no_progress,
        retry_failed=args.retry_failed,
    )
    df, summary = write_results(cdir)
    report = None if args.no_report else write_report(cdir, df, summary)
    after = campaign_status(cdir)
    wall = time.perf_counter() - t0
    if args.json:
        _print_campaign_json(cdir, after, wall, summary, report)
    else:
        _print_campaign_text(after, wall, outs, summary, report)
    return _exit_code(cdir, after)


def _print_campaign_json(cdir: Path, after: dict, wall: float, summary: dict, report) -> None:
    """The JSON line of a finished campaign: folder, run counts, wall time, summary, report."""
    print(
        json.dumps(
            {
                "campaign_dir": str(cdir),
                "status": {k: after[k] for k in ("total", "done", "failed", "running", "pending")},
                "wall_s": wall,
                "summary": summary,
                "report": str(report) if report else None,
            },
            indent=2,
        )
    )


def _print_campaign_text(after: dict, wall: float, outs: list, summary: dict, report) -> None:
    """The text summary of a finished campaign: counts, failed runs, the t_sink exponent."""
    print(
        f"{after['done']}/{after['total']} done, {after['failed']} failed, "
        f"{after['interrupted']} "
        f"interrupted, {after['pending'] + after['queued']} pending, {after['running']} "
        f"running elsewhere; "
        f"{wall:.0f} s"
    )
    for o in outs:
        if o.get("status") == "failed":
            print(f"  failed {o['run_id']}: {o.get('error')}")
        elif o.get("status") == "interrupted":
            print(f"  interrupted {o['run_id']}: {o.get('message')}")
    ts = (summary.get("fit") or {}).get("t_sink") or {}
    if ts:
        print(
            f"t_sink exponent {ts['exponent']:.3f} [{ts['exponent_ci95_low']:.3f}, "
            f"{ts['exponent_ci95_high']:.3f}]"
        )
    if report:
        print(f"report: {report}")


def _exit_code(cdir: Path, after: dict) -> int:
    """3 stopped by a signal, 1 runs not finished, 4 runs held by another process (named), else
    0."""
    held = _say_who_holds(cdir, after)
    from orchestrator.engines.process import stop_signal

    if stop_signal():
        print(
            f"sinkdem: campaign stopped by {stop_signal()}: run it again to continue",
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED
    unfinished = after["failed"] + after["interrupted"] + after["pending"] + after["queued"]
    return 1 if unfinished else EXIT_HELD_ELSEWHERE if held else 0


def _say_who_holds(cdir: Path, st: dict) -> int:
    """On stderr, each run another process holds (its lock) with that process's pid and host (its
    running.json); returns how many."""
    held = [r for r in st["runs"] if r["state"] == "running"]
    for r in held:
        who = (
            f"pid {r['pid']} on {r['host']}"
            if r.get("pid")
            else "a process that has not written its running.json yet"
        )
        slurm = f", slurm job {r['slurm_job_id']}" if r.get("slurm_job_id") else ""
        lock = cdir / "runs" / f"{r['run_id']}.lock"
        print(
            f"sinkdem: campaign folder {cdir} is in use: run {r['run_id']} is held by {who}"
            f"{slurm} (lock {lock}); left to it (`sinkdem status {cdir}` follows it; exit "
            f"{EXIT_HELD_ELSEWHERE})",
            file=sys.stderr,
        )
    return len(held)


def _beds_only(c, cdir: Path, jobs: int, args) -> int:
    """`--beds-only`: every bed of the campaign packed (or found in its bed cache), no sink run; one
    line per bed (key, packed or reused, packing by centres and by volume, steps, wall time), or
    the JSON list. Exit 1 when a bed failed, 3 when stopped by a signal."""
    from orchestrator.campaign.local import pack_beds
    from orchestrator.campaign.model import bed_cache_dir
    from orchestrator.cli.output import _print_json, bed_summary
    from orchestrator.engines.process import stop_signal
    from orchestrator.run.progress import Board

    print(
        f"campaign {c.name}: the beds of {len(c.runs)} runs, {jobs} at a time x {c.np_ranks} "
        f"rank(s) -> {bed_cache_dir(cdir)}",
        file=sys.stderr,
    )
    got = pack_beds(c, cdir, c.runs, jobs, Board(0, 1.0, jobs, enabled=not args.no_progress))
    docs = [
        bed_summary(v) if not isinstance(v, str) else {"key": k, "error": v} for k, v in got.items()
    ]
    if args.json:
        _print_json({"campaign_dir": str(cdir), "beds": docs})
    for d in docs if not args.json else []:
        if "error" in d:
            print(f"  {d['key']}  failed: {d['error']}")
            continue
        print(
            f"  {d['key']}  {'reused' if d['reused'] else 'packed':6s}  centres "
            f"{d['packing_fraction_centres']:.4f}  volume {d['packing_fraction_volume']:.4f}  "
            f"steps {d['settle_steps']}  wall {d['wall_s']:.1f} s"
        )
    failed = [d for d in docs if "error" in d]
    if stop_signal():
        print(
            f"sinkdem: campaign stopped by {stop_signal()}: run it again to continue",
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED
    if failed:
        print(f"sinkdem campaign: {len(failed)} of {len(docs)} bed(s) failed", file=sys.stderr)
    return 1 if failed else 0


def _announce_todo(
    c, cdir: Path, before: dict, executor: str, jobs: int, retry_failed: bool
) -> None:
    """On stderr: the failed runs left as they are (their failure repeats) and the predicted
    time."""
    from orchestrator.campaign.executors import runs_to_run
    from orchestrator.campaign.model import fails_again_if_rerun, run_state

    kept = [
        r.run_id
        for r in c.runs
        if not retry_failed
        and run_state(cdir, r.run_id) == "failed"
        and fails_again_if_rerun(cdir, r.run_id)
    ]
    if kept:
        print(
            f"not rerun: {len(kept)} failed run(s) whose failure the same inputs repeat "
            f"({', '.join(kept)}; "
            "a blow-up guard, the time limit, a contact at release or an unreachable packing; "
            "--retry-failed runs them again)",
            file=sys.stderr,
        )
    if executor == "local" and before["done"] < before["total"]:
        from orchestrator.campaign.estimate import estimate_campaign
        from orchestrator.run.progress import fmt_duration

        todo = runs_to_run(c, cdir, retry_failed)
        est = estimate_campaign(todo, jobs, np_ranks=c.np_ranks)
        print(
            f"predicted: {fmt_duration(est.predicted_wall_s)} for {est.runs} run(s) on up to "
            f"{est.beds} "
            f"bed(s) (sinkdem estimate; cached beds make it shorter)",
            file=sys.stderr,
        )


def _earlier(st: dict) -> str:
    """The finished runs of an earlier version of the campaign (other templates or sweep), kept."""
    n = len(st.get("earlier_done", []))
    return (
        (
            f"; {n} finished run(s) made by earlier templates or an earlier sweep kept in runs/ "
            "(campaign.json runs_not_in_this_version)"
        )
        if n
        else ""
    )


def cmd_status(args) -> int:
    from orchestrator.campaign.earlier import earlier_runs

    st = campaign_status(Path(args.campaign_dir))
    st["earlier"] = earlier_runs(
        Path(args.campaign_dir)
    )  # with what made each (templates or sweep)
    if args.json:
        print(json.dumps(st, indent=2))
    else:
        print(
            f"{st['campaign']}: {st['total']} runs: {st['done']} done, {st['running']} running, "
            f"{st['queued']} queued, {st['interrupted']} interrupted, {st['failed']} failed, "
            f"{st['pending']} pending{_earlier(st)}"
        )
        for r in st["runs"]:
            sweep = " ".join(
                f"{k.split('.')[-1]}={v}" for k, v in r.items() if k.startswith("sweep.")
            )
            where = ""
            if r["state"] == "running":
                where = f"  on {r.get('host')} pid {r.get('pid')}"
                if r.get("slurm_job_id"):
                    where += f", slurm job {r['slurm_job_id']}"
                    if r.get("slurm_step_id"):
                        where += f" step {r['slurm_step_id']}"
            elif r["state"] in ("failed", "interrupted"):
                stage = f"({r['stage']}): " if r.get("stage") else ""
                where = f"  {stage}{r.get('error')}"
            print(f"  {r['run_id'][:12]}  {r['state']:11s}  {sweep}{where}")
        for r in st["earlier"]:
            print(
                f"  {r['run_id'][:12]}  {'done':11s}  made by {r['made_by']} (not in this version)"
            )
    return 0


def cmd_engines(args) -> int:
    """The engines-and-laws table of the folders (report_engines.py), printed or put in --doc."""
    from orchestrator.campaign.report_engines import (
        engine_table_lines,
        read_summary,
        read_table,
    )
    from orchestrator.ladder.report import write_doc_block

    lines = engine_table_lines([read_table(d) for d in args.folders], read_summary(args.spread))
    if not lines:
        print("sinkdem engines: no finished runs in " + ", ".join(map(str, args.folders)))
        return 1
    sources = ", ".join(f"`{d}`" for d in [*args.folders, args.spread])
    body = "\n".join([f"Command: `sinkdem engines ... --spread ...` on {sources}.", "", *lines])
    if args.doc is None:
        print(body)
    else:
        write_doc_block(args.doc, "engines-table", body, "## Engines and contact laws on one bed")
        print(args.doc)
    return 0


def _report_table(args, cdir: Path) -> int:
    """`sinkdem report DATA --table [--paper OUT.md]`: summary.json (and OUT's comparison section)
    from a data folder's results.csv alone."""
    from orchestrator.campaign.results import add_campaign_rows, resummarize_table

    if getattr(args, "add_runs", None):
        add_campaign_rows(cdir, args.add_runs)
    summary = resummarize_table(cdir)
    if getattr(args, "paper", None):
        from orchestrator.campaign.paper_report import rewrite_comparison_section

        rewrite_comparison_section(
            args.paper, cdir, gaps=args.gaps, notes=args.notes, causes=args.causes
        )
    print(json.dumps({"summary": summary}, indent=2) if args.json else cdir / "summary.json")
    return 0


def cmd_report(args) -> int:
    from orchestrator.campaign.report import write_report
    from orchestrator.campaign.results import write_results

    cdir = Path(args.campaign_dir)
    if getattr(args, "table", False):
        return _report_table(args, cdir)
    if getattr(args, "add_runs", None):
        raise SpecError(
            "--add-runs adds runs to a data folder's table: it needs --table",
            path="add_runs",
            value=str(args.add_runs[0]),
            valid="with --table",
        )
    campaign_status(cdir)  # validates the folder
    df, summary = write_results(cdir)
    path = write_report(cdir, df, summary)
    paper = None
    if getattr(args, "paper", None):
        from orchestrator.campaign.paper_report import write_paper_report

        base = Path(args.paper).parent
        paper = write_paper_report(
            cdir,
            args.paper,
            args.data or base / "data" / cdir.name,
            args.figures or base / "figures" / cdir.name,
            gaps=args.gaps,
            liggghts=args.liggghts,
            notes=args.notes,
            causes=args.causes,
            results=(df, summary),
        )
    if args.json:
        print(
            json.dumps(
                {
                    "report": str(path),
                    "paper_report": str(paper) if paper else None,
                    "summary": summary,
                },
                indent=2,
            )
        )
    else:
        print(path)
        if paper:
            print(paper)
    return 0
