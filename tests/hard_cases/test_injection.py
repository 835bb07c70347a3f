"""No user string reaches a deck unchecked: names, labels, --set values and template variables
that carry a newline, a `shell` command, ${...} or $(...) are refused; numbers are exact."""

from __future__ import annotations

import pytest

from orchestrator import scene as S
from orchestrator.core.errors import RenderError, SpecError
from orchestrator.decks.render import format_value, render_deck, render_scene
from orchestrator.decks.variables import deck_context

EVIL = [
    "x\nshell touch /tmp/sinkdem-pwned",
    "shell rm -rf /",
    "${HOME}",
    "$(v_x)",
    "a;b",
    "x y",
    "x\ry",
    "abc\n",
]


@pytest.mark.parametrize("evil", EVIL)
@pytest.mark.parametrize("key", ["name", "label"])
def test_names_and_labels_are_refused(key, evil):
    data = {"base": "ci", "name": "ok", key: evil}  # as a scene file would give them
    with pytest.raises(SpecError, match=key):
        S.load_scene(data)
    if evil.strip() == evil or "\n" in evil.strip():  # --set strips surrounding blanks only
        with pytest.raises(SpecError, match=key):
            S.load_scene("ci", sets=[f"{key}={evil}"])


@pytest.mark.parametrize(
    "key, evil",
    [
        ("settle.gravity", "earth\nshell date"),
        ("numerics.stiffness_policy", "${x}"),
        ("numerics.pair_variant", "$(shell ls)"),
        ("intruder.radius_m", "0.01\nshell ls"),
        ("g_eff", "mars\nshell ls"),
        ("description", "ok $(shell ls)"),
        ("description", "two\nlines"),
    ],
)
def test_set_values_are_validated_by_their_field(key, evil):
    with pytest.raises(SpecError):
        S.load_scene("ci", sets=[f"{key}={evil}"])


@pytest.mark.parametrize("evil", EVIL)
def test_template_variables_cannot_carry_commands(evil):
    with pytest.raises(RenderError):
        format_value(evil)
    ctx = deck_context(S.load_scene("ci"), "sink")
    with pytest.raises(RenderError):
        render_deck("sink", {**ctx, "scene_name": evil})


def test_rendered_decks_hold_no_shell_and_only_exact_numbers():
    for g in ("moon", "0.38g", 3.71):
        s = S.load_scene("ci", g_eff=g)
        for kind in ("bed", "sink"):
            text = render_scene(s, kind).text
            assert "shell" not in text
            assert f"gravity {s.g_eff_m_s2!r} vector" in text or kind == "bed"
    assert format_value(0.1 + 0.2) == "0.30000000000000004"  # exact, not rounded
    assert float(format_value(1 / 3)) == 1 / 3
