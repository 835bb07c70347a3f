"""Sink restart points while a run goes on (run/resume.py): only the newest are kept, ordered by
their step (not by file name: sink.restart.9100 is older than sink.restart.10920)."""

from __future__ import annotations

from orchestrator.run import resume as RS


def _points(folder, steps):
    for n in steps:
        (folder / f"sink.restart.{n}").write_bytes(b"x")
    (folder / "sink.restart.notastep").write_bytes(b"x")
    (folder / "log.sink").write_text("")


def test_pruning_keeps_the_newest_by_step(tmp_path):
    _points(tmp_path, [910, 9100, 10920, 1820])
    assert [n for n, _ in RS.restart_points(tmp_path)] == [10920, 9100, 1820, 910]
    gone = RS.prune_restart_points(tmp_path)
    assert sorted(p.name for p in gone) == ["sink.restart.1820", "sink.restart.910"]
    assert [n for n, _ in RS.restart_points(tmp_path)] == [10920, 9100]
    assert (tmp_path / "sink.restart.notastep").exists() and (tmp_path / "log.sink").exists()
    assert RS.prune_restart_points(tmp_path) == []


def test_the_sink_log_feed_prunes_as_it_feeds(tmp_path):
    fed = []
    feed = RS.PruningFeed(fed.append, tmp_path)
    _points(tmp_path, [100, 200, 300])
    feed("step 300\n")
    assert fed == ["step 300\n"]
    assert [n for n, _ in RS.restart_points(tmp_path)] == [300, 200]
    (tmp_path / "sink.restart.400").write_bytes(b"x")
    feed("step 400\n")
    assert [n for n, _ in RS.restart_points(tmp_path)] == [400, 300]


def test_a_failed_removal_never_stops_the_feed(tmp_path):
    """The folder gone (or read-only): the log still reaches the progress feed, no error."""
    fed = []
    feed = RS.PruningFeed(fed.append, tmp_path / "gone")
    feed("step 1\n")
    assert fed == ["step 1\n"]
