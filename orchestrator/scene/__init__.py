"""Scene: the validated model of a run (pydantic), presets, TOML and --set loading, gravity, the
numbers derived from a scene, and its identity (template fingerprint, spec hash, bed key).
"""
from orchestrator.scene.spec import *  # noqa: F401,F403  (the face of the scene layer)
from orchestrator.scene.spec import canonical_json, drop_added_defaults  # noqa: F401
