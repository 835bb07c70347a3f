"""One bed, both engines (scene.bed_from, `--bed-from`): a bed packed by LAMMPS is the bed of a
LIGGGHTS sink and the reverse, read back from the sinking engine itself, and the bed's origin is
part of the run id only when it is set."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from orchestrator import scene as S
from orchestrator.readers.datafile import read_atoms

from helpers import ROOT, sinkdem

# a tiny ci bed: 240 beads, the intruder (R = 3r) comes to rest well above the floor
TINY = ["container.radius_m=0.02", "container.bed_depth_m=0.02"]
START_DATA = "sink_start.data"


def _args(*sets):
    return [a for s in (*TINY, *sets) for a in ("--set", s)]


def _start_dump_templates(root: Path, backend: str) -> Path:
    """A user template folder whose sink deck is the shipped one with `write_data sink_start.data`
    before the re-equilibration: the bed as the sinking engine holds it before its first step."""
    shipped = (ROOT / "templates" / backend / "sink.in.j2").read_text()
    anchor = "# ---- re-equilibrate the bed at g_eff\n"
    assert shipped.count(anchor) == 1
    (root / backend).mkdir(parents=True)
    (root / backend / "sink.in.j2").write_text(
        shipped.replace(anchor, f"write_data      {START_DATA}\n" + anchor)
    )
    return root


@pytest.mark.engine
@pytest.mark.liggghts
@pytest.mark.parametrize("packer,sinker", [("lammps", "liggghts"), ("liggghts", "lammps")])
def test_a_bed_packed_by_one_engine_is_the_bed_of_a_sink_on_the_other(packer, sinker, tmp_path):
    if sinker == "liggghts" or packer == "liggghts":
        from test_liggghts import require_liggghts

        require_liggghts()
    tdir = _start_dump_templates(tmp_path / "templates", sinker)
    p = sinkdem(
        "run",
        "ci",
        *_args(),
        "--backend",
        sinker,
        "--bed-from",
        packer,
        "--templates",
        tdir,
        "--json",
        "--no-progress",
        "-o",
        tmp_path / "run",
    )
    assert p.returncode == 0, p.stderr + p.stdout
    r = json.loads(p.stdout)
    scene = S.load_scene("ci", sets=TINY)
    own = S.Target.of(scene, packer)  # the bed the scene packs on the packing engine
    assert r["status"] == "ok" and r["backend"] == sinker, r
    assert r["bed_origin"] == {
        "asked": packer,
        "backend": packer,
        "bed_key": own.bed_key,
        "folder": None,
    }
    assert r["bed_key"] == own.bed_key and r["bed_key"] != S.Target.of(scene, sinker).bed_key
    # the run id: that of the scene with bed_from, not that of the sinker's own bed
    with_origin = S.Target.of(S.load_scene("ci", sets=[*TINY, f"bed_from={packer}"]), sinker, tdir)
    assert r["spec_hash"] == with_origin.spec_hash != S.Target.of(scene, sinker, tdir).spec_hash
    # the bed as packed (the packing engine's write_data) and as the sinking engine read it
    packed = read_atoms(Path(os.environ["SINKDEM_CACHE"]) / "beds" / own.bed_key / "bed.data")
    read = read_atoms(tmp_path / "run" / START_DATA)
    n = S.Target.of(scene, sinker).derived.bead_count
    assert len(packed.id) == len(read.id) == n == r["bead_count"] and r["particles"] == n + 1
    a, b = np.argsort(packed.id), np.argsort(read.id)
    assert np.array_equal(packed.id[a], read.id[b]) and np.all(read.type == 1)
    assert np.abs(packed.xyz_m[a] - read.xyz_m[b]).max() < 1e-9
    assert np.allclose(read.diameter_m, 2 * scene.bead.radius_m, rtol=1e-12)
    assert np.allclose(read.density_kg_m3, scene.bead.density_kg_m3, rtol=1e-12)
    assert f"packed by {packer}" in (tmp_path / "run" / "bed.data").read_text().splitlines()[0]


def test_the_origin_enters_the_run_id_only_when_set():
    """No bed_from, or one that names the run's own bed: the id and bed key of before; another
    engine's bed: a new id whose bed key is that engine's."""
    base = S.load_scene("ci")
    for backend, other in (("lammps", "liggghts"), ("liggghts", "lammps")):
        plain = S.Target.of(base, backend)
        own = S.Target.of(S.load_scene("ci", sets=[f"bed_from={backend}"]), backend)
        assert (
            own.bed_origin is None
            and own.spec_hash == plain.spec_hash
            and own.bed_key == plain.bed_key
        )
        cross = S.Target.of(S.load_scene("ci", sets=[f"bed_from={other}"]), backend)
        assert cross.spec_hash != plain.spec_hash
        assert cross.bed_key == S.Target.of(base, other).bed_key == cross.bed_origin.bed_key
        assert cross.bed_packer.backend == other and cross.bed_packer.bed_key == cross.bed_key
        by_key = S.Target.of(S.load_scene("ci", sets=[f"bed_from={cross.bed_key}"]), backend)
        assert by_key.spec_hash == cross.spec_hash and by_key.bed_packer is None
    assert "bed_from" not in S.scene_dict(base)


def test_a_bed_folder_and_a_run_folder_name_the_same_bed(tmp_path):
    """The same bed named by backend, by bed folder (bed.json) or by run folder (spec.json) gives
    the same run id; a run folder that itself sank on another bed names that bed."""
    key = S.Target.of(S.load_scene("ci"), "lammps").bed_key
    bed = tmp_path / "beds" / key
    bed.mkdir(parents=True)
    (bed / "bed.data").write_text("")
    (bed / "bed.json").write_text(json.dumps({"key": key, "backend": "lammps"}))
    run = tmp_path / "run"
    run.mkdir()
    (run / "bed.data").write_text("")
    (run / "spec.json").write_text(
        json.dumps(
            {
                "bed_key": "0123456789abcdef",
                "provenance": {"backend": "liggghts"},
                "bed_origin": {"bed_key": key, "backend": "lammps"},
            }
        )
    )
    ids = {
        S.Target.of(S.load_scene("ci", bed_from=b), "liggghts").spec_hash
        for b in ("lammps", bed, run)
    }
    assert len(ids) == 1
    assert (
        S.Target.of(S.load_scene("ci", bed_from=str(run)), "liggghts").bed_origin.folder
        == run.resolve()
    )


def test_a_bed_from_that_is_no_bed_exits_2_and_writes_nothing(tmp_path):
    for value in ("gromacs", "0123456789abcdeg", str(tmp_path)):
        p = sinkdem("run", "ci", "--bed-from", value, "-o", tmp_path / "run")
        assert p.returncode == 2 and "bed_from" in p.stderr and "valid:" in p.stderr, p.stderr
        assert not (tmp_path / "run").exists()
    p = sinkdem(
        "run", "ci", "--bed-from", "0123456789abcdef", "-o", tmp_path / "run"
    )  # not in the cache
    assert p.returncode == 2 and "no bed of that key" in p.stderr, p.stderr
    assert not (tmp_path / "run").exists()


def test_a_bed_of_another_scene_is_refused(tmp_path):
    """A LAMMPS bed of the tiny scene as the bed of the ci scene: too few beads, exit 2."""
    p = sinkdem("run", "ci", *_args(), "--json", "--no-progress", "-o", tmp_path / "tiny")
    assert p.returncode == 0, p.stderr
    p = sinkdem(
        "run",
        "ci",
        "--backend",
        "liggghts",
        "--bed-from",
        tmp_path / "tiny",
        "-o",
        tmp_path / "run",
    )
    assert p.returncode == 2, p.stderr
    n = S.Target.of(S.load_scene("ci"), "liggghts").derived.bead_count
    assert f"240 beads, the scene makes {n}" in p.stderr and not (tmp_path / "run").exists()


def test_a_campaign_takes_bed_from_in_its_sweep():
    """`bed_from` as a sweep axis: the runs on the other engine's bed are packed by that engine."""
    from orchestrator.campaign.claim import beds_needed
    from orchestrator.campaign.model import load_campaign

    c = load_campaign(
        {
            "name": "x",
            "scene": "ci",
            "backend": "liggghts",
            "sweep": {
                "mode": "zip",
                "bed_from": ["lammps", "liggghts"],
                "g_eff": ["earth", "earth"],
            },
        }
    )
    on_lammps, own = c.runs
    assert own.run_id == S.Target.of(S.load_scene("ci"), "liggghts").spec_hash
    assert on_lammps.run_id != own.run_id
    beds = beds_needed(c, c.runs)
    assert {k: t.backend for k, t in beds.items()} == {
        S.Target.of(S.load_scene("ci"), "lammps").bed_key: "lammps",
        S.Target.of(S.load_scene("ci"), "liggghts").bed_key: "liggghts",
    }
    assert [r["bed_key"] for r in c.to_dict()["runs"]] == list(beds)


def test_the_engine_campaigns_share_their_beds():
    """examples/paper_full_engines*.toml (issue 26, item 4): the LAMMPS runs with the paper's law
    are the study's own runs; every run on the study's bed names it (LAMMPS by its own bed, LIGGGHTS
    by key), and LAMMPS's run on LIGGGHTS's bed names the bed LIGGGHTS's own-bed run packs. A
    changed bed deck template changes these keys: the files must follow."""
    from orchestrator.campaign.model import load_campaign

    camp = {
        n: load_campaign(ROOT / "examples" / f"{n}.toml")
        for n in (
            "paper_full",
            "paper_full_engines",
            "paper_full_engines_liggghts",
            "paper_full_liggghts_nodamp",
        )
    }
    study, lmp, lig, nodamp = camp.values()

    def keys(c, runs):
        return [c.target(r).bed_key for r in runs]

    assert [r.run_id for r in lmp.runs[:2]] == [
        study.runs[0].run_id,
        study.runs[2].run_id,
    ]  # 1 g, Mars
    assert [r.sweep["g_eff"] for r in study.runs[:3]] == ["earth", "moon", "mars"]
    study_bed = keys(study, study.runs[:1])[0]
    assert (
        keys(lmp, lmp.runs[:4])
        == keys(lig, lig.runs[:2]) + keys(lig, lig.runs[:2])
        == [study_bed] * 4
    )
    assert [lmp.target(r).bed_origin for r in lmp.runs[:4]] == [None] * 4
    assert [lig.target(r).bed_packer for r in lig.runs[:2]] == [
        None
    ] * 2  # named by key: the cached bed
    own = lig.target(lig.runs[2])
    assert own.bed_origin is None and lig.runs[2].run_id == nodamp.runs[0].run_id
    assert (
        lmp.target(lmp.runs[4]).bed_key == own.bed_key
        and lmp.target(lmp.runs[4]).bed_packer is None
    )
    assert [r.scene.material.tangential_law for r in lmp.runs] == [
        "paper",
        "paper",
        "liggghts",
        "liggghts",
        "paper",
    ]
