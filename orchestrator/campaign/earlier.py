"""The finished runs of an earlier version of a campaign (campaign.json `runs_not_in_this_version`):
kept in runs/, named in the report with what made them, so that a new version of the templates or
the sweep does not lose them from view (for any backend)."""

from __future__ import annotations

import json
from pathlib import Path

from orchestrator.campaign.folder import run_dir, run_state
from orchestrator.run.result import read_result
from orchestrator.scene.fingerprint import template_file_shas


def made_by(spec: dict, backend: str, templates_dir=None) -> str:
    """ "earlier templates" when a template the run was rendered from (spec.json `templates`) is not
    the file of that name the campaign renders from now (the shipped templates under its user folder
    `templates_dir`), else "an earlier sweep" (the same templates: the scene or the sweep
    differs)."""
    now = template_file_shas(backend, templates_dir)
    for t in spec.get("templates", []):
        if now.get(t.get("name", "").split("/", 1)[-1]) != t.get("sha256"):
            return "earlier templates"
    return "an earlier sweep"


def earlier_runs(cdir: Path) -> list[dict]:
    """run id, backend, g_eff, status, z_sink, t_sink and `made_by` of each finished earlier run."""
    doc = json.loads((Path(cdir) / "campaign.json").read_text())
    rows = []
    for rid in doc.get("runs_not_in_this_version", []):
        if run_state(cdir, rid) != "done":
            continue
        res = read_result(run_dir(cdir, rid))
        spec_f = run_dir(cdir, rid) / "spec.json"
        spec = json.loads(spec_f.read_text()) if spec_f.exists() else {}
        rows.append(
            {
                "run_id": rid,
                "backend": res.backend,
                "g_eff_m_s2": res.scene.g_eff_m_s2,
                "status": res.status.value,
                "z_sink_m": res.sink.z_sink_m,
                "t_sink_s": res.sink.t_sink_s,
                "made_by": made_by(spec, res.backend, doc.get("templates")),
            }
        )
    return rows


def earlier_lines(cdir: Path) -> list[str]:
    """The report's section on them (nothing when there are none)."""
    rows = earlier_runs(cdir)
    if not rows:
        return []
    L = [
        "",
        "## Finished runs of an earlier version of this campaign",
        "",
        "Kept in runs/ (campaign.json `runs_not_in_this_version`); not in the tables above.",
        "",
        "| run | backend | g_eff [m/s2] | status | z_sink [cm] | t_sink [s] | made by |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        z = f"{r['z_sink_m'] * 100:.4g}" if r["z_sink_m"] is not None else "-"
        t = f"{r['t_sink_s']:.4g}" if r["t_sink_s"] is not None else "-"
        L.append(
            f"| {r['run_id']} | {r['backend']} | {r['g_eff_m_s2']:.4g} | {r['status']} | {z} | "
            f"{t} | "
            f"{r['made_by']} |"
        )
    return L
