"""sinkdem: sink dynamics of an intruder in granular beds at any effective gravity."""

__version__ = "0.1.0"
