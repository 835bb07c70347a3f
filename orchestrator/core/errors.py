"""Typed errors of sinkdem; the CLI maps them to exit codes.

Exit codes (docs/design.md): 0 ok, 1 the simulation or fit failed, 2 invalid input, 3 interrupted
(SIGTERM or SIGINT: result.json says status "interrupted", the stage and the resume point; the same
command started again continues), 4 a campaign whose other runs are held by another process (the
message names its pid and host; nothing of this process failed).
"""

from __future__ import annotations


class SinkdemError(Exception):
    """Base of every error sinkdem raises on purpose."""

    exit_code = 1


class SpecError(SinkdemError, ValueError):
    """Invalid user input: names the key path, the offending value and the valid range."""

    exit_code = 2

    def __init__(self, message: str, *, path: str = "", value: object = None, valid: str = ""):
        self.path = path
        self.value = value
        self.valid = valid
        super().__init__(message)


class UnknownEngineError(SpecError):
    """A backend name no engine of the registry has (engines/registry.py), or an engine without
    the data a command needs (its throughput entry); names the valid engines."""


class RenderError(SinkdemError):
    """A template failed to render (missing variable, refused combination)."""

    exit_code = 2


class EngineError(SinkdemError, RuntimeError):
    """The engine failed; carries the engine's ERROR line when there is one."""

    exit_code = 1

    def __init__(self, message: str, *, error_line: str | None = None, log_path: str | None = None):
        self.error_line = error_line
        self.log_path = log_path
        super().__init__(message)


class ParseError(SinkdemError, ValueError):
    """An engine output file could not be read; names the file and the line."""

    exit_code = 1


class FitError(SinkdemError, ValueError):
    """A fit could not be made (too few points, no penetration phase, no finite root)."""

    exit_code = 1


EXIT_INTERRUPTED = 3
EXIT_HELD_ELSEWHERE = 4
"""`sinkdem campaign`: every run this process could take finished, but runs of the folder are held
(their lock) by another process, named on stderr by pid and host; they are left to it."""


class Interrupted(SinkdemError):
    """The run was stopped by a signal (SIGTERM from a scheduler, SIGINT) or its Slurm step was
    cancelled; it can be continued by running it again."""

    exit_code = EXIT_INTERRUPTED
    stage: str | None = None
    """The run stage it stopped (bed, sink), set by the stage as the error passes it."""

    def __init__(self, message: str, *, signal_name: str = "SIGTERM", detail: str | None = None):
        self.signal_name = signal_name
        self.detail = detail
        super().__init__(message)


class PackingError(SinkdemError):
    """The bed cannot be packed to the scene's target packing fraction; names the achieved value
    and the closest reachable one."""

    exit_code = 1

    def __init__(
        self,
        message: str,
        *,
        target: float,
        achieved: float | None,
        reachable: tuple[float | None, float | None] = (None, None),
    ):
        self.target = target
        self.achieved = achieved
        self.reachable = reachable
        self.error_line = message
        super().__init__(message)


class RunFailed(SinkdemError):
    """A stage of a run failed (the bed, the sink, the release, the trajectory): the stage, the
    reason, and the record keys the run had got by then (its result says status "failed" with
    them, run/runner.py). Raised by a stage instead of returning a finished result."""

    exit_code = 1

    def __init__(
        self, stage: str, error: str, *, message: str | None = None, facts: dict | None = None
    ):
        self.stage = stage
        self.error = error
        self.message = message
        self.facts = dict(facts or {})
        super().__init__(message or error)

    def record(self) -> dict:
        """The result keys of the failure: the facts, then status, stage, error and message."""
        out = {**self.facts, "status": "failed", "stage": self.stage, "error": self.error}
        if self.message is not None:
            out["message"] = self.message
        return out
