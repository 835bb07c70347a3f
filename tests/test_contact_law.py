"""The contact law apart from the engine (material.tangential_law): LAMMPS with LIGGGHTS's
tangential law runs the contacts LIGGGHTS runs, measured by an oblique collision on both engines and
by the three sinks of one bed (LAMMPS with the paper's law, LAMMPS with LIGGGHTS's, LIGGGHTS)."""

from __future__ import annotations

import json
import re

import pytest

from orchestrator import scene as S
from orchestrator.core.errors import SpecError

from helpers import sinkdem

LAW = "material.tangential_law=liggghts"
TINY = [
    "container.radius_m=0.02",
    "container.bed_depth_m=0.02",
]  # 240 beads (tests/test_bed_from.py)


def _hertz_ratios(nu: float) -> tuple[float, float]:
    """kt/kn = 8 G* / (4/3 Y*) from LIGGGHTS's normal_model_hertz.h with one material's
    Y* = 1 / (2 (1 - nu^2) / E), G* = 1 / (2 * 2 (2 - nu)(1 + nu) / E); gamma_t = 0 (damping
    off)."""
    E = 1.0
    y_eff = 1.0 / (2 * (1 - nu**2) / E)
    g_eff = 1.0 / (2 * 2 * (2 - nu) * (1 + nu) / E)
    return 8 * g_eff / (4.0 / 3.0 * y_eff), 0.0


def test_the_law_is_a_sink_only_knob_that_keeps_every_id():
    """Default "paper": every id as before; "liggghts": the same bed key (the bed packs with the
    paper's law), a new run id, LIGGGHTS's ratios in the sink deck and the paper's in the bed
    deck."""
    from orchestrator.decks.render import render_scene

    base, law = S.load_scene("ci"), S.load_scene("ci", sets=[LAW])
    assert S.load_scene("ci", sets=["material.tangential_law=paper"]) == base
    assert S.bed_key(law) == S.bed_key(base) and S.spec_hash(law) != S.spec_hash(base)
    d = S.Derived.of(law)
    assert (d.sink.contact.kt_over_kn, d.sink.contact.gammat_over_gamman) == pytest.approx(
        _hertz_ratios(0.3)
    )
    assert (d.bed.contact.kt_over_kn, d.bed.contact.gammat_over_gamman) == (2 / 7, 0.1)
    assert render_scene(law, "bed").text == render_scene(base, "bed").text
    kt, xg = re.search(
        r"^pair_coeff .* tangential mindlin (\S+) (\S+) 0.5 ", render_scene(law, "sink").text, re.M
    ).groups()
    assert (
        float(kt) == pytest.approx(d.sink.contact.kn_Pa * _hertz_ratios(0.3)[0], rel=1e-12)
        and float(xg) == 0
    )
    with pytest.raises(SpecError, match="material.tangential_law"):
        S.load_scene("ci", sets=[LAW, "material.rolling_friction=0.1"])


@pytest.mark.engine
@pytest.mark.liggghts
def test_an_oblique_collision_gives_lammps_with_liggghts_law_what_liggghts_gives(tmp_path):
    """Tangential restitution of a sticking oblique impact (v_t = 0.3 and 1.0 v_n at 0.5 m/s, ci
    beads):
    LAMMPS with LIGGGHTS's law within 0.01 of LIGGGHTS, bead-bead and bead-wall; LAMMPS with the
    paper's law (kt/kn 2/7, gamma_t 0.1 gamma_n) 0.05 or more away. Measured (2026-12-17):
    -0.013 / -0.018 and 0.295 / 0.299 (LAMMPS, LIGGGHTS's law), -0.011 / -0.014 and 0.297 / 0.301
    (LIGGGHTS), 0.336 / 0.336 and 0.233 / 0.238 (LAMMPS, the paper's law)."""
    from test_liggghts import require_liggghts
    from orchestrator.checks.oblique import run_oblique

    require_liggghts()
    for ratio in (0.3, 1.0):
        runs = {
            name: run_oblique(
                S.load_scene("ci", sets=sets), 0.5, ratio, tmp_path / f"{name}-{ratio}", backend
            )
            for name, sets, backend in (
                ("paper", [], "lammps"),
                ("law", [LAW], "lammps"),
                ("liggghts", [], "liggghts"),
            )
        }
        _paper, law, lig = runs["paper"], runs["law"], runs["liggghts"]
        assert (law.kt_over_kn, law.gammat_over_gamman) == pytest.approx(
            (lig.kt_over_kn, lig.gammat_over_gamman)
        )
        for side in ("pair", "wall"):
            et = {k: getattr(o, f"tangential_restitution_{side}") for k, o in runs.items()}
            assert et["law"] == pytest.approx(et["liggghts"], abs=0.01), (ratio, side, et)
            assert abs(et["paper"] - et["liggghts"]) > 0.05, (ratio, side, et)
            assert getattr(law, f"restitution_{side}") == pytest.approx(
                getattr(lig, f"restitution_{side}"), abs=1e-3
            )


@pytest.mark.engine
@pytest.mark.liggghts
def test_one_bed_sunk_by_both_laws_and_both_engines(tmp_path):
    """A tiny LAMMPS bed sunk by LAMMPS with the paper's law, LAMMPS with LIGGGHTS's law, and
    LIGGGHTS:
    one bed key, and the LAMMPS run with LIGGGHTS's law records the kt/kn and gamma_t/gamma_n the
    LIGGGHTS run records, which are those of LIGGGHTS's Hertz source, as LAMMPS's own log says."""
    from test_liggghts import require_liggghts

    require_liggghts()
    args = [a for s in TINY for a in ("--set", s)] + ["--json", "--no-progress"]
    out = {}
    for name, extra in (
        ("paper", []),
        ("law", ["--set", LAW]),
        ("liggghts", ["--backend", "liggghts", "--bed-from", "lammps"]),
    ):
        p = sinkdem("run", "ci", *args, *extra, "-o", tmp_path / name)
        assert p.returncode == 0, p.stderr + p.stdout
        out[name] = json.loads(p.stdout)
        assert out[name]["status"] == "ok", out[name]
    assert len({r["bed_key"] for r in out.values()}) == 1
    assert out["liggghts"]["bed_origin"]["backend"] == "lammps"
    law, lig, paper = (out[k]["effective_contact"] for k in ("law", "liggghts", "paper"))
    kt_kn, gt_gn = _hertz_ratios(0.3)
    assert (
        law["kt_over_kn"]
        == pytest.approx(lig["kt_over_kn"], rel=1e-12)
        == pytest.approx(kt_kn, rel=1e-12)
    )
    assert law["gammat_over_gamman"] == lig["gammat_over_gamman"] == gt_gn
    assert (paper["kt_over_kn"], paper["gammat_over_gamman"]) == pytest.approx((2 / 7, 0.1))
    assert law["tangential_law"] == "liggghts" and "tangential_law" not in paper
    # the engine's echo of its pair_coeff: kt / kn and xgammat in the sink, the paper's in the bed
    pat = r"^pair_coeff\s+\* \* hertz/material (\S+) \S+ (\S+) tangential mindlin (\S+) (\S+) "
    E, nu, kt, xg = map(
        float, re.search(pat, (tmp_path / "law" / "log.sink").read_text(), re.M).groups()
    )
    kn = 4.0 / 3.0 * E / (2.0 * (1.0 - nu**2))
    assert kt / kn == pytest.approx(kt_kn, rel=1e-12) and xg == 0.0
    E, nu, kt, xg = map(
        float, re.search(pat, (tmp_path / "law" / "log.bed").read_text(), re.M).groups()
    )
    assert (
        kt / (4.0 / 3.0 * E / (2.0 * (1.0 - nu**2))) == pytest.approx(2 / 7, rel=1e-12)
        and xg == 0.1
    )
