"""Fingerprint of the deck templates a backend renders with (shipped, overridden by a user folder).

Part of every run id and bed key: a changed template (a user's override, or an edited shipped
block) gives new ids, so a cached bed or a finished run made with other templates is never reused.
"""
from __future__ import annotations

import hashlib
import json
from functools import lru_cache
from importlib import resources
from pathlib import Path


def template_file_shas(backend: str, user_dir: Path | str | None = None) -> dict[str, str]:
    """File name -> sha256 of every template of the backend, a user folder's files over the shipped ones."""
    files: dict[str, str] = {}
    shipped = Path(str(resources.files("orchestrator.templates"))) / backend
    for base in (shipped, Path(user_dir) / backend if user_dir else None):
        if base is not None and base.is_dir():
            for p in sorted(base.glob("*.j2")):
                files[p.name] = hashlib.sha256(p.read_bytes()).hexdigest()
    return files


@lru_cache(maxsize=64)
def _fingerprint(backend: str, user_dir: str | None) -> str:
    files = template_file_shas(backend, user_dir)
    return hashlib.sha256(json.dumps(sorted(files.items())).encode()).hexdigest()[:16]


def templates_fingerprint(backend: str, user_dir: Path | str | None = None) -> str:
    """sha256 over (file name, content hash) of every template the backend would load."""
    return _fingerprint(backend, str(Path(user_dir).resolve()) if user_dir else None)
