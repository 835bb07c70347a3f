"""Run: one scene end to end: the bed cache (packing included), bed -> sink -> analysis with
resume, progress lines, the run folder's typed result.json, and its picture (snapshot).
"""
