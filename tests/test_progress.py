"""Progress at any scale: thermo lines every few seconds of wall time, a line at least every 10 s."""
import io

import pytest

from orchestrator.run import progress as P
from orchestrator import scene as S
from orchestrator.decks.variables import PROGRESS_WALL_S, deck_context, progress_cap_steps, throughput_table


@pytest.mark.parametrize("preset", ["paper", "paper-fast", "standard", "ci"])
def test_thermo_interval_is_a_few_seconds_of_wall_time_at_most(preset):
    scene = S.load_scene(preset)
    tab = throughput_table()["lammps"]
    for kind in ("bed", "sink"):
        ctx = deck_context(scene, kind)
        n = ctx["bead_count"] + 1
        wall_per_line = ctx["thermo_every_steps"] * tab["sink_per_particle_step_s"] * n
        assert wall_per_line <= PROGRESS_WALL_S * 1.01, (preset, kind, wall_per_line)


def test_small_scenes_keep_their_simulated_time_interval():
    # the cap only binds at scale: the ci decks are unchanged by it
    assert progress_cap_steps(750) > deck_context(S.load_scene("ci"), "bed")["thermo_every_steps"]
    assert progress_cap_steps(175441) < 100


class Clock:
    def __init__(self):
        self.t = 1000.0

    def __call__(self):
        return self.t


def test_progress_line_at_least_every_10_s(monkeypatch):
    clock = Clock()
    monkeypatch.setattr(P.time, "monotonic", clock)
    out = io.StringIO()
    bar = P.Progress(label="run", stream=out)
    printed = []
    for i in range(60):               # thermo lines every PROGRESS_WALL_S, 1 % each: never a 10 % step
        clock.t += PROGRESS_WALL_S
        n = out.getvalue().count("\n")
        bar.update("sink", 0.01 * i, "")
        if out.getvalue().count("\n") > n:
            printed.append(clock.t)
    gaps = [b - a for a, b in zip(printed, printed[1:])]
    assert gaps and max(gaps) <= 10.0
    assert "ETA" in out.getvalue().splitlines()[-1]
