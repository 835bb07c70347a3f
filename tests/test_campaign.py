"""Campaigns: the format, the run matrix, a real run with results and report, resume after
SIGKILL, two processes on one folder, and the Parsl executor on loopback."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from pathlib import Path

import pandas as pd
import pytest

from orchestrator import scene as S
from orchestrator.campaign.model import campaign_status, load_campaign
from orchestrator.core.errors import SpecError

from helpers import ROOT, SINKDEM, sinkdem

# high gravities keep the real runs short (t_sink ~ g^-1/2)
FAST = ["jupiter", "2g", "neptune"]


def write_campaign(path: Path, g_values, seeds=(1,), extra="") -> Path:
    gs = ", ".join(f'"{g}"' for g in g_values)
    path.write_text(
        f'name = "t"\nscene = "ci"\n{extra}\n[sweep]\ng_eff = [{gs}]\nseed = {list(seeds)}\n'
    )
    return path


def test_paper_study_example_is_the_papers_study():
    c = load_campaign(ROOT / "examples" / "paper_study.toml")
    gs = sorted({r.scene.g_eff_m_s2 for r in c.runs})
    assert (
        len(gs) >= 7 and gs[0] < 0.01 and gs[-1] == pytest.approx(24.79)
    )  # an asteroid to Jupiter
    assert {r.scene.seed for r in c.runs} == {1, 2, 3}
    assert len(c.runs) == len(gs) * 3
    assert len({r.run_id for r in c.runs}) == len(c.runs)


def test_run_ids_are_spec_hashes_and_zip_mode(tmp_path):
    f = tmp_path / "z.toml"
    f.write_text(
        'name = "z"\nscene = "ci"\n[set]\n"intruder.density_kg_m3" = 200.0\n'
        '[sweep]\nmode = "zip"\ng_eff = ["moon", 3.71, "2g"]\nseed = [1, 2, 3]\n'
    )
    c = load_campaign(f)
    assert [(r.sweep["g_eff"], r.sweep["seed"]) for r in c.runs] == [
        ("moon", 1),
        (3.71, 2),
        ("2g", 3),
    ]
    for r in c.runs:
        assert r.run_id == S.spec_hash(r.scene, "lammps")
        assert r.scene.intruder.density_kg_m3 == 200.0
    prod = load_campaign(write_campaign(tmp_path / "p.toml", ["moon", "mars"], (1, 2, 3)))
    assert len(prod.runs) == 6
    # a sweep over any scene field
    f.write_text('name = "f"\nscene = "ci"\n[sweep]\n"material.friction" = [0.3, 0.5]\n')
    assert [r.scene.material.friction for r in load_campaign(f).runs] == [0.3, 0.5]


@pytest.mark.parametrize(
    "body, fragment",
    [
        ('scene = "ci"\n[sweep]\ng_eff = []\n', "empty sweep"),
        ('scene = "ci"\n[sweep]\ng_eff = ["vulcan"]\n', "vulcan"),
        (
            'scene = "ci"\n[sweep]\nmode = "zip"\ng_eff = ["moon"]\nseed = [1, 2]\n',
            "differ in length",
        ),
        ('scene = "nope"\n[sweep]\nseed = [1]\n', "not a preset"),
        ('scene = "ci"\nexecuter = 1\n[sweep]\nseed = [1]\n', "unknown campaign key"),
        ('scene = "ci"\n[sweep]\n"material.restitution" = [0.5, 1.5]\n', "material.restitution"),
        ('scene = "ci"\n[executor]\njobs = 0\n[sweep]\nseed = [1]\n', "executor.jobs"),
        ('scene = "ci"\n', "no sweep axes"),
    ],
)
def test_bad_campaigns(tmp_path, body, fragment):
    f = tmp_path / "bad.toml"
    f.write_text(body)
    with pytest.raises(SpecError, match=fragment):
        load_campaign(f)


@pytest.mark.engine
def test_small_campaign_results_report_and_resume(tmp_path):
    camp = write_campaign(tmp_path / "c.toml", FAST[:2])
    out = tmp_path / "out"
    p = sinkdem("campaign", camp, "-o", out, "--jobs", "2", "--no-progress", timeout=600)
    assert p.returncode == 0, p.stderr + p.stdout
    for name in (
        "campaign.json",
        "results.csv",
        "results.parquet",
        "summary.json",
        "report.md",
        "figures/fig_dynamics.png",
        "figures/fig_scaling.png",
    ):
        assert (out / name).is_file(), name
    df = pd.read_csv(out / "results.csv")
    assert len(df) == 2 and set(df["status"]) == {"ok"}
    assert {
        "sweep.g_eff",
        "sweep.seed",
        "run_id",
        "z_sink_m",
        "t_sink_s",
        "kappa_N_m",
        "effective_contact.kt_over_kn",
    } <= set(df.columns)
    assert pd.read_parquet(out / "results.parquet")["run_id"].tolist() == df["run_id"].tolist()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status_counts"] == {"ok": 2}
    assert "bed reuse" in (out / "report.md").read_text()
    st = sinkdem("status", out, "--json")
    assert json.loads(st.stdout)["done"] == 2
    stamps = {r: (out / "runs" / r / "result.json").stat().st_mtime_ns for r in df["run_id"]}
    again = sinkdem("campaign", camp, "-o", out, "--no-progress", timeout=600)
    assert again.returncode == 0 and "0 to run" in again.stderr
    assert stamps == {
        r: (out / "runs" / r / "result.json").stat().st_mtime_ns for r in df["run_id"]
    }


def _attempts(run_dir: Path) -> int:
    f = run_dir / "attempts.log"
    return len(f.read_text().splitlines()) if f.exists() else 0


@pytest.mark.engine
def test_sigkill_mid_campaign_then_resume(tmp_path):
    camp = write_campaign(tmp_path / "c.toml", FAST)
    out = tmp_path / "out"
    proc = subprocess.Popen(
        SINKDEM + ["campaign", str(camp), "-o", str(out), "--jobs", "1", "--no-progress"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
        env=os.environ.copy(),
    )
    deadline = time.time() + 300
    while time.time() < deadline:  # wait until one run is done and the next is in flight
        done = list(out.glob("runs/*/result.json"))
        flight = [
            d
            for d in out.glob("runs/*")
            if d.is_dir() and (d / "log.sink").exists() and not (d / "result.json").exists()
        ]
        if done and flight:
            break
        time.sleep(0.5)
    else:
        proc.kill()
        pytest.fail("campaign did not reach the kill point")
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    first_done = {d.parent.name for d in out.glob("runs/*/result.json")}
    assert 1 <= len(first_done) < 3
    st = campaign_status(out)
    assert st["running"] == 0 and st["done"] == len(
        first_done
    )  # a killed run is pending, not running
    p = sinkdem("campaign", camp, "-o", out, "--no-progress", timeout=600)
    assert p.returncode == 0, p.stderr
    st = campaign_status(out)
    assert st["done"] == 3 and st["pending"] == st["failed"] == 0
    for d in out.glob("runs/*"):
        if d.is_dir():
            assert _attempts(d) == (1 if d.name in first_done else _attempts(d))
            assert _attempts(d) <= 2
            json.loads((d / "result.json").read_text())  # complete, parseable
    assert not list(out.rglob("*.tmp")), "a partial file was left behind"
    assert len(pd.read_csv(out / "results.csv")) == 3


@pytest.mark.engine
def test_two_campaign_processes_never_run_a_run_twice(tmp_path):
    camp = write_campaign(tmp_path / "c.toml", FAST[:2])
    out = tmp_path / "out"
    procs = [
        subprocess.Popen(
            SINKDEM + ["campaign", str(camp), "-o", str(out), "--jobs", "1", "--no-progress"],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=os.environ.copy(),
        )
        for _ in range(2)
    ]
    for p in procs:
        p.communicate(timeout=600)
    runs = [d for d in out.glob("runs/*") if d.is_dir()]
    assert len(runs) == 2
    assert all(_attempts(d) == 1 for d in runs), [(d.name, _attempts(d)) for d in runs]
    assert campaign_status(out)["done"] == 2
    pd.read_csv(out / "results.csv")


@pytest.mark.engine
def test_parsl_executor_on_loopback(tmp_path):
    pytest.importorskip("parsl")
    camp = write_campaign(tmp_path / "c.toml", FAST[:2])
    out = tmp_path / "out"
    p = sinkdem(
        "campaign",
        camp,
        "-o",
        out,
        "--executor",
        "parsl",
        "--jobs",
        "2",
        "--no-progress",
        "--no-report",
        timeout=600,
    )
    assert p.returncode == 0, p.stderr + p.stdout
    assert campaign_status(out)["done"] == 2
    assert (out / "parsl").is_dir()


def test_full_scale_study_keeps_its_bed_and_its_run_ids_when_the_preset_moves():
    """examples/paper_full*.toml name examples/scenes/paper-fast-v1.toml, the paper-fast the study
    was started with (2026-12-15): its bed key is that of the bed made then, whatever the preset has
    become. Its run ids moved on once, on purpose, with the sliding at-rest test
    (templates/*/stop.j2, issue 29): the runs in docs/data were made by the earlier templates (their
    bed key is today's); the ids below are today's, so a later accidental change shows here."""
    from orchestrator.campaign.model import load_campaign

    root = Path(__file__).resolve().parents[1]
    c = load_campaign(root / "examples" / "paper_full.toml")
    assert [r.run_id for r in c.runs] == [
        "6ec71d55cb4567ff",
        "bb123b293d6971c9",
        "9292e7504155995c",
        "c83340a0d0678816",
        "da2d02417e822c6d",
        "0830a76468777c97",
        "64f0840a7322da61",  # Jupiter at E = 2.5e6 Pa, added later
        "60c97dd3e7381a18",
    ]  # Vesta, added last
    assert {S.bed_key(r.scene, c.backend, c.templates) for r in c.runs} == {"397837f7cb558264"}
    committed = pd.read_csv(root / "docs" / "data" / "paper-full" / "results.csv")
    assert set(committed["bed_key"].dropna()) == {"397837f7cb558264"}
    # the preset itself has moved on: a run of it is a different run
    assert S.spec_hash(S.load_scene("paper-fast")) not in {r.run_id for r in c.runs}
    gaps = load_campaign(root / "examples" / "paper_full_gaps.toml")
    assert [r.run_id for r in gaps.runs] == [
        "51f9d49a81215d3f",
        "95ff22cda78300bc",
        "0ecdbc6b1f8d5e41",
        "effb8d6aa7d493fd",  # phi = 0.60, added later
        "459f7d7ddd93f7ad",
    ]  # phi = 0.64, added last
    committed = pd.read_csv(root / "docs" / "data" / "paper-full-gaps" / "results.csv")
    assert set(committed["bed_key"].dropna()) <= {
        S.bed_key(r.scene, gaps.backend, gaps.templates) for r in gaps.runs
    }
    lig = load_campaign(
        root / "examples" / "paper_full_liggghts.toml"
    )  # damping on: templates as shipped then
    assert [r.run_id for r in lig.runs] == ["82f5dd1d618c6c8c"]
    assert S.bed_key(lig.runs[0].scene, lig.backend, lig.templates) == "95f56bc103b16d07"
    # the pair without damping: made with user templates (ids 30187d4a1fa40cb0, f618f3936c542afc);
    # since the shipped templates switch the damping off (issue 26) the file names none, and its ids
    # are the shipped templates' (its folder shows the runs made then as made by earlier templates)
    nodamp = load_campaign(root / "examples" / "paper_full_liggghts_nodamp.toml")
    assert [r.run_id for r in nodamp.runs] == ["78122c3b5426f584", "7f9f2657b32aef0d"]


def test_the_replicate_bed_campaigns_of_2026_12_25_keep_their_run_ids():
    """The campaigns run on replicate bed seed 3 on 2026-12-25 (the replicates' last Moon run, its
    folder lost with the machine it ran on; the bed's stress state as released, and with its
    walls loaded; the release at the local surface): the ids docs/data holds, on the bed key of
    the replicates' seed 3."""
    from orchestrator.campaign.model import load_campaign

    root = Path(__file__).resolve().parents[1]
    reps = load_campaign(root / "examples" / "paper_full_replicates.toml")
    ids = {}
    for name in ("replicates_moon3", "stress_probe_seed3", "stress_seed3", "surface_seed3"):
        c = load_campaign(root / "examples" / f"paper_full_{name}.toml")
        assert {S.bed_key(r.scene, c.backend, c.templates) for r in c.runs} == {"88bb147131588c2a"}
        ids[name] = [r.run_id for r in c.runs]
    assert ids == {
        "replicates_moon3": ["bbe637290569a816"],
        "stress_probe_seed3": ["a164378faa0b25c2"],
        "stress_seed3": ["68ac7e0812d833b1"],
        "surface_seed3": ["5bae71d46764e5de"],
    }
    assert reps.runs[-1].run_id == "bbe637290569a816"  # the same run as the replicates' own


def test_report_of_a_campaign_whose_only_run_was_interrupted(tmp_path):
    """A campaign stopped (SIGTERM) before any run had a trajectory still writes its report: the
    results table has dashes where no run got that far (it raised KeyError on 'v_max_m_s')."""
    import pandas as pd
    from orchestrator.campaign.report import write_report

    (tmp_path / "campaign.json").write_text(
        json.dumps({"name": "x", "scene": "quick", "backend": "lammps", "runs": [{"run_id": "a"}]})
    )
    row = {
        "run_id": "a",
        "spec_hash": "a",
        "status": "interrupted",
        "stage": "sink",
        "signal": "SIGTERM",
        "g_eff_m_s2": 9.80665,
        "engine_version": "LAMMPS",
        "seed": 1,
        "scene": "quick",
        "backend": "lammps",
        "intruder_mass_kg": 0.02,
        "lambda_m": 0.04,
        "Pi": 3e6,
        "timestep_s": 1e-5,
        "np": 2,
        "message": "interrupted: stopped by SIGTERM",
        "run_dir": str(tmp_path / "runs" / "a"),
    }
    text = write_report(tmp_path, pd.DataFrame([row]), {"fit": {}}).read_text()
    assert "| 9.807 | earth | 0/1 | - | - | - | - | - |" in text
    assert "| a | 9.807 | interrupted | interrupted: stopped by SIGTERM |" in text


def test_a_failure_the_same_inputs_repeat_is_not_rerun(tmp_path):
    """Started again, a campaign reruns a run whose engine was killed but not one whose blow-up
    guard fired (its id is its inputs: it would fail the same way; the full-scale Jupiter run at E =
    1e6 Pa cost 5-10 min per resume); --retry-failed reruns both."""
    from orchestrator.campaign.executors import runs_to_run
    from orchestrator.campaign.model import run_dir, run_state
    from orchestrator.run.result import fails_again

    c = load_campaign(write_campaign(tmp_path / "c.toml", ["moon", "mars", "earth"], (1,)))
    cdir = tmp_path / "out"
    blowup, killed, _ = c.runs
    for r, res in (
        (
            blowup,
            {
                "status": "failed",
                "stage": "sink",
                "stop_reason": "blow-up",
                "blowup_guard": "guard_overlap",
                "error": "numerical blow-up",
            },
        ),
        (killed, {"status": "failed", "stage": "sink", "error": "engine Killed (signal 9)"}),
    ):
        d = run_dir(cdir, r.run_id)
        d.mkdir(parents=True)
        (d / "result.json").write_text(
            json.dumps({"spec_hash": r.run_id, "backend": "lammps", "run_dir": str(d), **res})
        )
    assert [run_state(cdir, r.run_id) for r in c.runs] == ["failed", "failed", "pending"]
    assert [r.run_id for r in runs_to_run(c, cdir)] == [killed.run_id, c.runs[2].run_id]
    assert [r.run_id for r in runs_to_run(c, cdir, retry_failed=True)] == [r.run_id for r in c.runs]
    assert fails_again(
        {
            "status": "failed",
            "stage": "bed",
            "message": "container.packing_fraction = 0.7 "
            "(core packing by volume) not reached within 0.02: achieved 0.63",
        }
    )
    assert fails_again({"status": "failed", "stage": "release", "error": "released in contact"})
    assert not fails_again({"status": "interrupted", "stop_reason": "blow-up"})


def test_campaign_cli_names_the_failed_runs_it_leaves(tmp_path):
    """`sinkdem campaign` on a folder whose only run blew up runs nothing, says which run it left
    and why on stderr, and exits 1 (the campaign has a failed run)."""
    from orchestrator.campaign.model import run_dir

    camp = write_campaign(tmp_path / "c.toml", ["moon"], (1,))
    (run_id,) = [r.run_id for r in load_campaign(camp).runs]
    d = run_dir(tmp_path / "out", run_id)
    d.mkdir(parents=True)
    (d / "result.json").write_text(
        json.dumps(
            {
                "spec_hash": run_id,
                "backend": "lammps",
                "status": "failed",
                "run_dir": str(d),
                "stage": "sink",
                "stop_reason": "blow-up",
                "g_eff_m_s2": 1.62,
                "seed": 1,
                "error": "numerical blow-up",
            }
        )
    )
    p = sinkdem(
        "campaign", camp, "-o", tmp_path / "out", "--no-progress", "--no-report", timeout=300
    )
    assert p.returncode == 1, p.stderr
    assert f"not rerun: 1 failed run(s) whose failure the same inputs repeat ({run_id};" in p.stderr
    assert "attempts.log" not in {f.name for f in d.iterdir()}  # nothing was started


def test_results_say_which_result_json_they_leave_out(tmp_path, capsys):
    """A result.json that does not validate (docs/result.md) is left out of results.csv, and
    said."""
    from orchestrator.campaign.results import collect

    (tmp_path / "campaign.json").write_text(
        json.dumps(
            {
                "name": "x",
                "scene": "ci",
                "backend": "lammps",
                "runs": [{"run_id": "a", "sweep": {"seed": 1}}],
            }
        )
    )
    (tmp_path / "runs" / "a").mkdir(parents=True)
    (tmp_path / "runs" / "a" / "result.json").write_text(
        json.dumps({"status": "ok"})
    )  # no spec_hash, run_dir
    assert collect(tmp_path).empty
    assert "runs/a/result.json: not a valid result.json" in capsys.readouterr().err


def test_an_earlier_run_is_named_by_what_made_it():
    """campaign/earlier.py: a run rendered from the templates the campaign renders from now was made
    by an earlier sweep; one with any other template file, by earlier templates."""
    from orchestrator.campaign.earlier import made_by
    from orchestrator.scene.fingerprint import template_file_shas

    for backend in ("lammps", "liggghts"):
        spec = {
            "templates": [
                {"name": f"{backend}/{n}", "origin": "shipped", "sha256": sha}
                for n, sha in template_file_shas(backend).items()
            ]
        }
        assert made_by(spec, backend) == "an earlier sweep"
        spec["templates"][0]["sha256"] = "0" * 64
        assert made_by(spec, backend) == "earlier templates"
