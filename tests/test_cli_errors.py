"""Every non-zero exit of every `sinkdem` command says why on stderr (issue 16, item 7): one handler
in the cli layer maps typed errors to exit codes 1/2/3 and prints the message; a command that
returns non-zero without a message gets one line naming the command."""

from __future__ import annotations

import pytest

from orchestrator.cli.main import main, run_command

from helpers import sinkdem

FAILURES = [
    (["run", "no-such-preset"], 2),
    (["render", "ci", "--set", "bead.radius_m=-1"], 2),
    (["estimate", "no-such-preset"], 2),
    (["fit", "{tmp}/missing.csv", "--g-eff", "earth", "--mass", "0.01", "--lambda", "0.05"], 2),
    (["predict", "--alpha", "0.1", "--lambda", "0.15", "--mass", "0.023"], 1),
    (["predict", "--alpha", "0.1", "--lambda", "0.15", "--mass", "0.023", "--json"], 1),
    (["campaign", "{tmp}/missing.toml"], 2),
    (["status", "{tmp}/no-campaign"], 2),
    (["report", "{tmp}/no-campaign"], 2),
    (["parse-log", "{tmp}/missing.log"], 2),
    (["templates", "copy"], 2),
    (["collide", "--scene", "no-such-preset"], 2),
    (["regress", "--reference", "{tmp}", "--candidate", "{tmp}"], 2),
    (["run"], 2),  # argparse: a missing argument
    (["no-such-command"], 2),
]


@pytest.mark.parametrize("argv,code", FAILURES, ids=[" ".join(a[:2]) for a, _ in FAILURES])
def test_every_failure_says_why_on_stderr(argv, code, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    rc = main([a.replace("{tmp}", str(tmp_path)) for a in argv])
    err = capsys.readouterr().err
    assert rc == code, err
    assert err.strip(), f"sinkdem {' '.join(argv)} exited {rc} with nothing on stderr"


def test_a_silent_non_zero_return_still_gets_a_reason(capsys):
    assert run_command(lambda args: 1, None, "demo") == 1
    assert "sinkdem demo: failed (exit 1)" in capsys.readouterr().err


def test_the_real_cli_prints_the_reason(tmp_path):
    p = sinkdem("predict", "--alpha", "0.1", "--lambda", "0.15", "--mass", "0.023", "--json")
    assert p.returncode == 1 and "sinkdem predict: error:" in p.stderr
    p = sinkdem("run", "no-such-preset", cwd=tmp_path)
    assert p.returncode == 2 and "sinkdem: error:" in p.stderr and "Traceback" not in p.stderr


@pytest.mark.parametrize(
    "argv", [["run", "no-such-preset"], ["campaign", "/nonexistent/missing.toml"]]
)
def test_an_in_process_command_gives_the_signal_handlers_back(argv, capsys):
    """run and campaign turn SIGTERM/SIGINT into "stop the engines" while they run; called
    in-process (tests, notebooks) they leave the caller's handlers as they were, so a Ctrl-C after
    them still interrupts."""
    import signal

    before = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    assert main(argv) == 2
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == before
