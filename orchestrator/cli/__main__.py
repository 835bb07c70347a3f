"""`python -m orchestrator.cli`: the same as `sinkdem`."""

import sys

from orchestrator.cli.main import main

sys.exit(main())
