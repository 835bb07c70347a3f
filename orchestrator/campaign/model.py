"""Campaigns: sweeps -> run matrix -> executor -> results table; status and resume from disk.

A campaign TOML names a base scene (preset or file), overrides, and sweep axes (g_eff values
as numbers, multiples of g or body names; seeds; any scene field), combined as a product or
zipped. Each run's id is the hash of its resolved spec. The campaign folder holds:

    campaign.json         the resolved campaign: every run's id and sweep values
    beds/                 beds packed once per campaign, keyed by what shapes them
    runs/<id>/            one run folder each (runner.py's contract); complete when result.json
    exists runs/<id>.lock        held while a process runs it: two campaigns never run the same run
    runs/<id>.queued      submitted to an executor (Parsl, Slurm), not started yet
    runs/<id>/running.json  where it runs: host, pid, Slurm job id (while it runs)
    campaign.lock         read-locked by every campaign process working on the folder
    results.csv/.parquet  one row per finished run; summary.json with the campaign fits

Status is derived from disk only, so running the campaign again runs only what is not done.
"""

from __future__ import annotations

import itertools
import json
import os
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any, Optional

from orchestrator import scene as S
from orchestrator.campaign.estimate import Estimate, estimate as estimate_of
from orchestrator.core.errors import SpecError
from orchestrator.core.io import flatten, read_toml
from orchestrator.engines import registry

# the folder's state on disk (campaign/folder.py), importable from here as before
from orchestrator.campaign.folder import bed_cache_dir as bed_cache_dir
from orchestrator.campaign.folder import campaign_status as campaign_status
from orchestrator.campaign.folder import fails_again_if_rerun as fails_again_if_rerun
from orchestrator.campaign.folder import run_dir as run_dir
from orchestrator.campaign.folder import run_state as run_state
from orchestrator.scene.gravity import parse_g_eff

CAMPAIGN_KEYS = {
    "name",
    "description",
    "scene",
    "backend",
    "templates",
    "set",
    "sweep",
    "executor",
    "parsl",
    "report",
}
SWEEP_MODES = ("product", "zip")


@dataclass
class RunEntry:
    """One run of a campaign: its id, its sweep values and its Target (formed once, in `expand`;
    the executors hand it on serialised, Target.to_json)."""

    run_id: str
    sweep: dict
    target: S.Target

    @property
    def scene(self) -> S.Scene:
        return self.target.scene

    @cached_property
    def estimate(self) -> Estimate:
        """The run's cost estimate (campaign/estimate.py), computed once: the plan, the progress
        board's total and each finished run's share read this one."""
        return estimate_of(self.target)


@dataclass
class Campaign:
    name: str
    description: str
    base: str
    backend: str
    templates: Optional[Path]
    sets: dict
    axes: dict
    mode: str
    jobs: int
    np_ranks: int
    executor: str
    parsl: dict
    source: Optional[Path]
    runs: list[RunEntry] = field(default_factory=list)

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "description": self.description,
            "scene": self.base,
            "backend": self.backend,
            "templates": str(self.templates) if self.templates else None,
            "set": self.sets,
            "sweep": {"mode": self.mode, **self.axes},
            "executor": {"kind": self.executor, "jobs": self.jobs, "np": self.np_ranks},
            "runs": [
                {"run_id": r.run_id, "sweep": r.sweep, "bed_key": self.target(r).bed_key}
                for r in self.runs
            ],
        }

    def target(self, r: RunEntry) -> S.Target:
        """What run `r` is rendered and run from (its scene, the campaign's backend and templates):
        the entry's Target."""
        return r.target


def _err(path: str, value: Any, valid: str, what: str = "") -> SpecError:
    return SpecError(
        f"{path} = {value!r}: {what or 'invalid'}; valid: {valid}",
        path=path,
        value=value,
        valid=valid,
    )


def _read_campaign_table(path: Path | str | dict) -> tuple[dict, Path | None, Path]:
    """(table, source file or None, folder relative paths start from) of a campaign; SpecError
    on a key that is not a campaign key."""
    source = None
    if isinstance(path, dict):
        data = dict(path)
        root = Path.cwd()
    else:
        source = Path(path)
        data = read_toml(source, "campaign")
        root = source.parent
    unknown = set(data) - CAMPAIGN_KEYS
    if unknown:
        k = sorted(unknown)[0]
        raise SpecError(
            f"{k}: unknown campaign key; valid keys: {', '.join(sorted(CAMPAIGN_KEYS))}",
            path=k,
            value=data[k],
            valid=", ".join(sorted(CAMPAIGN_KEYS)),
        )
    return data, source, root


def load_campaign(
    path: Path | str | dict, *, backend: str | None = None, templates: Path | str | None = None
) -> Campaign:
    """Read and validate a campaign; every run's scene is resolved and validated here."""
    data, source, root = _read_campaign_table(path)
    name = data.get("name", source.stem if source else "campaign")
    S.check_name(name, "name")
    base = _base_scene(data, root)
    be = backend or data.get("backend", registry.DEFAULT_ENGINE)
    if be not in registry.names():
        raise _err("backend", be, ", ".join(registry.names()))
    tdir = _templates_dir(data, templates, root)
    sets = data.get("set", {})
    if not isinstance(sets, dict):
        raise _err("set", sets, "a table of scene fields")
    sets = flatten(sets)
    mode, axes = _sweep(data)
    jobs, npr, kind = _executor(data)
    camp = Campaign(
        name,
        str(data.get("description", "")),
        base,
        be,
        Path(tdir) if tdir else None,
        sets,
        axes,
        mode,
        jobs,
        npr,
        kind,
        dict(data.get("parsl", {})),
        source,
    )
    camp.runs = expand(camp)
    return camp


def _base_scene(data: dict, root: Path) -> str:
    """The campaign's scene: a preset name, or a scene file's path (relative to the campaign
    file)."""
    base = data.get("scene")
    if not isinstance(base, str):
        raise _err(
            "scene",
            base,
            f"a preset ({', '.join(S.preset_names())}) or a scene TOML path",
            "missing or not a string",
        )
    if base not in S.preset_names():
        cand = root / base
        if not cand.is_file():
            raise _err(
                "scene",
                base,
                f"a preset ({', '.join(S.preset_names())}) or an existing TOML file",
                "not a preset and no such file",
            )
        base = str(cand)
    return base


def _templates_dir(data: dict, templates, root: Path):
    """The user template folder: --templates, else the file's `templates` (relative to the file)."""
    tdir = templates or data.get("templates")
    if tdir is not None:
        tdir = (
            Path(tdir)
            if Path(tdir).is_absolute()
            else (root / tdir if not templates else Path(tdir))
        )
        if not tdir.is_dir():
            raise _err("templates", str(tdir), "an existing folder of templates", "not a directory")
    return tdir


def _sweep(data: dict) -> tuple[str, dict]:
    """(mode, axes) of the [sweep] table, each axis a non-empty list (g_eff values parsed)."""
    sweep = dict(data.get("sweep", {}))
    if not isinstance(data.get("sweep", {}), dict):
        raise _err("sweep", data.get("sweep"), "a table of axes")
    mode = sweep.pop("mode", "product")
    if mode not in SWEEP_MODES:
        raise _err("sweep.mode", mode, "product, zip")
    axes = flatten(sweep)
    if not axes:
        raise _err(
            "sweep", {}, 'at least one axis, e.g. g_eff = ["moon", "earth"]', "no sweep axes"
        )
    for k, v in axes.items():
        if not isinstance(v, list) or not v:
            raise _err(
                f"sweep.{k}",
                v,
                "a non-empty list of values",
                "empty sweep" if v == [] else "not a list",
            )
        if k == "g_eff":
            for i, g in enumerate(v):
                parse_g_eff(g, path=f"sweep.g_eff[{i}]")
    if mode == "zip" and len({len(v) for v in axes.values()}) > 1:
        raise _err(
            "sweep",
            {k: len(v) for k, v in axes.items()},
            "axes of equal length for mode = zip",
            "zipped axes differ in length",
        )
    return mode, axes


def _executor(data: dict) -> tuple[int, int, str]:
    """(jobs, np, kind) of the [executor] table."""
    ex = data.get("executor", {})
    if not isinstance(ex, dict):
        raise _err("executor", ex, "a table with kind, jobs, np")
    jobs = ex.get("jobs", 1)
    npr = ex.get("np", 1)
    kind = ex.get("kind", "local")
    for key, val in (("executor.jobs", jobs), ("executor.np", npr)):
        if not isinstance(val, int) or isinstance(val, bool) or not 1 <= val <= 4096:
            raise _err(key, val, "an integer from 1 to 4096")
    if kind not in ("local", "parsl"):
        raise _err("executor.kind", kind, "local, parsl")
    bad_ex = set(ex) - {"jobs", "np", "kind"}
    if bad_ex:
        raise _err(
            f"executor.{sorted(bad_ex)[0]}",
            ex[sorted(bad_ex)[0]],
            "keys kind, jobs, np",
            "unknown key",
        )
    return jobs, npr, kind


def expand(c: Campaign) -> list[RunEntry]:
    """The run matrix: product (or zip) of the axes applied on top of the base scene."""
    keys = list(c.axes)
    combos = (
        itertools.product(*(c.axes[k] for k in keys))
        if c.mode == "product"
        else zip(*(c.axes[k] for k in keys))
    )
    base_data = S.scene_data(c.base)
    runs, seen = [], {}
    for i, combo in enumerate(combos):
        sweep = dict(zip(keys, combo))
        sets = [(k, v) for k, v in c.sets.items()]
        for k, v in sweep.items():
            sets.append(
                (
                    "g_eff_m_s2" if k == "g_eff" else k,
                    parse_g_eff(v, path="sweep.g_eff") if k == "g_eff" else v,
                )
            )
        data = S.apply_sets(base_data, sets)
        try:
            scene = S.validate_scene(data)
        except SpecError as exc:
            raise SpecError(
                f"run {i + 1} of the sweep ({_describe(sweep)}): {exc}",
                path=exc.path,
                value=exc.value,
                valid=exc.valid,
            ) from None
        target = S.Target.of(scene, c.backend, c.templates)
        rid = target.spec_hash
        if rid in seen:
            raise SpecError(
                f"sweep gives run {i + 1} ({_describe(sweep)}) identical to run {seen[rid] + 1}; "
                "valid: distinct runs",
                path="sweep",
                value=_describe(sweep),
                valid="distinct runs",
            )
        seen[rid] = i
        runs.append(RunEntry(rid, sweep, target))
    return runs


def _describe(sweep: dict) -> str:
    return ", ".join(f"{k}={v}" for k, v in sweep.items())


# ---------------------------------------------------------------- status on disk


def moved_bed_cache(cdir: Path) -> str | None:
    """A warning when the bed cache in effect (folder.bed_cache_dir: $SINKDEM_CACHE/beds, else
    CAMPAIGN_DIR/beds) is not the one campaign.json recorded and that one holds beds: a campaign
    continued so would pack its beds again (half an hour each at full scale); None otherwise."""
    old = Path(cdir) / "campaign.json"
    try:
        recorded = json.loads(old.read_text()).get("bed_cache")
    except (OSError, ValueError):
        return None
    if not recorded:
        return None
    rec, now = Path(recorded), bed_cache_dir(cdir).resolve()
    beds = sorted(p.parent.name for p in rec.glob("*/bed.json"))
    if rec.resolve() == now or not beds:
        return None
    env = os.environ.get("SINKDEM_CACHE")
    why = f"SINKDEM_CACHE={env} puts it there" if env else "SINKDEM_CACHE is not set"
    if rec.resolve() == (Path(cdir) / "beds").resolve():
        fix = "unset SINKDEM_CACHE"
    elif rec.name == "beds":
        fix = f"set SINKDEM_CACHE={rec.parent}"
    else:
        fix = f"copy them into {now}"
    shown = ", ".join(beds[:4]) + (" ..." if len(beds) > 4 else "")
    return (
        f"bed cache {now} is not the one this campaign folder was made with ({recorded}, which "
        f"holds {len(beds)} bed(s): {shown}); {why}, and beds not in {now} are packed again; "
        f"to reuse them, {fix}"
    )


def write_campaign_json(c: Campaign, cdir: Path) -> None:
    """campaign.json: the resolved campaign; runs of an earlier version of it stay listed apart."""
    from orchestrator.core.io import write_json_atomic

    cdir.mkdir(parents=True, exist_ok=True)
    doc = c.to_dict()
    doc["bed_cache"] = str(bed_cache_dir(cdir).resolve())  # where the beds were, from any cwd
    old = cdir / "campaign.json"
    if old.exists():
        prev_doc = json.loads(old.read_text())
        prev = {r["run_id"] for r in prev_doc.get("runs", [])}
        prev |= set(prev_doc.get("runs_not_in_this_version", []))  # kept over every later version
        stale = sorted(prev - {r["run_id"] for r in doc["runs"]})
        if stale:
            doc["runs_not_in_this_version"] = stale
    write_json_atomic(cdir / "campaign.json", doc)
