"""Editable templates: a user folder overrides one block, safely, and the run records it."""

from __future__ import annotations

import difflib
import json

import pytest
from jinja2 import meta

from orchestrator import scene as S
from orchestrator.decks.render import environment, list_templates, render_scene, shipped_dir
from orchestrator.decks.variables import VAR_NAMES, templates_doc

from helpers import ROOT, sinkdem

HOOKE = (
    "hooke 1000.0 {{ restitution }} tangential linear_history 285.7 {{ gammat_over_gamman }} "
    "{{ friction }} damping coeff_restitution\n"
)


def _user_dir(tmp_path):
    d = tmp_path / "tpl" / "lammps"
    d.mkdir(parents=True)
    (d / "contact_model.j2").write_text(HOOKE)
    return tmp_path / "tpl"


def test_docs_templates_md_is_generated_from_the_code():
    assert (ROOT / "docs" / "templates.md").read_text() == templates_doc(), "run `make docs`"


def test_every_variable_a_shipped_template_uses_is_declared_and_documented():
    env, _ = environment()
    doc = (ROOT / "docs" / "templates.md").read_text()
    used = set()
    for p in shipped_dir().rglob("*.j2"):
        used |= meta.find_undeclared_variables(env.parse(p.read_text()))
    used -= set(env.globals)
    assert used, "no variables found: the scan is broken"
    assert used <= VAR_NAMES, sorted(used - VAR_NAMES)
    for name in used:
        assert f"`{name}`" in doc


def test_templates_list_shows_origin_and_variables(tmp_path):
    rows = {r["name"]: r for r in list_templates(_user_dir(tmp_path))}
    assert rows["lammps/contact_model.j2"]["origin"] == "user"
    assert rows["lammps/walls.j2"]["origin"] == "shipped"
    assert "friction" in rows["lammps/contact_model.j2"]["variables"]
    p = sinkdem("templates", "list", "--templates", tmp_path / "tpl", "--json")
    assert p.returncode == 0 and any(r["origin"] == "user" for r in json.loads(p.stdout))


def test_templates_copy(tmp_path):
    p = sinkdem("templates", "copy", "lammps/stop.j2", tmp_path)
    assert p.returncode == 0
    assert (tmp_path / "lammps" / "stop.j2").read_text() == (
        shipped_dir() / "lammps" / "stop.j2"
    ).read_text()
    again = sinkdem("templates", "copy", "lammps/stop.j2", tmp_path)
    assert again.returncode == 2 and "not overwritten" in again.stderr
    assert sinkdem("templates", "copy", "lammps/nope.j2", tmp_path).returncode == 2


def test_overriding_the_contact_block_changes_the_deck_there_and_nowhere_else(tmp_path):
    scene = S.load_scene("ci")
    tdir = _user_dir(tmp_path)
    for kind in ("bed", "sink"):
        a = render_scene(scene, kind).text.splitlines()
        b = render_scene(scene, kind, templates_dir=tdir).text.splitlines()
        changed = [
            ln
            for ln in difflib.unified_diff(a, b, lineterm="", n=0)
            if ln[:1] in "+-" and not ln.startswith(("+++", "---"))
        ]
        assert changed, "the override had no effect"
        assert len(a) == len(b)
        for ln in changed:  # only the lines that carry the contact model (and the header's hashes,
            # which identify the templates a deck was made from)
            assert (
                "pair_coeff" in ln or "wall/gran/region" in ln or ln[1:].startswith("# sinkdem")
            ), ln
        assert sum(1 for ln in changed if ln[1:].startswith("# sinkdem")) == 2
        assert any("hooke 1000.0 0.2" in ln for ln in changed if ln.startswith("+"))


def test_misspelt_variable_in_a_user_template_exits_2_naming_template_and_line(tmp_path):
    d = tmp_path / "tpl" / "lammps"
    d.mkdir(parents=True)
    (d / "walls.j2").write_text(
        "# walls\n\nregion container cylinder z 0 0 {{ container_radius }} 0 1 side in\n"
    )
    p = sinkdem("render", "ci", "--templates", tmp_path / "tpl")
    assert p.returncode == 2
    assert "walls.j2, line 3" in p.stderr and "container_radius" in p.stderr


@pytest.mark.engine
def test_a_run_with_the_hooke_override_works_and_records_its_templates(tmp_path):
    tdir = _user_dir(tmp_path)
    p = sinkdem(
        "run",
        "ci",
        "--g-eff",
        "jupiter",
        "--templates",
        tdir,
        "--json",
        "--no-progress",
        "-o",
        tmp_path / "run",
    )
    assert p.returncode == 0, p.stderr
    r = json.loads(p.stdout)
    assert r["status"] == "ok" and r["z_sink_m"] > 0
    spec = json.loads((tmp_path / "run" / "spec.json").read_text())
    origin = {t["name"]: t for t in spec["templates"]}
    assert origin["lammps/contact_model.j2"]["origin"] == "user"
    assert origin["lammps/contact_model.j2"]["path"].startswith(str(tdir))
    assert len(origin["lammps/contact_model.j2"]["sha256"]) == 64
    assert origin["lammps/walls.j2"]["origin"] == "shipped"
    assert spec["templates_mixed"] is True
    assert "hooke 1000.0" in (tmp_path / "run" / "sink.in").read_text()


def test_user_templates_change_run_ids_and_bed_keys(tmp_path):
    """A bed packed with other templates is never reused, nor a finished run's id."""
    scene = S.load_scene("ci")
    tdir = _user_dir(tmp_path)
    assert S.bed_key(scene, "lammps", tdir) != S.bed_key(scene, "lammps")
    assert S.spec_hash(scene, "lammps", tdir) != S.spec_hash(scene, "lammps")
    f = tmp_path / "scene.toml"
    f.write_text('base = "ci"\nname = "hooke"\ntemplates = "tpl"\n')  # relative to the scene file
    s2 = S.load_scene(f)
    assert s2.templates == str(tdir.resolve())
    assert S.bed_key(s2, "lammps") == S.bed_key(scene, "lammps", tdir)
    assert "hooke 1000.0" in render_scene(s2, "sink").text


def test_docs_result_md_is_generated_from_the_result_schema():
    from orchestrator.run.result import schema_doc

    assert (ROOT / "docs" / "result.md").read_text() == schema_doc(), "run `make docs`"
