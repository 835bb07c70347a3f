"""The fidelity ladder at the paper's load and the far-field rungs (orchestrator/ladder/load.py).

    .venv/bin/python bench/paper_load.py -o ~/sinkdem-bench --doc docs/benchmarks.md
    .venv/bin/python bench/paper_load.py -o ~/sinkdem-bench --ladder farfield --doc
    docs/benchmarks.md

Finished runs are reused, so the command can be stopped and started again.
"""

import sys

from orchestrator.ladder.load import main

if __name__ == "__main__":
    sys.exit(main())
