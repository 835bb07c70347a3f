"""Run: one scene end to end: the bed cache (packing included), the pipeline bed -> sink ->
analysis with resume, progress lines, and the run folder's typed result.json.
"""
