"""The ladder's bookkeeping (orchestrator.bench): statistics, pairing, Pareto front, tables.
Fast and engine-free: synthetic records stand in for runs."""

from __future__ import annotations

import math

import pytest

from orchestrator import ladder as B
from orchestrator import scene as S

LOG = """LAMMPS (22 Jul 2025 - Update 4)
Loop time of 15.9114 on 1 procs for 4649 steps with 5824 atoms

93.0% CPU use with 1 MPI tasks x 1 OpenMP threads
Neighbor list builds = 7
Dangerous builds = 0
Loop time of 8.01e-07 on 1 procs for 0 steps with 5824 atoms

0.0% CPU use with 1 MPI tasks x 1 OpenMP threads
Loop time of 185.04 on 1 procs for 64320 steps with 5825 atoms

74.2% CPU use with 1 MPI tasks x 1 OpenMP threads
Neighbor list builds = 311
Dangerous builds = 2
"""


def test_log_costs_sums_every_run_section(tmp_path):
    f = tmp_path / "log.sink"
    f.write_text(LOG)
    c = B.log_costs(f)
    assert c["steps"] == 4649 + 64320
    assert c["particle_steps"] == pytest.approx(4649 * 5824 + 64320 * 5825)
    assert c["loop_s"] == pytest.approx(15.9114 + 8.01e-07 + 185.04)
    assert c["cpu_s"] == pytest.approx(15.9114 * 0.93 + 185.04 * 0.742, rel=1e-6)
    assert c["neighbor_builds"] == 318 and c["dangerous_builds"] == 2
    assert B.log_costs(tmp_path / "missing") == {}


def test_mean_se():
    m, se, n = B.mean_se([1.0, 2.0, 3.0, None, float("nan")])
    assert (m, n) == (2.0, 3) and se == pytest.approx(1.0 / math.sqrt(3))
    assert math.isnan(B.mean_se([4.0])[1]) and B.mean_se([])[2] == 0


def test_paired_comparison_cancels_the_common_bed():
    ref = {1: 10.0, 2: 12.0, 3: 14.0}  # large seed-to-seed scatter (the beds)
    x = {1: 10.1, 2: 12.1, 3: 14.1}  # the same beds, +0.1 each
    p = B.compare(x, ref, paired=True)
    u = B.compare(x, ref, paired=False)
    assert p["err"] == pytest.approx(0.1 / 12.0) and u["err"] == pytest.approx(0.1 / 12.0)
    assert p["se"] == pytest.approx(0.0, abs=1e-12) and p["significant"]
    assert (
        u["se"] == pytest.approx(math.sqrt(2) * (2 / math.sqrt(3)) / 12.0) and not u["significant"]
    )


def test_compare_paired_uses_common_seeds_only():
    c = B.compare({1: 2.0, 2: 2.2, 4: 9.0}, {1: 2.0, 2: 2.0, 3: 2.0}, paired=True)
    assert c["n"] == 2 and c["err"] == pytest.approx(0.05)


def test_pareto_front():
    pts = [(10.0, 5.0), (1.0, 9.0), (5.0, 5.0), (20.0, 0.5), (2.0, 20.0), (3.0, float("nan"))]
    assert B.pareto_front(pts) == [1, 2, 3]


def _rung_rows():
    return [
        {
            "rung": "ref",
            "group": "reference",
            "speedup": 1.0,
            "z_sink_m_err": 0.0,
            "t_sink_s_err": 0.0,
        },
        {
            "rung": "a",
            "group": "timestep",
            "speedup": 4.9,
            "z_sink_m_err": 0.0,
            "t_sink_s_err": 0.0,
        },
        {
            "rung": "b",
            "group": "stiffness",
            "speedup": 15.0,
            "z_sink_m_err": -0.02,
            "t_sink_s_err": 0.01,
        },
        {
            "rung": "c",
            "group": "stiffness",
            "speedup": 48.0,
            "z_sink_m_err": -0.05,
            "t_sink_s_err": 0.01,
        },
        {
            "rung": "d",
            "group": "geometry",
            "speedup": 90.0,
            "z_sink_m_err": 0.0,
            "t_sink_s_err": 0.0,
        },
    ]


def test_recommend_picks_the_cheapest_numerics_rung_within_the_error():
    assert B.recommend(_rung_rows())["rung"] == "b"
    assert B.recommend(_rung_rows(), max_err=0.001) is None


def test_check_ladder_and_plan():
    for ladder in (B.full_ladder(), B.quick_ladder()):
        B.check_ladder(ladder)
        for r in ladder.rungs:  # every rung is a valid scene
            assert isinstance(r.scene(ladder.scene, r.seeds[0]), S.Scene)
    lad = B.full_ladder()
    plan = [r.id for r in B.plan_of(lad, ("skin-0.5",))]
    assert plan == ["ref", "E1e6-0.3", "skin-0.5"]
    bad = B.Ladder("x", "ci", (B.Rung("ref", "reference", "r"), B.Rung("a", "t", "a", bed="b")))
    with pytest.raises(ValueError, match="bed"):
        B.check_ladder(bad)


def test_is_paired():
    own = B.Rung("ref", "reference", "r")
    a = B.Rung("a", "t", "a", bed="ref")
    b = B.Rung("b", "t", "b", bed="ref", ref="a")
    c = B.Rung("c", "t", "c", bed="own", ref="ref")
    assert B.is_paired(a, own) and B.is_paired(b, a) and not B.is_paired(c, own)


def _records():
    recs = []
    for seed, (z, t) in {1: (0.040, 0.21), 2: (0.044, 0.23), 3: (0.042, 0.22)}.items():
        common = {
            "seed": seed,
            "status": "ok",
            "kappa_N_m": 1.0,
            "kappa_energy_N_m": 1.2,
            "Pi": 3e7,
            "particles": 5825,
            "sink_cpu_s": 1.0,
            "sink_cpu_use": 1.0,
            "dangerous_builds": 0,
            "neighbor_builds": 10,
            "packing_fraction": 0.56,
            "load1_start": 1.0,
        }
        recs.append(
            {
                **common,
                "rung": "ref",
                "z_sink_m": z,
                "t_sink_s": t,
                "timestep_s": 1e-6,
                "sink_loop_s": 1000.0,
                "sink_steps": 3e5,
                "sink_particle_steps": 3e5 * 5825,
                "bed_key": f"k{seed}",
                "bed_origin": f"k{seed}",
                "bed_loop_s": 500.0,
                "bed_cpu_s": 500.0,
                "bed_steps": 3e5,
                "bed_particle_steps": 3e5 * 5824,
            }
        )
        recs.append(
            {
                **common,
                "rung": "fast",
                "z_sink_m": z * 1.01,
                "t_sink_s": t,
                "timestep_s": 1e-5,
                "sink_loop_s": 100.0,
                "sink_steps": 3e4,
                "sink_particle_steps": 3e4 * 5825,
                "bed_key": f"f{seed}",
                "bed_origin": f"k{seed}",
            }
        )
    return recs


def test_summarize_costs_errors_and_table(tmp_path):
    lad = B.Ladder(
        "t",
        "standard",
        (
            B.Rung("ref", "reference", "paper", B.PAPER),
            B.Rung(
                "fast",
                "timestep",
                "fast",
                (("numerics.timestep_rayleigh_fraction", 0.3),),
                bed="ref",
            ),
        ),
    )
    key = S.bed_key(lad.rung("fast").scene(lad.source, 1))  # no template snapshot in this test
    beds = [
        {
            "rung": "fast",
            "seed": 1,
            "bed_key": key,
            "bed_loop_s": 50.0,
            "bed_cpu_s": 50.0,
            "bed_steps": 3e4,
            "bed_particle_steps": 3e4 * 5824,
            "packing_fraction": 0.56,
        }
    ]
    rows = B.summarize(lad, _records(), beds)
    ref, fast = rows
    assert ref["cost_s"] == pytest.approx(1500.0) and fast["cost_s"] == pytest.approx(150.0)
    assert fast["speedup"] == pytest.approx(10.0) and fast["sink_speedup"] == pytest.approx(10.0)
    assert fast["paired"] and fast["z_sink_m_err"] == pytest.approx(0.01)
    assert fast["z_sink_m_err_se"] < 1e-3 and fast["z_sink_m_sig"]
    assert fast["t_sink_s_err"] == pytest.approx(0.0, abs=1e-12)
    md = B.ladder_table(rows)
    assert "`fast`" in md and "+1.0 ± 0.0 *" in md and "| ref |" in md
    assert "†" not in md  # every record ran alone
    shared = [dict(r, jobs=2) if r["rung"] == "fast" else r for r in _records()]
    md2 = B.ladder_table(B.summarize(lad, shared, beds))
    assert "| 3/3 † |" in md2 and md2.count("†") == 1
    assert "`ref`" in B.values_table(rows)
    png = B.pareto_plot(rows, tmp_path / "p.png", "t")
    assert png.stat().st_size > 1000


def test_replace_block_keeps_other_sections():
    doc = "# Benchmarks\n\n## Dump reader\n\ntext\n"
    once = B.replace_block(doc, "ladder-x", "table 1", "## Ladder")
    assert once.startswith(doc) and "table 1" in once
    twice = B.replace_block(
        once + "\n## Later section\n\nmore\n", "ladder-x", "table 2", "## Ladder"
    )
    assert "table 1" not in twice and "table 2" in twice and twice.endswith("more\n")
    assert twice.count("## Ladder") == 1


def test_full_ladder_keeps_the_scene_it_measured():
    """The standard preset carries the ladder's recommendation; the ladder's rungs still start from
    the scene it measured (E = 1e7 Pa, fixed E), so its finished runs stay valid."""
    lad = B.full_ladder()
    ref = lad.rung("ref").scene(lad.source, 1)
    assert ref.material.youngs_modulus_Pa == 1e7 and ref.numerics.stiffness_policy == "fixed_E"
    assert ref.numerics.timestep_s == 1e-6
    rec = lad.rung("E1e6-0.3").scene(lad.source, 1)
    preset = S.load_scene("standard", seed=1)
    assert preset.material.youngs_modulus_Pa == rec.material.youngs_modulus_Pa == 1e6
    assert S.timestep_s(preset) == pytest.approx(S.timestep_s(rec))
    assert preset.numerics.stiffness_policy == "Pi_floor"


def test_savings_compare_shared_rows_with_the_shared_control():
    rows = [
        {"rung": "base", "sink_loop_s": 50.0, "bed_loop_s": 40.0, "jobs": 1},
        {"rung": "base-shared", "sink_loop_s": 60.0, "jobs": 2},
        {"rung": "fixed-run", "sink_loop_s": 90.0, "jobs": 2},
        {"rung": "dump-1e-3", "sink_loop_s": 75.0, "jobs": 1},
    ]
    md = B.savings_table(rows, "base", "base-shared")
    assert "| `fixed-run` † | 90.0 | 60.0 | 1.50x |" in md  # against the control measured alike
    assert "| `dump-1e-3` | 75.0 | 50.0 | 1.50x |" in md  # measured alone: against base
    assert "| `fixed-run` | 90.0 | 50.0 | 1.80x |" in B.savings_table(rows, "base")


def test_write_doc_section_puts_a_generated_section_under_its_heading(tmp_path):
    doc = tmp_path / "b.md"
    B.write_doc_section(doc, "dump", "## Dump reader\n\n| a |\n|---|\n")
    B.write_doc_block(doc, "x", "body x", "## X")
    B.write_doc_section(doc, "dump", "## Dump reader\n\n| b |\n|---|\n")
    text = doc.read_text()
    assert text.startswith("# Benchmarks") and text.count("## Dump reader") == 1
    assert (
        "| b |" in text
        and "| a |" not in text
        and text.index("## Dump reader") < text.index("## X")
    )


def test_loop_sections_of_both_engines():
    lammps = (
        "Loop time of 46.5582 on 1 procs for 20300 steps with 5825 atoms\n\n"
        "99.6% CPU use with 1 MPI tasks x 1 OpenMP threads\n"
    )
    liggghts = (
        "Loop time of 0.0794153 on 1 procs for 1449 steps with 748 atoms, finish time Sun Dec 13 "
        "12:59:10 2026\n\nPair  time (%) = 0.05\n"
    )
    (a,) = B.loop_sections(lammps)
    assert (a["loop_s"], a["procs"], a["steps"], a["atoms"], a["cpu_pct"]) == (
        46.5582,
        1,
        20300,
        5825,
        99.6,
    )
    (b,) = B.loop_sections(liggghts)
    assert (b["loop_s"], b["steps"], b["atoms"], b["cpu_pct"]) == (0.0794153, 1449, 748, None)
