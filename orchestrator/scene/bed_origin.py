"""Where a run's bed comes from when it is not the bed its scene packs on its own backend.

The scene field `bed_from` names it: a backend (engines/registry.py: the bed this scene packs on
that backend, packed there when not cached), a bed key (16 hex digits, a bed of the bed cache), or a
folder: a bed folder (bed.json and bed.data of a bed cache) or a run folder (spec.json and
bed.data).
Its bed key enters the run id only when it is set (`Target.spec_hash`), so runs without it keep
their ids; a bed_from that names the scene's own bed is no origin at all (the same run).
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Optional

from orchestrator.engines.registry import names as backend_names

BED_KEY_RE = re.compile(r"^[0-9a-f]{16}$")
BED_DATA = "bed.data"  # the decks' write_data file (decks.variables.BED_DATA_FILE, a layer above)
BED_FROM_RULE = (
    " or ".join(repr(n) for n in backend_names()) + " (the bed this scene packs there), "
    "a bed key (16 hex digits, in the bed cache), or a bed folder (bed.json, bed.data) "
    "or run folder (spec.json, bed.data)"
)


def check_bed_from(value: str) -> str:
    """The value of `bed_from` if it is one of BED_FROM_RULE's forms (a folder must exist and hold
    its files); else ValueError naming the rule."""
    if value in backend_names() or BED_KEY_RE.fullmatch(value):
        return value
    folder = Path(value)
    if (
        folder.is_dir()
        and (folder / BED_DATA).is_file()
        and ((folder / "bed.json").is_file() or (folder / "spec.json").is_file())
    ):
        return value
    raise ValueError(
        f"not a backend, a bed key or a bed or run folder holding {BED_DATA}; valid: "
        f"{BED_FROM_RULE}"
    )


@dataclass(frozen=True)
class BedOrigin:
    """The bed of a run packed elsewhere: its key, the engine that packed it (None for a bare key
    until the bed cache is read), the folder that holds it (None: the bed cache), as asked."""

    bed_key: str
    backend: Optional[str]
    folder: Optional[Path]
    asked: str

    @property
    def packs(self) -> bool:
        """Named by backend: packed on that backend (into the bed cache) when not there yet."""
        return self.asked in backend_names()

    def to_dict(self, backend: Optional[str] = None) -> dict:
        """result.json's `bed_origin` (backend: as found when the run read the bed)."""
        return {
            "asked": self.asked,
            "backend": backend or self.backend,
            "bed_key": self.bed_key,
            "folder": str(self.folder) if self.folder else None,
        }


def folder_bed(folder: Path) -> tuple[str, str]:
    """(bed key, backend) of a bed folder (its bed.json) or a run folder (the bed origin its
    result.json or spec.json records, else its spec.json's bed key and backend)."""
    folder = Path(folder)
    if (folder / "bed.json").is_file():
        meta = json.loads((folder / "bed.json").read_text())
        return meta["key"], meta["backend"]
    spec = json.loads((folder / "spec.json").read_text())
    for doc in ("result.json", "spec.json"):  # the origin as the run found it, else as it asked
        f = folder / doc
        doc = json.loads(f.read_text()) if f.is_file() else {}
        # result.json: in its bed group (schema_version 2), or at the top (earlier flat files)
        origin = doc.get("bed_origin") or (doc.get("bed") or {}).get("bed_origin") or {}
        if origin.get("bed_key") and origin.get("backend"):
            return origin["bed_key"], origin["backend"]
    return spec["bed_key"], spec["provenance"]["backend"]


def resolve_bed_origin(
    value: Optional[str], own_key: str, key_on: Callable[[str], str]
) -> Optional[BedOrigin]:
    """The origin `bed_from = value` names for a run whose own bed is `own_key` (key_on(backend):
    the key of the bed the scene packs on another backend); None when it is the run's own bed."""
    if value is None:
        return None
    if value in backend_names():
        origin = BedOrigin(key_on(value), value, None, value)
    elif BED_KEY_RE.fullmatch(value):
        origin = BedOrigin(value, None, None, value)
    else:
        key, backend = folder_bed(Path(value))
        origin = BedOrigin(key, backend, Path(value).resolve(), value)
    return None if origin.bed_key == own_key else origin
