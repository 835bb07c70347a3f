"""`sinkdem bed SCENE` (the bed of a scene alone) and `sinkdem campaign --beds-only` (every bed of a
campaign, no sink), on the ci preset's beds (748 beads), with the real engine."""

from __future__ import annotations

import json

import pytest

from helpers import sinkdem
from orchestrator import scene as S

pytestmark = pytest.mark.engine


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("bed-cli") / "beds"


def test_sinkdem_bed_packs_prints_and_then_finds_it_in_the_cache(cache):
    first = sinkdem("bed", "ci", "--bed-cache", cache, "--no-progress")
    assert first.returncode == 0, first.stderr
    key = S.bed_key(S.load_scene("ci"))
    meta = json.loads((cache / key / "bed.json").read_text())
    out = first.stdout
    assert f"bed           {key} (packed: " in out
    assert f"centres       {meta['packing_fraction_centres']:.4f}  (of record)" in out
    assert f"volume        {meta['packing_fraction_volume']:.4f}" in out
    assert f"steps         {meta['settle_steps']} " in out
    assert f"wall          {meta['wall_s']:.1f} s" in out
    again = sinkdem("bed", "ci", "--bed-cache", cache, "--json")
    assert again.returncode == 0, again.stderr
    doc = json.loads(again.stdout)
    assert doc["key"] == key and doc["reused"] is True
    assert doc["packing_fraction_centres"] == meta["packing_fraction_centres"]
    assert doc["packing_fraction_volume"] == meta["packing_fraction_volume"]
    assert doc["settle_steps"] == meta["settle_steps"] and doc["wall_s"] == meta["wall_s"]
    assert doc["bead_count"] == S.Target.of(S.load_scene("ci")).derived.bead_count
    assert "found in the bed cache" in sinkdem("bed", "ci", "--bed-cache", cache).stdout


def test_campaign_beds_only_packs_every_bed_and_runs_no_sink(cache, tmp_path):
    """Two seeds x two gravities: two beds (the bed settles at Earth's g whatever g_eff); seed 1's
    is the one the first test packed (found in the shared cache), seed 2's is packed; no run
    folder."""
    f = tmp_path / "c.toml"
    f.write_text(
        'name = "beds-only"\nscene = "ci"\n[sweep]\nmode = "product"\n'
        'g_eff = ["earth", "moon"]\nseed = [1, 2]\n'
    )
    cdir = tmp_path / "out"
    env = {**__import__("os").environ, "SINKDEM_CACHE": str(cache.parent)}
    proc = sinkdem("campaign", f, "-o", cdir, "--beds-only", "--no-progress", "--json", env=env)
    assert proc.returncode == 0, proc.stderr
    beds = json.loads(proc.stdout)["beds"]
    keys = {S.bed_key(S.load_scene("ci", seed=s)) for s in (1, 2)}
    assert {b["key"] for b in beds} == keys and len(beds) == 2
    assert sorted(b["reused"] for b in beds) == [False, True]
    assert all((cache / k / "bed.json").exists() for k in keys)
    assert not (cdir / "runs").exists() or not any((cdir / "runs").iterdir())
    assert all(b["packing_fraction_volume"] > 0.5 and b["settle_steps"] > 0 for b in beds)
    text = sinkdem("campaign", f, "-o", cdir, "--beds-only", "--no-progress", env=env)
    assert text.returncode == 0 and text.stdout.count("reused") == 2, text.stdout


def test_sinkdem_bed_takes_runs_options_and_refuses_bad_ones(cache, tmp_path):
    """--seed and --set reach the bed key (seed 2's bed, packed by the campaign above, is found);
    invalid input exits 2 and writes nothing."""
    key = S.bed_key(S.load_scene("ci", seed=2))
    for opts in (["--seed", "2"], ["--set", "seed=2"]):
        doc = json.loads(
            sinkdem(
                "bed",
                "ci",
                *opts,
                "--np",
                "1",
                "--backend",
                "lammps",
                "--bed-cache",
                cache,
                "--json",
                check=True,
            ).stdout
        )
        assert doc["key"] == key and doc["reused"] is True
    bad = sinkdem("bed", "ci", "--np", "0", "--bed-cache", tmp_path)
    assert bad.returncode == 2 and "--np" in bad.stderr and not list(tmp_path.iterdir())
    bad = sinkdem("bed", "ci", "--set", "settle.friction=-1", "--bed-cache", tmp_path)
    assert bad.returncode == 2 and "settle.friction" in bad.stderr and not list(tmp_path.iterdir())
    bad = sinkdem("bed", "ci", "--restart-steps", "-3", "--bed-cache", tmp_path)
    assert bad.returncode == 2 and "--restart-steps" in bad.stderr and not list(tmp_path.iterdir())
