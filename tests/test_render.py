"""Deck rendering: golden decks, exact numbers, strict templates, no injection."""

from __future__ import annotations

import re

import pytest

from orchestrator import scene as S
from orchestrator.core.errors import RenderError
from orchestrator.checks.golden import golden_decks
from orchestrator.decks.render import format_value, render_deck, render_scene
from orchestrator.decks.variables import VAR_NAMES, deck_context

from helpers import ROOT


def test_committed_decks_match_the_templates():
    """decks/ holds every preset rendered; re-render and diff (run `make decks` after a change)."""
    decks = golden_decks()
    assert len(decks) >= 8
    for rel, text in decks.items():
        committed = ROOT / "decks" / rel
        assert committed.is_file(), f"{committed} missing: run `make decks`"
        assert committed.read_text() == text, (
            f"{committed} differs from the templates: run `make decks`"
        )


@pytest.mark.parametrize(
    "value, text",
    [
        (1e-6, "1e-06"),
        (0.1, "0.1"),
        (2 / 7, "0.2857142857142857"),
        (10, "10"),
        (True, "yes"),
        (1e7, "10000000.0"),
        (-0.0025, "-0.0025"),
    ],
)
def test_numbers_are_exact(value, text):
    assert format_value(value) == text
    if isinstance(value, float):
        assert float(format_value(value)) == value


@pytest.mark.parametrize("bad", ["a\nshell rm -rf /", "${x}", "$(v_x)", "a b", "x;y", "&", "'q'"])
def test_strings_that_are_not_plain_tokens_never_reach_a_deck(bad):
    with pytest.raises(RenderError, match="plain token"):
        format_value(bad)


def test_a_template_that_echoes_a_bad_string_fails(tmp_path):
    d = tmp_path / "lammps"
    d.mkdir()
    (d / "sink.in.j2").write_text("units si\nprint {{ evil }}\n")
    ctx = deck_context(S.load_scene("ci"), "sink")
    with pytest.raises(RenderError, match="plain token"):
        render_deck("sink", {**ctx, "evil": "x\nshell rm -rf ~"}, templates_dir=tmp_path)


def test_misspelt_variable_names_template_and_line(tmp_path):
    d = tmp_path / "lammps"
    d.mkdir()
    (d / "gravity.j2").write_text(
        "# gravity\nfix gravity all gravity {{ gravty_m_s2 }} vector 0 0 -1\n"
    )
    with pytest.raises(RenderError) as exc:
        render_scene(S.load_scene("ci"), "sink", templates_dir=tmp_path)
    msg = str(exc.value)
    assert "gravity.j2, line 2" in msg and "gravty_m_s2" in msg


def test_template_can_refuse(tmp_path):
    d = tmp_path / "lammps"
    d.mkdir()
    (d / "gravity.j2").write_text(
        "{% if g_eff_m_s2 > 20 %}{{ refuse('too strong for this block') }}{% endif %}\n"
    )
    render_scene(S.load_scene("ci"), "sink", templates_dir=tmp_path)
    with pytest.raises(RenderError, match="too strong for this block"):
        render_scene(S.load_scene("ci", g_eff="jupiter"), "sink", templates_dir=tmp_path)


def test_sink_deck_has_the_physics():
    s = S.load_scene("ci", g_eff="mars")
    text = render_scene(s, "sink").text
    assert "fix             gravity all gravity 3.71 vector 0 0 -1" in text
    assert re.search(
        r"pair_coeff\s+\* \* hertz/material 10000000.0 0.2 0.3 tangential mindlin "
        r"2093144.950287807 0.1 0.5 damping coeff_restitution",
        text,
    )
    assert "wall/gran/region granular hertz/material" in text and "region container" in text
    assert "fix             stop all halt" in text and "read_data       bed.data" in text
    bed = render_scene(s, "bed").text
    assert "write_data      bed.data" in bed and "gravity 9.80665" in bed  # settled at Earth's g


def test_every_variable_in_a_context_is_declared():
    s = S.load_scene("ci")
    for kind in ("bed", "sink"):
        assert set(deck_context(s, kind)) <= VAR_NAMES


def test_an_edited_user_template_is_rendered_again_in_the_same_process(tmp_path):
    """Compiled templates are cached per process; an edit to a template must still show, and the
    provenance of a cached render must still name every template with the file's checksum."""
    import hashlib

    (tmp_path / "lammps").mkdir()
    user = tmp_path / "lammps" / "contact.j2"
    scene = S.load_scene("ci")
    first = render_scene(scene, "sink", "lammps")
    user.write_text("# contact override one\n")
    one = render_scene(scene, "sink", "lammps", tmp_path)
    user.write_text("# contact override two, longer\n")
    two = render_scene(scene, "sink", "lammps", tmp_path)
    assert (
        "override one" in one.text and "override two" in two.text and "override one" not in two.text
    )
    used = {u.name: u for u in two.templates}
    assert used["lammps/contact.j2"].origin == "user"
    assert used["lammps/contact.j2"].sha256 == hashlib.sha256(user.read_bytes()).hexdigest()
    again = render_scene(scene, "sink", "lammps")
    assert again.text == first.text and [u.name for u in again.templates] == [
        u.name for u in first.templates
    ]
