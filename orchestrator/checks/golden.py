"""Render every preset's decks into decks/ (committed; tests/test_render.py diffs them).

Usage: python -m orchestrator.checks.golden [DECKS_DIR] (make decks)
Each preset is rendered as loaded (its own g_eff and seed) for every backend whose templates
are shipped.
"""

from __future__ import annotations

import sys
from pathlib import Path

from orchestrator.decks.render import BACKENDS, render_target, shipped_dir
from orchestrator.scene import Target, load_scene, preset_names

DECK_KINDS = ("bed", "sink")


def golden_decks() -> dict[Path, str]:
    """Relative path -> deck text for every preset, backend and deck kind."""
    out = {}
    for name in preset_names():
        scene = load_scene(name)
        for backend in BACKENDS:
            if not (shipped_dir() / backend / "sink.in.j2").is_file():
                continue
            for kind in DECK_KINDS:
                out[Path(name) / backend / f"{kind}.in"] = render_target(
                    Target.of(scene, backend), kind
                ).text
    return out


def main(argv: list[str]) -> int:
    root = Path(argv[0]) if argv else Path(__file__).resolve().parents[2] / "decks"
    for rel, text in golden_decks().items():
        path = root / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
