"""Ladder: the fidelity ladder behind `sinkdem bench`: the rungs' definition, their execution,
the statistics (mean, pairing, Pareto front) and the report in docs/benchmarks.md.
"""

from orchestrator.ladder.definition import *  # noqa: F401,F403  (the face of the ladder)
from orchestrator.ladder.execution import *  # noqa: F401,F403
from orchestrator.ladder.statistics import *  # noqa: F401,F403
from orchestrator.ladder.report import *  # noqa: F401,F403
