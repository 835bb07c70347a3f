"""Core: the typed errors (and their exit codes) and the file utilities every layer uses:
atomic writes, JSON cleaning, dict flattening, TOML reading with SpecError.
"""
