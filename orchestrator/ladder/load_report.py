"""The tables, the Pareto figure and the doc section of the ladder at the paper's load
(ladder/load.py runs it and summarizes its runs)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Optional

from orchestrator.ladder.report import draw_pareto_front, machine_info


def _pct(e, se) -> str:
    """A relative error in percent with its standard error, starred above 2 s.e."""
    if e is None or not math.isfinite(e):
        return "-"
    s = f"{100 * e:+.1f}"
    return (
        s
        + (f" ± {100 * se:.1f}" if se is not None and math.isfinite(se) else "")
        + (" *" if se is not None and math.isfinite(se) and abs(e) > 2 * se else "")
    )


def table(rows: list[dict]) -> str:
    """The markdown table of the rungs: cost, speed-up and the errors of the metrics."""
    head = (
        "| rung | what | n | dt [s] | cost/run [s] | speed-up | z(0.08 s) | z(0.04 s) | v(0.04 s) "
        "| v_max | "
        "kappa | within 3/3/5 % |"
    )
    lines = [head, "|" + "|".join(["---"] * 12) + "|"]
    for r in rows:
        dt = f"{r['timestep_s']:.3g}" if r.get("timestep_s") else "-"
        lines.append(
            f"| {r['rung']} | {r['label']} | {r['n']} | {dt} | {r['cost_s']:.1f} | "
            f"{r['speedup']:.2f} | "
            f"{_pct(r['z_t8_m_err'], r['z_t8_m_err_se'])} | "
            f"{_pct(r['z_t4_m_err'], r['z_t4_m_err_se'])} | "
            f"{_pct(r['v_t4_m_s_err'], r['v_t4_m_s_err_se'])} | "
            f"{_pct(r['v_max_m_s_err'], r['v_max_m_s_err_se'])} | "
            f"{_pct(r['kappa_N_m_err'], r['kappa_N_m_err_se'])} | "
            f"{'ref' if r['rung'] == 'ref' else ('yes' if r['within'] else 'no')} |"
        )
    return "\n".join(lines)


def values_table(rows: list[dict]) -> str:
    """The markdown table of the rungs' seed means ± standard errors."""
    lines = [
        "| rung | z(0.08 s) [mm] | v(0.04 s) [m/s] | v_max [m/s] | kappa [N/m] | core phi |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:

        def f(m, scale, fmt):
            v, se = r.get(m), r.get(f"{m}_se")
            if v is None or not math.isfinite(v):
                return "-"
            return f"{v * scale:{fmt}}" + (
                f" ± {se * scale:{fmt}}" if se is not None and math.isfinite(se) else ""
            )

        lines.append(
            f"| {r['rung']} | {f('z_t8_m', 1e3, '.2f')} | {f('v_t4_m_s', 1, '.4f')} | "
            f"{f('v_max_m_s', 1, '.4f')} | {f('kappa_N_m', 1, '.4f')} | "
            f"{r['packing_fraction']:.3f} |"
            if r.get("packing_fraction") is not None
            else ""
        )
    return "\n".join(x for x in lines if x)


def pareto_plot(rows: list[dict], path: Path, title: str) -> Path:
    """Sink cost per run against |error| of the depth at 0.08 s, the peak speed and kappa."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.8), sharex=True)
    for ax, m, name, lim in (
        (axes[0], "z_t8_m", "depth at 0.08 s", 3),
        (axes[1], "v_max_m_s", "peak speed", 3),
        (axes[2], "kappa_N_m", "kappa from a(z)", 5),
    ):
        _pareto_panel(ax, rows, m, name, lim)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _pareto_panel(ax, rows: list[dict], m: str, name: str, lim: float) -> None:
    """One panel of pareto_plot: each rung's cost against |error of `m`|, the front, the limit."""
    pts = []
    for r in rows:
        e = r.get(f"{m}_err")
        if r["rung"] == "ref" or e is None or not math.isfinite(e):
            continue
        se = r.get(f"{m}_err_se")
        ax.errorbar(
            r["cost_s"],
            abs(100 * e),
            yerr=100 * se if se and math.isfinite(se) else None,
            fmt="o",
            ms=5,
            capsize=2,
        )
        ax.annotate(
            r["rung"],
            (r["cost_s"], abs(100 * e)),
            fontsize=7,
            xytext=(3, 3),
            textcoords="offset points",
        )
        pts.append((r["cost_s"], abs(100 * e)))
    draw_pareto_front(ax, pts)
    ref = next((r for r in rows if r["rung"] == "ref"), None)
    if ref:
        ax.axvline(ref["cost_s"], color="grey", ls=":", lw=0.8, label="reference cost")
    ax.axhline(lim, color="red", ls="-.", lw=0.8, label=f"{lim} % line")
    ax.set_xscale("log")
    ax.set_xlabel("engine loop time of the sink per run [s]")
    ax.set_ylabel(f"|error| of {name} [%] (bars: 1 s.e.)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)


def section(
    name: str, base: dict, rows: list[dict], recs: list[dict], figure: Optional[str], command: str
) -> str:
    """The doc section of ladder `name` (its scene `base`): scene, method, tables, figure."""
    mi = machine_info()
    c = base["container"]
    parts = [
        f"## Ladder at the paper's load: {name}",
        "",
        f"Scene: the paper's intruder (R = 20 mm, 700 kg/m3, 23.5 g) and beads (r = 2.5 mm, 14 "
        f"kg/m3) in a "
        f"{c['radius_m'] * 1e3:.0f} mm container, {c['bed_depth_m'] * 1e3:.0f} mm deep, target "
        f"packing "
        f"{c['packing_fraction']} (target protocol; soft bed E = 1e5 Pa re-equilibrated at each "
        f"rung's E), "
        f"1 g, fixed run of {base['stop']['max_time_s']} s (the intruder does not stop in so "
        f"narrow a container), "
        f"seeds {sorted({r['seed'] for r in recs})}. Errors are relative to the rung's reference, "
        "mean ± standard error of the paired per-seed differences (same bed); `*` marks an error "
        "above 2 s.e. "
        "Cost: the sink's engine loop time per run (the bed is shared by every rung).",
        "",
        f"Command: `{command}`. Machine: {mi['cpu']}, {mi['cores']} cores (shared), "
        f"LAMMPS {mi['lammps_version']}, "
        f"{mi['date']}.",
        "",
        table(rows),
        "",
        "Values (mean ± s.e. over seeds):",
        "",
        values_table(rows),
        "",
    ]
    if figure:
        parts += [f"![Pareto: cost against error at the paper's load]({figure})", ""]
    return "\n".join(parts)
