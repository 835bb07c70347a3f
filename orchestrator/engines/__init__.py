"""Engines: the child process that runs a deck (LAMMPS in-process worker, LIGGGHTS binary),
stop signals, engine versions, and what each engine can and cannot do (capabilities).
"""
