"""What every command shares: the scene of SCENE/--set, the --templates folder, JSON on stdout."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from orchestrator.core.errors import SpecError


def _at_least_one(flag: str, value):
    """`value` of a count option (--np, --jobs) when it is None or >= 1; else SpecError naming
    it."""
    if value is not None and value < 1:
        raise SpecError(
            f"{flag} = {value}: valid: an integer >= 1", path=flag, value=value, valid=">= 1"
        )
    return value


def _campaign_warnings(c) -> list[str]:
    """What the engine cannot do of what a campaign's runs ask (engines.registry.engine_warnings
    of each run), each distinct warning printed once to stderr; returned for the caller."""
    from orchestrator import scene as S
    from orchestrator.engines.registry import engine_warnings

    seen: list[str] = []
    for r in c.runs:
        for w in engine_warnings(S.Target.of(r.scene, c.backend, c.templates)):
            if w not in seen:
                seen.append(w)
                print(f"warning: {w}", file=sys.stderr)
    return seen


def _print_json(obj) -> None:
    print(json.dumps(obj, indent=2, allow_nan=False, default=str))


def _scene(args, g_eff=None, seed=None):
    from orchestrator.scene import load_scene

    return load_scene(
        args.scene, sets=args.set, g_eff=g_eff, seed=seed, bed_from=getattr(args, "bed_from", None)
    )


def _templates_arg(args, data_templates=None):
    t = getattr(args, "templates", None) or data_templates
    if t is not None and not Path(t).is_dir():
        raise SpecError(
            f"--templates {str(t)!r}: not a directory; valid: an existing folder of "
            "templates (see `sinkdem templates list`)",
            path="templates",
            value=str(t),
            valid="existing directory",
        )
    return Path(t) if t else None


def bed_summary(info) -> dict:
    """What `sinkdem bed` and `sinkdem campaign --beds-only` print of a bed (run.beds.BedInfo): its
    bed.json fields, with the packing by both measures filled in and the number of beds packed."""
    from dataclasses import asdict

    doc = asdict(info)
    doc["packing_fraction_centres"] = info.packing_by("centres")
    doc["packing_fraction_volume"] = info.packing_by("volume")
    doc["beds_packed"] = len(info.attempts) or 1
    return doc
