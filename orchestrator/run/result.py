"""The typed run result: result.json, the last file of a run folder (written atomically: a run is
complete when it exists), its status enum, and the one answer to "did this run finish".

`RunResult` is the schema: the run's own keys and five groups (run/result_groups.py). A run builds
one flat record (the keys of `RunResult.to_dict`); `write_result` groups and validates it (no
unknown key) and writes it, once; `read_result` reads it back, and reads the flat result.json of
earlier versions too. docs/result.md is generated from this module (`make docs`; a test compares).
"""

from __future__ import annotations

import json
import math
import typing
from enum import Enum
from pathlib import Path
from typing import Any, Optional

from pydantic import BaseModel, ConfigDict, Field, model_validator

from orchestrator.core.io import write_json_atomic
from orchestrator.run.restart_points import prune_restart_points
from orchestrator.run.result_groups import (
    FLAT_ORDER,
    GROUPS,
    RENAMED,
    BedFacts,
    CostFacts,
    FitFacts,
    SceneFacts,
    SinkFacts,
    flat_names,
)


class RunStatus(str, Enum):
    """How a run ended."""

    ok = "ok"
    reached_floor = "reached_floor"
    failed = "failed"
    interrupted = "interrupted"


FINISHED = (RunStatus.ok.value, RunStatus.reached_floor.value)
"""Statuses of a finished run (nothing to run again): the intruder came to rest, or hit the
floor."""


def is_finished(status: Any) -> bool:
    """True for a finished run (ok or reached_floor); the one place this is decided."""
    return (status.value if isinstance(status, RunStatus) else status) in FINISHED


def fails_again(result: dict) -> bool:
    """A failed result whose cause the same inputs give again (a run id is a hash of its inputs): a
    blow-up guard fired, the time limit passed with the intruder still moving, the intruder was
    released in contact, or the packing target is out of reach. An engine that was killed or
    crashed is not such a failure: it deserves another try."""
    if result.get("status") != RunStatus.failed.value:
        return False
    if result.get("stop_reason") in ("blow-up", "time limit") or result.get("stage") == "release":
        return True
    return result.get("stage") == "bed" and "not reached within" in (result.get("message") or "")


TOP_FIELDS = (
    "spec_hash",
    "backend",
    "engine_version",
    "status",
    "run_dir",
    "stage",
    "error",
    "message",
    "warning",
    "stop_reason",
    "stop_code",
    "blowup_guard",
    "signal",
    "resume",
    "resumed_from_step",
)
"""The record's own keys (what the run is and how it ended), before its groups
(result_groups.py)."""

SCHEMA_VERSION = 2
"""result.json's schema_version: 2 the grouped record; a file without it is the flat record that
sinkdem wrote before (tests/data/result_main_dc95f2d), read into the groups by its key names."""


class RunResult(BaseModel):
    """result.json of one run: the run and how it ended, then its groups (scene, bed, sink, fits,
    cost: run/result_groups.py). No unknown keys; a flat result.json of an earlier version is read
    into the groups, the keys it has that no group names kept in `legacy`."""

    model_config = ConfigDict(extra="forbid")

    schema_version: int = Field(SCHEMA_VERSION, description="2: the grouped record")
    spec_hash: str = Field(description="run id: hash of the resolved scene, backend and templates")
    backend: str = Field(description="the engine the run ran on (engines/)")
    engine_version: Optional[str] = Field(None, description="the engine's version line")
    status: RunStatus = Field(description="ok, reached_floor, failed or interrupted")
    run_dir: str = Field(description="the run folder, as it was written")
    stage: Optional[str] = Field(
        None, description="failed/interrupted: bed, sink, release, trajectory, worker"
    )
    error: Optional[str] = Field(None, description="failed: the engine's ERROR line or the reason")
    message: Optional[str] = Field(
        None, description="a sentence for the user (failed, interrupted, reached_floor)"
    )
    warning: Optional[str] = Field(
        None, description="a run that worked but deserves a note (packing)"
    )
    stop_reason: Optional[str] = Field(
        None, description="at rest, reached floor, time limit, blow-up, fixed run"
    )
    stop_code: Optional[int] = Field(
        None, description="the deck's stop code: 1 at rest, 2 floor, 4 blow-up, 0 time"
    )
    blowup_guard: Optional[str] = Field(None, description="blow-up: the guard that stopped the run")
    signal: Optional[str] = Field(None, description="interrupted: SIGTERM or SIGINT")
    resume: Optional[dict] = Field(
        None, description="interrupted: stage, from_step, restart_file, from"
    )
    resumed_from_step: Optional[int] = Field(
        None, description="the restart step a resumed run continued from"
    )
    scene: SceneFacts = Field(default_factory=SceneFacts, description="what the run is")
    bed: BedFacts = Field(default_factory=BedFacts, description="the bed it sank into")
    sink: SinkFacts = Field(default_factory=SinkFacts, description="the intruder's sink")
    fits: FitFacts = Field(default_factory=FitFacts, description="kappa fitted on the trajectory")
    cost: CostFacts = Field(default_factory=CostFacts, description="ranks, steps and wall times")
    legacy: Optional[dict] = Field(
        None, description="a flat result.json of an earlier version: its keys no group names"
    )

    @model_validator(mode="before")
    @classmethod
    def _grouped(cls, data: Any) -> Any:
        """A flat document (no schema_version) read into the groups by its key names."""
        if isinstance(data, dict) and "schema_version" not in data:
            return grouped(data, strict=False)
        return data

    @classmethod
    def of_record(cls, record: dict) -> "RunResult":
        """The result of a run's flat record (the keys of `to_dict`); ValueError on a key that
        neither the record nor a group names."""
        return cls.model_validate(grouped(record, strict=True))

    @property
    def finished(self) -> bool:
        """ok or reached_floor: nothing to run again (`is_finished`)."""
        return is_finished(self.status)

    def to_doc(self) -> dict:
        """result.json as written: the record's keys, then its groups (the keys each was given)."""
        return self.model_dump(mode="json", exclude_unset=True)

    def to_dict(self) -> dict:
        """The flat view (one key per field, as results.csv names its columns; status as text):
        the keys the run recorded, those of a legacy file included."""
        return flat_view(self.to_doc())


_FLAT = flat_names()


def grouped(flat: dict, strict: bool) -> dict:
    """A flat record as the grouped document (schema_version 2); a key neither the record nor a
    group names raises ValueError (strict) or is kept under `legacy`."""
    doc: dict = {"schema_version": SCHEMA_VERSION}
    groups: dict = {g: {} for g in GROUPS}
    legacy = {}
    for key, value in flat.items():
        if key in TOP_FIELDS:
            doc[key] = value
        elif key in _FLAT:
            group, name = _FLAT[key]
            groups[group][name] = value
        elif strict:
            raise ValueError(
                f"result key {key!r}: no field of RunResult (run/result.py, "
                "run/result_groups.py) names it"
            )
        else:
            legacy[key] = value
    doc.update(groups)
    if legacy:
        doc["legacy"] = legacy
    return doc


def flat_view(doc: dict) -> dict:
    """The flat view of a result document, grouped (schema_version 2) or flat (returned as it
    is); not validated (a picture of a run draws partial results too)."""
    if "schema_version" not in doc:
        return dict(doc)
    out = {
        k: v for k, v in doc.items() if k not in GROUPS and k not in ("schema_version", "legacy")
    }
    for group in GROUPS:
        for name, value in (doc.get(group) or {}).items():
            out[RENAMED.get((group, name), name)] = value
    rank = {k: i for i, k in enumerate(FLAT_ORDER)}
    out = dict(sorted(out.items(), key=lambda kv: rank.get(kv[0], len(rank))))
    out.update(doc.get("legacy") or {})
    return out


def _finite(x: Any) -> Any:
    return None if isinstance(x, float) and not math.isfinite(x) else x


def write_result(run_dir: Path, record: dict) -> RunResult:
    """Complete, check and write RUN_DIR/result.json (the run's last file) from the run's flat
    record (`RunResult.of_record`: ValueError on a key no field names); returns the result.
    Restart points go once a run is finished (they are only for unfinished runs)."""
    record = {k: _finite(v) for k, v in record.items()}
    for key in ("z_sink_m", "t_sink_s", "kappa_N_m", "error"):
        record.setdefault(key, None)
    record["run_dir"] = str(run_dir)
    result = RunResult.of_record(record)
    if result.finished:
        prune_restart_points(Path(run_dir), keep=0)
    write_json_atomic(Path(run_dir) / "result.json", result.to_doc())
    return result


def read_result(run_dir: Path) -> Optional[RunResult]:
    """RUN_DIR/result.json, or None when there is none or it cannot be read: the one reader of the
    file (campaign state and tables, regress, ladders, snapshot)."""
    try:
        return RunResult.model_validate(json.loads((Path(run_dir) / "result.json").read_text()))
    except (OSError, ValueError):
        return None


def result_problem(run_dir: Path) -> Optional[str]:
    """Why RUN_DIR/result.json cannot be read (half-written, not JSON, not a result document:
    `read_result` gives None for it), or None when it reads or there is none."""
    f = Path(run_dir) / "result.json"
    try:
        RunResult.model_validate(json.loads(f.read_text()))
    except FileNotFoundError:
        return None
    except OSError as exc:
        return exc.strerror or str(exc)
    except ValueError as exc:  # json.JSONDecodeError and pydantic's ValidationError
        first = str(exc).strip().splitlines()
        return f"{type(exc).__name__}: {first[0] if first else exc}" + (
            f" ({' '.join(first[1:3]).strip()})" if len(first) > 1 else ""
        )
    return None


def result_doc(run_dir: Path) -> Optional[dict]:
    """RUN_DIR/result.json's flat view (`flat_view`), not validated (a picture of a run draws
    partial results too); None when there is none; ValueError when it is not JSON."""
    f = Path(run_dir) / "result.json"
    if not f.is_file():
        return None
    try:
        doc = json.loads(f.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise ValueError(f"{f}: {exc}") from None
    return flat_view(doc) if isinstance(doc, dict) else doc


def as_result(doc: dict) -> RunResult:
    """The typed form of a result document, grouped or flat (`RunResult.to_dict`)."""
    return RunResult.model_validate(doc)


def _rows(model: type[BaseModel], group: Optional[str]) -> list[str]:
    """Table rows of a model's fields: flat name, type, required, meaning."""
    rows = []
    for name, info in model.model_fields.items():
        if group is None and name in GROUPS:
            continue
        args = [a for a in typing.get_args(info.annotation) if a is not type(None)]
        typ = getattr(args[0] if args else info.annotation, "__name__", str(info.annotation))
        typ = {
            "RunStatus": "status",
            "str": "string",
            "float": "number",
            "int": "integer",
            "bool": "boolean",
            "dict": "object",
        }.get(typ, typ)
        flat = RENAMED.get((group, name), name) if group else name
        key = f"`{name}`" + (f" (flat: `{flat}`)" if flat != name else "")
        req = "yes" if info.is_required() else ""
        rows.append(f"| {key} | {typ} | {req} | {info.description or ''} |")
    return rows


def schema_doc() -> str:
    """docs/result.md: every key of result.json, by group, with its type and meaning."""
    head = ["| key | type | required | meaning |", "| --- | --- | --- | --- |"]
    lines = [
        "# result.json",
        "",
        "Generated by `make docs` (`python -m orchestrator.run.result docs/result.md`) from",
        "`orchestrator/run/result.py` and `orchestrator/run/result_groups.py`; a test checks",
        "that this file is up to date. result.json is the last file of a run folder, written",
        "atomically (docs/design.md, the run-folder contract). It holds the run's own keys,",
        "then five groups (`scene`, `bed`, `sink`, `fits`, `cost`); no other key is accepted.",
        "Every field keeps one name in the flat view (`RunResult.to_dict`, the columns of",
        "results.csv). A result.json without `schema_version` is the flat record of an",
        "earlier version: it is read into the groups by its key names (keys no group names",
        "are kept under `legacy`).",
        "",
        f"`status` is one of {', '.join(f'`{s.value}`' for s in RunStatus)}; a run is "
        f"finished (nothing to run again) when it is "
        f"{' or '.join(f'`{s}`' for s in FINISHED)}.",
        "",
        "## The run",
        "",
    ]
    lines += head + _rows(RunResult, None)
    for group, model in GROUPS.items():
        lines += ["", f"## `{group}`", "", model.__doc__.strip(), ""] + head
        lines += _rows(model, group)
    return "\n".join(lines) + "\n"


if __name__ == "__main__":  # python -m orchestrator.run.result docs/result.md (make docs)
    import sys

    if len(sys.argv) > 1:
        Path(sys.argv[1]).write_text(schema_doc())
    else:
        sys.stdout.write(schema_doc())
