"""`sinkdem bench`: the fidelity ladder, speed against error of every setting that costs time.

A ladder is a reference setting and a list of rungs; each rung changes one knob (timestep as a
fraction of the Rayleigh time, Young's modulus, bead size, container, neighbour lists, outputs,
stop rule, pair style, ranks/threads/concurrent runs, stiffness policy at low g) and runs a few
seeds. For each rung it reports the cost (engine loop time of the sink and of packing the bed,
particle-steps, particle-steps/s) and the error of the seed means of z_sink, t_sink and kappa
against its reference rung, with standard errors from the seeds:

    paired rungs (bed = another rung): seed k sinks on the very bed that rung's seed k sank on
        (the bed cache entry is aliased), so the bed, the dominant noise, cancels; the error is
        mean(x_k - r_k) +- sd(x_k - r_k)/sqrt(n); the rung's own bed is still packed once
        (seed 1) to measure what packing it at this setting costs.
    own-bed rungs: every seed packs its own bed at the rung's setting (the full pipeline); the
        error is mean(x) - mean(r) +- sqrt(se_x^2 + se_r^2) (unpaired).

An error is marked significant when it exceeds two of its standard errors. Costs of two rungs
are compared as ratios of runs made in the same benchmark, one engine process at a time (jobs=1)
except where concurrency is what is measured. Outputs (OUT = -o): runs/<rung>/s<seed>/ (the
runner's run folders), beds/ and beds-paired/ (bed caches), records.csv (one row per run),
beds.csv, ladder.csv (one row per rung), ladder.md and pareto.png. Re-running skips finished runs.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Optional

from orchestrator import scene as S
from orchestrator.ladder.definition import Ladder, full_ladder, quick_ladder
from orchestrator.ladder.execution import BenchConfig, _done, _log, run_ladder, snapshot_templates
from orchestrator.ladder.records import _bed_cost_record, record_of, run_dir_of
from orchestrator.ladder.report import ladder_table, write_outputs


def main(argv: list[str] | None = None) -> int:
    import argparse

    p = argparse.ArgumentParser(prog="sinkdem bench", description=__doc__.split("\n")[0])
    p.add_argument("--quick", action="store_true", help="reduced ladder on the ci scene (< 20 min)")
    p.add_argument("-o", "--output", default="runs/bench", metavar="DIR")
    p.add_argument("--jobs", type=int, default=1, help="concurrent runs (timings need 1)")
    p.add_argument(
        "--only", nargs="*", metavar="RUNG", help="run only these rungs (and what they need)"
    )
    p.add_argument("--dry-run", action="store_true", help="list the plan, run nothing")
    p.add_argument(
        "--report-only", action="store_true", help="tables and plot from finished runs only"
    )
    p.add_argument(
        "--doc", metavar="FILE", help="also write the ladder section into this markdown file"
    )
    p.add_argument(
        "--figure", metavar="PNG", help="where the Pareto plot goes (default OUT/pareto.png)"
    )
    a = p.parse_args(argv)
    return bench(
        a.quick,
        Path(a.output),
        a.jobs,
        only=tuple(a.only) if a.only else None,
        dry_run=a.dry_run,
        report_only=a.report_only,
        doc=Path(a.doc) if a.doc else None,
        figure=Path(a.figure) if a.figure else None,
        command="python bench/ladder.py " + " ".join(argv if argv is not None else sys.argv[1:]),
    )


def collect(ladder: Ladder, out: Path, tdir: Optional[Path]) -> tuple[list[dict], list[dict]]:
    """Records of the finished runs on disk (no engine runs)."""
    records, beds = [], []
    for rung in ladder.rungs:
        for seed in rung.seeds:
            rdir = run_dir_of(out, rung, seed)
            res = _done(rdir, rung.scene(ladder.source, seed), tdir)
            if res is not None:
                records.append(record_of(ladder, rung, seed, out, res))
        if rung.bed != "own" and rung.np == 1 and rung.threads == 1 and rung.concurrent == 1:
            scene = rung.scene(ladder.source, rung.seeds[0])
            bdir = Path(out) / "beds" / S.Target.of(scene, "lammps", tdir).bed_key
            if (bdir / "bed.json").exists():
                beds.append(_bed_cost_record(rung, rung.seeds[0], bdir))
    return records, beds


def bench(
    quick: bool,
    out: Path,
    jobs: int = 1,
    *,
    only=None,
    dry_run=False,
    report_only=False,
    doc: Optional[Path] = None,
    figure: Optional[Path] = None,
    command: str = "",
) -> int:
    """Run the ladder (finished runs skipped), then write its tables and plot; 1 if none ran."""
    ladder = quick_ladder() if quick else full_ladder()
    out = Path(out) / ladder.name
    out.mkdir(parents=True, exist_ok=True)
    cfg = BenchConfig(
        out=out, templates=snapshot_templates(out), jobs=max(1, jobs), only=only, dry_run=dry_run
    )
    if jobs > 1:
        _log(
            cfg,
            f"jobs = {jobs}: runs share the cores, so the costs of this ladder are not one-core "
            f"costs",
        )
    t0 = time.time()
    if not report_only:
        run_ladder(ladder, cfg)
        if dry_run:
            return 0
    records, beds = collect(ladder, out, cfg.templates)
    if not records:
        print("sinkdem bench: no finished runs", file=sys.stderr)
        return 1
    rows = write_outputs(
        ladder,
        records,
        beds,
        out,
        command or f"sinkdem bench {'--quick ' if quick else ''}-o {out.parent} --jobs {jobs}",
        doc=doc,
        figure=figure,
        tdir=cfg.templates,
    )
    _print_summary(rows, records, out, figure, time.time() - t0)
    return 0


def _print_summary(rows: list, records: list, out: Path, figure: Optional[Path], wall_s: float):
    """The ladder table, where the tables and the plot went, and each run that did not finish."""
    print(ladder_table(rows))
    print(
        f"bench: {len(records)} runs, {wall_s:.0f} s; tables in {out / 'ladder.md'}, "
        f"plot in {figure or out / 'pareto.png'}"
    )
    failed = [r for r in records if r.get("status") != "ok"]
    for r in failed:
        print(
            f"bench: {r['rung']} seed {r['seed']}: {r['status']}: {r.get('error')}", file=sys.stderr
        )


if __name__ == "__main__":
    sys.exit(main())
