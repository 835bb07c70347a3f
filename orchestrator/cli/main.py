"""sinkdem command line: parses arguments, calls the stages, prints, sets the exit code.

Exit codes (docs/design.md): 0 ok, 1 the simulation or fit failed, 2 invalid input
(the message names the field, the value and the valid range; nothing is written), 3 interrupted
by SIGTERM or SIGINT (result.json: status "interrupted", the stage and the resume point; the same
command again continues), 4 a campaign whose other runs another process holds (named on stderr).
Every non-zero exit prints its reason on stderr (`run_command`); a failed write names its file.
"""

from __future__ import annotations

import sys

from orchestrator.cli.parser import build_parser
from orchestrator.core.errors import SinkdemError

DESCRIPTION = __doc__.splitlines()[0]


class _CountingStream:
    """stderr as the command sees it, counting what is written (to know whether a reason was
    given)."""

    def __init__(self, stream):
        self._stream, self.written = stream, 0

    def write(self, text: str) -> int:
        self.written += len(text)
        return self._stream.write(text)

    def __getattr__(self, name):
        return getattr(self._stream, name)


def _exit_code_of(exc: BaseException) -> tuple[int, str]:
    """The one map from what a command raised to (exit code, the line printed on stderr)."""
    if isinstance(exc, SinkdemError):
        return exc.exit_code, f"sinkdem: error: {exc}"
    if isinstance(exc, KeyboardInterrupt):
        return 130, "sinkdem: interrupted"
    if isinstance(
        exc, OSError
    ):  # a full disk, an unwritable folder: say which file, never a traceback
        where = f" {exc.filename!s}" if getattr(exc, "filename", None) else ""
        return 1, (
            f"sinkdem: error: cannot write{where}: {exc.strerror or exc}; completed results are "
            f"kept "
            "(every result file is written atomically)"
        )
    raise exc


def run_command(func, args, command: str) -> int:
    """Run one command; a typed error becomes its exit code and one line on stderr, and a command
    that returns non-zero without having said why on stderr gets a line saying so."""
    stderr = sys.stderr
    counting = _CountingStream(stderr)
    sys.stderr = counting
    try:
        code = int(func(args) or 0)
    except (SinkdemError, KeyboardInterrupt, OSError) as exc:
        code, line = _exit_code_of(exc)
        print(line, file=stderr)
        return code
    finally:
        sys.stderr = stderr
    if code != 0 and counting.written == 0:
        print(f"sinkdem {command}: failed (exit {code}); see its output above", file=stderr)
    return code


def main(argv: list[str] | None = None) -> int:
    parser = build_parser(DESCRIPTION)
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse: 2 on usage errors (its message on stderr), 0 on --help
        return int(exc.code or 0)
    # SIGTERM/SIGINT: stop the engines, record "interrupted" (a bed keeps its restart points)
    if args.command in ("run", "campaign", "bed"):
        from orchestrator.engines.process import stop_handlers

        with stop_handlers():
            return run_command(args.func, args, args.command)
    return run_command(args.func, args, args.command)


if __name__ == "__main__":
    sys.exit(main())
