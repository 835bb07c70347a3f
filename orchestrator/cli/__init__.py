"""Command line: the argparse parser and every `sinkdem` command; the only layer that sees argparse,
prints, and maps typed errors to exit codes (one handler, a reason on stderr for every failure).
"""

from orchestrator.cli.main import main  # noqa: F401  (the `sinkdem` entry point)
