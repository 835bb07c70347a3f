"""The friction search of the target packing protocol (orchestrator/packing.py), on a model bed.

The model phi(mu) is not the prior: the search must find the target from measured points only.
"""

import math

import pytest

from orchestrator.run import packing as P


def model_phi(mu, dense=0.628, loose=0.548, scale=0.2):
    return loose + (dense - loose) * math.exp(-mu / scale)


def search(target, tol=0.02, max_attempts=5, model=model_phi, first=None):
    mu = P.first_friction(target, first)
    attempts = []
    while True:
        attempts.append(P.Attempt(mu, model(mu)))
        v = P.next_step(target, tol, attempts, max_attempts)
        if v.done:
            return v, attempts
        mu = v.next_friction


@pytest.mark.parametrize("target", [0.56, 0.58, 0.60, 0.62])
def test_search_reaches_reachable_targets(target):
    v, attempts = search(target, tol=0.005)
    assert v.accepted is not None, attempts
    assert abs(v.accepted.packing_fraction - target) <= 0.005
    assert len(attempts) <= 5


def test_prior_is_monotone_and_inverts():
    mus = [0.0, 0.05, 0.1, 0.3, 0.6, 1.0]
    phis = [P.phi_prior(m) for m in mus]
    assert all(a > b for a, b in zip(phis, phis[1:]))
    for m in (0.02, 0.1, 0.4):
        assert P.mu_prior(P.phi_prior(m)) == pytest.approx(m, rel=1e-9)
    assert P.mu_prior(0.70) == 0.0 and P.mu_prior(0.40) == P.MU_MAX


def test_unreachable_dense_target_stops_at_zero_friction():
    v, attempts = search(0.70)
    assert v.done and v.accepted is None
    assert attempts[-1].friction == 0.0
    assert v.reachable_max == pytest.approx(model_phi(0.0))
    assert "densest" in v.reason
    assert len(attempts) <= 3


def test_unreachable_loose_target_stops_at_highest_friction():
    v, attempts = search(0.45)
    assert v.done and v.accepted is None
    assert attempts[-1].friction == P.MU_MAX
    assert "loosest" in v.reason


def test_attempt_budget_is_respected():
    v, attempts = search(0.60, tol=1e-6, max_attempts=3)
    assert v.done and v.accepted is None and len(attempts) == 3
    assert "attempts" in v.reason


def test_given_settle_friction_is_the_first_guess():
    _, attempts = search(0.60, first=0.25)
    assert attempts[0].friction == 0.25


def test_estimator_prices_each_attempt_of_the_search():
    """The target protocol is priced at the beds its search packs on the full-scale beds' phi(mu)
    (packing.phi_full_scale): the study's scene from the prior packs two, at the frictions the
    study's bed was packed at (0.0249 -> 0.6345, 0.0517 -> 0.6289; docs/data/paper-full); the
    paper-fast preset's first friction (0.09) one; a frictionless bed settles 4-5x longer."""
    from pathlib import Path

    from orchestrator import scene as S
    from orchestrator.campaign.estimate import bed_frictions, estimate_scene
    from orchestrator.scene.cost import settle_factor

    v1 = str(Path(__file__).resolve().parents[1] / "examples" / "scenes" / "paper-fast-v1.toml")
    tab = S.throughput_table()["lammps"]
    searched = S.load_scene(v1)
    mus = bed_frictions(searched)
    assert len(mus) == 2
    assert mus[0] == pytest.approx(0.0249, abs=1e-3) and mus[1] == pytest.approx(0.0517, abs=2e-3)
    min_steps = S.Target.of(searched).derived.bed.min_steps
    priced = sum(int(settle_factor(tab, m) * min_steps) for m in mus)
    assert estimate_scene(searched).bed_steps == priced
    fast = S.load_scene("paper-fast")
    assert bed_frictions(fast) == [0.09]
    poured = estimate_scene(
        S.load_scene("paper-fast", sets=['settle.protocol="poured"', "settle.friction=0.09"])
    )
    assert estimate_scene(fast).bed_steps == poured.bed_steps
    dense = S.load_scene(v1, sets=["container.packing_fraction=0.64"])  # the gaps' 0.64 bed
    assert bed_frictions(dense) == [0.0]
    assert 4 < estimate_scene(dense).bed_wall_s / poured.bed_wall_s < 6
    paper = estimate_scene(S.load_scene("paper"))
    assert paper.predicted_wall_s / estimate_scene(fast).predicted_wall_s >= 30


def test_search_from_high_friction_does_not_leap_to_zero():
    """From mu = 0.5 the prior is flat: its local slope would send the next bed to mu = 0, the
    slowest to settle and the farthest from the target. The prior shifted through the measured
    point lands near the answer (model: mu = 0.088 gives 0.60)."""
    v, attempts = search(0.60, tol=0.005, first=0.5)
    assert v.accepted is not None, attempts
    assert 0.03 < attempts[1].friction < 0.2, attempts


def test_weak_friction_response_is_followed_by_its_measured_slope():
    """A bed whose packing responds to friction five times more weakly than the prior says (as
    LIGGGHTS's full-scale bed does: 0.635 at mu 0.025, 0.632 at 0.053) is found in three beds,
    not crept up on along the prior's slope."""

    def weak(mu):
        return model_phi(mu, dense=0.6365, loose=0.58, scale=0.5)

    v, attempts = search(0.62, tol=0.005, model=weak)
    assert v.accepted is not None, attempts
    assert len(attempts) <= 3, attempts


def test_search_toward_a_looser_bed_does_not_leap_to_the_highest_friction():
    """From a bed denser than the prior says (0.61 at mu 0.14), the prior shifted through it runs
    out below its loose end and would send the next bed to mu_max; the prior's local slope takes a
    measured step instead (the tiny target bed of tests/test_packing_target.py went 0.14 -> 1.0)."""

    def dense(mu):
        return model_phi(mu, dense=0.64, loose=0.56, scale=0.3)

    v, attempts = search(0.58, tol=0.005, model=dense)
    assert v.accepted is not None, attempts
    assert attempts[1].friction < 0.5, attempts


def _frictions_distinct(attempts, tol):
    step = P.min_friction_step(tol)
    mus = sorted(a.friction for a in attempts)
    return all(b - a >= step - 1e-9 for a, b in zip(mus, mus[1:]))


def test_the_ci_search_of_issue_29_goes_to_zero_friction_not_back_to_0_0309():
    """`sinkdem run ci --set settle.protocol=target --set container.packing_fraction=0.59` packed
    mu 0.0992 -> 0.5632, then mu 0.0309 -> 0.5626 four times: the two beds do not respond to
    friction (the looser one is at the lower friction), so only the frictionless bed can show
    whether 0.59 is reachable; it is the third attempt, and a third bed as loose ends the search."""
    tried = [P.Attempt(0.0992, 0.5632), P.Attempt(0.0309, 0.5626)]
    v = P.next_step(0.59, 0.02, tried, 5)
    assert not v.done and v.next_friction == 0.0
    v = P.next_step(0.59, 0.02, tried + [P.Attempt(0.0, 0.5650)], 5)
    assert v.done and v.accepted is None and v.unreachable and v.tried_lowest
    assert (v.reachable_min, v.reachable_max) == (0.5626, 0.5650)
    assert "densest" in v.reason


def flat(level, noise, seed):
    """A bed whose packing does not respond to friction: `level`, uniform scatter of +- noise."""
    import random

    rng = random.Random(seed)
    return lambda mu: level + rng.uniform(-noise, noise)


@pytest.mark.parametrize("seed", range(20))
@pytest.mark.parametrize("target", [0.54, 0.59, 0.62])
def test_search_never_repeats_a_friction_and_stops_when_out_of_reach(seed, target):
    """On flat beds (0.563 +- 0.003 whatever the friction, like ci by centres) every target more
    than the tolerance away is out of reach: the search never packs the same friction twice and
    stops after the end of the range that would have to reach it, within 4 attempts of 20."""
    v, attempts = search(target, tol=0.01, max_attempts=20, model=flat(0.563, 0.003, seed))
    assert v.done and v.accepted is None and v.unreachable, (v, attempts)
    assert _frictions_distinct(attempts, 0.01), attempts
    assert len(attempts) <= 4, attempts
    end = 0.0 if target > 0.563 else P.MU_MAX
    assert any(a.friction == end for a in attempts), attempts


@pytest.mark.parametrize("seed", range(30))
@pytest.mark.parametrize("target", [0.56, 0.58, 0.60, 0.62])
def test_noisy_beds_are_searched_without_repeats(seed, target):
    """The model bed with a scatter of +- 0.004 per bed (what one seed to another gives): reached
    within 0.005 or stopped, never at a friction tried before, within the attempt budget."""
    import random

    rng = random.Random(1000 * seed + int(1000 * target))
    v, attempts = search(
        target,
        tol=0.005,
        max_attempts=8,
        model=lambda mu: model_phi(mu) + rng.uniform(-0.004, 0.004),
    )
    assert v.done and len(attempts) <= 8
    assert _frictions_distinct(attempts, 0.005), attempts
    if v.accepted is not None:
        assert abs(v.accepted.packing_fraction - target) <= 0.005


def test_a_jump_across_the_target_stops_once_the_bracket_is_below_the_step():
    """Packing that jumps from 0.62 to 0.58 at mu = 0.1 (no friction gives 0.60 +- 0.005): the
    bracket closes on the jump and the search stops there, naming both sides, well before its
    attempt budget."""
    v, attempts = search(
        0.60, tol=0.005, max_attempts=20, model=lambda mu: 0.62 if mu < 0.1 else 0.58
    )
    assert v.done and v.accepted is None and v.unreachable, attempts
    assert "minimum step" in v.reason and len(attempts) < 20
    assert _frictions_distinct(attempts, 0.005)
    lo = max(a.friction for a in attempts if a.packing_fraction > 0.6)
    hi = min(a.friction for a in attempts if a.packing_fraction < 0.6)
    assert hi - lo < 2 * P.min_friction_step(0.005) and lo < 0.1 <= hi


def test_minimum_friction_step_follows_the_tolerance():
    assert P.min_friction_step(0.02) == pytest.approx(0.0075)
    assert P.min_friction_step(0.0001) == P.MU_STEP_FLOOR


FAST_FULL = [
    "settle.protocol=fast",
    "container.packing_fraction=0.629",
    "container.bed_depth_m=0.25628",
    "settle.target_tolerance=0.005",
]
"""The full-scale fast beds of docs/data/paper-full-fast (the study's scene at the packing of its
poured replicate beds, 0.629 by centres)."""


def test_estimator_prices_the_full_scale_fast_bed_from_its_measured_steps():
    """Issue 29: beds priced within 25 % at full scale. The fast bed of seed 1 (1.75e5 beads)
    settled in 9 128 steps (its bed.json); a pour's price at its friction is 11 747, 29 % more,
    so the fast protocol is priced at fast_settle_fraction of it (data/throughput.json)."""
    import json
    from pathlib import Path

    from orchestrator import scene as S
    from orchestrator.campaign.estimate import estimate_scene

    root = Path(__file__).resolve().parents[1]
    measured = json.loads(
        (root / "docs/data/paper-full-fast/bed-82e3b1511290abd4.json").read_text()
    )
    v1 = str(root / "examples" / "scenes" / "paper-fast-v1.toml")
    scene = S.load_scene(v1, sets=FAST_FULL, seed=1)
    assert S.bed_key(scene) == measured["key"], "not the scene of the measured bed"
    assert measured["protocol"] == "fast" and measured["bead_count"] > 1.7e5
    priced = estimate_scene(scene).bed_steps
    assert abs(priced / measured["settle_steps"] - 1) < 0.25
    poured = S.load_scene(
        v1,
        sets=FAST_FULL[1:]
        + ['settle.protocol="poured"', f"settle.friction={measured['settle_friction']}"],
    )
    assert estimate_scene(poured).bed_steps / measured["settle_steps"] > 1.25  # the old price
