"""The estimator's bed price against the beds measured at full scale (committed data, nothing runs).

    .venv/bin/python bench/bench_bed_price.py [--doc docs/benchmarks.md]

Measured beds: the full-scale campaigns' results (docs/data/paper-full*/results.csv: bed key,
bed_wall_s, packing_attempts, settle_friction, np of the run that used the bed), the paper-fast bed
of docs/data/paper-fast-run/bed.json, the fast beds of docs/data/paper-full-fast/bed-*.json and the
LIGGGHTS bed of
docs/data/paper-full-liggghts/bed-b940f673-attempt-*.json (with their settling steps). Each bed's
scene is the campaign's run with that bed key (examples/*.toml). Estimate: `estimate(target)`
(orchestrator/campaign/estimate.py) on the bed's number of MPI ranks (mpi_speedup). The settling
steps the price is built from are compared where the measurement has them.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

from orchestrator import scene as S  # noqa: E402
from orchestrator.campaign.estimate import (  # noqa: E402
    bed_frictions,
    estimate,
    mpi_speedup,
)
from orchestrator.campaign.model import load_campaign  # noqa: E402
from orchestrator.scene.cost import expected_bed_steps  # noqa: E402
from orchestrator.ladder.report import write_doc_block  # noqa: E402

DATA = ROOT / "docs" / "data"
CAMPAIGNS = {
    "paper-full": "paper_full.toml",
    "paper-full-gaps": "paper_full_gaps.toml",
    "paper-full-liggghts": "paper_full_liggghts.toml",
    "paper-full-liggghts-nodamp": "paper_full_liggghts_nodamp.toml",
}
V1 = ROOT / "examples" / "scenes" / "paper-fast-v1.toml"
MEASURED_ELSEWHERE = {
    # docs/scenes.md ("The paper's scene"): the study's bed was packed on one rank (its runs went on
    # on two), two attempts of 12 714 and 11 410 steps (918 s and 1 175 s) at load 8-11
    "397837f7cb558264": {"np": 1, "steps": [12714, 11410]},
}
"""What the campaigns' results.csv does not hold of a bed, from the committed text that measured
it."""
NOTES = {
    "397837f7cb558264": "the study's bed (one rank, machine at load 8-11); issue 29's repeat of "
    "it on 2 ranks of an idle machine took 989 s: price {idle:.0f} s, ratio "
    "{idler:.2f}",
    "3574cc38eaeef7b8": "ranks as its runs' (the gaps campaign ran on one rank first); were it "
    "packed on 2, the price would be {np2:.0f} s (ratio {np2r:.2f})",
    "95f56bc103b16d07": "settle.ke_per_bead_threshold = 1e-3 (10x the others'): it settles "
    "sooner, which the price does not model",
    "b512a5ba1545b878": "in sample: its cost per particle-step is the table's full-scale bed cost",
    "b940f673927e6bb8": "in sample: the LIGGGHTS full-scale bed cost",
    "82e3b1511290abd4": "packed 2026-12-17 on a machine at 0.46 of the table's speed (its sink ran "
    "at 2.24e6 particle-steps/s on 2 ranks, issue 29's baseline sink at 4.85e6): its steps are "
    "priced within 0.4 %",
}


def campaign_beds() -> list[dict]:
    """One row per distinct bed of the full-scale campaigns: target, ranks, measured wall and
    attempts."""
    rows, seen = [], set()
    for name, toml in CAMPAIGNS.items():
        c = load_campaign(ROOT / "examples" / toml)
        targets = {c.target(r).bed_key: c.target(r) for r in c.runs}
        for r in csv.DictReader(open(DATA / name / "results.csv")):
            key = r["bed_key"]
            if not key or key in seen or key not in targets:
                continue
            seen.add(key)
            rows.append(
                {
                    "key": key,
                    "campaign": name,
                    "target": targets[key],
                    "np": int(float(r["np"])),
                    "measured_s": float(r["bed_wall_s"]),
                    "attempts": int(float(r["packing_attempts"])),
                    "friction": float(r["settle_friction"]),
                    "steps": None,
                    **MEASURED_ELSEWHERE.get(key, {}),
                }
            )
    return rows


def json_beds() -> list[dict]:
    """The two full-scale beds whose bed.json / attempt files are committed (with their settling
    steps)."""
    pf = json.loads((DATA / "paper-fast-run" / "bed.json").read_text())
    lg = [
        json.loads((DATA / "paper-full-liggghts" / f"bed-b940f673-attempt-{n}.json").read_text())
        for n in (1, 2)
    ]
    fast = [
        {
            "key": b["key"],
            "campaign": "paper-full-fast (the fast protocol, one attempt)",
            "target": target,
            "np": 2,
            "measured_s": b["wall_s"],
            "attempts": len(b["attempts"]),
            "friction": b["settle_friction"],
            "steps": [a["settle_steps"] for a in b["attempts"]],
        }
        for target, b in fast_beds()
    ]
    return fast + [
        {
            "key": pf["key"],
            "campaign": "paper-fast-run (paper-fast of that day: v1, settle.friction 0.09)",
            "target": S.Target.of(S.load_scene(V1, sets=["settle.friction=0.09"])),
            "np": 2,
            "measured_s": pf["wall_s"],
            "attempts": len(pf["attempts"]),
            "friction": pf["settle_friction"],
            "steps": [a["settle_steps"] for a in pf["attempts"]],
        },
        {
            "key": "b940f673927e6bb8",
            "campaign": "paper-full-liggghts (first bed, from the prior)",
            "target": S.Target.of(S.load_scene(V1), "liggghts"),
            "np": 2,
            "measured_s": sum(a["wall_s"] for a in lg),
            "attempts": 2,
            "friction": lg[-1]["friction"],
            "steps": [a["settle_steps"] for a in lg],
        },
    ]


def fast_beds() -> list[tuple[S.Target, dict]]:
    """(target, bed.json) of the committed full-scale fast beds (docs/data/paper-full-fast/
    bed-*.json), each target the run of examples/paper_full_fast.toml with that bed key."""
    c = load_campaign(ROOT / "examples" / "paper_full_fast.toml")
    targets = {c.target(r).bed_key: c.target(r) for r in c.runs}
    beds = [
        json.loads(p.read_text()) for p in sorted((DATA / "paper-full-fast").glob("bed-*.json"))
    ]
    return [(targets[b["key"]], b) for b in beds]


def price(row: dict) -> dict:
    t = row["target"]
    e = estimate(t)
    sp = mpi_speedup(row["np"], t.backend)
    mus = bed_frictions(t.scene)
    steps = [expected_bed_steps(t.derived, mu) for mu in mus]
    return {
        **row,
        "estimate_s": e.bed_wall_s / sp,
        "one_core_s": e.bed_wall_s,
        "frictions": mus,
        "steps_est": steps,
        "ratio": e.bed_wall_s / sp / row["measured_s"],
    }


def note(r: dict) -> str:
    text = NOTES.get(r["key"], "")
    two = r["one_core_s"] / mpi_speedup(2, r["target"].backend)
    return text.format(idle=two, idler=two / 989.0, np2=two, np2r=two / r["measured_s"])


def table(rows: list[dict]) -> str:
    out = [
        "| bed | campaign | backend | ranks | beds est / meas | frictions priced | "
        "estimate [s] | "
        "measured [s] | ratio | note |",
        "|---|---|---|---:|---:|---|---:|---:|---:|---|",
    ]
    for r in rows:
        mus = ", ".join(f"{m:g}" for m in r["frictions"])
        out.append(
            f"| `{r['key'][:8]}` | {r['campaign']} | {r['target'].backend} | {r['np']} | "
            f"{len(r['frictions'])} / {r['attempts']} | {mus} (last measured: "
            f"{r['friction']:g}) | {r['estimate_s']:.0f} | {r['measured_s']:.0f} | "
            f"{r['ratio']:.2f} | {note(r)} |"
        )
    steps = ["| bed | settling steps per bed, estimate | measured |", "|---|---|---|"]
    for r in rows:
        if r["steps"]:
            steps.append(
                f"| `{r['key'][:8]}` | {', '.join(map(str, r['steps_est']))} | "
                f"{', '.join(map(str, r['steps']))} |"
            )
    return "\n".join(out) + "\n\n" + "\n".join(steps) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--doc", help="write the table into this markdown file (block bed-price)")
    a = ap.parse_args(argv)
    rows = [price(r) for r in json_beds() + campaign_beds()]
    ratios = [r["ratio"] for r in rows]
    within = sum(0.75 <= x <= 1.25 for x in ratios)
    text = (
        "Command: `python bench/bench_bed_price.py --doc docs/benchmarks.md` (committed data "
        "only; the price is `sinkdem estimate`'s bed_wall_s over the measured speed-up of the "
        "bed's ranks).\n\n" + table(rows) + f"\n{within} of {len(rows)} beds within 25 % (ratios "
        f"{min(ratios):.2f} to {max(ratios):.2f}).\n"
    )
    print(text)
    if a.doc:
        write_doc_block(Path(a.doc), "bed-price", text, "## Bed prices")
    return 0


if __name__ == "__main__":
    sys.exit(main())
