"""Scene: the validated model of a run (pydantic), presets, TOML and --set loading, gravity, every
number derived from a scene (`Derived`, computed once), its identity (Target, spec hash, bed key).
"""

from orchestrator.scene.derived import *  # noqa: F401,F403  (the face of the scene layer)
from orchestrator.scene.model import *  # noqa: F401,F403
from orchestrator.scene.numbers import *  # noqa: F401,F403
from orchestrator.scene.load import *  # noqa: F401,F403
from orchestrator.scene.target import *  # noqa: F401,F403
