"""Regenerate the regression references of both engines (tests/reference/regression/<backend>/).

Usage: python tests/reference/make_regression_refs.py [lammps] [liggghts]
Each backend's folder gets the ci scene's bed and sink logs, trajectory and result, the collision
checks at 0.1 and 1 m/s, and meta.json with the engine version, machine and date. Run it after a
change to the templates or the engine pins, on the machine kind CI uses, and commit the result.
"""

from __future__ import annotations

import sys


from orchestrator.checks.regress import default_reference_dir, update_reference  # noqa: E402


def main(argv: list[str]) -> int:
    for backend in argv or ["lammps", "liggghts"]:
        print(update_reference(backend, default_reference_dir()))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
