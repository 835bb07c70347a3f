"""The ladder's report: tables, the Pareto plot, ladder.md and the CSV files, the machine it ran on,
and the blocks it writes into docs/benchmarks.md.
"""

from __future__ import annotations

import datetime as dt
import math
import os
import platform
from pathlib import Path
from typing import Any, Optional

from orchestrator.ladder.definition import Ladder
from orchestrator.ladder.execution import template_shas
from orchestrator.ladder.statistics import pareto_front, recommend, summarize


def _pct(err: float, se: float, sig: bool) -> str:
    if not math.isfinite(err):
        return "-"
    s = f"{100 * err:+.1f}"
    s += f" ± {100 * se:.1f}" if math.isfinite(se) else " ± ?"
    return s + (" *" if sig else "")


def _num(x: Any, fmt: str) -> str:
    try:
        return format(float(x), fmt) if x is not None and math.isfinite(float(x)) else "-"
    except (TypeError, ValueError):
        return "-"


def ladder_table(rows: list[dict]) -> str:
    """The ladder as a markdown table."""
    head = (
        "| rung | setting | vs | seeds | dt [s] | Pi | sink loop [s] | bed loop [s] | "
        "particle-steps "
        "| p-steps/s | speed-up | z_sink err [%] | t_sink err [%] | kappa err [%] |"
    )
    lines = [head, "|" + "---|" * 14]
    for r in rows:
        sink = r.get("sink_loop_s_per_run", r["sink_loop_s"])
        vs = r["ref"] + (" (paired)" if r.get("paired") else "") if r["rung"] != r["ref"] else "-"
        lines.append(
            "| "
            + " | ".join(
                [
                    f"`{r['rung']}`",
                    r["label"],
                    vs,
                    f"{r['ok']}/{r['seeds']}" + (" †" if r.get("jobs", 1) > 1 else ""),
                    _num(r["timestep_s"], ".3g"),
                    _num(r["Pi"], ".2g"),
                    _num(sink, ".1f"),
                    _num(r.get("bed_loop_s"), ".1f"),
                    _num(r["particle_steps"], ".3g"),
                    _num(r["sink_psps"], ".3g"),
                    _num(r["speedup"], ".2f"),
                    _pct(r["z_sink_m_err"], r["z_sink_m_err_se"], r["z_sink_m_sig"])
                    if r["rung"] != r["ref"]
                    else "ref",
                    _pct(r["t_sink_s_err"], r["t_sink_s_err_se"], r["t_sink_s_sig"])
                    if r["rung"] != r["ref"]
                    else "ref",
                    _pct(r["kappa_N_m_err"], r["kappa_N_m_err_se"], r["kappa_N_m_sig"])
                    if r["rung"] != r["ref"]
                    else "ref",
                ]
            )
            + " |"
        )
    return "\n".join(lines) + "\n"


def values_table(rows: list[dict]) -> str:
    """Seed means +- standard errors of the measured quantities of every rung."""
    lines = [
        "| rung | z_sink [mm] | t_sink [ms] | kappa [N/m] | kappa (energy) [N/m] | packing | "
        "dangerous builds | CPU use |",
        "|" + "---|" * 8,
    ]
    for r in rows:

        def pm(m, scale, fmt):
            mm, se = r[f"{m}_mean"], r[f"{m}_se"]
            return (
                f"{mm * scale:{fmt}} ± {se * scale:{fmt}}"
                if math.isfinite(mm) and math.isfinite(se)
                else _num(mm * scale if math.isfinite(mm) else mm, fmt)
            )

        lines.append(
            "| "
            + " | ".join(
                [
                    f"`{r['rung']}`",
                    pm("z_sink_m", 1e3, ".2f"),
                    pm("t_sink_s", 1e3, ".1f"),
                    pm("kappa_N_m", 1.0, ".3f"),
                    pm("kappa_energy_N_m", 1.0, ".3f"),
                    _num(r.get("packing_fraction"), ".4f"),
                    _num(r.get("dangerous_builds"), ".0f"),
                    _num(r.get("sink_cpu_use"), ".0%"),
                ]
            )
            + " |"
        )
    return "\n".join(lines) + "\n"


def draw_pareto_front(ax, pts: list[tuple[float, float]]) -> None:
    """The Pareto front of (cost, error) points as a dashed line (statistics.pareto_front)."""
    front = pareto_front(pts)
    if front:
        ax.plot(
            [pts[i][0] for i in front],
            [pts[i][1] for i in front],
            "k--",
            lw=0.8,
            label="Pareto front",
        )


def pareto_plot(rows: list[dict], path: Path, title: str = "") -> Path:
    """Cost (loop seconds per run, bed packing included) against |error| of z_sink and t_sink."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups = sorted({r["group"] for r in rows})
    cmap = matplotlib.colormaps["tab10"]
    colors = {g: cmap(i % 10) for i, g in enumerate(groups)}
    fig, axes = plt.subplots(1, 2, figsize=(12, 5.2), sharex=True)
    for ax, m, name in ((axes[0], "z_sink_m", "z_sink"), (axes[1], "t_sink_s", "t_sink")):
        _pareto_panel(ax, rows, m, name, colors)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def _pareto_panel(ax, rows: list[dict], m: str, name: str, colors: dict) -> None:
    """One panel of pareto_plot: each rung's cost against |error of mean `m`|, the Pareto front."""
    pts = []
    for r in rows:
        if r["rung"] == r["ref"] or not math.isfinite(r.get(f"{m}_err", math.nan)):
            continue
        c, e, se = r["cost_s"], abs(100 * r[f"{m}_err"]), 100 * r[f"{m}_err_se"]
        ax.errorbar(
            c,
            e,
            yerr=se if math.isfinite(se) else None,
            fmt="o",
            ms=5,
            capsize=2,
            color=colors[r["group"]],
            label=r["group"],
        )
        ax.annotate(r["rung"], (c, e), fontsize=6.5, xytext=(3, 3), textcoords="offset points")
        pts.append((c, e))
    draw_pareto_front(ax, pts)
    ref = next((r for r in rows if r["rung"] == "ref"), None)
    if ref:
        ax.axvline(ref["cost_s"], color="grey", lw=0.8, ls=":")
        ax.axvline(ref["cost_s"] / 5, color="red", lw=0.8, ls=":", label="5x cheaper than ref")
    ax.axhline(3.0, color="red", lw=0.8, ls="-.", label="3 % error")
    ax.set_xscale("log")
    ax.set_xlabel("cost per run: engine loop time of bed packing + sink [s]")
    ax.set_ylabel(f"|error of mean {name}| against its reference [%] (bars: 1 s.e.)")
    ax.grid(True, which="both", alpha=0.3)
    h, lab = ax.get_legend_handles_labels()
    uniq = dict(zip(lab, h))
    ax.legend(uniq.values(), uniq.keys(), fontsize=7)


def machine_info() -> dict:
    from orchestrator.engines.registry import engine_version

    cpu = ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        lammps = engine_version("lammps")
    except Exception as exc:  # noqa: BLE001 - a report must not fail on a version probe
        lammps = f"unknown ({exc})"
    return {
        "host": platform.node(),
        "cpu": cpu,
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "lammps_version": lammps,
        "date": dt.date.today().isoformat(),
        "load1": os.getloadavg()[0],
    }


def templates_note(tdir: Optional[Path]) -> str:
    """Which templates the ladder rendered from, against the shipped ones now."""
    if tdir is None:
        return "Runs rendered from the shipped templates."
    from orchestrator.scene.fingerprint import templates_fingerprint

    snap = template_shas(tdir)
    shipped = template_shas(None)
    differ = sorted(k for k in set(snap) | set(shipped) if snap.get(k) != shipped.get(k))
    return (
        f"Runs rendered from the ladder's template snapshot `{tdir.name}/` (fingerprint "
        f"{templates_fingerprint('lammps', tdir)}); the shipped templates now: "
        f"{templates_fingerprint('lammps')}"
        + (f", differing in {', '.join(differ)}." if differ else ", identical.")
    )


def write_csv(path: Path, rows: list[dict]) -> None:
    import pandas as pd

    pd.DataFrame(rows).to_csv(path, index=False)


SAVINGS = (  # (what, rung with the saving undone, how)
    ("early stop when the intruder is at rest", "fixed-run", "sink"),
    ("no full-bed dump (opt-in)", "dump-1e-3", "sink"),
    ("no rolling resistance (opt-in)", "rolling-0.1", "sink"),
    ("intruder output every 1e-4 s instead of 1e-5 s", "traj-1e-5", "sink"),
    ("bed packed once and reused", None, "bed"),
)


def savings_table(rows: list[dict], base: str, shared_base: Optional[str] = None) -> str:
    """What each lean-deck default saves: the base rung's cost against the rung that undoes it.

    A rung measured two runs at a time (jobs > 1) is compared with `shared_base` (the same setting
    as `base`, measured the same way) when that rung exists, else with `base`."""
    by = {r["rung"]: r for r in rows}
    b = by.get(base)
    if b is None:
        return ""
    sb = by.get(shared_base) if shared_base else None
    lines = [
        f"Savings of the lean decks, against `{base}` (the same beds, paired seeds)"
        + (
            f"; `†` rows against `{shared_base}`, the same setting measured two at a time"
            if sb
            else ""
        )
        + ":",
        "",
        "| default | undone in rung | cost with it undone [s] | cost with it [s] | saving (ratio) "
        "|",
        "|---|---|---:|---:|---:|",
    ]
    for what, undone, how in SAVINGS:
        if how == "bed":
            sink, bed = b["sink_loop_s"], b.get("bed_loop_s", math.nan)
            if math.isfinite(bed):
                lines.append(
                    f"| {what} | (bed packed for every run) | {sink + bed:.1f} | {sink:.1f} | "
                    f"{(sink + bed) / sink:.2f}x |"
                )
            continue
        u = by.get(undone)
        if u is None:
            continue
        against = sb if (sb is not None and u.get("jobs", 1) > 1) else b
        mark = " †" if against is sb else ""
        lines.append(
            f"| {what} | `{undone}`{mark} | {u['sink_loop_s']:.1f} | {against['sink_loop_s']:.1f} "
            f"| "
            f"{u['sink_loop_s'] / against['sink_loop_s']:.2f}x |"
        )
    return "\n".join(lines) + "\n"


def ladder_markdown(
    ladder: Ladder,
    rows: list[dict],
    records: list[dict],
    plot: Optional[str],
    command: str,
    info: dict,
) -> str:
    """The ladder's section of docs/benchmarks.md: method, tables, figure, recommendation."""
    engines = sorted({r.get("templates") for r in records if r.get("templates")})
    rec = recommend(rows)
    lines = [
        f"Ladder `{ladder.name}` on scene `{ladder.scene}` ({ladder.description}).",
        "",
        f"Command: `{command}`. Machine: {info['host']}, {info['cpu']}, {info['cores']} cores, "
        f"Python {info['python']}, {info['lammps_version']}. Date: {info['date']}.",
        "",
        _method_paragraph(engines, info),
        "",
        ladder_table(rows),
        "",
        "Seed means ± standard errors:",
        "",
        values_table(rows),
        "",
        savings_table(rows, "E1e6-0.3", "concurrent2"),
    ]
    if plot:
        lines += ["", f"![cost against error]({plot})", ""]
    lines += _recommendation_lines(rec)
    return "\n".join(lines)


def _method_paragraph(engines: list, info: dict) -> str:
    """The paragraph of ladder_markdown that says how cost and errors are measured."""
    return (
        "Cost: engine loop time from the LAMMPS log (`Loop time`), one engine process at a time "
        "unless a rung measures concurrency; `bed loop` is packing the rung's bed at its own "
        "setting "
        "(once per bed; campaigns reuse it); speed-up = cost of `ref` / cost of the rung (bed + "
        "sink). "
        "Errors: relative error of the seed mean against the rung named in `vs`, ± one standard "
        "error; `paired` = the same beds (seed by seed), the error is the mean per-seed "
        "difference; "
        "`†` = measured two runs at a time on the two cores (`--jobs 2`): its cost carries the "
        "concurrency penalty that rung `concurrent2` (the same setting as `E1e6-0.3`, two runs at "
        "a time) "
        "measures, so compare it with `concurrent2` and the other `†` rows; "
        "`*` = larger than two standard errors (the rest is consistent with noise). "
        f"Distinct template sets among the runs (by name and sha256): {len(engines)} "
        f"({', '.join(engines)}); "
        "a rung with another pair style loads another contact template, and every template a run "
        "used "
        f"matches the snapshot. {info.get('templates', '')}"
    )


def _recommendation_lines(rec: Optional[dict]) -> list[str]:
    """The closing lines of ladder_markdown: the recommended rung, or that none qualifies."""
    if rec:
        return [
            f"Cheapest numerics rung at least 5x cheaper than `ref` with |z_sink| and |t_sink| "
            f"errors "
            f"<= 3 %: `{rec['rung']}` ({rec['label']}; speed-up {rec['speedup']:.1f}).",
            "",
        ]
    return [
        "No numerics rung is both 5x cheaper than `ref` and within 3 % in z_sink and t_sink.",
        "",
    ]


def replace_block(doc: str, name: str, body: str, heading: str) -> str:
    """Put `body` between the markers of block `name` in `doc` (appending a section if absent)."""
    begin, end = f"<!-- bench:{name} begin (generated) -->", f"<!-- bench:{name} end -->"
    block = f"{begin}\n{body.rstrip()}\n{end}"
    if begin in doc and end in doc:
        pre, rest = doc.split(begin, 1)
        _, post = rest.split(end, 1)
        return pre + block + post
    sep = "" if doc.endswith("\n\n") or not doc else ("\n" if doc.endswith("\n") else "\n\n")
    return doc + sep + f"{heading}\n\n{block}\n"


def write_doc_block(doc: Path, name: str, body: str, heading: str) -> None:
    """Replace (or append, under `heading`) block `name` of the markdown file `doc`."""
    doc = Path(doc)
    text = doc.read_text() if doc.exists() else "# Benchmarks\n\n"
    doc.write_text(replace_block(text, name, body, heading))


def write_doc_section(doc: Path, name: str, section: str) -> None:
    """write_doc_block for a section whose first line is its `## ` heading."""
    heading, _, body = section.partition("\n")
    write_doc_block(doc, name, body.strip("\n"), heading)


def write_outputs(
    ladder: Ladder,
    records: list[dict],
    beds: list[dict],
    out: Path,
    command: str,
    doc: Optional[Path] = None,
    figure: Optional[Path] = None,
    tdir: Optional[Path] = None,
) -> list[dict]:
    rows = summarize(ladder, records, beds, tdir)
    out = Path(out)
    write_csv(out / "records.csv", records)
    if beds:
        write_csv(out / "beds.csv", beds)
    write_csv(out / "ladder.csv", rows)
    info = machine_info()
    info["templates"] = templates_note(tdir)
    title = f"sinkdem bench ({ladder.name} ladder, scene {ladder.scene}), {info['date']}"
    png = pareto_plot(rows, figure or out / "pareto.png", title)
    rel = os.path.relpath(png, doc.parent) if doc else png.name
    md = ladder_markdown(ladder, rows, records, rel, command, info)
    (out / "ladder.md").write_text(md)
    if doc:
        write_doc_block(
            doc,
            f"ladder-{ladder.name}",
            md,
            f"## Fidelity ladder ({ladder.name}: scene `{ladder.scene}`)",
        )
    return rows
