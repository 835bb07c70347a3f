"""Progress at any scale: thermo lines every few seconds of wall time, a line at least every 10
s."""

import io

import pytest

from orchestrator.run import progress as P
from orchestrator import scene as S
from orchestrator.decks.variables import deck_context
from orchestrator.scene.cost import PROGRESS_WALL_S, progress_cap_steps, throughput_table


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
    for i in range(60):  # thermo lines every PROGRESS_WALL_S, 1 % each: never a 10 % step
        clock.t += PROGRESS_WALL_S
        n = out.getvalue().count("\n")
        bar.update("sink", 0.01 * i, "")
        if out.getvalue().count("\n") > n:
            printed.append(clock.t)
    gaps = [b - a for a, b in zip(printed, printed[1:])]
    assert gaps and max(gaps) <= 10.0
    assert "ETA" in out.getvalue().splitlines()[-1]


def test_board_does_not_count_stopped_runs_as_done():
    """A campaign stopped by a signal: the runs it did not run are not `done` (they used to be)."""
    import io
    from orchestrator.run.progress import Board

    out = io.StringIO()
    b = Board(total=3, estimated_total_s=30.0, jobs=1, stream=out)
    b.finished("a", ok=True, est_s=10.0)
    b.finished("b", ok=True, est_s=10.0, ran=False)
    b.finished("c", ok=False, est_s=10.0, ran=False)
    assert (b.done, b.failed, b.not_run) == (1, 0, 2)
    last = out.getvalue().strip().splitlines()[-1]
    assert "1/3 runs" in last and "2 stopped before the end" in last, last


def test_no_eta_past_the_expected_total():
    """Past its expected step count a run has no ETA to give (it showed 'ETA 7 s' for minutes)."""
    import io
    from orchestrator.run.progress import Progress, ThermoWatcher

    out = io.StringIO()
    bar = Progress(enabled=True, label="r", stream=out)
    bar._phase_t0 -= 100.0  # 100 s into the phase
    bar._phase = "sink"
    w = ThermoWatcher(bar, phase="sink", x_column="Step", x_total=100)
    w.feed("Step Time\n50 0.1\n")
    assert "ETA" in out.getvalue().splitlines()[-1]
    bar._last_print = 0.0
    w.feed("150 0.3\n")
    last = out.getvalue().splitlines()[-1]
    assert "past the expected value" in last and "ETA" not in last, last


def test_campaign_eta_moves_while_the_first_run_sinks():
    """Before any run finished the campaign ETA was the estimate, frozen (85.4 min for the first
    45 min of a full-scale run). It now counts the sink fraction of the runs in flight."""
    import io
    from orchestrator.run.progress import Board

    b = Board(total=2, estimated_total_s=200.0, jobs=1, stream=io.StringIO())
    b._t0 -= 50.0  # 50 s in, nothing measured yet: the estimate counts down
    assert abs(b.eta_s() - 150.0) < 1.0
    b.run_update("a", "sink", 0.5, "")  # half of one run (100 s of estimate) done in 50 s
    assert abs(b.eta_s() - 150.0) < 1.0  # 150 s of work left at 1 s per s
    b.run_update("a", "sink", 0.25, "")  # slower than estimated: 25 s of work in 50 s
    assert abs(b.eta_s() - 350.0) < 2.0
    late = Board(total=2, estimated_total_s=200.0, jobs=1, stream=io.StringIO())
    late._t0 -= 1000.0
    assert late.eta_s() is None  # past the estimate with nothing measured: no ETA


def test_campaign_eta_does_not_count_the_bed_search_as_sink_work():
    """The campaign estimate is of the sinks; the beds are packed first. A run whose sink is half
    done in 50 s after a 1500 s bed search has 150 s left, not the 3000 s that dividing its work by
    the whole elapsed time gave (a full-scale run after a 25-min search read 2.3 h for 20 min)."""
    import io
    from orchestrator.run.progress import Board

    b = Board(total=2, estimated_total_s=200.0, jobs=1, stream=io.StringIO())
    b._t0 -= 1500.0  # the bed search
    b.runs_start()
    b._t0 -= 50.0
    b.run_update("a", "sink", 0.5, "")
    assert abs(b.eta_s() - 150.0) < 1.0


def test_the_local_executor_starts_the_eta_clock_after_the_beds(monkeypatch, tmp_path):
    """run_local packs the beds, then calls Board.runs_start, then starts the runs (the wiring of
    the ETA fix; the beds and runs are stand-ins here, the engines are tested elsewhere)."""
    import io
    from pathlib import Path
    from orchestrator.campaign import local
    from orchestrator.campaign.model import load_campaign
    from orchestrator.run.progress import Board

    order = []
    monkeypatch.setattr(local, "pack_beds", lambda *a, **k: order.append("beds") or {})
    monkeypatch.setattr(
        local, "execute_run", lambda *a, **k: order.append("run") or {"status": "ok"}
    )
    board = Board(total=1, estimated_total_s=1.0, jobs=1, stream=io.StringIO())
    monkeypatch.setattr(board, "runs_start", lambda: order.append("clock"))
    c = load_campaign(Path(__file__).resolve().parents[1] / "examples" / "demo.toml")
    local.run_local(c, tmp_path, c.runs[:2], 1, board)
    assert order == ["beds", "clock", "run", "run"]
