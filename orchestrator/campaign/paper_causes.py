"""What each `gap` of the paper table is put down to (issue 28: every gap row names a measured
cause with its interval, or says "not explained").

A causes file (TOML) holds the measured causes, each for the rows whose quantity starts with
`quantity` (one prefix or a list of them):

    [[cause]]
    quantity = ["kappa at", "alpha"]
    text = "the fit's entry: ... -0.054 [-0.076, -0.031] (three beds, paired)"

The first entry whose prefix matches a gap row is its cause; a gap row without one says
"not explained", and a row that agrees gets none. The file is read by `sinkdem report --paper
--causes FILE` and validated: an entry without both keys, or with a text that names no
interval or run count, is a SpecError naming the entry.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path

from orchestrator.core.errors import SpecError

NOT_EXPLAINED = "not explained"


@dataclass(frozen=True)
class Cause:
    """A measured cause of the gap rows whose quantity starts with one of `prefixes`."""

    prefixes: tuple[str, ...]
    text: str

    def covers(self, quantity: str) -> bool:
        return quantity.startswith(self.prefixes)


def load_causes(path: Path) -> list[Cause]:
    """The [[cause]] entries of a causes file, in order (module docstring)."""
    try:
        doc = tomllib.loads(Path(path).read_text())
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise SpecError(f"causes file {path}: {exc}") from exc
    entries = doc.get("cause", [])
    if not isinstance(entries, list) or set(doc) - {"cause"}:
        raise SpecError(f"causes file {path}: only [[cause]] tables are allowed, got {sorted(doc)}")
    out = []
    for i, e in enumerate(entries, 1):
        q, text = e.get("quantity"), e.get("text")
        q = [q] if isinstance(q, str) else q
        good_q = isinstance(q, list) and q and all(isinstance(x, str) and x.strip() for x in q)
        if not (good_q and isinstance(text, str) and text.strip()):
            raise SpecError(
                f"causes file {path}: cause {i} needs `quantity` (a prefix or a list of them) "
                f"and a non-empty `text` (got {e!r:.200})"
            )
        if not any(c in text for c in ("[", "+-", "±", "one run", "runs", "beds")):
            raise SpecError(
                f"causes file {path}: cause {i} ({q!r}) names no interval or number of runs; "
                "a cause is stated with its evidence"
            )
        out.append(Cause(tuple(x.strip() for x in q), " ".join(text.split())))
    return out


def attach_causes(rows: list[dict], causes: list[Cause]) -> tuple[list[dict], list[str]]:
    """rows with a `cause` each, and the lines that state the causes used: a gap row gets
    "cause N" from the first entry whose prefix matches (N numbers the entries used, in the
    file's order), else NOT_EXPLAINED; a row that is not a gap gets ""."""

    def match(r: dict) -> Cause | None:
        if not str(r.get("verdict", "")).startswith("gap"):
            return None
        return next((c for c in causes if c.covers(str(r.get("quantity", "")))), None)

    def cause(r: dict, c: Cause | None) -> str:
        if c is not None:
            return f"cause {used.index(c) + 1}"
        return NOT_EXPLAINED if str(r.get("verdict", "")).startswith("gap") else ""

    hits = [match(r) for r in rows]
    used = [c for c in causes if c in hits]
    out = [r | {"cause": cause(r, c)} for r, c in zip(rows, hits)]
    lines = [f"{i}. {c.text}" for i, c in enumerate(used, 1)]
    return out, (["Causes of the gaps, measured:", "", *lines, ""] if lines else [])
