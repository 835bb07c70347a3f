"""A corpus of broken scene and campaign files: each gives exit code 2 and one message naming
the key path, the value and the valid range, and writes nothing."""

from __future__ import annotations

from pathlib import Path

import pytest

from orchestrator.cli.main import main

CORPUS = Path(__file__).parent / "bad_inputs"

# file -> fragments the one-line message must contain (key path, value, valid range)
EXPECT = {
    "scene_wrong_type_radius.toml": ["bead.radius_m", "'big'", "valid: > 1e-05 and <= 0.05"],
    "scene_negative_radius.toml": ["intruder.radius_m", "-0.01", "valid: > 1e-05 and <= 1"],
    "scene_zero_bead_radius.toml": ["bead.radius_m", "0.0", "valid: > 1e-05"],
    "scene_zero_density.toml": ["bead.density_kg_m3", "= 0", "valid: > 0.1"],
    "scene_restitution_above_1.toml": ["material.restitution", "1.2", "valid: > 0 and <= 1"],
    "scene_restitution_zero.toml": ["material.restitution", "0.0", "valid: > 0 and <= 1"],
    "scene_friction_negative.toml": ["material.friction", "-0.5", "valid: >= 0"],
    "scene_poisson_half.toml": ["material.poisson_ratio", "0.5", "valid: >= 0 and < 0.5"],
    "scene_young_negative.toml": ["material.youngs_modulus_Pa", "-10000000.0", "valid: >= 100"],
    "scene_unknown_key.toml": ["colour", "unknown key", "valid keys here", "intruder"],
    "scene_unknown_nested_key.toml": ["intruder.mass_kg", "unknown key", "radius_m, density_kg_m3"],
    "scene_unknown_table.toml": ["lighting", "unknown key", "valid keys here"],
    "scene_unknown_body.toml": ["g_eff", "'krypton'", "valid: 0.0001 to 250 m/s2", "jupiter"],
    "scene_gravity_too_big.toml": ["g_eff", "10000.0", "valid: 0.0001 to 250 m/s2"],
    "scene_gravity_negative.toml": ["g_eff", "-9.81", "valid: 0.0001 to 250 m/s2"],
    "scene_gravity_bool.toml": ["g_eff", "True", "valid: 0.0001 to 250 m/s2"],
    "scene_timestep_unstable.toml": [
        "timestep",
        "0.5 of the Rayleigh time",
        "valid: <= 0.35",
        "5.66654e-06 s",
    ],
    "scene_timestep_negative.toml": ["numerics.timestep_s", "-1e-06", "valid: > 0"],
    "scene_container_narrower_than_intruder.toml": [
        "container.radius_m",
        "0.005",
        "too narrow",
        "valid: container.radius_m >= ",
    ],
    "scene_bed_too_shallow.toml": [
        "container.bed_depth_m",
        "0.001",
        "valid: container.bed_depth_m >= 0.01",
    ],
    "scene_packing_impossible.toml": [
        "container.packing_fraction",
        "0.8",
        "valid: >= 0.3 and <= 0.74",
    ],
    "scene_release_overlapping.toml": ["intruder.release_gap_m", "-0.002", "valid: >= 0"],
    "scene_seed_zero.toml": ["seed", "= 0", "valid: >= 1"],
    "scene_seed_float.toml": ["seed", "2.5", "valid: >= 1"],
    "scene_bad_enum.toml": ["settle.gravity", "'mars'", "valid: one of 'earth', 'g_eff'"],
    "scene_unknown_base.toml": [
        "base",
        "'galaxy'",
        "valid: ci, paper, paper-fast, quick, standard",
    ],
    "scene_name_injection.toml": [
        "name",
        "shell rm -rf",
        "not a valid name",
        "valid: 1-64 characters",
    ],
    "scene_label_variable.toml": ["label", "${HOME}", "valid: 1-64 characters"],
    "scene_description_subst.toml": [
        "description",
        "$(touch /tmp/pwned)",
        "one line of plain text",
    ],
    "scene_toml_syntax.toml": ["scene_toml_syntax.toml", "TOML syntax error", "line 2"],
    "scene_not_utf8.toml": ["scene_not_utf8.toml", "not a UTF-8 text file"],
    "scene_pi_floor_without_target.toml": ["numerics.Pi_target", "required", "valid: a number > 1"],
    "scene_too_many_beads.toml": ["1843200000 beads", "valid: 10 to 5e7 beads"],
    "campaign_empty_sweep.toml": ["sweep.g_eff", "[]", "empty sweep", "valid: a non-empty list"],
    "campaign_no_sweep.toml": ["sweep", "no sweep axes", "valid: at least one axis"],
    "campaign_unknown_body.toml": ["sweep.g_eff[1]", "'vulcan'", "valid: 0.0001 to 250 m/s2"],
    "campaign_zip_lengths.toml": ["sweep", "differ in length", "valid: axes of equal length"],
    "campaign_bad_mode.toml": ["sweep.mode", "'cartesian'", "valid: product, zip"],
    "campaign_unknown_key.toml": ["executer", "unknown campaign key", "valid keys"],
    "campaign_bad_scene.toml": ["scene", "'nowhere.toml'", "valid: a preset"],
    "campaign_bad_field_value.toml": ["material.friction", "-1.0", "valid: >= 0 and <= 10"],
    "campaign_bad_set.toml": ["intruder.density_kg_m3", "'heavy'", "valid: > 0.1"],
    "campaign_jobs_zero.toml": ["executor.jobs", "= 0", "valid: an integer from 1 to 4096"],
    "campaign_bad_executor.toml": ["executor.kind", "'slurm'", "valid: local, parsl"],
    "campaign_name_injection.toml": ["name", "'c;shell'", "valid: 1-64 characters"],
    "campaign_toml_syntax.toml": ["campaign_toml_syntax.toml", "TOML syntax error", "line 2"],
    "campaign_sweep_not_list.toml": ["sweep.seed", "= 3", "valid: a non-empty list"],
    "campaign_duplicate_runs.toml": ["sweep", "identical to run 1", "valid: distinct runs"],
}


def test_corpus_is_complete():
    files = {p.name for p in CORPUS.glob("*.toml")}
    assert files == set(EXPECT)
    assert len(files) >= 30


def _cli(args, tmp_path, monkeypatch, capsys):
    """The console entry point in-process (the same code path as the `sinkdem` script)."""
    monkeypatch.chdir(tmp_path)
    code = main([str(a) for a in args])
    return code, capsys.readouterr().err


@pytest.mark.parametrize("name", sorted(EXPECT))
def test_bad_file_exits_2_with_one_clear_message_and_writes_nothing(
    name, tmp_path, monkeypatch, capsys
):
    cmd = "campaign" if name.startswith("campaign_") else "run"
    code, err = _cli([cmd, CORPUS / name, "-o", tmp_path / "out"], tmp_path, monkeypatch, capsys)
    assert code == 2, (code, err)
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    for frag in EXPECT[name]:
        assert frag in lines[0], f"{frag!r} not in {lines[0]!r}"
    assert list(tmp_path.iterdir()) == [], "something was written"


@pytest.mark.parametrize("cmd", ["run", "campaign"])
def test_missing_file_exits_2(cmd, tmp_path, monkeypatch, capsys):
    code, err = _cli([cmd, tmp_path / "nope.toml"], tmp_path, monkeypatch, capsys)
    assert code == 2 and "does not exist" in err
    assert list(tmp_path.iterdir()) == []
