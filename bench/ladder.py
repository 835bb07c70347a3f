"""The fidelity ladder (thin wrapper around orchestrator.bench, the code behind `sinkdem bench`).

    cd /work/main && .venv/bin/python bench/ladder.py -o runs/bench --jobs 1 \
        --doc docs/benchmarks.md --figure docs/figures/bench_pareto_standard.png
    .venv/bin/python bench/ladder.py --quick -o runs/bench --doc docs/benchmarks.md \
        --figure docs/figures/bench_pareto_quick.png
    .venv/bin/python bench/ladder.py --dry-run            # the plan: rungs, beds, references
    .venv/bin/python bench/ladder.py --report-only --doc docs/benchmarks.md   # tables from finished
    runs

Finished runs are reused (a run folder with a result.json of the same spec hash), so the command
can be interrupted and started again. Without --doc it writes OUT/<ladder>/ladder.md only.
"""

from __future__ import annotations

import sys

from orchestrator.ladder.bench import main

if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
