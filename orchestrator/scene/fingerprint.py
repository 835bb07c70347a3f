"""Fingerprint of the deck templates a backend renders with (shipped, overridden by a user folder).

Part of every run id and bed key: a changed template (a user's override, or an edited shipped
block) gives new ids, so a cached bed or a finished run made with other templates is never reused.
"""

from __future__ import annotations

import hashlib
import json
import re
from functools import lru_cache
from importlib import resources
from pathlib import Path


def template_file_shas(backend: str, user_dir: Path | str | None = None) -> dict[str, str]:
    """File name -> sha256 of every template of the backend, a user folder's files over the shipped
    ones."""
    files: dict[str, str] = {}
    shipped = Path(str(resources.files("orchestrator.templates"))) / backend
    for base in (shipped, Path(user_dir) / backend if user_dir else None):
        if base is not None and base.is_dir():
            for p in sorted(base.glob("*.j2")):
                files[p.name] = hashlib.sha256(p.read_bytes()).hexdigest()
    return files


OPT_IN_TEMPLATES = frozenset(
    {
        "sink_rest.in.j2",
        "bed_restart.in.j2",
        "bed_resume.in.j2",
        "bed_fast.in.j2",
        "collide_oblique.in.j2",
        "sink_release.in.j2",
        "release_walls.j2",
        "release_stress.j2",
        "release_surface.j2",
    }
)
"""Deck files that only scenes with an opt-in option render (sink_rest.in.j2:
output.snapshot_at_rest or output.contact_forces; bed_fast.in.j2: settle.protocol = "fast";
collide_oblique.in.j2: `sinkdem collide --oblique`, no run at all; sink_release.in.j2 and its
release_*.j2 blocks: output.stress_profile, settle.wall_loading, intruder.release_at,
scene/target.py). The whole-backend fingerprint leaves them out unless the scene names them
(`opt_in`), so that adding one kept every existing run id; a scene that uses one hashes its
content. bed_restart.in.j2 and bed_resume.in.j2 (restart points of bed packing,
run/bed_restart.py) are named by no scene: the bed is packed by the bed deck either way, so they
enter no run id and no bed key."""

INCLUDE_RE = re.compile(r"""\{%-?\s*(include|import|extends|from)\s+(["'])([^"']+)\2""")
ANY_TAG_RE = re.compile(r"\{%-?\s*(include|import|extends|from)\b")


def template_path(backend: str, name: str, user_dir: Path | str | None = None) -> Path | None:
    """The file a deck loads for template `name` (a user folder's over the shipped one), or None."""
    return _template_paths(backend, str(user_dir) if user_dir else None).get(name)


def _template_paths(backend: str, user_dir: str | None) -> dict[str, Path]:
    paths: dict[str, Path] = {}
    shipped = Path(str(resources.files("orchestrator.templates"))) / backend
    for base in (shipped, Path(user_dir) / backend if user_dir else None):
        if base is not None and base.is_dir():
            for p in sorted(base.glob("*.j2")):
                paths[p.name] = p
    return paths


def deck_template_names(
    backend: str, deck_file: str, user_dir: str | None = None
) -> list[str] | None:
    """The templates a deck reads: `deck_file` and everything it includes, followed statically;
    None when an include is not a literal name (then every template counts)."""
    paths = _template_paths(backend, user_dir)
    seen: set[str] = set()
    todo = [deck_file]
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        p = paths.get(name)
        if p is None:
            continue
        text = p.read_text(errors="replace")
        literal = INCLUDE_RE.findall(text)
        if len(literal) != len(ANY_TAG_RE.findall(text)):
            return None
        for _, _, ref in literal:
            todo.append(ref.split("/", 1)[1] if ref.startswith(f"{backend}/") else ref)
    return sorted(seen)


@lru_cache(maxsize=64)
def _fingerprint(
    backend: str, user_dir: str | None, deck_file: str | None, opt_in: tuple[str, ...] = ()
) -> str:
    files = template_file_shas(backend, user_dir)
    files = {k: v for k, v in files.items() if k not in OPT_IN_TEMPLATES or k in opt_in}
    if deck_file is not None:
        names = deck_template_names(backend, deck_file, user_dir)
        if names is not None:
            files = {k: v for k, v in files.items() if k in names}
            return hashlib.sha256(
                json.dumps({"deck": deck_file, "files": sorted(files.items())}).encode()
            ).hexdigest()[:16]
    return hashlib.sha256(json.dumps(sorted(files.items())).encode()).hexdigest()[:16]


def templates_fingerprint(
    backend: str,
    user_dir: Path | str | None = None,
    deck_file: str | None = None,
    opt_in: tuple[str, ...] = (),
) -> str:
    """sha256 over (file name, content hash) of every template the backend would load, or with
    `deck_file` only of that deck's templates (the bed key: an edited sink template keeps beds).
    Opt-in deck files (OPT_IN_TEMPLATES) count only when named in `opt_in`."""
    return _fingerprint(
        backend,
        str(Path(user_dir).resolve()) if user_dir else None,
        deck_file,
        tuple(sorted(opt_in)),
    )
