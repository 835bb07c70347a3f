"""Exit codes of the command line: 0 ok, 1 failed, 2 invalid input (and nothing written)."""

from __future__ import annotations

import json

import pytest

from helpers import ROOT, sinkdem


def test_presets_lists_every_preset_with_its_cost():
    p = sinkdem("presets", "--json")
    assert p.returncode == 0, p.stderr
    rows = {r["preset"]: r for r in json.loads(p.stdout)}
    assert set(rows) >= {"paper", "standard", "quick", "ci"}
    assert (
        rows["paper"]["particles"]
        > 1.6e5
        > rows["standard"]["particles"]
        > rows["quick"]["particles"]
        > rows["ci"]["particles"]
    )
    assert (
        rows["ci"]["predicted_wall_s"]
        < rows["quick"]["predicted_wall_s"]
        < rows["standard"]["predicted_wall_s"]
    )


def test_estimate_campaign_counts_each_bed_once(tmp_path):
    """A campaign's estimate is the sum of its runs' sinks plus each distinct bed once, over the
    jobs."""
    from orchestrator.campaign.model import load_campaign
    from orchestrator.campaign.estimate import estimate_campaign, estimate_scene

    f = tmp_path / "c.toml"
    f.write_text(
        'name = "c"\nscene = "ci"\n[sweep]\nmode = "product"\ng_eff = ["moon", "earth", "mars"]\n'
        "seed = [1, 2]\n[executor]\njobs = 2\n"
    )
    c = load_campaign(f)
    one = [estimate_scene(r.scene) for r in c.runs]
    beds = {
        r.scene.seed: e.bed_wall_s for r, e in zip(c.runs, one)
    }  # ci beds settle at 1 g: one per seed
    want = sum(beds.values()) + sum(e.sink_wall_s for e in one)
    est = estimate_campaign([c.target(r) for r in c.runs], jobs=2, cores=2)
    assert (est.runs, est.beds) == (6, 2)
    assert est.one_core_s == pytest.approx(want)
    assert est.predicted_wall_s == pytest.approx(want / 2)
    assert estimate_campaign(
        [c.target(r) for r in c.runs], jobs=4, cores=2
    ).predicted_wall_s == pytest.approx(want / 2)
    p = sinkdem("estimate", str(f), "--json")
    assert p.returncode == 0, p.stderr
    assert json.loads(p.stdout)["beds"] == 2


def test_estimate_prices_the_ranks_it_is_given():
    """`--np N` prices N MPI ranks per run by the measured speed-up (data/throughput.json): for a
    scene beside the one-core figure, for a campaign in place of its executor.np."""
    from orchestrator.campaign.estimate import mpi_speedup

    p = sinkdem("estimate", "ci", "--np", "2", "--json")
    assert p.returncode == 0, p.stderr
    e = json.loads(p.stdout)
    assert e["np_ranks"] == 2 and e["predicted_wall_np_s"] == pytest.approx(
        e["predicted_wall_s"] / mpi_speedup(2)
    )
    assert mpi_speedup(2) > 1.0
    walls = {}
    for n in ("1", "2"):
        p = sinkdem("estimate", ROOT / "examples" / "paper_full_gaps.toml", "--np", n, "--json")
        assert p.returncode == 0, p.stderr
        walls[n] = json.loads(p.stdout)["predicted_wall_s"]
    assert walls["1"] / walls["2"] == pytest.approx(mpi_speedup(2))
    p = sinkdem("estimate", "ci", "--np", "0")
    assert p.returncode == 2 and "--np = 0" in p.stderr


def test_predict_paper_numbers():
    p = sinkdem("predict", "--alpha", "0.415", "--lambda", "0.15", "--mass", "0.023")
    assert p.returncode == 0
    assert "z_sink 0.1509 m" in p.stdout  # the root of Eq. 7; the paper rounds it to 0.15 m


def test_predict_infinite_penetration_exits_1():
    p = sinkdem("predict", "--alpha", "0.1", "--lambda", "0.15", "--mass", "0.023", "--json")
    assert p.returncode == 1
    assert json.loads(p.stdout)["status"] == "infinite_penetration"


@pytest.mark.parametrize(
    "args, fragment",
    [
        (["run", "ci", "--set", "material.restitution=2"], "material.restitution"),
        (["run", "ci", "--g-eff", "krypton"], "krypton"),
        (["run", "nosuchscene"], "not a preset"),
        (["render", "ci", "--set", "name=x;shell"], "not a valid name"),
        (["run", "ci", "--set", "foo.bar=1"], "unknown key"),
        (
            ["fit", "missing.csv", "--g-eff", "earth", "--mass", "1", "--lambda", "1"],
            "no such file",
        ),
        (["parse-log", "missing.log"], "no such file"),
        (["run"], "required"),
    ],
)
def test_invalid_input_exits_2_and_writes_nothing(args, fragment, tmp_path):
    p = (
        sinkdem(*args, "-o", tmp_path / "out")
        if args[0] in ("run", "render") and len(args) > 1
        else sinkdem(*args, cwd=tmp_path)
    )
    assert p.returncode == 2, (p.returncode, p.stderr)
    assert fragment in p.stderr
    assert not (tmp_path / "out").exists()
    assert [x for x in tmp_path.iterdir()] == []


def test_render_writes_decks(tmp_path):
    p = sinkdem("render", "ci", "-o", tmp_path, "--g-eff", "moon")
    assert p.returncode == 0, p.stderr
    assert "gravity 1.62 vector" in (tmp_path / "sink.in").read_text()


@pytest.mark.engine
def test_engine_failure_exits_1_with_the_engine_error(tmp_path):
    """A deck the engine rejects: status failed, the engine's ERROR line quoted, exit 1."""
    tdir = tmp_path / "tpl" / "lammps"
    tdir.mkdir(parents=True)
    (tdir / "gravity.j2").write_text(
        "fix gravity all gravity {{ gravity_m_s2 }} vector 0 0 -1 bogus_keyword\n"
    )
    p = sinkdem(
        "run",
        "ci",
        "--templates",
        tmp_path / "tpl",
        "--json",
        "--no-progress",
        "-o",
        tmp_path / "run",
    )
    assert p.returncode == 1
    r = json.loads(p.stdout)
    assert r["status"] == "failed" and r["error"].startswith("ERROR")
    assert (tmp_path / "run" / "result.json").is_file()
