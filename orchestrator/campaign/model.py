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

import fcntl
import itertools
import json
import os
import shutil
import socket
import subprocess
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any, Optional

from filelock import FileLock, Timeout

from orchestrator import scene as S
from orchestrator.campaign.estimate import Estimate, estimate as estimate_of
from orchestrator.core.errors import SpecError
from orchestrator.core.io import flatten, read_toml
from orchestrator.engines import registry
from orchestrator.run.result import RunStatus, fails_again, is_finished, read_result, result_problem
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


def load_campaign(
    path: Path | str | dict, *, backend: str | None = None, templates: Path | str | None = None
) -> Campaign:
    """Read and validate a campaign; every run's scene is resolved and validated here."""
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


def run_dir(cdir: Path, run_id: str) -> Path:
    return Path(cdir) / "runs" / run_id


def bed_cache_dir(cdir: Path) -> Path:
    """Beds of a campaign: $SINKDEM_CACHE/beds when set (shared across campaigns), else
    CAMPAIGN_DIR/beds."""
    env = os.environ.get("SINKDEM_CACHE")
    return Path(env) / "beds" if env else Path(cdir) / "beds"


def run_lock(cdir: Path, run_id: str) -> FileLock:
    (Path(cdir) / "runs").mkdir(parents=True, exist_ok=True)
    return FileLock(str(Path(cdir) / "runs" / f"{run_id}.lock"))


STATES = ("done", "running", "queued", "interrupted", "failed", "pending")


def fails_again_if_rerun(cdir: Path, run_id: str) -> bool:
    """A failed run whose result says the same inputs fail the same way (run.result.fails_again):
    `sinkdem campaign` again leaves it unless --retry-failed."""
    res = read_result(run_dir(cdir, run_id))
    return res is not None and fails_again(res.to_dict())


def run_state(cdir: Path, run_id: str) -> str:
    """done | failed | interrupted | running | queued | pending, from the files alone.

    A result.json says done (ok, reached_floor), interrupted (a signal or a cancelled Slurm step:
    the campaign started again continues it) or failed; without one a run is running while a
    process holds its lock, queued while it is submitted and a campaign process is alive, else
    pending."""
    if (run_dir(cdir, run_id) / "result.json").exists():
        res = read_result(run_dir(cdir, run_id))  # unreadable: failed
        status = res.status if res is not None else None
        return (
            "done"
            if is_finished(status)
            else "interrupted"
            if status is RunStatus.interrupted
            else "failed"
        )
    if (Path(cdir) / "runs" / f"{run_id}.lock").exists():
        lock = run_lock(cdir, run_id)
        try:
            lock.acquire(timeout=0)
        except Timeout:
            return "running"
        lock.release()
    if queued_marker(cdir, run_id).exists() and campaign_alive(cdir):
        return "queued"
    return "pending"


def queued_marker(cdir: Path, run_id: str) -> Path:
    return Path(cdir) / "runs" / f"{run_id}.queued"


def mark_queued(cdir: Path, run_id: str, executor: str) -> None:
    from orchestrator.core.io import write_json_atomic

    (Path(cdir) / "runs").mkdir(parents=True, exist_ok=True)
    write_json_atomic(queued_marker(cdir, run_id), {"executor": executor, "submitted": time.time()})


def unmark_queued(cdir: Path, run_id: str) -> None:
    try:
        queued_marker(cdir, run_id).unlink()
    except FileNotFoundError:
        pass


@contextmanager
def campaign_presence(cdir: Path):
    """Held by a campaign process while it works on the folder (a shared POSIX lock: several
    processes at once; `campaign_alive` tests it from any process, on any node)."""
    Path(cdir).mkdir(parents=True, exist_ok=True)
    fh = open(Path(cdir) / "campaign.lock", "a+")
    try:
        fcntl.lockf(fh, fcntl.LOCK_SH)
        yield
    finally:
        fh.close()


def campaign_alive(cdir: Path) -> bool:
    p = Path(cdir) / "campaign.lock"
    if not p.exists():
        return False
    with open(p, "a+") as fh:
        try:
            fcntl.lockf(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            return True
        fcntl.lockf(fh, fcntl.LOCK_UN)
        return False


def running_info() -> dict:
    """Where this process runs: host, pid and the Slurm job it is part of (empty outside Slurm)."""
    env = os.environ
    info = {"host": socket.gethostname(), "pid": os.getpid(), "started": time.time()}
    if env.get("SLURM_JOB_ID"):
        info.update(
            {
                "slurm_job_id": env["SLURM_JOB_ID"],
                "slurm_job_name": env.get("SLURM_JOB_NAME"),
                "slurm_nodelist": env.get("SLURM_JOB_NODELIST") or env.get("SLURM_NODELIST"),
            }
        )
    return info


def slurm_steps() -> dict:
    """Slurm job steps of this cluster by name (sinkdem names an engine step sinkdem-<run id>-...):
    {name: step id}; empty when squeue is absent or fails."""
    squeue = shutil.which("squeue")
    if squeue is None:
        return {}
    try:
        out = subprocess.run(
            [squeue, "-h", "-s", "-o", "%i %j"], capture_output=True, text=True, timeout=10
        ).stdout
    except (OSError, subprocess.SubprocessError):
        return {}
    return {ln.split()[1]: ln.split()[0] for ln in out.splitlines() if len(ln.split()) == 2}


def campaign_status(cdir: Path) -> dict:
    cdir = Path(cdir)
    meta = cdir / "campaign.json"
    if not meta.exists():
        raise SpecError(
            f"{cdir}: not a campaign folder (no campaign.json); valid: a folder written by "
            "`sinkdem campaign`",
            path="CAMPAIGN_DIR",
            value=str(cdir),
            valid="campaign folder",
        )
    doc = json.loads(meta.read_text())
    counts = {k: 0 for k in STATES}
    per_run = []
    steps = None
    for r in doc["runs"]:
        st = run_state(cdir, r["run_id"])
        counts[st] += 1
        row = {
            "run_id": r["run_id"],
            "state": st,
            **{f"sweep.{k}": v for k, v in r["sweep"].items()},
        }
        if st == "running":
            try:
                info = json.loads((run_dir(cdir, r["run_id"]) / "running.json").read_text())
            except (OSError, json.JSONDecodeError):
                info = {}
            row.update({k: info.get(k) for k in ("host", "pid", "slurm_job_id")})
            if info.get("slurm_job_id"):
                steps = slurm_steps() if steps is None else steps
                row["slurm_step_id"] = next(
                    (
                        sid
                        for name, sid in steps.items()
                        if name.startswith(f"sinkdem-{r['run_id'][:24]}-")
                    ),
                    None,
                )
        elif st in ("failed", "interrupted"):
            res = read_result(run_dir(cdir, r["run_id"]))
            row.update(
                {"stage": res.stage, "error": res.error or res.message}
                if res is not None
                else {"stage": None, "error": unreadable_result(run_dir(cdir, r["run_id"]))}
            )
        per_run.append(row)
    earlier = [
        rid for rid in doc.get("runs_not_in_this_version", []) if run_state(cdir, rid) == "done"
    ]
    return {
        "campaign": doc["name"],
        "total": len(doc["runs"]),
        **counts,
        "runs": per_run,
        "earlier_done": earlier,
    }


def unreadable_result(rdir: Path) -> str:
    """What `status` says of a run whose result.json cannot be read (half-written, not a result):
    a failed run, which the campaign started again runs again (the file kept as
    result.previous.json)."""
    f = Path(rdir) / "result.json"
    return f"result.json unreadable: {result_problem(rdir)}; the run will be redone ({f})"


def write_campaign_json(c: Campaign, cdir: Path) -> None:
    """campaign.json: the resolved campaign; runs of an earlier version of it stay listed apart."""
    from orchestrator.core.io import write_json_atomic

    cdir.mkdir(parents=True, exist_ok=True)
    doc = c.to_dict()
    doc["bed_cache"] = str(bed_cache_dir(cdir))
    old = cdir / "campaign.json"
    if old.exists():
        prev_doc = json.loads(old.read_text())
        prev = {r["run_id"] for r in prev_doc.get("runs", [])}
        prev |= set(prev_doc.get("runs_not_in_this_version", []))  # kept over every later version
        stale = sorted(prev - {r["run_id"] for r in doc["runs"]})
        if stale:
            doc["runs_not_in_this_version"] = stale
    write_json_atomic(cdir / "campaign.json", doc)
