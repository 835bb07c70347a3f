"""Ladder: the fidelity ladder behind `sinkdem bench`: the rungs' definition, their execution,
the statistics (mean, pairing, Pareto front) and the report in docs/benchmarks.md.
"""
